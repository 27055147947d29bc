//! Linear least squares with column equilibration, and square complex solves.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::linalg::solvers::{Solve, SolveLstsq};
use faer::{c64, Mat, MatMut, MatRef, Par};

/// Least-squares solution of A x = b, with the columns of A equilibrated first so that
/// basis functions of very different size (1/(s−p) next to s²) are treated alike.
pub fn least_squares(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let scales: Vec<f64> = (0..a.ncols())
        .map(|j| {
            let norm = a.col(j).norm_l2();
            if norm > 0.0 {
                1.0 / norm
            } else {
                1.0
            }
        })
        .collect();
    let scaled = Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] * scales[j]);
    let x = scaled.col_piv_qr().solve_lstsq(b);
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] * scales[i])
}

/// Solve the square complex system M x = rhs by LU with partial pivoting; a non-finite result
/// means M is singular to working precision.
pub fn solve_complex(m: MatRef<'_, c64>, rhs: MatRef<'_, c64>) -> Option<Mat<c64>> {
    let x = m.partial_piv_lu().solve(rhs);
    let finite = (0..x.ncols()).all(|j| {
        x.col(j)
            .iter()
            .all(|z| z.re.is_finite() && z.im.is_finite())
    });
    finite.then_some(x)
}

pub fn to_complex(m: MatRef<'_, f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

/// The largest 1-norm condition number of a matrix whose inverse is used in place of a
/// solve: 1/√ε, so that E⁻¹A keeps at least half the digits of A.
pub fn max_condition() -> f64 {
    1.0 / f64::EPSILON.sqrt()
}

/// E⁻¹ when E is square and its 1-norm condition number is at most `max_condition()`; else
/// that condition number (infinite for a singular E).
pub fn well_conditioned_inverse(e: &Mat<f64>) -> Result<Mat<f64>, f64> {
    let n = e.nrows();
    let inverse = e.full_piv_lu().solve(Mat::<f64>::identity(n, n));
    let finite = (0..n).all(|j| inverse.col(j).iter().all(|x| x.is_finite()));
    let condition = if finite {
        one_norm(e.as_ref()) * one_norm(inverse.as_ref())
    } else {
        f64::INFINITY
    };
    if condition.is_finite() && condition <= max_condition() {
        Ok(inverse)
    } else {
        Err(condition)
    }
}

fn one_norm(m: MatRef<'_, f64>) -> f64 {
    (0..m.ncols())
        .map(|j| m.col(j).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Solves A x = b in place for a symmetric positive definite A given by its lower triangle:
/// `a` becomes its Cholesky factor and `rhs` the solution, on the calling thread. The same
/// factorization and solves as faer's `Llt` (identical results), without its copy of A: the
/// damped Gauss–Newton steps of the fits solve hundreds of thousands of these, and allocating
/// (and faulting in) a fresh n × n factor each time cost more than the factorization.
/// None when A is not positive definite to working precision.
pub fn spd_solve_in_place(mut a: MatMut<'_, f64>, mut rhs: MatMut<'_, f64>) -> Option<()> {
    let n = a.nrows();
    let scratch = llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default());
    let mut buffer = MemBuffer::new(scratch);
    let stack = MemStack::new(&mut buffer);
    llt::factor::cholesky_in_place(
        a.as_mut(),
        Default::default(),
        Par::Seq,
        stack,
        Default::default(),
    )
    .ok()?;
    llt::solve::solve_in_place(a.as_ref(), rhs.as_mut(), Par::Seq, stack);
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use faer::linalg::solvers::Solve;

    /// The in-place solve of a symmetric positive definite system: its residual is at rounding
    /// level, its numbers are faer's `Llt` solve's to the last bit (the same factorization), and
    /// an indefinite matrix is refused.
    #[test]
    fn spd_solve_in_place_matches_llt_and_refuses_indefinite_matrices() {
        let mut rng = Rng::new(11);
        for n in [1usize, 2, 7, 64, 139] {
            let m = Mat::<f64>::from_fn(n, n, |_, _| rng.normal());
            let a = &m * m.transpose() + Mat::<f64>::identity(n, n) * faer::Scale(0.1);
            let b = Mat::<f64>::from_fn(n, 2, |_, _| rng.normal());
            let mut factor = a.clone();
            let mut x = b.clone();
            spd_solve_in_place(factor.as_mut(), x.as_mut()).expect("positive definite");
            let residual = (&a * &x - &b).norm_l2() / (a.norm_l2() * x.norm_l2());
            assert!(residual < 1e-13, "n = {n}: {residual}");
            let reference = a.llt(faer::Side::Lower).expect("llt").solve(&b);
            assert_eq!(x, reference, "n = {n}");
        }
        let mut indefinite = Mat::<f64>::identity(3, 3);
        indefinite[(1, 1)] = -1.0;
        let mut rhs = Mat::<f64>::ones(3, 1);
        assert!(spd_solve_in_place(indefinite.as_mut(), rhs.as_mut()).is_none());
    }
}
