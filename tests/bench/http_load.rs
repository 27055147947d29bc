//! Speed figures of the service on loopback (ignored by default; bounded in count and time):
//!
//!   cargo test --release --features bench --test bench http_load -- --ignored --nocapture
//!
//! Prints requests/s with p50/p99 latency for GET /healthz, a cached state-space request and
//! a 100-point evaluate on a 30-state model; the time from posting a job to its first claim;
//! and the server's resident memory with 100 models and 1000 cached instances.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

const CONCURRENCY: usize = 16;
const REQUESTS: usize = 4000;
const MAX_TIME: Duration = Duration::from_secs(20);

/// A stable 30-state model: 15 damped modes with fixed pseudo-random B, C, D (3 × 3).
fn model30(seed: u64) -> Value {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let n = 30;
    let mut a = vec![vec![0.0; n]; n];
    for m in 0..n / 2 {
        let w = 1.0 + 6.0 * m as f64;
        let zeta = 0.05;
        let (i, j) = (2 * m, 2 * m + 1);
        a[i][i] = -zeta * w;
        a[i][j] = w * (1.0 - zeta * zeta).sqrt();
        a[j][i] = -a[i][j];
        a[j][j] = -zeta * w;
    }
    let b: Vec<Vec<f64>> = (0..n).map(|_| (0..3).map(|_| rnd()).collect()).collect();
    let c: Vec<Vec<f64>> = (0..3).map(|_| (0..n).map(|_| rnd()).collect()).collect();
    let d: Vec<Vec<f64>> = (0..3).map(|_| (0..3).map(|_| rnd()).collect()).collect();
    json!({"name": format!("model30-{seed}"), "time": "continuous", "sampling_time": null,
           "frequency_unit": "rad/s", "E": null, "A": a, "B": b, "C": c, "D": d, "D1": null, "D2": null})
}

struct Figures {
    rate: f64,
    p50: Duration,
    p99: Duration,
}

async fn load(
    server: &Arc<Server>,
    make: impl Fn(&reqwest::Client, &str) -> reqwest::RequestBuilder + Send + Sync + 'static,
) -> Figures {
    let make = Arc::new(make);
    let started = Instant::now();
    let per_task = REQUESTS / CONCURRENCY;
    let mut tasks = Vec::new();
    for _ in 0..CONCURRENCY {
        let (server, make) = (server.clone(), make.clone());
        tasks.push(tokio::spawn(async move {
            let mut latencies = Vec::with_capacity(per_task);
            for _ in 0..per_task {
                if started.elapsed() > MAX_TIME {
                    break;
                }
                let t = Instant::now();
                let r = make(&server.client, &server.base)
                    .send()
                    .await
                    .expect("request");
                assert_eq!(r.status(), 200);
                let _ = r.bytes().await.expect("body");
                latencies.push(t.elapsed());
            }
            latencies
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.expect("load task"));
    }
    let elapsed = started.elapsed();
    all.sort();
    let pick = |q: f64| all[((all.len() - 1) as f64 * q).round() as usize];
    Figures {
        rate: all.len() as f64 / elapsed.as_secs_f64(),
        p50: pick(0.5),
        p99: pick(0.99),
    }
}

fn report(name: &str, f: &Figures) {
    println!(
        "{name:<40} {:>9.0} req/s   p50 {:>8.3} ms   p99 {:>8.3} ms",
        f.rate,
        f.p50.as_secs_f64() * 1e3,
        f.p99.as_secs_f64() * 1e3
    );
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "speed figures: run with --release -- --ignored --nocapture"]
async fn service_speed_figures() {
    let server = Arc::new(Server::start(&[("AEROROM_LOG__FILTER", "warn")]));
    println!("--- aerorom service on loopback, {CONCURRENCY} concurrent clients ---");

    let f = load(&server, |c, base| c.get(format!("{base}/healthz"))).await;
    report("GET /healthz", &f);

    let id = server.import_model(&model30(1)).await;
    let path = format!("/v1/models/{id}/state-space");
    server.get_json(&path).await;
    let f = load(&server, move |c, base| c.get(format!("{base}{path}"))).await;
    report("GET state-space (cached, 30 states)", &f);

    let freqs: Vec<f64> = (1..=100).map(|k| 0.9 * f64::from(k)).collect();
    let body = json!({"frequencies": freqs});
    let path = format!("/v1/models/{id}/evaluate");
    let f = load(&server, move |c, base| {
        c.post(format!("{base}{path}")).json(&body)
    })
    .await;
    report("POST evaluate (100 points, 30 states)", &f);

    memory(&server).await;
    claim_latency(&server).await;
}

async fn claim_latency(server: &Server) {
    let dataset_id = server.create_dataset(&siso_dataset("claim")).await;
    let mut waits = Vec::new();
    for _ in 0..20 {
        let id = server.create_job(&dataset_id, json!({})).await;
        let job = server.wait_job(&id, None, Duration::from_secs(60)).await;
        let t = |k: &str| chrono::DateTime::parse_from_rfc3339(job[k].as_str().unwrap()).unwrap();
        waits.push(
            (t("started_at") - t("created_at"))
                .num_microseconds()
                .unwrap_or(0),
        );
    }
    waits.sort_unstable();
    println!(
        "{:<40} median {:.3} ms   max {:.3} ms (20 jobs, idle pool)",
        "job posted → first claim",
        waits[waits.len() / 2] as f64 / 1e3,
        waits[waits.len() - 1] as f64 / 1e3
    );
}

/// 100 models and 1000 cached instances: 100 imported 30-state models at three forms each
/// (default, ode, descriptor), and, when the engine can build it, a parametric model from
/// possio_train.json at 700 Mach numbers.
async fn memory(server: &Server) {
    let before = rss_kib(server.pid());
    let mut ids = Vec::new();
    for seed in 2..102 {
        ids.push(server.import_model(&model30(seed)).await);
    }
    let with_models = rss_kib(server.pid());
    for id in &ids {
        for query in ["", "?form=ode", "?form=descriptor"] {
            server
                .get_json(&format!("/v1/models/{id}/state-space{query}"))
                .await;
        }
    }
    let dataset_id = server.create_dataset(&read_data("possio_train.json")).await;
    let options = json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6});
    let job = server.create_job(&dataset_id, options).await;
    let job = server.wait_job(&job, None, Duration::from_secs(600)).await;
    let mut per_instance = None;
    if let Some(parametric) = job["model_id"].as_str() {
        let started = Instant::now();
        for k in 0..700 {
            let mach = 0.1 + 0.6 * f64::from(k) / 699.0;
            server
                .get_json(&format!("/v1/models/{parametric}/state-space?mach={mach}"))
                .await;
        }
        per_instance = Some(started.elapsed() / 700);
    } else {
        println!("(parametric realization unavailable: {})", job["error"]);
    }
    let models = server.get_json("/v1/models?limit=500").await;
    let count = models["items"].as_array().unwrap().len();
    let entries = server.metric("aerorom_model_cache_entries").await;
    let after = rss_kib(server.pid());
    println!(
        "{:<40} {count} models, {entries} cached instances: RSS {:.1} MiB (idle {:.1} MiB, models stored {:.1} MiB)",
        "memory",
        after as f64 / 1024.0,
        before as f64 / 1024.0,
        with_models as f64 / 1024.0,
    );
    if let Some(t) = per_instance {
        println!(
            "{:<40} {:.2} ms per request",
            "state-space, uncached parametric Mach",
            t.as_secs_f64() * 1e3
        );
    }
}
