//! Balancing of a square matrix by a diagonal similarity D⁻¹AD with powers of two (Parlett &
//! Reinsch, Numer. Math. 13, 1969; LAPACK ≥ 3.5 dgebal's scaling loop, without permutations).
//!
//! Why: the eigenvalues are those of A, but a backward-stable eigensolver perturbs them by
//! κ(λ)·ε·‖A‖, and ‖A‖ of a model in physical coordinates can exceed its spectral radius by
//! orders of magnitude (a finite-element model [[0, I], [−M⁻¹K, −M⁻¹C]]: ‖A‖ ≈ ω_max², the
//! largest |λ| ≈ ω_max). Equalizing each row's and column's off-diagonal norms brings ‖D⁻¹AD‖
//! near the spectral radius for such matrices. Powers of two make the scaling exact, so the
//! eigenvalues and the transfer function C(sI − A)⁻¹B = (CD)(sI − D⁻¹AD)⁻¹(D⁻¹B) are unchanged.

use faer::{Mat, MatRef};

/// dgebal's radix: scalings are powers of two.
const RADIX: f64 = 2.0;
/// dgebal's threshold: a scaling is applied only when it reduces the row-plus-column norm by
/// at least 5%, which makes the iteration terminate (each accepted step decreases ‖A‖_F).
const SUFFICIENT_DECREASE: f64 = 0.95;
/// Each sweep changes a scale by at most the ratio of two norms of finite numbers, so the
/// iteration ends after about log₂(f64::MAX / f64::MIN_POSITIVE) ≈ 2100 sweeps at the very
/// worst; in practice after a few. The bound guards against a loop without end only.
/// (The norms include the diagonal, as dgebal does since LAPACK 3.5: James, Langou & Lowery,
/// arXiv:1401.5766, 2014 — without it, a dominant diagonal invites scalings that inflate the
/// eigenvectors' condition numbers without making the matrix smaller.)
const MAX_SWEEPS: usize = 2100;

/// D⁻¹AD and the diagonal of D.
#[derive(Debug, Clone)]
pub struct Balanced {
    pub a: Mat<f64>,
    pub scale: Vec<f64>,
}

/// Balances A: the returned matrix is D⁻¹AD with D = diag(scale), every scale a power of two.
/// A row or column whose off-diagonal part is zero (an isolated eigenvalue) is left unscaled.
pub fn balance(a: MatRef<'_, f64>) -> Balanced {
    let n = a.nrows();
    let mut m = a.to_owned();
    let mut scale = vec![1.0; n];
    let (small, large) = safe_range();
    for _ in 0..MAX_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            let (c, r) = row_and_column_norms(m.as_ref(), i);
            let Some(f) = scaling_factor(c, r, scale[i], small, large) else {
                continue;
            };
            scale[i] *= f;
            for j in 0..n {
                m[(i, j)] /= f;
                m[(j, i)] *= f;
            }
            changed = true;
        }
        if !changed {
            break;
        }
    }
    Balanced { a: m, scale }
}

/// The range [small, large] within which scaled norms and scales must stay (dgebal's
/// sfmin2/sfmax2, from the safe minimum over the machine precision).
fn safe_range() -> (f64, f64) {
    let small = f64::MIN_POSITIVE / f64::EPSILON * RADIX;
    (small, 1.0 / small)
}

/// The 2-norms of column i and row i (diagonal included), or zeros when the off-diagonal
/// part of either is empty: then no scaling of i changes the matrix.
fn row_and_column_norms(m: MatRef<'_, f64>, i: usize) -> (f64, f64) {
    let n = m.nrows();
    let (mut c, mut r) = (0.0f64, 0.0f64);
    let (mut c_off, mut r_off) = (false, false);
    for j in 0..n {
        c = c.hypot(m[(j, i)]);
        r = r.hypot(m[(i, j)]);
        if j != i {
            c_off |= m[(j, i)] != 0.0;
            r_off |= m[(i, j)] != 0.0;
        }
    }
    if c_off && r_off {
        (c, r)
    } else {
        (0.0, 0.0)
    }
}

/// The power of two f that brings column norm c·f and row norm r/f closest together, or None
/// when the row or column is empty, the decrease is insufficient, or the scale would leave
/// the safe range.
fn scaling_factor(c: f64, r: f64, current: f64, small: f64, large: f64) -> Option<f64> {
    if c == 0.0 || r == 0.0 {
        return None;
    }
    let total = c + r;
    let (mut c, mut r, mut f) = (c, r, 1.0);
    while c < r / RADIX && c.max(f) < large && r > small {
        f *= RADIX;
        c *= RADIX;
        r /= RADIX;
    }
    while c / RADIX >= r && r < large && c.min(f) > small {
        f /= RADIX;
        c /= RADIX;
        r *= RADIX;
    }
    if c + r >= SUFFICIENT_DECREASE * total {
        return None;
    }
    let scaled = current * f;
    if !(scaled > small && scaled < large) {
        return None;
    }
    Some(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    /// D⁻¹AD recomputed from the scales equals the returned matrix exactly (powers of two),
    /// and the rows and columns end within a factor RADIX² of each other (the stopping rule
    /// leaves at most one factor of RADIX per side, up to the 5% threshold).
    #[test]
    fn balanced_matrix_is_an_exact_similarity_with_equal_rows_and_columns() {
        let mut rng = Rng::new(5);
        let n = 30;
        let spread: Vec<f64> = (0..n).map(|_| 10f64.powf(6.0 * rng.normal())).collect();
        let a = Mat::from_fn(n, n, |i, j| rng.normal() * spread[i] / spread[j]);
        let balanced = balance(a.as_ref());
        for (i, s) in balanced.scale.iter().enumerate() {
            assert_eq!(s.log2().fract(), 0.0, "scale {i} is a power of two");
        }
        let rebuilt = Mat::from_fn(n, n, |i, j| {
            a[(i, j)] / balanced.scale[i] * balanced.scale[j]
        });
        assert_eq!((&rebuilt - &balanced.a).norm_max(), 0.0);
        for i in 0..n {
            let (c, r) = row_and_column_norms(balanced.a.as_ref(), i);
            if c == 0.0 {
                continue;
            }
            assert!(c / r < 2.0 * RADIX * RADIX && r / c < 2.0 * RADIX * RADIX);
        }
        assert!(balanced.a.norm_l2() < 1e-3 * a.norm_l2());
    }

    /// The companion-like block [[0, I], [−k, 0]] with k = ω² ≫ 1: the eigenvalues ±iω, norm
    /// ω² before balancing, about ω after.
    #[test]
    fn second_order_block_is_balanced_to_its_spectral_radius() {
        let omega = 1e6;
        let mut a = Mat::<f64>::zeros(2, 2);
        a[(0, 1)] = 1.0;
        a[(1, 0)] = -omega * omega;
        let balanced = balance(a.as_ref());
        let norm = balanced.a.norm_max();
        assert!(norm < 2.0 * omega && norm > 0.5 * omega, "{norm:e}");
    }

    /// Isolated eigenvalues (an empty off-diagonal row or column) are left alone; the coupled
    /// row between them is scaled.
    #[test]
    fn empty_rows_and_columns_are_not_scaled() {
        let mut a = Mat::<f64>::zeros(3, 3);
        a[(0, 1)] = 1e8;
        a[(1, 2)] = 1.0;
        a[(2, 2)] = 5.0;
        let balanced = balance(a.as_ref());
        let rebuilt = Mat::from_fn(3, 3, |i, j| {
            a[(i, j)] / balanced.scale[i] * balanced.scale[j]
        });
        assert_eq!((&rebuilt - &balanced.a).norm_max(), 0.0);
        assert_eq!((balanced.scale[0], balanced.scale[2]), (1.0, 1.0));
        assert!(balanced.a.norm_max() < 1e5, "{:?}", balanced.scale);
    }
}
