//! LPV models over Mach (issue 26 item 2, paper 003) on possio_train.json: local fits in one
//! consistent modal basis, matrices polynomial in Mach. Responses, errors (paper 001 eq. 53)
//! and poles are computed here from the returned matrices by dense solves.

use crate::support::*;
use serde_json::{json, Value};

use aerorom::contract::model::{run_realize, StoredModel};
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::parametric::lpv::{self, Lpv};
use aerorom::numerics::{Model, NoMonitor, StateSpace};

fn build(options: Value) -> StoredModel {
    let dataset = load_dataset("possio_train.json");
    let options = parse_realize_options(Some(&options)).expect("valid options");
    run_realize(&dataset, &options, &NoMonitor).expect("parametric model")
}

/// The degree-18 LPV models with 8 and 12 states, built once for the tests that read them (the
/// builds are most of their time; the local fits do not depend on the degree, so the degree-8
/// models are made from these models' local fits by `lpv::from_local`).
fn interpolating_models() -> &'static [(usize, StoredModel)] {
    static MODELS: std::sync::OnceLock<Vec<(usize, StoredModel)>> = std::sync::OnceLock::new();
    MODELS.get_or_init(|| {
        [8, 12]
            .into_iter()
            .map(|states| (states, build(lpv_options(states, 18))))
            .collect()
    })
}

fn lpv_options(states: usize, degree: usize) -> Value {
    json!({"parametric": {"method": "lpv", "degree": degree}, "states": states, "validation": false})
}

fn state_space(model: &StoredModel, mach: f64) -> Value {
    model
        .instantiate(Some(mach), None)
        .expect("instance")
        .state_space_json("m")
}

/// The engine's LPV coefficients and local models, read back from the stored model.
fn lpv_of(model: &StoredModel) -> Lpv {
    match model.to_model().expect("stored model") {
        Model::Parametric(p) => p.model.lpv.expect("an LPV model"),
        Model::Linear(_) => panic!("not parametric"),
    }
}

fn rows(m: &faer::Mat<f64>) -> Value {
    json!((0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

/// A state space as the body `dense_response` reads.
fn body(ss: &StateSpace) -> Value {
    let optional = |m: &Option<faer::Mat<f64>>| m.as_ref().map_or(Value::Null, rows);
    json!({"E": null, "A": rows(&ss.a), "B": rows(&ss.b), "C": rows(&ss.c), "D": rows(&ss.d),
           "D1": optional(&ss.d1), "D2": optional(&ss.d2)})
}

/// The training frequencies and the geometric midpoints between them: a model that matches
/// another only at the samples would show here.
fn dense_grid(train: &Value) -> Vec<f64> {
    let f = frequencies(train);
    let mut grid = f.clone();
    grid.extend(
        f.windows(2)
            .map(|w| (w[0] * w[1]).sqrt().max(0.5 * (w[0] + w[1]) * 1e-3)),
    );
    grid.sort_by(f64::total_cmp);
    grid
}

/// Normalized error (paper 001 eq. 53) of a state space against sample k of a dataset.
fn error_against(ss: &Value, data: &Value, k: usize) -> f64 {
    let response = responses(ss, "reduced", &frequencies(data));
    normalized_error(&samples(data, k), &response)
}

/// Σⱼ ‖cⱼ‖‖bⱼ‖/|s − aⱼⱼ| + ‖D‖ + |s|‖D1‖ + |s|²‖D2‖ of a model with diagonal A (the
/// minimum-state local models): the size of the terms whose sum is H(s). Rounding errors of
/// the coefficients are relative to the terms, not to their sum, which is smaller where
/// neighbouring lags carry large residues of opposite signs.
fn term_size(ss: &StateSpace, s: C) -> f64 {
    let n = ss.order();
    assert!(
        (0..n).all(|i| (0..n).all(|j| i == j || ss.a[(i, j)] == 0.0)),
        "A diagonal"
    );
    let frobenius = |m: &faer::Mat<f64>| m.norm_l2();
    let modes: f64 = (0..n)
        .map(|j| {
            let c = (0..ss.c.nrows())
                .map(|i| ss.c[(i, j)].powi(2))
                .sum::<f64>()
                .sqrt();
            let b = (0..ss.b.ncols())
                .map(|l| ss.b[(j, l)].powi(2))
                .sum::<f64>()
                .sqrt();
            c * b / (s - C::new(ss.a[(j, j)], 0.0)).abs()
        })
        .sum();
    let optional = |m: &Option<faer::Mat<f64>>| m.as_ref().map_or(0.0, frobenius);
    modes + frobenius(&ss.d) + s.abs() * optional(&ss.d1) + s.abs().powi(2) * optional(&ss.d2)
}

fn frobenius_difference(a: &[Vec<C>], b: &[Vec<C>]) -> f64 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (*x - *y).norm_sqr())
        .sum::<f64>()
        .sqrt()
}

/// With d + 1 = 19 training Mach numbers the polynomials interpolate: the instance at each
/// training Mach has the local model's transfer function, to rounding (compared as responses,
/// which do not depend on the basis), for 8 and 12 states. Rounding is measured against the
/// size of the terms (`term_size`), the largest over the training Mach numbers at that
/// frequency, since every coefficient of an interpolating polynomial combines the values at
/// all the nodes: at most 100 ε of it, for the few ulps of each coefficient that the
/// interpolation and the Chebyshev sums of 19 terms leave, through two dense solves.
/// The relative difference itself is printed (about 1e-9 with 8 states, whose local models
/// have residues of 10⁴ that cancel to responses of order 1).
#[test]
fn at_the_training_mach_numbers_the_lpv_model_is_the_local_model() {
    let train = read_data("possio_train.json");
    let mach: Vec<f64> = (0..19)
        .map(|k| train["samples"][k]["mach"].as_f64().unwrap())
        .collect();
    let grid = dense_grid(&train);
    for (states, model) in interpolating_models() {
        let (states, model) = (*states, model);
        let lpv = lpv_of(model);
        let sizes: Vec<f64> = grid
            .iter()
            .map(|&f| {
                lpv.local
                    .iter()
                    .map(|ss| term_size(ss, sample_point("reduced", f)))
                    .fold(0.0, f64::max)
            })
            .collect();
        let (mut relative, mut in_ulps): (f64, f64) = (0.0, 0.0);
        for (k, &m) in mach.iter().enumerate() {
            let instance = state_space(model, m);
            assert_eq!(instance["order"], states, "Mach {m}");
            let local = body(&lpv.local[k]);
            let got = responses(&instance, "reduced", &grid);
            let want = responses(&local, "reduced", &grid);
            relative = relative.max(max_relative_difference(&got, &want));
            for ((g, w), size) in got.iter().zip(&want).zip(&sizes) {
                in_ulps = in_ulps.max(frobenius_difference(g, w) / (f64::EPSILON * size));
            }
        }
        println!(
            "{states} states, degree 18: largest relative difference from the local models \
             {relative:.2e}, {in_ulps:.1} ε of the terms"
        );
        assert!(in_ulps <= 100.0, "{states} states: {in_ulps} ε");
    }
}

/// Issue 26's table: the LPV model's error at Mach 0.15 and 0.52 (possio_check.json, not in
/// training) for 8 and 12 states and degrees 8 and 18, next to the global basis's (tolerance
/// 1e-6, as `engine_parametric` builds it) and to the errors of the local fits, printed with
/// --nocapture; 61 instances over the Mach range stable (poles of A). The degree-8 models are
/// fitted to the degree-18 models' local fits (`lpv::from_local`: what a build with degree 8
/// does after the same local fits, which do not depend on the degree), and the instances are
/// the coefficients' Chebyshev sums (`Lpv::at`), which http_parametric checks are what
/// `state-space?mach=` serves.
///
/// The bound: a model over Mach earns its place between the training Mach numbers by doing
/// better there than the nearest training Mach's own local model, used as it is (a table
/// look-up). Both are made of the same local fits, so the comparison isolates what the
/// consistent basis and the polynomials add; a basis that failed to be consistent (modes
/// swapped, scales jumping) loses it by orders of magnitude (measured with the balanced
/// normalization: factors of 10 to 10⁹ worse than the look-up).
#[test]
fn at_the_check_mach_numbers_the_lpv_model_beats_the_nearest_local_model() {
    let train = read_data("possio_train.json");
    let check = read_data("possio_check.json");
    let mach: Vec<f64> = (0..19)
        .map(|k| train["samples"][k]["mach"].as_f64().unwrap())
        .collect();
    let global = build(json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6}));
    let global_errors: Vec<f64> = (0..2)
        .map(|k| {
            let m = check["samples"][k]["mach"].as_f64().unwrap();
            error_against(&state_space(&global, m), &check, k)
        })
        .collect();
    let mut failures = Vec::new();
    for (states, model) in interpolating_models() {
        let states = *states;
        let interpolating = lpv_of(model);
        let by_least_squares =
            lpv::from_local(&mach, interpolating.local.clone(), 8).expect("degree 8");
        for (degree, lpv) in [(8usize, by_least_squares), (18, interpolating)] {
            // the state space at Mach m, as GET …/state-space?mach= serves it
            let at = |m: f64| body(&lpv.at(m));
            for k in 0..2 {
                let m = check["samples"][k]["mach"].as_f64().unwrap();
                let above = mach.iter().position(|&t| t > m).expect("inside the range");
                let local_error = |i: usize| error_against(&body(&lpv.local[i]), &train, i);
                let around = local_error(above - 1).max(local_error(above));
                let nearest = if m - mach[above - 1] < mach[above] - m {
                    above - 1
                } else {
                    above
                };
                let lookup = error_against(&body(&lpv.local[nearest]), &check, k);
                let error = error_against(&at(m), &check, k);
                println!(
                    "states {states:>2}  degree {degree:>2}  Mach {m:.2}  LPV {error:.3e}  \
                     global basis {:.3e}  local fits around it {around:.3e}  nearest local \
                     model (Mach {:.3}) {lookup:.3e}",
                    global_errors[k], mach[nearest]
                );
                if error >= lookup {
                    failures.push(format!(
                        "{states} states, degree {degree}, Mach {m}: {error:e} ≥ nearest {lookup:e}"
                    ));
                }
            }
            for i in 0..61 {
                let m = 0.1 + 0.01 * i as f64;
                let ss = at(m);
                assert_eq!(matrix(&ss["A"]).len(), states, "Mach {m}");
                assert!(
                    is_stable(&ss),
                    "{states} states, degree {degree}, Mach {m}: {:?}",
                    poles_of(&ss)
                );
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// `degree` only with `lpv`, and required there; `lpv` needs `states` and local fits with one
/// state per pole; each refusal names its field.
#[test]
fn lpv_options_are_checked_naming_the_field() {
    for (options, field) in [
        (
            json!({"parametric": {"method": "lpv"}, "states": 8}),
            "options.parametric.degree",
        ),
        (
            json!({"parametric": {"method": "global_basis", "degree": 3}}),
            "options.parametric.degree",
        ),
        (
            json!({"parametric": {"method": "lpv", "degree": 3}}),
            "options.states",
        ),
        (
            json!({"parametric": {"method": "lpv", "degree": 3}, "max_states": 8}),
            "options.states",
        ),
        (
            json!({"parametric": {"method": "lpv", "degree": 3}, "states": 8, "method": "roger"}),
            "options.method",
        ),
        (
            json!({"parametric": {"method": "lpv", "degree": 3}, "states": 8, "lags": 8}),
            "options.lags",
        ),
        (
            json!({"parametric": {"method": "lpv", "degree": -1}, "states": 8}),
            "options.parametric.degree",
        ),
    ] {
        assert_options_refused_at(&options, field);
    }
    // 19 training Mach numbers: degree 19 is refused by the engine, naming the field
    let dataset = load_dataset("possio_train.json");
    let options = parse_realize_options(Some(&lpv_options(8, 19))).expect("valid on its own");
    let error = run_realize(&dataset, &options, &NoMonitor).expect_err("degree too high");
    assert!(
        matches!(&error, aerorom::numerics::Error::InvalidOption { option, .. } if option == "parametric.degree"),
        "{error}"
    );
}

/// Leave-one-Mach-out of an LPV model, computed here in closed form (`one_pole_over_mach`):
/// each one-state Loewner fit is exact, its consistent basis has b = 1 (unit input factor) and
/// c = r(M), so the model of degree 5 built without Mach m has c(M) = the Lagrange
/// interpolant of r at the six others, and its normalized error at M_m is the relative
/// interpolation error there.
#[test]
fn the_lpv_leave_one_mach_out_error_is_the_interpolation_error_of_the_residues() {
    let data = one_pole_over_mach();
    let dataset = aerorom::contract::dataset::validate_dataset(&data.dataset).expect("dataset");
    let options = json!({"parametric": {"method": "lpv", "degree": 6}, "states": 1,
                         "method": "loewner"});
    let options = parse_realize_options(Some(&options)).expect("options");
    let model = run_realize(&dataset, &options, &NoMonitor).expect("LPV model");
    data.check_held_out(&model.quality_json().expect("quality"));
}
