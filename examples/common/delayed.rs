//! The synthetic irrational data set the benchmarks share: a flexible 3 × 2 model with an
//! input delay (paper 004 §2).

use faer::{c64, Mat};

use aerorom::numerics::{FrequencyData, FrequencyUnit, Sample};

/// A 3 × 2 flexible model (12 modes, 1–100 rad/s, damping 0.02) whose second input is delayed
/// by 50 ms: H(s) = C (sI − A)⁻¹ B diag(1, e^{−0.05 s}), at 2000 log-spaced ω in [1e-2, 1e3].
pub fn delayed_flexible(n_points: usize) -> FrequencyData {
    let modes: Vec<(f64, [f64; 3], [f64; 2])> = (0..12)
        .map(|m| {
            let w = 10f64.powf(2.0 * m as f64 / 11.0);
            let t = m as f64;
            (
                [(t * 0.7).sin(), (t * 1.3).cos(), (t * 2.1 + 0.5).sin()],
                [(t * 0.9 + 0.2).cos(), (t * 1.7).sin() + 0.3],
            )
                .into_with(w)
        })
        .collect();
    let omegas: Vec<f64> = (0..n_points)
        .map(|k| 10f64.powf(-2.0 + 5.0 * k as f64 / (n_points - 1) as f64))
        .collect();
    let values = omegas
        .iter()
        .map(|&w| {
            let s = c64::new(0.0, w);
            let delay = (-s * 0.05).exp();
            Mat::from_fn(3, 2, |i, j| {
                let mut h = c64::new(0.0, 0.0);
                for (wm, c, b) in &modes {
                    h += c[i] * b[j] * wm * wm / (s * s + 2.0 * 0.02 * wm * s + wm * wm);
                }
                if j == 1 {
                    h * delay
                } else {
                    h
                }
            })
        })
        .collect();
    FrequencyData::new(
        FrequencyUnit::RadPerS,
        omegas,
        vec![Sample { mach: None, values }],
    )
    .expect("valid")
}

trait IntoWith {
    fn into_with(self, w: f64) -> (f64, [f64; 3], [f64; 2]);
}

impl IntoWith for ([f64; 3], [f64; 2]) {
    fn into_with(self, w: f64) -> (f64, [f64; 3], [f64; 2]) {
        (w, self.0, self.1)
    }
}
