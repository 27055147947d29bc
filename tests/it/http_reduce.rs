//! Reduce jobs over HTTP (issue 9): a model is posted, reduced on the worker, the new model is
//! served and evaluated; every figure of its quality block is recomputed here from the
//! returned matrices (modal form and closed-form Gramians, see `support::norms`), and the
//! H2 error of balanced truncation of `flexible300.json` to 20 states is the 0.448 that
//! SLICOT gives (tests/data/README.md). Invalid jobs are 422s naming the field, storing
//! nothing.

use std::time::Duration;

use crate::support::norms::*;
use crate::support::server::{assert_problem, Server};
use crate::support::*;
use serde_json::{json, Value};

async fn post_model(server: &Server, body: &Value) -> String {
    let r = server.post("/v1/models", body).await;
    assert_eq!(r.status(), 201, "POST /v1/models");
    let v: Value = r.json().await.expect("JSON");
    v["id"].as_str().expect("id").to_string()
}

async fn reduce(server: &Server, model_id: &str, options: Value) -> reqwest::Response {
    server
        .post(
            "/v1/jobs",
            &json!({"kind": "reduce", "model_id": model_id, "options": options}),
        )
        .await
}

/// Runs a reduce job to its end: the job, the new model's summary and its state space.
async fn reduced(server: &Server, model_id: &str, options: Value) -> (Value, Value, Value) {
    let r = reduce(server, model_id, options).await;
    assert_eq!(r.status(), 202, "POST /v1/jobs");
    let job: Value = r.json().await.expect("JSON");
    assert_eq!(job["kind"], "reduce");
    assert_eq!(job["input_model_id"], model_id);
    let id = job["id"].as_str().expect("id").to_string();
    let job = server.wait_job(&id, None, Duration::from_secs(300)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let new_id = job["model_id"].as_str().expect("model_id").to_string();
    let summary = server.get_json(&format!("/v1/models/{new_id}")).await;
    let ss = server
        .get_json(&format!("/v1/models/{new_id}/state-space"))
        .await;
    (job, summary, ss)
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// The H∞ figures of the error system measured here on a grid through every pole:
/// (max σ(G − G_r), max σ(G_sp)), with G_sp the strictly proper part of G.
fn hinf_measured(g: &Modal, r: &Modal) -> (f64, f64) {
    let e = difference(g, r);
    let grid = peak_grid(&[g, r], 1.0);
    let err = grid
        .iter()
        .map(|&w| sigma_max(&strictly_proper_response(&e, w)))
        .fold(0.0, f64::max);
    let norm = grid
        .iter()
        .map(|&w| sigma_max(&strictly_proper_response(g, w)))
        .fold(0.0, f64::max);
    (err, norm)
}

#[test]
fn the_norms_of_this_test_are_right_on_a_known_system() {
    // G = 1/(s + 1): ‖G‖²_H2 = 1/2, over ±[0, 1] rad/s: atan(1)/π = 1/4; HSV 1/2.
    let ss = json!({"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]], "E": null});
    let g = modal(&ss);
    assert!((h2_squared(&g, None) - 0.5).abs() < 1e-14);
    assert!((h2_squared(&g, Some((0.0, 1.0))) - 0.25).abs() < 1e-14);
    assert!((h2_squared(&g, Some((0.0, 1e9))) - 0.5).abs() < 1e-8);
    assert!((hankel_singular_values(&g)[0] - 0.5).abs() < 1e-14);
    // a lightly damped pair: the band integrals add up to the whole axis
    let ss = json!({"A": [[-0.05, 2.0], [-2.0, -0.05]], "B": [[1.0], [0.5]], "C": [[1.0, -2.0]],
                    "D": [[0.0]], "E": null});
    let g = modal(&ss);
    let parts = h2_squared(&g, Some((0.0, 1.9)))
        + h2_squared(&g, Some((1.9, 2.1)))
        + h2_squared(&g, Some((2.1, 1e9)));
    assert!(relative(parts, h2_squared(&g, None)) < 1e-8);
    assert!(
        relative(sigma_max(&strictly_proper_response(&g, 2.0)), {
            let h = dense_response(&ss, C::new(0.0, 2.0));
            h[0][0].abs()
        }) < 1e-10
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn balanced_truncation_of_flexible300_to_20_states() {
    let server = Server::start(&[]);
    let input = read_data("flexible300.json");
    let model_id = post_model(&server, &input).await;
    let (job, summary, ss) = reduced(&server, &model_id, json!({"order": 20})).await;

    // the job's resolved options and the new model's source
    assert_eq!(
        job["options"],
        json!({"method": "balanced_truncation", "order": 20, "tolerance": null, "mach": null})
    );
    assert_eq!(summary["source"]["job_id"], job["id"]);
    assert_eq!(summary["source"]["model_id"], model_id);
    assert!(summary["source"]
        .get("dataset_id")
        .is_none_or(Value::is_null));
    assert_eq!(summary["source"]["options"], job["options"]);
    assert_eq!(summary["kind"], "state_space");
    assert_eq!(summary["time"], "continuous");
    assert_eq!(summary["form"], "ode");
    assert_eq!(
        (summary["n_inputs"].clone(), summary["n_outputs"].clone()),
        (json!(3), json!(3))
    );

    // the returned matrices: 20 states, stable (poles computed here)
    assert_eq!(summary["order"], 20);
    assert_eq!(ss["order"], 20);
    assert_eq!(matrix(&ss["A"]).len(), 20);
    assert!(is_stable(&ss), "{:?}", poles_of(&ss));
    assert_eq!(ss["stable"], true);

    // the quality block
    let q = &summary["quality"];
    assert_eq!(q["stable"], true, "{q}");
    assert_eq!(q["states"], 20);
    let r = &q["reduction"];
    assert_eq!(r["method"], "balanced_truncation");
    assert_eq!(r["states"], 20);
    assert_eq!(r["input_states"], 300);
    assert_eq!(r["unstable_states_kept"], 0);
    assert!(r["iterations"].is_null() && r["converged"].is_null() && r["band_h2_error"].is_null());
    assert!(r["hinf_grid_points"].as_u64().unwrap_or(0) > 300, "{r}");
    assert!(r["stage_seconds"].is_object());

    // Hankel singular values: the stable part's 300, decreasing, the leading ones equal to
    // those of the modal Gramians computed here
    let hsv: Vec<f64> = r["hankel_singular_values"]
        .as_array()
        .expect("hankel_singular_values")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    assert_eq!(hsv.len(), 300);
    assert!(hsv.windows(2).all(|w| w[0] >= w[1]) && hsv[299] >= 0.0);
    let g = modal(&input);
    let mine = hankel_singular_values(&g);
    for k in 0..25 {
        assert!(
            (hsv[k] - mine[k]).abs() <= 1e-6 * mine[0],
            "σ{k}: reported {:e}, computed {:e}",
            hsv[k],
            mine[k]
        );
    }
    // the a-priori bound is twice the discarded tail of the reported values
    let bound = r["hinf_bound"].as_f64().expect("hinf_bound");
    let tail: f64 = 2.0 * hsv[20..].iter().sum::<f64>();
    assert!(
        relative(bound, tail) < 1e-9,
        "bound {bound:e}, 2Σ tail {tail:e}"
    );

    // H2: measured here from the error system's modal Gramian; SLICOT's figure 0.448
    let red = modal(&ss);
    let e = difference(&g, &red);
    let h2 = (h2_squared(&e, None) / h2_squared(&g, None)).sqrt();
    assert!((h2 - 0.448).abs() < 2e-3, "relative H2 error {h2}");
    let reported = r["h2_error"].as_f64().expect("h2_error");
    assert!(
        relative(reported, h2) < 1e-3,
        "reported {reported}, computed {h2}"
    );

    // H∞: on a grid through every pole, the reported relative error is met, and the absolute
    // error stays below the bound
    let (err, norm) = hinf_measured(&g, &red);
    let reported = r["hinf_error"].as_f64().expect("hinf_error");
    assert!(
        relative(reported, err / norm) < 0.05,
        "reported {reported}, measured {}",
        err / norm
    );
    assert!(
        err <= bound * (1.0 + 1e-9),
        "error {err:e} above the bound {bound:e}"
    );

    // at a few frequencies, by dense elimination on the input and on the returned matrices
    for w in [0.0, 1.0, 7.3, 42.0, 99.0] {
        let s = C::new(0.0, w);
        let (h, hr) = (dense_response(&input, s), dense_response(&ss, s));
        let diff = faer::Mat::<faer::c64>::from_fn(3, 3, |i, j| {
            let d = h[i][j] - hr[i][j];
            faer::c64::new(d.re, d.im)
        });
        assert!(
            sigma_max(&diff) <= bound * (1.0 + 1e-9),
            "ω = {w}: {:e} above the bound {bound:e}",
            sigma_max(&diff)
        );
        assert!(sigma_max(&diff) / norm <= reported * 1.05, "ω = {w}");
    }

    // the evaluate endpoint serves the reduced model's response
    let new_id = job["model_id"].as_str().unwrap();
    let freqs = [0.5, 3.0, 20.0, 80.0];
    let r = server
        .post(
            &format!("/v1/models/{new_id}/evaluate"),
            &json!({"frequencies": freqs}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    let served = response(&v["re"], &v["im"]);
    let dense = responses(&ss, "rad/s", &freqs);
    let d = max_relative_difference(&served, &dense);
    assert!(d < 1e-8, "evaluate differs from the matrices by {d:e}");

    // a tolerance instead of an order keeps the Hankel singular values above tolerance · σ₁
    let (_, summary, ss) = reduced(&server, &model_id, json!({"tolerance": 1e-2})).await;
    let kept = hsv.iter().filter(|s| **s >= 1e-2 * hsv[0]).count();
    assert_eq!(summary["order"], kept, "{}", summary["quality"]);
    assert_eq!(matrix(&ss["A"]).len(), kept);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn irka_and_frequency_limited_reductions_report_what_they_did() {
    let server = Server::start(&[]);
    let input = read_data("flexible300.json");
    let model_id = post_model(&server, &input).await;
    let g = modal(&input);

    let (job, summary, ss) = reduced(
        &server,
        &model_id,
        json!({"method": "irka", "order": 20, "max_iterations": 60}),
    )
    .await;
    assert_eq!(job["options"]["max_iterations"], 60);
    assert_eq!(
        job["options"]["convergence_tolerance"], 1e-6,
        "{}",
        job["options"]
    );
    assert_eq!(summary["order"], 20);
    assert!(is_stable(&ss));
    let r = &summary["quality"]["reduction"];
    assert_eq!(r["method"], "irka");
    assert_eq!(r["states"], 20);
    assert!(r["hinf_bound"].is_null(), "{r}");
    let iterations = r["iterations"].as_u64().expect("iterations");
    assert!((1..=60).contains(&iterations), "{r}");
    assert!(r["converged"].is_boolean());
    let red = modal(&ss);
    let h2 = (h2_squared(&difference(&g, &red), None) / h2_squared(&g, None)).sqrt();
    let reported = r["h2_error"].as_f64().expect("h2_error");
    assert!(
        relative(reported, h2) < 1e-3,
        "reported {reported}, computed {h2}"
    );
    let (err, norm) = hinf_measured(&g, &red);
    let hinf = r["hinf_error"].as_f64().expect("hinf_error");
    assert!(
        relative(hinf, err / norm) < 0.05,
        "reported {hinf}, measured {}",
        err / norm
    );

    // frequency-limited H2 over [2, 12] rad/s
    let (job, summary, ss) = reduced(
        &server,
        &model_id,
        json!({"method": "frequency_limited", "order": 10, "band": [2.0, 12.0]}),
    )
    .await;
    assert_eq!(job["options"]["band"], json!([2.0, 12.0]));
    assert_eq!(summary["order"], 10);
    let r = &summary["quality"]["reduction"];
    assert_eq!(r["method"], "frequency_limited");
    let red = modal(&ss);
    let e = difference(&g, &red);
    let band = Some((2.0, 12.0));
    let in_band = (h2_squared(&e, band) / h2_squared(&g, band)).sqrt();
    let reported = r["band_h2_error"].as_f64().expect("band_h2_error");
    assert!(
        relative(reported, in_band) < 1e-3,
        "reported {reported}, computed {in_band}"
    );
    let everywhere = (h2_squared(&e, None) / h2_squared(&g, None)).sqrt();
    let h2 = r["h2_error"].as_f64().expect("h2_error");
    assert!(
        relative(h2, everywhere) < 1e-3,
        "reported {h2}, computed {everywhere}"
    );
    // ten states spent on the band: better there than over all frequencies
    assert!(
        in_band < everywhere,
        "band {in_band}, everywhere {everywhere}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_reduce_jobs_are_422s_naming_the_field_and_store_nothing() {
    let server = Server::start(&[]);
    let model_id = post_model(&server, &read_data("controller8.json")).await;
    let mut discrete = read_data("controller8.json");
    discrete["time"] = json!("discrete");
    discrete["sampling_time"] = json!(0.05);
    let discrete_id = post_model(&server, &discrete).await;
    let before = server.stored().await;

    let cases = [
        (json!({"order": 4, "ordr": 2}), "options.ordr"),
        (json!({}), "options.order"),
        (json!({"order": 4, "tolerance": 1e-3}), "options.order"),
        (json!({"order": 0}), "options.order"),
        (json!({"order": -2}), "options.order"),
        (json!({"order": 2.5}), "options.order"),
        (json!({"order": 9}), "options.order"),
        (json!({"tolerance": 1.5}), "options.tolerance"),
        (
            json!({"method": "irka", "tolerance": 1e-3}),
            "options.tolerance",
        ),
        (json!({"method": "hankel", "order": 4}), "options.method"),
        (
            json!({"method": "frequency_limited", "order": 4}),
            "options.band",
        ),
        (json!({"order": 4, "band": [1.0, 2.0]}), "options.band"),
        (
            json!({"method": "frequency_limited", "order": 4, "band": [3.0, 1.0]}),
            "options.band",
        ),
        (
            json!({"order": 4, "max_iterations": 5}),
            "options.max_iterations",
        ),
        (
            json!({"method": "irka", "order": 4, "convergence_tolerance": 0}),
            "options.convergence_tolerance",
        ),
        (json!({"order": 4, "mach": 0.5}), "options.mach"),
        (json!("order 4"), "options"),
    ];
    for (options, field) in cases {
        let r = reduce(&server, &model_id, options.clone()).await;
        let body = assert_problem(r, 422, Some(field)).await;
        assert!(
            body["detail"].as_str().is_some_and(|d| !d.is_empty()),
            "{options}: {body}"
        );
    }
    // non-finite numbers, as Python writes them
    let r = server
        .post_raw(
            "/v1/jobs",
            "application/json",
            format!(
                r#"{{"kind": "reduce", "model_id": "{model_id}", "options": {{"tolerance": NaN}}}}"#
            )
            .into_bytes(),
        )
        .await;
    assert_problem(r, 422, Some("options.tolerance")).await;
    // a discrete-time model names the model
    let r = reduce(&server, &discrete_id, json!({"order": 4})).await;
    assert_problem(r, 422, Some("model_id")).await;
    assert_eq!(
        server.stored().await,
        before,
        "a bad reduce job left something stored"
    );
}
