//! Finite poles of descriptor models: the generalized eigenvalues of (A, E) below a cut-off,
//! with the bookkeeping of real poles and conjugate pairs that the ODE form relies on.

use faer::{c64, Mat};

use crate::numerics::linalg::eigen::generalized_eigenvalues;
use crate::numerics::models::state_space::{Descriptor, StateSpace};
use crate::numerics::Error;

/// An eigenvalue whose imaginary part is below this fraction of its modulus is real.
const REAL_POLE_TOLERANCE: f64 = 1e-8;

/// Finite generalized eigenvalues of (A, E) below the cut-off: real ones, and one
/// representative with Im > 0 of every conjugate pair.
pub fn finite_poles(descriptor: &Descriptor, cutoff: f64) -> Result<Vec<c64>, Error> {
    let eigenvalues = generalized_eigenvalues(descriptor.a.as_ref(), descriptor.e.as_ref())?;
    Ok(eigenvalues
        .into_iter()
        .filter(|(alpha, beta)| beta.norm() != 0.0 && (alpha.norm() < cutoff * beta.norm()))
        .map(|(alpha, beta)| snap_to_real(alpha / beta))
        .filter(|p| p.im >= 0.0 && p.re.is_finite() && p.im.is_finite())
        .collect())
}

/// The `count` eigenvalues of smallest modulus (a pair counts twice and is never split).
pub fn smallest_poles(descriptor: &Descriptor, count: usize) -> Result<Vec<c64>, Error> {
    let mut candidates = finite_poles(descriptor, f64::INFINITY)?;
    candidates.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut kept = Vec::new();
    let mut total = 0;
    for p in candidates {
        if total >= count {
            break;
        }
        total += if p.im == 0.0 { 1 } else { 2 };
        kept.push(p);
    }
    Ok(kept)
}

/// Number of poles (with multiplicity) below the cut-off.
pub fn pole_multiplicity(poles: &[c64]) -> usize {
    poles.iter().map(|p| if p.im == 0.0 { 1 } else { 2 }).sum()
}

/// The complex QZ leaves rounding-size imaginary parts on real eigenvalues of a real pencil.
pub fn snap_to_real(p: c64) -> c64 {
    if p.im.abs() <= REAL_POLE_TOLERANCE * p.norm() {
        c64::new(p.re, 0.0)
    } else {
        p
    }
}

/// Finite eigenvalues of (A, E) (β ≠ 0 and not astronomically large).
pub fn descriptor_poles(model: &StateSpace) -> Result<Vec<c64>, Error> {
    let identity;
    let e = match &model.e {
        Some(e) => e,
        None => {
            identity = Mat::<f64>::identity(model.order(), model.order());
            &identity
        }
    };
    Ok(generalized_eigenvalues(model.a.as_ref(), e.as_ref())?
        .into_iter()
        .filter(|(alpha, beta)| beta.norm() != 0.0 && alpha.norm() < 1e12 * beta.norm())
        .map(|(alpha, beta)| snap_to_real(alpha / beta))
        .collect())
}
