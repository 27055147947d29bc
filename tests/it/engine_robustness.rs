//! The engine on inputs the reference files never show: odd counts, s = 0, orders from 1 to
//! beyond what the data allow, the smallest systems, extreme scales and many random small
//! datasets. Every expectation comes from the generating system or from mathematics, and every
//! model is checked through its own matrices (`support::dense_response`, `support::poles_of`).

use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::support::*;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use serde_json::{json, Value};

use aerorom::contract::dataset::{parse_dataset, DatasetLimits};
use aerorom::contract::jobs::engine_problem;
use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::contract::Problem;
use aerorom::numerics::NoMonitor;

/// A real rational system H(s) = D0 + D1 s + Σₖ Rₖ/(s − pₖ) (+ conjugates for complex pₖ).
#[derive(Debug, Clone)]
struct Rational {
    n_y: usize,
    n_u: usize,
    poles: Vec<C>,
    residues: Vec<Vec<Vec<C>>>,
    d0: Vec<Vec<f64>>,
    d1: Vec<Vec<f64>>,
}

impl Rational {
    fn at(&self, s: C) -> Vec<Vec<C>> {
        (0..self.n_y)
            .map(|i| {
                (0..self.n_u)
                    .map(|j| {
                        let mut h = C::new(self.d0[i][j], 0.0) + s * C::new(self.d1[i][j], 0.0);
                        for (p, r) in self.poles.iter().zip(&self.residues) {
                            h = h + r[i][j] / (s - *p);
                            if p.im != 0.0 {
                                h = h + r[i][j].conj() / (s - p.conj());
                            }
                        }
                        h
                    })
                    .collect()
            })
            .collect()
    }

    fn states(&self) -> usize {
        self.poles
            .iter()
            .map(|p| if p.im == 0.0 { 1 } else { 2 })
            .sum()
    }
}

fn constant(n_y: usize, n_u: usize, x: f64) -> Vec<Vec<f64>> {
    vec![vec![x; n_u]; n_y]
}

fn dataset(frequencies: &[f64], values: &[Vec<Vec<C>>]) -> Value {
    let part = |f: fn(&C) -> f64| -> Vec<Vec<Vec<f64>>> {
        values
            .iter()
            .map(|h| h.iter().map(|row| row.iter().map(f).collect()).collect())
            .collect()
    };
    json!({
        "name": "generated",
        "frequency_unit": "rad/s",
        "frequencies": frequencies,
        "samples": [{"re": part(|c| c.re), "im": part(|c| c.im)}],
    })
}

fn sampled(system: &Rational, frequencies: &[f64]) -> Value {
    let values: Vec<_> = frequencies
        .iter()
        .map(|&w| system.at(C::new(0.0, w)))
        .collect();
    dataset(frequencies, &values)
}

/// The dataset realized with `options` as the command line and the workers do it: the
/// state-space JSON of the requested form, or the problem a client would see.
fn realize(dataset: &Value, options: &Value) -> Result<Value, Problem> {
    let text = serde_json::to_vec(dataset).expect("JSON");
    let dataset = parse_dataset(&text, DatasetLimits::default())?;
    let parsed = parse_realize_options(Some(options))?;
    let model = run_realize(&dataset, &parsed, &NoMonitor).map_err(engine_problem)?;
    let form = options["form"].as_str();
    Ok(model
        .instantiate(None, form)?
        .state_space_with_quality_json(None))
}

fn log_grid(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect()
}

fn model_at(ss: &Value, frequencies: &[f64]) -> Vec<Vec<Vec<C>>> {
    responses(ss, "rad/s", frequencies)
}

fn system_at(system: &Rational, frequencies: &[f64]) -> Vec<Vec<Vec<C>>> {
    frequencies
        .iter()
        .map(|&w| system.at(C::new(0.0, w)))
        .collect()
}

fn order(ss: &Value) -> usize {
    matrix(&ss["A"]).len()
}

/// Generalized aerodynamic forces as doublet-lattice tools produce them, 4 × 4: a quadratic
/// polynomial part (stiffness, damping, mass terms), two aerodynamic lags and one lightly damped
/// pole pair, on reduced frequencies [1e-4, 1.5].
fn lattice_like() -> Rational {
    let residue = |seed: f64| -> Vec<Vec<C>> {
        (0..4)
            .map(|i| {
                (0..4)
                    .map(|j| {
                        let x = (seed + 1.3 * i as f64 + 0.7 * j as f64).sin();
                        C::new(x, 0.3 * (seed * x).cos())
                    })
                    .collect()
            })
            .collect()
    };
    let real = |r: Vec<Vec<C>>| -> Vec<Vec<C>> {
        r.into_iter()
            .map(|row| row.into_iter().map(|c| C::new(c.re, 0.0)).collect())
            .collect()
    };
    Rational {
        n_y: 4,
        n_u: 4,
        poles: vec![C::new(-0.15, 0.0), C::new(-0.6, 0.0), C::new(-0.05, 0.9)],
        residues: vec![real(residue(1.0)), real(residue(2.0)), residue(3.0)],
        d0: (0..4)
            .map(|i| (0..4).map(|j| 1.0 + 0.1 * (i * 4 + j) as f64).collect())
            .collect(),
        d1: (0..4)
            .map(|i| (0..4).map(|j| 0.2 * ((i + 2 * j) as f64).cos()).collect())
            .collect(),
    }
}

#[test]
fn odd_and_even_counts_of_lattice_data_interpolate_it() {
    let system = lattice_like();
    for count in [11, 12] {
        let frequencies = log_grid(count, 1e-4, 1.5);
        let data = sampled(&system, &frequencies);
        for options in [json!({}), json!({"form": "descriptor"})] {
            let ss = realize(&data, &options)
                .unwrap_or_else(|p| panic!("{count} frequencies, {options}: {p:?}"));
            let error = normalized_error(
                &system_at(&system, &frequencies),
                &model_at(&ss, &frequencies),
            );
            // 4 states + the polynomial part: the data determine it, so a realization that
            // keeps every singular value above 1e-8 reproduces the data to about that level.
            assert!(error < 1e-5, "{count} points, {options}: error {error:e}");
        }
    }
}

#[test]
fn an_order_beyond_the_data_is_a_422_naming_the_largest_order() {
    let system = lattice_like();
    let frequencies = log_grid(11, 1e-4, 1.5);
    let data = sampled(&system, &frequencies);
    for order in [json!(12), json!(1000), json!(18446744073709551615u64)] {
        let options = json!({"order": order, "tangential": "svd"});
        let problem = realize(&data, &options).expect_err("more than the data allow");
        assert_eq!(problem.status, 422, "{problem:?}");
        assert_eq!(problem.errors[0].field, "options.order", "{problem:?}");
        // svd directions: one row and one column per frequency, each frequency with its
        // conjugate (11 frequencies: 6 left, 5 right → a 12 × 10 real pencil)
        assert!(
            problem.errors[0].message.contains("at most 10"),
            "{problem:?}"
        );
    }
    let options = json!({"order": 10, "tangential": "svd", "form": "descriptor"});
    let ss = realize(&data, &options).expect("order 10");
    assert_eq!(order_of_descriptor(&ss), 10);
}

#[test]
fn every_small_order_realizes_without_panicking() {
    let data = read_data("random40.json");
    for order in 1..=6 {
        for form in ["ode", "descriptor"] {
            let options = json!({"order": order, "form": form});
            let ss = realize(&data, &options).unwrap_or_else(|p| panic!("{options}: {p:?}"));
            let poles = poles_of(&ss);
            if form == "descriptor" {
                assert_eq!(order_of_descriptor(&ss), order, "{options}");
            }
            assert!(poles.iter().all(|p| p.re.is_finite() && p.im.is_finite()));
        }
    }
}

fn order_of_descriptor(ss: &Value) -> usize {
    matrix(&ss["E"]).len()
}

#[test]
fn first_order_systems_constant_gains_and_one_mode_are_realized_exactly() {
    let frequencies = log_grid(10, 0.01, 100.0);
    let unseen = log_grid(7, 0.013, 77.0);
    let siso = |poles: Vec<C>, residues: Vec<C>, d0: f64| Rational {
        n_y: 1,
        n_u: 1,
        poles,
        residues: residues.into_iter().map(|r| vec![vec![r]]).collect(),
        d0: vec![vec![d0]],
        d1: vec![vec![0.0]],
    };
    let cases = [
        (
            "1/(s+1)",
            siso(vec![C::new(-1.0, 0.0)], vec![C::new(1.0, 0.0)], 0.0),
        ),
        ("constant gain 2", siso(vec![], vec![], 2.0)),
        (
            "one damped mode",
            siso(vec![C::new(-0.1, 1.0)], vec![C::new(0.0, -0.5)], 0.0),
        ),
    ];
    for (name, system) in cases {
        let data = sampled(&system, &frequencies);
        for options in [
            json!({}),
            json!({"form": "descriptor"}),
            json!({"order": 1}),
            json!({"order": 2, "form": "descriptor"}),
        ] {
            let ss = match realize(&data, &options) {
                Ok(ss) => ss,
                // an order the data do not support is refused by name, never a panic
                Err(p) if p.status == 422 => continue,
                Err(p) => panic!("{name}, {options}: {p:?}"),
            };
            if options.get("order").is_some() && system.states() > 1 {
                continue; // an order-1 model of a mode is an approximation, not exact
            }
            let error =
                max_relative_difference(&system_at(&system, &unseen), &model_at(&ss, &unseen));
            assert!(error < 1e-8, "{name}, {options}: error {error:e}");
            if options["form"] != "descriptor" {
                let mut poles = poles_of(&ss);
                poles.sort_by(|a, b| a.im.total_cmp(&b.im));
                let mut expected: Vec<C> = system
                    .poles
                    .iter()
                    .flat_map(|p| {
                        if p.im == 0.0 {
                            vec![*p]
                        } else {
                            vec![p.conj(), *p]
                        }
                    })
                    .collect();
                expected.sort_by(|a, b| a.im.total_cmp(&b.im));
                assert_eq!(poles.len(), expected.len(), "{name}, {options}: {poles:?}");
                for (p, q) in poles.iter().zip(&expected) {
                    assert!((*p - *q).abs() < 1e-8, "{name}: pole {p:?}, expected {q:?}");
                }
            }
        }
    }
}

#[test]
fn an_imaginary_part_at_s_zero_is_an_error_or_a_counted_warning() {
    let system = lattice_like();
    let mut frequencies = log_grid(9, 1e-3, 1.5);
    frequencies.insert(0, 0.0);
    let clean = sampled(&system, &frequencies);
    let largest = system.at(C::new(0.0, 0.0))[0][0].abs();

    let mut noisy = clean.clone();
    noisy["samples"][0]["im"][0][1][2] = json!(1e-3 * largest);
    let problem = realize(&noisy, &json!({})).expect_err("Im H(0) of 1e-3 is an error");
    assert_eq!(problem.status, 422);
    assert_eq!(
        problem.errors[0].field, "samples[0].im[0][1][2]",
        "{problem:?}"
    );

    let mut rounded = clean.clone();
    rounded["samples"][0]["im"][0][1][2] = json!(1e-12 * largest);
    let ss = realize(&rounded, &json!({})).expect("Im H(0) at rounding level is zeroed");
    let warnings = ss["quality"]["warnings"].as_array().expect("warnings");
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().is_some_and(|w| w.contains("s = 0"))),
        "{warnings:?}"
    );
    // the model still reproduces the real value at s = 0 (a real model is real there)
    let at_zero = dense_response(&ss, C::new(0.0, 0.0));
    let error = (at_zero[1][2] - system.at(C::new(0.0, 0.0))[1][2]).abs() / largest;
    assert!(error < 1e-6, "H(0) off by {error:e}");
}

/// Data multiplied by α · fᵢ · gⱼ (per output i, per input j) give the same model, scaled.
#[test]
fn units_do_not_change_the_model() {
    let mut system = lattice_like();
    system.n_u = 3;
    for m in system.residues.iter_mut() {
        m.iter_mut().for_each(|row| row.truncate(3));
    }
    system.d0.iter_mut().for_each(|row| row.truncate(3));
    system.d1.iter_mut().for_each(|row| row.truncate(3));
    let frequencies = log_grid(24, 1e-3, 2.0);
    let unseen = log_grid(9, 1.3e-3, 1.7);
    let reference_data = system_at(&system, &frequencies);
    let per_output = [1.0, 1e3, 1e-2, 7.0];
    let per_input = [1.0, 1e-3, 30.0];
    for options in [
        json!({}),
        json!({"form": "descriptor"}),
        json!({"tangential": "svd"}),
    ] {
        let reference = realize(&dataset(&frequencies, &reference_data), &options).expect("ok");
        let reference_at = model_at(&reference, &unseen);
        // Multiplying the data by a factor rounds them (one ulp); "the same model to rounding"
        // means no further from the reference than the model of the data perturbed by two ulps.
        let perturbed: Vec<Vec<Vec<C>>> = reference_data
            .iter()
            .enumerate()
            .map(|(k, h)| {
                scale_entries(h, |i, j| {
                    1.0 + 2.0 * f64::EPSILON * ((k * 7 + i * 3 + j) as f64).sin()
                })
            })
            .collect();
        let rounding = max_relative_difference(
            &reference_at,
            &model_at(
                &realize(&dataset(&frequencies, &perturbed), &options).expect("ok"),
                &unseen,
            ),
        );
        let allowed = 10.0 * rounding.max(1e-14);
        for alpha in [1e-300, 1e-150, 1e-30, 1e30, 1e150, 1e300] {
            let factor = |i: usize, j: usize| alpha * per_output[i] * per_input[j];
            let scaled: Vec<Vec<Vec<C>>> = reference_data
                .iter()
                .map(|h| scale_entries(h, factor))
                .collect();
            let ss = realize(&dataset(&frequencies, &scaled), &options)
                .unwrap_or_else(|p| panic!("α = {alpha:e}, {options}: {p:?}"));
            let same_order = order(&ss) == order(&reference);
            let unscaled: Vec<Vec<Vec<C>>> = model_at(&ss, &unseen)
                .iter()
                .map(|h| scale_entries(h, |i, j| 1.0 / factor(i, j)))
                .collect();
            let difference = max_relative_difference(&reference_at, &unscaled);
            assert!(
                difference <= allowed,
                "α = {alpha:e}, {options}: {difference:e}, rounding alone {rounding:e}"
            );
            // The descriptor order is the pencil's rank decision and must not move. The ODE
            // form's residue truncation drops directions of negligible gain; rounding can flip
            // one at its threshold (seen: svd directions at 1e300, 14 states against 10), which
            // the response check above bounds.
            if options["form"] == "descriptor" {
                assert!(
                    same_order,
                    "α = {alpha:e}: {} against {}",
                    order(&ss),
                    order(&reference)
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Many random small datasets: a model or a typed error, never a panic.

#[derive(Debug, Clone)]
struct Case {
    system: Rational,
    frequencies: Vec<f64>,
    noise: f64,
    seed: u64,
    scale: f64,
    options: Value,
}

fn complex() -> impl Strategy<Value = C> {
    (-1.0..1.0f64, -1.0..1.0f64).prop_map(|(re, im)| C::new(re, im))
}

fn system() -> impl Strategy<Value = Rational> {
    (1..=4usize, 1..=4usize, 0..=6usize).prop_flat_map(|(n_y, n_u, n_poles)| {
        let pole = (-2.0..-1e-3f64, prop::bool::ANY, 0.05..3.0f64)
            .prop_map(|(re, complex, im)| C::new(re, if complex { im } else { 0.0 }));
        let matrix = prop::collection::vec(prop::collection::vec(complex(), n_u), n_y);
        let real = prop::collection::vec(prop::collection::vec(-1.0..1.0f64, n_u), n_y);
        (
            prop::collection::vec(pole, n_poles),
            prop::collection::vec(matrix, n_poles),
            real.clone(),
            real,
            prop::bool::ANY,
        )
            .prop_map(move |(poles, residues, d0, d1, proper)| {
                let residues = poles
                    .iter()
                    .zip(residues)
                    .map(|(p, r)| {
                        // a real pole has a real residue, or the system is not real
                        r.into_iter()
                            .map(|row| {
                                row.into_iter()
                                    .map(|c| if p.im == 0.0 { C::new(c.re, 0.0) } else { c })
                                    .collect()
                            })
                            .collect()
                    })
                    .collect();
                Rational {
                    n_y,
                    n_u,
                    poles,
                    residues,
                    d0,
                    d1: if proper { constant(n_y, n_u, 0.0) } else { d1 },
                }
            })
    })
}

fn frequencies() -> impl Strategy<Value = Vec<f64>> {
    (2..=40usize, prop::bool::ANY, 1e-3..1.0f64, 1.0..1e3f64).prop_map(
        |(count, with_zero, lo, span)| {
            let mut grid = if count == 2 && with_zero {
                vec![lo]
            } else {
                log_grid(count - usize::from(with_zero), lo, lo * span)
            };
            if with_zero {
                grid.insert(0, 0.0);
            }
            grid
        },
    )
}

fn options() -> impl Strategy<Value = Value> {
    (
        prop::sample::select(vec!["auto", "block", "random", "svd"]),
        prop::sample::select(vec!["alternate", "halves"]),
        prop::sample::select(vec!["ode", "descriptor"]),
        prop::sample::select(vec!["mirror", "drop", "none"]),
        prop::option::of(1..=60usize),
        prop::sample::select(vec![1e-12, 1e-8, 1e-4, 0.1]),
        0..=2usize,
        prop::option::of(1..=6usize),
    )
        .prop_map(
            |(tangential, partition, form, stabilize, order, tolerance, degree, states)| {
                // the held-out refits are the same fits on fewer points; leaving them out
                // keeps 2000 cases within the test budget
                let mut options = json!({
                    "tangential": tangential, "partition": partition, "form": form,
                    "stabilize": stabilize, "polynomial_degree": degree, "validation": false,
                });
                match (order, states) {
                    (_, Some(states)) if form == "ode" && order.is_some_and(|o| o % 2 == 0) => {
                        options["states"] = json!(states)
                    }
                    (Some(order), _) => options["order"] = json!(order),
                    (None, _) => options["tolerance"] = json!(tolerance),
                }
                options
            },
        )
}

fn case() -> impl Strategy<Value = Case> {
    (
        system(),
        frequencies(),
        prop::sample::select(vec![0.0, 0.01]),
        any::<u64>(),
        -300..=300i32,
        options(),
    )
        .prop_map(
            |(system, frequencies, noise, seed, exponent, options)| Case {
                system,
                frequencies,
                noise,
                seed,
                scale: 10f64.powi(exponent),
                options,
            },
        )
}

/// The case's data: the system's response, with relative noise off s = 0 (where a real system's
/// response stays real), multiplied by the scale.
fn case_data(case: &Case) -> Value {
    let mut state = case.seed | 1;
    let mut uniform = move || {
        // xorshift64*: enough for noise, and reproducible from the case
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let values: Vec<Vec<Vec<C>>> = case
        .frequencies
        .iter()
        .map(|&w| {
            let h = case.system.at(C::new(0.0, w));
            h.into_iter()
                .map(|row| {
                    row.into_iter()
                        .map(|c| {
                            let noise = C::new(
                                case.noise * c.abs() * uniform(),
                                if w == 0.0 {
                                    0.0
                                } else {
                                    case.noise * c.abs() * uniform()
                                },
                            );
                            (c + noise).scale(case.scale)
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    dataset(&case.frequencies, &values)
}

fn all_finite(ss: &Value) -> bool {
    ["E", "A", "B", "C", "D", "D1", "D2"].iter().all(|k| {
        matrix(&ss[*k])
            .iter()
            .all(|row| row.iter().all(|x| x.is_finite()))
    })
}

/// 2 000 cases from a fixed seed, so that CI runs the same cases every time; another seed:
/// PROPTEST_RNG_SEED=N cargo test --test engine_robustness.
fn property_config() -> ProptestConfig {
    let mut config = ProptestConfig {
        cases: 2000,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = proptest::test_runner::RngSeed::Fixed(0xAE20_0007);
    }
    config
}

/// A noise-free case whose model must reproduce the data: tolerance-chosen order on full
/// block data, at least twice as many frequencies as the system has poles and polynomial
/// terms, a polynomial part that can hold the system's.
fn must_be_exact(case: &Case) -> bool {
    let tolerance = case.options["tolerance"].as_f64();
    let degree = case.options["polynomial_degree"].as_u64().unwrap_or(0);
    let proper = case.system.d1.iter().flatten().all(|&x| x == 0.0);
    // a grid so narrow that its points round to equal values is an invalid dataset
    let distinct = case.frequencies.windows(2).all(|w| w[0] < w[1]);
    // a system without a pole of nonzero residue has no dynamics: refused as such (a 422)
    let dynamics = case
        .system
        .residues
        .iter()
        .flatten()
        .flatten()
        .any(|r| r.norm_sqr() > 0.0);
    case.noise == 0.0
        && distinct
        && dynamics
        && tolerance.is_some_and(|t| t <= 1e-8)
        && case.options["tangential"] == "block"
        && case.frequencies.len() >= 2 * (case.system.poles.len() + 2)
        && (proper || degree >= 1 || case.options["form"] == "descriptor")
}

/// max over the samples of ‖model − data‖_F, relative to the largest ‖data‖_F.
fn relative_error_at_samples(ss: &Value, case: &Case) -> f64 {
    // in the system's own units: at scales near 1e±300 the squares of the scaled values
    // would overflow or underflow
    let model: Vec<Vec<Vec<C>>> = model_at(ss, &case.frequencies)
        .iter()
        .map(|h| {
            h.iter()
                .map(|row| row.iter().map(|c| c.scale(1.0 / case.scale)).collect())
                .collect()
        })
        .collect();
    let data = system_at(&case.system, &case.frequencies);
    let norm = |h: &Vec<Vec<C>>| h.iter().flatten().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
    let largest = data.iter().map(norm).fold(0.0, f64::max);
    let worst = model
        .iter()
        .zip(&data)
        .map(|(m, d)| {
            m.iter()
                .flatten()
                .zip(d.iter().flatten())
                .map(|(a, b)| (*a - *b).norm_sqr())
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    worst / largest.max(f64::MIN_POSITIVE)
}

/// 2 000 random small datasets: each a model or a typed 422, never a panic. The test also
/// counts: most cases are valid and realizable, so most must give a model, and every
/// noise-free case that the method can reproduce (`must_be_exact`) must reproduce its data to
/// 1e-4 of its largest gain —
/// a change that turned every realization into a 422, or into a wrong model, fails here.
#[test]
fn random_small_datasets_give_a_model_or_a_typed_error() {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (models, exact_cases) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(property_config());
    let result = runner.run(&case(), |case| {
        let data = case_data(&case);
        let outcome = catch_unwind(AssertUnwindSafe(|| realize(&data, &case.options)));
        let outcome =
            outcome.map_err(|_| TestCaseError::fail(format!("panicked: {:?}", case.options)))?;
        match outcome {
            Ok(ss) => {
                models.fetch_add(1, Relaxed);
                prop_assert!(all_finite(&ss), "non-finite model for {:?}", case.options);
                // the model answers where the data are
                let at = model_at(&ss, &case.frequencies);
                prop_assert!(at
                    .iter()
                    .flatten()
                    .flatten()
                    .all(|c| c.re.is_finite() && c.im.is_finite()));
                if must_be_exact(&case) {
                    exact_cases.fetch_add(1, Relaxed);
                    let error = relative_error_at_samples(&ss, &case);
                    // 1e-4 of the largest gain: far below what a wrong model misses by (order
                    // one), above rounding amplified by nearly coincident poles near s = 0
                    // (seen: 3.8e-6 with poles at −0.001 and −0.001 ± 0.05i, samples from 0.57)
                    prop_assert!(
                        error <= 1e-4,
                        "error {error:e} on noise-free data for {:?}",
                        case.options
                    );
                }
            }
            Err(problem) => {
                prop_assert!(!problem.title.is_empty());
                prop_assert!(
                    !problem.detail.contains("panicked") && !problem.detail.contains(".cargo"),
                    "{problem:?}"
                );
                prop_assert!(
                    problem.status == 422,
                    "a valid dataset failed: {problem:?} for {:?}",
                    case.options
                );
                prop_assert!(
                    !must_be_exact(&case),
                    "a reproducible case was refused: {problem:?} for {:?}",
                    case.options
                );
            }
        }
        Ok(())
    });
    if let Err(failure) = result {
        panic!("{failure}");
    }
    let (models, exact_cases) = (models.into_inner(), exact_cases.into_inner());
    let cases = property_config().cases as usize;
    println!("{models} models of {cases} cases, {exact_cases} checked against their data");
    assert!(
        2 * models >= cases,
        "only {models} of {cases} cases gave a model"
    );
    // about one case in fifty is drawn noise-free with block directions and a tolerance of
    // 1e-8 or below (38 of the 2 000 of the fixed seed): at least 1 % must be checked
    assert!(
        100 * exact_cases >= cases,
        "only {exact_cases} cases were checked against their data"
    );
}

/// The command line on a sample of the same cases: exit 0 or 2, never a panic's 101.
#[test]
fn the_command_line_exits_0_or_2_on_random_small_datasets() {
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let folder = tempfile::tempdir().expect("temporary folder");
    for index in 0..60 {
        let case = case().new_tree(&mut runner).expect("case").current();
        let path = folder.path().join(format!("case{index}.json"));
        std::fs::write(&path, serde_json::to_vec(&case_data(&case)).expect("JSON")).expect("write");
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_aerorom"))
            .arg("realize")
            .arg(&path)
            .arg("--options")
            .arg(case.options.to_string())
            .output()
            .expect("run aerorom");
        let code = output.status.code();
        assert!(
            matches!(code, Some(0) | Some(2)),
            "exit {code:?} for {}: {}",
            case.options,
            String::from_utf8_lossy(&output.stderr)
        );
    }
}

/// Found by the property test: data near 1e297 give B and C near 1e148, and the terms of the
/// response near a pole overflowed (reported as "singular at s") where the response does not.
#[test]
fn data_near_the_largest_double_evaluate_without_overflow() {
    let c = |re: f64, im: f64| C::new(re, im);
    let system = Rational {
        n_y: 2,
        n_u: 2,
        poles: vec![c(-1.2677257095729724, 0.0), c(-1.6504905290556071, 0.05)],
        residues: vec![
            vec![
                vec![c(0.0, 0.0), c(0.0, 0.0)],
                vec![c(0.0, 0.0), c(0.4891543265453915, 0.0)],
            ],
            vec![
                vec![c(0.0, 0.0), c(0.0, 0.5266077262017262)],
                vec![c(0.0, -0.8408625966457856), c(0.0, 0.0)],
            ],
        ],
        d0: constant(2, 2, 0.0),
        d1: vec![
            vec![0.0, 0.3416994836479241],
            vec![0.08677378980913926, 0.0],
        ],
    };
    let frequencies = [
        0.2616142295630658,
        0.9784092216875898,
        3.659145783782943,
        13.684813644624212,
        51.17973853845285,
        191.4067450888055,
    ];
    let options = json!({"partition": "halves", "polynomial_degree": 0, "tolerance": 1e-12});
    for scale in [1.0, 1e297] {
        let values: Vec<Vec<Vec<C>>> = system_at(&system, &frequencies)
            .iter()
            .map(|h| scale_entries(h, |_, _| scale))
            .collect();
        let ss = realize(&dataset(&frequencies, &values), &options)
            .unwrap_or_else(|p| panic!("scale {scale:e}: {p:?}"));
        assert!(all_finite(&ss), "scale {scale:e}");
    }
}

/// Options that size a model exclude each other, and each mistake is a 422 naming the field.
#[test]
fn sizing_and_method_options_are_checked_field_by_field() {
    let cases = [
        (json!({"states": 4, "order": 3}), "options.order"),
        (json!({"states": 4, "max_states": 8}), "options.max_states"),
        (json!({"target_error": 1e-3}), "options.target_error"),
        (
            json!({"max_states": 4, "target_error": -1}),
            "options.target_error",
        ),
        (json!({"states": 0}), "options.states"),
        (json!({"lags": 4}), "options.lags"),
        (
            json!({"method": "roger", "lags": [1.0, -2.0]}),
            "options.lags",
        ),
        (
            json!({"method": "roger", "optimize_lags": true}),
            "options.optimize_lags",
        ),
        (
            json!({"method": "roger", "lags": {"count": 4, "optimize": true}}),
            "options.lags.optimize",
        ),
        (
            json!({"method": "minimum_state", "lags": {"count": 0}}),
            "options.lags.count",
        ),
        (
            json!({"method": "minimum_state", "lags": {"count": 2, "roots": [1.0, 2.0]}}),
            "options.lags",
        ),
        (
            json!({"method": "minimum_state", "lags": {"count": 2, "optimize": "yes"}}),
            "options.lags.optimize",
        ),
        (
            json!({"method": "minimum_state", "lags": {"count": 2, "spacing": 1}}),
            "options.lags.spacing",
        ),
        (
            json!({"method": "minimum_state", "lags": {"optimize": true}, "optimize_lags": false}),
            "options.optimize_lags",
        ),
        (json!({"method": "karpel"}), "options.method"),
        (json!({"weighting": "l1"}), "options.weighting"),
        (json!({"validation": "yes"}), "options.validation"),
        (json!({"order": "best"}), "options.order"),
        (
            json!({"compare": {"methods": ["loewner"], "states": []}}),
            "options.compare.states",
        ),
        (
            json!({"compare": {"methods": ["vf"], "states": [4]}}),
            "options.compare.methods[0]",
        ),
    ];
    for (options, field) in cases {
        assert_options_refused_at(&options, field);
    }
    // a number of states the method cannot make is a 422 naming `options.states` once the
    // data's shape is known (Roger: min(n_y, n_u) = 4 states per lag here)
    let data = sampled(&lattice_like(), &log_grid(20, 1e-3, 1.5));
    let problem = realize(&data, &json!({"method": "roger", "states": 6})).expect_err("6 of 4");
    assert_eq!(problem.errors[0].field, "options.states", "{problem:?}");
    let problem =
        realize(&data, &json!({"states": 4, "form": "descriptor"})).expect_err("ode only");
    assert_eq!(problem.errors[0].field, "options.form", "{problem:?}");
}

/// `states` gives exactly that many states, stable, for the Loewner fit and both incumbents,
/// on odd and even counts of lattice data with and without noise, tiny and huge magnitudes
/// and s = 0, each better at the data than the zero model.
#[test]
fn exact_state_counts_on_ugly_data() {
    let system = lattice_like();
    for (count, noise, size) in [(11, 0.0, 1.0), (12, 1e-3, 1e-200), (13, 1e-2, 1e200)] {
        let mut frequencies = log_grid(count - 1, 1e-3, 1.5);
        frequencies.insert(0, 0.0);
        let clean = system_at(&system, &frequencies);
        let values: Vec<Vec<Vec<C>>> = clean
            .iter()
            .enumerate()
            .map(|(k, h)| {
                scale_entries(h, |i, j| {
                    size * (1.0 + noise * ((k * 5 + i * 3 + j) as f64).sin())
                })
            })
            .collect();
        let data = dataset(&frequencies, &values);
        for options in [
            json!({"states": 3}),
            json!({"states": 8}),
            json!({"method": "minimum_state", "states": 8}),
            json!({"method": "roger", "states": 8}),
        ] {
            let ss = realize(&data, &options).unwrap_or_else(|p| panic!("{options}: {p:?}"));
            assert_eq!(
                order(&ss),
                options["states"].as_u64().unwrap() as usize,
                "{options}"
            );
            assert!(is_stable(&ss) && all_finite(&ss), "{options}");
            let got = model_at(&ss, &frequencies);
            let fit = values
                .iter()
                .zip(&got)
                .map(|(h, m)| relative_frobenius(h, m))
                .fold(0.0, f64::max);
            assert!(
                fit < 1.0,
                "{count} points, {options}: worst relative error {fit:e}"
            );
        }
    }
}
