//! The matrix exponential by scaling and squaring with a diagonal Padé approximant: Higham,
//! "The scaling and squaring method for the matrix exponential revisited", SIAM J. Matrix Anal.
//! Appl. 26 (2005), Algorithm 2.3 (degrees 3, 5, 7, 9, 13 and their θ_m bounds, Table 2.3).

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

use crate::numerics::Error;

/// θ_m of Higham (2005) Table 2.3: for ‖A‖₁ ≤ θ_m the degree-m Padé approximant r_m(A) has a
/// backward error below the unit roundoff of double precision.
const THETA: [(usize, f64); 5] = [
    (3, 1.495_585_217_958_292e-2),
    (5, 2.539_398_330_063_23e-1),
    (7, 9.504_178_996_162_932e-1),
    (9, 2.097_847_961_257_068),
    (13, 5.371_920_351_148_152),
];

/// Coefficients b_0 … b_m of the numerator p_m(x) = Σ b_j x^j of the [m/m] Padé approximant
/// of e^x (the denominator is p_m(−x)).
fn pade_coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[
            17_297_280.0,
            8_648_640.0,
            1_995_840.0,
            277_200.0,
            25_200.0,
            1_512.0,
            56.0,
            1.0,
        ],
        9 => &[
            17_643_225_600.0,
            8_821_612_800.0,
            2_075_673_600.0,
            302_702_400.0,
            30_270_240.0,
            2_162_160.0,
            110_880.0,
            3_960.0,
            90.0,
            1.0,
        ],
        _ => &[
            64_764_752_532_480_000.0,
            32_382_376_266_240_000.0,
            7_771_770_303_897_600.0,
            1_187_353_796_428_800.0,
            129_060_195_264_000.0,
            10_559_470_521_600.0,
            670_442_572_800.0,
            33_522_128_640.0,
            1_323_241_920.0,
            40_840_800.0,
            960_960.0,
            16_380.0,
            182.0,
            1.0,
        ],
    }
}

fn one_norm(a: MatRef<'_, f64>) -> f64 {
    (0..a.ncols())
        .map(|j| a.col(j).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// e^A of a real square matrix.
pub fn expm(a: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(Error::InvalidData(
            "the matrix exponential needs a square matrix".into(),
        ));
    }
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    let norm = one_norm(a);
    if !norm.is_finite() {
        return Err(Error::NonFinite("the matrix exponential's argument"));
    }
    for &(m, theta) in &THETA[..4] {
        if norm <= theta {
            return pade(a.to_owned(), m);
        }
    }
    // scale by 2^-s so that ‖A/2^s‖₁ ≤ θ₁₃, approximate, then square s times
    let theta13 = THETA[4].1;
    let s = (norm / theta13).log2().ceil().max(0.0) as i32;
    let scaled = Mat::from_fn(n, n, |i, j| a[(i, j)] * 2f64.powi(-s));
    let mut r = pade(scaled, 13)?;
    for _ in 0..s {
        r = &r * &r;
    }
    if (0..n).any(|j| r.col(j).iter().any(|x| !x.is_finite())) {
        return Err(Error::NonFinite("the matrix exponential"));
    }
    Ok(r)
}

/// r_m(A) = q_m(A)⁻¹ p_m(A) with p_m(A) = V + U, q_m(A) = V − U, U the odd and V the even
/// part (Higham 2005 eqs. 2.3–2.4 and, for m = 13, eq. 3.1's evaluation with A², A⁴, A⁶).
fn pade(a: Mat<f64>, m: usize) -> Result<Mat<f64>, Error> {
    let n = a.nrows();
    let b = pade_coefficients(m);
    let identity = Mat::<f64>::identity(n, n);
    let a2 = &a * &a;
    let (u, v) = if m == 13 {
        let a4 = &a2 * &a2;
        let a6 = &a4 * &a2;
        let inner_u = &a6 * (&a6 * b[13] + &a4 * b[11] + &a2 * b[9])
            + &a6 * b[7]
            + &a4 * b[5]
            + &a2 * b[3]
            + &identity * b[1];
        let u = &a * inner_u;
        let v = &a6 * (&a6 * b[12] + &a4 * b[10] + &a2 * b[8])
            + &a6 * b[6]
            + &a4 * b[4]
            + &a2 * b[2]
            + &identity * b[0];
        (u, v)
    } else {
        // powers A⁰, A², A⁴, … up to A^{m−1}
        let mut powers = vec![identity.clone()];
        for _ in 1..=m / 2 {
            let next = powers.last().map_or_else(|| identity.clone(), |p| p * &a2);
            powers.push(next);
        }
        let mut odd = Mat::<f64>::zeros(n, n);
        let mut even = Mat::<f64>::zeros(n, n);
        for (k, p) in powers.iter().enumerate() {
            odd += p * b[2 * k + 1];
            even += p * b[2 * k];
        }
        (&a * odd, even)
    };
    let denominator = &v - &u;
    let numerator = &v + &u;
    let r = denominator.full_piv_lu().solve(&numerator);
    if (0..n).any(|j| r.col(j).iter().any(|x| !x.is_finite())) {
        return Err(Error::NonFinite("the Padé approximant of the exponential"));
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat<f64>, b: &Mat<f64>, tol: f64) -> bool {
        let scale = b.norm_max().max(f64::MIN_POSITIVE);
        (a - b).norm_max() <= tol * scale
    }

    /// e^{t[[σ, ω], [−ω, σ]]} = e^{σt}[[cos ωt, sin ωt], [−sin ωt, cos ωt]], at norms that take
    /// every Padé degree and the squaring.
    #[test]
    fn oscillator_block_equals_its_closed_form() {
        for (sigma, omega) in [
            (-1e-3f64, 2e-3f64),
            (-0.05, 0.1),
            (-0.3, 0.5),
            (-0.9, 3.0),
            (-2.0, 45.0),
            (0.5, 120.0),
        ] {
            let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) | (1, 1) => sigma,
                (0, 1) => omega,
                _ => -omega,
            });
            let g = sigma.exp();
            let expected = Mat::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) | (1, 1) => g * omega.cos(),
                (0, 1) => g * omega.sin(),
                _ => -g * omega.sin(),
            });
            let got = expm(a.as_ref()).unwrap();
            // squaring multiplies rounding by about the number of squarings (‖A‖ = 120 → 5)
            assert!(close(&got, &expected, 1e-13), "σ = {sigma}, ω = {omega}");
        }
    }

    /// A Jordan block λI + N (N nilpotent, shift): e^{J} = e^λ Σ N^k / k!.
    #[test]
    fn jordan_block_equals_its_closed_form() {
        let n = 5;
        for lambda in [-3.0, 0.0, 0.7, -20.0] {
            let a = Mat::from_fn(n, n, |i, j| {
                if i == j {
                    lambda
                } else if j == i + 1 {
                    1.0
                } else {
                    0.0
                }
            });
            let expected = Mat::from_fn(n, n, |i, j| {
                if j < i {
                    return 0.0;
                }
                let factorial: f64 = (1..=(j - i)).map(|k| k as f64).product();
                f64::exp(lambda) / factorial
            });
            let got = expm(a.as_ref()).unwrap();
            // entries of very different size: compare each relative to itself
            for i in 0..n {
                for j in 0..n {
                    let e = expected[(i, j)];
                    assert!(
                        (got[(i, j)] - e).abs() <= 1e-13 * e.abs() + 1e-300,
                        "λ = {lambda}, ({i}, {j}): {} vs {e}",
                        got[(i, j)]
                    );
                }
            }
        }
    }

    /// A diagonal matrix with huge and tiny entries: e^{d_i} on the diagonal, each to its own
    /// relative precision for the entries that stay representable.
    #[test]
    fn diagonal_with_huge_and_tiny_entries() {
        let d = [-700.0, -30.0, -1e-9, 0.0, 1e-12, 2.5, 300.0];
        let a = Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 });
        let got = expm(a.as_ref()).unwrap();
        for (i, &x) in d.iter().enumerate() {
            let e = x.exp();
            // squarings: ‖A‖₁ = 700 → 8; each squaring doubles the relative error of e^{d/2^s}
            assert!(
                (got[(i, i)] - e).abs() <= 1e-12 * e,
                "e^{x}: {} vs {e}",
                got[(i, i)]
            );
            for j in 0..d.len() {
                if j != i {
                    assert_eq!(got[(i, j)], 0.0);
                }
            }
        }
    }

    #[test]
    fn empty_and_non_finite() {
        assert_eq!(expm(Mat::<f64>::zeros(0, 0).as_ref()).unwrap().nrows(), 0);
        let bad = Mat::from_fn(2, 2, |i, _| if i == 0 { f64::NAN } else { 1.0 });
        assert!(expm(bad.as_ref()).is_err());
        assert!(expm(Mat::<f64>::zeros(2, 3).as_ref()).is_err());
    }
}
