//! Pole–residue models H(s) = Σ residues/(s − p) + D0 + D1 s + D2 s² and their Gilbert
//! realization (Gilbert 1963, as used in paper 000 §4.1 and paper 002 §3.1).

use faer::{c64, Mat};

use crate::numerics::models::state_space::StateSpace;

/// H(s) = Σ real terms cᵣbᵣ/(s − pᵣ) + Σ pairs [c b/(s − p) + c̄ b̄/(s − p̄)] + D0 + D1 s + D2 s².
#[derive(Debug, Clone)]
pub struct PoleResidue {
    pub real_terms: Vec<RealTerm>,
    pub pair_terms: Vec<PairTerm>,
    pub d0: Mat<f64>,
    pub d1: Mat<f64>,
    pub d2: Mat<f64>,
}

#[derive(Debug, Clone)]
pub struct RealTerm {
    pub pole: f64,
    pub c: Mat<f64>,
    pub b: Mat<f64>,
}

#[derive(Debug, Clone)]
pub struct PairTerm {
    /// the pole with positive imaginary part
    pub pole: c64,
    pub c: Mat<c64>,
    pub b: Mat<c64>,
}

impl PoleResidue {
    /// The same model in the variable s = scale·x (the fit ran in x = s/scale).
    pub fn rescaled(mut self, scale: f64) -> Self {
        for t in &mut self.real_terms {
            t.pole *= scale;
            t.b = &t.b * faer::Scale(scale);
        }
        for t in &mut self.pair_terms {
            t.pole *= scale;
            t.b = &t.b * faer::Scale(c64::new(scale, 0.0));
        }
        self.d1 = &self.d1 * faer::Scale(1.0 / scale);
        self.d2 = &self.d2 * faer::Scale(1.0 / (scale * scale));
        self
    }

    pub fn order(&self) -> usize {
        self.real_terms.iter().map(|t| t.c.ncols()).sum::<usize>()
            + self
                .pair_terms
                .iter()
                .map(|t| 2 * t.c.ncols())
                .sum::<usize>()
    }

    /// All poles of the realization, with multiplicity (one per state).
    pub fn poles(&self) -> Vec<c64> {
        let mut poles = Vec::with_capacity(self.order());
        for t in &self.real_terms {
            poles.extend(std::iter::repeat_n(c64::new(t.pole, 0.0), t.c.ncols()));
        }
        for t in &self.pair_terms {
            for _ in 0..t.c.ncols() {
                poles.push(t.pole);
                poles.push(t.pole.conj());
            }
        }
        poles
    }
}

impl PoleResidue {
    /// Block-diagonal real realization: a real pole gives ρ states with A = p·I; a pair
    /// p = σ + iω with factors (c, b) gives 2ρ states, A = [[σI, −ωI], [ωI, σI]],
    /// B = √2 [Re b; Im b], C = √2 [Re c, −Im c].
    pub fn to_state_space(&self) -> StateSpace {
        let n = self.order();
        let n_y = self.d0.nrows();
        let n_u = self.d0.ncols();
        let mut a = Mat::<f64>::zeros(n, n);
        let mut b = Mat::<f64>::zeros(n, n_u);
        let mut c = Mat::<f64>::zeros(n_y, n);
        let mut next = 0;
        for term in &self.real_terms {
            let rho = term.c.ncols();
            for k in 0..rho {
                a[(next + k, next + k)] = term.pole;
            }
            b.submatrix_mut(next, 0, rho, n_u).copy_from(&term.b);
            c.submatrix_mut(0, next, n_y, rho).copy_from(&term.c);
            next += rho;
        }
        let sqrt2 = std::f64::consts::SQRT_2;
        for term in &self.pair_terms {
            let rho = term.c.ncols();
            let (sigma, omega) = (term.pole.re, term.pole.im);
            for k in 0..rho {
                let (x1, x2) = (next + k, next + rho + k);
                a[(x1, x1)] = sigma;
                a[(x2, x2)] = sigma;
                a[(x1, x2)] = -omega;
                a[(x2, x1)] = omega;
                for j in 0..n_u {
                    b[(x1, j)] = sqrt2 * term.b[(k, j)].re;
                    b[(x2, j)] = sqrt2 * term.b[(k, j)].im;
                }
                for i in 0..n_y {
                    c[(i, x1)] = sqrt2 * term.c[(i, k)].re;
                    c[(i, x2)] = -sqrt2 * term.c[(i, k)].im;
                }
            }
            next += 2 * rho;
        }
        StateSpace {
            e: None,
            a,
            b,
            c,
            d: self.d0.clone(),
            d1: Some(self.d1.clone()),
            d2: Some(self.d2.clone()),
        }
    }
}
