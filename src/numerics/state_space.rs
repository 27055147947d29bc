//! Real state-space models H(s) = C (sE − A)⁻¹ B + D + D1 s + D2 s² (API.md conventions), and
//! the Gilbert realization of a pole–residue model (Gilbert 1963, as used in paper 000 §4.1).

use faer::{c64, Mat};

use crate::numerics::ode_form::PoleResidue;

#[derive(Debug, Clone)]
pub struct StateSpace {
    /// None is the identity (ODE form)
    pub e: Option<Mat<f64>>,
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub c: Mat<f64>,
    pub d: Mat<f64>,
    /// None is zero
    pub d1: Option<Mat<f64>>,
    pub d2: Option<Mat<f64>>,
}

impl StateSpace {
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    pub fn n_outputs(&self) -> usize {
        self.c.nrows()
    }

    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }

    pub fn is_descriptor(&self) -> bool {
        self.e.is_some()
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

/// H(s) of a complex matrix pair, shared by evaluators and tests: C X + D + D1 s + D2 s².
pub fn add_polynomial(
    h: &mut Mat<c64>,
    s: c64,
    d: &Mat<f64>,
    d1: Option<&Mat<f64>>,
    d2: Option<&Mat<f64>>,
) {
    for i in 0..h.nrows() {
        for j in 0..h.ncols() {
            let mut z = h[(i, j)] + d[(i, j)];
            if let Some(d1) = d1 {
                z += s * d1[(i, j)];
            }
            if let Some(d2) = d2 {
                z += s * s * d2[(i, j)];
            }
            h[(i, j)] = z;
        }
    }
}
