//! Figures of the PostgreSQL fleet on loopback (ignored by default; bounded in count and
//! time), each on a fresh database of the local server:
//!
//!   cargo test --release --features bench --test bench fleet_bench -- --ignored --nocapture --test-threads 1
//!
//! Prints jobs/s through the queue with trivial jobs for 1, 2 and 3 instances (2 workers
//! each); the latency of the claim statement under 6 concurrent claimers; the time from
//! posting a job to its claim on an idle fleet (the NOTIFY wake-up); the cost of the cache's
//! coherence check per cached request; and the insert and read times of a large body as
//! bytea, text and jsonb.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::support::server::*;
use crate::support::*;
use aerorom::service::store::pg_test::TestDatabase;
use aerorom::service::store::{self, JobInput, JobOutcome, NewJob, Store};
use serde_json::{json, Value};
use sqlx::{Connection, Row};

fn trivial() -> Value {
    json!({"tolerance": 1e-8, "validation": false})
}

fn pct(sorted: &[Duration], q: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

async fn settle(db: &TestDatabase, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    let mut c = sqlx::PgConnection::connect(&db.url).await.unwrap();
    loop {
        let open: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status IN ('queued', 'running')")
                .fetch_one(&mut c)
                .await
                .unwrap();
        if open == 0 {
            return;
        }
        assert!(Instant::now() < deadline, "{open} jobs still open");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore]
async fn jobs_per_second_for_1_2_3_instances() {
    let jobs = 300;
    for n in 1..=3 {
        let db = TestDatabase::create().await;
        let servers: Vec<Arc<Server>> = (0..n)
            .map(|_| {
                Arc::new(Server::start(&[
                    ("AEROROM_DATABASE_URL", db.url.as_str()),
                    ("AEROROM_JOBS__QUEUE_LENGTH", "100000"),
                    ("AEROROM_LOG__FILTER", "warn"),
                ]))
            })
            .collect();
        let dataset_id = servers[0].create_dataset(&siso_dataset("bench")).await;
        // 8 concurrent posters, round robin over the instances
        let mut tasks = Vec::new();
        for p in 0..8 {
            let servers = servers.clone();
            let dataset_id = dataset_id.clone();
            tasks.push(tokio::spawn(async move {
                for k in (p..jobs).step_by(8) {
                    let s = &servers[k % servers.len()];
                    let r = s
                        .post(
                            "/v1/jobs",
                            &json!({"kind": "realize", "dataset_id": dataset_id, "options": trivial()}),
                        )
                        .await;
                    assert_eq!(r.status(), 202);
                }
            }));
        }
        for t in tasks {
            t.await.unwrap();
        }
        settle(&db, Duration::from_secs(600)).await;
        let mut c = sqlx::PgConnection::connect(&db.url).await.unwrap();
        let row = sqlx::query(
            "SELECT COUNT(*) FILTER (WHERE status = 'succeeded') AS ok, \
             EXTRACT(EPOCH FROM MAX(finished_at) - MIN(created_at))::float8 AS span, \
             percentile_cont(0.5) WITHIN GROUP (ORDER BY EXTRACT(EPOCH FROM finished_at - started_at))::float8 AS run \
             FROM jobs",
        )
        .fetch_one(&mut c)
        .await
        .unwrap();
        let ok: i64 = row.get("ok");
        let span: f64 = row.get("span");
        let run: f64 = row.get("run");
        assert_eq!(ok, jobs as i64);
        println!(
            "{n} instance(s) x 2 workers: {jobs} trivial jobs in {span:.2} s = {:.0} jobs/s \
             (median run {:.1} ms)",
            jobs as f64 / span,
            run * 1e3
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore]
async fn claim_latency_and_wake_up() {
    // The claim statement itself: 6 claimers (3 instances x 2 workers) on 3000 queued jobs.
    let db = TestDatabase::create().await;
    let store = store::open(&db.url, 8).await.unwrap();
    let now = chrono::Utc::now();
    store
        .insert_dataset(
            &store::DatasetRecord {
                id: "d".into(),
                name: "d".into(),
                description: None,
                n_inputs: 1,
                n_outputs: 1,
                n_frequencies: 1,
                frequency_unit: "hz".into(),
                parameter: None,
                mach: None,
                size_bytes: 2,
                created_at: now,
                tenant: "default".into(),
                owner: "anonymous".into(),
            },
            "{}",
        )
        .await
        .unwrap();
    let total = 3000;
    for i in 0..total {
        let job = NewJob {
            id: format!("j{i:05}"),
            kind: "realize".into(),
            input: JobInput::Dataset("d".into()),
            request_options: json!({}),
            resolved_options: json!({}),
            created_at: now + chrono::Duration::microseconds(i),
            tenant: "default".into(),
            owner: "anonymous".into(),
        };
        let limits = store::EnqueueLimits {
            queue_length: 1_000_000,
            owner_active: None,
        };
        store.enqueue_job(&job, limits).await.unwrap();
    }
    let mut tasks = Vec::new();
    for w in 0..6 {
        let store: Arc<dyn Store> = store.clone();
        tasks.push(tokio::spawn(async move {
            let worker = format!("w{w}");
            let mut latencies = Vec::new();
            loop {
                let t = Instant::now();
                let until = chrono::Utc::now() + chrono::Duration::seconds(30);
                let Some(job) = store
                    .claim_next_job(&worker, chrono::Utc::now(), until)
                    .await
                    .unwrap()
                else {
                    break;
                };
                latencies.push(t.elapsed());
                let done = store
                    .finish_job(&job.id, &worker, &JobOutcome::Cancelled, chrono::Utc::now())
                    .await
                    .unwrap();
                assert!(done);
            }
            latencies
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    assert_eq!(all.len(), total as usize);
    all.sort();
    println!(
        "claim statement, 6 concurrent claimers, {total} jobs: p50 {:.2} ms, p99 {:.2} ms",
        ms(pct(&all, 0.5)),
        ms(pct(&all, 0.99))
    );
    drop(store);

    // Posting to an idle fleet of 3: how long until a worker claims it (NOTIFY wakes it; the
    // poll would take up to jobs.poll_interval_seconds = 1 s).
    let db = TestDatabase::create().await;
    let servers: Vec<Server> = (0..3)
        .map(|_| {
            Server::start(&[
                ("AEROROM_DATABASE_URL", db.url.as_str()),
                ("AEROROM_LOG__FILTER", "warn"),
            ])
        })
        .collect();
    let dataset_id = servers[0].create_dataset(&siso_dataset("wake")).await;
    for k in 0..60 {
        servers[k % 3].create_job(&dataset_id, trivial()).await;
        settle(&db, Duration::from_secs(60)).await;
    }
    let mut c = sqlx::PgConnection::connect(&db.url).await.unwrap();
    let row = sqlx::query(
        "SELECT percentile_cont(0.5) WITHIN GROUP (ORDER BY d)::float8 AS p50, \
         percentile_cont(0.99) WITHIN GROUP (ORDER BY d)::float8 AS p99 FROM \
         (SELECT EXTRACT(EPOCH FROM started_at - created_at) AS d FROM jobs) t",
    )
    .fetch_one(&mut c)
    .await
    .unwrap();
    let (p50, p99): (f64, f64) = (row.get("p50"), row.get("p99"));
    println!(
        "post to claim on an idle fleet of 3 (60 jobs): p50 {:.2} ms, p99 {:.2} ms",
        p50 * 1e3,
        p99 * 1e3
    );
}

async fn cached_latencies(server: &Server, path: &str, n: usize) -> Vec<Duration> {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let t = Instant::now();
        let r = server.get(path).await;
        assert_eq!(r.status(), 200);
        let _ = r.bytes().await.unwrap();
        out.push(t.elapsed());
    }
    out.sort();
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore]
async fn cost_of_the_cache_coherence_check() {
    let db = TestDatabase::create().await;
    let env = |check: &'static str| {
        [
            ("AEROROM_DATABASE_URL", db.url.clone()),
            ("AEROROM_CACHE__CHECK_STORE_ON_HIT", check.to_string()),
            ("AEROROM_LOG__FILTER", "warn".to_string()),
        ]
    };
    let start = |check: &'static str| {
        let e = env(check);
        let e: Vec<(&str, &str)> = e.iter().map(|(k, v)| (*k, v.as_str())).collect();
        Server::start(&e)
    };
    let checking = start("true");
    let trusting = start("false");
    let r = checking
        .post("/v1/models", &read_data("controller8.json"))
        .await;
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let path = format!("/v1/models/{id}/state-space");
    let n = 3000;
    // warm both, then alternate rounds so that neither gets a quieter machine
    cached_latencies(&checking, &path, 200).await;
    cached_latencies(&trusting, &path, 200).await;
    let mut with = Vec::new();
    let mut without = Vec::new();
    for _ in 0..3 {
        with.extend(cached_latencies(&checking, &path, n / 3).await);
        without.extend(cached_latencies(&trusting, &path, n / 3).await);
    }
    with.sort();
    without.sort();
    println!(
        "cached state-space, {n} sequential requests: with the existence check p50 {:.3} ms \
         p99 {:.3} ms; without p50 {:.3} ms p99 {:.3} ms; cost p50 {:.3} ms",
        ms(pct(&with, 0.5)),
        ms(pct(&with, 0.99)),
        ms(pct(&without, 0.5)),
        ms(pct(&without, 0.99)),
        ms(pct(&with, 0.5)) - ms(pct(&without, 0.5))
    );
    // The check alone, through the library.
    let store = store::open(&db.url, 4).await.unwrap();
    let mut alone = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        assert!(store.model_exists("default", &id).await.unwrap());
        alone.push(t.elapsed());
    }
    alone.sort();
    println!(
        "model_exists alone: p50 {:.3} ms, p99 {:.3} ms",
        ms(pct(&alone, 0.5)),
        ms(pct(&alone, 0.99))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore]
async fn large_bodies_as_bytea_text_and_jsonb() {
    let db = TestDatabase::create().await;
    let mut c = sqlx::PgConnection::connect(&db.url).await.unwrap();
    // a large model: the 300-state flexible model (0.5 MB) repeated into a 10 MB body
    let model = std::fs::read_to_string(data_path("flexible300.json")).unwrap();
    let parts: Vec<&str> = (0..20).map(|_| model.as_str()).collect();
    let large = format!("[{}]", parts.join(","));
    for (label, body) in [
        ("0.5 MB model", model.as_str()),
        ("10 MB body", large.as_str()),
    ] {
        for kind in ["bytea", "text", "jsonb"] {
            sqlx::query(&format!(
                "CREATE TABLE IF NOT EXISTS t_{kind} (id int PRIMARY KEY, body {kind})"
            ))
            .execute(&mut c)
            .await
            .unwrap();
            sqlx::query(&format!("TRUNCATE t_{kind}"))
                .execute(&mut c)
                .await
                .unwrap();
            let rounds = 10;
            let mut insert = Vec::new();
            let mut read = Vec::new();
            for i in 0..rounds {
                let t = Instant::now();
                let q = match kind {
                    "bytea" => sqlx::query("INSERT INTO t_bytea VALUES ($1, $2)")
                        .bind(i)
                        .bind(body.as_bytes()),
                    "text" => sqlx::query("INSERT INTO t_text VALUES ($1, $2)")
                        .bind(i)
                        .bind(body),
                    _ => sqlx::query("INSERT INTO t_jsonb VALUES ($1, $2::jsonb)")
                        .bind(i)
                        .bind(body),
                };
                q.execute(&mut c).await.unwrap();
                insert.push(t.elapsed());
                let t = Instant::now();
                let back: String = if kind == "bytea" {
                    let b: Vec<u8> = sqlx::query_scalar("SELECT body FROM t_bytea WHERE id = $1")
                        .bind(i)
                        .fetch_one(&mut c)
                        .await
                        .unwrap();
                    String::from_utf8(b).unwrap()
                } else {
                    sqlx::query_scalar(&format!("SELECT body::text FROM t_{kind} WHERE id = $1"))
                        .bind(i)
                        .fetch_one(&mut c)
                        .await
                        .unwrap()
                };
                read.push(t.elapsed());
                if kind != "jsonb" {
                    assert_eq!(back.len(), body.len());
                } else if i == 0 {
                    println!(
                        "  jsonb gives back {} bytes of the {} posted (normalized)",
                        back.len(),
                        body.len()
                    );
                }
            }
            insert.sort();
            read.sort();
            println!(
                "{label} as {kind}: insert median {:.2} ms, read median {:.2} ms",
                ms(pct(&insert, 0.5)),
                ms(pct(&read, 0.5))
            );
        }
    }
}
