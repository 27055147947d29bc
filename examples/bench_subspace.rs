//! Release-mode timings of the subspace family (issue 25; asserts nothing about time).
//!
//! cargo run --release --features bench --example bench_subspace [ORDER]
//! cargo run --release --features bench --example bench_subspace -- --fsid FSID_DIR PYTHON
//!
//! The second form times `subspace` on random40.json at order 40 and, in the same run,
//! McKelvey's fsid (`examples/bench_subspace_fsid.py`, with the folder holding fsid.py and the
//! PYTHON of a venv with numpy), and prints the ratio.
//!
//! Paper 001 §VII.A's random model at ORDER (default 60) states: ORDER/2 modes of damping 0.1
//! at natural frequencies 0.1–5 Hz in equal steps, random complex residue directions, a full
//! rank D, 7 outputs × 11 inputs, 200 points on 0–10 Hz. `subspace` and `stable_subspace` on
//! the stable model and on its twin with every other mode mirrored (where the constraint is
//! active), `sidort` and `sidpev` on the twin with its unstable poles imposed and on the stable
//! model with its 40 % lowest poles imposed (paper 001 §VII.A). Wall time of the engine call
//! and the normalized error (paper 001 eq. 53) of the model's response, computed here.

#[path = "common/anchor_data.rs"]
mod anchor_data;

use std::time::Instant;

use faer::{c64, Mat};

use aerorom::numerics::linalg::rng::Rng;
use aerorom::numerics::models::data::Response;
use aerorom::numerics::models::evaluate::Evaluator;
use aerorom::numerics::models::metrics::normalized_error;
use aerorom::numerics::realization::{identify, Complement, SubspaceMethod, SubspaceOptions};
use aerorom::numerics::{FrequencyData, NoMonitor};

const N_Y: usize = 7;
const N_U: usize = 11;

fn poles(order: usize, mirrored: impl Fn(usize) -> bool) -> Vec<c64> {
    let pairs = order / 2;
    let zeta: f64 = 0.1;
    (0..pairs)
        .flat_map(|k| {
            let step = (5.0 - 0.1) * k as f64 / (pairs.max(2) - 1) as f64;
            let w = std::f64::consts::TAU * (0.1 + step);
            let re = if mirrored(k) { zeta * w } else { -zeta * w };
            let im = w * (1.0 - zeta * zeta).sqrt();
            [c64::new(re, im), c64::new(re, -im)]
        })
        .collect()
}

fn response(poles: &[c64]) -> Response {
    let n = poles.len();
    let mut rng = Rng::new(60);
    let b = Mat::<c64>::from_fn(n, N_U, |_, _| c64::new(rng.normal(), rng.normal()));
    let c = Mat::<c64>::from_fn(N_Y, n, |_, _| c64::new(rng.normal(), rng.normal()));
    let d = Mat::<f64>::from_fn(N_Y, N_U, |_, _| rng.normal());
    let omegas: Vec<f64> = (0..200)
        .map(|k| std::f64::consts::TAU * 10.0 * k as f64 / 199.0)
        .collect();
    let values = omegas
        .iter()
        .map(|&w| {
            let s = c64::new(0.0, w);
            Mat::from_fn(N_Y, N_U, |i, j| {
                // pairs share conjugate directions: rows 2k and 2k + 1
                let mut h = c64::new(d[(i, j)], 0.0);
                for k in (0..n).step_by(2) {
                    let r = c[(i, k)] * b[(k, j)] * poles[k].re.abs();
                    h += r / (s - poles[k]) + r.conj() / (s - poles[k + 1]);
                }
                h
            })
        })
        .collect();
    Response { omegas, values }
}

fn run(label: &str, data: &Response, method: SubspaceMethod, order: usize, imposed: &[c64]) {
    let options = SubspaceOptions {
        method,
        order: Some(order),
        tolerance: 1e-8,
        imposed: imposed.to_vec(),
        complement: Complement::LeftEigenvectors,
    };
    let start = Instant::now();
    let fit = identify(data, &options, &NoMonitor);
    let seconds = start.elapsed().as_secs_f64();
    match fit {
        Ok(fit) => {
            let got = Evaluator::from_pole_residue(&fit.ode)
                .eval_imaginary_axis(&data.omegas)
                .unwrap_or_default();
            let error = normalized_error(&data.values, &got).unwrap_or(f64::NAN);
            let stable = fit.ode.poles().iter().all(|p| p.re < 0.0);
            println!(
                "{label:<44} {:>16} {seconds:>8.3} s  error {error:.2e}  stable {stable}",
                method.as_str()
            );
        }
        Err(e) => println!(
            "{label:<44} {:>16} {seconds:>8.3} s  failed: {e}",
            method.as_str()
        ),
    }
}

fn load_random40() -> FrequencyData {
    let path = format!("{}/tests/data/random40.json", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).expect("random40.json");
    let value = aerorom::contract::json::parse_json_lenient(&bytes).expect("JSON");
    aerorom::contract::dataset::validate_dataset(&value)
        .expect("dataset")
        .data
}

/// The median of `repetitions` wall times of `subspace` at `order`, and the model's error.
fn time_subspace(data: &Response, order: usize, repetitions: usize) -> (f64, f64) {
    let options = SubspaceOptions {
        method: SubspaceMethod::Subspace,
        order: Some(order),
        tolerance: 1e-8,
        imposed: Vec::new(),
        complement: Complement::LeftEigenvectors,
    };
    let mut times = Vec::new();
    let mut error = f64::NAN;
    for _ in 0..repetitions {
        let start = Instant::now();
        let fit = identify(data, &options, &NoMonitor).expect("subspace fit");
        times.push(start.elapsed().as_secs_f64());
        let got = Evaluator::from_pole_residue(&fit.ode)
            .eval_imaginary_axis(&data.omegas)
            .expect("response");
        error = normalized_error(&data.values, &got).expect("error");
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], error)
}

/// fsid on the same data, order and bilinear map: its JSON line, or why not.
fn fsid(
    folder: &str,
    python: &str,
    data: &Response,
    order: usize,
) -> Result<serde_json::Value, String> {
    let path = anchor_data::write_anchor_data("bench_fsid", &data.omegas, &data.values)?;
    let mut positive: Vec<f64> = data.omegas.iter().copied().filter(|w| *w > 0.0).collect();
    positive.sort_by(f64::total_cmp);
    let alpha = positive[positive.len() / 2];
    let args = [
        folder.to_string(),
        path.display().to_string(),
        order.to_string(),
        alpha.to_string(),
        "5".to_string(),
    ];
    anchor_data::run_anchor(python, "bench_subspace_fsid.py", &args, &path)
}

fn against_fsid(folder: &str, python: &str) {
    let data = Response::from_data(&load_random40(), 0);
    let (seconds, error) = time_subspace(&data, 40, 5);
    println!(
        "aerorom subspace, random40 order 40: {:.1} ms median of 5, error {error:.2e}",
        seconds * 1e3
    );
    match fsid(folder, python, &data, 40) {
        Ok(v) => {
            let theirs = v["seconds"].as_f64().unwrap_or(f64::NAN);
            println!(
                "fsid ffsid (CT, same α, q = n + 1), same data: {:.1} ms median of 5, order {}, error {:.2e}, stable {}; aerorom / fsid = {:.3}",
                theirs * 1e3,
                v["order"],
                v["error"].as_f64().unwrap_or(f64::NAN),
                v["stable"],
                seconds / theirs
            );
        }
        Err(e) => println!("fsid did not run: {e}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--fsid") {
        match (args.get(i + 1), args.get(i + 2)) {
            (Some(folder), Some(python)) => against_fsid(folder, python),
            _ => eprintln!("--fsid needs FSID_DIR and PYTHON"),
        }
        return;
    }
    let order: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(60);
    let stable_poles = poles(order, |_| false);
    let twin_poles = poles(order, |k| k % 2 == 1);
    let stable = response(&stable_poles);
    let twin = response(&twin_poles);
    let unstable: Vec<c64> = twin_poles.iter().copied().filter(|p| p.re > 0.0).collect();
    let lowest: Vec<c64> = stable_poles[..(2 * (order * 2 / 10)).min(order)].to_vec();
    println!("order {order}, {N_Y} × {N_U}, 200 points");
    for method in [SubspaceMethod::Subspace, SubspaceMethod::Stable] {
        run("stable model", &stable, method, order, &[]);
        run("half-unstable twin", &twin, method, order, &[]);
    }
    for method in [SubspaceMethod::Sidort, SubspaceMethod::Sidpev] {
        run(
            "twin, unstable poles imposed",
            &twin,
            method,
            order,
            &unstable,
        );
        run(
            "stable model, 40 % lowest poles imposed",
            &stable,
            method,
            order,
            &lowest,
        );
    }
}
