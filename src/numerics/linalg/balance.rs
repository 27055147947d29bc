//! Balancing of a square matrix by a permutation and a diagonal similarity D⁻¹PAPᵀD with
//! powers of two (LAPACK dgebal's permutation; Osborne's scaling, J. ACM 7, 1960, iterated to
//! its fixed point and then rounded to powers of two, as Parlett & Reinsch, Numer. Math. 13, 1969).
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
/// Osborne's iteration has converged when no step moves a scale by more than 1% of the
/// factor 2 of the final rounding (|ln f| ≤ 0.01·ln 2).
const CONVERGED: f64 = 0.01 * std::f64::consts::LN_2;
/// The iteration converges linearly (each step decreases ‖D⁻¹BD‖_F); the bound on the sweeps
/// guards against a loop without end only — a scaling stopped there is still an exact
/// similarity, merely less balanced.
const MAX_SWEEPS: usize = 2100;

/// D⁻¹PAPᵀD, the permutation and the diagonal of D: balanced[(i, j)] =
/// A[(perm[i], perm[j])]·scale[j]/scale[i]. Rows and columns outside low..high hold isolated
/// eigenvalues: the matrix is [[T₁, ·, ·], [0, B, ·], [0, 0, T₂]] with T₁ (the first `low`)
/// and T₂ (from `high` on) upper triangular, exactly, and only B is scaled.
#[derive(Debug, Clone)]
pub struct Balanced {
    pub a: Mat<f64>,
    pub scale: Vec<f64>,
    pub perm: Vec<usize>,
    pub low: usize,
    pub high: usize,
}

/// Balances A: first dgebal's permutation, which moves a row whose off-diagonal part (within
/// the rows and columns not yet isolated) is zero to the bottom and such a column to the top
/// — its diagonal entry is an eigenvalue, exact, and stays decoupled from the rest in any
/// Schur form computed on B alone — then the scaling of B by powers of two. A row or column
/// of B whose off-diagonal part is zero is left unscaled.
pub fn balance(a: MatRef<'_, f64>) -> Balanced {
    let (permuted, perm, low, high) = isolate(a);
    let n = permuted.nrows();
    let exact = osborne_scales(permuted.as_ref(), low, high);
    let (small, large) = safe_range();
    let scale: Vec<f64> = exact
        .iter()
        .map(|&d| {
            let power = RADIX.powi(d.log2().round() as i32);
            if power > small && power < large {
                power
            } else {
                1.0
            }
        })
        .collect();
    let m = Mat::from_fn(n, n, |i, j| permuted[(i, j)] / scale[i] * scale[j]);
    Balanced {
        a: m,
        scale,
        perm,
        low,
        high,
    }
}

/// The fixed point of Osborne's iteration on B = A[low..high, low..high] (Osborne, J. ACM 7,
/// 1960): d with ‖row i‖ = ‖column i‖ of D⁻¹BD for every i (2-norms; the diagonal entry is in
/// both, so this equalizes the off-diagonal parts). For an irreducible B it is unique up to
/// a common factor — D⁻¹BD minimizes ‖·‖_F over diagonal similarities — so that of T⁻¹BT is
/// T⁻¹D: rounding each dᵢ to a power of two only afterwards (balance) gives a model and any
/// diagonal similarity of it the same balanced matrix to a factor 2 per entry. dgebal instead
/// rounds each step and stops at its 5% threshold, which leaves the result dependent on the
/// starting scaling by a factor up to 2 per state, compounding along chains of states (κ of
/// a finite-element beam's lowest mode varied 30-fold over random diagonal similarities).
/// Converged when no scale moves by more than CONVERGED in a sweep, far below the factor √2
/// of the rounding that follows; scales stay within the safe range.
fn osborne_scales(m: MatRef<'_, f64>, low: usize, high: usize) -> Vec<f64> {
    let n = m.nrows();
    let mut w = m.to_owned();
    let mut d = vec![1.0f64; n];
    let (small, large) = safe_range();
    for _ in 0..MAX_SWEEPS {
        let mut largest_step = 0.0f64;
        for i in low..high {
            let (c, r) = row_and_column_norms(w.as_ref(), i, low, high);
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let f = (r / c).sqrt();
            let scaled = d[i] * f;
            if !(f.is_finite() && scaled > small && scaled < large) {
                continue;
            }
            largest_step = largest_step.max(f.ln().abs());
            d[i] = scaled;
            for j in 0..n {
                w[(i, j)] /= f;
                w[(j, i)] *= f;
            }
        }
        if largest_step <= CONVERGED {
            break;
        }
    }
    d
}

/// dgebal's permutation (job 'P'): (PAPᵀ, perm, low, high).
fn isolate(a: MatRef<'_, f64>) -> (Mat<f64>, Vec<usize>, usize, usize) {
    let n = a.nrows();
    let mut m = a.to_owned();
    let mut perm: Vec<usize> = (0..n).collect();
    let (mut low, mut high) = (0, n);
    let swap = |m: &mut Mat<f64>, perm: &mut Vec<usize>, i: usize, j: usize| {
        if i == j {
            return;
        }
        perm.swap(i, j);
        for k in 0..n {
            let t = m[(i, k)];
            m[(i, k)] = m[(j, k)];
            m[(j, k)] = t;
        }
        for k in 0..n {
            let t = m[(k, i)];
            m[(k, i)] = m[(k, j)];
            m[(k, j)] = t;
        }
    };
    // rows with a zero off-diagonal part within low..high go to the bottom
    while let Some(j) = (low..high)
        .rev()
        .find(|&j| (low..high).all(|i| i == j || m[(j, i)] == 0.0))
    {
        swap(&mut m, &mut perm, j, high - 1);
        high -= 1;
    }
    // columns likewise to the top
    while let Some(j) = (low..high).find(|&j| (low..high).all(|i| i == j || m[(i, j)] == 0.0)) {
        swap(&mut m, &mut perm, j, low);
        low += 1;
    }
    (m, perm, low, high)
}

/// The range [small, large] within which scaled norms and scales must stay (dgebal's
/// sfmin2/sfmax2, from the safe minimum over the machine precision).
fn safe_range() -> (f64, f64) {
    let small = f64::MIN_POSITIVE / f64::EPSILON * RADIX;
    (small, 1.0 / small)
}

/// The 2-norms of column i and row i within low..high (diagonal included), or zeros when the
/// off-diagonal part of either is empty: then no scaling of i changes B.
fn row_and_column_norms(m: MatRef<'_, f64>, i: usize, low: usize, high: usize) -> (f64, f64) {
    let (mut c, mut r) = (0.0f64, 0.0f64);
    let (mut c_off, mut r_off) = (false, false);
    for j in low..high {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    fn rebuild(a: &Mat<f64>, balanced: &Balanced) -> Mat<f64> {
        let (p, d) = (&balanced.perm, &balanced.scale);
        Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(p[i], p[j])] / d[i] * d[j])
    }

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
        let rebuilt = rebuild(&a, &balanced);
        assert_eq!((&rebuilt - &balanced.a).norm_max(), 0.0);
        assert_eq!((balanced.low, balanced.high), (0, n));
        for i in 0..n {
            let (c, r) = row_and_column_norms(balanced.a.as_ref(), i, 0, n);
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

    /// Isolated eigenvalues: a row or column with an empty off-diagonal part is permuted out of
    /// B (to the bottom or the top), exactly, and not scaled; B, the coupled rest, is balanced.
    /// A = [[2, 1e8, 0, 0], [0, 0, 1, 0], [0, 1e-6, 0, 0], [0, 0, 3, 5]]: no row is isolated
    /// (each has an off-diagonal entry); columns 0 and 3 are (only their diagonal) and go to
    /// the top, leaving B on states 2 and 1.
    #[test]
    fn isolated_rows_and_columns_are_permuted_out() {
        let mut a = Mat::<f64>::zeros(4, 4);
        a[(0, 0)] = 2.0;
        a[(0, 1)] = 1e8;
        a[(1, 2)] = 1.0;
        a[(2, 1)] = 1e-6;
        a[(3, 2)] = 3.0;
        a[(3, 3)] = 5.0;
        let balanced = balance(a.as_ref());
        assert_eq!((&rebuild(&a, &balanced) - &balanced.a).norm_max(), 0.0);
        let (low, high) = (balanced.low, balanced.high);
        assert_eq!(high - low, 2, "{:?}", balanced.perm);
        for i in 0..4 {
            for j in 0..i {
                // below the diagonal only B's entries may be non-zero
                if !(i >= low && i < high && j >= low && j < high) {
                    assert_eq!(balanced.a[(i, j)], 0.0, "({i}, {j}) of {:?}", balanced.a);
                }
            }
            if i < low || i >= high {
                assert_eq!(balanced.scale[i], 1.0);
            }
        }
        // B = [[0, 1], [1e-6, 0]] scaled to [[0, 1e-3], [1e-3, 0]] up to powers of two
        let b = balanced.a.as_ref().submatrix(low, low, 2, 2);
        assert!(
            b[(0, 1)] / b[(1, 0)] < 4.0 && b[(1, 0)] / b[(0, 1)] < 4.0,
            "{b:?}"
        );
    }
}
