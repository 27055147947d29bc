//! Release-mode benchmark of the parametric models (not a test).
//!
//! cargo run --release --features bench --example bench_parametric
//!
//! On possio_train.json: building the model, instantiating it at a new Mach (interpolation plus
//! ODE form: the step on the service's request path), and evaluating an instance at 10 000
//! frequencies; for the global basis, transfer-matrix interpolation and LPV models (8 and 12
//! states, degrees 8 and 18).

use std::time::{Duration, Instant};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::parse_json_lenient;
use aerorom::numerics::models::evaluate::Evaluator;
use aerorom::numerics::parametric::{build, Method};
use aerorom::numerics::realization::{FitMethod, Selection};
use aerorom::numerics::{NoMonitor, RealizeOptions};

fn median(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn time<T>(repetitions: usize, mut f: impl FnMut() -> T) -> f64 {
    median(
        (0..repetitions)
            .map(|_| {
                let start = Instant::now();
                std::hint::black_box(f());
                start.elapsed()
            })
            .collect(),
    )
}

fn main() {
    let path = format!(
        "{}/tests/data/possio_train.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let bytes = std::fs::read(path).expect("reference data");
    let data = validate_dataset(&parse_json_lenient(&bytes).expect("JSON"))
        .expect("dataset")
        .data;
    let frequencies: Vec<f64> = (0..10_000)
        .map(|k| 1e-4 * 10f64.powf(4.5 * k as f64 / 9_999.0))
        .collect();
    let with_tolerance = |tolerance| RealizeOptions {
        tolerance,
        ..Default::default()
    };
    let mut cases = vec![
        (
            "global basis, tolerance 1e-6".to_string(),
            Method::GlobalBasis,
            with_tolerance(1e-6),
        ),
        (
            "transfer-matrix interpolation, tolerance 1e-8".to_string(),
            Method::TmInterpolation,
            with_tolerance(1e-8),
        ),
    ];
    for (states, degree) in [(8, 8), (8, 18), (12, 8), (12, 18)] {
        // the options an `lpv` job resolves to: minimum-state local fits, lags optimized
        let options = RealizeOptions {
            method: FitMethod::MinimumState {
                lags: None,
                optimize_lags: true,
            },
            selection: Selection::States(states),
            validate: false,
            ..Default::default()
        };
        cases.push((
            format!("LPV, {states} states, degree {degree}"),
            Method::Lpv { degree },
            options,
        ));
    }
    for (label, method, options) in cases {
        let build_ms = time(3, || {
            build(&data, method, &options, &NoMonitor).expect("model")
        });
        let model = build(&data, method, &options, &NoMonitor).expect("model");
        let mut k = 0;
        let instantiate_ms = time(21, || {
            k += 1;
            model
                .instantiate(0.123 + 0.01 * k as f64)
                .expect("instance")
        });
        let instance = model.instantiate(0.52).expect("instance");
        let evaluator = Evaluator::from_pole_residue(&instance.ode);
        let evaluate_ms = time(5, || {
            evaluator.eval_imaginary_axis(&frequencies).expect("finite")
        });
        println!(
            "{label}: build {build_ms:.1} ms; instantiate at a new Mach {instantiate_ms:.2} ms (ODE order {}); evaluate 10 000 frequencies {evaluate_ms:.2} ms",
            instance.ode.order()
        );
    }
}
