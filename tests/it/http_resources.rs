//! Resources and plumbing: paging, deletes, imported models, health, readiness, request
//! ids, metrics, persistence across a restart.

use std::collections::HashSet;
use std::time::Duration;

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn datasets_page_newest_first_and_persist() {
    let mut server = Server::start(&[]);
    let mut ids = Vec::new();
    for k in 0..7 {
        ids.push(server.create_dataset(&siso_dataset(&format!("d{k}"))).await);
    }
    let mut seen = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let path = match &cursor {
            Some(c) => format!("/v1/datasets?limit=3&cursor={c}"),
            None => "/v1/datasets?limit=3".to_string(),
        };
        let page = server.get_json(&path).await;
        let items = page["items"].as_array().unwrap();
        assert!(items.len() <= 3);
        seen.extend(items.iter().map(|d| d["id"].as_str().unwrap().to_string()));
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    ids.reverse();
    assert_eq!(seen, ids, "newest first, every item once");

    let summary = server.get_json(&format!("/v1/datasets/{}", ids[0])).await;
    for key in [
        "id",
        "name",
        "description",
        "n_inputs",
        "n_outputs",
        "n_frequencies",
        "frequency_unit",
        "parameter",
        "mach",
        "created_at",
        "size_bytes",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}: {summary}");
    }
    let posted = serde_json::to_vec(&siso_dataset("d6")).unwrap();
    assert_eq!(summary["size_bytes"], posted.len() as u64);

    // Everything survives a restart.
    server.terminate();
    server.restart();
    assert_eq!(
        server.get_json(&format!("/v1/datasets/{}", ids[0])).await,
        summary
    );
    assert_eq!(
        server
            .delete(&format!("/v1/datasets/{}", ids[0]))
            .await
            .status(),
        204
    );
    assert_problem(
        server.get(&format!("/v1/datasets/{}", ids[0])).await,
        404,
        None,
    )
    .await;
    let all = server.get_json("/v1/datasets").await;
    assert_eq!(all["items"].as_array().unwrap().len(), 6);
    assert_eq!(all["next_cursor"], Value::Null);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn imported_model_lifecycle() {
    let server = Server::start(&[]);
    let controller = read_data("controller8.json");
    let r = server.post("/v1/models", &controller).await;
    assert_eq!(r.status(), 201);
    let location = r.headers()["location"].to_str().unwrap().to_string();
    let summary: Value = r.json().await.unwrap();
    let id = summary["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/models/{id}"));
    assert_eq!(summary["kind"], "state_space");
    assert_eq!(summary["order"], 8);
    assert_eq!(summary["source"], Value::Null);
    assert_eq!(summary["mach_range"], Value::Null);
    assert_eq!(server.get_json(&location).await, summary);

    let listed = server.get_json("/v1/models").await;
    assert_eq!(listed["items"][0]["id"], id.as_str());

    // The realization is the imported one, its response the matrices' own.
    let ss = server.get_json(&format!("{location}/state-space")).await;
    assert_eq!(ss["mach"], Value::Null);
    let freqs: Vec<f64> = (0..50).map(|k| 0.5 + f64::from(k)).collect();
    let ev: Value = server
        .post(
            &format!("{location}/evaluate"),
            &json!({"frequencies": freqs}),
        )
        .await
        .json()
        .await
        .unwrap();
    let mine: Vec<_> = freqs
        .iter()
        .map(|&w| dense_response(&controller, sample_point("rad/s", w)))
        .collect();
    let rel = max_relative_difference(&response(&ev["re"], &ev["im"]), &mine);
    assert!(rel <= 1e-10, "{rel:e}");

    // rad/s ↔ hz converts.
    let hz: Vec<f64> = freqs.iter().map(|w| w / std::f64::consts::TAU).collect();
    let ev_hz: Value = server
        .post(
            &format!("{location}/evaluate"),
            &json!({"frequencies": hz, "frequency_unit": "hz"}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(ev_hz["frequency_unit"], "hz");
    let rel = max_relative_difference(&response(&ev_hz["re"], &ev_hz["im"]), &mine);
    assert!(rel <= 1e-10, "{rel:e}");

    assert_eq!(server.delete(&location).await.status(), 204);
    assert_problem(
        server.get(&format!("{location}/state-space")).await,
        404,
        None,
    )
    .await;
    assert_problem(server.delete(&location).await, 404, None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_readiness_request_ids_and_metrics() {
    let server = Server::start(&[]);
    let r = server.get("/healthz").await;
    assert_eq!(r.status(), 200);
    let first_id = r.headers()["x-request-id"].to_str().unwrap().to_string();
    assert_eq!(r.json::<Value>().await.unwrap(), json!({"status": "ok"}));
    assert_eq!(server.get("/readyz").await.status(), 200);

    // Request ids are unique, and a client's own is echoed.
    let mut ids = HashSet::new();
    for _ in 0..5 {
        let r = server.get("/healthz").await;
        ids.insert(r.headers()["x-request-id"].to_str().unwrap().to_string());
    }
    assert_eq!(ids.len(), 5);
    assert!(!ids.contains(&first_id));
    let r = server
        .client
        .get(server.url("/healthz"))
        .header("x-request-id", "trace-me-42")
        .send()
        .await
        .unwrap();
    let r = crate::support::conformance::checked("GET", "/healthz", r).await;
    assert_eq!(r.headers()["x-request-id"], "trace-me-42");
    // Errors carry one too.
    assert!(server
        .get("/v1/jobs/none")
        .await
        .headers()
        .contains_key("x-request-id"));

    let r = server.get("/metrics").await;
    assert_eq!(r.status(), 200);
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/plain"));
    let text = r.text().await.unwrap();
    for series in [
        "aerorom_http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"}",
        "aerorom_http_requests_total{route=\"/v1/jobs/{id}\",method=\"GET\",status=\"404\"}",
        "aerorom_http_request_duration_seconds_bucket{route=\"/healthz\",le=\"+Inf\"}",
        "aerorom_http_request_duration_seconds_count{route=\"/healthz\"}",
        "aerorom_jobs{kind=\"realize\",state=\"queued\"}",
        "aerorom_jobs{kind=\"realize\",state=\"succeeded\"}",
        "aerorom_queue_depth",
        "aerorom_workers",
        "aerorom_workers_busy",
        "aerorom_worker_utilization",
        "aerorom_model_cache_hits_total",
        "aerorom_model_cache_misses_total",
        "aerorom_model_cache_entries",
    ] {
        assert!(
            metric_value(&text, series).is_some(),
            "missing {series}:\n{text}"
        );
    }
    assert_eq!(
        metric_value(
            &text,
            "aerorom_http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"}"
        ),
        Some(7.0)
    );

    // The docs page is self-contained: no external script, style or font.
    let r = server.get("/docs").await;
    assert_eq!(r.status(), 200);
    let html = r.text().await.unwrap();
    assert!(html.contains("/openapi.json"));
    assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("src="));

    // a method the document does not give for the path: not its to describe, so the raw
    // client is not checked against it (support::conformance skips it anyway)
    assert_problem(
        server
            .client
            .put(server.url("/healthz"))
            .send()
            .await
            .unwrap(),
        405,
        None,
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_listing_filters_by_status() {
    let server = Server::start(&[("AEROROM_JOBS__WORKERS", "1")]);
    let dataset_id = server.create_dataset(&siso_dataset("list")).await;
    let a = server
        .create_job(&dataset_id, json!({"tolerance": 1e-6}))
        .await;
    let job = server.wait_job(&a, None, Duration::from_secs(120)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["options"]["tolerance"], 1e-6);
    let succeeded = server.get_json("/v1/jobs?status=succeeded").await;
    assert_eq!(succeeded["items"][0]["id"], a.as_str());
    let queued = server.get_json("/v1/jobs?status=queued&limit=5").await;
    assert_eq!(queued["items"], json!([]));
    // A finished job's dataset can be deleted; the job keeps naming it.
    assert_eq!(
        server
            .delete(&format!("/v1/datasets/{dataset_id}"))
            .await
            .status(),
        204
    );
    let job = server.get_json(&format!("/v1/jobs/{a}")).await;
    assert_eq!(job["dataset_id"], dataset_id.as_str());
}

#[test]
fn no_configuration_creates_the_sqlite_store_under_data() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_aerorom"));
    for (k, _) in std::env::vars().filter(|(k, _)| k.starts_with("AEROROM_")) {
        cmd.env_remove(k);
    }
    // Only the port is changed (8080 may be taken); the store is the default one.
    let mut child = cmd
        .args(["serve"])
        .env("AEROROM_LISTEN", "127.0.0.1:0")
        .current_dir(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    assert!(line.starts_with("listening on 127.0.0.1:"), "{line:?}");
    assert!(dir.path().join("data/aerorom.db").is_file());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn config_file_then_environment_and_json_logs() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("aerorom.toml");
    std::fs::write(
        &config,
        "[jobs]\nworkers = 3\nqueue_length = 9\n[cache]\ncapacity = 5\n[log]\nformat = \"text\"\n",
    )
    .unwrap();
    let server = Server::start_with_args(
        &[
            ("AEROROM_JOBS__WORKERS", "4"),
            ("AEROROM_LOG__FORMAT", "json"),
        ],
        &["--config", config.to_str().unwrap()],
    );
    // The environment wins over the file, the file over the defaults.
    assert_eq!(server.metric("aerorom_workers").await, 4.0);

    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .header("x-request-id", "log-me-7")
        .send()
        .await
        .unwrap();
    let r = crate::support::conformance::checked("GET", "/v1/datasets", r).await;
    assert_eq!(r.status(), 200);
    let dataset_id = server.create_dataset(&siso_dataset("logs")).await;
    let job_id = server.create_job(&dataset_id, json!({})).await;
    server
        .wait_job(&job_id, None, Duration::from_secs(120))
        .await;

    let log = server.log_once_it_holds(&job_id, Duration::from_secs(10));
    let lines: Vec<Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|_| panic!("not a JSON log line: {l}")))
        .collect();
    let mentions = |needle: &str| lines.iter().any(|l| l.to_string().contains(needle));
    assert!(
        mentions("log-me-7"),
        "no request span with the request id:\n{log}"
    );
    assert!(mentions(&job_id), "no job span with the job id:\n{log}");
}
