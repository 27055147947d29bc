//! Issue 25: `imposed_poles: {"flutter_job_id", "velocity", "modes"}` over HTTP — a flutter
//! job's roots resolved at POST into the recorded `re`/`im`, interpolated between analysed
//! velocities, and the refusals of the form.
//!
//! The system: a binary structure (M = I, C = εI, K = diag(k₁, k₂)) with a rational aerodynamic
//! model in reduced frequency — the coalescence forces [[0, a], [b, 0]] (ab < 0) of
//! http_flutter.rs, a lag state, aerodynamic damping, one external input e and one load; the
//! data are the response of its aeroelastic model (5 states) on 0–8 Hz.

use std::time::Duration;

use crate::support::server::{assert_problem, Server};
use crate::support::*;
use serde_json::{json, Value};

const RHO: f64 = 1.2;
const B: f64 = 0.5;
const ORDER: usize = 5;

/// Q(s̄) with inputs [u₁, u₂, e] and outputs [Q₁, Q₂, load]; the D1 entries of e and of the
/// load are zero so that the aeroelastic model is proper (the subspace family fits D0 only).
fn aero_model() -> Value {
    json!({
        "name": "binary with lag", "time": "continuous", "frequency_unit": "reduced",
        "A": [[-0.5]],
        "B": [[0.3, 0.2, 1.0]],
        "C": [[0.2], [-0.1], [0.5]],
        "D": [[-0.1, 1.0, 0.3], [-2.0, -0.2, 0.2], [0.3, 0.1, 0.05]],
        "D1": [[-0.3, 0.0, 0.0], [0.0, -0.2, 0.0], [0.0, 0.0, 0.0]],
    })
}

fn structure() -> Value {
    json!({
        "mass": [[1.0, 0.0], [0.0, 1.0]],
        "stiffness": [[100.0, 0.0], [0.0, 400.0]],
        "damping": [[0.5, 0.0], [0.0, 0.5]],
    })
}

async fn run_job(server: &Server, body: Value) -> Value {
    let r = server.post("/v1/jobs", &body).await;
    assert_eq!(r.status(), 202, "{body}");
    let job: Value = r.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let job = server.wait_job(&id, None, Duration::from_secs(300)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    job
}

/// The flutter job on the aerodynamic model: (job id, result document).
async fn flutter(server: &Server, aero: &str) -> (String, Value) {
    let options = json!({
        "structure": structure(), "reference_length": B, "density": RHO,
        "velocities": {"from": 2.0, "to": 40.0, "count": 39},
    });
    let job = run_job(
        server,
        json!({"kind": "flutter", "model_id": aero, "options": options}),
    )
    .await;
    let id = job["id"].as_str().unwrap().to_string();
    let result = server.get_json(&format!("/v1/jobs/{id}/result")).await;
    (id, result)
}

/// The aeroelastic state space at `velocity`, as served.
async fn aeroelastic(server: &Server, aero: &str, velocity: f64) -> Value {
    let options = json!({"structure": structure(), "reference_length": B, "density": RHO,
                         "velocity": velocity});
    let job = run_job(
        server,
        json!({"kind": "aeroelastic", "model_id": aero, "options": options}),
    )
    .await;
    let model = job["model_id"].as_str().unwrap();
    server
        .get_json(&format!("/v1/models/{model}/state-space"))
        .await
}

fn frequencies_hz() -> Vec<f64> {
    (0..200).map(|k| 8.0 * k as f64 / 199.0).collect()
}

/// The distance, relative to |p|, from `p` to the nearest of `poles`.
fn distance(poles: &[C], p: C) -> f64 {
    poles
        .iter()
        .map(|q| (*q - p).abs() / p.abs())
        .fold(f64::INFINITY, f64::min)
}

/// The pole the job recorded (one per pair, Im > 0).
fn recorded_pair(job: &Value) -> C {
    let imposed = &job["options"]["imposed_poles"];
    assert!(imposed["flutter_job_id"].is_null(), "{imposed}");
    assert_eq!(imposed["re"].as_array().map(Vec::len), Some(1), "{imposed}");
    C::new(
        imposed["re"][0].as_f64().unwrap(),
        imposed["im"][0].as_f64().unwrap(),
    )
}

/// The truth's response [u, u̇, load] to [e, f] on 0–8 Hz, 200 points as paper 001 §VII.A.
fn aeroelastic_data(truth: &Value) -> Value {
    let freqs = frequencies_hz();
    let mut data = dataset_body("hz", &freqs, &responses(truth, "rad/s", &scaled(&freqs)));
    data["name"] = json!("binary aeroelastic response");
    data
}

/// Hz to rad/s: the served aeroelastic model is in rad/s.
fn scaled(hz: &[f64]) -> Vec<f64> {
    hz.iter().map(|f| std::f64::consts::TAU * f).collect()
}

/// Between two analysed velocities the pair is the linear interpolant of the neighbours' roots
/// (docs/methods/subspace.md), and it is in the model exactly; the job runs from the recorded
/// list, so deleting the flutter result after POST changes nothing. The refusals name the
/// field at POST, a missing or another tenant's flutter job is a 404 as a missing dataset.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn between_the_velocities_and_the_refusals_of_the_flutter_form() {
    let server = Server::start(&[]);
    let aero = server.import_model(&aero_model()).await;
    let (flutter_id, result) = flutter(&server, &aero).await;
    let truth = aeroelastic(&server, &aero, 10.0).await;
    let data = aeroelastic_data(&truth);
    let dataset = server.create_dataset(&data).await;

    // V = 10.5 between the analysed 10 and 11: mode 0's root interpolated
    let root = |k: usize| -> C {
        let m = &result["modes"][0];
        let w = std::f64::consts::TAU * m["frequency_hz"][k].as_f64().unwrap();
        C::new(0.5 * m["damping"][k].as_f64().unwrap() * w, w)
    };
    let (lo, hi) = (root(8), root(9));
    assert_eq!(result["velocities"][8], 10.0);
    let want = C::new(0.5 * (lo.re + hi.re), 0.5 * (lo.im + hi.im));
    let body = |imposed: Value| {
        json!({"kind": "realize", "dataset_id": dataset,
               "options": {"method": "sidpev", "order": ORDER, "validation": false,
                           "imposed_poles": imposed}})
    };
    let imposed = json!({"flutter_job_id": flutter_id, "velocity": 10.5, "modes": [0]});
    let r = server.post("/v1/jobs", &body(imposed.clone())).await;
    assert_eq!(r.status(), 202);
    let job: Value = r.json().await.unwrap();
    let pair = recorded_pair(&job);
    assert!(
        (pair - want).abs() <= 1e-12 * want.abs(),
        "{pair:?} vs {want:?}"
    );
    // the result goes; the queued job does not need it
    let r = server
        .delete(&format!("/v1/jobs/{flutter_id}/result"))
        .await;
    assert_eq!(r.status(), 204);
    let id = job["id"].as_str().unwrap();
    let job = server.wait_job(id, None, Duration::from_secs(300)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let model = job["model_id"].as_str().unwrap();
    let ss = server
        .get_json(&format!("/v1/models/{model}/state-space"))
        .await;
    let at = distance(&poles_of(&ss), pair);
    println!("sidpev, mode 0's root interpolated at V = 10.5: in the model to {at:.1e}");
    assert!(at <= 1e-9, "interpolated pair moved by {at:e}");

    // now without a result: a 422 naming the job id; unknown ids are 404s naming it
    let field = "options.imposed_poles.flutter_job_id";
    assert_problem(
        server.post("/v1/jobs", &body(imposed)).await,
        422,
        Some(field),
    )
    .await;
    let unknown = json!({"flutter_job_id": "no-such-job", "velocity": 10.0});
    assert_problem(
        server.post("/v1/jobs", &body(unknown)).await,
        404,
        Some(field),
    )
    .await;
    // a realize job is no flutter job
    let not_flutter = json!({"flutter_job_id": id, "velocity": 10.0});
    assert_problem(
        server.post("/v1/jobs", &body(not_flutter)).await,
        422,
        Some(field),
    )
    .await;

    let (fresh, _) = flutter(&server, &aero).await;
    let velocity = "options.imposed_poles.velocity";
    for (imposed, field) in [
        (json!({"flutter_job_id": fresh, "velocity": 41.0}), velocity),
        (json!({"flutter_job_id": fresh, "velocity": 1.0}), velocity),
        (json!({"flutter_job_id": fresh, "velocity": -3.0}), velocity),
        (json!({"flutter_job_id": fresh}), velocity),
        (
            json!({"flutter_job_id": fresh, "velocity": 10.0, "re": [-1.0], "im": [3.0]}),
            "options.imposed_poles",
        ),
        (
            json!({"flutter_job_id": fresh, "velocity": 10.0, "modes": [2]}),
            "options.imposed_poles.modes",
        ),
        (
            json!({"re": [-1.0], "im": [3.0], "velocity": 10.0}),
            velocity,
        ),
    ] {
        let r = server.post("/v1/jobs", &body(imposed.clone())).await;
        assert_problem(r, 422, Some(field)).await;
    }
}
