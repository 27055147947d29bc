//! `aerorom reduce`: the reduced state space with its quality block, and bad options or a bad
//! model file reported as a problem document naming the field, with exit status 2.

use std::process::Command;

use crate::support::norms::*;
use crate::support::*;
use serde_json::{json, Value};

/// Six lightly damped modes (12 states, 2 × 2) in modal form, rad/s.
fn modes12() -> Value {
    let n = 12;
    let mut a = vec![vec![0.0; n]; n];
    let mut b = vec![vec![0.0; 2]; n];
    let mut c = vec![vec![0.0; n]; 2];
    for k in 0..6 {
        let w = 1.0 + 2.5 * k as f64;
        let (i, j) = (2 * k, 2 * k + 1);
        a[i][i] = -0.04 * w;
        a[j][j] = -0.04 * w;
        a[i][j] = w;
        a[j][i] = -w;
        let g = 1.0 / (1.0 + k as f64);
        b[j] = vec![g, 0.3 * g * (k as f64).cos()];
        c[0][i] = 1.0;
        c[1][j] = (0.7 * k as f64).sin() + 0.2;
    }
    json!({"name": "six modes", "time": "continuous", "frequency_unit": "rad/s",
           "A": a, "B": b, "C": c, "D": [[0.1, 0.0], [0.0, 0.0]]})
}

fn run_text(model_text: &str, args: &[&str]) -> (i32, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.json");
    std::fs::write(&path, model_text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("reduce")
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

fn run(model: &Value, args: &[&str]) -> (i32, Value, String) {
    run_text(&serde_json::to_string(model).unwrap(), args)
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

#[test]
fn reduce_prints_the_reduced_state_space_with_its_quality() {
    let model = modes12();
    let (code, ss, stderr) = run(&model, &["--options", r#"{"order": 6}"#]);
    assert_eq!(code, 0, "{stderr}");
    for key in [
        "model_id",
        "mach",
        "time",
        "frequency_unit",
        "form",
        "order",
        "A",
        "B",
        "C",
        "D",
        "poles",
        "stable",
        "quality",
    ] {
        assert!(ss.get(key).is_some(), "missing {key}");
    }
    assert_eq!(ss["order"], 6);
    assert_eq!(matrix(&ss["A"]).len(), 6);
    assert_eq!(ss["frequency_unit"], "rad/s");
    assert!(is_stable(&ss));
    // D is kept exactly
    assert_eq!(matrix(&ss["D"]), matrix(&model["D"]));
    let r = &ss["quality"]["reduction"];
    assert_eq!(r["method"], "balanced_truncation", "{}", ss["quality"]);
    assert_eq!(r["states"], 6);
    assert_eq!(r["input_states"], 12);
    // the reported errors are those of the printed matrices, computed here
    let (g, red) = (modal(&model), modal(&ss));
    let e = difference(&g, &red);
    let h2 = (h2_squared(&e, None) / h2_squared(&g, None)).sqrt();
    let reported = r["h2_error"].as_f64().expect("h2_error");
    assert!(
        (reported - h2).abs() <= 1e-3 * h2,
        "reported {reported}, computed {h2}"
    );
    let bound = r["hinf_bound"].as_f64().expect("hinf_bound");
    for w in [0.0, 1.0, 3.5, 6.0, 8.5, 11.0, 13.5, 30.0] {
        let s = C::new(0.0, w);
        let (h, hr) = (dense_response(&model, s), dense_response(&ss, s));
        let diff = faer::Mat::<faer::c64>::from_fn(2, 2, |i, j| {
            let d = h[i][j] - hr[i][j];
            faer::c64::new(d.re, d.im)
        });
        assert!(
            sigma_max(&diff) <= bound * (1.0 + 1e-9),
            "ω = {w}: {:e} above the bound {bound:e}",
            sigma_max(&diff)
        );
    }
}

#[test]
fn bad_options_exit_2_naming_the_field() {
    let model = modes12();
    assert_rejected(&model, &[], "--options");
    assert_rejected(&model, &["--options", r#"{"ordr": 4}"#], "options.ordr");
    assert_rejected(&model, &["--options", "{}"], "options.order");
    assert_rejected(
        &model,
        &["--options", r#"{"order": 4, "tolerance": 0.01}"#],
        "options.order",
    );
    assert_rejected(&model, &["--options", r#"{"order": 0}"#], "options.order");
    assert_rejected(&model, &["--options", r#"{"order": 13}"#], "options.order");
    assert_rejected(
        &model,
        &["--options", r#"{"tolerance": 1}"#],
        "options.tolerance",
    );
    assert_rejected(
        &model,
        &[
            "--options",
            r#"{"method": "frequency_limited", "order": 4}"#,
        ],
        "options.band",
    );
    assert_rejected(
        &model,
        &["--options", r#"{"order": 4, "band": [1, 2]}"#],
        "options.band",
    );
    assert_rejected(
        &model,
        &["--options", r#"{"order": 4}"#, "--mach", "0.5"],
        "--mach",
    );
    assert_rejected(
        &model,
        &["--options", r#"{"order": 4, "mach": 0.5}"#],
        "options.mach",
    );
    assert_rejected(&model, &["--options", "[4]"], "options");
    // not JSON: a 400 problem document, still exit 2
    let (code, problem, _) = run(&model, &["--options", "{order: 4"]);
    assert_eq!(code, 2);
    assert_eq!(problem["status"], 400, "{problem}");
}

#[test]
fn a_bad_model_file_exits_2_naming_the_field() {
    let options = ["--options", r#"{"order": 4}"#];
    let mut model = modes12();
    model["A"][0][0] = json!("NaN");
    assert_rejected(&model, &options, "A[0][0]");
    let mut model = modes12();
    model["B"] = json!([[1.0, 0.0]]);
    assert_rejected(&model, &options, "B");
    let mut model = modes12();
    model["colour"] = json!("red");
    assert_rejected(&model, &options, "colour");
    let mut model = modes12();
    model["time"] = json!("discrete");
    model["sampling_time"] = json!(0.05);
    assert_rejected(&model, &options, "time");
    // a dataset is not a model
    assert_rejected(&siso_dataset("data"), &options, "A");
    // malformed JSON and a missing file
    let (code, problem, _) = run_text("{\"A\": [[", &options);
    assert_eq!(code, 2);
    assert_eq!(problem["status"], 400, "{problem}");
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args(["reduce", "/no/such/model.json"])
        .args(options)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let problem: Value = serde_json::from_slice(&out.stderr).expect("problem document");
    assert_eq!(problem["status"], 400, "{problem}");
}
