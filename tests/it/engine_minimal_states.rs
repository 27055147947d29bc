//! Issue 8 on real-like sparse wing data (12 reduced frequencies on [1e-4, 1.5], as a flutter
//! analysis asks a doublet-lattice code for): strip-theory generalized matrices of a wing built
//! from the Possio section matrix of `possio_check.json` (examples/common/wing.rs). Every
//! figure is computed here from the returned matrices, with the test's own leave-one-out.

#[path = "../../examples/common/wing.rs"]
mod wing;

use crate::support::*;
use faer::{c64, Mat};
use serde_json::{json, Value};

use aerorom::contract::dataset::{parse_dataset, DatasetLimits};
use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::NoMonitor;

/// The wing's `modes` × `modes` generalized matrix at the DLM frequencies, from the section
/// matrix of the `sample`-th Mach value of possio_check.json.
fn wing_dataset(sample: usize, modes: usize) -> Value {
    let check = read_data("possio_check.json");
    let all = frequencies(&check);
    let section = samples(&check, sample);
    let picked = wing::nearest_indices(&all, &wing::DLM_REDUCED_FREQUENCIES);
    let matrices: Vec<Mat<c64>> = picked
        .iter()
        .map(|&k| {
            let h = &section[k];
            Mat::from_fn(h.len(), h[0].len(), |i, j| c64::new(h[i][j].re, h[i][j].im))
        })
        .collect();
    let values: Vec<Vec<Vec<C>>> = wing::strip_wing(&matrices, modes)
        .iter()
        .map(|q| {
            (0..q.nrows())
                .map(|i| {
                    (0..q.ncols())
                        .map(|j| C::new(q[(i, j)].re, q[(i, j)].im))
                        .collect()
                })
                .collect()
        })
        .collect();
    let freqs: Vec<f64> = picked.iter().map(|&k| all[k]).collect();
    let mut body = dataset_body("reduced", &freqs, &values);
    body["name"] = json!(format!("strip wing {modes}×{modes}"));
    body
}

/// The ODE state space, with its quality block, of `dataset` realized with `options`.
fn realize(dataset: &Value, options: &Value) -> Value {
    let text = serde_json::to_vec(dataset).expect("JSON");
    let dataset = parse_dataset(&text, DatasetLimits::default()).expect("dataset");
    let options = parse_realize_options(Some(options)).expect("valid options");
    run_realize(&dataset, &options, &NoMonitor)
        .expect("realization succeeds")
        .instantiate(None, None)
        .expect("instance")
        .state_space_with_quality_json(None)
}

fn states_of(ss: &Value) -> usize {
    ss["A"].as_array().map_or(0, Vec::len)
}

/// The options that refit exactly the procedure the defaults settled on: its number of
/// states and the stage of the fit the held-out error chose, validation off.
fn settled_procedure(model: &Value) -> Value {
    let validation = &model["quality"]["validation_error"];
    let mut options = json!({"states": states_of(model), "validation": false});
    if let Some(stage) = validation["refinement"].as_str() {
        options["refinement"] = json!(stage);
    }
    if let Some(n) = validation["refinement_iterations"].as_u64() {
        options["refinement_iterations"] = json!(n);
    }
    options
}

/// The defaults on a 12-frequency 4 × 4 wing give a model, not an interpolant: at most 40
/// states, a held-out error (leave one interior frequency out, refit the settled procedure,
/// measure there; computed here) within twice the worst error at the data, and the held-out
/// error the service reports is that figure.
#[test]
fn wing_4x4_defaults_give_at_most_40_states_within_twice_the_fit_error() {
    let data = wing_dataset(1, 4);
    let defaults = realize(&data, &json!({}));
    let states = states_of(&defaults);
    assert!((1..=40).contains(&states), "{states} states");
    assert!(is_stable(&defaults));
    let procedure = settled_procedure(&defaults);
    let (fit, held) = fit_and_held_out(&data, &|d| realize(d, &procedure));
    let reported = defaults["quality"]["validation_error"]["value"]
        .as_f64()
        .expect("a held-out error is reported");
    println!("defaults: {procedure}: fit {fit:.3e}, held-out {held:.3e} (reported {reported:.3e})");
    assert!(held <= 2.0 * fit, "held-out {held:e} against fit {fit:e}");
    assert!(
        (reported - held).abs() <= 1e-6 * held,
        "reported {reported:e}, recomputed {held:e}"
    );
}

/// A pinned stage is the model returned: pinning the stage the held-out error chose returns the
/// same matrices' response, and every stage name and bad value of the options is checked.
#[test]
fn a_pinned_refinement_stage_is_returned_and_bad_values_are_refused() {
    let data = wing_dataset(1, 3);
    let chosen = realize(&data, &json!({"states": 6}));
    let pinned = realize(&data, &settled_procedure(&chosen));
    let unit = "reduced";
    for f in frequencies(&data) {
        let s = sample_point(unit, f);
        let a = dense_response(&chosen, s);
        let b = dense_response(&pinned, s);
        assert!(relative_frobenius(&a, &b) < 1e-9, "at k = {f}");
    }
    for (options, field) in [
        (
            json!({"states": 6, "refinement": "newton"}),
            "options.refinement",
        ),
        (
            json!({"states": 6, "refinement": "minimax", "refinement_iterations": 2}),
            "options.refinement_iterations",
        ),
        (
            json!({"states": 6, "refinement": "roger_start", "refinement_iterations": 31}),
            "options.refinement_iterations",
        ),
        (
            json!({"order": 8, "refinement": "minimax"}),
            "options.refinement",
        ),
        (
            json!({"method": "roger", "states": 6, "refinement": "minimax"}),
            "options.refinement",
        ),
    ] {
        let problem = parse_realize_options(Some(&options)).expect_err("refused");
        let text = serde_json::to_string(&problem.to_json()).expect("JSON");
        assert!(text.contains(field), "{options}: {text}");
    }
}
