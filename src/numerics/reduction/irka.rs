//! IRKA by ISTIA, the iterative SVD–tangential interpolation algorithm (paper 003 Box 1, steps
//! 1–12; the H2 metric of paper 003 §"quality"): V from (σᵢI − A)⁻¹ B b̂ᵢ, W = Q V (VᵀQV)⁻¹.
//!
//! Why ISTIA rather than the two-sided IRKA/ITIA: W = Q V (Q the observability Gramian) makes
//! Q̂ = VᵀQV a Lyapunov certificate of the reduced model — Âᵀ Q̂ + Q̂ Â = −ĈᵀĈ — so every
//! iterate is stable (paper 003: "preserving stability at each step"), where two-sided IRKA's
//! iterates are not, a priori, on lightly damped structural models. The price is that only the
//! right tangential half of the H2 optimality conditions is enforced at the fixed point.
//!
//! Real arithmetic: with Â = X Λ X⁻¹, σ = −λ(Â) and the directions [b̂₁ … b̂_r] = (X⁻¹B̂)ᵀ
//! (steps 6–8), the columns (σᵢI − A)⁻¹ B b̂ᵢ span the same space as the real solution of the
//! Sylvester equation A V + V Âᵀ + B B̂ᵀ = 0 (V·Xᵀ is that solution), so no complex solve and
//! no eigenvectors are needed; conjugate shifts stay paired by construction. V is the cross
//! Gramian of G_s and Ĝ, which also gives Ĝ's H2 error with the Gramians (error_norms.rs).
//!
//! Start: balanced truncation (its poles mirrored are the first shifts, its B̂ the first
//! directions), the usual well-performing start; its error is the first "best". An iterate
//! replaces the best only when stable (Re λ < −margin) and better, so the returned error is at
//! most balanced truncation's; `converged` says honestly whether the shifts stopped moving
//! (relative change ≤ tolerance), whichever iterate was returned.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

use crate::numerics::linalg::lyapunov::solve_lyapunov;
use crate::numerics::linalg::matrix_log::band_resolvent_integral;
use crate::numerics::linalg::schur::{real_schur, RealSchur};
use crate::numerics::linalg::svd::orthonormal_columns;
use crate::numerics::linalg::sylvester::solve_sylvester_with_schur;
use crate::numerics::monitor::{begin_stage, checkpoint, Monitor};
use crate::numerics::reduction::balanced_truncation::Truncated;
use crate::numerics::reduction::decomposition::StrictlyProper;
use crate::numerics::reduction::error_norms::squared_error_from_gramians;
use crate::numerics::Error;

/// What an iteration returns.
#[derive(Debug, Clone)]
pub struct Iterated {
    pub reduced: StrictlyProper,
    /// projections computed
    pub iterations: usize,
    /// the shifts moved by at most the tolerance (relatively) in the last iteration
    pub converged: bool,
    /// the iteration whose model is returned (0: the start)
    pub returned_iteration: usize,
}

/// One fixed-point iteration's data: the stable part, its Schur form (A itself, Q = I), its
/// controllability Gramian P, the Gramian G of the left projection W = G V (VᵀGV)⁻¹, and for a
/// band the resolvent integral S_Ω(A) and the band (in the scaled variable).
pub struct Iteration<'a> {
    pub full: &'a StrictlyProper,
    pub schur: &'a RealSchur,
    pub controllability: &'a Mat<f64>,
    pub left_gramian: &'a Mat<f64>,
    pub band: Option<(&'a Mat<f64>, (f64, f64))>,
    /// Re λ < −margin counts as stable (the decomposition's margin)
    pub margin: f64,
    pub max_iterations: usize,
    pub tolerance: f64,
}

/// ISTIA on the stable part from balanced truncation's reduced model.
pub fn irka(
    full: &StrictlyProper,
    schur: &RealSchur,
    truncated: &Truncated,
    margin: f64,
    max_iterations: usize,
    tolerance: f64,
    monitor: &dyn Monitor,
) -> Result<Iterated, Error> {
    let z = &truncated.controllability;
    let l = &truncated.observability;
    let iteration = Iteration {
        full,
        schur,
        controllability: &(z * z.transpose()),
        left_gramian: &(l * l.transpose()),
        band: None,
        margin,
        max_iterations,
        tolerance,
    };
    iterate(&iteration, &truncated.reduced, monitor)
}

/// The fixed-point iteration V ← span(X(Ĝ)), Ĝ ← (WᵀAV, WᵀB, CV), from `start`.
pub fn iterate(
    it: &Iteration<'_>,
    start: &StrictlyProper,
    monitor: &dyn Monitor,
) -> Result<Iterated, Error> {
    begin_stage(monitor, "iterations", 0.6)?;
    let mut current = start.clone();
    let mut best: Option<(f64, StrictlyProper, usize)> = None;
    let mut change = f64::INFINITY;
    let mut iterations = 0;
    let mut converged = false;
    loop {
        let fraction = iterations as f64 / it.max_iterations.max(1) as f64;
        checkpoint(monitor, 0.6 + 0.2 * fraction)?;
        let current_schur = real_schur(current.a.as_ref())?;
        let poles = current_schur.eigenvalues();
        let cross = cross_gramian(it, &current)?;
        if poles.iter().all(|p| p.re < -it.margin) {
            let measure = squared_error(it, &current, &current_schur, &cross)?;
            if best.as_ref().is_none_or(|(b, _, _)| measure < *b) {
                best = Some((measure, current.clone(), iterations));
            }
        }
        if iterations > 0 && change <= it.tolerance {
            converged = true;
            break;
        }
        if iterations >= it.max_iterations {
            break;
        }
        let Some(next) = project(it, &cross) else {
            // the interpolation basis lost rank or the left Gramian is singular on it: no
            // further iterate can be formed; what was found so far stands, not converged
            break;
        };
        let next_poles = real_schur(next.a.as_ref())?.eigenvalues();
        change = relative_change(&next_poles, &poles);
        current = next;
        iterations += 1;
    }
    let (reduced, returned_iteration) = match best {
        Some((_, model, k)) => (model, k),
        // no stable iterate, the start included: return the start (balanced truncation's
        // model, stable by construction up to the margin) rather than nothing
        None => (start.clone(), 0),
    };
    Ok(Iterated {
        reduced,
        iterations,
        converged,
        returned_iteration,
    })
}

/// X with A X + X Âᵀ + B B̂ᵀ = 0: the span of the tangential solves at σ = −λ(Â).
fn cross_gramian(it: &Iteration<'_>, reduced: &StrictlyProper) -> Result<Mat<f64>, Error> {
    let transposed = real_schur(reduced.a.transpose())?;
    let rhs = &it.full.b * reduced.b.transpose();
    solve_sylvester_with_schur(it.schur, &transposed, rhs.as_ref())
}

/// The squared H2 error (or band H2 error) of a stable reduced model, by its Gramians.
fn squared_error(
    it: &Iteration<'_>,
    reduced: &StrictlyProper,
    reduced_schur: &RealSchur,
    cross: &Mat<f64>,
) -> Result<f64, Error> {
    let rhs = &reduced.b * reduced.b.transpose();
    let reduced_p = solve_lyapunov(reduced.a.as_ref(), rhs.as_ref())?;
    let measure = match it.band {
        Some((full_band, band)) => {
            let reduced_band = band_resolvent_integral(reduced_schur, band)?;
            squared_error_from_gramians(
                it.full,
                it.controllability,
                reduced,
                cross,
                &reduced_p,
                Some((full_band, &reduced_band)),
            )
        }
        None => squared_error_from_gramians(
            it.full,
            it.controllability,
            reduced,
            cross,
            &reduced_p,
            None,
        ),
    };
    Ok(measure)
}

/// V = orth(X), W = G V (VᵀGV)⁻¹: (WᵀAV, WᵀB, CV), or None when VᵀGV is singular.
fn project(it: &Iteration<'_>, cross: &Mat<f64>) -> Option<StrictlyProper> {
    if !cross.is_all_finite() {
        return None;
    }
    let v = orthonormal_columns(cross.as_ref());
    let gv = it.left_gramian * &v;
    let m = v.transpose() * &gv;
    let lu = m.partial_piv_lu();
    let w_t = lu.solve(gv.transpose());
    let reduced = StrictlyProper {
        a: &w_t * (&it.full.a * &v),
        b: &w_t * &it.full.b,
        c: &it.full.c * &v,
    };
    let finite = reduced.a.is_all_finite() && reduced.b.is_all_finite();
    finite.then_some(reduced)
}

/// max over the new shifts of |σ − σ_old| / |σ|, each matched to its nearest unmatched old one.
fn relative_change(new: &[c64], old: &[c64]) -> f64 {
    if new.len() != old.len() {
        return f64::INFINITY;
    }
    let mut used = vec![false; old.len()];
    let mut worst = 0.0f64;
    for p in new {
        let nearest = old
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .min_by(|(_, a), (_, b)| (*a - p).norm().total_cmp(&(*b - p).norm()));
        let Some((k, q)) = nearest else {
            return f64::INFINITY;
        };
        used[k] = true;
        let scale = p.norm();
        let distance = (q - p).norm();
        worst = worst.max(if scale > 0.0 {
            distance / scale
        } else {
            distance
        });
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_change_matches_points_in_any_order() {
        let a = [
            c64::new(-1.0, 2.0),
            c64::new(-1.0, -2.0),
            c64::new(-3.0, 0.0),
        ];
        let b = [
            c64::new(-3.0, 0.0),
            c64::new(-1.0, -2.0),
            c64::new(-1.0, 2.0),
        ];
        assert_eq!(relative_change(&a, &b), 0.0);
        let moved = [
            c64::new(-3.3, 0.0),
            c64::new(-1.0, -2.0),
            c64::new(-1.0, 2.0),
        ];
        assert!((relative_change(&moved, &a) - 0.3 / 3.3).abs() < 1e-15);
        assert_eq!(relative_change(&a[..2], &a), f64::INFINITY);
    }
}
