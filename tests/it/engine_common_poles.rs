//! Common-pole minimum-state parametric models (issue 26 item 1) on possio_train.json, checked
//! at the Mach numbers of possio_check.json that training does not contain, against an oracle:
//! a minimum-state fit of the same size made directly on the check data at that Mach. Errors
//! (paper 001 eq. 53) and poles are computed here from the returned matrices.

use crate::support::*;
use serde_json::{json, Value};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::model::{run_realize, StoredModel};
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::NoMonitor;

fn realize(dataset: &Value, options: Value) -> StoredModel {
    let dataset = validate_dataset(dataset).expect("valid dataset");
    let options = parse_realize_options(Some(&options)).expect("valid options");
    run_realize(&dataset, &options, &NoMonitor).expect("model")
}

/// The common-pole model of possio_train.json with 8 states and its leave-one-Mach-out
/// validation, built once for the tests that read it.
fn eight_states() -> &'static StoredModel {
    static MODEL: std::sync::OnceLock<StoredModel> = std::sync::OnceLock::new();
    MODEL.get_or_init(|| {
        realize(
            &read_data("possio_train.json"),
            json!({"parametric": {"method": "common_poles"}, "states": 8}),
        )
    })
}

/// The check data at sample `k` as a non-parametric dataset.
fn check_at(k: usize) -> Value {
    let mut data = read_data("possio_check.json");
    let sample = data["samples"][k].clone();
    data["samples"] = json!([{"re": sample["re"], "im": sample["im"]}]);
    data.as_object_mut().unwrap().remove("parameter");
    data
}

/// Normalized error of a state space against check sample `k`, by a dense solve per point.
fn check_error(ss: &Value, k: usize) -> f64 {
    let check = read_data("possio_check.json");
    let response: Vec<_> = check["frequencies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| dense_response(ss, sample_point("reduced", f.as_f64().unwrap())))
        .collect();
    normalized_error(&samples(&check, k), &response)
}

/// Issue 26's figure: with 8 and 12 states, within 1.5× of the oracle at Mach 0.15 and 0.52,
/// every instance stable with exactly that many states; the table and the leave-one-Mach-out
/// error of the 8-state model are printed (--nocapture; the figure's arithmetic is checked in
/// closed form below, the 12-state model is built without it). Measured ratios: 1.18 and 1.47 with 8 states, 1.26 and
/// 0.74 with 12 (Mach 0.15, 0.52); before the Lawson reweighting of the joint fit, 1.95 and
/// 2.13, 2.11 and 1.30.
#[test]
fn common_poles_are_within_one_and_a_half_of_the_oracle_at_the_check_mach_numbers() {
    let train = read_data("possio_train.json");
    let check = read_data("possio_check.json");
    let mut table = Vec::new();
    for states in [8usize, 12] {
        let clock = std::time::Instant::now();
        let built_here;
        let model = if states == 8 {
            eight_states()
        } else {
            built_here = realize(
                &train,
                json!({"parametric": {"method": "common_poles"}, "states": states,
                       "validation": false}),
            );
            &built_here
        };
        let built = clock.elapsed();
        let quality = model.quality_json().expect("quality");
        let held_out = quality["validation_error"]["value"].as_f64();
        println!(
            "common poles, {states} states: built in {built:?}, training error {}, \
             leave-one-Mach-out {held_out:?} ({})",
            quality["normalized_error"], quality["validation_error"]["method"]
        );
        if states == 8 {
            assert!(held_out.is_some_and(f64::is_finite), "{quality}");
        }
        for k in 0..2 {
            let mach = check["samples"][k]["mach"].as_f64().unwrap();
            let clock = std::time::Instant::now();
            let ss = model
                .instantiate(Some(mach), None)
                .expect("instance")
                .state_space_json("m");
            let instantiated = clock.elapsed();
            assert_eq!(ss["order"], states, "Mach {mach}");
            assert!(is_stable(&ss), "Mach {mach}: {:?}", poles_of(&ss));
            let common = check_error(&ss, k);
            let oracle_options = json!({
                "method": "minimum_state", "states": states, "optimize_lags": true,
                "validation": false
            });
            let oracle = realize(&check_at(k), oracle_options);
            println!(
                "oracle quality {}",
                oracle.quality_json().unwrap_or_default()
            );
            let oracle = oracle
                .instantiate(None, None)
                .expect("oracle instance")
                .state_space_json("m");
            assert_eq!(oracle["order"], states);
            let oracle = check_error(&oracle, k);
            println!(
                "states {states:>2}  Mach {mach:.2}  common poles {common:.3e}  oracle \
                 {oracle:.3e}  ratio {:.2}  (instance in {instantiated:?})",
                common / oracle
            );
            table.push((states, mach, common, oracle));
        }
    }
    for (states, mach, common, oracle) in table {
        assert!(
            common <= 1.5 * oracle,
            "{states} states, Mach {mach}: common poles {common} > 1.5 × oracle {oracle}"
        );
    }
}

/// The common-pole leave-one-Mach-out error in closed form (`one_pole_over_mach`): the joint
/// fit finds the one pole exactly and each Mach's residue r(M) by least squares, and the
/// model without Mach m interpolates the others' residues (Lagrange), so its error at M_m is
/// the relative interpolation error there.
#[test]
fn the_common_pole_leave_one_mach_out_error_is_the_interpolation_error_of_the_residues() {
    let data = one_pole_over_mach();
    let model = realize(
        &data.dataset,
        json!({"parametric": {"method": "common_poles"}, "states": 1}),
    );
    data.check_held_out(&model.quality_json().expect("quality"));
}

/// 100 instances over the training range share the poles of the model, and all are stable.
#[test]
fn common_pole_instances_share_their_poles_over_the_mach_range() {
    let model = eight_states();
    let sorted = |ss: &Value| {
        let mut p: Vec<f64> = poles_of(ss).iter().map(|p| p.re).collect();
        p.sort_by(f64::total_cmp);
        p
    };
    let first = sorted(
        &model
            .instantiate(Some(0.1), None)
            .unwrap()
            .state_space_json("m"),
    );
    assert_eq!(first.len(), 8);
    for k in 0..100 {
        let mach = 0.1 + 0.6 * k as f64 / 99.0;
        let ss = model
            .instantiate(Some(mach), None)
            .unwrap()
            .state_space_json("m");
        assert!(is_stable(&ss), "Mach {mach}");
        for (p, q) in sorted(&ss).iter().zip(&first) {
            assert!((p - q).abs() <= 1e-9 * q.abs(), "Mach {mach}: {p} vs {q}");
        }
    }
}

/// `states` or `lags` is required, a descriptor form and `max_states` are refused, each
/// naming its field.
#[test]
fn common_pole_options_are_checked_naming_the_field() {
    for (options, field) in [
        (
            json!({"parametric": {"method": "common_poles"}}),
            "options.states",
        ),
        (
            json!({"parametric": {"method": "common_poles"}, "max_states": 8}),
            "options.max_states",
        ),
        (
            json!({"parametric": {"method": "common_poles"}, "states": 8, "form": "descriptor"}),
            "options.form",
        ),
        (
            json!({"parametric": {"method": "common_poles"}, "states": 8, "lags": 6}),
            "options.states",
        ),
        (
            json!({"parametric": {"method": "common_poles"}, "states": 8, "method": "roger"}),
            "options.method",
        ),
    ] {
        assert_options_refused_at(&options, field);
    }
}
