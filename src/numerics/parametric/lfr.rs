//! The LFR of an LPV model (paper 003, "LFT realization": the generalized Morton method, an SVD
//! of each coefficient of the polynomial system matrix): S(x) = M₁₁ + M₁₂Δ(I − M₂₂Δ)⁻¹M₂₁, Δ = x·I.
//!
//! S(x) = [[A(x), B(x), 0, 0], [C(x), D(x), D1(x), D2(x)]] maps (state, u, su, s²u) to
//! (ẋ, y). Its Chebyshev coefficients (`lpv`) are turned into monomial ones, S(x) = Σⱼ Pⱼxʲ
//! (|x| ≤ 1 on the training range, where the monomial sum loses at most Σⱼ|tᵢⱼ| ≤ (1 + √2)ᵈ
//! roundings of the Chebyshev one). Each Pⱼ, j ≥ 1, of rank rⱼ is factored Pⱼ = RⱼLⱼ by its SVD
//! (Rⱼ = UΣ^½, Lⱼ = Σ^½Vᵀ, singular values at rounding size of S dropped), and xʲLⱼξ is a
//! chain of j blocks of Δ: w₁ = x·Lⱼξ, wₖ = x·wₖ₋₁, Pⱼxʲξ = Rⱼwⱼ. Δ has Σⱼ j·rⱼ rows; M₂₂ is
//! the chains' shifts, nilpotent, so I − M₂₂Δ is invertible at every x.

use faer::prelude::Solve;
use faer::Mat;

use crate::numerics::models::state_space::StateSpace;
use crate::numerics::parametric::lpv::Lpv;
use crate::numerics::Error;

/// S(x) = M₁₁ + M₁₂Δ(I − M₂₂Δ)⁻¹M₂₁ with Δ = x·I, x the LPV model's variable.
#[derive(Debug, Clone)]
pub struct Lfr {
    /// one block per power xʲ with a nonzero coefficient: (j, rⱼ), in the order of Δ's rows
    /// (block j takes j·rⱼ of them, its chain's first rⱼ rows first)
    pub blocks: Vec<(usize, usize)>,
    pub m11: Mat<f64>,
    pub m12: Mat<f64>,
    pub m21: Mat<f64>,
    pub m22: Mat<f64>,
}

impl Lfr {
    /// The size of Δ.
    pub fn delta_size(&self) -> usize {
        self.m22.nrows()
    }

    /// S(x) from the LFR, by a dense solve of (I − M₂₂Δ).
    pub fn evaluate(&self, x: f64) -> Result<Mat<f64>, Error> {
        let size = self.delta_size();
        if size == 0 {
            return Ok(self.m11.clone());
        }
        let loop_matrix = Mat::from_fn(size, size, |i, j| {
            f64::from(u8::from(i == j)) - self.m22[(i, j)] * x
        });
        let solved = loop_matrix.partial_piv_lu().solve(&self.m21);
        let value = &self.m11 + &self.m12 * (solved * faer::Scale(x));
        if value.is_all_finite() {
            Ok(value)
        } else {
            Err(Error::NonFinite("the LFR's evaluation"))
        }
    }
}

/// The system matrix S = [[A, B, 0, 0], [C, D, D1, D2]] of one state space (absent D1, D2 as
/// zero).
pub fn system_matrix(ss: &StateSpace) -> Mat<f64> {
    let (n, p, m) = (ss.order(), ss.n_outputs(), ss.n_inputs());
    Mat::from_fn(n + p, n + 3 * m, |i, j| match (i < n, j) {
        (true, j) if j < n => ss.a[(i, j)],
        (true, j) if j < n + m => ss.b[(i, j - n)],
        (true, _) => 0.0,
        (false, j) if j < n => ss.c[(i - n, j)],
        (false, j) if j < n + m => ss.d[(i - n, j - n)],
        (false, j) if j < n + 2 * m => ss.d1.as_ref().map_or(0.0, |d1| d1[(i - n, j - n - m)]),
        (false, j) => ss.d2.as_ref().map_or(0.0, |d2| d2[(i - n, j - n - 2 * m)]),
    })
}

/// The LFR of an LPV model's system matrix in its variable x.
pub fn lfr(lpv: &Lpv) -> Lfr {
    let chebyshev: Vec<Mat<f64>> = lpv.terms.iter().map(system_matrix).collect();
    let monomial = to_monomials(&chebyshev);
    let (rows, cols) = (monomial[0].nrows(), monomial[0].ncols());
    let scale: f64 = monomial.iter().map(|p| p.norm_l2()).sum();
    let cutoff = f64::EPSILON * rows.max(cols) as f64 * scale;
    let factors: Vec<(usize, Mat<f64>, Mat<f64>)> = monomial
        .iter()
        .enumerate()
        .skip(1)
        .filter_map(|(power, p)| {
            let (right, left) = factored(p, cutoff);
            (right.ncols() > 0).then_some((power, right, left))
        })
        .collect();
    let size: usize = factors.iter().map(|(j, r, _)| j * r.ncols()).sum();
    let mut m12 = Mat::<f64>::zeros(rows, size);
    let mut m21 = Mat::<f64>::zeros(size, cols);
    let mut m22 = Mat::<f64>::zeros(size, size);
    let mut blocks = Vec::with_capacity(factors.len());
    let mut start = 0;
    for (power, right, left) in &factors {
        let rank = right.ncols();
        // z₁ = Lⱼξ, zₖ = wₖ₋₁, and the chain's last output wⱼ feeds Rⱼ
        m21.as_mut()
            .submatrix_mut(start, 0, rank, cols)
            .copy_from(left);
        for k in 1..*power {
            for i in 0..rank {
                m22[(start + k * rank + i, start + (k - 1) * rank + i)] = 1.0;
            }
        }
        m12.as_mut()
            .submatrix_mut(0, start + (power - 1) * rank, rows, rank)
            .copy_from(right);
        blocks.push((*power, rank));
        start += power * rank;
    }
    Lfr {
        blocks,
        m11: monomial[0].clone(),
        m12,
        m21,
        m22,
    }
}

/// Pⱼ of Σᵢ Sᵢ Tᵢ(x) = Σⱼ Pⱼ xʲ, from the coefficient vectors of the recurrence
/// T₀ = 1, T₁ = x, Tᵢ₊₁ = 2x·Tᵢ − Tᵢ₋₁.
fn to_monomials(chebyshev: &[Mat<f64>]) -> Vec<Mat<f64>> {
    let degree = chebyshev.len() - 1;
    let mut t: Vec<Vec<f64>> = vec![vec![1.0]];
    if degree >= 1 {
        t.push(vec![0.0, 1.0]);
    }
    for i in 2..=degree {
        let mut next = vec![0.0; i + 1];
        for (j, c) in t[i - 1].iter().enumerate() {
            next[j + 1] += 2.0 * c;
        }
        for (j, c) in t[i - 2].iter().enumerate() {
            next[j] -= c;
        }
        t.push(next);
    }
    let (rows, cols) = (chebyshev[0].nrows(), chebyshev[0].ncols());
    (0..=degree)
        .map(|j| {
            let mut p = Mat::<f64>::zeros(rows, cols);
            for (s, ti) in chebyshev.iter().zip(&t) {
                if let Some(&c) = ti.get(j).filter(|c| **c != 0.0) {
                    p += s * faer::Scale(c);
                }
            }
            p
        })
        .collect()
}

/// (UΣ^½, Σ^½Vᵀ) over the singular values above `cutoff`.
fn factored(p: &Mat<f64>, cutoff: f64) -> (Mat<f64>, Mat<f64>) {
    let (rows, cols) = (p.nrows(), p.ncols());
    let Ok(svd) = p.thin_svd() else {
        // no SVD: the identity factorization P = P·I is exact, only not minimal
        return (p.clone(), Mat::identity(cols, cols));
    };
    let sigmas = svd.S().column_vector();
    let rank = sigmas.iter().take_while(|&&s| s > cutoff).count();
    let (u, v) = (svd.U(), svd.V());
    let right = Mat::from_fn(rows, rank, |i, k| u[(i, k)] * sigmas[k].sqrt());
    let left = Mat::from_fn(rank, cols, |k, j| v[(j, k)] * sigmas[k].sqrt());
    (right, left)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    fn random(rng: &mut Rng, rows: usize, cols: usize) -> Mat<f64> {
        Mat::from_fn(rows, cols, |_, _| rng.normal())
    }

    /// An LPV model of random coefficient matrices, degree 5, with rank-one T₃ and T₅ terms
    /// and a zero T₄ term.
    fn random_lpv() -> Lpv {
        let mut rng = Rng::new(7);
        let (n, p, m) = (4, 2, 3);
        let terms = (0..=5)
            .map(|i| {
                let mut ss = StateSpace {
                    e: None,
                    a: random(&mut rng, n, n),
                    b: random(&mut rng, n, m),
                    c: random(&mut rng, p, n),
                    d: random(&mut rng, p, m),
                    d1: Some(random(&mut rng, p, m)),
                    d2: None,
                };
                if i == 3 || i == 5 {
                    let (left, right) = (random(&mut rng, n + p, 1), random(&mut rng, 1, n + m));
                    let one = &left * &right;
                    ss.a = one.as_ref().submatrix(0, 0, n, n).to_owned();
                    ss.b = one.as_ref().submatrix(0, n, n, m).to_owned();
                    ss.c = one.as_ref().submatrix(n, 0, p, n).to_owned();
                    ss.d = one.as_ref().submatrix(n, n, p, m).to_owned();
                    ss.d1 = Some(Mat::zeros(p, m));
                }
                if i == 4 {
                    ss.a = Mat::zeros(n, n);
                    ss.b = Mat::zeros(n, m);
                    ss.c = Mat::zeros(p, n);
                    ss.d = Mat::zeros(p, m);
                    ss.d1 = Some(Mat::zeros(p, m));
                }
                ss
            })
            .collect();
        Lpv {
            degree: 5,
            centre: 0.4,
            half_width: 0.3,
            real_modes: n,
            terms,
            local: Vec::new(),
        }
    }

    /// The LFR evaluated by its dense loop solve equals the Chebyshev sum `Lpv::at` at points
    /// of [−1, 1], and its Δ has the sizes the ranks give. With T₅ = 16x⁵ − 20x³ + 5x,
    /// T₄ = 8x⁴ − 8x² + 1, T₃ = 4x³ − 3x: x⁵ comes from the rank-one T₅ term alone (rank 1),
    /// x⁴ from the zero T₄ (absent), x³ from T₃ and T₅ (rank 2), x² from T₂ (rank 6, the rows
    /// of S) and x from T₁, T₃, T₅ (rank 6): Δ has 6·1 + 6·2 + 2·3 + 1·5 = 29 rows.
    #[test]
    fn the_lfr_reproduces_the_polynomial_matrices() {
        let lpv = random_lpv();
        let lfr = lfr(&lpv);
        assert_eq!(lfr.blocks, vec![(1, 6), (2, 6), (3, 2), (5, 1)]);
        assert_eq!(lfr.delta_size(), 29);
        for x in [-1.0, -0.37, 0.0, 0.5, 1.0] {
            let direct = system_matrix(&lpv.at(lpv.centre + lpv.half_width * x));
            let from_lfr = lfr.evaluate(x).unwrap();
            let error = (&direct - &from_lfr).norm_max();
            assert!(error < 1e-11 * direct.norm_max(), "x = {x}: {error:e}");
        }
    }

    /// A coefficient of rank one takes a chain of rank-one blocks: S(x) = P₀ + x²·rvᵀ has
    /// Δ of size 2 and reproduces P₀ + x² rvᵀ exactly.
    #[test]
    fn a_rank_one_term_takes_one_row_per_power() {
        let mut rng = Rng::new(3);
        let (n, p, m) = (2, 1, 1);
        let r = random(&mut rng, n + p, 1);
        // the state rows of S are zero in the columns of s·u and s²·u: vᵀ zero there keeps
        // rvᵀ of rank one and a valid system matrix
        let mut v = random(&mut rng, 1, n + 3 * m);
        for j in n + m..n + 3 * m {
            v[(0, j)] = 0.0;
        }
        let zero = |rows, cols| Mat::<f64>::zeros(rows, cols);
        let split = |s: &Mat<f64>| StateSpace {
            e: None,
            a: s.as_ref().submatrix(0, 0, n, n).to_owned(),
            b: s.as_ref().submatrix(0, n, n, m).to_owned(),
            c: s.as_ref().submatrix(n, 0, p, n).to_owned(),
            d: s.as_ref().submatrix(n, n, p, m).to_owned(),
            d1: Some(s.as_ref().submatrix(n, n + m, p, m).to_owned()),
            d2: Some(s.as_ref().submatrix(n, n + 2 * m, p, m).to_owned()),
        };
        // x² = (T₀ + T₂)/2
        let mut base = random(&mut rng, n + p, n + 3 * m);
        for i in 0..n {
            for j in n + m..n + 3 * m {
                base[(i, j)] = 0.0;
            }
        }
        let rank_one = &r * &v;
        let half = &rank_one * faer::Scale(0.5);
        let lpv = Lpv {
            degree: 2,
            centre: 0.0,
            half_width: 1.0,
            real_modes: n,
            terms: vec![
                split(&(&base + &half)),
                split(&zero(n + p, n + 3 * m)),
                split(&half),
            ],
            local: Vec::new(),
        };
        let lfr = lfr(&lpv);
        assert_eq!(lfr.blocks, vec![(2, 1)]);
        for x in [-0.8, 0.3, 1.0] {
            let expected = &base + &rank_one * faer::Scale(x * x);
            let error = (&expected - &lfr.evaluate(x).unwrap()).norm_max();
            assert!(error < 1e-14 * expected.norm_max(), "{error:e}");
        }
    }
}
