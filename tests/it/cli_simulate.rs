//! `aerorom simulate` and `aerorom flutter` on files (issue 22 item 5): a ramp response
//! against its closed form, and the refusals naming the field.

use std::process::Command;

use serde_json::{json, Value};

fn run(model: &Value, inputs: &Value, args: &[&str]) -> (i32, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let (m, u) = (
        dir.path().join("model.json"),
        dir.path().join("inputs.json"),
    );
    std::fs::write(&m, model.to_string()).unwrap();
    std::fs::write(&u, inputs.to_string()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("simulate")
        .arg(&m)
        .arg("--inputs")
        .arg(&u)
        .args(args)
        .output()
        .unwrap();
    let stdout: Value = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (
        out.status.code().unwrap_or(-1),
        stdout,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// ẋ = −x + u, y = 2x + 0.5u, u = t from x(0) = 0: y = 2(t − 1 + e^{−t}) + 0.5t.
#[test]
fn simulate_prints_the_exact_ramp_response() {
    let model = json!({"name": "lag", "time": "continuous", "A": [[-1.0]], "B": [[1.0]],
                       "C": [[2.0]], "D": [[0.5]]});
    let h = 0.25;
    let inputs: Vec<Value> = (0..40).map(|k| json!([k as f64 * h])).collect();
    let (code, out, err) = run(&model, &json!(inputs), &["--time-step", "0.25"]);
    assert_eq!(code, 0, "{err}");
    let time = out["time"].as_array().unwrap();
    let outputs = out["outputs"].as_array().unwrap();
    assert_eq!(time.len(), 40);
    for (t, y) in time.iter().zip(outputs) {
        let t = t.as_f64().unwrap();
        let exact = 2.0 * (t - 1.0 + (-t).exp()) + 0.5 * t;
        let y = y[0].as_f64().unwrap();
        assert!(
            (y - exact).abs() < 1e-12 * (1.0 + exact.abs()),
            "{t}: {y} vs {exact}"
        );
    }
    // the object form with an initial state
    let (code, out, err) = run(
        &model,
        &json!({"inputs": [[0.0], [0.0]], "initial_state": [1.0]}),
        &["--time-step", "0.25"],
    );
    assert_eq!(code, 0, "{err}");
    let y1 = out["outputs"][1][0].as_f64().unwrap();
    assert!((y1 - 2.0 * (-0.25f64).exp()).abs() < 1e-12, "{y1}");
}

#[test]
fn simulate_refusals_name_the_field() {
    let model = json!({"name": "lag", "time": "continuous", "A": [[-1.0]], "B": [[1.0]],
                       "C": [[2.0]], "D": [[0.5]], "D2": [[1.0]]});
    let (code, _, err) = run(&model, &json!([[0.0], [1.0]]), &["--time-step", "0.1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("model_id"), "{err}");
    let model = json!({"name": "lag", "time": "continuous", "A": [[-1.0]], "B": [[1.0]],
                       "C": [[2.0]], "D": [[0.5]]});
    let (code, _, err) = run(&model, &json!([[0.0], [1.0, 2.0]]), &["--time-step", "0.1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("inputs[1]"), "{err}");
    let (code, _, err) = run(&model, &json!([[0.0]]), &["--time-step=-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("time_step"), "{err}");
}
