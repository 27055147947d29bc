//! NASTRAN's p-k method (Hassig 1971, paper 001 §II ref. 43): for each mode at each velocity,
//! iterate on the reduced frequency k = Im(p)·b/V until the root p of
//! [M p² + (C − q(b/V)·Im Q(ik)/k) p + (K − q·Re Q(ik))] u = 0 reproduces the k at which the
//! generalized forces Q were taken. Q comes from the sampled data (spline in k, see
//! k_interpolation.rs) or, for a model, from its exact response at s̄ = ik.

use std::cell::Cell;

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

use super::flutter_state_space::REAL_ROOT_LEVEL;
use super::k_interpolation::SampledForces;
use super::root_tracking::{assign, mac, upper_roots, Root, RootSolver};
use super::Structure;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::Error;

/// Largest number of k-iterations per mode and velocity; a mode that has not converged by
/// then keeps its last root and is reported in the analysis' warnings.
pub const MAX_ITERATIONS: usize = 200;

/// Where Q(ik) (the first n_s × n_s block, output scale applied) comes from.
pub enum Forces {
    Sampled(SampledForces),
    Model {
        evaluator: Evaluator,
        n_s: usize,
        row_scale: Vec<f64>,
    },
}

impl Forces {
    fn at(&self, k: f64) -> Result<Mat<c64>, Error> {
        match self {
            Forces::Sampled(s) => Ok(s.at(k)),
            Forces::Model {
                evaluator,
                n_s,
                row_scale,
            } => {
                let h = evaluator.eval(c64::new(0.0, k))?;
                Ok(Mat::from_fn(*n_s, *n_s, |i, j| h[(i, j)] * row_scale[i]))
            }
        }
    }

    /// The k below which Im Q(ik)/k is taken at this k instead (its limit, the aerodynamic
    /// damping of a real root): the smallest positive sample, or 10⁻⁶ for a model.
    fn k_floor(&self) -> f64 {
        match self {
            Forces::Sampled(s) => s.smallest_positive(),
            Forces::Model { .. } => 1e-6,
        }
    }
}

pub struct PkFlutter<'a> {
    pub structure: &'a Structure,
    pub forces: Forces,
    pub reference_length: f64,
    /// convergence: |Δk| ≤ tolerance·max(k, k_floor)
    pub tolerance: f64,
    /// how many (mode, velocity) iterations stopped at MAX_ITERATIONS
    pub unconverged: Cell<usize>,
}

impl PkFlutter<'_> {
    /// The 2n_s roots of the first-order form of the flutter equation at fixed k.
    fn roots_at(&self, velocity: f64, pressure: f64, k: f64) -> Result<Vec<Root>, Error> {
        let s = self.structure;
        let n = s.size();
        let q = self.forces.at(k)?;
        // below the floor, Im Q(ik)/k is its value at the floor (its limit for k → 0 is the
        // aerodynamic damping of a real root; 0/0 at k = 0 itself)
        let floor = self.forces.k_floor();
        let q_damping = if k < floor {
            self.forces.at(floor)?
        } else {
            q.clone()
        };
        let damping_k = k.max(floor);
        let tau = self.reference_length / velocity;
        let k_bar = Mat::from_fn(n, n, |i, j| s.stiffness[(i, j)] - pressure * q[(i, j)].re);
        let c_bar = Mat::from_fn(n, n, |i, j| {
            s.damping[(i, j)] - pressure * tau * q_damping[(i, j)].im / damping_k
        });
        let lu = s.mass.full_piv_lu();
        let (mk, mc) = (lu.solve(&k_bar), lu.solve(&c_bar));
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => 0.0,
            (true, false) => (j - n == i) as u8 as f64,
            (false, true) => -mk[(i - n, j)],
            (false, false) => -mc[(i - n, j - n)],
        });
        let eigen = a
            .eigen()
            .map_err(|_| Error::NoConvergence("eigenvalues of the p-k flutter matrix"))?;
        let values: Vec<c64> = (0..2 * n).map(|m| eigen.S()[m]).collect();
        if values
            .iter()
            .any(|p| !(p.re.is_finite() && p.im.is_finite()))
        {
            return Err(Error::NoConvergence(
                "eigenvalues of the p-k flutter matrix",
            ));
        }
        let level = REAL_ROOT_LEVEL * values.iter().map(|p| p.norm()).fold(0.0, f64::max);
        Ok(upper_roots(&values, eigen.U(), level))
    }

    /// Mode `mode`'s p-k root at this velocity. At each k the candidates are assigned to all
    /// modes at once, one candidate per mode (the other modes by their previous roots), and
    /// the mode takes its own: the roots of the fixed-k problem are the branches of all the
    /// modes, and a mode choosing alone may take another's, as both modes of a coalescence
    /// do when the two roots after it differ only in damping.
    fn converge_mode(
        &self,
        velocity: f64,
        pressure: f64,
        previous: &[Root],
        mode: usize,
    ) -> Result<Root, Error> {
        let b_over_v = self.reference_length / velocity;
        let floor = self.forces.k_floor();
        let mut k = previous[mode].p.im.abs() * b_over_v;
        let mut references = previous.to_vec();
        // (k, g(k) − k) of the last step: the fixed point k = g(k) = Im p(k)·b/V is found by
        // secant steps on g(k) − k, which converge where the plain iteration k ← g(k)
        // oscillates (|g'| ≥ 1, as for lightly damped modes at high dynamic pressure)
        let mut last: Option<(f64, f64)> = None;
        for _ in 0..MAX_ITERATIONS {
            let candidates = self.roots_at(velocity, pressure, k)?;
            if candidates.is_empty() {
                return Err(Error::NoConvergence("p-k iteration"));
            }
            let best = own_candidate(&references, &candidates, mode);
            let g = best.p.im.abs() * b_over_v;
            let residual = g - k;
            let done = residual.abs() <= self.tolerance * g.max(floor);
            references[mode] = best;
            if done {
                return Ok(references.swap_remove(mode));
            }
            let next = secant_step(k, residual, last).unwrap_or(g);
            last = Some((k, residual));
            k = next;
        }
        self.unconverged.set(self.unconverged.get() + 1);
        Ok(references.swap_remove(mode))
    }
}

/// The secant step on r(k) = g(k) − k from the last two iterates, when it is a reduced
/// frequency (finite, ≥ 0); None: take the plain step k ← g(k).
fn secant_step(k: f64, residual: f64, last: Option<(f64, f64)>) -> Option<f64> {
    let (k0, r0) = last?;
    let slope = (residual - r0) / (k - k0);
    let next = k - residual / slope;
    (next.is_finite() && next >= 0.0).then_some(next)
}

/// The candidate the one-to-one assignment by correlation gives `mode`; the best correlated
/// candidate when there are fewer candidates than modes.
fn own_candidate(references: &[Root], candidates: &[Root], mode: usize) -> Root {
    let (assigned, _) = assign(references, candidates);
    let own = &assigned[mode];
    let is_candidate = candidates
        .iter()
        .any(|c| c.p == own.p && c.vector == own.vector);
    if is_candidate {
        return own.clone();
    }
    let reference = &references[mode].vector;
    candidates
        .iter()
        .max_by(|x, y| mac(reference, &x.vector).total_cmp(&mac(reference, &y.vector)))
        .cloned()
        .unwrap_or_else(|| own.clone())
}

impl RootSolver for PkFlutter<'_> {
    fn n_modes(&self) -> usize {
        self.structure.size()
    }

    fn vacuum_roots(&self, _velocity: f64) -> Result<Vec<Root>, Error> {
        Ok(self
            .structure
            .vacuum_modes()?
            .into_iter()
            .map(|mode| {
                let mut vector = mode.shape.clone();
                vector.extend(mode.shape.iter().map(|z| mode.p * z));
                Root { p: mode.p, vector }
            })
            .collect())
    }

    fn solve(&self, velocity: f64, pressure: f64, previous: &[Root]) -> Result<Vec<Root>, Error> {
        (0..previous.len())
            .map(|mode| self.converge_mode(velocity, pressure, previous, mode))
            .collect()
    }

    fn static_forces(&self) -> Result<Mat<f64>, Error> {
        let q = self.forces.at(0.0)?;
        Ok(Mat::from_fn(q.nrows(), q.ncols(), |i, j| q[(i, j)].re))
    }
}
