//! Balanced truncation timed stage by stage (issue 9): flexible300 and generated structural
//! models of 1000 and 2000 states (lightly damped modes, ζ ≈ 0.02, random B and C, modal
//! blocks rotated by a random orthogonal matrix so that A is dense). At 300 states also IRKA
//! and frequency-limited reduction over [1, 10] rad/s: time, iterations, errors.
//!
//! Then issue 24 item 2, large dense models: A = 10·G/√n − 11·I (G standard normal, seed
//! 24 + n; poles fill the disc of radius 10 about −11), B n × 2, C 2 × n standard normal,
//! reduced to 20 states by the Schur path (Hammarling, `reduce_with_dense_threshold` at
//! usize::MAX), by the Schur-free sign-function path (with faer's default threads and with
//! one), and by SLICOT AB09AD through slycot in the same run
//! (examples/bench_reduce_slicot.py, with OPENBLAS_NUM_THREADS=1 and with OpenBLAS's default),
//! which also computes every reduced model's relative H2 error the same independent way.
//! `--crossover` times both paths at 100…500 states instead (DENSE_MIN_ORDER).
//!
//!     BENCH_PYTHON=/path/to/venv/bin/python cargo run --release --features bench --example bench_reduce \
//!         [-- sizes…] [--dense sizes…] [--crossover]

use std::time::Instant;

use aerorom::numerics::linalg::rng::Rng;
use aerorom::numerics::linalg::svd::orthonormal_columns;
use aerorom::numerics::reduction::{
    reduce, reduce_with_dense_threshold, ReduceMethod, ReduceOptions, Reduction, TargetOrder,
};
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

/// Sizes before `--dense` (structural models) and after it (dense random models).
fn sizes() -> (Vec<usize>, Vec<usize>) {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let split = args
        .iter()
        .position(|a| a == "--dense")
        .unwrap_or(args.len());
    let parse =
        |part: &[String]| -> Vec<usize> { part.iter().filter_map(|a| a.parse().ok()).collect() };
    let (structural, dense) = (
        parse(&args[..split]),
        parse(args.get(split..).unwrap_or(&[])),
    );
    let given =
        split < args.len() || !structural.is_empty() || args.iter().any(|a| a == "--crossover");
    if given {
        (structural, dense)
    } else {
        (vec![300, 1000, 2000], vec![1000, 2000])
    }
}

fn main() {
    if std::env::args().any(|a| a == "--crossover") {
        let (sizes, _) = sizes();
        crossover(&sizes);
        return;
    }
    let (sizes, dense) = sizes();
    structural_table(&sizes);
    for n in dense {
        dense_comparison(n);
    }
}

fn structural_table(sizes: &[usize]) {
    let stages = ["Schur", "Lyapunov", "SVD", "projection", "errors"];
    print!("{:>6} {:>5}", "states", "order");
    for s in stages {
        print!(" {s:>10}");
    }
    println!(" {:>10} {:>9} {:>9}", "total", "H2 err", "H∞ err");
    for &n in sizes {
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
                .find(|(name, _)| *name == s || (s == "Schur" && *name == "eigenvalues"))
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

/// A = 10·G/√n − 11·I, B n × 2, C 2 × n (seed 24 + n): dense, every pole safely stable, and
/// σ₂₁/σ₁ ≈ 1e-4, so that the H2 errors of order 20 are well above their rounding.
fn dense_model(n: usize) -> StateSpace {
    let mut rng = Rng::new(24 + n as u64);
    let scale = 10.0 / (n as f64).sqrt();
    let mut a = Mat::from_fn(n, n, |_, _| scale * rng.normal());
    for i in 0..n {
        a[(i, i)] -= 11.0;
    }
    let b = Mat::from_fn(n, 2, |_, _| rng.normal());
    let c = Mat::from_fn(2, n, |_, _| rng.normal());
    StateSpace {
        e: None,
        a,
        b,
        c,
        d: Mat::zeros(2, 2),
        d1: None,
        d2: None,
    }
}

/// (seconds, reduction) of balanced truncation to 20 states with the given threshold.
fn timed(model: &StateSpace, threshold: usize) -> Option<(f64, Reduction)> {
    let options = ReduceOptions::new(ReduceMethod::BalancedTruncation, TargetOrder::Order(20));
    let clock = Instant::now();
    match reduce_with_dense_threshold(model, &options, threshold, &NoMonitor) {
        Ok(r) => Some((clock.elapsed().as_secs_f64(), r)),
        Err(e) => {
            println!("  failed: {e}");
            None
        }
    }
}

fn stage(r: &Reduction, name: &str) -> f64 {
    r.quality
        .stage_seconds
        .iter()
        .find(|(s, _)| *s == name)
        .map_or(0.0, |(_, t)| *t)
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg").map_or_else(|_| "?".into(), |s| s.trim().into())
}

/// Old path, new path (default threads, one thread) and SLICOT on the dense model of n states.
fn dense_comparison(n: usize) {
    let dir = std::env::temp_dir().join(format!("aerorom_bench_reduce_n{n}"));
    if std::fs::create_dir_all(&dir).is_err() {
        println!("n = {n}: no directory {}", dir.display());
        return;
    }
    let model = dense_model(n);
    save(&dir, "", &model);
    println!("\nn = {n}, order 20 (load average {}):", load());
    println!(
        "  {:<26} {:>9} {:>9} {:>7} {:>8} {:>9} {:>8} {:>10}",
        "path", "Schur/eig", "Lyapunov", "SVD", "project", "reduction", "errors", "H2 (ours)"
    );
    let default = faer::get_global_parallelism();
    let runs: [(&str, usize, faer::Par); 3] = [
        ("old (Schur + Hammarling)", usize::MAX, default),
        ("new (sign function)", 0, default),
        ("new, 1 thread", 0, faer::Par::Seq),
    ];
    for (name, threshold, par) in runs {
        faer::set_global_parallelism(par);
        let outcome = timed(&model, threshold);
        faer::set_global_parallelism(default);
        let Some((_, r)) = outcome else { continue };
        let first = stage(&r, "Schur") + stage(&r, "eigenvalues");
        let parts = [
            first,
            stage(&r, "Lyapunov"),
            stage(&r, "SVD"),
            stage(&r, "projection"),
        ];
        println!(
            "  {name:<26} {:>9.2} {:>9.2} {:>7.2} {:>8.3} {:>9.2} {:>8.2} {:>10.6e}",
            parts[0],
            parts[1],
            parts[2],
            parts[3],
            parts.iter().sum::<f64>(),
            stage(&r, "errors"),
            r.quality.h2_error
        );
        let tag = if threshold == 0 { "new" } else { "old" };
        if !matches!(par, faer::Par::Seq) || matches!(default, faer::Par::Seq) {
            save(&dir, &format!("{tag}_"), &r.model);
        }
    }
    slicot(&dir, n);
}

/// examples/bench_reduce_slicot.py with one OpenBLAS thread, then with its default.
fn slicot(dir: &std::path::Path, n: usize) {
    let python = std::env::var("BENCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/bench_reduce_slicot.py"
    );
    for threads in [Some("1"), None] {
        let mut command = std::process::Command::new(&python);
        command.arg(script).arg(dir).arg("20");
        match threads {
            Some(t) => command.env("OPENBLAS_NUM_THREADS", t),
            None => command.env_remove("OPENBLAS_NUM_THREADS"),
        };
        if threads.is_none() {
            command.arg("--no-errors");
        }
        let status = command.status();
        if !matches!(status, Ok(s) if s.success()) {
            println!("  SLICOT (n = {n}) not run: {python} {script}: {status:?}");
            return;
        }
    }
}

/// Both paths at the given sizes (default 20…500 states): where the Schur-free path becomes the
/// faster. Each is the best of three runs (the machine is shared).
fn crossover(sizes: &[usize]) {
    let default = [20, 40, 60, 80, 100, 150, 200, 300, 500];
    let sizes = if sizes.is_empty() {
        &default[..]
    } else {
        sizes
    };
    println!(
        "{:>6} {:>10} {:>10}  (seconds without the errors stage)",
        "states", "old", "new"
    );
    for &n in sizes {
        let model = dense_model(n);
        let reduction = |threshold| {
            (0..3)
                .filter_map(|_| timed(&model, threshold).map(|(t, r)| t - stage(&r, "errors")))
                .reduce(f64::min)
        };
        let (old, new) = (reduction(usize::MAX), reduction(0));
        println!(
            "{n:>6} {:>10.3} {:>10.3}",
            old.unwrap_or(f64::NAN),
            new.unwrap_or(f64::NAN)
        );
    }
}

/// A matrix as NumPy's .npy (version 1.0, little-endian f64, Fortran order).
fn write_npy(path: &std::path::Path, m: faer::MatRef<'_, f64>) {
    let shape = format!("({}, {}), ", m.nrows(), m.ncols());
    let mut header = format!("{{'descr': '<f8', 'fortran_order': True, 'shape': {shape}}}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            bytes.extend(m[(i, j)].to_le_bytes());
        }
    }
    if let Err(e) = std::fs::write(path, bytes) {
        println!("  cannot write {}: {e}", path.display());
    }
}

fn save(dir: &std::path::Path, prefix: &str, m: &StateSpace) {
    write_npy(&dir.join(format!("{prefix}a.npy")), m.a.as_ref());
    write_npy(&dir.join(format!("{prefix}b.npy")), m.b.as_ref());
    write_npy(&dir.join(format!("{prefix}c.npy")), m.c.as_ref());
}
