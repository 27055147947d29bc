//! Eigenvalues of real matrices and of real pencils (A, E). The finite eigenvalues of a pencil
//! come from a shift-and-invert standard problem, M = (A − σE)⁻¹E with λ = σ + 1/μ (Saad,
//! "Numerical Methods for Large Eigenvalue Problems", §4.1), solved by faer's real Schur (QR)
//! iteration: faer 0.24's QZ panics on 1 × 1 pencils, returns NaN without eigenvectors and
//! takes seconds on 90 × 90 Loewner pencils, so it is not used.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

use crate::numerics::Error;

/// Candidate shifts, as multiples of ‖A‖/‖E‖. Zero comes first: with σ = 0 every eigenvalue
/// keeps its relative accuracy however small it is (aerodynamic poles spread over ten
/// decades), as long as A is invertible. The others are irrational-looking, on both sides of
/// the origin and over two decades, so that one of them is far from any spectrum.
const SHIFT_FACTORS: [f64; 7] = [
    0.0, 0.618_034, -0.732_051, 2.236_068, -3.162_278, 0.073_205, -0.141_421,
];
/// A shift is used when A − σE is inverted with a condition number below this: then
/// (A − σE)⁻¹E carries the pencil's eigenvalues to about 1e-4 relative at worst.
const SHIFT_CONDITION_LIMIT: f64 = 1e12;

/// The eigenvalues of a square real matrix; complex ones come in exact conjugate pairs.
pub fn eigenvalues(a: MatRef<'_, f64>) -> Result<Vec<c64>, Error> {
    if a.nrows() == 0 {
        return Ok(Vec::new());
    }
    if !is_finite(a) {
        return Err(Error::InvalidData(
            "a matrix with non-finite entries has no eigenvalues".into(),
        ));
    }
    if is_upper_triangular(a) {
        // exact, and O(n²) instead of the QR iteration's O(n³) on a large diagonal model
        return Ok((0..a.nrows()).map(|k| c64::new(a[(k, k)], 0.0)).collect());
    }
    let values = a
        .eigenvalues()
        .map_err(|_| Error::NoConvergence("eigenvalue (QR) iteration"))?;
    if values
        .iter()
        .any(|z| !(z.re.is_finite() && z.im.is_finite()))
    {
        return Err(Error::NoConvergence("eigenvalue (QR) iteration"));
    }
    Ok(pair_conjugates(values))
}

/// The finite eigenvalues λ of the pencil (A, E), det(A − λE) = 0, with multiplicity; an
/// eigenvalue whose inverse distance to the shift is below the rounding level of that
/// computation is infinite and left out. A pencil that is singular at every candidate shift
/// (det(A − λE) ≡ 0, as from a projection of higher order than the data's rank) is an error.
pub fn finite_generalized_eigenvalues(
    a: MatRef<'_, f64>,
    e: MatRef<'_, f64>,
) -> Result<Vec<c64>, Error> {
    let n = a.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    if !(is_finite(a) && is_finite(e)) {
        return Err(Error::InvalidData(
            "a pencil with non-finite entries has no eigenvalues".into(),
        ));
    }
    let (sigma, m) = match shift(a, e) {
        Shift::Good(sigma, inverse) => (sigma, &inverse * e),
        Shift::Poor(sigma, inverse) => match regular_part(a, e)? {
            // a singular pencil: its finite eigenvalues are those of its regular part
            Some((a, e)) => return finite_generalized_eigenvalues(a.as_ref(), e.as_ref()),
            None => (sigma, &inverse * e),
        },
        Shift::None => match regular_part(a, e)? {
            Some((a, e)) => return finite_generalized_eigenvalues(a.as_ref(), e.as_ref()),
            None => return Err(singular_pencil()),
        },
    };
    let mu = eigenvalues(m.as_ref())?;
    let noise = infinite_eigenvalue_level(m.as_ref());
    Ok(mu
        .into_iter()
        .filter(|z| z.norm() > noise)
        .map(|z| c64::new(sigma, 0.0) + c64::new(1.0, 0.0) / z)
        .collect())
}

/// |μ| of an eigenvalue of M = (A − σE)⁻¹E at or below this is zero: the rounding level of
/// computing M's spectrum, n·ε·‖M‖₂. It stands for an infinite eigenvalue of the pencil.
pub fn infinite_eigenvalue_level(m: MatRef<'_, f64>) -> f64 {
    (m.nrows() as f64) * f64::EPSILON * m.norm_l2()
}

/// The first candidate shift σ at which A − σE is well conditioned, with (A − σE)⁻¹; None
/// when the pencil is singular or nearly so at every candidate.
pub fn well_conditioned_shift(a: MatRef<'_, f64>, e: MatRef<'_, f64>) -> Option<(f64, Mat<f64>)> {
    match shift(a, e) {
        Shift::Good(sigma, inverse) => Some((sigma, inverse)),
        _ => None,
    }
}

/// A pencil (A, E).
type Pencil = (Mat<f64>, Mat<f64>);

/// What the candidate shifts give, with (A − σE)⁻¹: the first at which A − σE is well
/// conditioned, or only an ill-conditioned best one (the pencil is nearly singular), or none.
enum Shift {
    Good(f64, Mat<f64>),
    Poor(f64, Mat<f64>),
    None,
}

/// (A − σE)⁻¹ at the first candidate shift σ that is well conditioned.
fn shift(a: MatRef<'_, f64>, e: MatRef<'_, f64>) -> Shift {
    let n = a.nrows();
    let (norm_a, norm_e) = (a.norm_l2(), e.norm_l2());
    let scale = if norm_a > 0.0 && norm_e > 0.0 {
        norm_a / norm_e
    } else {
        1.0
    };
    let mut best: Option<(f64, f64, Mat<f64>)> = None;
    for factor in SHIFT_FACTORS {
        let sigma = factor * scale;
        let shifted = Mat::from_fn(n, n, |i, j| a[(i, j)] - sigma * e[(i, j)]);
        let inverse = shifted.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let condition = shifted.norm_l2() * inverse.norm_l2();
        if !condition.is_finite() {
            continue;
        }
        if condition <= SHIFT_CONDITION_LIMIT {
            return Shift::Good(sigma, inverse);
        }
        if best.as_ref().is_none_or(|(_, c, _)| condition < *c) {
            best = Some((sigma, condition, inverse));
        }
    }
    match best {
        Some((sigma, _, inverse)) => Shift::Poor(sigma, inverse),
        None => Shift::None,
    }
}

/// Singular values of [A E] and [A; E] below this fraction of the largest are zero: a common
/// null space of A and E shows at the rounding level, far below any genuine small pole or
/// infinite eigenvalue (which leave one of the two full rank).
const COMMON_KERNEL_TOLERANCE: f64 = 1e-13;

/// The regular part of a singular pencil (det(A − λE) ≡ 0), as when a model is projected on
/// more directions than its data have: A and E restricted to the common row and column
/// spaces, Yᵀ A X and Yᵀ E X with Y from [A E] and X from [A; E]. None: no common null space
/// to remove.
fn regular_part(a: MatRef<'_, f64>, e: MatRef<'_, f64>) -> Result<Option<Pencil>, Error> {
    let n = a.nrows();
    let side = |m: Mat<f64>| -> Result<(Mat<f64>, usize), Error> {
        let svd = m
            .thin_svd()
            .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
        let values = svd.S().column_vector();
        let first = values.iter().fold(0.0f64, |x, s| x.max(*s));
        let rank = values
            .iter()
            .filter(|&&s| s > COMMON_KERNEL_TOLERANCE * first)
            .count();
        Ok((svd.U().to_owned(), rank))
    };
    let columns = Mat::from_fn(
        n,
        2 * n,
        |i, j| if j < n { a[(i, j)] } else { e[(i, j - n)] },
    );
    let rows_t = Mat::from_fn(
        n,
        2 * n,
        |i, j| if j < n { a[(j, i)] } else { e[(j - n, i)] },
    );
    let (y, left_rank) = side(columns)?;
    let (x, right_rank) = side(rows_t)?;
    let rank = left_rank.min(right_rank);
    if rank == n {
        return Ok(None);
    }
    let (y, x) = (y.subcols(0, rank), x.subcols(0, rank));
    Ok(Some((y.transpose() * a * x, y.transpose() * e * x)))
}

fn singular_pencil() -> Error {
    Error::InvalidData(
        "the descriptor pencil (A, E) is singular: det(A − λE) vanishes for every λ \
         (an order above the numerical rank of the data?)"
            .into(),
    )
}

/// Rounding leaves real eigenvalues of a real matrix with tiny imaginary parts and pairs that
/// are not exact conjugates; the pole bookkeeping needs exact ones. Each eigenvalue with
/// Im > 0 is matched with its nearest partner below the axis, the pair is averaged into an
/// exact conjugate pair, and what is left unmatched is real.
fn pair_conjugates(mut values: Vec<c64>) -> Vec<c64> {
    values.sort_by(|a, b| a.im.total_cmp(&b.im).reverse());
    let mut out = Vec::with_capacity(values.len());
    let mut used = vec![false; values.len()];
    for i in 0..values.len() {
        if used[i] || values[i].im <= 0.0 {
            continue;
        }
        let upper = values[i];
        let partner = (0..values.len())
            .filter(|&j| !used[j] && j != i && values[j].im < 0.0)
            .min_by(|&j, &k| {
                (values[j] - upper.conj())
                    .norm()
                    .total_cmp(&(values[k] - upper.conj()).norm())
            });
        if let Some(j) = partner {
            used[i] = true;
            used[j] = true;
            let mean = c64::new(
                0.5 * (upper.re + values[j].re),
                0.5 * (upper.im - values[j].im),
            );
            out.push(mean);
            out.push(mean.conj());
        }
    }
    for (i, z) in values.iter().enumerate() {
        if !used[i] {
            out.push(c64::new(z.re, 0.0));
        }
    }
    out
}

/// Every entry below the diagonal is zero: the eigenvalues are the diagonal.
pub fn is_upper_triangular(m: MatRef<'_, f64>) -> bool {
    m.nrows() == m.ncols() && (0..m.ncols()).all(|j| (j + 1..m.nrows()).all(|i| m[(i, j)] == 0.0))
}

/// Every entry off the diagonal is zero.
pub fn is_diagonal(m: MatRef<'_, f64>) -> bool {
    is_upper_triangular(m) && is_upper_triangular(m.transpose())
}

fn is_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| m.col(j).iter().all(|x| x.is_finite()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<c64>) -> Vec<c64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// A triangular matrix's eigenvalues are its diagonal, as the QR iteration finds them on
    /// the same matrix with one rounding-level entry below the diagonal (which takes the
    /// general path).
    #[test]
    fn triangular_matrices_give_their_diagonal() {
        let n = 7;
        let a = Mat::from_fn(n, n, |i, j| {
            if i > j {
                0.0
            } else if i == j {
                -1.0 - i as f64 * 0.5
            } else {
                ((i * 3 + j) % 4) as f64 - 1.5
            }
        });
        assert!(is_upper_triangular(a.as_ref()) && !is_diagonal(a.as_ref()));
        let fast = sorted(eigenvalues(a.as_ref()).unwrap());
        let mut nudged = a.clone();
        nudged[(n - 1, 0)] = 1e-300;
        assert!(!is_upper_triangular(nudged.as_ref()));
        let general = sorted(eigenvalues(nudged.as_ref()).unwrap());
        for (f, g) in fast.iter().zip(&general) {
            assert!((f - g).norm() < 1e-12, "{f} vs {g}");
        }
        let d = Mat::from_fn(3, 3, |i, j| if i == j { i as f64 } else { 0.0 });
        assert!(is_diagonal(d.as_ref()));
    }

    /// diag(A) / diag(E) with a zero on E's diagonal: two finite eigenvalues and one infinite.
    #[test]
    fn diagonal_pencil_with_an_infinite_eigenvalue() {
        let a = Mat::from_fn(3, 3, |i, j| if i == j { [-1.0, 3.0, 2.0][i] } else { 0.0 });
        let e = Mat::from_fn(3, 3, |i, j| if i == j { [2.0, 0.0, -4.0][i] } else { 0.0 });
        let found = sorted(finite_generalized_eigenvalues(a.as_ref(), e.as_ref()).unwrap());
        assert_eq!(found.len(), 2);
        assert!((found[0] - c64::new(-0.5, 0.0)).norm() < 1e-15);
        assert!((found[1] - c64::new(-0.5, 0.0)).norm() < 1e-15);
    }

    /// Every size from 1 × 1 up, including the ones faer's QZ panics on: a rotation block
    /// gives an exact conjugate pair, and each computed λ makes A − λE singular.
    #[test]
    fn small_pencils_of_every_size() {
        for n in 1..=6 {
            let a = Mat::from_fn(n, n, |i, j| {
                ((i * 7 + j * 3) % 5) as f64 - 2.0 + (i == j) as u8 as f64 * 3.0
            });
            let e = Mat::from_fn(n, n, |i, j| {
                if i == j {
                    1.0 + i as f64
                } else {
                    0.1 * (i as f64 - j as f64)
                }
            });
            let found = finite_generalized_eigenvalues(a.as_ref(), e.as_ref()).unwrap();
            assert_eq!(found.len(), n, "n = {n}");
            for &lambda in &found {
                let shifted =
                    Mat::from_fn(n, n, |i, j| c64::new(a[(i, j)], 0.0) - lambda * e[(i, j)]);
                let smallest = shifted
                    .singular_values()
                    .unwrap()
                    .into_iter()
                    .fold(f64::INFINITY, f64::min);
                let size = a.norm_l2() + lambda.norm() * e.norm_l2();
                assert!(
                    smallest <= 1e-12 * size,
                    "n = {n}, λ = {lambda}: σ_min {smallest}"
                );
            }
        }
        let rotation = Mat::from_fn(2, 2, |i, j| [[-0.5, 3.0], [-3.0, -0.5]][i][j]);
        let pair = sorted(eigenvalues(rotation.as_ref()).unwrap());
        assert_eq!(pair[0], pair[1].conj(), "an exact conjugate pair");
        assert!((pair[1] - c64::new(-0.5, 3.0)).norm() < 1e-15);
    }

    /// E = 0 and A invertible: every eigenvalue is infinite. A = E = 0: no finite eigenvalue.
    #[test]
    fn all_infinite_and_singular_pencils() {
        let a = Mat::<f64>::identity(3, 3);
        let zero = Mat::<f64>::zeros(3, 3);
        assert!(finite_generalized_eigenvalues(a.as_ref(), zero.as_ref())
            .unwrap()
            .is_empty());
        assert!(finite_generalized_eigenvalues(zero.as_ref(), zero.as_ref())
            .unwrap()
            .is_empty());
        let nan = Mat::from_fn(2, 2, |_, _| f64::NAN);
        assert!(finite_generalized_eigenvalues(nan.as_ref(), a.submatrix(0, 0, 2, 2)).is_err());
    }

    /// A rank-one pencil in three dimensions, A = −1.3·uvᵀ and E = uvᵀ (as a Loewner projection
    /// of higher order than the data's rank gives): det(A − λE) ≡ 0, and the only finite
    /// eigenvalue of its regular part is −1.3.
    #[test]
    fn singular_pencil_keeps_its_regular_eigenvalue() {
        let u = [0.3, -1.1, 0.7];
        let v = [1.0, 0.4, -0.2];
        let e = Mat::from_fn(3, 3, |i, j| u[i] * v[j]);
        let a = Mat::from_fn(3, 3, |i, j| -1.3 * u[i] * v[j]);
        let found = finite_generalized_eigenvalues(a.as_ref(), e.as_ref()).unwrap();
        assert_eq!(found.len(), 1, "{found:?}");
        assert!((found[0] - c64::new(-1.3, 0.0)).norm() < 1e-12);
    }

    /// Eigenvalues spread over nine decades (as poles of aerodynamic data are) keep their
    /// relative accuracy: A = T diag(λ) T⁻¹, E = I with a well-conditioned T.
    #[test]
    fn eigenvalues_over_many_decades() {
        let lambdas = [-1e-7, -3e-5, -0.02, -1.0, -40.0, -2e2];
        let n = lambdas.len();
        let t = Mat::from_fn(n, n, |i, j| {
            if i == j {
                2.0
            } else {
                0.1 * ((i + 2 * j) % 3) as f64
            }
        });
        let t_inv = t.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let d = Mat::from_fn(n, n, |i, j| if i == j { lambdas[i] } else { 0.0 });
        let a = &t * &d * &t_inv;
        let e = Mat::<f64>::identity(n, n);
        let found = sorted(finite_generalized_eigenvalues(a.as_ref(), e.as_ref()).unwrap());
        let mut expected = lambdas.to_vec();
        expected.sort_by(f64::total_cmp);
        for (f, x) in found.iter().zip(&expected) {
            assert!(f.im == 0.0);
            assert!((f.re - x).abs() <= 1e-6 * x.abs(), "{f} vs {x}");
        }
    }
}
