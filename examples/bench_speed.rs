//! The rows of issue 24's speed table that concern model selection (item 1) and the
//! Loewner-driven discretization (item 3), timed, with fit and held-out errors.
//!
//!     cargo run --release --features bench --example bench_speed [-- ROW...]
//!
//! ROW is one of `defaults`, `states8`, `states16` (the 12-frequency 4 × 4 strip wing of
//! examples/common/wing.rs), `qhh` (the defaults on a 10 × 10, 15-frequency strip-wing set
//! built the same way with ten modes, in the manner of a NASTRAN QHH), `discretize` (Loewner
//! discretization at h = 0.05 s of flexible300 and of the random40 model, each reduced to 10
//! states by balanced truncation); none: all of them. The fit error is the worst relative
//! error ‖Ĥ − H‖_F/‖H‖_F at the data, the held-out error issue 8's leave-one-out figure as the
//! engine reports it. THREADS=n sets the engine's thread budget (default: every core).

#[path = "common/wing.rs"]
mod wing;

use std::time::Instant;

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::parse_json_lenient;
use aerorom::numerics::discretization::{
    discretize, DiscretizeMethod, DiscretizeOptions, LoewnerDriven,
};
use aerorom::numerics::models::data::Response;
use aerorom::numerics::realization::realize_selected;
use aerorom::numerics::realization::Selection;
use aerorom::numerics::reduction::{reduce, ReduceMethod, ReduceOptions, TargetOrder};
use aerorom::numerics::threads::{sequential_kernels, with_budget};
use aerorom::numerics::{FrequencyData, NoMonitor, RealizeOptions, Stabilize, StateSpace};
use faer::{c64, Mat};
use serde_json::Value;

fn load(name: &str) -> FrequencyData {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).expect("data file");
    let value = parse_json_lenient(&bytes).expect("JSON");
    validate_dataset(&value).expect("dataset").data
}

/// The 12-frequency 4 × 4 strip wing of issue 8 (M of the second possio_check sample).
fn wing_4x4() -> Response {
    let check = load("possio_check.json");
    let section = Response::from_data(&check, 1);
    let idx = wing::nearest_indices(&check.frequencies, &wing::DLM_REDUCED_FREQUENCIES);
    let values: Vec<_> = idx.iter().map(|&k| section.values[k].clone()).collect();
    Response {
        omegas: idx.iter().map(|&k| section.omegas[k]).collect(),
        values: wing::strip_wing(&values, 4),
    }
}

/// Reduced frequencies a NASTRAN flutter deck would list for a QHH (15, dense at low k).
const QHH_REDUCED_FREQUENCIES: [f64; 15] = [
    1e-4, 0.005, 0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.1, 1.5,
];

/// Mode m of ten (h, θ, β) at span fraction y: four bending, three torsion, two control-surface
/// rotations and a coupled mode, as a NASTRAN model's lowest ten would be.
fn qhh_mode(m: usize, y: f64) -> [f64; 3] {
    let pi = std::f64::consts::PI;
    let step = |from: f64| if y > from { 1.0 } else { 0.0 };
    match m {
        0 => [y * y, 0.0, 0.0],
        1 => [0.0, (0.5 * pi * y).sin(), 0.0],
        2 => [y * y * (1.0 - 1.6 * y), 0.0, 0.0],
        3 => [0.0, 0.0, step(0.5)],
        4 => [0.0, (1.5 * pi * y).sin(), 0.0],
        5 => [0.3 * y * y * y, 0.2 * (pi * y).sin(), 0.0],
        6 => [(2.5 * pi * y).sin() * y, 0.0, 0.0],
        7 => [0.0, (2.5 * pi * y).sin(), 0.0],
        8 => [0.0, 0.0, step(0.75)],
        _ => [0.5 * y * (2.0 * pi * y).cos(), 0.3 * y, 0.1 * step(0.5)],
    }
}

/// The 10 × 10 generalized matrix over 20 strips, as `wing::strip_wing` builds its sets.
fn qhh_10x10() -> Response {
    let check = load("possio_check.json");
    let section = Response::from_data(&check, 1);
    let idx = wing::nearest_indices(&check.frequencies, &QHH_REDUCED_FREQUENCIES);
    let strips = 20;
    let values = idx
        .iter()
        .map(|&k| {
            let a = &section.values[k];
            let mut q = Mat::<c64>::zeros(10, 10);
            for s in 0..strips {
                let y = (s as f64 + 0.5) / strips as f64;
                let phi: Vec<[f64; 3]> = (0..10).map(|m| qhh_mode(m, y)).collect();
                for m in 0..10 {
                    for n in 0..10 {
                        let mut v = c64::new(0.0, 0.0);
                        for i in 0..3 {
                            for j in 0..3 {
                                v += a[(i, j)] * (phi[m][i] * phi[n][j]);
                            }
                        }
                        q[(m, n)] += v / strips as f64;
                    }
                }
            }
            q
        })
        .collect();
    Response {
        omegas: idx.iter().map(|&k| section.omegas[k]).collect(),
        values,
    }
}

fn realize_row(label: &str, response: &Response, selection: Selection) {
    let options = RealizeOptions {
        selection,
        ..RealizeOptions::default()
    };
    let t = Instant::now();
    match realize_selected(response, &options, &NoMonitor) {
        Ok(m) => {
            let q = &m.quality;
            let held = q.validation.as_ref();
            println!(
                "{label:<44} {:>7.2} s  {:>4} states  fit {:.3e}  held-out {}{}",
                t.elapsed().as_secs_f64(),
                q.states,
                q.fit_error,
                held.map_or("-".into(), |h| format!("{:.3e}", h.error)),
                held.and_then(|h| h.refinement)
                    .map_or(String::new(), |r| format!("  ({})", r.as_str()))
            );
        }
        Err(e) => println!(
            "{label:<44} failed after {:.1} s: {e}",
            t.elapsed().as_secs_f64()
        ),
    }
}

fn matrix(value: &Value) -> Mat<f64> {
    let rows = value.as_array().map(Vec::as_slice).unwrap_or(&[]);
    let n_cols = rows
        .first()
        .and_then(|r| r.as_array())
        .map_or(0, |r| r.len());
    Mat::from_fn(rows.len(), n_cols, |i, j| {
        rows[i][j].as_f64().unwrap_or(f64::NAN)
    })
}

fn flexible300() -> StateSpace {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/flexible300.json");
    let json: Value =
        serde_json::from_slice(&std::fs::read(path).expect("flexible300.json")).expect("JSON");
    StateSpace {
        e: None,
        a: matrix(&json["A"]),
        b: matrix(&json["B"]),
        c: matrix(&json["C"]),
        d: matrix(&json["D"]),
        d1: None,
        d2: None,
    }
}

/// random40.json realized as the README's walk-through does (the defaults: its Loewner
/// tolerance model), in ODE form.
fn random40() -> Option<StateSpace> {
    let data = load("random40.json");
    let response = Response::from_data(&data, 0);
    let options = RealizeOptions {
        selection: Selection::Auto,
        ..RealizeOptions::default()
    };
    let t = Instant::now();
    let m = realize_selected(&response, &options, &NoMonitor).ok()?;
    println!(
        "{:<44} {:>7.2} s  {:>4} states  fit {:.3e}",
        "random40 realized (defaults)",
        t.elapsed().as_secs_f64(),
        m.quality.states,
        m.quality.fit_error
    );
    Some(m.ode.to_state_space())
}

fn discretize_row(label: &str, model: &StateSpace) {
    let reduced = match reduce(
        model,
        &ReduceOptions::new(ReduceMethod::BalancedTruncation, TargetOrder::Order(10)),
        &NoMonitor,
    ) {
        Ok(r) => r.model,
        Err(e) => {
            println!("{label:<44} reduction failed: {e}");
            return;
        }
    };
    let options = DiscretizeOptions {
        sampling_time: 0.05,
        method: DiscretizeMethod::Loewner(LoewnerDriven {
            points: 200,
            size: None,
            stabilize: Stabilize::Mirror,
        }),
    };
    let t = Instant::now();
    match discretize(&reduced, &options, &NoMonitor) {
        Ok(d) => println!(
            "{label:<44} {:>7.2} s  {:>4} states  eq. (36) error {:.4e}  max |z| {:.6}",
            t.elapsed().as_secs_f64(),
            d.quality.states,
            d.quality.error,
            d.quality.largest_pole_modulus
        ),
        Err(e) => println!("{label:<44} failed: {e}"),
    }
}

fn main() {
    sequential_kernels();
    let rows: Vec<String> = std::env::args().skip(1).collect();
    let wants = |row: &str| rows.is_empty() || rows.iter().any(|r| r == row);
    let threads = std::env::var("THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    println!("thread budget {threads}");
    with_budget(threads, || {
        let wing = wing_4x4();
        if wants("defaults") {
            realize_row("4×4 wing, 12 k: defaults", &wing, Selection::Auto);
        }
        if wants("states8") {
            realize_row(
                "4×4 wing, 12 k: {\"states\": 8}",
                &wing,
                Selection::States(8),
            );
        }
        if wants("states16") {
            realize_row(
                "4×4 wing, 12 k: {\"states\": 16}",
                &wing,
                Selection::States(16),
            );
        }
        if wants("qhh") {
            realize_row(
                "10×10 QHH-like, 15 k: defaults",
                &qhh_10x10(),
                Selection::Auto,
            );
        }
        if wants("discretize") {
            discretize_row("flexible300 → 10 states → loewner h 0.05", &flexible300());
            if let Some(model) = random40() {
                discretize_row("random40 → 10 states → loewner h 0.05", &model);
            }
        }
    });
}
