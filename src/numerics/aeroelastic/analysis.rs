//! One flutter analysis at one (Mach, density): the tracked roots of every structural mode over
//! the velocities as NASTRAN prints them (frequency, damping g, reduced frequency), and the
//! flutter and divergence crossings.

use faer::c64;

use super::crossings::{divergence_crossings, flutter_crossings, Condition, Crossing};
use super::root_tracking::{sweep, RootSolver};
use super::Structure;
use crate::numerics::{Error, Monitor};

#[derive(Debug, Clone, PartialEq)]
pub struct ModeCurve {
    /// 0-based index of the structural mode (the order of the structure in vacuo, by
    /// ascending frequency of its roots)
    pub mode: usize,
    pub roots: Vec<c64>,
    pub frequency_hz: Vec<f64>,
    /// g = 2 Re p/|Im p| (positive: unstable); None for a real root
    pub damping: Vec<Option<f64>>,
    /// ζ = −Re p/|p| (positive: damped)
    pub damping_ratio: Vec<f64>,
    pub reduced_frequency: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlutterCase {
    pub mach: Option<f64>,
    pub density: f64,
    pub velocities: Vec<f64>,
    pub modes: Vec<ModeCurve>,
    pub crossings: Vec<Crossing>,
}

pub fn analyse(
    solver: &dyn RootSolver,
    structure: &Structure,
    velocities: &[f64],
    condition: &Condition,
    monitor: &dyn Monitor,
) -> Result<FlutterCase, Error> {
    let roots = sweep(solver, velocities, condition.density, monitor)?;
    let b = condition.reference_length;
    let modes = (0..solver.n_modes())
        .map(|mode| {
            let p: Vec<c64> = roots.iter().map(|r| r[mode].p).collect();
            ModeCurve {
                mode,
                frequency_hz: p
                    .iter()
                    .map(|z| z.im.abs() / std::f64::consts::TAU)
                    .collect(),
                damping: p.iter().map(|z| super::crossings::damping_g(*z)).collect(),
                damping_ratio: p
                    .iter()
                    .map(|z| {
                        if z.norm() > 0.0 {
                            -z.re / z.norm()
                        } else {
                            0.0
                        }
                    })
                    .collect(),
                reduced_frequency: p
                    .iter()
                    .zip(velocities)
                    .map(|(z, v)| z.im.abs() * b / v)
                    .collect(),
                roots: p,
            }
        })
        .collect();
    let mut crossings = flutter_crossings(solver, velocities, &roots, condition)?;
    crossings.extend(divergence_crossings(
        solver, structure, velocities, &roots, condition,
    )?);
    crossings.sort_by(|x, y| x.velocity.total_cmp(&y.velocity));
    Ok(FlutterCase {
        mach: condition.mach,
        density: condition.density,
        velocities: velocities.to_vec(),
        modes,
        crossings,
    })
}
