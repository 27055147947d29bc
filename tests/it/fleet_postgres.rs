//! Several real `aerorom serve` processes on one real PostgreSQL database (a fresh one per
//! test on the local server, see `aerorom::service::store::pg_test`): exactly-once jobs over
//! the fleet, a killed instance, connections cut by the database, a paused worker that lost
//! its lease, cache coherence of a deleted model, the fleet's queue limit and draining.

use std::collections::{HashMap, HashSet};
use std::time::{Duration, Instant};

use crate::support::server::*;
use crate::support::*;
use aerorom::service::store::pg_test::TestDatabase;
use serde_json::{json, Value};
use sqlx::{Connection, Row};

const MINUTE: Duration = Duration::from_secs(60);

/// Options of a job that takes milliseconds: the tolerance model, no held-out refits.
fn trivial() -> Value {
    json!({"tolerance": 1e-8, "validation": false})
}

/// `n` instances on the database, each with the common and its own settings.
fn fleet(db: &TestDatabase, n: usize, env: &[(&str, &str)]) -> Vec<Server> {
    (0..n).map(|_| instance(db, env)).collect()
}

fn instance(db: &TestDatabase, env: &[(&str, &str)]) -> Server {
    let mut all: Vec<(&str, &str)> = vec![
        ("AEROROM_DATABASE_URL", db.url.as_str()),
        ("AEROROM_JOBS__RETRY_BACKOFF_SECONDS", "0.1"),
        ("AEROROM_JOBS__RETRY_BACKOFF_MAX_SECONDS", "0.5"),
    ];
    all.extend_from_slice(env);
    Server::start(&all)
}

/// A small deterministic generator (the tests must not depend on a seed they cannot see).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }
}

async fn pg(db: &TestDatabase) -> sqlx::PgConnection {
    sqlx::PgConnection::connect(&db.url)
        .await
        .expect("test connection")
}

/// Waits until no job is queued or running; returns the count by status.
async fn settle(db: &TestDatabase, timeout: Duration) -> HashMap<String, i64> {
    let deadline = Instant::now() + timeout;
    loop {
        let mut c = pg(db).await;
        let rows = sqlx::query("SELECT status, COUNT(*) AS n FROM jobs GROUP BY status")
            .fetch_all(&mut c)
            .await
            .expect("counts");
        let counts: HashMap<String, i64> = rows
            .iter()
            .map(|r| (r.get::<String, _>("status"), r.get::<i64, _>("n")))
            .collect();
        let open = counts.get("queued").copied().unwrap_or(0)
            + counts.get("running").copied().unwrap_or(0);
        if open == 0 {
            return counts;
        }
        assert!(Instant::now() < deadline, "jobs still open: {counts:?}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// Every succeeded job has its own model, every model belongs to one succeeded job, and no
/// job or model was written twice.
async fn assert_exactly_once(db: &TestDatabase, jobs: usize) {
    let mut c = pg(db).await;
    let row = sqlx::query(
        "SELECT COUNT(*) AS jobs, COUNT(DISTINCT result_model_id) AS results, \
         COUNT(*) FILTER (WHERE status = 'succeeded') AS succeeded FROM jobs",
    )
    .fetch_one(&mut c)
    .await
    .expect("jobs");
    let (n, results, succeeded): (i64, i64, i64) =
        (row.get("jobs"), row.get("results"), row.get("succeeded"));
    assert_eq!(
        (n, succeeded, results),
        (jobs as i64, jobs as i64, jobs as i64)
    );
    let row = sqlx::query(
        "SELECT COUNT(*) AS models, COUNT(DISTINCT source->>'job_id') AS sources, \
         COUNT(*) FILTER (WHERE id IN (SELECT result_model_id FROM jobs)) AS linked FROM models",
    )
    .fetch_one(&mut c)
    .await
    .expect("models");
    let (models, sources, linked): (i64, i64, i64) =
        (row.get("models"), row.get("sources"), row.get("linked"));
    assert_eq!(
        (models, sources, linked),
        (jobs as i64, jobs as i64, jobs as i64)
    );
}

/// The job ids an instance's log says it finished successfully.
fn succeeded_in_log(server: &Server) -> Vec<String> {
    server
        .log()
        .lines()
        .filter(|l| l.contains(" succeeded model_id="))
        .filter_map(|l| {
            let start = l.find("job_id=")? + "job_id=".len();
            let id = &l[start..];
            Some(id[..id.find([' ', '}'])?].to_string())
        })
        .collect()
}

async fn instance_id(server: &Server) -> String {
    let text = server.get("/metrics").await.text().await.expect("metrics");
    let line = text
        .lines()
        .find(|l| l.starts_with("aerorom_instance_info{"))
        .expect("instance series");
    let start = line.find("instance=\"").expect("label") + "instance=\"".len();
    line[start..start + line[start..].find('"').expect("end")].to_string()
}

/// Posts a realize job, retrying while the answer is a 503 (a store outage); any other
/// answer than 202 fails the test.
async fn post_job(server: &Server, dataset_id: &str, options: &Value) -> String {
    let body = json!({"kind": "realize", "dataset_id": dataset_id, "options": options});
    for _ in 0..200 {
        let r = server.post("/v1/jobs", &body).await;
        match r.status().as_u16() {
            202 => {
                let v: Value = r.json().await.expect("JSON");
                return v["id"].as_str().expect("id").to_string();
            }
            503 => tokio::time::sleep(Duration::from_millis(100)).await,
            s => panic!("POST /v1/jobs: {s} {}", r.text().await.unwrap_or_default()),
        }
    }
    panic!("POST /v1/jobs kept answering 503");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_instances_run_200_jobs_exactly_once() {
    let db = TestDatabase::create().await;
    let servers = fleet(
        &db,
        3,
        &[
            ("AEROROM_JOBS__WORKERS", "2"),
            ("AEROROM_JOBS__QUEUE_LENGTH", "1000"),
        ],
    );
    let dataset_id = servers[0].create_dataset(&siso_dataset("fleet")).await;
    let mut rng = Lcg(11);
    let targets: Vec<usize> = (0..200).map(|_| rng.below(3)).collect();
    let started = Instant::now();
    let mut ids = Vec::new();
    for &i in &targets {
        ids.push(post_job(&servers[i], &dataset_id, &trivial()).await);
    }
    let counts = settle(&db, 3 * MINUTE).await;
    eprintln!(
        "200 jobs on 3 instances in {:.1} s: {counts:?}",
        started.elapsed().as_secs_f64()
    );
    assert_eq!(counts.get("succeeded"), Some(&200), "{counts:?}");
    assert_exactly_once(&db, 200).await;

    // No job ran to completion twice, anywhere: one success in all the logs together, and
    // one claim each (nobody died, so nobody retried).
    let mut finished: HashMap<String, usize> = HashMap::new();
    let mut per_instance = Vec::new();
    for s in &servers {
        let mine = succeeded_in_log(s);
        per_instance.push(mine.len());
        for id in mine {
            *finished.entry(id).or_default() += 1;
        }
    }
    assert_eq!(finished.len(), 200, "{per_instance:?}");
    assert!(finished.values().all(|&n| n == 1));
    let posted: HashSet<&String> = ids.iter().collect();
    assert!(finished.keys().all(|id| posted.contains(id)));
    let mut c = pg(&db).await;
    let max_attempts: i32 = sqlx::query_scalar("SELECT MAX(attempts) FROM jobs")
        .fetch_one(&mut c)
        .await
        .unwrap();
    assert_eq!(max_attempts, 1);
    // Spread: every instance ran a share of them (an even split is 66 or 67 each).
    eprintln!("jobs per instance: {per_instance:?}");
    assert!(per_instance.iter().all(|&n| n >= 10), "{per_instance:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_instance_jobs_are_finished_by_the_others() {
    let db = TestDatabase::create().await;
    let env = [
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_JOBS__LEASE_SECONDS", "1"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "200"),
    ];
    let mut servers = fleet(&db, 3, &env);
    let victim = instance_id(&servers[0]).await;
    let dataset_id = servers[0].create_dataset(&siso_dataset("kill")).await;
    let mut ids = Vec::new();
    for i in 0..9 {
        ids.push(post_job(&servers[i % 3], &dataset_id, &trivial()).await);
    }
    // Kill the first instance while it holds a job.
    let deadline = Instant::now() + MINUTE;
    let held: String = loop {
        let mut c = pg(&db).await;
        let row: Option<String> = sqlx::query_scalar(
            "SELECT id FROM jobs WHERE status = 'running' AND lease_owner LIKE $1 || '-%'",
        )
        .bind(&victim)
        .fetch_optional(&mut c)
        .await
        .unwrap();
        if let Some(id) = row {
            break id;
        }
        assert!(
            Instant::now() < deadline,
            "the first instance never ran a job"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    servers[0].kill();

    let counts = settle(&db, 2 * MINUTE).await;
    assert_eq!(counts.get("succeeded"), Some(&9), "{counts:?}");
    assert_exactly_once(&db, 9).await;
    let job = servers[1].get_json(&format!("/v1/jobs/{held}")).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(
        job["attempts"], 2,
        "claimed again after the lease expired: {job}"
    );
    let survivors: HashSet<String> = servers[1..].iter().flat_map(succeeded_in_log).collect();
    assert!(survivors.contains(&held));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_cut_by_the_database_give_503_and_the_fleet_recovers() {
    let db = TestDatabase::create().await;
    let env = [
        ("AEROROM_JOBS__WORKERS", "2"),
        ("AEROROM_JOBS__LEASE_SECONDS", "2"),
        ("AEROROM_JOBS__MAX_ATTEMPTS", "20"),
        ("AEROROM_JOBS__QUEUE_LENGTH", "1000"),
        ("AEROROM_STORE__ACQUIRE_TIMEOUT_SECONDS", "1"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "30"),
    ];
    let servers = fleet(&db, 2, &env);
    let dataset_id = servers[0].create_dataset(&siso_dataset("outage")).await;
    let mut posted = 0;
    for i in 0..30 {
        post_job(&servers[i % 2], &dataset_id, &trivial()).await;
        posted += 1;
    }

    // The outage: the database refuses new connections and its backends are terminated,
    // again and again for three seconds.
    let admin_url = std::env::var("AEROROM_TEST_POSTGRES_URL")
        .unwrap_or_else(|_| aerorom::service::store::pg_test::DEFAULT_ADMIN_URL.into());
    let mut admin = sqlx::PgConnection::connect(&admin_url).await.unwrap();
    let name = db.name().to_string();
    sqlx::query(&format!("ALTER DATABASE {name} ALLOW_CONNECTIONS false"))
        .execute(&mut admin)
        .await
        .unwrap();
    let cut = async {
        let until = Instant::now() + Duration::from_secs(3);
        while Instant::now() < until {
            sqlx::query(
                "SELECT pg_terminate_backend(pid) FROM pg_stat_activity \
                 WHERE datname = $1 AND pid <> pg_backend_pid()",
            )
            .bind(&name)
            .execute(&mut admin)
            .await
            .unwrap();
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        sqlx::query(&format!("ALTER DATABASE {name} ALLOW_CONNECTIONS true"))
            .execute(&mut admin)
            .await
            .unwrap();
    };
    let probe = async {
        let mut statuses: Vec<(String, u16)> = Vec::new();
        let until = Instant::now() + Duration::from_secs(3);
        while Instant::now() < until {
            for s in &servers {
                for path in ["/readyz", "/v1/jobs?limit=5", "/v1/models?limit=5"] {
                    let r = s.get(path).await;
                    statuses.push((path.to_string(), r.status().as_u16()));
                }
                let r = s
                    .post(
                        "/v1/jobs",
                        &json!({"kind": "realize", "dataset_id": dataset_id, "options": trivial()}),
                    )
                    .await;
                statuses.push(("POST /v1/jobs".into(), r.status().as_u16()));
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        statuses
    };
    let ((), statuses) = tokio::join!(cut, probe);
    let unexpected: Vec<_> = statuses
        .iter()
        .filter(|(_, s)| ![200, 202, 503].contains(s))
        .collect();
    assert!(unexpected.is_empty(), "{unexpected:?}");
    assert!(
        statuses.iter().any(|(p, s)| p == "/readyz" && *s == 503),
        "/readyz never said 503 during the outage: {statuses:?}"
    );
    posted += statuses
        .iter()
        .filter(|(p, s)| p == "POST /v1/jobs" && *s == 202)
        .count();

    // Back without a restart: ready again, and new work is accepted and done.
    for s in &servers {
        let deadline = Instant::now() + MINUTE;
        while s.get("/readyz").await.status() != 200 {
            assert!(Instant::now() < deadline, "not ready again\n{}", s.log());
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
    for i in 0..10 {
        post_job(&servers[i % 2], &dataset_id, &trivial()).await;
        posted += 1;
    }
    let counts = settle(&db, 2 * MINUTE).await;
    // A POST whose answer was lost in the outage may still have queued its job, so the
    // store may hold more jobs than the 202s counted, never fewer; all of them succeed once.
    let total: i64 = counts.values().sum();
    assert!(total >= posted as i64, "{total} jobs, {posted} accepted");
    assert_eq!(counts.get("succeeded"), Some(&total), "{counts:?}");
    assert_exactly_once(&db, total as usize).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_paused_worker_that_lost_its_lease_stores_nothing() {
    let db = TestDatabase::create().await;
    let common = [
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_JOBS__LEASE_SECONDS", "1"),
    ];
    // The first instance's job takes seconds (a pause at every checkpoint)...
    let slow = instance(
        &db,
        &[
            common[0],
            common[1],
            ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "300"),
        ],
    );
    let dataset_id = slow.create_dataset(&siso_dataset("paused")).await;
    let job_id = post_job(&slow, &dataset_id, &trivial()).await;
    slow.wait_job(&job_id, Some("running"), MINUTE).await;
    // ... and the process is frozen longer than its lease, while a second instance runs.
    let signal = |sig: &str| {
        let ok = std::process::Command::new("kill")
            .args([sig, &slow.pid().to_string()])
            .status()
            .expect("kill")
            .success();
        assert!(ok);
    };
    signal("-STOP");
    let other = instance(&db, &common);
    let job = other.wait_job(&job_id, Some("succeeded"), MINUTE).await;
    assert_eq!(job["attempts"], 2, "{job}");
    let model_id = job["model_id"].as_str().unwrap().to_string();

    // Woken up, the first worker finds its lease gone: it stops, and whatever it computed
    // is not written.
    signal("-CONT");
    let deadline = Instant::now() + MINUTE;
    loop {
        let log = slow.log();
        if log.contains("lease lost: result dropped")
            || log.contains("the job was no longer ours to finish")
        {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the paused worker did not notice\n{log}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let job = other.get_json(&format!("/v1/jobs/{job_id}")).await;
    assert_eq!(
        (job["status"].as_str(), job["model_id"].as_str()),
        (Some("succeeded"), Some(model_id.as_str()))
    );
    assert_exactly_once(&db, 1).await;
    assert!(succeeded_in_log(&slow).is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deleted_model_is_gone_from_every_instance_at_once() {
    let db = TestDatabase::create().await;
    let servers = fleet(&db, 2, &[]);
    // the notification alone, without the existence check: it arrives, it does not block
    let trusting = instance(&db, &[("AEROROM_CACHE__CHECK_STORE_ON_HIT", "false")]);
    let model = read_data("controller8.json");
    for round in 0..3 {
        let r = servers[0].post("/v1/models", &model).await;
        assert_eq!(r.status(), 201);
        let id = r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        let path = format!("/v1/models/{id}/state-space");
        for s in servers.iter().chain([&trusting]) {
            s.get_json(&path).await;
            s.get_json(&path).await;
        }
        assert!(servers[1].metric("aerorom_model_cache_hits_total").await >= f64::from(round + 1));
        assert_eq!(
            servers[0]
                .delete(&format!("/v1/models/{id}"))
                .await
                .status(),
            204
        );
        // the very next request, on the other instance, with the instance in its cache
        assert_problem(servers[1].get(&path).await, 404, None).await;
        let deadline = Instant::now() + Duration::from_secs(10);
        while trusting.get(&path).await.status() != 404 {
            assert!(
                Instant::now() < deadline,
                "NOTIFY never invalidated the cache"
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
    assert_eq!(trusting.metric("aerorom_model_cache_entries").await, 0.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_queue_limit_and_depth_are_the_fleets() {
    let db = TestDatabase::create().await;
    let servers = fleet(
        &db,
        2,
        &[
            ("AEROROM_JOBS__WORKERS", "1"),
            ("AEROROM_JOBS__QUEUE_LENGTH", "4"),
            ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "30000"),
        ],
    );
    let dataset_id = servers[0].create_dataset(&siso_dataset("limit")).await;
    // one job running on each instance, then four queued through either
    let a = post_job(&servers[0], &dataset_id, &trivial()).await;
    let b = post_job(&servers[1], &dataset_id, &trivial()).await;
    servers[0].wait_job(&a, Some("running"), MINUTE).await;
    servers[0].wait_job(&b, Some("running"), MINUTE).await;
    for i in 0..4 {
        post_job(&servers[i % 2], &dataset_id, &trivial()).await;
    }
    for s in &servers {
        let r = s
            .post(
                "/v1/jobs",
                &json!({"kind": "realize", "dataset_id": dataset_id}),
            )
            .await;
        assert_problem(r, 429, None).await;
        assert_eq!(s.metric("aerorom_queue_depth").await, 4.0);
        assert_eq!(s.metric("aerorom_workers").await, 1.0);
        assert_eq!(s.metric("aerorom_workers_busy").await, 1.0);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_drains_while_listening_and_hands_the_job_over() {
    let db = TestDatabase::create().await;
    let mut leaving = instance(
        &db,
        &[
            ("AEROROM_JOBS__WORKERS", "1"),
            ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "1000"),
            ("AEROROM_SERVER__SHUTDOWN_GRACE_SECONDS", "2"),
        ],
    );
    let dataset_id = leaving.create_dataset(&siso_dataset("drain")).await;
    let job_id = post_job(&leaving, &dataset_id, &trivial()).await;
    leaving.wait_job(&job_id, Some("running"), MINUTE).await;
    let staying = instance(&db, &[("AEROROM_JOBS__WORKERS", "1")]);

    let ok = std::process::Command::new("kill")
        .args(["-TERM", &leaving.pid().to_string()])
        .status()
        .expect("kill")
        .success();
    assert!(ok);
    // During the grace period it still answers, but says it is not ready.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let ready = leaving.get("/readyz").await.status();
        if ready == 503 {
            break;
        }
        assert!(Instant::now() < deadline, "/readyz stayed {ready}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(leaving.get("/healthz").await.status(), 200);
    assert_eq!(
        leaving.get(&format!("/v1/jobs/{job_id}")).await.status(),
        200
    );
    leaving.terminate();
    assert!(
        leaving.log().contains("lease released"),
        "{}",
        leaving.log()
    );
    let job = staying.wait_job(&job_id, Some("succeeded"), MINUTE).await;
    assert_eq!(
        job["attempts"], 1,
        "a released attempt does not count: {job}"
    );
}

/// A managed database asks for TLS: with `sslmode=require` in its URL an instance connects
/// encrypted, as the server sees it in `pg_stat_ssl` (the local server offers TLS with a
/// self-signed certificate, which `require` accepts without checking it, as libpq does).
/// Built without TLS, the instance would not start on such a URL.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_instance_connects_over_tls_when_its_url_asks() {
    let db = TestDatabase::create().await;
    let mut check = pg(&db).await;
    let offered: String = sqlx::query_scalar("SHOW ssl")
        .fetch_one(&mut check)
        .await
        .expect("SHOW ssl");
    assert_eq!(
        offered, "on",
        "the local PostgreSQL must offer TLS for this test"
    );
    let separator = if db.url.contains('?') { '&' } else { '?' };
    let url = format!("{}{separator}sslmode=require", db.url);
    let server = Server::start(&[("AEROROM_DATABASE_URL", url.as_str())]);
    let dataset_id = server.create_dataset(&siso_dataset("tls")).await;
    assert!(!dataset_id.is_empty());
    let encrypted: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM pg_stat_ssl s JOIN pg_stat_activity a ON a.pid = s.pid \
         WHERE a.datname = current_database() AND s.ssl AND a.pid <> pg_backend_pid()",
    )
    .fetch_one(&mut check)
    .await
    .expect("pg_stat_ssl");
    let plain: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM pg_stat_ssl s JOIN pg_stat_activity a ON a.pid = s.pid \
         WHERE a.datname = current_database() AND NOT s.ssl AND a.pid <> pg_backend_pid()",
    )
    .fetch_one(&mut check)
    .await
    .expect("pg_stat_ssl");
    assert!(encrypted >= 1, "no encrypted connection of the instance");
    assert_eq!(plain, 0, "the instance opened unencrypted connections");
}
