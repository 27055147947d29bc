//! Aeroelastic jobs and time responses over HTTP (issue 22): an aerodynamic model in reduced
//! frequency (2 generalized coordinates, 1 external input, 1 load) is assembled with a
//! structure; the served state space's response is checked against the equations of motion
//! solved here, its simulated step response against the static solution, and bad input is a
//! 422 naming the field at POST time.

// index loops read like the textbook elimination and recursion they check
#![allow(clippy::needless_range_loop)]

use std::time::Duration;

use crate::support::server::{assert_problem, Server};
use crate::support::*;
use serde_json::{json, Value};

const RHO: f64 = 1.2;
const V: f64 = 10.0;
const B: f64 = 0.5;

fn aero_model() -> Value {
    json!({
        "name": "aero", "time": "continuous", "frequency_unit": "reduced",
        "A": [[-0.5]],
        "B": [[1.0, 0.5, 0.2]],
        "C": [[0.3], [-0.2], [0.1]],
        "D": [[-0.5, 0.2, 0.1], [0.1, -0.4, 0.3], [0.2, 0.1, 0.05]],
        "D1": [[-0.3, 0.05, 0.02], [0.02, -0.2, 0.01], [0.1, 0.0, 0.03]],
    })
}

fn structure() -> Value {
    json!({
        "mass": [[2.0, 0.3], [0.3, 1.0]],
        "stiffness": [[400.0, 0.0], [0.0, 900.0]],
        "damping": [[1.0, 0.0], [0.0, 1.5]],
    })
}

fn options() -> Value {
    json!({"structure": structure(), "reference_length": B, "density": RHO, "velocity": V})
}

/// Complex n × n solve with right-hand side columns (Gaussian elimination, partial pivoting).
fn solve(mut m: Vec<Vec<C>>, mut x: Vec<Vec<C>>) -> Vec<Vec<C>> {
    let n = m.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .unwrap();
        m.swap(k, p);
        x.swap(k, p);
        for i in k + 1..n {
            let f = m[i][k] / m[k][k];
            for j in 0..n {
                let t = m[k][j];
                m[i][j] = m[i][j] - f * t;
            }
            for j in 0..x[i].len() {
                let t = x[k][j];
                x[i][j] = x[i][j] - f * t;
            }
        }
    }
    for k in (0..n).rev() {
        for j in 0..x[k].len() {
            let mut s = x[k][j];
            for c in k + 1..n {
                s = s - m[k][c] * x[c][j];
            }
            x[k][j] = s / m[k][k];
        }
    }
    x
}

/// The response [u, u̇, load] to [e, f] at s = iω from the equations of motion:
/// (M s² + C s + K − q H_ss(s̄)) u = q H_se(s̄) e + f, load = q (H_ls u + H_le e), s̄ = s·b/V.
fn expected(omega: f64) -> Vec<Vec<C>> {
    let q = 0.5 * RHO * V * V;
    let s = C::new(0.0, omega);
    let h = dense_response(&aero_model(), s.scale(B / V));
    let st = structure();
    let (m, k, c) = (
        matrix(&st["mass"]),
        matrix(&st["stiffness"]),
        matrix(&st["damping"]),
    );
    let dynamic: Vec<Vec<C>> = (0..2)
        .map(|i| {
            (0..2)
                .map(|j| {
                    s * s * C::new(m[i][j], 0.0) + s * C::new(c[i][j], 0.0) + C::new(k[i][j], 0.0)
                        - h[i][j].scale(q)
                })
                .collect()
        })
        .collect();
    // right-hand sides of the inputs e, f1, f2
    let rhs: Vec<Vec<C>> = (0..2)
        .map(|i| {
            vec![
                h[i][2].scale(q),
                C::new((i == 0) as u8 as f64, 0.0),
                C::new((i == 1) as u8 as f64, 0.0),
            ]
        })
        .collect();
    let u = solve(dynamic, rhs);
    let mut out = vec![u[0].clone(), u[1].clone()];
    out.push(u[0].iter().map(|z| s * *z).collect());
    out.push(u[1].iter().map(|z| s * *z).collect());
    out.push(
        (0..3)
            .map(|j| {
                let e = if j == 0 { h[2][2] } else { C::ZERO };
                (h[2][0] * u[0][j] + h[2][1] * u[1][j] + e).scale(q)
            })
            .collect(),
    );
    out
}

async fn aeroelastic(server: &Server, model_id: &str, options: Value) -> reqwest::Response {
    server
        .post(
            "/v1/jobs",
            &json!({"kind": "aeroelastic", "model_id": model_id, "options": options}),
        )
        .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_aeroelastic_model_is_assembled_served_and_simulated() {
    let server = Server::start(&[]);
    let aero = server.import_model(&aero_model()).await;
    let r = aeroelastic(&server, &aero, options()).await;
    assert_eq!(r.status(), 202);
    let job: Value = r.json().await.unwrap();
    assert_eq!(job["kind"], "aeroelastic");
    assert_eq!(job["options"]["velocity"], V);
    let id = job["id"].as_str().unwrap().to_string();
    let job = server.wait_job(&id, None, Duration::from_secs(120)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let model_id = job["model_id"].as_str().unwrap().to_string();

    let ss = server
        .get_json(&format!("/v1/models/{model_id}/state-space"))
        .await;
    assert_eq!(ss["frequency_unit"], "rad/s");
    assert_eq!(matrix(&ss["A"]).len(), 5, "[u, u̇, x_a]");
    assert_eq!(matrix(&ss["D"]).len(), 5, "[u, u̇, load]");
    assert_eq!(matrix(&ss["D"])[0].len(), 3, "[e, f]");
    for omega in [0.7, 13.0, 24.0, 60.0] {
        let got = dense_response(&ss, C::new(0.0, omega));
        let want = expected(omega);
        for i in 0..5 {
            for j in 0..3 {
                let scale = want[i].iter().map(|z| z.abs()).fold(1e-12, f64::max);
                assert!(
                    (got[i][j] - want[i][j]).abs() < 1e-10 * scale,
                    "ω = {omega}: ({i}, {j}) {:?} vs {:?}",
                    got[i][j],
                    want[i][j]
                );
            }
        }
    }

    // a force ramped to 1 on coordinate 0 over one step, then held: at the end of the
    // record the displacement is the static one, (K − q Re H_ss(0))⁻¹ f
    let h = 0.01;
    let steps = 4000;
    let inputs: Vec<Value> = (0..steps)
        .map(|k| json!([0.0, if k == 0 { 0.0 } else { 1.0 }, 0.0]))
        .collect();
    let r = server
        .post(
            &format!("/v1/models/{model_id}/simulate"),
            &json!({"time_step": h, "inputs": inputs}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let response: Value = r.json().await.unwrap();
    let time = response["time"].as_array().unwrap();
    let outputs = response["outputs"].as_array().unwrap();
    assert_eq!(time.len(), steps);
    assert_eq!(outputs.len(), steps);
    assert!((time[steps - 1].as_f64().unwrap() - h * (steps - 1) as f64).abs() < 1e-12);
    let last = outputs[steps - 1].as_array().unwrap();
    let statics = expected(0.0);
    for i in 0..2 {
        let want = statics[i][1].re;
        let got = last[i].as_f64().unwrap();
        assert!(
            (got - want).abs() < 1e-6 * want.abs(),
            "u{i}: {got} vs {want}"
        );
    }
    // the first sample is the initial state (zero) and the zero input
    assert!(outputs[0]
        .as_array()
        .unwrap()
        .iter()
        .all(|y| y.as_f64() == Some(0.0)));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_aeroelastic_jobs_and_simulations_name_the_field() {
    let server = Server::start(&[]);
    let aero = server.import_model(&aero_model()).await;
    let with = |key: &str, value: Value| {
        let mut o = options();
        o[key] = value;
        o
    };
    let with_structure = |key: &str, value: Value| {
        let mut s = structure();
        s[key] = value;
        with("structure", s)
    };
    let eye3 = json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let eye4 = json!([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0]
    ]);
    let cases = [
        (with_structure("mass", eye3), "options.structure.stiffness"),
        (
            with(
                "structure",
                json!({"mass": eye4.clone(), "stiffness": eye4}),
            ),
            "options.structure.mass",
        ),
        (
            with_structure("mass", json!([[2.0, 0.5], [0.3, 1.0]])),
            "options.structure.mass",
        ),
        (
            with_structure("mass", json!([[1.0, 0.0], [0.0, -1.0]])),
            "options.structure.mass",
        ),
        (with("velocity", json!(0.0)), "options.velocity"),
        (with("density", json!(-1.0)), "options.density"),
        (with("mach", json!(0.5)), "options.mach"),
        (with("typo", json!(1)), "options.typo"),
    ];
    for (options, field) in cases {
        let r = aeroelastic(&server, &aero, options.clone()).await;
        assert_eq!(r.status(), 422, "{field}");
        assert_problem(r, 422, Some(field)).await;
    }
    // a model not in reduced frequency
    let physical = server.import_model(&read_data("controller8.json")).await;
    let r = aeroelastic(&server, &physical, options()).await;
    assert_problem(r, 422, Some("model_id")).await;

    // simulate: a D2 model, a bad time step, a ragged input, a wrong initial state
    let mut with_d2 = aero_model();
    with_d2["D2"] = json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let d2 = server.import_model(&with_d2).await;
    let simulate = |id: String, body: Value| {
        let server = &server;
        async move {
            server
                .post(&format!("/v1/models/{id}/simulate"), &body)
                .await
        }
    };
    let ok_inputs = json!([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]);
    let r = simulate(d2, json!({"time_step": 0.1, "inputs": ok_inputs})).await;
    assert_problem(r, 422, Some("model_id")).await;
    let r = simulate(aero.clone(), json!({"time_step": 0.0, "inputs": ok_inputs})).await;
    assert_problem(r, 422, Some("time_step")).await;
    // overflows are the request's (schemathesis found a 500 here): with an unstable pole at
    // +10, h·A at the largest double as the time step; a record whose last time passes the
    // largest double; e^(10 t) passing it after t ≈ 71 inside a 100-step record with h = 1
    let mut unstable = aero_model();
    unstable["A"] = json!([[10.0]]);
    let unstable = server.import_model(&unstable).await;
    let r = simulate(
        unstable.clone(),
        json!({"time_step": f64::MAX, "inputs": []}),
    )
    .await;
    assert_problem(r, 422, Some("time_step")).await;
    let three = json!([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
    let r = simulate(
        aero.clone(),
        json!({"time_step": f64::MAX, "inputs": three}),
    )
    .await;
    assert_problem(r, 422, Some("time_step")).await;
    let long: Vec<Value> = (0..100).map(|_| json!([1.0, 0.0, 0.0])).collect();
    let r = simulate(unstable, json!({"time_step": 1.0, "inputs": long})).await;
    assert_problem(r, 422, Some("inputs")).await;
    let r = simulate(
        aero.clone(),
        json!({"time_step": 0.1, "inputs": [[0.0, 0.0, 0.0], [1.0]]}),
    )
    .await;
    assert_problem(r, 422, Some("inputs[1]")).await;
    let r = simulate(
        aero.clone(),
        json!({"time_step": 0.1, "inputs": ok_inputs, "initial_state": [0.0, 1.0]}),
    )
    .await;
    assert_problem(r, 422, Some("initial_state")).await;
    let r = simulate(
        "no-such-model".into(),
        json!({"time_step": 0.1, "inputs": ok_inputs}),
    )
    .await;
    assert_eq!(r.status(), 404);
}
