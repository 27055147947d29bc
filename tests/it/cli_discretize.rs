//! `aerorom discretize`: the discrete state space with its quality block, and bad options or a
//! bad model file reported as a problem document naming the field, with exit status 2.

use std::process::Command;

use crate::support::*;
use serde_json::{json, Value};

fn run(model: &Value, args: &[&str]) -> (i32, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.json");
    std::fs::write(&path, serde_json::to_string(model).unwrap()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("discretize")
        .arg(&path)
        .args(args)
        .output()
        .unwrap();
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

fn assert_rejected(model: &Value, args: &[&str], field: &str) {
    let (code, problem, stderr) = run(model, args);
    assert_eq!(code, 2, "exit status; stderr: {stderr}");
    assert_eq!(problem["status"], 422, "{problem}");
    let fields: Vec<&str> = problem["errors"]
        .as_array()
        .map(|e| e.iter().filter_map(|x| x["field"].as_str()).collect())
        .unwrap_or_default();
    assert!(
        fields.contains(&field),
        "{args:?}: expected field {field} in {fields:?}"
    );
}

/// Tustin's K_d(z) = K((2/h)(z − 1)/(z + 1)), checked at a point from the printed matrices.
#[test]
fn discretize_prints_the_discrete_state_space_with_its_quality() {
    let k = read_data("controller8.json");
    let h = 0.05;
    let (code, ss, stderr) = run(
        &k,
        &[
            "--options",
            r#"{"sampling_time": 0.05, "method": "tustin"}"#,
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(ss["time"], "discrete");
    assert_eq!(ss["sampling_time"], h);
    assert_eq!(ss["order"], 8);
    assert!(ss["model_id"].is_null());
    let q = &ss["quality"]["discretization"];
    assert_eq!(q["method"], "tustin");
    assert!((q["error"].as_f64().unwrap() - 0.107).abs() < 1.5e-3, "{q}");
    let z = C::new(0.6f64.cos(), 0.6f64.sin());
    let s = C::new(2.0 / h, 0.0) * (z - C::new(1.0, 0.0)) / (z + C::new(1.0, 0.0));
    let got = dense_response(&ss, z);
    let expected = dense_response(&k, s);
    assert!(relative_frobenius(&expected, &got) < 1e-12);
}

#[test]
fn bad_input_is_a_problem_document_and_exit_2() {
    let k = read_data("controller8.json");
    assert_rejected(&k, &[], "--options");
    assert_rejected(&k, &["--options", "{}"], "options.sampling_time");
    assert_rejected(
        &k,
        &["--options", r#"{"sampling_time": -1}"#],
        "options.sampling_time",
    );
    assert_rejected(
        &k,
        &["--options", r#"{"sampling_time": 0.05, "points": 5}"#],
        "options.points",
    );
    assert_rejected(
        &k,
        &["--options", r#"{"sampling_time": 0.05}"#, "--mach", "0.5"],
        "--mach",
    );
    let mut discrete = k.clone();
    discrete["time"] = json!("discrete");
    discrete["sampling_time"] = json!(0.05);
    assert_rejected(
        &discrete,
        &["--options", r#"{"sampling_time": 0.05}"#],
        "model",
    );
    let mut improper = k.clone();
    improper["D1"] = json!([[0.1, 0.0], [0.0, 0.0]]);
    assert_rejected(
        &improper,
        &["--options", r#"{"sampling_time": 0.05, "method": "zoh"}"#],
        "model",
    );
}
