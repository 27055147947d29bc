//! Finite poles of descriptor models: the generalized eigenvalues of (A, E) below a cut-off,
//! with the bookkeeping of real poles and conjugate pairs that the ODE form relies on.

use faer::c64;

use crate::numerics::linalg::eigen::{eigenvalues, finite_generalized_eigenvalues};
use crate::numerics::models::state_space::{Descriptor, StateSpace};
use crate::numerics::Error;

/// An eigenvalue whose imaginary part is below this fraction of its modulus is real.
const REAL_POLE_TOLERANCE: f64 = 1e-8;

/// Finite generalized eigenvalues of (A, E) below the cut-off: real ones, and one
/// representative with Im > 0 of every conjugate pair.
pub fn finite_poles(descriptor: &Descriptor, cutoff: f64) -> Result<Vec<c64>, Error> {
    let eigenvalues = finite_generalized_eigenvalues(descriptor.a.as_ref(), descriptor.e.as_ref())?;
    Ok(eigenvalues
        .into_iter()
        .filter(|p| p.norm() < cutoff)
        .map(snap_to_real)
        .filter(|p| p.im >= 0.0)
        .collect())
}

/// The `count` eigenvalues of smallest modulus (a pair counts twice and is never split).
pub fn smallest_poles(descriptor: &Descriptor, count: usize) -> Result<Vec<c64>, Error> {
    Ok(take_smallest(
        finite_poles(descriptor, f64::INFINITY)?,
        count,
    ))
}

/// Poles in order of modulus until `count` (with multiplicity) are taken; a pair that no longer
/// fits is passed over for the next real pole, so the count is exact whenever it can be.
fn take_smallest(mut candidates: Vec<c64>, count: usize) -> Vec<c64> {
    candidates.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut kept = Vec::new();
    let mut total = 0;
    for p in candidates {
        let size = if p.im == 0.0 { 1 } else { 2 };
        if total + size <= count {
            total += size;
            kept.push(p);
        }
    }
    kept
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

/// Every finite pole of a state-space model, with multiplicity: the eigenvalues of A, or the
/// finite eigenvalues of (A, E) for a descriptor model.
pub fn descriptor_poles(model: &StateSpace) -> Result<Vec<c64>, Error> {
    match &model.e {
        None => eigenvalues(model.a.as_ref()),
        Some(e) => finite_generalized_eigenvalues(model.a.as_ref(), e.as_ref()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Poles of increasing modulus: real −1, pair −1 ± 2i, real −5. Three poles are the real
    /// one and the pair; two cannot take the pair without splitting it, so they are the two
    /// real poles.
    #[test]
    fn smallest_poles_never_exceed_the_count_nor_split_a_pair() {
        let candidates = vec![
            c64::new(-5.0, 0.0),
            c64::new(-1.0, 2.0),
            c64::new(-1.0, 0.0),
        ];
        let multiplicity = |n| pole_multiplicity(&take_smallest(candidates.clone(), n));
        assert_eq!(
            take_smallest(candidates.clone(), 3),
            vec![c64::new(-1.0, 0.0), c64::new(-1.0, 2.0)]
        );
        assert_eq!(
            take_smallest(candidates.clone(), 2),
            vec![c64::new(-1.0, 0.0), c64::new(-5.0, 0.0)]
        );
        for n in 0..6 {
            assert_eq!(multiplicity(n), n.min(4), "count {n}");
        }
    }
}
