//! Fit and held-out error per number of states on sparse aerodynamic data (issue 8).
//!
//! cargo run --release --features bench --example bench_states [-- STATES... | theodorsen]
//!
//! For each set: what the defaults give, then every method at every number of states with its
//! fit error (worst relative error at the data) and held-out error (leave one interior
//! frequency out, refit, measure there; worst over the frequencies), and the time per cell.

#[path = "common/wing.rs"]
mod wing;

use std::time::Instant;

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::parse_json_lenient;
use aerorom::numerics::models::data::Response;
use aerorom::numerics::models::evaluate::Evaluator;
use aerorom::numerics::realization::{compare, realize_selected};
use aerorom::numerics::realization::{fit_states, Search};
use aerorom::numerics::realization::{FitMethod, Selection, Weighting};
use aerorom::numerics::{FrequencyData, NoMonitor, RealizeOptions};

fn load(name: &str) -> FrequencyData {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).expect("data file");
    let value = parse_json_lenient(&bytes).expect("JSON");
    validate_dataset(&value).expect("dataset").data
}

fn sets() -> Vec<(String, Response)> {
    let mut sets = vec![(
        "ha145a_dlm 2×2, 21 k".to_string(),
        Response::from_data(&load("ha145a_dlm.json"), 0),
    )];
    let check = load("possio_check.json");
    for (sample, modes) in [(1, 3), (1, 4), (0, 6)] {
        let section = Response::from_data(&check, sample);
        let idx = wing::nearest_indices(&check.frequencies, &wing::DLM_REDUCED_FREQUENCIES);
        let values: Vec<_> = idx.iter().map(|&k| section.values[k].clone()).collect();
        let values = if modes == 3 {
            values
        } else {
            wing::strip_wing(&values, modes)
        };
        let mach = check.samples[sample].mach.unwrap_or(0.0);
        sets.push((
            format!("possio wing {modes}×{modes}, M {mach}, {} k", idx.len()),
            Response {
                omegas: idx.iter().map(|&k| section.omegas[k]).collect(),
                values,
            },
        ));
    }
    sets
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let states: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let states = if states.is_empty() {
        vec![4, 8, 16]
    } else {
        states
    };
    let options = RealizeOptions::default();
    if args.iter().any(|a| a == "theodorsen") {
        theodorsen(&options);
        return;
    }
    let methods = [
        FitMethod::Loewner,
        FitMethod::MinimumState {
            lags: None,
            optimize_lags: false,
        },
        FitMethod::MinimumState {
            lags: None,
            optimize_lags: true,
        },
        FitMethod::Roger { lags: None },
    ];
    let only: Option<usize> = std::env::var("SET").ok().and_then(|v| v.parse().ok());
    for (n, (name, response)) in sets().into_iter().enumerate() {
        if only.is_some_and(|o| o != n) {
            continue;
        }
        println!("{name}");
        let t = Instant::now();
        let auto = RealizeOptions {
            selection: Selection::Auto,
            ..options.clone()
        };
        if std::env::var("NO_AUTO").is_err() {
            match realize_selected(&response, &auto, &NoMonitor) {
                Ok(m) => {
                    for c in &m.quality.candidates {
                        println!(
                            "    sweep: {:>3} states, fit {:.3e}, held-out {}",
                            c.states,
                            c.fit_error,
                            c.validation_error
                                .map_or("-".into(), |e| format!("{e:.3e}"))
                        );
                    }
                    println!(
                        "  defaults (order \"auto\"): {} states, fit {:.3e}, held-out {}, {:.1} s",
                        m.quality.states,
                        m.quality.fit_error,
                        m.quality
                            .validation
                            .map_or("-".into(), |h| format!("{:.3e}", h.error)),
                        t.elapsed().as_secs_f64()
                    );
                }
                Err(e) => println!("  defaults: {e}"),
            }
        }
        // ONLY_LOEWNER=1: the Loewner rows alone; ONLY_AUTO=1: the defaults alone; SET=n: the
        // n-th set alone
        let methods: Vec<FitMethod> = if std::env::var("ONLY_AUTO").is_ok() {
            Vec::new()
        } else if std::env::var("ONLY_LOEWNER").is_ok() {
            vec![FitMethod::Loewner]
        } else {
            methods.to_vec()
        };
        for method in &methods {
            let rows = compare(
                &response,
                &options,
                std::slice::from_ref(method),
                &states,
                &NoMonitor,
            )
            .expect("compare");
            for r in rows {
                let optimized = matches!(
                    method,
                    FitMethod::MinimumState {
                        optimize_lags: true,
                        ..
                    }
                );
                println!(
                    "  {:<14}{:<10} {:>3} states: fit {:>10}  held-out {:>10}  {:>7.2} s {}",
                    r.method,
                    if optimized { "(opt)" } else { "" },
                    r.states,
                    r.fit_error.map_or("-".into(), |e| format!("{e:.3e}")),
                    r.validation_error
                        .map_or("-".into(), |e| format!("{e:.3e}")),
                    r.seconds,
                    r.note.unwrap_or_default()
                );
            }
        }
    }
}

fn theodorsen(options: &RealizeOptions) {
    let r = Response::from_data(&load("theodorsen.json"), 0);
    for weighting in [Weighting::Relative, Weighting::Absolute] {
        let options = RealizeOptions {
            weighting,
            ..options.clone()
        };
        for s in [4usize, 6, 8] {
            let t = Instant::now();
            let f = fit_states(&r, s, &options, Search::Thorough, &NoMonitor).expect("fit");
            let got = Evaluator::from_pole_residue(&f.model)
                .eval_imaginary_axis(&r.omegas)
                .expect("eval");
            let max_abs = r
                .values
                .iter()
                .zip(&got)
                .map(|(h, m)| (h[(0, 0)] - m[(0, 0)]).norm())
                .fold(0.0, f64::max);
            println!(
                "theodorsen {s} states, {} weighting: max abs error {max_abs:.3e} ({:.2} s)",
                weighting.as_str(),
                t.elapsed().as_secs_f64()
            );
        }
    }
}
