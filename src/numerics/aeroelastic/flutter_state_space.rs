//! Flutter by the eigenvalues of the aeroelastic state space A(V) (paper 000 eq. 2): true
//! damping at every velocity without iteration (the p-L idea of Quero et al. 2021, cited by
//! paper 000 §2). A descriptor aerodynamic model gives a pencil (A(V), E), whose finite
//! eigenvalues are taken, with eigenvectors by inverse iteration.

use faer::{c64, Mat};

use super::assembly::aeroelastic_state_space;
use super::root_tracking::{assign, upper_roots, Root, RootSolver};
use super::{Flight, Structure};
use crate::numerics::linalg::eigen::finite_generalized_eigenvalues;
use crate::numerics::linalg::solve::{solve_complex, to_complex};
use crate::numerics::models::evaluate::direct_eval;
use crate::numerics::{Error, StateSpace};

/// |Im p| ≤ this·|p| is a real root: the eigenvalue solver's relative rounding, with margin.
pub const REAL_ROOT_LEVEL: f64 = 1e-9;

pub struct StateSpaceFlutter<'a> {
    pub structure: &'a Structure,
    /// in reduced time
    pub aero: &'a StateSpace,
    pub reference_length: f64,
}

impl StateSpaceFlutter<'_> {
    fn system(&self, velocity: f64, pressure: f64) -> Result<StateSpace, Error> {
        let flight = Flight {
            reference_length: self.reference_length,
            density: 2.0 * pressure / (velocity * velocity),
            velocity,
        };
        aeroelastic_state_space(self.structure, self.aero, flight)
    }

    /// Every root with Im p ≥ 0 and its eigenvector.
    pub fn all_roots(&self, velocity: f64, pressure: f64) -> Result<Vec<Root>, Error> {
        let system = self.system(velocity, pressure)?;
        match &system.e {
            None => standard_roots(&system.a),
            Some(e) => pencil_roots(&system.a, e),
        }
    }
}

fn floor(values: &[c64]) -> f64 {
    REAL_ROOT_LEVEL * values.iter().map(|p| p.norm()).fold(0.0, f64::max)
}

fn standard_roots(a: &Mat<f64>) -> Result<Vec<Root>, Error> {
    let eigen = a
        .eigen()
        .map_err(|_| Error::NoConvergence("eigenvalues of the aeroelastic state space"))?;
    let values: Vec<c64> = (0..a.nrows()).map(|k| eigen.S()[k]).collect();
    if values
        .iter()
        .any(|p| !(p.re.is_finite() && p.im.is_finite()))
    {
        return Err(Error::NoConvergence(
            "eigenvalues of the aeroelastic state space",
        ));
    }
    Ok(upper_roots(&values, eigen.U(), floor(&values)))
}

/// Finite eigenvalues of (A, E); the eigenvector of each by two steps of inverse iteration
/// from a fixed start at a shift one part in 10⁸ off the eigenvalue (so the solve is regular).
fn pencil_roots(a: &Mat<f64>, e: &Mat<f64>) -> Result<Vec<Root>, Error> {
    let values = finite_generalized_eigenvalues(a.as_ref(), e.as_ref())?;
    let level = floor(&values);
    let n = a.nrows();
    let (a_c, e_c) = (to_complex(a.as_ref()), to_complex(e.as_ref()));
    let mut roots = Vec::new();
    for p in values.iter().filter(|p| p.im >= -level) {
        let shift = *p + c64::new(1e-8, 1e-8) * (p.norm() + 1.0);
        let pencil = &a_c - &e_c * faer::Scale(shift);
        let mut x = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(1.0 + (i as f64).sin(), 0.5));
        for _ in 0..2 {
            let rhs = &e_c * &x;
            x = solve_complex(pencil.as_ref(), rhs.as_ref()).ok_or(Error::NoConvergence(
                "eigenvectors of the aeroelastic pencil",
            ))?;
            let norm = x.norm_l2();
            x = &x * faer::Scale(c64::new(1.0 / norm, 0.0));
        }
        roots.push(Root {
            p: if p.im.abs() <= level {
                c64::new(p.re, 0.0)
            } else {
                *p
            },
            vector: (0..n).map(|i| x[(i, 0)]).collect(),
        });
    }
    Ok(roots)
}

impl RootSolver for StateSpaceFlutter<'_> {
    fn n_modes(&self) -> usize {
        self.structure.size()
    }

    /// At q = 0 the state matrix is block lower triangular: a structural root p with shape φ
    /// has the eigenvector [φ, pφ, (pE_a − A_a·V/b)⁻¹B_s φ].
    fn vacuum_roots(&self, velocity: f64) -> Result<Vec<Root>, Error> {
        let n_s = self.structure.size();
        let n_a = self.aero.order();
        let inv_tau = velocity / self.reference_length;
        let b_s = to_complex(self.aero.b.as_ref().submatrix(0, 0, n_a, n_s));
        self.structure
            .vacuum_modes()?
            .into_iter()
            .map(|mode| {
                let pencil = Mat::<c64>::from_fn(n_a, n_a, |i, j| {
                    let e = self
                        .aero
                        .e
                        .as_ref()
                        .map_or((i == j) as u8 as f64, |e| e[(i, j)]);
                    mode.p * e - c64::new(self.aero.a[(i, j)] * inv_tau, 0.0)
                });
                let phi = Mat::<c64>::from_fn(n_s, 1, |i, _| mode.shape[i]);
                let x_a = solve_complex(pencil.as_ref(), (&b_s * &phi).as_ref()).ok_or(
                    Error::InvalidModel(
                        "an aerodynamic pole coincides with a structural root in vacuo".into(),
                    ),
                )?;
                let mut vector = mode.shape.clone();
                vector.extend(mode.shape.iter().map(|z| mode.p * z));
                vector.extend((0..n_a).map(|i| x_a[(i, 0)]));
                Ok(Root { p: mode.p, vector })
            })
            .collect()
    }

    fn solve(&self, velocity: f64, pressure: f64, previous: &[Root]) -> Result<Vec<Root>, Error> {
        let candidates = self.all_roots(velocity, pressure)?;
        Ok(assign(previous, &candidates).0)
    }

    fn static_forces(&self) -> Result<Mat<f64>, Error> {
        let n_s = self.structure.size();
        let h0 = direct_eval(self.aero, c64::new(0.0, 0.0)).ok_or_else(|| {
            Error::InvalidModel("the aerodynamic model has a pole at s = 0".into())
        })?;
        Ok(Mat::from_fn(n_s, n_s, |i, j| {
            self.structure.output_scale[i] * h0[(i, j)].re
        }))
    }
}
