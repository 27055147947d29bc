//! Pole relocation by vector fitting: Gustavsen and Semlyen (1999), eqs. (5)–(13), in the fast
//! QR form of Deschrijver et al. (2008, §III); unstable zeros of σ are flipped (1999, §V).
//!
//! With the poles p_j fixed, σ(s)H(s) ≈ Σ_j R_j/(s − p_j) + D(s) and σ(s) = 1 + Σ_j c_j/(s − p_j)
//! are fitted together (linear in R, D and c); the zeros of σ are poles that fit better, and the
//! step is repeated. Mirroring alone leaves a reflected pole where the data never put it, and
//! the others where they were chosen to go with it; letting them all move, under the same count
//! and stability, recovers much of what the reflection cost.

use faer::{c64, Mat};

use super::residue_fit::{basis_row, residual_cost, FitSet};
use crate::numerics::linalg::qr::HouseholderQr;
use crate::numerics::linalg::solve::least_squares;
use crate::numerics::models::poles::{pole_multiplicity, snap_to_real};
use crate::numerics::models::stability::{stabilize_poles, Stabilize};

/// Relocations at most. From poles near a good fit (the reflected Loewner poles) vector fitting
/// settles in a few steps (Gustavsen and Semlyen report two to five); its cost is not monotone,
/// so every step's pole set is scored and the best one kept, the start included.
pub const MAX_RELOCATIONS: usize = 10;

/// As many stable poles as `start` (real ones and one representative with Im > 0 per pair),
/// every one of modulus at most `disc`, that fit `fit` with a polynomial part up to `degree`
/// at least as well as `start` does. `disc` is the disc the start was taken from: a zero of σ
/// beyond it is projected radially onto its edge, since a pole the band does not determine
/// (far out, lightly damped) is one the polynomial part then cancels on the band and not
/// beyond it — an apparent mass that makes the aeroelastic system unstable.
pub fn relocated_poles(start: Vec<c64>, fit: &FitSet<'_>, degree: usize, disc: f64) -> Vec<c64> {
    let mut best_cost = residual_cost(&start, fit, degree);
    let mut best = start.clone();
    let mut poles = start;
    for _ in 0..MAX_RELOCATIONS {
        let Some(next) = relocate_once(&poles, fit, degree) else {
            break;
        };
        let next: Vec<c64> = next
            .into_iter()
            .map(|z| {
                if z.norm() > disc {
                    z * (disc / z.norm())
                } else {
                    z
                }
            })
            .collect();
        let cost = residual_cost(&next, fit, degree);
        if cost < best_cost {
            best_cost = cost;
            best = next.clone();
        }
        poles = next;
    }
    best
}

/// One vector-fitting step: the zeros of σ, flipped into the left half plane; None when the
/// data cannot determine the step (too few points) or it is not finite.
fn relocate_once(poles: &[c64], fit: &FitSet<'_>, degree: usize) -> Option<Vec<c64>> {
    let weights = sigma_residues(poles, fit, degree)?;
    let zeros = sigma_zeros(poles, &weights)?;
    Some(stabilize_poles(zeros, Stabilize::Mirror))
}

/// σ's real residue coefficients c. Per entry e of H, the columns [Φ, D-powers, −H_e·Φ, H_e]
/// are triangularized; the rows of R below the entry's own unknowns involve c alone, and those
/// of every entry, stacked, are the least-squares problem for c (Deschrijver et al., eq. 12).
fn sigma_residues(poles: &[c64], fit: &FitSet<'_>, degree: usize) -> Option<Mat<f64>> {
    let (n_y, n_u) = (fit.values[0].nrows(), fit.values[0].ncols());
    // one real basis column per real pole, two per pair: the poles' multiplicity
    let m = pole_multiplicity(poles);
    let own = m + degree + 1;
    let n_cols = own + m + 1;
    let n_rows = 2 * fit.omegas.len();
    if n_rows < n_cols {
        return None;
    }
    let rows: Vec<Vec<c64>> = fit
        .omegas
        .iter()
        .map(|&w| basis_row(c64::new(0.0, w), poles, degree))
        .collect();
    let entries = n_y * n_u;
    let mut reduced = Mat::<f64>::zeros(entries * m, m);
    let mut rhs = Mat::<f64>::zeros(entries * m, 1);
    for e in 0..entries {
        let (i, j) = (e / n_u, e % n_u);
        let augmented = Mat::from_fn(n_rows, n_cols, |r, c| {
            let h = fit.values[r / 2][(i, j)];
            let z = if c < own {
                rows[r / 2][c]
            } else if c < own + m {
                -h * rows[r / 2][c - own]
            } else {
                h
            };
            if r % 2 == 0 {
                z.re
            } else {
                z.im
            }
        });
        let r = HouseholderQr::new(augmented.as_ref()).r();
        for k in 0..m {
            for l in 0..m {
                reduced[(e * m + k, l)] = r[(own + k, own + l)];
            }
            rhs[(e * m + k, 0)] = r[(own + k, n_cols - 1)];
        }
    }
    let c = least_squares(reduced.as_ref(), rhs.as_ref());
    c.is_all_finite().then_some(c)
}

/// Zeros of σ(s) = 1 + cᵀ(sI − Λ)⁻¹b: the eigenvalues of Λ − b cᵀ, with Λ the real block form
/// of the poles ([[a, β], [−β, a]] per pair a + iβ, b = [2, 0] there, so that the pair's two
/// coefficients are its residue's real and imaginary parts, as in `basis_row`).
fn sigma_zeros(poles: &[c64], c: &Mat<f64>) -> Option<Vec<c64>> {
    let m = pole_multiplicity(poles);
    let mut lambda = Mat::<f64>::zeros(m, m);
    let mut b = vec![0.0; m];
    let mut k = 0;
    for p in poles {
        if p.im == 0.0 {
            lambda[(k, k)] = p.re;
            b[k] = 1.0;
            k += 1;
        } else {
            lambda[(k, k)] = p.re;
            lambda[(k + 1, k + 1)] = p.re;
            lambda[(k, k + 1)] = p.im;
            lambda[(k + 1, k)] = -p.im;
            b[k] = 2.0;
            k += 2;
        }
    }
    let companion = Mat::from_fn(m, m, |i, j| lambda[(i, j)] - b[i] * c[(j, 0)]);
    let eigen = companion.eigen().ok()?;
    let zeros: Vec<c64> = eigen
        .S()
        .column_vector()
        .iter()
        .map(|&z| snap_to_real(z))
        .filter(|z| z.im >= 0.0)
        .collect();
    let finite = zeros.iter().all(|z| z.re.is_finite() && z.im.is_finite());
    (finite && pole_multiplicity(&zeros) == m).then_some(zeros)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// H(s) = R₁/(s + 0.5) + R/(s − p) + R̄/(s − p̄) + D0 + D1 s, 2 × 2: from a start with the
    /// pair reflected and displaced and the real pole misplaced, the relocation finds the
    /// generating poles (mathematics: the data are exactly in the model class).
    #[test]
    fn relocation_recovers_the_generating_poles_from_a_reflected_start() {
        let p = c64::new(-0.2, 3.0);
        let r1 = [[1.0, -2.0], [0.5, 0.3]];
        let r = [
            [c64::new(0.3, 1.0), c64::new(-1.0, 0.2)],
            [c64::new(0.0, 0.7), c64::new(2.0, -1.0)],
        ];
        let omegas: Vec<f64> = (0..60).map(|k| 0.05 * 1.1f64.powi(k)).collect();
        let values: Vec<Mat<c64>> = omegas
            .iter()
            .map(|&w| {
                let s = c64::new(0.0, w);
                Mat::from_fn(2, 2, |i, j| {
                    r1[i][j] / (s + 0.5)
                        + r[i][j] / (s - p)
                        + r[i][j].conj() / (s - p.conj())
                        + 0.1 * (i + j) as f64
                        + s * 0.01 * (i as f64 - j as f64)
                })
            })
            .collect();
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let start = vec![c64::new(-1.5, 0.0), c64::new(-0.6, 2.2)];
        let relocated = relocated_poles(start.clone(), &fit, 1, f64::INFINITY);
        assert!(residual_cost(&relocated, &fit, 1) < 1e-20 * residual_cost(&start, &fit, 1));
        let real = relocated.iter().find(|z| z.im == 0.0).expect("a real pole");
        let pair = relocated.iter().find(|z| z.im > 0.0).expect("a pair");
        assert!((real - c64::new(-0.5, 0.0)).norm() < 1e-9, "{real:?}");
        assert!((pair - p).norm() < 1e-9, "{pair:?}");
    }

    /// An unstable generating pole cannot be fitted by stable ones: every relocated pole stays
    /// in the left half plane and in the disc, the count is kept, and the fit is no worse than
    /// the start's.
    #[test]
    fn relocated_poles_stay_stable_and_never_fit_worse() {
        let omegas: Vec<f64> = (0..40).map(|k| 0.1 * 1.12f64.powi(k)).collect();
        let values: Vec<Mat<c64>> = omegas
            .iter()
            .map(|&w| {
                let s = c64::new(0.0, w);
                let unstable = c64::new(0.3, 2.0);
                Mat::from_fn(1, 1, |_, _| {
                    1.0 / (s - unstable) + 1.0 / (s - unstable.conj()) + 2.0 / (s + 1.0)
                })
            })
            .collect();
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let start = vec![
            c64::new(-0.3, 2.0),
            c64::new(-1.0, 0.0),
            c64::new(-2.5, 0.0),
        ];
        let relocated = relocated_poles(start.clone(), &fit, 0, 3.0);
        assert_eq!(pole_multiplicity(&relocated), pole_multiplicity(&start));
        assert!(relocated.iter().all(|z| z.re <= 0.0), "{relocated:?}");
        assert!(relocated.iter().all(|z| z.norm() <= 3.0 * (1.0 + 1e-15)));
        assert!(residual_cost(&relocated, &fit, 0) <= residual_cost(&start, &fit, 0));
    }
}
