//! Parametric models over Mach (paper 000 §3.3) on possio_train.json, checked against
//! possio_check.json with errors computed from the returned matrices.

use crate::support::*;
use serde_json::{json, Value};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::model::{run_realize, StoredModel};
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::NoMonitor;

fn build(options: Value) -> StoredModel {
    let dataset = load_dataset("possio_train.json");
    let options = parse_realize_options(Some(&options)).expect("valid options");
    run_realize(&dataset, &options, &NoMonitor).expect("parametric model")
}

fn state_space(model: &StoredModel, mach: f64) -> Value {
    model
        .instantiate(Some(mach), None)
        .expect("instance")
        .state_space_json("m")
}

/// Normalized error of the realization at each Mach of possio_check.json.
fn check_errors(model: &StoredModel) -> Vec<(f64, f64, Value)> {
    let check = read_data("possio_check.json");
    (0..2)
        .map(|k| {
            let mach = check["samples"][k]["mach"].as_f64().unwrap();
            let ss = state_space(model, mach);
            let m = &ss;
            let response: Vec<_> = check["frequencies"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| dense_response(m, sample_point("reduced", f.as_f64().unwrap())))
                .collect();
            (mach, normalized_error(&samples(&check, k), &response), ss)
        })
        .collect()
}

/// The poles computed here from the returned A (and E), not the list the engine reports.
fn poles(ss: &Value) -> Vec<C> {
    poles_of(ss)
}

#[test]
fn global_basis_meets_the_check_data_at_new_mach_values() {
    let model = build(json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6}));
    assert_eq!(model.kind(), "parametric");
    let errors = check_errors(&model);
    let limits = [(0.15, 2e-4), (0.52, 5e-4)];
    for ((mach, error, ss), (expected_mach, limit)) in errors.iter().zip(limits) {
        assert_eq!(*mach, expected_mach);
        assert!(
            *error <= limit,
            "Mach {mach}: normalized error {error} > {limit}"
        );
        assert_eq!(ss["stable"], true, "Mach {mach}");
        assert!(is_stable(ss), "Mach {mach}: {:?}", poles_of(ss));
        assert!(poles(ss).iter().all(|p| p.re < 0.0));
        assert_eq!(ss["mach"], *mach);
    }
    assert_eq!(
        errors[0].2["order"], errors[1].2["order"],
        "the same order at every Mach"
    );
}

#[test]
fn transfer_matrix_interpolation_meets_the_check_data() {
    let model = build(json!({"parametric": {"method": "tm_interpolation"}, "tolerance": 1e-8}));
    for (mach, error, ss) in check_errors(&model) {
        assert!(error <= 1e-3, "Mach {mach}: normalized error {error}");
        assert_eq!(ss["stable"], true, "Mach {mach}");
        assert!(is_stable(&ss), "Mach {mach}: {:?}", poles_of(&ss));
    }
}

/// The training data at one Mach as a non-parametric dataset.
fn single_mach_dataset(index: usize) -> Value {
    let mut data = read_data("possio_train.json");
    let sample = data["samples"][index].clone();
    data["samples"] = json!([{"re": sample["re"], "im": sample["im"]}]);
    data.as_object_mut().unwrap().remove("parameter");
    data
}

#[test]
fn at_a_training_mach_the_global_basis_matches_the_non_parametric_engine() {
    let model = build(json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6}));
    let train = read_data("possio_train.json");
    let order = model
        .instantiate(Some(0.4), Some("descriptor"))
        .unwrap()
        .state_space_json("m")["order"]
        .as_u64()
        .unwrap();
    for index in [0, 6, 9, 18] {
        let mach = train["samples"][index]["mach"].as_f64().unwrap();
        let reference = samples(&train, index);
        let frequencies: Vec<f64> = train["frequencies"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_f64().unwrap())
            .collect();
        let error_of = |ss: &Value| {
            let m = ss;
            let response: Vec<_> = frequencies
                .iter()
                .map(|&f| dense_response(m, sample_point("reduced", f)))
                .collect();
            normalized_error(&reference, &response)
        };
        let parametric = error_of(&state_space(&model, mach));
        let single = validate_dataset(&single_mach_dataset(index)).unwrap();
        let options = parse_realize_options(Some(&json!({"order": order}))).unwrap();
        let alone = run_realize(&single, &options, &NoMonitor).unwrap();
        let non_parametric =
            error_of(&alone.instantiate(None, None).unwrap().state_space_json("m"));
        assert!(
            parametric <= 2.0 * non_parametric,
            "Mach {mach}: global basis {parametric} vs non-parametric {non_parametric} at order {order}"
        );
    }
}

/// Largest displacement of any pole between two instances, relative to its modulus.
fn worst_relative_step(from: &[C], to: &[C]) -> f64 {
    to.iter()
        .map(|p| {
            from.iter()
                .map(|q| (*p - *q).abs())
                .fold(f64::INFINITY, f64::min)
                / p.abs()
        })
        .fold(0.0, f64::max)
}

/// 100 instances over [0.1, 0.7]: all stable, one order, and poles that move continuously.
///
/// The poles of this irrational data spread from 1e-7 to 1e2 and several sweep fast (a real
/// pole passing near the origin moves by several times its own modulus in one step of 0.006),
/// so a fixed bound on the step relative to the modulus would test the step size, not
/// continuity. Continuity is tested instead by refinement: on the neighbouring pair with the
/// largest relative step, 16 sub-steps must divide that step by at least 8 — a pole that
/// appears, vanishes or jumps (a cut-off crossing, a lost conjugate partner) would not shrink.
#[test]
fn instances_over_the_mach_range_are_stable_and_their_poles_move_continuously() {
    let model = build(json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6}));
    let machs: Vec<f64> = (0..100).map(|k| 0.1 + 0.6 * k as f64 / 99.0).collect();
    let instances: Vec<Value> = machs.iter().map(|&m| state_space(&model, m)).collect();
    let order = &instances[0]["order"];
    for (m, ss) in machs.iter().zip(&instances) {
        assert_eq!(ss["stable"], true, "Mach {m}");
        assert!(is_stable(ss), "Mach {m}: {:?}", poles_of(ss));
        assert_eq!(&ss["order"], order, "Mach {m}");
    }
    let all_poles: Vec<Vec<C>> = instances.iter().map(poles).collect();
    let (worst_index, worst) = (1..machs.len())
        .map(|k| (k, worst_relative_step(&all_poles[k - 1], &all_poles[k])))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let (lo, hi) = (machs[worst_index - 1], machs[worst_index]);
    let fine: Vec<Vec<C>> = (0..=16)
        .map(|k| poles(&state_space(&model, lo + (hi - lo) * k as f64 / 16.0)))
        .collect();
    let refined = (1..fine.len())
        .map(|k| worst_relative_step(&fine[k - 1], &fine[k]))
        .fold(0.0, f64::max);
    assert!(
        refined * 8.0 <= worst,
        "between Mach {lo} and {hi}: step {worst}, after 16× refinement {refined}"
    );
}

#[test]
fn mach_outside_the_training_range_is_rejected_naming_mach() {
    let model = build(json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6}));
    let problem = model
        .instantiate(Some(0.8), None)
        .err()
        .expect("outside the range");
    assert_eq!(problem.status, 422);
    assert_eq!(problem.errors[0].field, "mach");
    let problem = model
        .instantiate(None, None)
        .err()
        .expect("mach is required");
    assert_eq!(problem.errors[0].field, "mach");
}

/// possio_train.json with every entry H_ij at sample m, frequency k multiplied by factor(m, k, i, j).
fn scaled_training(factor: impl Fn(usize, usize, usize, usize) -> f64) -> Value {
    let mut data = read_data("possio_train.json");
    for (m, sample) in data["samples"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .enumerate()
    {
        for part in ["re", "im"] {
            for (k, h) in sample[part].as_array_mut().unwrap().iter_mut().enumerate() {
                for (i, row) in h.as_array_mut().unwrap().iter_mut().enumerate() {
                    for (j, x) in row.as_array_mut().unwrap().iter_mut().enumerate() {
                        *x = json!(x.as_f64().unwrap() * factor(m, k, i, j));
                    }
                }
            }
        }
    }
    data
}

fn build_from(data: &Value, options: &Value) -> StoredModel {
    let dataset = validate_dataset(data).expect("dataset");
    let parsed = parse_realize_options(Some(options)).unwrap();
    run_realize(&dataset, &parsed, &NoMonitor).expect("parametric model")
}

/// Units do not change a parametric model: the training data times α·fᵢ·gⱼ (per output i, per
/// input j; for the global basis, which keeps the data's channel weights, α alone) give
/// instances at new Mach values whose responses are the reference's times the same factors —
/// no further from it than the model of the data perturbed by two ulps (multiplying the data by
/// a factor rounds them by one).
#[test]
fn units_do_not_change_parametric_models() {
    let check = read_data("possio_check.json");
    let unit = check["frequency_unit"].as_str().unwrap().to_string();
    let frequencies = frequencies(&check);
    let at_check = |model: &StoredModel, k: usize, unscale: &dyn Fn(usize, usize) -> f64| {
        let mach = check["samples"][k]["mach"].as_f64().unwrap();
        responses(&state_space(model, mach), &unit, &frequencies)
            .iter()
            .map(|h| scale_entries(h, unscale))
            .collect::<Vec<Vec<Vec<C>>>>()
    };
    for method in ["global_basis", "tm_interpolation"] {
        let (per_output, per_input) = if method == "global_basis" {
            ([1.0; 3], [1.0; 3])
        } else {
            ([1.0, 1e3, 1e-2], [7.0, 1e-3, 1.0])
        };
        let options = json!({"parametric": {"method": method}, "tolerance": 1e-6});
        let reference = build_from(&read_data("possio_train.json"), &options);
        let perturbed = build_from(
            &scaled_training(|m, k, i, j| {
                1.0 + 2.0 * f64::EPSILON * ((m * 31 + k * 7 + i * 3 + j) as f64).sin()
            }),
            &options,
        );
        for alpha in [1e-290, 1e290] {
            let factor = |i: usize, j: usize| alpha * per_output[i] * per_input[j];
            let scaled = build_from(&scaled_training(|_, _, i, j| factor(i, j)), &options);
            for k in 0..2 {
                let expected = at_check(&reference, k, &|_, _| 1.0);
                let rounding =
                    max_relative_difference(&expected, &at_check(&perturbed, k, &|_, _| 1.0));
                let got = at_check(&scaled, k, &|i, j| 1.0 / factor(i, j));
                let difference = max_relative_difference(&expected, &got);
                assert!(
                    difference <= 10.0 * rounding.max(1e-14),
                    "{method}, α = {alpha:e}, check sample {k}: {difference:e}, rounding alone {rounding:e}"
                );
            }
        }
    }
}

/// `states` with a parametric model: the same number of states at every Mach (so instances
/// stay comparable and interpolable), stable, and within 1 % (normalized error) of the
/// Possio solver at the check Mach values — with 16 states instead of the tolerance model's
/// 120 (and its ~300 kB of JSON per instance). Transfer-matrix interpolation takes the same
/// path (a fit to the instance's descriptor on the fit grid); building it costs one such fit
/// per training Mach, which is why only the global basis is built here.
#[test]
fn global_basis_with_16_states_at_every_mach() {
    for method in ["global_basis"] {
        let model =
            build(json!({"parametric": {"method": method}, "tolerance": 1e-6, "states": 16}));
        let errors = check_errors(&model);
        for (mach, error, ss) in &errors {
            println!("{method}, 16 states, Mach {mach}: normalized error {error:.3e}");
            assert_eq!(ss["A"].as_array().map_or(0, Vec::len), 16, "Mach {mach}");
            assert!(is_stable(ss), "Mach {mach}");
            assert!(*error < 1e-2, "{method}, Mach {mach}: {error:e}");
        }
        for mach in [0.1, 0.33, 0.7] {
            let ss = state_space(&model, mach);
            assert_eq!(ss["A"].as_array().map_or(0, Vec::len), 16, "Mach {mach}");
        }
    }
}

/// The global basis between its training Mach numbers (issue 26 item 3): each interior training
/// Mach is left out in turn, the model is built from the other 18 (Lagrange on the nodes left),
/// and its instance at the left-out Mach is compared with that Mach's data, the error computed
/// here from the returned matrices. The goal is a worst normalized error of 1e-3 with
/// every instance stable; leaving a node out widens the gap the interpolation spans, so this
/// is a harder check than the model with all nodes meets.
#[test]
fn global_basis_between_training_mach_numbers_leave_one_out() {
    let full = read_data("possio_train.json");
    let count = full["samples"].as_array().unwrap().len();
    let options = json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6});
    let mut worst: f64 = 0.0;
    for left_out in 1..count - 1 {
        let mut data = full.clone();
        let sample = data["samples"].as_array_mut().unwrap().remove(left_out);
        let mach = sample["mach"].as_f64().unwrap();
        let model = build_from(&data, &options);
        let ss = state_space(&model, mach);
        let response: Vec<_> = full["frequencies"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| dense_response(&ss, sample_point("reduced", f.as_f64().unwrap())))
            .collect();
        let error = normalized_error(&samples(&full, left_out), &response);
        println!(
            "left out Mach {mach:.4}: {} states, normalized error {error:.3e}, stable {}",
            ss["order"],
            is_stable(&ss)
        );
        assert!(is_stable(&ss), "Mach {mach}: {:?}", poles_of(&ss));
        worst = worst.max(error);
    }
    println!("worst leave-one-Mach-out error of the global basis: {worst:.3e}");
    assert!(worst <= 1e-3, "worst leave-one-out error {worst:.3e}");
}
