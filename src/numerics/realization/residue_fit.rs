//! Residues and the real polynomial part on fixed poles by one linear least-squares problem
//! (paper 000 §4.1, paper 002 §3.1 eq. 16), and a Gilbert realization of the result; shared by
//! the ODE form, the optimal RH∞ projection and pole relocation.

use faer::{c64, Mat};

use crate::numerics::linalg::solve::least_squares;
use crate::numerics::models::pole_residue::{PairTerm, PoleResidue, RealTerm};
use crate::numerics::Error;

/// A residue direction is dropped when its singular value is below this fraction of the
/// residue's largest: such directions carry rounding noise of the least-squares step, and
/// keeping them multiplies the order by up to min(n_y, n_u) without changing the response…
const GILBERT_RELATIVE_TOLERANCE: f64 = 1e-9;
/// …unless its peak gain σ/|Re p| still exceeds this fraction of the data's largest ‖H‖_F:
/// at high orders nearly cancelling pole pairs carry large residues whose small directions
/// matter to the sum.
const GILBERT_PEAK_TOLERANCE: f64 = 1e-10;

/// Points on the imaginary axis (s = iω) and the matrices to fit there.
pub struct FitSet<'a> {
    pub omegas: &'a [f64],
    pub values: &'a [Mat<c64>],
}

/// D0 + D1 s + D2 s² (up to `degree`) fitted to `values` at s = iω by least squares.
pub(crate) fn polynomial_fit(
    omegas: &[f64],
    values: &[Mat<c64>],
    degree: usize,
) -> Result<PoleResidue, Error> {
    fit_residues(&[], &FitSet { omegas, values }, degree, false)
}

/// Basis functions at s: one per real pole, two per pair (for Re and Im of its residue), then
/// 1, s, s² up to the degree. Their coefficients are real, so the fitted model is real.
pub(crate) fn basis_row(s: c64, poles: &[c64], degree: usize) -> Vec<c64> {
    let mut row = Vec::with_capacity(2 * poles.len() + degree + 1);
    let i = c64::new(0.0, 1.0);
    for &p in poles {
        if p.im == 0.0 {
            row.push(1.0 / (s - p));
        } else {
            let (f, g) = (1.0 / (s - p), 1.0 / (s - p.conj()));
            row.push(f + g);
            row.push(i * (f - g));
        }
    }
    let mut power = c64::new(1.0, 0.0);
    for _ in 0..=degree {
        row.push(power);
        power *= s;
    }
    row
}

/// The real least-squares problem of the residues and the polynomial part: rows Re and Im of
/// the basis at each point, one right-hand side per entry of H.
fn linear_problem(
    poles: &[c64],
    fit: &FitSet<'_>,
    degree: usize,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let n_y = fit.values[0].nrows();
    let n_u = fit.values[0].ncols();
    let n_points = fit.omegas.len();
    let rows: Vec<Vec<c64>> = fit
        .omegas
        .iter()
        .map(|&w| basis_row(c64::new(0.0, w), poles, degree))
        .collect();
    let n_unknowns = rows.first().map_or(0, |r| r.len());
    if 2 * n_points < n_unknowns {
        return Err(Error::InvalidData(format!(
            "{n_points} frequencies cannot determine {n_unknowns} real coefficients of the ODE form; \
             lower `order` or `polynomial_degree`, or raise `tolerance`"
        )));
    }
    let design = Mat::from_fn(2 * n_points, n_unknowns, |r, c| {
        let z = rows[r / 2][c];
        if r % 2 == 0 {
            z.re
        } else {
            z.im
        }
    });
    let rhs = Mat::from_fn(2 * n_points, n_y * n_u, |r, e| {
        let z = fit.values[r / 2][(e / n_u, e % n_u)];
        if r % 2 == 0 {
            z.re
        } else {
            z.im
        }
    });
    Ok((design, rhs))
}

/// Σ‖Ĥ(iω) − H‖²_F of the least-squares residues and polynomial part for these poles
/// (infinite when the points cannot determine them).
pub(crate) fn residual_cost(poles: &[c64], fit: &FitSet<'_>, degree: usize) -> f64 {
    let Ok((design, rhs)) = linear_problem(poles, fit, degree) else {
        return f64::INFINITY;
    };
    let coefficients = least_squares(design.as_ref(), rhs.as_ref());
    let residual = &design * &coefficients - &rhs;
    let cost = residual.squared_norm_l2();
    if cost.is_finite() {
        cost
    } else {
        f64::INFINITY
    }
}

pub(crate) fn fit_residues(
    poles: &[c64],
    fit: &FitSet<'_>,
    degree: usize,
    truncate: bool,
) -> Result<PoleResidue, Error> {
    let n_y = fit.values[0].nrows();
    let n_u = fit.values[0].ncols();
    let (design, rhs) = linear_problem(poles, fit, degree)?;
    let coefficients = least_squares(design.as_ref(), rhs.as_ref());
    let truncation = truncate.then(|| Truncation {
        relative: GILBERT_RELATIVE_TOLERANCE,
        peak: GILBERT_PEAK_TOLERANCE * largest_norm(fit.values),
    });
    assemble(poles, &coefficients, degree, n_y, n_u, truncation)
}

/// When a residue direction is negligible: both relatively small and of small peak gain.
#[derive(Clone, Copy)]
struct Truncation {
    relative: f64,
    peak: f64,
}

fn largest_norm(values: &[Mat<c64>]) -> f64 {
    values.iter().map(|h| h.norm_l2()).fold(0.0, f64::max)
}

fn coefficient_matrix(coefficients: &Mat<f64>, row: usize, n_y: usize, n_u: usize) -> Mat<f64> {
    Mat::from_fn(n_y, n_u, |i, j| coefficients[(row, i * n_u + j)])
}

fn assemble(
    poles: &[c64],
    coefficients: &Mat<f64>,
    degree: usize,
    n_y: usize,
    n_u: usize,
    truncation: Option<Truncation>,
) -> Result<PoleResidue, Error> {
    let mut real_terms = Vec::new();
    let mut pair_terms = Vec::new();
    let mut row = 0;
    for &p in poles {
        if p.im == 0.0 {
            let residue = coefficient_matrix(coefficients, row, n_y, n_u);
            if let Some((c, b)) = real_factors(&residue, truncation, p.re.abs())? {
                real_terms.push(RealTerm { pole: p.re, c, b });
            }
            row += 1;
        } else {
            let re = coefficient_matrix(coefficients, row, n_y, n_u);
            let im = coefficient_matrix(coefficients, row + 1, n_y, n_u);
            let residue = Mat::from_fn(n_y, n_u, |i, j| c64::new(re[(i, j)], im[(i, j)]));
            if let Some((c, b)) = complex_factors(&residue, truncation, p.re.abs())? {
                pair_terms.push(PairTerm { pole: p, c, b });
            }
            row += 2;
        }
    }
    let mut poly = (0..3).map(|k| {
        if k <= degree {
            coefficient_matrix(coefficients, row + k, n_y, n_u)
        } else {
            Mat::zeros(n_y, n_u)
        }
    });
    let (d0, d1, d2) = (
        poly.next().unwrap_or_else(|| Mat::zeros(n_y, n_u)),
        poly.next().unwrap_or_else(|| Mat::zeros(n_y, n_u)),
        poly.next().unwrap_or_else(|| Mat::zeros(n_y, n_u)),
    );
    Ok(PoleResidue {
        real_terms,
        pair_terms,
        d0,
        d1,
        d2,
    })
}

/// (c, b) of a residue R = c b.
type Factors<T> = (Mat<T>, Mat<T>);

/// Gilbert rank factorization R = c b of a real residue, negligible directions dropped (None:
/// nothing of it matters). A residue that is not finite is an error, never dropped.
fn real_factors(
    residue: &Mat<f64>,
    truncation: Option<Truncation>,
    damping: f64,
) -> Result<Option<Factors<f64>>, Error> {
    if !residue.is_all_finite() {
        return Err(Error::NonFinite("a residue of the ODE form"));
    }
    let svd = residue
        .thin_svd()
        .map_err(|_| Error::NoConvergence("the SVD of a residue"))?;
    let sigmas: Vec<f64> = svd.S().column_vector().iter().copied().collect();
    let rank = kept_rank(&sigmas, truncation, damping);
    if rank == 0 {
        return Ok(None);
    }
    let c = Mat::from_fn(residue.nrows(), rank, |i, k| {
        svd.U()[(i, k)] * sigmas[k].sqrt()
    });
    let b = Mat::from_fn(rank, residue.ncols(), |k, j| {
        svd.V()[(j, k)] * sigmas[k].sqrt()
    });
    Ok(Some((c, b)))
}

fn complex_factors(
    residue: &Mat<c64>,
    truncation: Option<Truncation>,
    damping: f64,
) -> Result<Option<Factors<c64>>, Error> {
    if !residue.is_all_finite() {
        return Err(Error::NonFinite("a residue of the ODE form"));
    }
    let svd = residue
        .thin_svd()
        .map_err(|_| Error::NoConvergence("the SVD of a residue"))?;
    let sigmas: Vec<f64> = svd.S().column_vector().iter().map(|s| s.re).collect();
    let rank = kept_rank(&sigmas, truncation, damping);
    if rank == 0 {
        return Ok(None);
    }
    let c = Mat::from_fn(residue.nrows(), rank, |i, k| {
        svd.U()[(i, k)] * sigmas[k].sqrt()
    });
    let b = Mat::from_fn(rank, residue.ncols(), |k, j| {
        svd.V()[(j, k)].conj() * sigmas[k].sqrt()
    });
    Ok(Some((c, b)))
}

/// Directions kept of a residue with singular values `sigmas` at a pole with |Re p| = damping.
fn kept_rank(sigmas: &[f64], truncation: Option<Truncation>, damping: f64) -> usize {
    let first = sigmas.first().copied().unwrap_or(0.0);
    if first <= 0.0 {
        return 0;
    }
    let Some(t) = truncation else {
        return sigmas.iter().take_while(|&&s| s > 0.0).count();
    };
    sigmas
        .iter()
        .take_while(|&&s| s > t.relative * first || s > t.peak * damping)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With the poles fixed, the least-squares step recovers residues and the polynomial part of
    /// an exactly representable H(s) = R₁/(s+0.5) + R/(s−p) + R̄/(s−p̄) + D0 + D1 s + D2 s².
    #[test]
    fn least_squares_recovers_known_residues_and_polynomial_part() {
        let p = c64::new(-0.2, 3.0);
        let r1 = [[1.0, -2.0], [0.5, 0.0]];
        let r = [
            [c64::new(0.3, 1.0), c64::new(-1.0, 0.2)],
            [c64::new(0.0, 0.7), c64::new(2.0, -1.0)],
        ];
        let d = [
            [[1.0, 0.0], [0.0, -1.0]],
            [[0.1, 0.2], [0.3, 0.4]],
            [[0.01, 0.0], [-0.02, 0.03]],
        ];
        let omegas: Vec<f64> = (0..40).map(|k| 0.05 * 1.15f64.powi(k)).collect();
        let values: Vec<Mat<c64>> = omegas
            .iter()
            .map(|&w| {
                let s = c64::new(0.0, w);
                Mat::from_fn(2, 2, |i, j| {
                    r1[i][j] / (s + 0.5)
                        + r[i][j] / (s - p)
                        + r[i][j].conj() / (s - p.conj())
                        + d[0][i][j]
                        + s * d[1][i][j]
                        + s * s * d[2][i][j]
                })
            })
            .collect();
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let model = fit_residues(&[c64::new(-0.5, 0.0), p], &fit, 2, true).unwrap();
        for (k, expected) in d.iter().enumerate() {
            let got = [&model.d0, &model.d1, &model.d2][k];
            for i in 0..2 {
                for j in 0..2 {
                    assert!(
                        (got[(i, j)] - expected[i][j]).abs() < 1e-9,
                        "D{k}[{i}][{j}]"
                    );
                }
            }
        }
        let real = &model.real_terms[0];
        let residue = &real.c * &real.b;
        let pair = &model.pair_terms[0];
        let complex_residue = &pair.c * &pair.b;
        for i in 0..2 {
            for j in 0..2 {
                assert!((residue[(i, j)] - r1[i][j]).abs() < 1e-9);
                assert!((complex_residue[(i, j)] - r[i][j]).norm() < 1e-9);
            }
        }
    }
}
