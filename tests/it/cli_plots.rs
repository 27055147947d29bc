//! `aerorom realize … --plot DIR` (issue 13 item 3): the SVGs of every kind that applies are
//! written beside the JSON output, well-formed, one curve per pair in the Bode diagram.

use std::process::Command;

use crate::support::*;

/// Circles: data points and poles.
fn circles(svg: &str) -> usize {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    doc.descendants()
        .filter(|n| n.tag_name().name() == "circle")
        .count()
}

fn curves(svg: &str) -> usize {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    doc.descendants()
        .filter(|n| n.tag_name().name() == "polyline" && n.attribute("stroke-width") == Some("2"))
        .count()
}

#[test]
fn realize_writes_the_plots_that_apply() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("realize")
        .arg(data_path("ha145a_dlm.json"))
        .arg("--plot")
        .arg(&plots)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout stays JSON");
    assert!(json["A"].is_array());
    let mut names: Vec<String> = std::fs::read_dir(&plots)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "bode.svg",
            "error.svg",
            "poles.svg",
            "sigma.svg",
            "singular-values.svg"
        ]
    );
    for name in &names {
        let svg = std::fs::read_to_string(plots.join(name)).unwrap();
        assert!(curves(&svg) + circles(&svg) >= 1, "{name} draws nothing");
    }
    // 2 outputs × 2 inputs, gain and phase
    assert_eq!(
        curves(&std::fs::read_to_string(plots.join("bode.svg")).unwrap()),
        8
    );
}

#[test]
fn an_unwritable_plot_directory_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a file");
    std::fs::write(&file, "x").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("realize")
        .arg(data_path("ha145a_dlm.json"))
        .arg("--plot")
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write the plots"));
}
