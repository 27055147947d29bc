//! `aerorom realize`: output shape, and bad input reported as a problem document naming the
//! field with exit status 2. Small datasets are generated here from analytic models.

use std::process::Command;

use crate::support::*;
use serde_json::{json, Value};

/// H(s) = [1/(s+1), 2/(s+3)] sampled at 12 frequencies in rad/s.
fn small_dataset() -> Value {
    let frequencies: Vec<f64> = (0..12).map(|k| 0.1 * 1.5f64.powi(k)).collect();
    let sample = |f: f64| {
        let h = |a: f64, k: f64| {
            // k / (i f + a)
            let d = a * a + f * f;
            (k * a / d, -k * f / d)
        };
        let (r1, i1) = h(1.0, 1.0);
        let (r2, i2) = h(3.0, 2.0);
        (vec![vec![r1, r2]], vec![vec![i1, i2]])
    };
    let (re, im): (Vec<_>, Vec<_>) = frequencies.iter().map(|&f| sample(f)).unzip();
    json!({"name": "two lags", "frequency_unit": "rad/s", "frequencies": frequencies,
           "samples": [{"re": re, "im": im}]})
}

fn run(dataset: &Value, options: Option<&str>) -> (i32, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("data.json");
    std::fs::write(&path, serde_json::to_string(dataset).unwrap()).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_aerorom"));
    cmd.arg("realize").arg(&path);
    if let Some(o) = options {
        cmd.arg("--options").arg(o);
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let parsed = serde_json::from_str(if out.status.success() {
        &stdout
    } else {
        &stderr
    })
    .unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), parsed, stderr)
}

fn assert_rejected(dataset: &Value, options: Option<&str>, field: &str) {
    let (code, problem, stderr) = run(dataset, options);
    assert_eq!(code, 2, "exit status; stderr: {stderr}");
    assert_eq!(problem["status"], 422, "{problem}");
    let fields: Vec<&str> = problem["errors"]
        .as_array()
        .map(|e| e.iter().filter_map(|x| x["field"].as_str()).collect())
        .unwrap_or_default();
    assert!(
        fields.contains(&field),
        "expected field {field} in {fields:?}"
    );
}

#[test]
fn realize_prints_the_state_space_shape_of_the_api() {
    let (code, ss, stderr) = run(&small_dataset(), Some(r#"{"polynomial_degree": 0}"#));
    assert_eq!(code, 0, "{stderr}");
    for key in [
        "model_id",
        "mach",
        "time",
        "sampling_time",
        "frequency_unit",
        "form",
        "order",
        "inputs",
        "outputs",
        "E",
        "A",
        "B",
        "C",
        "D",
        "D1",
        "D2",
        "poles",
        "stable",
        "quality",
    ] {
        assert!(ss.get(key).is_some(), "missing {key}");
    }
    assert_eq!(ss["form"], "ode");
    assert!(ss["E"].is_null());
    // two first-order lags: two real poles at −1 and −3, computed here from the returned A
    let mut poles = poles_of(&ss);
    poles.sort_by(|a, b| a.re.total_cmp(&b.re));
    assert_eq!(poles.len(), 2);
    assert!(
        (poles[0] - C::new(-3.0, 0.0)).abs() < 1e-8 && (poles[1] - C::new(-1.0, 0.0)).abs() < 1e-8,
        "{poles:?}"
    );
    assert_eq!(ss["stable"], is_stable(&ss));
    // the returned matrices reproduce the data (evaluated here, not by the engine), and the
    // reported error is that figure
    let data = small_dataset();
    let unit = data["frequency_unit"].as_str().unwrap();
    let error = normalized_error(
        &samples(&data, 0),
        &responses(&ss, unit, &frequencies(&data)),
    );
    assert!(error < 1e-10, "error {error:e}");
    let reported = ss["quality"]["normalized_error"].as_f64().unwrap();
    assert!(
        (reported - error).abs() <= 1e-12,
        "reported {reported:e}, computed {error:e}"
    );
}

#[test]
fn a_nan_is_rejected_naming_its_position() {
    let mut d = small_dataset();
    d["samples"][0]["re"][3][0][1] = json!("NaN");
    assert_rejected(&d, None, "samples[0].re[3][0][1]");
}

#[test]
fn a_bare_nan_token_is_rejected_naming_its_position() {
    let text = serde_json::to_string(&small_dataset()).unwrap();
    let first = text.find("\"re\":[[[").unwrap() + "\"re\":[[[".len();
    let end = first + text[first..].find(',').unwrap();
    let patched = format!("{}NaN{}", &text[..first], &text[end..]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.json");
    std::fs::write(&path, patched).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("realize")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let problem: Value = serde_json::from_slice(&out.stderr).unwrap();
    assert_eq!(problem["errors"][0]["field"], "samples[0].re[0][0][0]");
}

#[test]
fn a_shape_mismatch_is_rejected() {
    let mut d = small_dataset();
    d["samples"][0]["im"][5] = json!([[0.1]]);
    assert_rejected(&d, None, "samples[0].im[5][0]");
}

#[test]
fn non_increasing_frequencies_are_rejected() {
    let mut d = small_dataset();
    d["frequencies"][4] = d["frequencies"][3].clone();
    assert_rejected(&d, None, "frequencies[4]");
}

#[test]
fn a_negative_frequency_is_rejected() {
    let mut d = small_dataset();
    d["frequencies"][0] = json!(-0.1);
    assert_rejected(&d, None, "frequencies[0]");
}

#[test]
fn an_unknown_option_is_rejected() {
    assert_rejected(
        &small_dataset(),
        Some(r#"{"tolerence": 1e-6}"#),
        "options.tolerence",
    );
}

/// A flutter job's id names a stored job: without the service it is refused, naming the field
/// (docs/methods/subspace.md: give the roots as `re`/`im`).
#[test]
fn a_flutter_job_id_needs_the_service() {
    let options = r#"{"method": "sidort", "order": 2,
                      "imposed_poles": {"flutter_job_id": "j", "velocity": 10.0}}"#;
    assert_rejected(
        &small_dataset(),
        Some(options),
        "options.imposed_poles.flutter_job_id",
    );
}

#[test]
fn order_zero_is_rejected() {
    assert_rejected(&small_dataset(), Some(r#"{"order": 0}"#), "options.order");
}

/// H(s) = 1/(s + 1) + 2/(s + 3) + 1.5/(s − 0.5): one unstable pole, at 30 frequencies.
fn unstable_dataset() -> Value {
    let frequencies: Vec<f64> = (0..30).map(|k| 0.01 * 1.3f64.powi(k)).collect();
    let (re, im): (Vec<_>, Vec<_>) = frequencies
        .iter()
        .map(|&f| {
            // g / (i f − p) = g (−p − i f) / (p² + f²)
            let lag = |g: f64, p: f64| {
                let d = p * p + f * f;
                C::new(-g * p / d, -g * f / d)
            };
            let h = lag(1.0, -1.0) + lag(2.0, -3.0) + lag(1.5, 0.5);
            (vec![vec![h.re]], vec![vec![h.im]])
        })
        .unzip();
    json!({"name": "one unstable pole", "frequency_unit": "rad/s", "frequencies": frequencies,
           "samples": [{"re": re, "im": im}]})
}

/// Paper 002 eq. 8: the stable poles stay, the anti-stable part g/(s − a) is replaced by Nehari's
/// approximant, which for one real pole is the constant −g/(2a) (g/(s − a) + g/(2a) is g/(2a)
/// times the all-pass (s + a)/(s − a)): no pole takes its place, whereas mirroring puts one at
/// −a.
#[test]
fn hinf_replaces_an_unstable_pole_by_its_optimal_stable_approximation() {
    let sorted_poles = |options: &str| {
        let (code, ss, stderr) = run(&unstable_dataset(), Some(options));
        assert_eq!(code, 0, "{stderr}");
        assert!(is_stable(&ss), "{}", ss["A"]);
        let mut poles = poles_of(&ss);
        poles.sort_by(|a, b| a.re.total_cmp(&b.re));
        poles
    };
    let hinf = sorted_poles(r#"{"order": 3, "stabilize": "hinf", "polynomial_degree": 0}"#);
    assert_eq!(hinf.len(), 2, "{hinf:?}");
    assert!((hinf[0] - C::new(-3.0, 0.0)).abs() < 1e-6, "{hinf:?}");
    assert!((hinf[1] - C::new(-1.0, 0.0)).abs() < 1e-6, "{hinf:?}");
    let mirror = sorted_poles(r#"{"order": 3, "stabilize": "mirror", "polynomial_degree": 0}"#);
    assert_eq!(mirror.len(), 3, "{mirror:?}");
    assert!(mirror.iter().any(|&p| (p - C::new(-0.5, 0.0)).abs() < 1e-6));
}

#[test]
fn hinf_is_refused_for_a_parametric_dataset() {
    let options = r#"{"parametric": {"method": "global_basis"}, "stabilize": "hinf"}"#;
    let (code, problem) = run_parametric(&parametric_dataset(&[0.1, 0.3, 0.5]), options, &["0.2"]);
    assert_eq!(code, 2, "{problem}");
    assert!(
        problem.to_string().contains("options.stabilize"),
        "{problem}"
    );
}

#[test]
fn an_unreadable_file_is_a_problem_with_exit_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args(["realize", "/nonexistent/data.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let problem: Value = serde_json::from_slice(&out.stderr).unwrap();
    assert_eq!(problem["status"], 400);
}

/// H(s, M) = 1/(s + 1 + M) at 10 frequencies and the given Mach values.
fn parametric_dataset(machs: &[f64]) -> Value {
    let frequencies: Vec<f64> = (0..10).map(|k| 0.1 * 1.6f64.powi(k)).collect();
    let samples: Vec<Value> = machs
        .iter()
        .map(|&m| {
            let (re, im): (Vec<_>, Vec<_>) = frequencies
                .iter()
                .map(|&f| {
                    let a = 1.0 + m;
                    let d = a * a + f * f;
                    (vec![vec![a / d]], vec![vec![-f / d]])
                })
                .unzip();
            json!({"mach": m, "re": re, "im": im})
        })
        .collect();
    json!({"name": "lag over Mach", "frequency_unit": "reduced", "frequencies": frequencies,
           "parameter": "mach", "samples": samples})
}

fn run_parametric(dataset: &Value, options: &str, machs: &[&str]) -> (i32, Value) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("data.json");
    std::fs::write(&path, serde_json::to_string(dataset).unwrap()).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_aerorom"));
    cmd.arg("realize").arg(&path).arg("--options").arg(options);
    for m in machs {
        cmd.arg("--mach").arg(m);
    }
    let out = cmd.output().unwrap();
    let text = if out.status.success() {
        &out.stdout
    } else {
        &out.stderr
    };
    (
        out.status.code().unwrap_or(-1),
        serde_json::from_slice(text).unwrap_or(Value::Null),
    )
}

const GLOBAL_BASIS: &str = r#"{"parametric": {"method": "global_basis"}, "polynomial_degree": 0}"#;

#[test]
fn a_parametric_dataset_gives_one_state_space_per_mach() {
    let (code, out) = run_parametric(
        &parametric_dataset(&[0.1, 0.3, 0.5]),
        GLOBAL_BASIS,
        &["0.3", "0.5"],
    );
    assert_eq!(code, 0, "{out}");
    let list = out.as_array().expect("an array");
    assert_eq!(list.len(), 2);
    for (ss, mach) in list.iter().zip([0.3, 0.5]) {
        assert_eq!(ss["mach"], mach);
        // at a training Mach the local realization is exact: it has the pole −(1 + M)
        let nearest = poles_of(ss)
            .iter()
            .map(|p| (*p - C::new(-1.0 - mach, 0.0)).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1e-6,
            "no pole at −{} (nearest {nearest})",
            1.0 + mach
        );
        assert!(is_stable(ss), "Mach {mach}: {:?}", poles_of(ss));
        assert_eq!(ss["stable"], true);
    }
}

fn assert_parametric_rejected(dataset: &Value, machs: &[&str], field: &str) {
    let (code, problem) = run_parametric(dataset, GLOBAL_BASIS, machs);
    assert_eq!(code, 2, "{problem}");
    let fields: Vec<&str> = problem["errors"]
        .as_array()
        .map(|e| e.iter().filter_map(|x| x["field"].as_str()).collect())
        .unwrap_or_default();
    assert!(fields.contains(&field), "expected {field} in {fields:?}");
}

#[test]
fn one_mach_value_only_is_rejected() {
    assert_parametric_rejected(&parametric_dataset(&[0.3]), &["0.3"], "samples");
}

#[test]
fn a_duplicated_mach_is_rejected() {
    assert_parametric_rejected(
        &parametric_dataset(&[0.1, 0.3, 0.3]),
        &["0.2"],
        "samples[2].mach",
    );
}

#[test]
fn a_mach_outside_the_unit_interval_is_rejected() {
    assert_parametric_rejected(
        &parametric_dataset(&[0.1, 1.2]),
        &["0.2"],
        "samples[1].mach",
    );
}

#[test]
fn mismatched_frequency_grids_are_rejected() {
    let mut d = parametric_dataset(&[0.1, 0.3]);
    d["samples"][1]["re"].as_array_mut().unwrap().pop();
    assert_parametric_rejected(&d, &["0.2"], "samples[1].re");
}

#[test]
fn a_requested_mach_outside_the_training_range_is_rejected() {
    assert_parametric_rejected(&parametric_dataset(&[0.1, 0.3, 0.5]), &["0.7"], "mach");
}

#[test]
fn a_parametric_dataset_needs_a_mach() {
    assert_parametric_rejected(&parametric_dataset(&[0.1, 0.3, 0.5]), &[], "--mach");
}

/// `aerorom compare`: one row per method and number of states, with fit and held-out
/// errors (Roger has min(n_y, n_u) = 1 state per lag here, so every cell exists). A bad
/// method is exit 2 naming --methods.
#[test]
fn compare_prints_one_row_per_method_and_size() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("data.json");
    std::fs::write(&path, serde_json::to_string(&small_dataset()).unwrap()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args(["compare"])
        .arg(&path)
        .args([
            "--methods",
            "loewner,minimum_state,roger",
            "--states",
            "1,2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Value = serde_json::from_slice(&out.stdout).expect("JSON table");
    let rows = rows.as_array().expect("array");
    assert_eq!(rows.len(), 6);
    for r in rows {
        assert!(r["fit_error"].as_f64().is_some(), "{r}");
        assert!(r["validation_error"].as_f64().is_some(), "{r}");
    }
    // two lags 1/(s+1), 2/(s+3): two states are exact for the Loewner fit
    let two = rows
        .iter()
        .find(|r| r["method"] == "loewner" && r["states"] == 2)
        .unwrap();
    assert!(two["fit_error"].as_f64().unwrap() < 1e-8, "{two}");
    assert!(two["validation_error"].as_f64().unwrap() < 1e-6, "{two}");

    let bad = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args(["compare"])
        .arg(&path)
        .args(["--methods", "loewner,vf"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let problem: Value = serde_json::from_slice(&bad.stderr).expect("problem document");
    assert!(problem.to_string().contains("--methods"), "{problem}");
}
