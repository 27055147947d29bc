//! `aerorom realize --op4 FILE --matrix QHH --k … [--mach …]` (issue 13 item 1): the same
//! files as `POST /v1/datasets` with an OP4 body, realized in-process. The models are checked
//! against the values pyNastran wrote (tests/data/op4/*.json), evaluated here by dense
//! elimination on the returned matrices; with standard error not a terminal nothing but a
//! problem document goes there (no progress bars in logs).

use crate::support;

use std::process::Command;

use crate::support::{dense_response, relative_frobenius, C};
use serde_json::Value;

fn fixture_json(name: &str) -> Value {
    let path = support::data_path("op4").join(format!("{name}.json"));
    serde_json::from_slice(&std::fs::read(path).expect("fixture")).expect("fixture JSON")
}

fn list(v: &Value) -> String {
    v.as_array()
        .expect("list")
        .iter()
        .map(|x| x.as_f64().expect("number").to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn realize(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("realize")
        .args(args)
        .output()
        .expect("aerorom runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Q(i k) of block (mach b, k kk) as written.
fn written_block(expected: &Value, b: usize, kk: usize) -> Vec<Vec<C>> {
    let q = &expected["matrices"][0];
    let n_h = q["nrows"].as_u64().expect("nrows") as usize;
    let n_k = expected["k"].as_array().expect("k").len();
    (0..n_h)
        .map(|i| {
            (0..n_h)
                .map(|j| {
                    let c = (b * n_k + kk) * n_h + j;
                    C::new(
                        q["re"][i][c].as_f64().expect("re"),
                        q["im"][i][c].as_f64().expect("im"),
                    )
                })
                .collect()
        })
        .collect()
}

/// The worst relative error of a realization over the file's k values at block row b.
fn worst_error(ss: &Value, expected: &Value, b: usize) -> f64 {
    let ks: Vec<f64> = expected["k"]
        .as_array()
        .expect("k")
        .iter()
        .map(|k| k.as_f64().expect("k"))
        .collect();
    ks.iter()
        .enumerate()
        .map(|(kk, &k)| {
            relative_frobenius(
                &written_block(expected, b, kk),
                &dense_response(ss, C::new(0.0, k)),
            )
        })
        .fold(0.0, f64::max)
}

#[test]
fn an_op4_qhh_is_realized() {
    let expected = fixture_json("qhh_sparse_double");
    let file = support::data_path("op4/qhh_sparse_double.op4");
    let ks = list(&expected["k"]);
    let (code, stdout, stderr) = realize(&[
        "--op4",
        file.to_str().expect("path"),
        "--matrix",
        "QHH",
        "--k",
        &ks,
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(
        stderr, "",
        "no progress output when stderr is not a terminal"
    );
    let ss: Value = serde_json::from_str(&stdout).expect("state space JSON");
    assert_eq!(ss["frequency_unit"], "reduced");
    let error = worst_error(&ss, &expected, 0);
    assert!(error < 1e-6, "worst relative error {error:e}");
}

#[test]
fn several_mach_numbers_give_one_realization_each() {
    let expected = fixture_json("qhh_multi_mach");
    let file = support::data_path("op4/qhh_multi_mach.op4");
    let machs = list(&expected["mach"]);
    let (code, stdout, stderr) = realize(&[
        "--op4",
        file.to_str().expect("path"),
        "--matrix",
        "QHH",
        "--k",
        &list(&expected["k"]),
        "--mach",
        &machs,
        // several Mach numbers make a parametric dataset, which needs its method
        "--options",
        r#"{"parametric": {"method": "tm_interpolation"}}"#,
    ]);
    assert_eq!(code, 0, "{stderr}");
    let instances: Value = serde_json::from_str(&stdout).expect("JSON");
    let instances = instances
        .as_array()
        .expect("one realization per Mach number");
    assert_eq!(instances.len(), 3);
    // Five frequencies do not determine the fixture's rational model, so the fit is not exact:
    // what the command must get right is which blocks are which Mach number's (Mach-major).
    // Each instance is nearer its own Mach number's blocks than any other's, by the spread of
    // the data over Mach.
    for (b, ss) in instances.iter().enumerate() {
        assert_eq!(ss["mach"], expected["mach"][b]);
        let own = worst_error(ss, &expected, b);
        for other in (0..3).filter(|&o| o != b) {
            let theirs = worst_error(ss, &expected, other);
            assert!(
                own < 0.5 * theirs,
                "Mach {}: error {own:e} at its blocks, {theirs:e} at Mach {}'s",
                ss["mach"],
                expected["mach"][other]
            );
        }
    }
}

#[test]
fn a_wrong_k_count_names_the_option() {
    let file = support::data_path("op4/qhh_dense_double.op4");
    let (code, _, stderr) = realize(&[
        "--op4",
        file.to_str().expect("path"),
        "--matrix",
        "QHH",
        "--k",
        "0.1,0.2,0.3",
    ]);
    assert_eq!(code, 2, "{stderr}");
    let problem: Value = serde_json::from_str(&stderr).expect("problem JSON");
    assert_eq!(problem["errors"][0]["field"], "--k", "{problem}");
    let (code, _, stderr) = realize(&[
        "--op4",
        file.to_str().expect("path"),
        "--matrix",
        "XYZ",
        "--k",
        "0.1,0.2",
    ]);
    assert_eq!(code, 2, "{stderr}");
    let problem: Value = serde_json::from_str(&stderr).expect("problem JSON");
    assert_eq!(problem["errors"][0]["field"], "--matrix", "{problem}");
}
