//! `aerorom realize`: output shape, and bad input reported as a problem document naming the
//! field with exit status 2. Small datasets are generated here from analytic models.

use std::process::Command;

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
    // two first-order lags: two real poles at −1 and −3
    let mut poles: Vec<f64> = ss["poles"]["re"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_f64().unwrap())
        .collect();
    poles.sort_by(f64::total_cmp);
    assert_eq!(poles.len(), 2);
    assert!(
        (poles[0] + 3.0).abs() < 1e-8 && (poles[1] + 1.0).abs() < 1e-8,
        "{poles:?}"
    );
    assert!(ss["quality"]["normalized_error"].as_f64().unwrap() < 1e-10);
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

#[test]
fn order_zero_is_rejected() {
    assert_rejected(&small_dataset(), Some(r#"{"order": 0}"#), "options.order");
}

#[test]
fn hinf_is_rejected_until_the_lyapunov_solvers_exist() {
    assert_rejected(
        &small_dataset(),
        Some(r#"{"stabilize": "hinf"}"#),
        "options.stabilize",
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
