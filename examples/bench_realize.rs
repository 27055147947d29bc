//! Release-mode benchmark of `realize` (not a test: it asserts nothing about time).
//!
//! cargo run --release --example bench_realize
//!
//! Cases: random40 with block and with svd directions, and a synthetic irrational 3 × 2 set of
//! 2000 frequencies (a flexible model with an input delay, paper 004 §2) with svd directions.
//! For each: median wall time over repetitions, the time per stage, and the accuracy reached.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use faer::{c64, Mat};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::parse_json_lenient;
use aerorom::numerics::models::metrics::normalized_error;
use aerorom::numerics::{
    realize, Form, FrequencyData, FrequencyUnit, Monitor, RealizeOptions, Sample, Tangential,
};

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

fn bench(label: &str, data: &FrequencyData, options: &RealizeOptions, repetitions: usize) {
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
        let descriptor_error = normalized_error(&data.samples[0].values, &descriptor_values);
        quality = Some((
            model.quality.normalized_error,
            descriptor_error,
            model.descriptor.order(),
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
}

fn load(name: &str) -> FrequencyData {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).expect("reference data");
    let value = parse_json_lenient(&bytes).expect("JSON");
    validate_dataset(&value).expect("dataset").data
}

/// A 3 × 2 flexible model (12 modes, 1–100 rad/s, damping 0.02) whose second input is delayed
/// by 50 ms: H(s) = C (sI − A)⁻¹ B diag(1, e^{−0.05 s}), at 2000 log-spaced ω in [1e-2, 1e3].
fn delayed_flexible(n_points: usize) -> FrequencyData {
    let modes: Vec<(f64, [f64; 3], [f64; 2])> = (0..12)
        .map(|m| {
            let w = 10f64.powf(2.0 * m as f64 / 11.0);
            let t = m as f64;
            (
                [(t * 0.7).sin(), (t * 1.3).cos(), (t * 2.1 + 0.5).sin()],
                [(t * 0.9 + 0.2).cos(), (t * 1.7).sin() + 0.3],
            )
                .into_with(w)
        })
        .collect();
    let omegas: Vec<f64> = (0..n_points)
        .map(|k| 10f64.powf(-2.0 + 5.0 * k as f64 / (n_points - 1) as f64))
        .collect();
    let values = omegas
        .iter()
        .map(|&w| {
            let s = c64::new(0.0, w);
            let delay = (-s * 0.05).exp();
            Mat::from_fn(3, 2, |i, j| {
                let mut h = c64::new(0.0, 0.0);
                for (wm, c, b) in &modes {
                    h += c[i] * b[j] * wm * wm / (s * s + 2.0 * 0.02 * wm * s + wm * wm);
                }
                if j == 1 {
                    h * delay
                } else {
                    h
                }
            })
        })
        .collect();
    FrequencyData::new(
        FrequencyUnit::RadPerS,
        omegas,
        vec![Sample { mach: None, values }],
    )
    .expect("valid")
}

trait IntoWith {
    fn into_with(self, w: f64) -> (f64, [f64; 3], [f64; 2]);
}

impl IntoWith for ([f64; 3], [f64; 2]) {
    fn into_with(self, w: f64) -> (f64, [f64; 3], [f64; 2]) {
        (w, self.0, self.1)
    }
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
    bench(
        "delayed flexible 3 × 2, 1000 points, svd directions",
        &delayed1000,
        &svd_irrational,
        3,
    );
}
