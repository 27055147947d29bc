//! Jobs show the engine's current stage beside their progress (issue 13 item 4): a realize job
//! slowed down at its checkpoints (test hook) is seen in the stages the engine names, in the
//! order it runs them, and shows none once it has ended.

use crate::support;

use std::time::{Duration, Instant};

use serde_json::json;

use crate::support::server::Server;

/// The realize stages of src/numerics/realization/loewner_realization.rs, in the order they run.
const REALIZE_STAGES: [&str; 4] = ["pencil", "singular values", "ODE form", "quality"];

#[tokio::test]
async fn a_running_job_names_its_stage() {
    let server = Server::start(&[
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "400"),
        ("AEROROM_JOBS__LEASE_SECONDS", "2"),
    ]);
    let dataset = server
        .create_dataset(&support::siso_dataset("staged"))
        .await;
    let job = server.create_job(&dataset, json!({})).await;
    let queued = server.get_json(&format!("/v1/jobs/{job}")).await;
    assert!(
        queued["stage"].is_null() || queued["status"] != "queued",
        "{queued}"
    );
    let mut seen: Vec<String> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    let last = loop {
        let j = server.get_json(&format!("/v1/jobs/{job}")).await;
        if j["status"] == "running" {
            if let Some(stage) = j["stage"].as_str() {
                if seen.last().map(String::as_str) != Some(stage) {
                    seen.push(stage.to_string());
                }
            }
        }
        if matches!(
            j["status"].as_str(),
            Some("succeeded" | "failed" | "cancelled")
        ) {
            break j;
        }
        assert!(Instant::now() < deadline, "job still {}", j["status"]);
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(last["status"], "succeeded", "{last}");
    assert!(last["stage"].is_null(), "an ended job has no stage: {last}");
    assert!(!seen.is_empty(), "no stage seen while the job ran");
    let order: Vec<usize> = seen
        .iter()
        .map(|s| {
            REALIZE_STAGES
                .iter()
                .position(|r| r == s)
                .unwrap_or_else(|| panic!("unknown stage {s:?}"))
        })
        .collect();
    assert!(
        order.windows(2).all(|w| w[0] < w[1]),
        "stages out of order: {seen:?}"
    );
}
