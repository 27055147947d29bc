//! Writes examples/delayed_wing.json: the frequency response of an analytic 2 × 2 model with
//! three lightly damped modes and an input delay (irrational, as in paper 004 §2), so the
//! README's first command has data of the project's own.
//!
//! cargo run --example make_example_dataset

use serde_json::json;

/// H(s) = Σ_m c_m b_mᵀ / (s² + 2ζω_m s + ω_m²) · diag(1, e^{−sτ}).
fn response(f_hz: f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let modes = [
        (1.2, [1.0, 0.4], [0.8, -0.5]),
        (3.5, [-0.6, 1.1], [0.3, 0.9]),
        (7.0, [0.5, 0.7], [-1.0, 0.4]),
    ];
    let (zeta, tau) = (0.03, 0.02);
    let w = std::f64::consts::TAU * f_hz;
    let mut re = vec![vec![0.0; 2]; 2];
    let mut im = vec![vec![0.0; 2]; 2];
    for (f_mode, c, b) in modes {
        let wm = std::f64::consts::TAU * f_mode;
        // 1 / (wm² − w² + 2iζ wm w)
        let (dr, di) = (wm * wm - w * w, 2.0 * zeta * wm * w);
        let d = dr * dr + di * di;
        let (gr, gi) = (dr / d, -di / d);
        for i in 0..2 {
            for j in 0..2 {
                // input j = 1 is delayed by τ
                let (pr, pi) = if j == 1 {
                    ((w * tau).cos(), -(w * tau).sin())
                } else {
                    (1.0, 0.0)
                };
                let k = c[i] * b[j] * wm * wm;
                re[i][j] += k * (gr * pr - gi * pi);
                im[i][j] += k * (gr * pi + gi * pr);
            }
        }
    }
    (re, im)
}

fn main() {
    let frequencies: Vec<f64> = (0..120)
        .map(|k| 0.05 + (12.0 - 0.05) * k as f64 / 119.0)
        .collect();
    let (re, im): (Vec<_>, Vec<_>) = frequencies.iter().map(|&f| response(f)).unzip();
    let dataset = json!({
        "name": "delayed wing (analytic example)",
        "description": "three modes at 1.2, 3.5 and 7 Hz, damping 0.03, second input delayed by 20 ms",
        "inputs": ["aileron", "gust"],
        "outputs": ["acceleration", "bending"],
        "frequency_unit": "hz",
        "frequencies": frequencies,
        "samples": [{"re": re, "im": im}],
    });
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/delayed_wing.json");
    std::fs::write(path, serde_json::to_string(&dataset).expect("serializable")).expect("writable");
    println!("wrote {path}");
}
