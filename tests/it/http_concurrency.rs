//! 50 clients at once on state-space and evaluate requests while two real realize jobs keep
//! both workers' cores busy: every response is right (checked against a dense evaluation done
//! here), each client reads its own model so that no answer comes from the instance cache of
//! another, and no request waits for a job — the jobs are still running when the burst ends.
//! The jobs are then cancelled and stop at the engine's own checkpoints (no test hook slows
//! them).

use std::sync::Arc;
use std::time::Duration;

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

const CLIENTS: usize = 50;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn fifty_clients_while_two_jobs_run() {
    let server = Arc::new(Server::start(&[("AEROROM_JOBS__WORKERS", "2")]));
    let controller = read_data("controller8.json");
    let mut model_ids = Vec::new();
    for client in 0..CLIENTS {
        let mut model = controller.clone();
        model["name"] = json!(format!("controller {client}"));
        let r = server.post("/v1/models", &model).await;
        assert_eq!(r.status(), 201);
        let id = r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        model_ids.push(id);
    }
    let freqs: Vec<f64> = (1..=100).map(|k| 0.6 * f64::from(k)).collect();
    let request = json!({"frequencies": freqs});
    let expected = Arc::new(
        freqs
            .iter()
            .map(|&w| dense_response(&controller, sample_point("rad/s", w)))
            .collect::<Vec<_>>(),
    );

    let dataset_id = server.create_dataset(&delayed_dataset(1200)).await;
    let options = json!({"tangential": "block", "tolerance": 1e-8});
    let jobs = [
        server.create_job(&dataset_id, options.clone()).await,
        server.create_job(&dataset_id, options).await,
    ];
    for id in &jobs {
        server
            .wait_job(id, Some("running"), Duration::from_secs(60))
            .await;
    }

    let mut tasks = Vec::new();
    for model_id in model_ids {
        let server = server.clone();
        let (request, expected) = (request.clone(), expected.clone());
        tasks.push(tokio::spawn(async move {
            // the first request of each model computes its instance: nothing is cached yet
            let ss = server
                .get_json(&format!("/v1/models/{model_id}/state-space"))
                .await;
            for (k, &w) in freqs_head().iter().enumerate() {
                let h = dense_response(&ss, sample_point("rad/s", w));
                let rel = max_relative_difference(&[h], &expected[k..=k]);
                assert!(rel <= 1e-10, "state space vs the imported one: {rel:e}");
            }
            for _ in 0..3 {
                let r = server
                    .post(&format!("/v1/models/{model_id}/evaluate"), &request)
                    .await;
                assert_eq!(r.status(), 200);
                let ev: Value = r.json().await.unwrap();
                let got = response(&ev["re"], &ev["im"]);
                let rel = max_relative_difference(&got, &expected);
                assert!(rel <= 1e-10, "evaluate vs dense: {rel:e}");
            }
        }));
    }
    for t in tasks {
        t.await.expect("client task");
    }

    // The jobs were still running after the whole burst: no request waited for one.
    for id in &jobs {
        let job = server.get_json(&format!("/v1/jobs/{id}")).await;
        assert_eq!(job["status"], "running", "{job}");
    }
    assert_eq!(server.metric("aerorom_workers_busy").await, 2.0);
    // Cancelled, they stop at the engine's checkpoints inside the SVD and pencil loops.
    for id in &jobs {
        assert_eq!(server.delete(&format!("/v1/jobs/{id}")).await.status(), 202);
    }
    for id in &jobs {
        let job = server.wait_job(id, None, Duration::from_secs(120)).await;
        assert_eq!(job["status"], "cancelled", "{job}");
    }
    assert_eq!(server.metric("aerorom_workers_busy").await, 0.0);
}

/// The first frequencies of the evaluate request.
fn freqs_head() -> Vec<f64> {
    (1..=5).map(|k| 0.6 * f64::from(k)).collect()
}
