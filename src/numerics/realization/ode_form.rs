//! Descriptor → stable ODE form: paper 000 §4.1 and paper 002 §3.1 (eqs. 15–16). Finite poles
//! of (A, E), stabilized, fixed; residues and the real polynomial part D0 + D1 s + D2 s² by one
//! linear least-squares problem; a Gilbert realization of the strictly proper part.

use faer::c64;

use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::poles::{finite_poles, smallest_poles};
use crate::numerics::models::stability::{stabilize_poles, Stabilize};
use crate::numerics::models::state_space::Descriptor;
use crate::numerics::realization::hinf_projection::{projected_ode_form, refit_input_directions};
use crate::numerics::realization::residue_fit::{fit_residues, FitSet};
use crate::numerics::realization::vector_fitting::relocated_poles;
use crate::numerics::Error;

/// Poles closer than this (relative) are one pole: mirroring can make two coincide.
const DUPLICATE_POLE_TOLERANCE: f64 = 1e-9;

pub struct OdeSettings {
    /// poles with |λ| above this are infinite (same variable as the descriptor)
    pub cutoff: f64,
    pub stabilize: Stabilize,
    /// with `Stabilize::Hinf`: refit the projection's input directions to the data
    pub hinf_refit: bool,
    pub polynomial_degree: usize,
    /// instead of the cut-off: keep this many poles (with multiplicity), the smallest ones; a
    /// parametric model keeps its pole count fixed so that no pole appears or vanishes
    /// between two Mach values
    pub pole_count: Option<usize>,
    /// drop negligible residue directions (a parametric model keeps them all, so that its
    /// order does not change with Mach)
    pub truncate_residues: bool,
}

pub fn ode_form(
    descriptor: &Descriptor,
    fit: &FitSet<'_>,
    settings: &OdeSettings,
) -> Result<PoleResidue, Error> {
    if settings.stabilize == Stabilize::Hinf {
        // Nehari's approximant has fewer poles than the part it replaces, and how many fewer
        // changes with the data: a parametric model's pole count could not stay fixed
        if settings.pole_count.is_some() {
            return Err(Error::option(
                "stabilize",
                "\"hinf\" is for non-parametric datasets: the optimal RH∞ projection changes \
                 the number of poles from one Mach value to the next; use \"mirror\" or \"drop\"",
            ));
        }
        let projection =
            projected_ode_form(descriptor, fit, settings.cutoff, settings.polynomial_degree)?;
        if settings.hinf_refit {
            return refit_input_directions(&projection, fit);
        }
        return Ok(projection);
    }
    let poles = match settings.pole_count {
        None => finite_poles(descriptor, settings.cutoff)?,
        Some(count) => smallest_poles(descriptor, count)?,
    };
    let poles = match settings.stabilize {
        Stabilize::Relocate => {
            // within the disc the poles were taken from (a fixed count may reach beyond the
            // cut-off)
            let disc = poles
                .iter()
                .map(|p| p.norm())
                .fold(settings.cutoff, f64::max);
            let start = merge_duplicates(stabilize_poles(poles, Stabilize::Mirror));
            relocated_poles(start, fit, settings.polynomial_degree, disc)
        }
        rule => stabilize_poles(poles, rule),
    };
    let poles = merge_duplicates(poles);
    fit_residues(
        &poles,
        fit,
        settings.polynomial_degree,
        settings.truncate_residues,
    )
}

fn merge_duplicates(poles: Vec<c64>) -> Vec<c64> {
    let mut kept: Vec<c64> = Vec::with_capacity(poles.len());
    for p in poles {
        let duplicate = kept
            .iter()
            .any(|q| (p - q).norm() <= DUPLICATE_POLE_TOLERANCE * p.norm().max(q.norm()));
        if !duplicate {
            kept.push(p);
        }
    }
    kept
}
