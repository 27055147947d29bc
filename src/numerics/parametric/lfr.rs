//! The LFR of an LPV model (paper 003, "LFT realization": the generalized Morton method, an SVD
//! of each coefficient of the polynomial system matrix): S(x) = M₁₁ + M₁₂Δ(I − M₂₂Δ)⁻¹M₂₁, Δ = x·I.
//!
//! S(x) = [[A(x), B(x), 0, 0], [C(x), D(x), D1(x), D2(x)]] maps (state, u, su, s²u) to
//! (ẋ, y). Its Chebyshev coefficients (`lpv`) are turned into monomial ones, S(x) = Σⱼ Pⱼxʲ
//! (|x| ≤ 1 on the training range, where the monomial sum loses at most Σⱼ|tᵢⱼ| ≤ (1 + √2)ᵈ
//! roundings of the Chebyshev one). Each Pⱼ, j ≥ 1, of rank rⱼ is factored Pⱼ = RⱼLⱼ by its SVD
//! (Rⱼ = UΣ^½, Lⱼ = Σ^½Vᵀ, singular values at rounding size of S dropped), and xʲLⱼξ is a
//! chain of j blocks of Δ: w₁ = x·Lⱼξ, wₖ = x·wₖ₋₁, Pⱼxʲξ = Rⱼwⱼ. Δ has Σⱼ j·rⱼ rows.
//! Where the coefficients have nearly full rank that grows as d² while one chain shared by
//! every power — wₖ = xᵏξ, S(x)ξ = P₀ξ + Σₖ Pₖwₖ, the Horner-like form — takes d·c rows, c the
//! smaller of S's two sizes (the chain runs on S's columns, or on its rows through the
//! transposed LFR): the smaller of the two is returned. Either way M₂₂ is the chains' shifts,
//! strictly lower triangular, so I − M₂₂Δ is invertible at every x.

use faer::prelude::Solve;
use faer::Mat;

use crate::numerics::models::state_space::StateSpace;
use crate::numerics::parametric::lpv::Lpv;
use crate::numerics::Error;

/// S(x) = M₁₁ + M₁₂Δ(I − M₂₂Δ)⁻¹M₂₁ with Δ = x·I, x the LPV model's variable.
#[derive(Debug, Clone)]
pub struct Lfr {
    /// Δ's chains in the order of its rows: (length, size), each taking length·size rows,
    /// `length` blocks x·I of `size` rows, each block's input the previous block's output
    pub chains: Vec<(usize, usize)>,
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

/// The LFR of an LPV model's system matrix in its variable x: the generalized Morton form
/// or the shared chain, whichever has the smaller Δ.
pub fn lfr(lpv: &Lpv) -> Lfr {
    let chebyshev: Vec<Mat<f64>> = lpv.terms.iter().map(system_matrix).collect();
    let monomial = to_monomials(&chebyshev);
    let (rows, cols) = (monomial[0].nrows(), monomial[0].ncols());
    let scale: f64 = monomial.iter().map(|p| p.norm_l2()).sum();
    let cutoff = f64::EPSILON * rows.max(cols) as f64 * scale;
    let morton = morton(&monomial, cutoff);
    let highest = (1..monomial.len())
        .rev()
        .find(|&j| monomial[j].norm_l2() > cutoff)
        .unwrap_or(0);
    if highest * rows.min(cols) < morton.delta_size() {
        shared_chain(&monomial[..=highest])
    } else {
        morton
    }
}

/// Paper 003's generalized Morton form: per power j a chain of j blocks of the rank of Pⱼ.
fn morton(monomial: &[Mat<f64>], cutoff: f64) -> Lfr {
    let (rows, cols) = (monomial[0].nrows(), monomial[0].ncols());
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
    let mut chains = Vec::with_capacity(factors.len());
    let mut start = 0;
    for (power, right, left) in &factors {
        let rank = right.ncols();
        // z₁ = Lⱼξ, zₖ = wₖ₋₁, and the chain's last output wⱼ feeds Rⱼ
        m21.as_mut()
            .submatrix_mut(start, 0, rank, cols)
            .copy_from(left);
        shift(&mut m22, start, *power, rank);
        m12.as_mut()
            .submatrix_mut(0, start + (power - 1) * rank, rows, rank)
            .copy_from(right);
        chains.push((*power, rank));
        start += power * rank;
    }
    Lfr {
        chains,
        m11: monomial[0].clone(),
        m12,
        m21,
        m22,
    }
}

/// Block k of a chain at row `start` takes block k − 1's output: M₂₂'s sub-diagonal identities.
fn shift(m22: &mut Mat<f64>, start: usize, length: usize, size: usize) {
    for k in 1..length {
        for i in 0..size {
            m22[(start + k * size + i, start + (k - 1) * size + i)] = 1.0;
        }
    }
}

/// One chain for every power: w₁ = xξ, wₖ = x·wₖ₋₁ = xᵏξ, S(x)ξ = P₀ξ + Σₖ Pₖwₖ — on S's
/// columns, or, when S has fewer rows, on the rows of Sᵀ = Σ Pₖᵀxᵏ and transposed back.
fn shared_chain(monomial: &[Mat<f64>]) -> Lfr {
    let (rows, cols) = (monomial[0].nrows(), monomial[0].ncols());
    if rows < cols {
        let transposed: Vec<Mat<f64>> = monomial.iter().map(|p| p.transpose().to_owned()).collect();
        return transposed_lfr(&shared_chain(&transposed));
    }
    let degree = monomial.len() - 1;
    let size = degree * cols;
    let mut m12 = Mat::<f64>::zeros(rows, size);
    for (k, p) in monomial.iter().enumerate().skip(1) {
        m12.as_mut()
            .submatrix_mut(0, (k - 1) * cols, rows, cols)
            .copy_from(p);
    }
    let m21 = Mat::from_fn(size, cols, |i, j| f64::from(u8::from(i == j)));
    let mut m22 = Mat::<f64>::zeros(size, size);
    shift(&mut m22, 0, degree, cols);
    Lfr {
        chains: vec![(degree, cols)],
        m11: monomial[0].clone(),
        m12,
        m21,
        m22,
    }
}

/// The LFR of Sᵀ from that of S: with Δ = x·I, Sᵀ = M₁₁ᵀ + M₂₁ᵀΔ(I − M₂₂ᵀΔ)⁻¹M₁₂ᵀ, and Δ's rows
/// reversed (J, the reversal) so that J·M₂₂ᵀ·J stays strictly lower triangular.
fn transposed_lfr(lfr: &Lfr) -> Lfr {
    let size = lfr.delta_size();
    let reversed = |i: usize| size - 1 - i;
    Lfr {
        chains: lfr.chains.iter().rev().copied().collect(),
        m11: lfr.m11.transpose().to_owned(),
        m12: Mat::from_fn(lfr.m21.ncols(), size, |i, k| lfr.m21[(reversed(k), i)]),
        m21: Mat::from_fn(size, lfr.m12.nrows(), |k, j| lfr.m12[(j, reversed(k))]),
        m22: Mat::from_fn(size, size, |i, k| lfr.m22[(reversed(k), reversed(i))]),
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
    /// of S) and x from T₁, T₃, T₅ (rank 6): Δ has 6·1 + 6·2 + 2·3 + 1·5 = 29 rows, one fewer
    /// than the shared chain's 5·6.
    #[test]
    fn the_lfr_reproduces_the_polynomial_matrices() {
        let lpv = random_lpv();
        let lfr = lfr(&lpv);
        assert_eq!(lfr.chains, vec![(1, 6), (2, 6), (3, 2), (5, 1)]);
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
        assert_eq!(lfr.chains, vec![(2, 1)]);
        for x in [-0.8, 0.3, 1.0] {
            let expected = &base + &rank_one * faer::Scale(x * x);
            let error = (&expected - &lfr.evaluate(x).unwrap()).norm_max();
            assert!(error < 1e-14 * expected.norm_max(), "{error:e}");
        }
    }

    /// Full-rank coefficients: the Morton form of degree 3 would take (1 + 2 + 3)·6 = 36 rows
    /// of Δ, the shared chain on the 6 rows of S (fewer than its 13 columns: the transposed
    /// construction) 3·6 = 18; M₂₂ strictly lower triangular, and the Chebyshev sum reproduced.
    #[test]
    fn full_rank_coefficients_share_one_chain() {
        let mut lpv = random_lpv();
        lpv.terms.truncate(4);
        lpv.degree = 3;
        let lfr = lfr(&lpv);
        assert_eq!(lfr.chains, vec![(3, 6)]);
        assert_eq!(lfr.delta_size(), 18);
        for i in 0..18 {
            for k in i..18 {
                assert_eq!(lfr.m22[(i, k)], 0.0, "M22[{i}][{k}]");
            }
        }
        for x in [-1.0, -0.2, 0.7, 1.0] {
            let direct = system_matrix(&lpv.at(lpv.centre + lpv.half_width * x));
            let error = (&direct - &lfr.evaluate(x).unwrap()).norm_max();
            assert!(error < 1e-12 * direct.norm_max(), "x = {x}: {error:e}");
        }
    }

    /// The shared chain on the columns (more rows than columns): Σₖ Pₖxᵏ of random Pₖ.
    #[test]
    fn the_shared_chain_runs_on_the_smaller_side() {
        let mut rng = Rng::new(11);
        for (rows, cols) in [(7, 3), (3, 7)] {
            let monomial: Vec<Mat<f64>> = (0..4).map(|_| random(&mut rng, rows, cols)).collect();
            let lfr = shared_chain(&monomial);
            assert_eq!(lfr.chains, vec![(3, rows.min(cols))]);
            for x in [-0.9f64, 0.4] {
                let mut direct = Mat::<f64>::zeros(rows, cols);
                for (k, p) in monomial.iter().enumerate() {
                    direct += p * faer::Scale(x.powi(k as i32));
                }
                let error = (&direct - &lfr.evaluate(x).unwrap()).norm_max();
                assert!(
                    error < 1e-13 * direct.norm_max(),
                    "{rows}×{cols}, x = {x}: {error:e}"
                );
            }
        }
    }
}
