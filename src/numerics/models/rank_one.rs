//! Models with one state per real pole and two per complex pair: every residue is rank one,
//! c bᵀ, as in Karpel's minimum-state form (H(s) = D(sI − R)⁻¹E + …), the fewest states a pole set allows.

use faer::{c64, Mat};

use crate::numerics::models::pole_residue::{PairTerm, PoleResidue, RealTerm};

/// A real stable pole with its rank-one residue c bᵀ.
#[derive(Debug, Clone, PartialEq)]
pub struct RealState {
    pub pole: f64,
    pub c: Vec<f64>,
    pub b: Vec<f64>,
}

/// A complex pole (positive imaginary part) with residue c bᵀ; its conjugate carries c̄ b̄ᵀ.
#[derive(Debug, Clone, PartialEq)]
pub struct PairState {
    pub pole: c64,
    pub c: Vec<c64>,
    pub b: Vec<c64>,
}

/// H(s) = Σ real c bᵀ/(s − p) + Σ pairs [c bᵀ/(s − λ) + c̄ b̄ᵀ/(s − λ̄)] + Σ_q D_q s^q.
#[derive(Debug, Clone, PartialEq)]
pub struct RankOneModel {
    pub reals: Vec<RealState>,
    pub pairs: Vec<PairState>,
    /// D0, D1, … up to the polynomial degree
    pub poly: Vec<Mat<f64>>,
}

impl RankOneModel {
    pub fn n_outputs(&self) -> usize {
        self.poly.first().map_or(0, |d| d.nrows())
    }

    pub fn n_inputs(&self) -> usize {
        self.poly.first().map_or(0, |d| d.ncols())
    }

    pub fn states(&self) -> usize {
        self.reals.len() + 2 * self.pairs.len()
    }

    pub fn degree(&self) -> usize {
        self.poly.len().saturating_sub(1)
    }

    pub fn eval(&self, s: c64) -> Mat<c64> {
        let (n_y, n_u) = (self.n_outputs(), self.n_inputs());
        let mut h = Mat::<c64>::zeros(n_y, n_u);
        let mut power = c64::new(1.0, 0.0);
        for d in &self.poly {
            for l in 0..n_u {
                for i in 0..n_y {
                    h[(i, l)] += power * d[(i, l)];
                }
            }
            power *= s;
        }
        for r in &self.reals {
            let f = 1.0 / (s - r.pole);
            for l in 0..n_u {
                for i in 0..n_y {
                    h[(i, l)] += f * (r.c[i] * r.b[l]);
                }
            }
        }
        for p in &self.pairs {
            let (f, g) = (1.0 / (s - p.pole), 1.0 / (s - p.pole.conj()));
            for l in 0..n_u {
                for i in 0..n_y {
                    let residue = p.c[i] * p.b[l];
                    h[(i, l)] += f * residue + g * residue.conj();
                }
            }
        }
        h
    }

    pub fn response(&self, omegas: &[f64]) -> Vec<Mat<c64>> {
        omegas
            .iter()
            .map(|&w| self.eval(c64::new(0.0, w)))
            .collect()
    }

    /// Hᵀ: the roles of c and b swap, which turns a fit of b into a fit of c.
    pub fn transposed(&self) -> RankOneModel {
        RankOneModel {
            reals: self
                .reals
                .iter()
                .map(|r| RealState {
                    pole: r.pole,
                    c: r.b.clone(),
                    b: r.c.clone(),
                })
                .collect(),
            pairs: self
                .pairs
                .iter()
                .map(|p| PairState {
                    pole: p.pole,
                    c: p.b.clone(),
                    b: p.c.clone(),
                })
                .collect(),
            poly: self.poly.iter().map(|d| d.transpose().to_owned()).collect(),
        }
    }

    /// The same model as pole–residue terms (D1, D2 zero above the degree).
    pub fn to_pole_residue(&self) -> PoleResidue {
        let (n_y, n_u) = (self.n_outputs(), self.n_inputs());
        let poly = |q: usize| {
            self.poly
                .get(q)
                .cloned()
                .unwrap_or_else(|| Mat::zeros(n_y, n_u))
        };
        PoleResidue {
            real_terms: self
                .reals
                .iter()
                .map(|r| RealTerm {
                    pole: r.pole,
                    c: Mat::from_fn(n_y, 1, |i, _| r.c[i]),
                    b: Mat::from_fn(1, n_u, |_, l| r.b[l]),
                })
                .collect(),
            pair_terms: self
                .pairs
                .iter()
                .map(|p| PairTerm {
                    pole: p.pole,
                    c: Mat::from_fn(n_y, 1, |i, _| p.c[i]),
                    b: Mat::from_fn(1, n_u, |_, l| p.b[l]),
                })
                .collect(),
            d0: poly(0),
            d1: poly(1),
            d2: poly(2),
        }
    }
}

/// Transposes every sample.
pub fn transposed_values(values: &[Mat<c64>]) -> Vec<Mat<c64>> {
    values.iter().map(|h| h.transpose().to_owned()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::models::evaluate::Evaluator;

    /// The pole–residue conversion and its Gilbert realization give the response summed here
    /// term by term, and the state count is one per real pole and two per pair.
    #[test]
    fn conversion_keeps_the_response_and_the_state_count() {
        let model = RankOneModel {
            reals: vec![RealState {
                pole: -0.3,
                c: vec![1.0, -2.0],
                b: vec![0.5, 0.25, -1.0],
            }],
            pairs: vec![PairState {
                pole: c64::new(-0.1, 2.0),
                c: vec![c64::new(0.2, 1.0), c64::new(-1.0, 0.5)],
                b: vec![c64::new(1.0, 0.0), c64::new(0.0, -1.0), c64::new(0.3, 0.3)],
            }],
            poly: vec![Mat::from_fn(2, 3, |i, j| (i + 2 * j) as f64)],
        };
        assert_eq!(model.states(), 3);
        let pr = model.to_pole_residue();
        assert_eq!(pr.order(), 3);
        let omegas = [0.0, 0.5, 2.0, 7.0];
        let expected = model.response(&omegas);
        let got = Evaluator::from_pole_residue(&pr)
            .eval_imaginary_axis(&omegas)
            .unwrap();
        for (k, &w) in omegas.iter().enumerate() {
            let s = c64::new(0.0, w);
            let by_hand = |i: usize, l: usize| {
                let pair = &model.pairs[0];
                let r = pair.c[i] * pair.b[l];
                (i + 2 * l) as f64
                    + 1.0 / (s + 0.3) * (model.reals[0].c[i] * model.reals[0].b[l])
                    + r / (s - pair.pole)
                    + r.conj() / (s - pair.pole.conj())
            };
            for i in 0..2 {
                for l in 0..3 {
                    assert!((expected[k][(i, l)] - by_hand(i, l)).norm() < 1e-13);
                    assert!((got[k][(i, l)] - by_hand(i, l)).norm() < 1e-12);
                    let t = model.transposed().eval(s);
                    assert!((t[(l, i)] - by_hand(i, l)).norm() < 1e-13);
                }
            }
        }
    }
}
