//! Gramian factors by the factored Newton sign iteration (Benner & Quintana-Ortí, Numer. Algorithms
//! 20, 1999, §3): A_{k+1} = (A_k/c_k + c_k A_k⁻¹)/2, Z_{k+1} = [Z_k/√c_k, √c_k A_k⁻¹Z_k]/√2.

use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};

use crate::numerics::linalg::qr::HouseholderQr;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::Error;

/// Newton steps before giving up. Determinant scaling brings a stable A whose eigenvalues
/// spread over 1e-12..1 of its norm to the quadratic phase in about 20 steps (Byers 1987:
/// each scaled step roughly takes the square root of the spread); the quadratic phase then
/// needs about 6 more. Twice that leaves room for non-normal matrices.
const MAX_STEPS: usize = 60;
/// Determinant scaling stops once ‖A_k + I‖_F/√n is below this: near sign(A) = −I the
/// factors c_k are 1 to within that distance anyway, and recomputing them would only perturb
/// the quadratic convergence (Higham, "Functions of Matrices" §5.5, stops scaling there too).
const SCALING_UNTIL: f64 = 1e-2;

/// Unscaled steps in a row without progress towards −I after which the iteration is given
/// up: one is tolerated (the first unscaled step after scaling may land slightly off).
const STALLED_STEPS: usize = 2;

/// ‖A_k + I‖_F/√n below √ε: one more quadratic step (e_{k+1} ≈ e_k²/2) brings the iterate
/// to the rounding level, so the iteration ends after it.
fn last_step_below() -> f64 {
    f64::EPSILON.sqrt()
}

/// (Z, L) with A X + X Aᵀ + B Bᵀ = 0, X = Z Zᵀ, and Aᵀ Y + Y A + Cᵀ C = 0, Y = L Lᵀ, for a
/// stable dense A (every eigenvalue in the open left half plane). Each factor has as many
/// columns as its Gramian's numerical rank (at most n). One iteration serves both: the
/// inverses A_k⁻¹ give Z and their transposes L.
pub fn gramian_factors(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    monitor: &dyn Monitor,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    check_square(a, b.nrows(), c.ncols())?;
    let (z, l) = newton(vec![a.to_owned()], b, Some(c.transpose()), monitor)?;
    Ok((z, l.unwrap_or_else(|| Mat::zeros(a.nrows(), 0))))
}

/// Z with A X + X Aᵀ + B Bᵀ = 0, X = Z Zᵀ (the column compression of Benner, Quintana-Ortí &
/// Quintana-Ortí, MCMDS 6, 2000, §3, as in `gramian_factors`), for block-diagonal A = diag(blocks) (each block
/// stable): the error system diag(A, A_r) of a reduction, whose inverses are those of its
/// blocks, never of the whole.
pub fn block_diagonal_controllability_factor(
    blocks: &[MatRef<'_, f64>],
    b: MatRef<'_, f64>,
    monitor: &dyn Monitor,
) -> Result<Mat<f64>, Error> {
    let n: usize = blocks.iter().map(|m| m.nrows()).sum();
    for block in blocks {
        check_square(*block, block.nrows(), block.nrows())?;
    }
    if b.nrows() != n {
        return Err(Error::InvalidData(format!(
            "Lyapunov equation: A is {n}×{n}, B has {} rows",
            b.nrows()
        )));
    }
    let owned = blocks.iter().map(|m| m.to_owned()).collect();
    Ok(newton(owned, b, None, monitor)?.0)
}

fn check_square(a: MatRef<'_, f64>, b_rows: usize, c_cols: usize) -> Result<(), Error> {
    let n = a.nrows();
    if a.ncols() != n || b_rows != n || c_cols != n {
        return Err(Error::InvalidData(format!(
            "Lyapunov equation: A is {}×{}, B has {b_rows} rows and C {c_cols} columns",
            a.nrows(),
            a.ncols()
        )));
    }
    Ok(())
}

/// The iteration on A = diag(blocks): Z from B, and L from W (= Cᵀ) when asked.
fn newton(
    mut blocks: Vec<Mat<f64>>,
    b: MatRef<'_, f64>,
    w: Option<MatRef<'_, f64>>,
    monitor: &dyn Monitor,
) -> Result<(Mat<f64>, Option<Mat<f64>>), Error> {
    let n: usize = blocks.iter().map(|m| m.nrows()).sum();
    let mut z = compress(b);
    let mut l = w.map(compress);
    if n == 0 {
        return Ok((z, l));
    }
    let mut distance = distance_to_minus_identity(&blocks);
    let mut stalled = 0;
    for _ in 0..MAX_STEPS {
        check_cancelled(monitor)?;
        let (inverses, log_det) = inverses(&blocks)?;
        let c = if distance > SCALING_UNTIL {
            determinant_scaling(log_det, n)
        } else {
            1.0
        };
        z = factor_step(&z, &inverses, c, false);
        l = l.map(|l| factor_step(&l, &inverses, c, true));
        for (a, inverse) in blocks.iter_mut().zip(&inverses) {
            *a = Mat::from_fn(a.nrows(), a.ncols(), |i, j| {
                0.5 * (a[(i, j)] / c + c * inverse[(i, j)])
            });
        }
        let previous = distance;
        distance = distance_to_minus_identity(&blocks);
        if !distance.is_finite() {
            return Err(Error::NonFinite(
                "the sign-function iterate of a Lyapunov solve",
            ));
        }
        if previous <= last_step_below() {
            // Z_∞ Z_∞ᵀ = 2X
            let half = faer::Scale(std::f64::consts::FRAC_1_SQRT_2);
            return Ok((&z * half, l.map(|l| &l * half)));
        }
        // far from −I the distance may rise for a while (eigenvalues near the imaginary axis
        // first move along it); near −I, unscaled, Newton's iteration converges quadratically
        // and only stalls when rounding dominates (an eigenvalue too close to the axis for
        // the sign function in double precision)
        stalled = if c == 1.0 && distance >= previous {
            stalled + 1
        } else {
            0
        };
        if stalled >= STALLED_STEPS {
            break;
        }
    }
    Err(Error::NoConvergence(
        "sign-function iteration of a Lyapunov solve (an eigenvalue near the imaginary axis?)",
    ))
}

/// ‖A + I‖_F/√n over all blocks: how far the iterate is from sign(A) = −I, per diagonal entry.
fn distance_to_minus_identity(blocks: &[Mat<f64>]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for a in blocks {
        n += a.nrows();
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                let x = a[(i, j)] + f64::from(i == j);
                sum += x * x;
            }
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

/// The blocks' inverses by LU with partial pivoting, and Σ log|det| from the LU diagonals
/// (the product of n pivots would over- or underflow).
fn inverses(blocks: &[Mat<f64>]) -> Result<(Vec<Mat<f64>>, f64), Error> {
    let mut log_det = 0.0;
    let mut out = Vec::with_capacity(blocks.len());
    for a in blocks {
        let lu = a.partial_piv_lu();
        let u = lu.U();
        log_det += (0..u.nrows()).map(|k| u[(k, k)].abs().ln()).sum::<f64>();
        let inverse = lu.inverse();
        if !inverse.is_all_finite() {
            return Err(Error::NonFinite(
                "the inverse in a Lyapunov solve's Newton step (A singular?)",
            ));
        }
        out.push(inverse);
    }
    Ok((out, log_det))
}

/// c = |det A_k|^{1/n}: A_k/c has |det| = 1, which balances the eigenvalues' moduli about 1
/// (Byers 1987), where the unscaled iteration would need log₂ of their spread steps.
fn determinant_scaling(log_det: f64, n: usize) -> f64 {
    let c = (log_det / n as f64).exp();
    if c.is_finite() && c > 0.0 {
        c
    } else {
        1.0
    }
}

/// [F/√c, √c A⁻¹ F]/√2 (A⁻ᵀ with `transposed`), compressed to its numerical rank; A⁻¹ is
/// block diagonal, applied block row by block row.
fn factor_step(f: &Mat<f64>, inverses: &[Mat<f64>], c: f64, transposed: bool) -> Mat<f64> {
    let (n, r) = (f.nrows(), f.ncols());
    if r == 0 {
        return Mat::zeros(n, 0);
    }
    let mut mapped = Mat::<f64>::zeros(n, r);
    let mut start = 0;
    for inverse in inverses {
        let size = inverse.nrows();
        let rows = f.subrows(start, size);
        let product = if transposed {
            inverse.transpose() * rows
        } else {
            inverse * rows
        };
        mapped.as_mut().subrows_mut(start, size).copy_from(&product);
        start += size;
    }
    let (left, right) = (1.0 / (2.0 * c).sqrt(), (c / 2.0).sqrt());
    let stacked = Mat::from_fn(n, 2 * r, |i, j| {
        if j < r {
            left * f[(i, j)]
        } else {
            right * mapped[(i, j - r)]
        }
    });
    compress(stacked.as_ref())
}

/// F' with F'F'ᵀ = F Fᵀ up to ε·‖F‖², with as few columns as that allows (Benner,
/// Quintana-Ortí & Quintana-Ortí 2000 §3.2, column compression): thin QR F = Q R, SVD
/// R = U Σ Vᵀ, F' = Q U Σ over the singular values above ε·σ₁. Dropping the rest changes F Fᵀ
/// by at most (ε σ₁)² per value, far below the ε‖F‖² each Newton step commits anyway. A
/// factor with more columns than rows is only triangularized (F Fᵀ = RᵀR, F' = Rᵀ, n columns).
fn compress(f: MatRef<'_, f64>) -> Mat<f64> {
    let (n, cols) = (f.nrows(), f.ncols());
    if cols == 0 || n == 0 {
        return Mat::zeros(n, 0);
    }
    if cols > n {
        return HouseholderQr::new(f.transpose()).r().transpose().to_owned();
    }
    let qr = HouseholderQr::new(f);
    let r = qr.r();
    let Ok(svd) = r.thin_svd() else {
        // no truncation then: F' = Q R is exact
        return qr.thin_q() * r;
    };
    let sigmas = svd.S().column_vector();
    let first = sigmas.iter().fold(0.0f64, |m, s| m.max(*s));
    let kept = sigmas
        .iter()
        .take_while(|&&s| s > f64::EPSILON * first)
        .count();
    let u = svd.U();
    let us = Mat::from_fn(cols, kept, |i, j| u[(i, j)] * sigmas[j]);
    qr.thin_q() * us
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::linalg::sylvester::tests::kronecker_sylvester;
    use crate::numerics::NoMonitor;

    /// A stable A = S (−D + N) S⁻¹: eigenvalues −d ± i·ω with the given distance to the axis,
    /// made non-normal by a random similarity S = I + G/2.
    fn stable(rng: &mut Rng, n: usize, nearest: f64) -> Mat<f64> {
        let mut core = Mat::<f64>::zeros(n, n);
        for k in 0..n {
            let re = nearest * 30f64.powf(k as f64 / n.max(2) as f64);
            core[(k, k)] = -re;
            if k % 2 == 1 {
                core[(k - 1, k)] = 1.5;
                core[(k, k - 1)] = -1.5;
            }
        }
        let s = Mat::from_fn(n, n, |i, j| {
            f64::from(i == j) + 0.5 * rng.normal() / (n as f64).sqrt()
        });
        let inverse = s.partial_piv_lu().inverse();
        &s * &core * &inverse
    }

    fn relative_gap(f: &Mat<f64>, x: &Mat<f64>) -> f64 {
        (f * f.transpose() - x).norm_max() / x.norm_max()
    }

    /// Both factors against the dense n² × n² Kronecker solve, poles down to 0.02 from the
    /// axis, with one input, several, and more inputs than states.
    #[test]
    fn factors_match_the_kronecker_solve() {
        let mut rng = Rng::new(21);
        for (n, m, nearest) in [
            (1, 1, 1.0),
            (2, 1, 0.3),
            (6, 2, 0.02),
            (13, 3, 0.1),
            (8, 11, 0.5),
            (30, 2, 0.05),
        ] {
            let a = stable(&mut rng, n, nearest);
            let b = Mat::from_fn(n, m, |_, _| rng.normal());
            let c = Mat::from_fn(m, n, |_, _| rng.normal());
            let (z, l) = gramian_factors(a.as_ref(), b.as_ref(), c.as_ref(), &NoMonitor).unwrap();
            let x = kronecker_sylvester(&a, &a.transpose().to_owned(), &(&b * b.transpose()));
            let y = kronecker_sylvester(&a.transpose().to_owned(), &a, &(c.transpose() * &c));
            let (ex, ey) = (relative_gap(&z, &x), relative_gap(&l, &y));
            assert!(ex < 1e-11 && ey < 1e-11, "n {n}, m {m}: {ex:e} {ey:e}");
            assert!(z.ncols() <= n && l.ncols() <= n);
        }
    }

    /// The block-diagonal form equals the dense solve of diag(A₁, A₂), coupling included.
    #[test]
    fn block_diagonal_factor_matches_the_kronecker_solve() {
        let mut rng = Rng::new(5);
        let (a1, a2) = (stable(&mut rng, 9, 0.1), stable(&mut rng, 4, 0.3));
        let mut a = Mat::<f64>::zeros(13, 13);
        a.as_mut().submatrix_mut(0, 0, 9, 9).copy_from(&a1);
        a.as_mut().submatrix_mut(9, 9, 4, 4).copy_from(&a2);
        let b = Mat::from_fn(13, 2, |_, _| rng.normal());
        let z = block_diagonal_controllability_factor(
            &[a1.as_ref(), a2.as_ref()],
            b.as_ref(),
            &NoMonitor,
        )
        .unwrap();
        let x = kronecker_sylvester(&a, &a.transpose().to_owned(), &(&b * b.transpose()));
        assert!(relative_gap(&z, &x) < 1e-11);
    }

    /// A zero input gives a factor without columns; an eigenvalue on the axis is refused,
    /// not answered with a wrong factor.
    #[test]
    fn zero_input_and_unstable_matrix() {
        let mut rng = Rng::new(9);
        let a = stable(&mut rng, 5, 0.5);
        let zero = Mat::<f64>::zeros(5, 2);
        let (z, l) =
            gramian_factors(a.as_ref(), zero.as_ref(), zero.transpose(), &NoMonitor).unwrap();
        assert_eq!((z.ncols(), l.ncols()), (0, 0));
        let rotation = Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-1.0, 0.0]][i][j]);
        let b = Mat::<f64>::identity(2, 2);
        assert!(gramian_factors(rotation.as_ref(), b.as_ref(), b.as_ref(), &NoMonitor).is_err());
    }

    /// Entries near 1e±150 (the Gramian squares them): the factors scale exactly with A and B.
    #[test]
    fn huge_and_tiny_scales() {
        let mut rng = Rng::new(2);
        let a = stable(&mut rng, 10, 0.2);
        let b = Mat::from_fn(10, 2, |_, _| rng.normal());
        let (z, _) = gramian_factors(a.as_ref(), b.as_ref(), b.transpose(), &NoMonitor).unwrap();
        for scale in [1e150, 1e-150] {
            let (a_s, b_s) = (&a * faer::Scale(scale), &b * faer::Scale(scale));
            let (zs, _) =
                gramian_factors(a_s.as_ref(), b_s.as_ref(), b.transpose(), &NoMonitor).unwrap();
            // X(sA, sB) = s X(A, B)
            let expected = &z * z.transpose() * faer::Scale(scale);
            let gap = (&zs * zs.transpose() - &expected).norm_max() / expected.norm_max();
            assert!(gap < 1e-12, "scale {scale:e}: {gap:e}");
        }
    }
}
