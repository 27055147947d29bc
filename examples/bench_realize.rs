//! Release-mode benchmark of `realize` (not a test: it asserts nothing about time).
//!
//! cargo run --release --features bench --example bench_realize
//!
//! Cases: random40 with block and with svd directions, and a synthetic irrational 3 × 2 set of
//! 2000 frequencies (a flexible model with an input delay, paper 004 §2) with svd directions.
//! For each: median wall time over repetitions, the time per stage, and the accuracy reached.
//!
//! cargo run --release --features bench --example bench_realize -- --pymor PYTHON
//!
//! also runs pyMOR's Loewner reductor (examples/bench_loewner_pymor.py, with the PYTHON of a
//! venv that has pymor) on the 1000-point delayed set in the same run and prints the ratio.

#[path = "common/anchor_data.rs"]
mod anchor_data;
#[path = "common/delayed.rs"]
mod delayed;

use delayed::delayed_flexible;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::parse_json_lenient;
use aerorom::numerics::models::metrics::normalized_error;
use aerorom::numerics::{realize, Form, FrequencyData, Monitor, RealizeOptions, Tangential};

/// Records when each checkpoint was reached, to say where the time goes.
struct StageClock {
    start: Instant,
    marks: Mutex<Vec<(f64, Duration)>>,
}

impl Monitor for StageClock {
    fn progress(&self, fraction: f64) {
        if let Ok(mut marks) = self.marks.lock() {
            marks.push((fraction, self.start.elapsed()));
        }
    }
    fn is_cancelled(&self) -> bool {
        false
    }
}

const STAGES: [(f64, &str); 5] = [
    (0.15, "pencil"),
    (0.6, "SVD bases"),
    (0.7, "projection"),
    (0.9, "ODE form"),
    (1.0, "quality"),
];

/// The median wall time in seconds.
fn bench(label: &str, data: &FrequencyData, options: &RealizeOptions, repetitions: usize) -> f64 {
    let mut totals = Vec::new();
    let mut stages = vec![Vec::new(); STAGES.len()];
    let mut quality = None;
    for _ in 0..repetitions {
        let clock = StageClock {
            start: Instant::now(),
            marks: Mutex::new(Vec::new()),
        };
        let model = realize(data, options, &clock).expect("realization");
        totals.push(clock.start.elapsed());
        let marks = clock.marks.lock().map(|m| m.clone()).unwrap_or_default();
        let mut previous = Duration::ZERO;
        for (k, (fraction, _)) in STAGES.iter().enumerate() {
            if let Some((_, t)) = marks.iter().find(|(f, _)| (f - fraction).abs() < 1e-9) {
                stages[k].push(*t - previous);
                previous = *t;
            }
        }
        let descriptor_values = model
            .evaluator(Form::Descriptor)
            .eval_imaginary_axis(&data.angular_frequencies())
            .expect("descriptor evaluation");
        let descriptor_error =
            normalized_error(&data.samples[0].values, &descriptor_values).expect("finite error");
        quality = Some((
            model.quality.normalized_error,
            descriptor_error,
            model.descriptor.as_ref().map_or(0, |d| d.order()),
            model.ode.order(),
            model.tangential,
        ));
    }
    let median = |v: &mut Vec<Duration>| {
        v.sort();
        v.get(v.len() / 2).copied().unwrap_or_default()
    };
    let total = median(&mut totals);
    let breakdown: Vec<String> = STAGES
        .iter()
        .zip(stages.iter_mut())
        .map(|((_, name), v)| format!("{name} {:.1} ms", median(v).as_secs_f64() * 1e3))
        .collect();
    if let Some((error, descriptor_error, descriptor, ode, tangential)) = quality {
        println!(
            "{label}: {:.1} ms median of {repetitions} ({tangential:?}; descriptor order {descriptor}, error {descriptor_error:.2e}; ODE order {ode}, error {error:.2e})\n    {}",
            total.as_secs_f64() * 1e3,
            breakdown.join(", ")
        );
    }
    total.as_secs_f64()
}

/// pyMOR on the same data and tolerance: its JSON line, or why not.
fn pymor(
    python: &str,
    data: &FrequencyData,
    tolerance: f64,
    mimo: &str,
    repetitions: usize,
) -> Result<serde_json::Value, String> {
    let path = anchor_data::write_anchor_data(
        "bench_loewner",
        &data.angular_frequencies(),
        &data.samples[0].values,
    )?;
    let args = [
        path.display().to_string(),
        tolerance.to_string(),
        repetitions.to_string(),
        mimo.to_string(),
    ];
    anchor_data::run_anchor(python, "bench_loewner_pymor.py", &args, &path)
}

fn load(name: &str) -> FrequencyData {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).expect("reference data");
    let value = parse_json_lenient(&bytes).expect("JSON");
    validate_dataset(&value).expect("dataset").data
}

fn main() {
    let random40 = load("random40.json");
    let block = RealizeOptions {
        tangential: Tangential::Block,
        tolerance: 1e-10,
        ..Default::default()
    };
    let svd = RealizeOptions {
        tangential: Tangential::Svd,
        tolerance: 1e-10,
        ..Default::default()
    };
    bench("random40, block directions", &random40, &block, 5);
    bench("random40, svd directions", &random40, &svd, 20);
    let delayed = delayed_flexible(2000);
    let svd_irrational = RealizeOptions {
        tangential: Tangential::Svd,
        tolerance: 1e-8,
        ..Default::default()
    };
    bench(
        "delayed flexible 3 × 2, 2000 points, svd directions",
        &delayed,
        &svd_irrational,
        3,
    );
    let delayed1000 = delayed_flexible(1000);
    let ours = bench(
        "delayed flexible 3 × 2, 1000 points, svd directions",
        &delayed1000,
        &svd_irrational,
        3,
    );
    let block_irrational = RealizeOptions {
        tangential: Tangential::Block,
        ..svd_irrational.clone()
    };
    let ours_block = bench(
        "delayed flexible 3 × 2, 1000 points, block directions",
        &delayed1000,
        &block_irrational,
        3,
    );
    let args: Vec<String> = std::env::args().collect();
    let Some(python) = args
        .iter()
        .position(|a| a == "--pymor")
        .and_then(|i| args.get(i + 1))
    else {
        return;
    };
    // tangential directions against pyMOR's random ones, whole blocks against its full ones
    for (mimo, ours, repetitions) in [("random", ours, 3), ("full", ours_block, 1)] {
        match pymor(python, &delayed1000, svd_irrational.tolerance, mimo, repetitions) {
            Ok(v) => println!(
                "pyMOR {} LoewnerReductor (mimo_handling {mimo}, even-odd, conjugate), same set and tol: {:.1} ms median of {repetitions}, order {}, error {:.2e}; aerorom / pyMOR = {:.3}",
                v["pymor"].as_str().unwrap_or("?"),
                v["seconds"].as_f64().unwrap_or(f64::NAN) * 1e3,
                v["order"],
                v["error"].as_f64().unwrap_or(f64::NAN),
                ours / v["seconds"].as_f64().unwrap_or(f64::NAN)
            ),
            Err(e) => println!("pyMOR ({mimo}) did not run: {e}"),
        }
    }
}
