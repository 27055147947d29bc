//! Discretization of controller8 (issue 10) by the four methods at h = 0.05 s (or the given
//! sampling times): paper 004 eq. (36) error, states, largest pole modulus and wall time; for
//! the Loewner-driven method also several `points` and `states`.
//!
//!     cargo run --release --features bench --example bench_discretize [-- h…]

use std::time::Instant;

use aerorom::numerics::discretization::{
    discretize, DiscretizeMethod, DiscretizeOptions, LoewnerDriven, LoewnerSize,
};
use aerorom::numerics::{NoMonitor, Stabilize, StateSpace};
use faer::Mat;
use serde_json::Value;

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

fn controller8() -> StateSpace {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/controller8.json");
    let bytes = std::fs::read(path).expect("tests/data/controller8.json");
    let json: Value = serde_json::from_slice(&bytes).expect("JSON");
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

fn run(model: &StateSpace, h: f64, label: &str, method: DiscretizeMethod) {
    let start = Instant::now();
    let options = DiscretizeOptions {
        sampling_time: h,
        method,
    };
    match discretize(model, &options, &NoMonitor) {
        Ok(d) => {
            let q = &d.quality;
            println!(
                "{label:<34} {:>10.5} {:>7} {:>10.6} {:>9.3} {:>9.3} {:>7}",
                q.error,
                q.states,
                q.largest_pole_modulus,
                q.method_seconds,
                start.elapsed().as_secs_f64(),
                q.grid_points
            );
        }
        Err(e) => println!("{label:<34} failed: {e}"),
    }
}

fn main() {
    let model = controller8();
    let steps: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let steps = if steps.is_empty() { vec![0.05] } else { steps };
    for h in steps {
        println!(
            "controller8, h = {h} s, ω_N = {:.3} rad/s",
            std::f64::consts::PI / h
        );
        println!(
            "{:<34} {:>10} {:>7} {:>10} {:>9} {:>9} {:>7}",
            "method", "eq. 36", "states", "max |z|", "method s", "total s", "grid"
        );
        run(&model, h, "zoh", DiscretizeMethod::Zoh);
        run(&model, h, "foh", DiscretizeMethod::Foh);
        run(
            &model,
            h,
            "tustin",
            DiscretizeMethod::Tustin { prewarp: None },
        );
        run(
            &model,
            h,
            "tustin, prewarp 45 rad/s",
            DiscretizeMethod::Tustin {
                prewarp: Some(45.0),
            },
        );
        for points in [100, 200, 400, 800] {
            for states in [6, 8] {
                run(
                    &model,
                    h,
                    &format!("loewner, {points} points, {states} states"),
                    DiscretizeMethod::Loewner(LoewnerDriven {
                        points,
                        size: Some(LoewnerSize::States(states)),
                        stabilize: Stabilize::Mirror,
                    }),
                );
            }
        }
        for (order, stabilize) in [
            (8, Stabilize::Mirror),
            (8, Stabilize::Hinf),
            (12, Stabilize::Mirror),
        ] {
            run(
                &model,
                h,
                &format!("loewner, 400 points, order {order}, {}", stabilize.as_str()),
                DiscretizeMethod::Loewner(LoewnerDriven {
                    points: 400,
                    size: Some(LoewnerSize::Order(order)),
                    stabilize,
                }),
            );
        }
    }
}
