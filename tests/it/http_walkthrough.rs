//! The README walk-through against the real server: random40.json → realize job → state
//! space → evaluation, checked against the test's own dense evaluation of the matrices.

use std::time::Duration;

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

fn evaluate_dense(ss: &Value, unit: &str, freqs: &[f64]) -> Vec<Vec<Vec<C>>> {
    freqs
        .iter()
        .map(|&f| dense_response(ss, sample_point(unit, f)))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn random40_walkthrough() {
    let server = Server::start(&[]);
    let dataset = read_data("random40.json");

    let r = server.post("/v1/datasets", &dataset).await;
    assert_eq!(r.status(), 201);
    let location = r.headers()["location"].to_str().unwrap().to_string();
    let summary: Value = r.json().await.unwrap();
    let dataset_id = summary["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/datasets/{dataset_id}"));
    assert_eq!(summary["n_inputs"], 11);
    assert_eq!(summary["n_outputs"], 7);
    assert_eq!(summary["n_frequencies"], 200);
    assert_eq!(summary["frequency_unit"], "hz");
    assert_eq!(summary["parameter"], Value::Null);
    assert_eq!(summary["mach"], Value::Null);
    assert_eq!(server.get_json(&location).await, summary);

    // The dataset comes back as posted.
    let posted = server.get_json(&format!("{location}/data")).await;
    assert_eq!(posted, dataset);

    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id}),
        )
        .await;
    assert_eq!(r.status(), 202);
    let job_location = r.headers()["location"].to_str().unwrap().to_string();
    let job: Value = r.json().await.unwrap();
    assert_eq!(
        job_location,
        format!("/v1/jobs/{}", job["id"].as_str().unwrap())
    );
    assert_eq!(job["status"], "queued");
    assert_eq!(job["kind"], "realize");
    // Resolved options: the defaults of API.md filled in.
    assert_eq!(job["options"]["method"], "loewner");
    assert_eq!(job["options"]["tolerance"], 1e-8);

    let id = job["id"].as_str().unwrap();
    let job = server.wait_job(id, None, Duration::from_secs(300)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["progress"], 1.0);
    for key in ["created_at", "started_at", "finished_at"] {
        assert!(
            job[key].as_str().is_some_and(|t| t.ends_with('Z')),
            "{key}: {job}"
        );
    }
    let model_id = job["model_id"].as_str().unwrap().to_string();

    let model = server.get_json(&format!("/v1/models/{model_id}")).await;
    assert_eq!(model["kind"], "state_space");
    assert_eq!(model["source"]["job_id"], id);
    assert_eq!(model["source"]["dataset_id"], dataset_id.as_str());
    assert_eq!(model["n_inputs"], 11);
    assert_eq!(model["n_outputs"], 7);
    let engine_error = model["quality"]["normalized_error"].as_f64().unwrap();

    let ss = server
        .get_json(&format!("/v1/models/{model_id}/state-space"))
        .await;
    assert_eq!(ss["model_id"], model_id.as_str());
    assert_eq!(ss["order"], model["order"]);
    assert_eq!(matrix(&ss["A"]).len() as u64, ss["order"].as_u64().unwrap());

    // At the dataset's frequencies and at 1000 others.
    let data_freqs: Vec<f64> = serde_json::from_value(dataset["frequencies"].clone()).unwrap();
    let other: Vec<f64> = (0..1000)
        .map(|k| 0.0123 + 12.0 * f64::from(k) / 1000.0)
        .collect();
    for freqs in [&data_freqs, &other] {
        let r = server
            .post(
                &format!("/v1/models/{model_id}/evaluate"),
                &json!({"frequencies": freqs}),
            )
            .await;
        assert_eq!(r.status(), 200);
        let ev: Value = r.json().await.unwrap();
        assert_eq!(ev["frequency_unit"], "hz");
        let got = response(&ev["re"], &ev["im"]);
        let mine = evaluate_dense(&ss, "hz", freqs);
        let rel = max_relative_difference(&got, &mine);
        assert!(rel <= 1e-10, "service vs dense evaluation: {rel:e}");
    }

    // The error against the data, computed here from the returned matrices (dense
    // elimination, not the service's evaluator), is the one the model reports.
    let sample = &dataset["samples"][0];
    let reference = response(&sample["re"], &sample["im"]);
    let error = normalized_error(&reference, &evaluate_dense(&ss, "hz", &data_freqs));
    assert!(
        (error - engine_error).abs() <= 1e-9_f64.max(1e-3 * engine_error),
        "error {error:e} vs quality.normalized_error {engine_error:e}"
    );
    println!(
        "normalized error {error:e} (engine: {engine_error:e}), order {}",
        model["order"]
    );
    // Rational data of degree 40: reproduced to near machine precision (data README).
    assert!(error < 1e-6, "normalized error {error:e}");
}
