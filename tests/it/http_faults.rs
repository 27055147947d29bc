//! Failure paths of the job queue: a killed process, cancellation, a panicking engine, a
//! full queue, and a graceful shutdown.

use std::time::{Duration, Instant};

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

const MINUTE: Duration = Duration::from_secs(60);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn killed_process_job_is_claimed_again_and_succeeds() {
    let mut server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_JOBS__LEASE_SECONDS", "1"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "1500"),
    ]);
    let dataset_id = server.create_dataset(&siso_dataset("restart")).await;
    let job_id = server.create_job(&dataset_id, json!({})).await;
    let running = server.wait_job(&job_id, Some("running"), MINUTE).await;
    assert_eq!(running["attempts"], 1);

    server.kill();
    // the slow checkpoints kept the job running until the kill; the rerun need not wait
    server.set_env("AEROROM_TEST_CHECKPOINT_DELAY_MS", "0");
    server.restart();
    // The dead process's lease expires within a second; the new process claims it again.
    let job = server.wait_job(&job_id, None, MINUTE).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 2);
    let model_id = job["model_id"].as_str().unwrap();
    server.get_json(&format!("/v1/models/{model_id}")).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_dying_every_time_fails_after_the_attempt_limit() {
    let mut server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_JOBS__LEASE_SECONDS", "1"),
        ("AEROROM_JOBS__MAX_ATTEMPTS", "2"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "60000"),
    ]);
    let dataset_id = server.create_dataset(&siso_dataset("doomed")).await;
    let job_id = server.create_job(&dataset_id, json!({})).await;
    for attempt in 1..=2 {
        let deadline = Instant::now() + MINUTE;
        loop {
            let job = server.get_json(&format!("/v1/jobs/{job_id}")).await;
            if job["status"] == "running" && job["attempts"] == attempt {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "attempt {attempt} never ran: {job}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        server.kill();
        server.restart();
    }
    let job = server.wait_job(&job_id, None, MINUTE).await;
    assert_eq!(job["status"], "failed", "{job}");
    assert_eq!(job["error"]["title"], "attempts exhausted");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_queued_and_running_jobs() {
    let server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "2000"),
    ]);
    let dataset_id = server.create_dataset(&siso_dataset("cancel")).await;
    let running = server.create_job(&dataset_id, json!({})).await;
    server.wait_job(&running, Some("running"), MINUTE).await;
    let queued = server.create_job(&dataset_id, json!({})).await;

    // While jobs use it, the dataset cannot be deleted.
    let r = server.delete(&format!("/v1/datasets/{dataset_id}")).await;
    assert_problem(r, 409, None).await;

    // A queued job is cancelled at once.
    let r = server.delete(&format!("/v1/jobs/{queued}")).await;
    assert_eq!(r.status(), 200);
    let job: Value = r.json().await.unwrap();
    assert_eq!(job["status"], "cancelled");
    assert!(job["finished_at"].is_string());

    // A running one stops at the engine's next checkpoint, long before its 12 s of work.
    let started = Instant::now();
    let r = server.delete(&format!("/v1/jobs/{running}")).await;
    assert_eq!(r.status(), 202);
    let job = server.wait_job(&running, None, MINUTE).await;
    assert_eq!(job["status"], "cancelled", "{job}");
    assert!(started.elapsed() < Duration::from_secs(10));
    assert_eq!(job["model_id"], Value::Null);

    // Cancelling a finished job is a conflict; the dataset is free again.
    assert_problem(
        server.delete(&format!("/v1/jobs/{running}")).await,
        409,
        None,
    )
    .await;
    let listed = server.get_json("/v1/jobs?status=cancelled").await;
    assert_eq!(listed["items"].as_array().unwrap().len(), 2);
    assert_eq!(
        server
            .delete(&format!("/v1/datasets/{dataset_id}"))
            .await
            .status(),
        204
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_job_fails_and_the_next_one_succeeds() {
    let server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_TEST_PANIC_DATASET_NAME", "boom"),
    ]);
    let bad = server.create_dataset(&siso_dataset("boom")).await;
    let good = server.create_dataset(&siso_dataset("fine")).await;
    let bad_job = server.create_job(&bad, json!({})).await;
    let good_job = server.create_job(&good, json!({})).await;

    let job = server.wait_job(&bad_job, None, MINUTE).await;
    assert_eq!(job["status"], "failed", "{job}");
    assert_eq!(job["error"]["title"], "internal error");
    let detail = job["error"]["detail"].as_str().unwrap();
    assert!(detail.contains("panicked"), "{detail}");
    // the panic's own text (which may quote source paths) stays in the server's log
    assert!(
        !detail.contains("AEROROM_TEST_PANIC_DATASET_NAME"),
        "{detail}"
    );
    assert!(server.log().contains("AEROROM_TEST_PANIC_DATASET_NAME"));

    let job = server.wait_job(&good_job, None, MINUTE).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(server.get("/healthz").await.status(), 200);
    assert_eq!(server.get("/readyz").await.status(), 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_answers_429_and_stores_nothing() {
    let server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_JOBS__QUEUE_LENGTH", "2"),
        ("AEROROM_JOBS__RETRY_AFTER_SECONDS", "7"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "30000"),
    ]);
    let dataset_id = server.create_dataset(&siso_dataset("queue")).await;
    let first = server.create_job(&dataset_id, json!({})).await;
    server.wait_job(&first, Some("running"), MINUTE).await;
    server.create_job(&dataset_id, json!({})).await;
    server.create_job(&dataset_id, json!({})).await;
    assert_eq!(server.metric("aerorom_queue_depth").await, 2.0);

    let before = server.stored().await;
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id}),
        )
        .await;
    assert_eq!(
        r.headers().get("retry-after").and_then(|v| v.to_str().ok()),
        Some("7")
    );
    assert_problem(r, 429, None).await;
    assert_eq!(server.stored().await, before);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_releases_a_running_job_that_outlives_the_grace_period() {
    let mut server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "3000"),
        ("AEROROM_SERVER__SHUTDOWN_GRACE_SECONDS", "0.5"),
    ]);
    let dataset_id = server.create_dataset(&siso_dataset("graceful")).await;
    let job_id = server.create_job(&dataset_id, json!({})).await;
    server.wait_job(&job_id, Some("running"), MINUTE).await;

    let took = server.terminate();
    assert!(took < Duration::from_secs(10), "shutdown took {took:?}");
    assert!(server.log().contains("lease released"), "{}", server.log());

    // Released, not abandoned: the next start runs it at once (without the slow checkpoints
    // that kept it running past the grace period), and the interrupted attempt does not count.
    server.set_env("AEROROM_TEST_CHECKPOINT_DELAY_MS", "0");
    server.restart();
    let job = server.wait_job(&job_id, None, MINUTE).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 1);
}

/// An idle instance behind a load balancer: after SIGTERM it keeps serving for the drain
/// period, /readyz answering 503 so that health checks take it out of rotation, then exits.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_keeps_an_idle_instance_listening_for_the_drain_period() {
    let mut server = Server::start(&[("AEROROM_SERVER__DRAIN_SECONDS", "2")]);
    assert_eq!(server.get("/readyz").await.status(), 200);
    let signalled = std::time::Instant::now();
    let ok = std::process::Command::new("kill")
        .args(["-TERM", &server.pid().to_string()])
        .status()
        .expect("kill")
        .success();
    assert!(ok);
    let mut not_ready = 0;
    while signalled.elapsed() < Duration::from_millis(1500) {
        match server.get("/readyz").await.status().as_u16() {
            503 => not_ready += 1,
            200 => {}
            other => panic!("/readyz answered {other} while draining"),
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(not_ready > 0, "/readyz never said 503");
    assert_eq!(server.get("/healthz").await.status(), 200);
    server.terminate();
    assert!(
        signalled.elapsed() >= Duration::from_secs(2),
        "stopped after {:?}",
        signalled.elapsed()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_lets_a_short_job_finish() {
    let mut server = Server::start(&[
        ("AEROROM_JOBS__WORKERS", "1"),
        ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "500"),
        ("AEROROM_SERVER__SHUTDOWN_GRACE_SECONDS", "20"),
    ]);
    let dataset_id = server.create_dataset(&siso_dataset("short")).await;
    let job_id = server.create_job(&dataset_id, json!({})).await;
    server.wait_job(&job_id, Some("running"), MINUTE).await;
    server.terminate();
    server.restart();
    let job = server.get_json(&format!("/v1/jobs/{job_id}")).await;
    assert_eq!(job["status"], "succeeded", "{job}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_over_its_time_limit_fails() {
    // a real job of many seconds (a 6000 × 4000 block pencil), no test hook: the limit is
    // enforced by the engine's own checkpoints
    let server = Server::start(&[("AEROROM_JOBS__TIME_LIMIT_SECONDS", "0.5")]);
    let dataset_id = server.create_dataset(&delayed_dataset(2000)).await;
    let job_id = server
        .create_job(
            &dataset_id,
            json!({"tangential": "block", "tolerance": 1e-8}),
        )
        .await;
    let job = server.wait_job(&job_id, None, MINUTE).await;
    assert_eq!(job["status"], "failed", "{job}");
    assert_eq!(job["error"]["title"], "time limit exceeded");
    assert_eq!(server.metric("aerorom_workers_busy").await, 0.0);
}
