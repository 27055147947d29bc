//! Balanced truncation timed stage by stage (issue 9): flexible300 and generated structural
//! models of 1000 and 2000 states (lightly damped modes, ζ ≈ 0.02, random B and C, modal
//! blocks rotated by a random orthogonal matrix so that A is dense). At 300 states also IRKA
//! and frequency-limited reduction over [1, 10] rad/s: time, iterations, errors.
//!
//!     cargo run --release --example bench_reduce [-- sizes…]

use std::time::Instant;

use aerorom::numerics::linalg::rng::Rng;
use aerorom::numerics::linalg::svd::orthonormal_columns;
use aerorom::numerics::reduction::{reduce, ReduceMethod, ReduceOptions, TargetOrder};
use aerorom::numerics::{NoMonitor, StateSpace};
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

fn flexible300() -> Option<StateSpace> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/flexible300.json");
    let json: Value = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
    Some(StateSpace {
        e: None,
        a: matrix(&json["A"]),
        b: matrix(&json["B"]),
        c: matrix(&json["C"]),
        d: matrix(&json["D"]),
        d1: None,
        d2: None,
    })
}

/// n/2 modes at frequencies log-spaced over 1–100 rad/s, ζ = 0.02, 3 inputs and outputs.
fn structural(n: usize, seed: u64) -> StateSpace {
    let mut rng = Rng::new(seed);
    let modes = n / 2;
    let mut a = Mat::<f64>::zeros(n, n);
    for k in 0..modes {
        let omega = 100f64.powf(k as f64 / (modes.max(2) - 1) as f64);
        let zeta = 0.02;
        let (re, im) = (-zeta * omega, omega * (1.0 - zeta * zeta).sqrt());
        a[(2 * k, 2 * k)] = re;
        a[(2 * k + 1, 2 * k + 1)] = re;
        a[(2 * k, 2 * k + 1)] = im;
        a[(2 * k + 1, 2 * k)] = -im;
    }
    let q = orthonormal_columns(Mat::from_fn(n, n, |_, _| rng.normal()).as_ref());
    let b = Mat::from_fn(n, 3, |_, _| rng.normal());
    let c = Mat::from_fn(3, n, |_, _| rng.normal());
    StateSpace {
        e: None,
        a: q.transpose() * &a * &q,
        b: q.transpose() * &b,
        c: &c * &q,
        d: Mat::zeros(3, 3),
        d1: None,
        d2: None,
    }
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![300, 1000, 2000]
    } else {
        sizes
    };
    let stages = ["Schur", "Lyapunov", "SVD", "projection", "errors"];
    print!("{:>6} {:>5}", "states", "order");
    for s in stages {
        print!(" {s:>10}");
    }
    println!(" {:>10} {:>9} {:>9}", "total", "H2 err", "H∞ err");
    for n in sizes {
        let (model, name) = match (n, flexible300()) {
            (300, Some(m)) => (m, "flexible300"),
            _ => (structural(n, n as u64), "generated"),
        };
        let order = 20;
        let options =
            ReduceOptions::new(ReduceMethod::BalancedTruncation, TargetOrder::Order(order));
        let clock = Instant::now();
        let reduction = match reduce(&model, &options, &NoMonitor) {
            Ok(r) => r,
            Err(e) => {
                println!("{n:>6}: {e}");
                continue;
            }
        };
        let total = clock.elapsed().as_secs_f64();
        let q = &reduction.quality;
        print!("{n:>6} {order:>5}");
        for s in stages {
            let t = q
                .stage_seconds
                .iter()
                .find(|(name, _)| *name == s)
                .map_or(f64::NAN, |(_, t)| *t);
            print!(" {t:>10.4}");
        }
        println!(
            " {total:>10.4} {:>9.4} {:>9.4}   ({name})",
            q.h2_error, q.hinf_error
        );
        if n == 300 {
            iterative(&model, order);
        }
    }
}

/// IRKA and frequency-limited reduction of the same model at the same order.
fn iterative(model: &StateSpace, order: usize) {
    let band = (1.0, 10.0);
    for method in [ReduceMethod::Irka, ReduceMethod::FrequencyLimited { band }] {
        let options = ReduceOptions::new(method, TargetOrder::Order(order));
        let clock = Instant::now();
        match reduce(model, &options, &NoMonitor) {
            Ok(r) => {
                let q = &r.quality;
                let iterations = q.stage_seconds.iter().find(|(s, _)| *s == "iterations");
                println!(
                    "       {:<18} order {order}: total {:.3} s (iterations {:.3} s), {} \
                     iterations, converged {}, H2 err {:.4}, H∞ err {:.4}{}",
                    method.as_str(),
                    clock.elapsed().as_secs_f64(),
                    iterations.map_or(f64::NAN, |(_, t)| *t),
                    q.iterations.unwrap_or(0),
                    q.converged.unwrap_or(false),
                    q.h2_error,
                    q.hinf_error,
                    q.band_h2_error
                        .map(|e| format!(", band {band:?} err {e:.4}"))
                        .unwrap_or_default()
                );
            }
            Err(e) => println!("       {}: {e}", method.as_str()),
        }
    }
}
