//! 50 clients at once on state-space and evaluate requests while two jobs run: every
//! response is correct and none waits for the jobs.

mod support;

use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use support::server::*;
use support::*;

const CLIENTS: usize = 50;
/// Each job reports progress 6 times: about 8 s each.
const JOB_MS: u64 = 1300;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn fifty_clients_while_two_jobs_run() {
    let delay = JOB_MS.to_string();
    let server = Arc::new(Server::start(&[
        ("AEROROM_JOBS__WORKERS", "2"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", &delay),
    ]));
    let r = server
        .post("/v1/models", &read_data("controller8.json"))
        .await;
    assert_eq!(r.status(), 201);
    let model_id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let ss_path = format!("/v1/models/{model_id}/state-space");
    let ev_path = format!("/v1/models/{model_id}/evaluate");
    let freqs: Vec<f64> = (1..=100).map(|k| 0.6 * f64::from(k)).collect();
    let request = json!({"frequencies": freqs});
    let expected_ss = server.get_json(&ss_path).await;
    let expected_ev: Value = server.post(&ev_path, &request).await.json().await.unwrap();
    let mine: Vec<_> = freqs
        .iter()
        .map(|&w| dense_response(&expected_ss, sample_point("rad/s", w)))
        .collect();
    let rel = max_relative_difference(&response(&expected_ev["re"], &expected_ev["im"]), &mine);
    assert!(rel <= 1e-10, "evaluate vs dense: {rel:e}");

    let dataset_id = server.create_dataset(&siso_dataset("busy")).await;
    let jobs = [
        server.create_job(&dataset_id, json!({})).await,
        server.create_job(&dataset_id, json!({})).await,
    ];
    for id in &jobs {
        server
            .wait_job(id, Some("running"), Duration::from_secs(30))
            .await;
    }
    let burst_started = Instant::now();

    let mut tasks = Vec::new();
    for client in 0..CLIENTS {
        let server = server.clone();
        let (ss_path, ev_path, request) = (ss_path.clone(), ev_path.clone(), request.clone());
        let (expected_ss, expected_ev) = (expected_ss.clone(), expected_ev.clone());
        tasks.push(tokio::spawn(async move {
            let mut slowest = Duration::ZERO;
            for round in 0..4 {
                let started = Instant::now();
                if (client + round) % 2 == 0 {
                    assert_eq!(server.get_json(&ss_path).await, expected_ss);
                } else {
                    let r = server.post(&ev_path, &request).await;
                    assert_eq!(r.status(), 200);
                    assert_eq!(r.json::<Value>().await.unwrap(), expected_ev);
                }
                slowest = slowest.max(started.elapsed());
            }
            slowest
        }));
    }
    let mut slowest = Duration::ZERO;
    for t in tasks {
        slowest = slowest.max(t.await.expect("client task"));
    }
    let burst = burst_started.elapsed();

    // The jobs were still running through the whole burst, so no request waited for one.
    assert!(
        burst < Duration::from_millis(JOB_MS / 2),
        "burst took {burst:?}"
    );
    assert!(
        slowest < Duration::from_secs(3),
        "slowest request {slowest:?}"
    );
    for id in &jobs {
        let job = server.get_json(&format!("/v1/jobs/{id}")).await;
        assert_eq!(job["status"], "running", "{job}");
    }
    assert_eq!(server.metric("aerorom_workers_busy").await, 2.0);
    assert_eq!(server.metric("aerorom_worker_utilization").await, 1.0);
    for id in &jobs {
        let job = server.wait_job(id, None, Duration::from_secs(60)).await;
        assert_eq!(job["status"], "succeeded", "{job}");
    }
}
