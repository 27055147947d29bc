//! Discretize jobs over HTTP (issue 10): controller8 is posted, discretized on the worker at
//! h = 0.05 s, and the discrete model is served by the state-space and evaluate endpoints;
//! the evaluated response is checked against K_d(e^{iωh}) computed here from the served
//! matrices, frequencies above the Nyquist frequency are refused, and invalid jobs are 422s
//! naming the field, storing nothing.

use std::time::Duration;

use crate::support::server::{assert_problem, Server};
use crate::support::*;
use serde_json::{json, Value};

const PI: f64 = std::f64::consts::PI;

async fn post_model(server: &Server, body: &Value) -> String {
    let r = server.post("/v1/models", body).await;
    assert_eq!(r.status(), 201, "POST /v1/models");
    let v: Value = r.json().await.expect("JSON");
    v["id"].as_str().expect("id").to_string()
}

async fn discretize(server: &Server, model_id: &str, options: Value) -> reqwest::Response {
    server
        .post(
            "/v1/jobs",
            &json!({"kind": "discretize", "model_id": model_id, "options": options}),
        )
        .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn controller8_is_discretized_served_and_evaluated() {
    let server = Server::start(&[]);
    let model_id = post_model(&server, &read_data("controller8.json")).await;
    let h = 0.05;
    let r = discretize(
        &server,
        &model_id,
        json!({"sampling_time": h, "method": "zoh"}),
    )
    .await;
    assert_eq!(r.status(), 202);
    let job: Value = r.json().await.unwrap();
    assert_eq!(job["kind"], "discretize");
    assert_eq!(
        job["options"],
        json!({"sampling_time": h, "method": "zoh", "velocity": null,
               "reference_length": null, "mach": null})
    );
    let id = job["id"].as_str().unwrap().to_string();
    let job = server.wait_job(&id, None, Duration::from_secs(120)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let new_id = job["model_id"].as_str().unwrap().to_string();

    let summary = server.get_json(&format!("/v1/models/{new_id}")).await;
    assert_eq!(summary["time"], "discrete");
    assert_eq!(summary["sampling_time"], h);
    assert_eq!(summary["frequency_unit"], "rad/s");
    assert_eq!(summary["order"], 8);
    assert_eq!(summary["source"]["model_id"], model_id);
    let q = &summary["quality"];
    assert_eq!(q["discretization"]["method"], "zoh");
    let e = q["discretization"]["error"].as_f64().unwrap();
    assert!((e - 0.183).abs() < 1.5e-3, "{q}");

    let ss = server
        .get_json(&format!("/v1/models/{new_id}/state-space"))
        .await;
    assert_eq!(ss["time"], "discrete");
    assert_eq!(ss["sampling_time"], h);
    assert_eq!(ss["stable"], true);
    assert!(poles_of(&ss).iter().all(|z| z.abs() < 1.0));

    // evaluate at z = e^{iωh}, in rad/s and in Hz, up to the Nyquist frequency itself
    let nyquist = PI / h;
    let omegas = [0.5, 3.0, 20.0, 45.0, nyquist];
    let r = server
        .post(
            &format!("/v1/models/{new_id}/evaluate"),
            &json!({"frequencies": omegas}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let body: Value = r.json().await.unwrap();
    let got = response(&body["re"], &body["im"]);
    for (k, &w) in omegas.iter().enumerate() {
        let z = C::new((w * h).cos(), (w * h).sin());
        let expected = dense_response(&ss, z);
        assert!(relative_frobenius(&expected, &got[k]) < 1e-10, "ω = {w}");
    }
    let hz: Vec<f64> = omegas.iter().map(|w| w / (2.0 * PI)).collect();
    let r = server
        .post(
            &format!("/v1/models/{new_id}/evaluate"),
            &json!({"frequencies": hz, "frequency_unit": "hz"}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let body: Value = r.json().await.unwrap();
    let in_hz = response(&body["re"], &body["im"]);
    assert!(max_relative_difference(&got, &in_hz) < 1e-10);

    // above Nyquist: a 422 naming `frequencies`, in either unit
    for (f, unit) in [(nyquist * 1.01, "rad/s"), (0.51 / h, "hz")] {
        let r = server
            .post(
                &format!("/v1/models/{new_id}/evaluate"),
                &json!({"frequencies": [1.0, f], "frequency_unit": unit}),
            )
            .await;
        assert_problem(r, 422, Some("frequencies")).await;
    }

    // a discrete model cannot be discretized again
    let r = discretize(&server, &new_id, json!({"sampling_time": h})).await;
    assert_problem(r, 422, Some("model_id")).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn loewner_driven_job_over_http() {
    let server = Server::start(&[]);
    let model_id = post_model(&server, &read_data("controller8.json")).await;
    let r = discretize(&server, &model_id, json!({"sampling_time": 0.05})).await;
    assert_eq!(r.status(), 202);
    let job: Value = r.json().await.unwrap();
    assert_eq!(
        job["options"],
        json!({"sampling_time": 0.05, "method": "loewner", "points": 200, "order": null,
               "states": null, "stabilize": "mirror", "velocity": null,
               "reference_length": null, "mach": null})
    );
    let id = job["id"].as_str().unwrap().to_string();
    let job = server.wait_job(&id, None, Duration::from_secs(300)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let new_id = job["model_id"].as_str().unwrap().to_string();
    let ss = server
        .get_json(&format!("/v1/models/{new_id}/state-space"))
        .await;
    assert!(matrix(&ss["A"]).len() <= 8);
    assert!(poles_of(&ss).iter().all(|z| z.abs() < 1.0));
    let summary = server.get_json(&format!("/v1/models/{new_id}")).await;
    let q = &summary["quality"]["discretization"];
    assert!(q["error"].as_f64().unwrap() <= 0.015, "{q}");
    assert_eq!(q["loewner"]["states"], 8);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_discretize_jobs_are_422s_naming_the_field_and_store_nothing() {
    let server = Server::start(&[]);
    let model_id = post_model(&server, &read_data("controller8.json")).await;
    let mut discrete = read_data("controller8.json");
    discrete["time"] = json!("discrete");
    discrete["sampling_time"] = json!(0.05);
    let discrete_id = post_model(&server, &discrete).await;
    let mut reduced = read_data("controller8.json");
    reduced["frequency_unit"] = json!("reduced");
    let reduced_id = post_model(&server, &reduced).await;
    let before = server.stored().await;

    let cases = [
        (json!({}), "options.sampling_time"),
        (json!({"sampling_time": 0}), "options.sampling_time"),
        (json!({"sampling_time": -0.05}), "options.sampling_time"),
        (json!({"sampling_time": "0.05"}), "options.sampling_time"),
        (
            json!({"sampling_time": 0.05, "sampling": 1}),
            "options.sampling",
        ),
        (
            json!({"sampling_time": 0.05, "method": "backward"}),
            "options.method",
        ),
        (
            json!({"sampling_time": 0.05, "method": "zoh", "prewarp": 3.0}),
            "options.prewarp",
        ),
        (
            json!({"sampling_time": 0.05, "method": "tustin", "prewarp": 100.0}),
            "options.prewarp",
        ),
        (
            json!({"sampling_time": 0.05, "points": 8}),
            "options.points",
        ),
        (
            json!({"sampling_time": 0.05, "order": 40, "points": 10}),
            "options.points",
        ),
        (
            json!({"sampling_time": 0.05, "order": 4, "states": 4}),
            "options.order",
        ),
        (
            json!({"sampling_time": 0.05, "stabilize": "yes"}),
            "options.stabilize",
        ),
        (json!({"sampling_time": 0.05, "mach": 0.5}), "options.mach"),
        (
            json!({"sampling_time": 0.05, "velocity": 10.0}),
            "options.velocity",
        ),
        (json!("h = 0.05"), "options"),
    ];
    for (options, field) in cases {
        let r = discretize(&server, &model_id, options.clone()).await;
        let body = assert_problem(r, 422, Some(field)).await;
        assert!(
            body["detail"].as_str().is_some_and(|d| !d.is_empty()),
            "{options}: {body}"
        );
    }
    let r = discretize(&server, &discrete_id, json!({"sampling_time": 0.05})).await;
    let body = assert_problem(r, 422, Some("model_id")).await;
    assert!(body.to_string().contains("discrete"), "{body}");
    let r = discretize(&server, &reduced_id, json!({"sampling_time": 0.05})).await;
    let body = assert_problem(r, 422, Some("options.velocity")).await;
    assert!(body.to_string().contains("reduced"), "{body}");
    assert_eq!(
        server.stored().await,
        before,
        "a bad discretize job left something stored"
    );
}
