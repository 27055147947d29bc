//! Issue 12: 16 clients hammering evaluate on a large model neither starve a cheap
//! `GET /healthz` (every probe is answered, with 200) nor stop a job from making progress.
//! The probes' latency percentiles are printed as a figure (`-- --nocapture`), not asserted:
//! no timing thresholds in tests (issue 23; the goal of issue 12 was p99 ≤ 50 ms).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::support::conformance;
use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

const CLIENTS: usize = 16;
const HAMMER: Duration = Duration::from_secs(12);
const STATES: usize = 300;
const POINTS: usize = 200;

/// A dense stable model: A = −(1 + i/n) on the diagonal plus a small pseudo-random coupling
/// (diagonally dominant, so every eigenvalue has a negative real part by Gershgorin).
fn dense_model(n: usize) -> Value {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        -(1.0 + i as f64 / n as f64)
                    } else {
                        0.5 * next() / n as f64
                    }
                })
                .collect()
        })
        .collect();
    let b: Vec<Vec<f64>> = (0..n).map(|_| (0..4).map(|_| next()).collect()).collect();
    let c: Vec<Vec<f64>> = (0..4).map(|_| (0..n).map(|_| next()).collect()).collect();
    json!({"name": "dense", "time": "continuous", "A": a, "B": b, "C": c,
           "D": vec![vec![0.0; 4]; 4]})
}

/// GET /healthz on one keep-alive connection from a plain thread, every 10 ms while `run`
/// holds; returns each round trip.
fn probe_health(address: String, run: Arc<AtomicBool>) -> Vec<Duration> {
    let stream = TcpStream::connect(&address).expect("connect");
    stream.set_nodelay(true).ok();
    stream.set_read_timeout(Some(Duration::from_secs(30))).ok();
    let mut reader = BufReader::new(stream.try_clone().expect("clone"));
    let mut writer = stream;
    let mut samples = Vec::new();
    while run.load(Ordering::SeqCst) {
        let started = Instant::now();
        writer
            .write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            .expect("write");
        let mut length = 0usize;
        let mut content_type = None;
        let mut line = String::new();
        reader.read_line(&mut line).expect("status line");
        assert!(line.starts_with("HTTP/1.1 200"), "{line}");
        loop {
            line.clear();
            reader.read_line(&mut line).expect("header");
            if line == "\r\n" {
                break;
            }
            let lower = line.to_ascii_lowercase();
            if let Some(v) = lower.strip_prefix("content-length:") {
                length = v.trim().parse().expect("length");
            }
            if let Some(v) = lower.strip_prefix("content-type:") {
                content_type = Some(v.trim().to_string());
            }
        }
        let mut body = vec![0; length];
        reader.read_exact(&mut body).expect("body");
        samples.push(started.elapsed());
        // after the clock: the answer against the OpenAPI document (support::conformance)
        let ct = content_type.as_deref();
        if let Err(problem) = conformance::check("GET", "/healthz", 200, ct, &body) {
            panic!("GET /healthz answered what the OpenAPI document does not describe: {problem}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    samples
}

fn percentile(samples: &mut [Duration], p: f64) -> Duration {
    samples.sort();
    let index = ((samples.len() as f64 * p).ceil() as usize).clamp(1, samples.len()) - 1;
    samples[index]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn heavy_evaluations_do_not_delay_health_checks_or_stop_jobs() {
    let server = Server::start(&[]);
    let model = server.import_model(&dense_model(STATES)).await;
    let frequencies: Vec<f64> = (0..POINTS).map(|k| 0.01 * (k + 1) as f64).collect();
    let request = serde_json::to_vec(&json!({ "frequencies": frequencies })).unwrap();
    // warm: the instance is built once, before the clock starts
    let r = server
        .post_raw(
            &format!("/v1/models/{model}/evaluate"),
            "application/json",
            request.clone(),
        )
        .await;
    assert_eq!(r.status(), 200);

    let run = Arc::new(AtomicBool::new(true));
    let served = Arc::new(AtomicU64::new(0));
    let probe = std::thread::spawn({
        let (address, run) = (
            server.base.trim_start_matches("http://").to_string(),
            run.clone(),
        );
        move || probe_health(address, run)
    });
    let mut clients = tokio::task::JoinSet::new();
    let path = format!("/v1/models/{model}/evaluate");
    let url = server.url(&path);
    for _ in 0..CLIENTS {
        let (client, url, body) = (server.client.clone(), url.clone(), request.clone());
        let path = path.clone();
        let (run, served) = (run.clone(), served.clone());
        clients.spawn(async move {
            while run.load(Ordering::SeqCst) {
                let r = client
                    .post(&url)
                    .header("content-type", "application/json")
                    .body(body.clone())
                    .send()
                    .await
                    .expect("evaluate");
                // the 200s and the 503s of the overloaded pool, against the document
                let r = conformance::checked("POST", &path, r).await;
                let status = r.status();
                let _ = r.bytes().await;
                assert!(status == 200 || status == 503, "{status}");
                served.fetch_add(1, Ordering::SeqCst);
            }
        });
    }

    // a job submitted while the hammer runs
    let dataset = server.create_dataset(&read_data("theodorsen.json")).await;
    let job = server.create_job(&dataset, json!({"order": 6})).await;
    tokio::time::sleep(HAMMER).await;
    let during = server.get_json(&format!("/v1/jobs/{job}")).await;
    run.store(false, Ordering::SeqCst);
    while let Some(done) = clients.join_next().await {
        done.unwrap();
    }
    let mut samples = probe.join().unwrap();
    let finished = server
        .wait_job(&job, Some("succeeded"), Duration::from_secs(300))
        .await;

    let p50 = percentile(&mut samples, 0.50);
    let p99 = percentile(&mut samples, 0.99);
    let max = *samples.last().unwrap();
    let evaluations = served.load(Ordering::SeqCst);
    eprintln!(
        "healthz: {} probes, p50 {p50:?}, p99 {p99:?}, max {max:?}; {evaluations} evaluations of \
         {POINTS} points on {STATES} states by {CLIENTS} clients in {HAMMER:?}; the job was \
         {} at {:.2} after the hammer",
        samples.len(),
        during["status"],
        during["progress"].as_f64().unwrap_or(0.0)
    );
    assert!(samples.len() >= 200, "{} probes", samples.len());
    assert!(evaluations >= CLIENTS as u64, "the hammer ran");
    // the job made progress during the hammer and finished
    assert!(
        during["status"] == "succeeded" || during["progress"].as_f64().unwrap_or(0.0) > 0.0,
        "{during}"
    );
    assert_eq!(finished["status"], "succeeded");
}
