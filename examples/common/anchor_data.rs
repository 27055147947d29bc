//! The data file the Python anchors of the benchmarks read (pyMOR, fsid): angular frequencies and
//! the samples' real and imaginary parts, `{"omega": [N], "re": [N][p][m], "im": [N][p][m]}`.

use faer::{c64, Mat};

/// Writes the anchor file of one response to a temporary path and returns the path.
pub fn write_anchor_data(
    stem: &str,
    omegas: &[f64],
    values: &[Mat<c64>],
) -> Result<std::path::PathBuf, String> {
    let part = |f: fn(&c64) -> f64| -> Vec<Vec<Vec<f64>>> {
        values
            .iter()
            .map(|h| {
                (0..h.nrows())
                    .map(|i| (0..h.ncols()).map(|j| f(&h[(i, j)])).collect())
                    .collect()
            })
            .collect()
    };
    let body = serde_json::json!({"omega": omegas, "re": part(|z| z.re), "im": part(|z| z.im)});
    let path = std::env::temp_dir().join(format!("{stem}_{}.json", std::process::id()));
    std::fs::write(&path, body.to_string()).map_err(|e| e.to_string())?;
    Ok(path)
}

/// Runs `examples/SCRIPT` with PYTHON and `args`, removes the data file at `data`, and returns
/// the script's one JSON line, or why not.
pub fn run_anchor(
    python: &str,
    script: &str,
    args: &[String],
    data: &std::path::Path,
) -> Result<serde_json::Value, String> {
    let script = format!("{}/examples/{script}", env!("CARGO_MANIFEST_DIR"));
    let out = std::process::Command::new(python)
        .arg(&script)
        .args(args)
        .output()
        .map_err(|e| e.to_string());
    let _ = std::fs::remove_file(data);
    let out = out?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())
}
