//! Issue 25: `sidort` and `sidpev` impose a flutter job's flutter-mode pair
//! (`imposed_poles: {"flutter_job_id", "velocity", "modes"}`) on an aeroelastic set of our own,
//! end to end over HTTP (paper 001 §VII.C's scenario with a known truth).
//!
//! The truth: a binary structure (M = I, C = εI, K = diag(k₁, k₂)) with a rational aerodynamic
//! model in reduced frequency — the coalescence forces [[0, a], [b, 0]] (ab < 0) of
//! http_flutter.rs, a lag state, aerodynamic damping, one external input e and one load. The
//! flutter job (state space) tracks its roots over V; the aeroelastic job assembles the same
//! system at the velocity V₀ whose flutter pair is imposed, and the test samples that model's
//! response (dense solve here) on 0–8 Hz as the dataset to identify. The data are thus those of
//! a 5-state system that has the analysed roots as poles: at order 5 every method's class holds
//! the truth, with or without the imposed pair, so imposing the pair must not change the fit
//! beyond the convergence of the method (the bound below), and the pair must be in the model.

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
    flutter_job(
        server,
        json!({"kind": "flutter", "model_id": aero, "options": options}),
    )
    .await
}

/// A flutter job run to success: (job id, result document).
async fn flutter_job(server: &Server, body: Value) -> (String, Value) {
    let job = run_job(server, body).await;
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

/// Realizes `dataset` with `options` at order 5: (job, state space, eq. 53 error, poles).
async fn realize(server: &Server, dataset: &str, data: &Value, options: Value) -> Realized {
    let mut options = options;
    options["order"] = json!(ORDER);
    options["validation"] = json!(false);
    let job = run_job(
        server,
        json!({"kind": "realize", "dataset_id": dataset, "options": options}),
    )
    .await;
    let model = job["model_id"].as_str().unwrap();
    let ss = server
        .get_json(&format!("/v1/models/{model}/state-space"))
        .await;
    let error = normalized_error(&samples(data, 0), &responses(&ss, "hz", &frequencies(data)));
    let poles = poles_of(&ss);
    Realized { job, error, poles }
}

struct Realized {
    job: Value,
    error: f64,
    poles: Vec<C>,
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

/// Paper 001's convergence bound for a method whose class holds the truth: engine_subspace.rs
/// requires sidpev to recover the half-unstable twin to 1e-6 (its pseudo-eigenvalue descent
/// stops at a tolerance, not at rounding) and subspace to 1e-9; the change of the fit error by
/// imposing an exact pole is bounded by the larger.
const IMPOSED_CHANGE: f64 = 1e-6;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_flutter_pair_of_a_flutter_job_is_imposed_exactly_on_an_aeroelastic_set() {
    let server = Server::start(&[]);
    let aero = server.import_model(&aero_model()).await;
    let (flutter_id, result) = flutter(&server, &aero).await;
    let crossing = result["crossings"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["kind"] == "flutter")
        .unwrap_or_else(|| panic!("a flutter crossing: {result}"))
        .clone();
    let mode = crossing["mode"].as_u64().unwrap();
    let v_flutter = crossing["velocity"].as_f64().unwrap();
    // the analysed velocity just below flutter: the flutter pair is lightly damped, stable
    let velocities: Vec<f64> = result["velocities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let v0 = velocities
        .iter()
        .copied()
        .filter(|v| *v < v_flutter)
        .fold(f64::NAN, f64::max);
    println!("flutter of mode {mode} at V = {v_flutter:.4}; imposing at V0 = {v0}");

    let truth = aeroelastic(&server, &aero, v0).await;
    let truth_poles = poles_of(&truth);
    assert_eq!(truth_poles.len(), ORDER);
    assert!(truth_poles.iter().all(|p| p.re < 0.0), "{truth_poles:?}");
    let data = aeroelastic_data(&truth);
    let dataset = server.create_dataset(&data).await;

    let free = realize(&server, &dataset, &data, json!({"method": "subspace"})).await;
    println!("subspace order {ORDER}: error {:.3e}", free.error);
    let imposed = json!({"flutter_job_id": flutter_id, "velocity": v0, "modes": [mode]});
    for method in ["sidort", "sidpev"] {
        let fit = realize(
            &server,
            &dataset,
            &data,
            json!({"method": method, "imposed_poles": imposed}),
        )
        .await;
        let pair = recorded_pair(&fit.job);
        // the resolved pair is the flutter analysis' root, a pole of the truth...
        let from_truth = distance(&truth_poles, pair);
        // ...and it is in the model, with its conjugate
        let in_model = distance(&fit.poles, pair).max(distance(&fit.poles, pair.conj()));
        println!(
            "{method} order {ORDER}, flutter pair {:.6} ± {:.6}i imposed: error {:.3e} \
             (subspace {:.3e}); pair in the model to {in_model:.1e}, a pole of the truth to \
             {from_truth:.1e}",
            pair.re, pair.im, fit.error, free.error
        );
        assert!(
            from_truth <= 1e-9,
            "{method}: resolved pair off the truth by {from_truth:e}"
        );
        assert!(
            in_model <= 1e-9,
            "{method}: imposed pair moved by {in_model:e}"
        );
        assert!(
            (fit.error - free.error).abs() <= IMPOSED_CHANGE,
            "{method}: error {:e} vs subspace {:e}",
            fit.error,
            free.error
        );
        if method == "sidpev" {
            let free_unstable: Vec<&C> = fit.poles.iter().filter(|p| p.re >= 0.0).collect();
            assert!(free_unstable.is_empty(), "sidpev: {free_unstable:?}");
        }
    }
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

/// Issue 25: a flutter job of two (Mach, density) cases — here two densities — and the case
/// selected by `density`: each selection imposes that case's root, computed here from the
/// result document, and the job (and its model's `source.options`) record where the poles
/// come from in `imposed_poles.from_flutter`. A missing or unknown selector is a 422 naming
/// it with the analysed values, `mach` on a job without Mach numbers too, a `from_flutter`
/// sent in a request is refused, and a parametric dataset (several Mach numbers, realized by
/// methods that impose no poles) is refused at `options.imposed_poles`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_case_of_a_two_density_flutter_job_is_selected_and_its_origin_recorded() {
    let server = Server::start(&[]);
    let aero = server.import_model(&aero_model()).await;
    let densities = [RHO, 0.5 * RHO];
    let options = json!({
        "structure": structure(), "reference_length": B, "density": densities,
        "velocities": {"from": 2.0, "to": 40.0, "count": 39},
    });
    let (flutter_id, result) = flutter_job(
        &server,
        json!({"kind": "flutter", "model_id": aero, "options": options}),
    )
    .await;
    let cases = result["cases"].as_array().expect("two cases").clone();
    assert_eq!(cases.len(), 2, "{result}");
    let truth = aeroelastic(&server, &aero, 10.0).await;
    let data = aeroelastic_data(&truth);
    let dataset = server.create_dataset(&data).await;
    let body = |imposed: Value| {
        json!({"kind": "realize", "dataset_id": dataset,
               "options": {"method": "sidort", "order": ORDER, "validation": false,
                           "imposed_poles": imposed}})
    };

    // V = 10 is analysed (index 8): mode 0's root of each case, p = 2πf·(g/2 + i)
    for (k, case) in cases.iter().enumerate() {
        let density = case["density"].as_f64().unwrap();
        assert_eq!(density, densities[k]);
        assert_eq!(case["velocities"][8], 10.0);
        let m = &case["modes"][0];
        let w = std::f64::consts::TAU * m["frequency_hz"][8].as_f64().unwrap();
        let want = C::new(0.5 * m["damping"][8].as_f64().unwrap() * w, w);
        let imposed = json!({"flutter_job_id": flutter_id, "velocity": 10.0, "modes": [0],
                             "density": density});
        let r = server.post("/v1/jobs", &body(imposed)).await;
        assert_eq!(r.status(), 202);
        let job: Value = r.json().await.unwrap();
        let pair = recorded_pair(&job);
        println!("density {density}: mode 0 at V = 10 is {want:?}, imposed {pair:?}");
        assert!(
            (pair - want).abs() <= 1e-12 * want.abs(),
            "case {k}: {pair:?} vs {want:?}"
        );
        let origin = &job["options"]["imposed_poles"]["from_flutter"];
        println!("from_flutter: {origin}");
        assert_eq!(
            origin,
            &json!({"flutter_job_id": flutter_id, "velocity": 10.0, "modes": [0],
                    "mach": null, "density": density, "scale": 1.0})
        );
        // the recorded origin is on the job resource and on the model the job makes (the
        // data are those of the first case: its job is the one run to the end)
        if k > 0 {
            continue;
        }
        let id = job["id"].as_str().unwrap();
        let done = server.wait_job(id, None, Duration::from_secs(300)).await;
        assert_eq!(done["status"], "succeeded", "{done}");
        assert_eq!(&done["options"]["imposed_poles"]["from_flutter"], origin);
        let model = server
            .get_json(&format!(
                "/v1/models/{}",
                done["model_id"].as_str().unwrap()
            ))
            .await;
        assert_eq!(
            &model["source"]["options"]["imposed_poles"]["from_flutter"], origin,
            "{model}"
        );
    }
    // the two cases' roots differ: the selection is not a no-op
    let root = |k: usize| cases[k]["modes"][0]["damping"][8].as_f64().unwrap();
    assert!((root(0) - root(1)).abs() > 1e-6 * root(0).abs());

    let density = "options.imposed_poles.density";
    let mach = "options.imposed_poles.mach";
    for (imposed, field, names) in [
        (
            json!({"flutter_job_id": flutter_id, "velocity": 10.0}),
            density,
            "1.2, 0.6",
        ),
        (
            json!({"flutter_job_id": flutter_id, "velocity": 10.0, "density": 0.9}),
            density,
            "1.2, 0.6",
        ),
        (
            json!({"flutter_job_id": flutter_id, "velocity": 10.0, "density": RHO,
                   "mach": 0.5}),
            mach,
            "no Mach",
        ),
    ] {
        let r = server.post("/v1/jobs", &body(imposed.clone())).await;
        let problem = assert_problem(r, 422, Some(field)).await;
        let message = problem["errors"][0]["message"].as_str().unwrap_or("");
        assert!(message.contains(names), "{imposed}: {problem}");
    }
    // what the service writes is not for a request to claim
    let forged = json!({"re": [-1.0], "im": [30.0], "from_flutter": {
        "flutter_job_id": flutter_id, "velocity": 10.0, "modes": [0], "mach": null,
        "density": RHO, "scale": 1.0}});
    let r = server.post("/v1/jobs", &body(forged)).await;
    assert_problem(r, 422, Some("options.imposed_poles.from_flutter")).await;

    // a parametric dataset: the same response at two Mach numbers
    let mut parametric = data.clone();
    let sample = data["samples"][0].clone();
    let at = |m: f64| {
        let mut s = sample.clone();
        s["mach"] = json!(m);
        s
    };
    parametric["parameter"] = json!("mach");
    parametric["samples"] = json!([at(0.3), at(0.5)]);
    let parametric = server.create_dataset(&parametric).await;
    let mut request = body(json!({"flutter_job_id": flutter_id, "velocity": 10.0,
                                  "density": RHO}));
    request["dataset_id"] = json!(parametric);
    let problem = assert_problem(server.post("/v1/jobs", &request).await, 422, None).await;
    assert_eq!(
        problem["errors"][0]["field"], "options.imposed_poles",
        "{problem}"
    );
    let message = problem["errors"][0]["message"].as_str().unwrap_or("");
    assert!(message.contains("parametric (Mach 0.3, 0.5)"), "{problem}");
}

/// A flutter job of two Mach numbers: p-k on a parametric dataset of http_flutter.rs's
/// constant forces, Prandtl–Glauert scaled (Q/√(1 − M²)) at Mach 0.3 and 0.5. `mach` selects
/// the case whose root is imposed (computed here from the result document) and is recorded in
/// `from_flutter`; without it, or with a Mach the job did not analyse, the request is a 422
/// naming `options.imposed_poles.mach` with the analysed ones. Realizing that parametric
/// dataset with the flutter form is refused, pointing at its sample at the case's Mach.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mach_case_of_a_two_mach_flutter_job_is_selected_and_recorded() {
    let server = Server::start(&[]);
    let machs = [0.3, 0.5];
    let mut forces = crate::http_flutter::dataset();
    let sample = forces["samples"][0].clone();
    let at = |m: f64| {
        let scale = 1.0 / (1.0 - m * m).sqrt();
        let re: Vec<Value> = sample["re"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| {
                let q: Vec<Vec<f64>> = serde_json::from_value(q.clone()).unwrap();
                json!(q
                    .iter()
                    .map(|row| row.iter().map(|x| x * scale).collect::<Vec<f64>>())
                    .collect::<Vec<_>>())
            })
            .collect();
        json!({"mach": m, "re": re, "im": sample["im"]})
    };
    forces["parameter"] = json!("mach");
    forces["samples"] = json!([at(machs[0]), at(machs[1])]);
    let forces = server.create_dataset(&forces).await;
    let mut options = crate::http_flutter::options();
    options["mach"] = json!(machs);
    let (flutter_id, result) = flutter_job(
        &server,
        json!({"kind": "flutter", "dataset_id": forces, "options": options}),
    )
    .await;
    let cases = result["cases"].as_array().expect("two cases").clone();
    assert_eq!(cases.len(), 2, "{result}");

    let aero = server.import_model(&aero_model()).await;
    let data = aeroelastic_data(&aeroelastic(&server, &aero, 10.0).await);
    let dataset = server.create_dataset(&data).await;
    let body = |imposed: Value| {
        json!({"kind": "realize", "dataset_id": dataset,
               "options": {"method": "sidort", "order": ORDER, "validation": false,
                           "imposed_poles": imposed}})
    };
    // an analysed velocity nearer flutter, where the Mach numbers' roots are well apart;
    // mode 0: p = 2πf·(g/2 + i)
    const AT: usize = 20;
    let v = cases[0]["velocities"][AT].as_f64().unwrap();
    let mut roots = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        assert_eq!(case["mach"], machs[k]);
        let m = &case["modes"][0];
        assert_eq!(case["velocities"][AT], v);
        let w = std::f64::consts::TAU * m["frequency_hz"][AT].as_f64().unwrap();
        let want = C::new(0.5 * m["damping"][AT].as_f64().unwrap() * w, w);
        let imposed = json!({"flutter_job_id": flutter_id, "velocity": v, "modes": [0],
                             "mach": machs[k]});
        let r = server.post("/v1/jobs", &body(imposed)).await;
        assert_eq!(r.status(), 202);
        let job: Value = r.json().await.unwrap();
        let pair = recorded_pair(&job);
        println!(
            "Mach {}: mode 0 at V = {v} is {want:?}, imposed {pair:?}",
            machs[k]
        );
        assert!(
            (pair - want).abs() <= 1e-12 * want.abs(),
            "case {k}: {pair:?} vs {want:?}"
        );
        assert_eq!(
            job["options"]["imposed_poles"]["from_flutter"],
            json!({"flutter_job_id": flutter_id, "velocity": v, "modes": [0],
                   "mach": machs[k], "density": RHO, "scale": 1.0})
        );
        roots.push(pair);
    }
    assert!(
        (roots[0] - roots[1]).abs() > 1e-3 * roots[0].abs(),
        "{roots:?}"
    );

    let mach = "options.imposed_poles.mach";
    for imposed in [
        json!({"flutter_job_id": flutter_id, "velocity": v}),
        json!({"flutter_job_id": flutter_id, "velocity": v, "mach": 0.4}),
    ] {
        let r = server.post("/v1/jobs", &body(imposed.clone())).await;
        let problem = assert_problem(r, 422, Some(mach)).await;
        let message = problem["errors"][0]["message"].as_str().unwrap_or("");
        assert!(message.contains("0.3, 0.5"), "{imposed}: {problem}");
    }
    // the parametric dataset itself: its models impose no poles, and the case's roots hold
    // at one of its Mach numbers
    let mut request = body(json!({"flutter_job_id": flutter_id, "velocity": v, "mach": 0.5}));
    request["dataset_id"] = json!(forces);
    let problem = assert_problem(server.post("/v1/jobs", &request).await, 422, None).await;
    assert_eq!(
        problem["errors"][0]["field"], "options.imposed_poles",
        "{problem}"
    );
    let message = problem["errors"][0]["message"].as_str().unwrap_or("");
    assert!(message.contains("sample 1 is at that Mach"), "{problem}");
}
