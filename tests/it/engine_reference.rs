//! Accuracy of the Loewner engine on the reference data of tests/data, with every figure
//! computed from the returned matrices by the test's own evaluation.

use crate::support::*;
use serde_json::{json, Value};

use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::NoMonitor;

/// Realizes `name` with `options` and returns the state-space JSON of `form`.
fn realize(name: &str, options: Value, form: &str) -> Value {
    let dataset = load_dataset(name);
    let options = parse_realize_options(Some(&options)).expect("valid options");
    let model = run_realize(&dataset, &options, &NoMonitor).expect("realization succeeds");
    model
        .instantiate(None, Some(form))
        .expect("instance")
        .state_space_with_quality_json(None)
}

fn response(ss: &Value, data: &Value) -> Vec<Vec<Vec<C>>> {
    let m = ss;
    let unit = data["frequency_unit"].as_str().unwrap();
    data["frequencies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| dense_response(m, sample_point(unit, f.as_f64().unwrap())))
        .collect()
}

fn all_real(ss: &Value) -> bool {
    ["E", "A", "B", "C", "D", "D1", "D2"].iter().all(|k| {
        ss[*k].is_null()
            || ss[*k].as_array().is_some_and(|rows| {
                rows.iter()
                    .all(|r| r.as_array().is_some_and(|r| r.iter().all(Value::is_f64)))
            })
    })
}

/// The poles computed here from the returned A (and E), not the list the engine reports.
fn poles(ss: &Value) -> Vec<C> {
    poles_of(ss)
}

/// Paper 001 §VII.A: damping 0.1, natural frequencies 0.1–5 Hz in 20 equal steps.
fn generating_poles() -> Vec<C> {
    let zeta: f64 = 0.1;
    (0..20)
        .flat_map(|k| {
            let f = 0.1 + (5.0 - 0.1) * k as f64 / 19.0;
            let w = std::f64::consts::TAU * f;
            let (re, im) = (-zeta * w, w * (1.0 - zeta * zeta).sqrt());
            [C::new(re, im), C::new(re, -im)]
        })
        .collect()
}

#[test]
fn random40_block_recovers_order_47_and_the_generating_poles() {
    let data = read_data("random40.json");
    let descriptor = realize(
        "random40.json",
        json!({"tangential": "block", "tolerance": 1e-10, "form": "descriptor"}),
        "descriptor",
    );
    assert_eq!(
        descriptor["order"], 47,
        "descriptor order = 40 + min(n_y, n_u)"
    );
    assert!(all_real(&descriptor));
    let e_desc = normalized_error(&samples(&data, 0), &response(&descriptor, &data));
    assert!(e_desc < 1e-9, "descriptor normalized error {e_desc}");

    let ode = realize(
        "random40.json",
        json!({"tangential": "block", "tolerance": 1e-10}),
        "ode",
    );
    assert!(all_real(&ode));
    assert!(ode["E"].is_null());
    let found = poles(&ode);
    assert_eq!(found.len(), 40, "40 finite poles");
    let expected = generating_poles();
    for p in &found {
        let nearest = expected
            .iter()
            .map(|q| (*p - *q).abs() / q.abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1e-6,
            "pole {p:?} is {nearest} from the generating ones"
        );
    }
    for q in &expected {
        assert!(
            found.iter().any(|p| (*p - *q).abs() / q.abs() < 1e-6),
            "generating pole {q:?} missing"
        );
    }
    let e_ode = normalized_error(&samples(&data, 0), &response(&ode, &data));
    assert!(e_ode < 1e-9, "ODE normalized error {e_ode}");
    assert_eq!(ode["stable"], true);
    assert!(is_stable(&ode));
}

#[test]
fn random40_one_direction_per_point_recovers_the_system() {
    let data = read_data("random40.json");
    for tangential in ["svd", "random"] {
        let ode = realize(
            "random40.json",
            json!({"tangential": tangential, "tolerance": 1e-10}),
            "ode",
        );
        assert!(all_real(&ode));
        let e = normalized_error(&samples(&data, 0), &response(&ode, &data));
        assert!(e < 1e-8, "{tangential}: normalized error {e}");
        assert_eq!(poles(&ode).len(), 40, "{tangential}: 40 poles");
    }
}

#[test]
fn theodorsen_order_8_is_stable_with_real_negative_poles() {
    let data = read_data("theodorsen.json");
    let ode = realize("theodorsen.json", json!({"order": 8}), "ode");
    assert_eq!(ode["stable"], true);
    assert!(is_stable(&ode));
    let found = poles(&ode);
    // every state of the ODE form is a pole: one per row of A
    assert_eq!(found.len(), matrix(&ode["A"]).len());
    assert!(!found.is_empty() && found.len() <= 8, "{found:?}");
    for p in &found {
        assert!(
            p.im.abs() <= 1e-12 * p.abs() && p.re < 0.0,
            "pole {p:?} is not real and negative"
        );
    }
    // paper 002 Appendix A's 8-state model reaches 4.2e-4 on this interval
    let worst = max_abs_error(&samples(&data, 0), &response(&ode, &data));
    assert!(worst < 2e-4, "maximum absolute error {worst}");
}

#[test]
fn airfoil_second_degree_coefficient_matches_theory() {
    use std::f64::consts::PI;
    let data = read_data("airfoil_incompressible.json");
    let ode = realize(
        "airfoil_incompressible.json",
        json!({"polynomial_degree": 2}),
        "ode",
    );
    // tests/data/README.md, from paper 002 eq. (9) with a = 0.1
    let exact = [[PI, -0.1 * PI], [-PI / 4.0, -(0.125 - 0.05) * PI / 2.0]];
    let d2 = matrix(&ode["D2"]);
    for i in 0..2 {
        for j in 0..2 {
            let rel = (d2[i][j] - exact[i][j]).abs() / exact[i][j].abs();
            assert!(rel < 1e-3, "D2[{i}][{j}] = {} vs {}", d2[i][j], exact[i][j]);
        }
    }
    for p in poles(&ode) {
        assert!(
            p.re < 0.0,
            "strictly proper part has an unstable pole {p:?}"
        );
    }
    let e = normalized_error(&samples(&data, 0), &response(&ode, &data));
    assert!(e < 1e-4, "normalized error {e}");
}

#[test]
fn engine_evaluator_agrees_with_an_independent_dense_solve() {
    for (name, options, form) in [
        (
            "random40.json",
            json!({"tangential": "svd", "tolerance": 1e-10}),
            "ode",
        ),
        (
            "random40.json",
            json!({"tangential": "svd", "tolerance": 1e-10, "form": "descriptor"}),
            "descriptor",
        ),
        ("theodorsen.json", json!({"order": 8}), "ode"),
        ("airfoil_incompressible.json", json!({}), "ode"),
    ] {
        let dataset = load_dataset(name);
        let parsed = parse_realize_options(Some(&options)).unwrap();
        let model = run_realize(&dataset, &parsed, &NoMonitor).unwrap();
        let instance = model.instantiate(None, Some(form)).unwrap();
        let ss = instance.state_space_json("m");
        let data = read_data(name);
        let unit = data["frequency_unit"].as_str().unwrap();
        // the data's frequencies and others between and beyond them
        let mut frequencies: Vec<f64> = data["frequencies"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_f64().unwrap())
            .collect();
        let top = *frequencies.last().unwrap();
        frequencies.extend((0..50).map(|k| top * (0.013 + 2.0 * k as f64 / 50.0)));
        let engine = instance
            .evaluate_json(&json!({"frequencies": frequencies}))
            .unwrap();
        let own = &ss;
        for (k, &f) in frequencies.iter().enumerate() {
            let h = dense_response(own, sample_point(unit, f));
            for (i, row) in h.iter().enumerate() {
                for (j, z) in row.iter().enumerate() {
                    let e = C::new(
                        engine["re"][k][i][j].as_f64().unwrap(),
                        engine["im"][k][i][j].as_f64().unwrap(),
                    );
                    let scale = h.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
                    assert!(
                        (e - *z).abs() <= 1e-10 * scale,
                        "{name} {form} f={f} ({i},{j}): engine {e:?} vs own {z:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn random40_halves_partition_recovers_the_system() {
    let data = read_data("random40.json");
    let ode = realize(
        "random40.json",
        json!({"tangential": "block", "tolerance": 1e-10, "partition": "halves"}),
        "ode",
    );
    assert_eq!(poles(&ode).len(), 40);
    let e = normalized_error(&samples(&data, 0), &response(&ode, &data));
    assert!(e < 1e-9, "normalized error {e}");
}

/// H(s) = 1/(s − 0.5) + 1/(s + 2): an unstable pole at 0.5 that the rules treat differently.
fn unstable_dataset() -> aerorom::contract::dataset::Dataset {
    let frequencies: Vec<f64> = (0..40).map(|k| 0.01 * 1.25f64.powi(k)).collect();
    let h = |w: f64| {
        let term = |a: f64| {
            let d = a * a + w * w;
            (-a / d, -w / d) // 1/(iw − a) with a the pole
        };
        let (r1, i1) = term(0.5);
        let (r2, i2) = term(-2.0);
        (vec![vec![r1 + r2]], vec![vec![i1 + i2]])
    };
    let (re, im): (Vec<_>, Vec<_>) = frequencies.iter().map(|&w| h(w)).unzip();
    let v = json!({"name": "unstable", "frequency_unit": "rad/s", "frequencies": frequencies,
                   "samples": [{"re": re, "im": im}]});
    aerorom::contract::dataset::validate_dataset(&v).unwrap()
}

#[test]
fn stabilization_rules_mirror_drop_or_keep_the_unstable_pole() {
    let dataset = unstable_dataset();
    let real_poles = |stabilize: &str| {
        let options = parse_realize_options(Some(
            &json!({"stabilize": stabilize, "polynomial_degree": 0}),
        ))
        .unwrap();
        let model = run_realize(&dataset, &options, &NoMonitor).unwrap();
        let ss = model.instantiate(None, None).unwrap().state_space_json("m");
        let mut p: Vec<f64> = poles(&ss).iter().map(|p| p.re).collect();
        p.sort_by(f64::total_cmp);
        assert_eq!(
            ss["stable"],
            is_stable(&ss),
            "{stabilize}: reported stability"
        );
        (p, ss["stable"].clone())
    };
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-8)
    };
    let (mirror, stable) = real_poles("mirror");
    assert!(close(&mirror, &[-2.0, -0.5]), "mirror: {mirror:?}");
    assert_eq!(stable, true);
    let (dropped, stable) = real_poles("drop");
    assert!(close(&dropped, &[-2.0]), "drop: {dropped:?}");
    assert_eq!(stable, true);
    let (kept, stable) = real_poles("none");
    assert!(close(&kept, &[-2.0, 0.5]), "none: {kept:?}");
    assert_eq!(stable, false);
}

// ---- issue 8: fewest states for the accuracy asked --------------------------------------

/// Realizes a dataset body with `options` (validation off: the test computes its own held-out
/// error) and returns the ODE state space.
fn realize_body(dataset: &Value, options: &Value) -> Value {
    let text = serde_json::to_vec(dataset).expect("JSON");
    let dataset = aerorom::contract::dataset::parse_dataset(
        &text,
        aerorom::contract::dataset::DatasetLimits::default(),
    )
    .expect("dataset");
    let mut options = options.clone();
    options["validation"] = json!(false);
    let options = parse_realize_options(Some(&options)).expect("valid options");
    run_realize(&dataset, &options, &NoMonitor)
        .expect("realization succeeds")
        .instantiate(None, None)
        .expect("instance")
        .state_space_with_quality_json(None)
}

fn states_of(ss: &Value) -> usize {
    ss["A"].as_array().map_or(0, Vec::len)
}

/// Each method at each number of states: (method, states, fit, held-out), computed here.
fn comparison(dataset: &Value, states: &[usize]) -> Vec<(String, usize, f64, f64)> {
    let mut rows = Vec::new();
    for method in [
        json!({"method": "loewner"}),
        json!({"method": "minimum_state"}),
        json!({"method": "minimum_state", "optimize_lags": true}),
        json!({"method": "roger"}),
    ] {
        for &s in states {
            let mut options = method.clone();
            options["states"] = json!(s);
            let ss = realize_body(dataset, &options);
            assert_eq!(states_of(&ss), s, "{options}");
            assert!(is_stable(&ss), "{options}");
            let (fit, held) = fit_and_held_out(dataset, &|d| realize_body(d, &options));
            rows.push((options.to_string(), s, fit, held));
        }
    }
    for r in &rows {
        println!(
            "{:<55} {:>3} states: fit {:.3e}, held-out {:.3e}",
            r.0, r.1, r.2, r.3
        );
    }
    rows
}

/// The Loewner model with s states must generalize better than both incumbents with s.
fn assert_loewner_wins(rows: &[(String, usize, f64, f64)]) {
    for (name, s, _, held) in rows.iter().filter(|r| !r.0.contains("loewner")) {
        let ours = rows
            .iter()
            .find(|r| r.0.contains("loewner") && r.1 == *s)
            .map(|r| r.3)
            .expect("a loewner row");
        assert!(
            ours < *held,
            "{s} states: loewner {ours:e} against {name} {held:e}"
        );
    }
}

/// HA145A (real doublet-lattice data, 21 frequencies): at 4, 8 and 16 states the held-out
/// error is below minimum-state's (default and optimized lags) and Roger's; at 4 states it
/// is below the ≈ 5e-3 the data README quotes for minimum-state with 4 lags.
#[test]
fn ha145a_fewer_states_generalize_better_than_the_incumbents() {
    let data = read_data("ha145a_dlm.json");
    let rows = comparison(&data, &[4, 8, 16]);
    assert_loewner_wins(&rows);
    let four = rows
        .iter()
        .find(|r| r.0.contains("loewner") && r.1 == 4)
        .unwrap();
    assert!(four.3 < 5e-3, "4 states: held-out {:e}", four.3);
}

/// The defaults on sparse real data give a model, not an interpolant: on HA145A (21
/// frequencies, 2 × 2) at most 40 states, whose held-out error computed here is below the
/// incumbents' best at 4, 8 and 16 states.
#[test]
fn ha145a_defaults_give_a_small_model_that_generalizes() {
    let data = read_data("ha145a_dlm.json");
    let defaults = realize_body(&data, &json!({}));
    assert!(
        states_of(&defaults) <= 40,
        "{} states",
        states_of(&defaults)
    );
    assert!(is_stable(&defaults));
    let (fit, held) = fit_and_held_out(&data, &|d| realize_body(d, &json!({})));
    println!(
        "defaults: {} states, fit {fit:.3e}, held-out {held:.3e}",
        states_of(&defaults)
    );
    for options in [
        json!({"method": "minimum_state", "states": 16, "optimize_lags": true}),
        json!({"method": "roger", "states": 16}),
    ] {
        let (_, incumbent) = fit_and_held_out(&data, &|d| realize_body(d, &options));
        assert!(
            held < incumbent,
            "defaults {held:e} against {options}: {incumbent:e}"
        );
    }
}

/// Theodorsen's function with 8 states, fitted for the absolute error: at most 3e-5 over the
/// 100 points on [1e-3, 10] (paper 002's published 8-state model: 4.2e-4).
#[test]
fn theodorsen_with_8_states_is_within_3e_5() {
    let ss = realize(
        "theodorsen.json",
        json!({"states": 8, "weighting": "absolute", "validation": false}),
        "ode",
    );
    assert_eq!(states_of(&ss), 8);
    assert!(is_stable(&ss));
    let data = read_data("theodorsen.json");
    let error = max_abs_error(&samples(&data, 0), &response(&ss, &data));
    println!("Theodorsen, 8 states: maximum absolute error {error:.3e}");
    assert!(error <= 3e-5, "{error:e}");
}
