//! The resolvent integrals of frequency-limited Gramians (Gawronski & Juang, Int. J. Control 52,
//! 1990; paper 004 §3.4): S(ω) = (1/2π) ∫_{−ω}^{ω} (iνI − A)⁻¹ dν = (1/π) Im log(−A + iωI) for
//! stable real A, the principal logarithm by inverse scaling and squaring (Higham, Functions of
//! Matrices, 2008, Alg. 11.10 with Björck–Hammarling square roots and a Gauss–Legendre Padé form)
//! on the complex triangular form of A's real Schur form.
//!
//! Why this route: −A + iωI has its spectrum in the open right half-plane, so the principal
//! logarithm exists and every square root stays there (the divisors r_ii + r_jj of the
//! triangular square root never come near zero). Unlike Schur–Parlett, nothing divides by
//! differences of eigenvalues, so close or repeated poles — common in structural models — cost
//! nothing in accuracy.

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::schur::quasi_blocks;
use crate::numerics::linalg::schur::RealSchur;
use crate::numerics::Error;

/// Gauss–Legendre points of the Padé form log(I + X) ≈ Σ wⱼ (I + tⱼX)⁻¹X (the [m/m] diagonal
/// Padé approximant, Higham Thm. 11.6). For ‖X‖ ≤ THETA the scalar integrand x/(1 + tx) of
/// log(1 + x) = ∫₀¹ x/(1 + tx) dt has its pole at t = −1/x, i.e. at u = −(2/|x| + 1) ≤ −9 on
/// the [−1, 1] scale; Gauss's error decays like ρ^{−2m}, ρ = 9 + √80 ≈ 17.9, so m = 8 gives
/// about 1e-20, below the rounding level.
const PADE_POINTS: usize = 8;
const THETA: f64 = 0.25;
/// Square roots halve the logarithm: from ‖log M‖ of any representable size (|log| ≤ 710 + π/2
/// after the scalar centering) to THETA takes at most log2(711/0.25) ≈ 12 of them for a normal
/// matrix; non-normal ones need a few more. Beyond this the matrix is not one to work with.
const MAX_SQUARE_ROOTS: usize = 64;

/// S(ω) = (1/2π) ∫_{−ω}^{ω} (iνI − A)⁻¹ dν (real) for stable A = Q T Qᵀ; S(0) = 0, S(∞) = I/2.
pub fn resolvent_integral(schur: &RealSchur, omega: f64) -> Result<Mat<f64>, Error> {
    let n = schur.t.nrows();
    if omega == 0.0 || n == 0 {
        return Ok(Mat::zeros(n, n));
    }
    if omega == f64::INFINITY {
        return Ok(Mat::from_fn(n, n, |i, j| if i == j { 0.5 } else { 0.0 }));
    }
    if !(omega.is_finite() && omega > 0.0) {
        return Err(Error::InvalidData(format!(
            "resolvent integral up to ω = {omega}: ω must be ≥ 0"
        )));
    }
    let (u, g) = complex_triangular(schur.t.as_ref());
    let shifted = Mat::from_fn(n, n, |i, j| {
        let diagonal = if i == j {
            c64::new(0.0, omega)
        } else {
            c64::new(0.0, 0.0)
        };
        diagonal - u[(i, j)]
    });
    if (0..n).any(|i| shifted[(i, i)].re <= 0.0) {
        return Err(Error::InvalidData(
            "resolvent integral of a matrix that is not stable".into(),
        ));
    }
    let log = triangular_log(shifted)?;
    // F = G log Gᴴ in Schur coordinates, S = Q (Im F / π) Qᵀ
    let f = &g * &log * g.adjoint();
    let s_t = Mat::from_fn(n, n, |i, j| f[(i, j)].im / std::f64::consts::PI);
    Ok(&schur.q * s_t * schur.q.transpose())
}

/// S(hi) − S(lo): (1/2π) times the integral over lo ≤ |ν| ≤ hi.
pub fn band_resolvent_integral(schur: &RealSchur, band: (f64, f64)) -> Result<Mat<f64>, Error> {
    let upper = resolvent_integral(schur, band.1)?;
    let lower = resolvent_integral(schur, band.0)?;
    Ok(upper - lower)
}

/// T = G U Gᴴ with U complex upper triangular and G unitary, block diagonal: each standardized
/// 2×2 block [[a, b], [c, a]] (b·c < 0, eigenvalues a ± iβ, β = √(−bc)) is triangularized by its
/// eigenvector [b, iβ]/‖·‖ and the orthogonal complement [iβ, b]/‖·‖.
fn complex_triangular(t: MatRef<'_, f64>) -> (Mat<c64>, Mat<c64>) {
    let n = t.nrows();
    let mut u = Mat::from_fn(n, n, |i, j| c64::new(t[(i, j)], 0.0));
    let mut g = Mat::from_fn(n, n, |i, j| c64::new(if i == j { 1.0 } else { 0.0 }, 0.0));
    for block in quasi_blocks(t).into_iter().filter(|b| b.size == 2) {
        let k = block.start;
        let (b, c) = (t[(k, k + 1)], t[(k + 1, k)]);
        let beta = (-b * c).sqrt();
        let norm = b.hypot(beta);
        let g11 = c64::new(b / norm, 0.0);
        let g21 = c64::new(0.0, beta / norm);
        let g12 = c64::new(0.0, beta / norm);
        let g22 = c64::new(b / norm, 0.0);
        // U ← U G on columns k, k+1
        for i in 0..n {
            let (x, y) = (u[(i, k)], u[(i, k + 1)]);
            u[(i, k)] = x * g11 + y * g21;
            u[(i, k + 1)] = x * g12 + y * g22;
        }
        // U ← Gᴴ U on rows k, k+1
        for j in 0..n {
            let (x, y) = (u[(k, j)], u[(k + 1, j)]);
            u[(k, j)] = g11.conj() * x + g21.conj() * y;
            u[(k + 1, j)] = g12.conj() * x + g22.conj() * y;
        }
        u[(k + 1, k)] = c64::new(0.0, 0.0);
        g[(k, k)] = g11;
        g[(k + 1, k)] = g21;
        g[(k, k + 1)] = g12;
        g[(k + 1, k + 1)] = g22;
    }
    (u, g)
}

/// The principal logarithm of an upper triangular matrix with no eigenvalue on the closed
/// negative real axis: centering by a real scalar, square roots until ‖R − I‖_F ≤ THETA, the
/// Padé form, and 2^k times the result.
fn triangular_log(m: Mat<c64>) -> Result<Mat<c64>, Error> {
    let n = m.nrows();
    // log(M) = log(c)·I + log(M/c); the geometric mean of the moduli halves the largest |log|
    let moduli = (0..n).map(|i| m[(i, i)].norm());
    let (lo, hi) = moduli.fold((f64::INFINITY, 0.0f64), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    });
    let center = (lo.sqrt() * hi.sqrt()).max(f64::MIN_POSITIVE);
    let mut r = Mat::from_fn(n, n, |i, j| m[(i, j)] / center);
    let mut roots = 0;
    loop {
        let distance = Mat::from_fn(n, n, |i, j| {
            r[(i, j)]
                - if i == j {
                    c64::new(1.0, 0.0)
                } else {
                    c64::new(0.0, 0.0)
                }
        })
        .norm_l2();
        if !distance.is_finite() {
            return Err(Error::NonFinite("a matrix square root"));
        }
        if distance <= THETA {
            break;
        }
        if roots == MAX_SQUARE_ROOTS {
            return Err(Error::NoConvergence(
                "matrix logarithm: square roots did not approach the identity",
            ));
        }
        r = triangular_sqrt(&r);
        roots += 1;
    }
    let x = Mat::from_fn(n, n, |i, j| {
        r[(i, j)]
            - if i == j {
                c64::new(1.0, 0.0)
            } else {
                c64::new(0.0, 0.0)
            }
    });
    let mut log = Mat::<c64>::zeros(n, n);
    for (t, w) in gauss_legendre_unit(PADE_POINTS) {
        let term = solve_shifted_triangular(&x, t);
        log += term * faer::Scale(c64::new(w, 0.0));
    }
    let factor = c64::new(2f64.powi(roots as i32), 0.0);
    let shift = center.ln();
    Ok(Mat::from_fn(n, n, |i, j| {
        log[(i, j)] * factor
            + if i == j {
                c64::new(shift, 0.0)
            } else {
                c64::new(0.0, 0.0)
            }
    }))
}

/// The principal square root of an upper triangular matrix (Björck & Hammarling 1983):
/// r_jj = √m_jj, r_ij = (m_ij − Σ_{i<k<j} r_ik r_kj) / (r_ii + r_jj).
fn triangular_sqrt(m: &Mat<c64>) -> Mat<c64> {
    let n = m.nrows();
    let mut r = Mat::<c64>::zeros(n, n);
    for j in 0..n {
        r[(j, j)] = m[(j, j)].sqrt();
        for i in (0..j).rev() {
            let mut sum = m[(i, j)];
            for k in i + 1..j {
                sum -= r[(i, k)] * r[(k, j)];
            }
            r[(i, j)] = sum / (r[(i, i)] + r[(j, j)]);
        }
    }
    r
}

/// (I + tX)⁻¹ X for upper triangular X, by back substitution column by column.
fn solve_shifted_triangular(x: &Mat<c64>, t: f64) -> Mat<c64> {
    let n = x.nrows();
    let one = c64::new(1.0, 0.0);
    let mut y = Mat::<c64>::zeros(n, n);
    for j in 0..n {
        for i in (0..=j).rev() {
            let mut sum = x[(i, j)];
            for k in i + 1..=j {
                sum -= x[(i, k)] * y[(k, j)] * t;
            }
            y[(i, j)] = sum / (one + x[(i, i)] * t);
        }
    }
    y
}

/// Gauss–Legendre points and weights on [0, 1], by Newton's method on the Legendre polynomial
/// from the asymptotic guesses cos(π(k − 1/4)/(m + 1/2)).
fn gauss_legendre_unit(m: usize) -> Vec<(f64, f64)> {
    (1..=m)
        .map(|k| {
            let mut x = (std::f64::consts::PI * (k as f64 - 0.25) / (m as f64 + 0.5)).cos();
            let mut derivative = 1.0;
            for _ in 0..100 {
                let (p, dp) = legendre(m, x);
                derivative = dp;
                let step = p / dp;
                x -= step;
                if step.abs() <= 4.0 * f64::EPSILON {
                    break;
                }
            }
            let (_, dp) = legendre(m, x);
            derivative = if dp != 0.0 { dp } else { derivative };
            let weight = 2.0 / ((1.0 - x * x) * derivative * derivative);
            (0.5 * (x + 1.0), 0.5 * weight)
        })
        .collect()
}

/// (P_m(x), P_m'(x)) by the three-term recurrence.
fn legendre(m: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=m {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let dp = m as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::linalg::schur::real_schur;

    /// Gauss–Legendre integrates polynomials of degree 2m − 1 exactly.
    #[test]
    fn gauss_legendre_is_exact_for_polynomials() {
        let rule = gauss_legendre_unit(PADE_POINTS);
        for degree in 0..2 * PADE_POINTS {
            let sum: f64 = rule.iter().map(|(t, w)| w * t.powi(degree as i32)).sum();
            assert!(
                (sum - 1.0 / (degree as f64 + 1.0)).abs() < 1e-15,
                "{degree}"
            );
        }
    }

    /// Diagonal A = diag(−aₖ) and 2×2 blocks: S(ω) in closed form. For a real pole −a,
    /// (1/2π)∫ dν/(iν + a) = (1/π) atan(ω/a); for −a ± ib, the (1, 1) entry of the block
    /// integral is (1/2π)[atan((ω + b)/a) + atan((ω − b)/a)] (the real part of the scalar
    /// integral of either eigenvalue, which is the symmetric part of the block's function).
    #[test]
    fn closed_form_for_diagonal_and_block_matrices() {
        let poles = [0.3, 2.0, 50.0];
        let n = poles.len() + 2;
        let (a, b) = (0.05, 3.0);
        let mut t = Mat::<f64>::zeros(n, n);
        for (k, p) in poles.iter().enumerate() {
            t[(k, k)] = -p;
        }
        let k = poles.len();
        t[(k, k)] = -a;
        t[(k + 1, k + 1)] = -a;
        t[(k, k + 1)] = b;
        t[(k + 1, k)] = -b;
        let schur = RealSchur {
            t: t.clone(),
            q: Mat::identity(n, n),
        };
        for omega in [0.1, 1.0, 2.9, 3.0, 10.0, 1e4] {
            let s = resolvent_integral(&schur, omega).unwrap();
            for (k, p) in poles.iter().enumerate() {
                let expected = (omega / p).atan() / std::f64::consts::PI;
                assert!((s[(k, k)] - expected).abs() < 1e-14, "ω {omega}, pole {p}");
            }
            let diagonal = (((omega + b) / a).atan() + ((omega - b) / a).atan())
                / (2.0 * std::f64::consts::PI);
            assert!((s[(k, k)] - diagonal).abs() < 1e-13, "ω {omega}");
            assert!((s[(k + 1, k + 1)] - diagonal).abs() < 1e-13);
            // the rest of the triangle is zero for a block diagonal A
            assert!(s[(0, 1)].abs() < 1e-15 && s[(0, k)].abs() < 1e-15);
        }
    }

    /// A dense non-normal stable matrix: S(ω) against composite Gauss–Legendre quadrature of
    /// (1/2π)∫_{−ω}^{ω} (iνI − A)⁻¹ dν = (1/π)∫₀^ω Re (iνI − A)⁻¹ dν.
    #[test]
    fn matches_quadrature_for_a_dense_matrix() {
        let mut rng = Rng::new(5);
        let n = 8;
        let mut a = Mat::from_fn(n, n, |_, _| rng.normal());
        for i in 0..n {
            a[(i, i)] -= 3.5;
        }
        let schur = real_schur(a.as_ref()).unwrap();
        assert!(schur.eigenvalues().iter().all(|z| z.re < 0.0));
        let omega = 4.0;
        let s = resolvent_integral(&schur, omega).unwrap();
        let rule = gauss_legendre_unit(PADE_POINTS);
        let panels = 400;
        let mut integral = Mat::<f64>::zeros(n, n);
        for p in 0..panels {
            let (lo, hi) = (
                omega * p as f64 / panels as f64,
                omega * (p + 1) as f64 / panels as f64,
            );
            for (t, w) in &rule {
                let nu = lo + (hi - lo) * t;
                let shifted = Mat::from_fn(n, n, |i, j| {
                    c64::new(-a[(i, j)], if i == j { nu } else { 0.0 })
                });
                let inverse = faer::linalg::solvers::Solve::solve(
                    &shifted.partial_piv_lu(),
                    Mat::<c64>::identity(n, n),
                );
                integral +=
                    Mat::from_fn(n, n, |i, j| inverse[(i, j)].re) * faer::Scale(w * (hi - lo));
            }
        }
        let expected = integral * faer::Scale(1.0 / std::f64::consts::PI);
        assert!(
            (&s - &expected).norm_max() < 1e-12 * expected.norm_max(),
            "{:e}",
            (&s - &expected).norm_max()
        );
        // S(∞) − S(ω) + S(ω) = I/2
        let band = band_resolvent_integral(&schur, (omega, f64::INFINITY)).unwrap();
        let half = &band + &s;
        assert!((half - Mat::<f64>::identity(n, n) * faer::Scale(0.5)).norm_max() < 1e-12);
    }
}
