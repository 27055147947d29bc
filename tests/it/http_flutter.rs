//! Flutter jobs over HTTP (issue 22 item 3): on a dataset (p-k) and on a model (state
//! space), the result document at `GET /v1/jobs/{id}/result`, its V-g, V-f and boundary
//! plots, and the 404s and 422s around them.
//!
//! The case has a closed-form answer: a binary system M = I, C = εI, K = diag(k₁, k₂) with
//! frequency-independent forces Q = [[0, a], [b, 0]] (ab < 0). Its roots s solve
//! s² + εs + λ = 0 for the eigenvalues λ of K − qQ, λ = (k₁+k₂)/2 ± √((k₁−k₂)²/4 + q²ab);
//! a root reaches the imaginary axis, s = iω, when Im λ = εω with ω² = Re λ, that is at
//! q² = ((k₁−k₂)² + 2ε²(k₁+k₂)) / (−4ab), ω² = (k₁+k₂)/2 — coalescence flutter, shifted by
//! the damping.

use std::time::Duration;

use crate::support::server::{assert_problem, Server};
use serde_json::{json, Value};

const K1: f64 = 100.0;
const K2: f64 = 400.0;
const A: f64 = 1.0;
const B: f64 = -2.0;
const EPS: f64 = 0.5;
const RHO: f64 = 1.2;
const REFERENCE_LENGTH: f64 = 0.5;

/// (V, f in Hz) of the flutter point, from the closed form above.
fn exact_flutter() -> (f64, f64) {
    let q = (((K1 - K2).powi(2) + 2.0 * EPS * EPS * (K1 + K2)) / (-4.0 * A * B)).sqrt();
    let omega = (0.5 * (K1 + K2)).sqrt();
    ((2.0 * q / RHO).sqrt(), omega / (2.0 * std::f64::consts::PI))
}

fn q_matrix() -> Value {
    json!([[0.0, A], [B, 0.0]])
}

pub(crate) fn dataset() -> Value {
    let k: Vec<f64> = (0..17).map(|i| 0.01 + 0.4 * i as f64).collect();
    let re: Vec<Value> = k.iter().map(|_| q_matrix()).collect();
    let im: Vec<Value> = k.iter().map(|_| json!([[0.0, 0.0], [0.0, 0.0]])).collect();
    json!({
        "name": "constant forces",
        "frequency_unit": "reduced",
        "frequencies": k,
        "samples": [{"re": re, "im": im}],
    })
}

/// The same forces as a model: D = Q, with one state that neither input nor output sees.
fn model() -> Value {
    json!({
        "name": "constant forces", "time": "continuous", "frequency_unit": "reduced",
        "A": [[-1.0]], "B": [[0.0, 0.0]], "C": [[0.0], [0.0]], "D": q_matrix(),
    })
}

pub(crate) fn options() -> Value {
    json!({
        "structure": {
            "mass": [[1.0, 0.0], [0.0, 1.0]],
            "stiffness": [[K1, 0.0], [0.0, K2]],
            "damping": [[EPS, 0.0], [0.0, EPS]],
        },
        "reference_length": REFERENCE_LENGTH,
        "density": RHO,
        "velocities": {"from": 2.0, "to": 30.0, "count": 57},
    })
}

async fn flutter(server: &Server, input: (&str, &str), options: Value) -> reqwest::Response {
    server
        .post(
            "/v1/jobs",
            &json!({"kind": "flutter", input.0: input.1, "options": options}),
        )
        .await
}

/// Runs a flutter job to success and returns (job, result document).
async fn run(server: &Server, input: (&str, &str), options: Value) -> (Value, Value) {
    let r = flutter(server, input, options).await;
    assert_eq!(r.status(), 202);
    let job: Value = r.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    assert_eq!(job["kind"], "flutter");
    assert!(job["result_url"].is_null());
    let job = server.wait_job(&id, None, Duration::from_secs(120)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert!(job["model_id"].is_null(), "a flutter job makes no model");
    let url = format!("/v1/jobs/{id}/result");
    assert_eq!(job["result_url"], url.as_str());
    let r = server.get(&url).await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.headers()["content-type"].to_str().unwrap(),
        "application/json"
    );
    (job, r.json().await.unwrap())
}

fn assert_exact_flutter(result: &Value, method: &str) {
    let (v, f) = exact_flutter();
    assert_eq!(result["method"], method);
    assert_eq!(result["velocities"].as_array().unwrap().len(), 57);
    assert_eq!(result["modes"].as_array().unwrap().len(), 2);
    let crossings = result["crossings"].as_array().unwrap();
    assert_eq!(crossings.len(), 1, "{crossings:?}");
    let c = &crossings[0];
    assert_eq!(c["kind"], "flutter");
    let got_v = c["velocity"].as_f64().unwrap();
    let got_f = c["frequency_hz"].as_f64().unwrap();
    assert!((got_v - v).abs() < 1e-6 * v, "{method}: V {got_v} vs {v}");
    assert!((got_f - f).abs() < 1e-6 * f, "{method}: f {got_f} vs {f}");
    let q = c["dynamic_pressure"].as_f64().unwrap();
    assert!((q - 0.5 * RHO * got_v * got_v).abs() < 1e-9 * q);
    let k = c["reduced_frequency"].as_f64().unwrap();
    let want_k = 2.0 * std::f64::consts::PI * got_f * REFERENCE_LENGTH / got_v;
    assert!((k - want_k).abs() < 1e-9 * want_k);
    assert_eq!(c["density"], RHO);
    assert!(c["mach"].is_null());
}

/// (curves of width 2, circles) of an SVG
fn svg_counts(text: &str) -> (usize, usize) {
    let doc = roxmltree::Document::parse(text).expect("SVG");
    let curves = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "polyline" && n.attribute("stroke-width") == Some("2"))
        .count();
    let circles = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "circle")
        .count();
    (curves, circles)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flutter_of_a_dataset_and_of_a_model_match_the_closed_form() {
    let server = Server::start(&[]);
    let dataset = server.create_dataset(&dataset()).await;
    let (job, result) = run(&server, ("dataset_id", &dataset), options()).await;
    assert_eq!(job["options"]["method"], "pk");
    assert_eq!(job["dataset_id"], dataset.as_str());
    assert_exact_flutter(&result, "pk");

    let model = server.import_model(&model()).await;
    let (job, result) = run(&server, ("model_id", &model), options()).await;
    assert_eq!(job["options"]["method"], "state_space");
    assert_exact_flutter(&result, "state_space");

    // two densities: the cases are listed, each with its own flutter speed ∝ 1/√ρ
    let mut two = options();
    two["density"] = json!([RHO, 4.0 * RHO]);
    let (job, result) = run(&server, ("model_id", &model), two).await;
    let id = job["id"].as_str().unwrap().to_string();
    let cases = result["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    let speeds: Vec<f64> = cases
        .iter()
        .map(|c| c["crossings"][0]["velocity"].as_f64().unwrap())
        .collect();
    assert!((speeds[0] / speeds[1] - 2.0).abs() < 1e-6, "{speeds:?}");

    // the plots: a curve per mode and the flutter point (with its legend dot)
    for kind in ["v-g", "v-f"] {
        let r = server
            .get(&format!(
                "/v1/jobs/{id}/result/plots/{kind}.svg?density={}",
                4.0 * RHO
            ))
            .await;
        assert_eq!(r.status(), 200, "{kind}");
        assert_eq!(r.headers()["content-type"], "image/svg+xml");
        assert_eq!(svg_counts(&r.text().await.unwrap()), (2, 2), "{kind}");
    }
    let r = server
        .get(&format!("/v1/jobs/{id}/result/plots/flutter-boundary.svg"))
        .await;
    assert_eq!(r.status(), 200);
    // a speed and a frequency curve over density through both flutter points, their two
    // points each, and one legend line
    assert_eq!(svg_counts(&r.text().await.unwrap()), (2, 4));
    let r = server
        .get(&format!("/v1/jobs/{id}/result/plots/v-g.svg?density=3"))
        .await;
    assert_problem(r, 422, Some("density")).await;
    let r = server
        .get(&format!(
            "/v1/jobs/{id}/result/plots/flutter-boundary.svg?mach=0.5"
        ))
        .await;
    assert_problem(r, 422, Some("mach")).await;
    let r = server
        .get(&format!("/v1/jobs/{id}/result/plots/v-f.svg?case=2"))
        .await;
    assert_problem(r, 422, Some("case")).await;
    let r = server
        .get(&format!("/v1/jobs/{id}/result/plots/bode.svg"))
        .await;
    assert_eq!(r.status(), 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_of_other_jobs_and_bad_flutter_jobs_are_named() {
    let server = Server::start(&[]);
    let dataset = server.create_dataset(&dataset()).await;
    let model = server.import_model(&model()).await;

    assert_eq!(server.get("/v1/jobs/nope/result").await.status(), 404);
    // a realize job makes a model: its result is not a document
    let realize = server.create_job(&dataset, json!({"order": 1})).await;
    let job = server
        .wait_job(&realize, None, Duration::from_secs(120))
        .await;
    let problem = assert_problem(
        server.get(&format!("/v1/jobs/{realize}/result")).await,
        404,
        None,
    )
    .await;
    if job["status"] == "succeeded" {
        let model_id = job["model_id"].as_str().unwrap();
        assert!(
            problem["detail"].as_str().unwrap().contains(model_id),
            "{problem}"
        );
    }

    // both inputs, state_space on a dataset, and the usual bad options, each a 422 at POST
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "flutter", "model_id": model, "dataset_id": dataset, "options": options()}),
        )
        .await;
    assert_problem(r, 422, Some("dataset_id")).await;
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "flutter", "options": options()}),
        )
        .await;
    assert_problem(r, 422, Some("model_id")).await;
    let mut state_space = options();
    state_space["method"] = json!("state_space");
    let r = flutter(&server, ("dataset_id", &dataset), state_space).await;
    assert_problem(r, 422, Some("options.method")).await;
    for (field, value) in [
        ("density", json!(0.0)),
        ("velocities", json!([3.0, 2.0])),
        ("mach", json!(0.5)),
    ] {
        let mut o = options();
        o[field] = value;
        let r = flutter(&server, ("model_id", &model), o).await;
        assert_problem(r, 422, Some(&format!("options.{field}"))).await;
    }
    let mut wrong_size = options();
    wrong_size["structure"]["mass"] = json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    wrong_size["structure"]["stiffness"] = wrong_size["structure"]["mass"].clone();
    wrong_size["structure"]["damping"] = wrong_size["structure"]["mass"].clone();
    let r = flutter(&server, ("dataset_id", &dataset), wrong_size).await;
    assert_eq!(assert_problem(r, 422, None).await["status"], 422);
    let jobs = server.get_json("/v1/jobs").await;
    assert_eq!(
        jobs["items"].as_array().unwrap().len(),
        1,
        "only the realize job was queued"
    );
}

/// An OUTPUT4 file as SOL 145 would write it for the binary system above, by pyNastran (an
/// independent writer): MHH, BHH, KHH and QHH at `k`, and a complex, a non-definite and a
/// rectangular matrix for the refusals.
fn nastran_op4(path: &std::path::Path, k: &[f64]) {
    let script = r#"
import json, sys
import numpy as np
from pyNastran.op4.op4 import OP4
k1, k2, a, b, eps, ks = json.loads(sys.argv[2])
q = np.hstack([np.array([[0.0, a], [b, 0.0]]) + 0j for _ in ks])
matrices = {"MHH": (2, np.eye(2)), "BHH": (2, eps * np.eye(2)), "KHH": (2, np.diag([k1, k2])),
            "QHH": (2, q), "CMHH": (2, np.eye(2) + 1j * np.eye(2)),
            "NMHH": (2, np.array([[1.0, 2.0], [2.0, 1.0]])), "RECT": (2, np.ones((2, 3)))}
OP4().write_op4(sys.argv[1], matrices, name_order=list(matrices), is_binary=False)
"#;
    let args = json!([K1, K2, A, B, EPS, k]).to_string();
    crate::support::python::run_python(script, &[path.to_str().unwrap(), &args]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_op4_file_gives_the_dataset_and_the_structure_of_a_flutter_job() {
    let server = Server::start(&[]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sol145.op4");
    let k = [0.01, 0.5, 1.0, 2.0, 4.0, 7.0];
    nastran_op4(&path, &k);
    let bytes = std::fs::read(&path).unwrap();
    const OP4: &str = "application/x-nastran-op4";

    let r = server.post_raw("/v1/structures", OP4, bytes.clone()).await;
    assert_eq!(r.status(), 200);
    let structure: Value = r.json().await.unwrap();
    assert_eq!(structure["mass"], json!([[1.0, 0.0], [0.0, 1.0]]));
    assert_eq!(structure["stiffness"], json!([[K1, 0.0], [0.0, K2]]));
    assert_eq!(structure["damping"], json!([[EPS, 0.0], [0.0, EPS]]));

    let ks = k.map(|x| x.to_string()).join(",");
    let r = server
        .post_raw(
            &format!("/v1/datasets?matrix=QHH&k={ks}"),
            OP4,
            bytes.clone(),
        )
        .await;
    assert_eq!(r.status(), 201);
    let dataset: Value = r.json().await.unwrap();
    let mut options = options();
    options["structure"] = structure;
    let (_, result) = run(
        &server,
        ("dataset_id", dataset["id"].as_str().unwrap()),
        options,
    )
    .await;
    assert_exact_flutter(&result, "pk");

    // the refusals name the query parameter (or the body) and say why
    for (query, field, why) in [
        ("?mass=CMHH", "mass", "complex"),
        ("?mass=NMHH", "mass", "positive definite"),
        ("?stiffness=K", "stiffness", "no matrix"),
        ("?damping=RECT", "damping", "not square"),
        ("?weight=MHH", "weight", "unknown"),
    ] {
        let r = server
            .post_raw(&format!("/v1/structures{query}"), OP4, bytes.clone())
            .await;
        let problem = assert_problem(r, 422, Some(field)).await;
        assert!(problem.to_string().contains(why), "{query}: {problem}");
    }
    let r = server
        .post_raw("/v1/structures", OP4, b"not an OP4 file".to_vec())
        .await;
    assert_problem(r, 422, Some("body")).await;
    let r = server
        .post("/v1/structures", &json!({"mass": [[1.0]]}))
        .await;
    assert_eq!(r.status(), 415);
}
