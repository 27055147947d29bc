//! Real-like sparse aerodynamic data for model-selection studies: generalized aerodynamic
//! matrices of a straight wing in strip theory, built from the Possio solver's section
//! transfer matrix (`possio_check.json`: inputs h/b, θ, β; outputs c_l, c_mθ, c_mβ).
//!
//! Q_mn(ik) = Σ_strips Δy · Φ_m(y)ᵀ A(ik) Φ_n(y), Φ_m(y) = (h, θ, β) of mode m at span y:
//! bending modes (heave), torsion modes (pitch) and a flap mode (β over the outer half), so
//! every entry mixes the nine section functions as a doublet-lattice matrix mixes panels.

use faer::{c64, Mat};

/// Frequencies a flutter analysis would ask a doublet-lattice code for: dense at low k.
pub const DLM_REDUCED_FREQUENCIES: [f64; 12] = [
    1e-4, 0.01, 0.03, 0.06, 0.1, 0.15, 0.22, 0.3, 0.45, 0.7, 1.0, 1.5,
];

const STRIPS: usize = 20;

/// Mode m's (h, θ, β) at span fraction y ∈ (0, 1].
fn mode_shape(m: usize, y: f64) -> [f64; 3] {
    let pi = std::f64::consts::PI;
    match m {
        0 => [y * y, 0.0, 0.0],                            // first bending
        1 => [0.0, (0.5 * pi * y).sin(), 0.0],             // first torsion
        2 => [y * y * (1.0 - 1.6 * y), 0.0, 0.0],          // second bending
        3 => [0.0, 0.0, if y > 0.5 { 1.0 } else { 0.0 }],  // flap rotation
        4 => [0.0, (1.5 * pi * y).sin(), 0.0],             // second torsion
        _ => [0.3 * y * y * y, 0.2 * (pi * y).sin(), 0.0], // bending–torsion mix
    }
}

/// The generalized matrix of `modes` modes at each section sample.
pub fn strip_wing(section: &[Mat<c64>], modes: usize) -> Vec<Mat<c64>> {
    section
        .iter()
        .map(|a| {
            let mut q = Mat::<c64>::zeros(modes, modes);
            for strip in 0..STRIPS {
                let y = (strip as f64 + 0.5) / STRIPS as f64;
                let dy = 1.0 / STRIPS as f64;
                let phi: Vec<[f64; 3]> = (0..modes).map(|m| mode_shape(m, y)).collect();
                for m in 0..modes {
                    for n in 0..modes {
                        let mut v = c64::new(0.0, 0.0);
                        for i in 0..3 {
                            for j in 0..3 {
                                v += a[(i, j)] * (phi[m][i] * phi[n][j]);
                            }
                        }
                        q[(m, n)] += v * dy;
                    }
                }
            }
            q
        })
        .collect()
}

/// Indices of the samples nearest to each wanted frequency (sorted, distinct).
pub fn nearest_indices(frequencies: &[f64], wanted: &[f64]) -> Vec<usize> {
    let mut picked: Vec<usize> = wanted
        .iter()
        .map(|&w| {
            (0..frequencies.len())
                .min_by(|&a, &b| {
                    (frequencies[a].ln() - w.ln())
                        .abs()
                        .total_cmp(&(frequencies[b].ln() - w.ln()).abs())
                })
                .unwrap_or(0)
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    picked
}
