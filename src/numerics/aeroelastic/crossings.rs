//! Where the analysis changes stability. Flutter: NASTRAN's damping g = 2·Re p/|Im p| of a
//! mode crosses 0 upwards between two velocities; the crossing is found by regula falsi
//! (Illinois variant) on g(V), each g from the flutter method itself, starting from the linear
//! interpolation between the two velocities. Divergence: a real root crosses 0, i.e.
//! det(K − q·ΣRe Q(0)) = 0: the dynamic pressures are the reciprocals of the positive real
//! eigenvalues of K⁻¹·ΣRe Q(0), reported when inside the analysed range.

use faer::c64;
use faer::linalg::solvers::Solve;

use super::root_tracking::{continue_to, mac, Root, RootSolver};
use super::structure::Structure;
use crate::numerics::Error;

/// The regula falsi stops when the bracket is this small relative to the velocity.
const VELOCITY_TOLERANCE: f64 = 1e-10;
const MAX_REFINEMENTS: usize = 60;
/// |g| below this is rounding, not damping: the eigenvalue solvers' relative accuracy (about
/// 1e-13 on these small, well-scaled problems) with a wide margin. A mode counts as having
/// crossed only when g rises above it, so a neutrally stable root whose g flickers around 0
/// in the last digits is no flutter.
pub const NEUTRAL_DAMPING: f64 = 1e-9;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrossingKind {
    Flutter,
    Divergence,
}

impl CrossingKind {
    pub fn as_str(self) -> &'static str {
        match self {
            CrossingKind::Flutter => "flutter",
            CrossingKind::Divergence => "divergence",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    pub kind: CrossingKind,
    /// index of the structural mode (0-based, as in the analysis' modes)
    pub mode: usize,
    pub velocity: f64,
    pub frequency_hz: f64,
    pub reduced_frequency: f64,
    pub density: f64,
    pub mach: Option<f64>,
    pub dynamic_pressure: f64,
}

/// NASTRAN's structural damping g = 2 Re p / |Im p|; None for a real root.
pub fn damping_g(p: c64) -> Option<f64> {
    (p.im.abs() > 0.0).then(|| 2.0 * p.re / p.im.abs())
}

pub struct Condition {
    pub density: f64,
    pub mach: Option<f64>,
    pub reference_length: f64,
}

/// Every upward zero crossing of g, refined with the solver.
pub fn flutter_crossings(
    solver: &dyn RootSolver,
    velocities: &[f64],
    roots: &[Vec<Root>],
    condition: &Condition,
) -> Result<Vec<Crossing>, Error> {
    let pressure = |v: f64| 0.5 * condition.density * v * v;
    let mut found = Vec::new();
    for i in 0..velocities.len().saturating_sub(1) {
        for mode in 0..solver.n_modes() {
            let (Some(g0), Some(g1)) =
                (damping_g(roots[i][mode].p), damping_g(roots[i + 1][mode].p))
            else {
                continue;
            };
            if !(g0 <= NEUTRAL_DAMPING && g1 > NEUTRAL_DAMPING) {
                continue;
            }
            let start = (velocities[i], roots[i].as_slice());
            let (v, root) = if g0 > 0.0 {
                (velocities[i], roots[i][mode].clone())
            } else {
                refine(solver, start, (velocities[i + 1], g1), g0, mode, &pressure)?
            };
            let omega = root.p.im.abs();
            found.push(Crossing {
                kind: CrossingKind::Flutter,
                mode,
                velocity: v,
                frequency_hz: omega / std::f64::consts::TAU,
                reduced_frequency: omega * condition.reference_length / v,
                density: condition.density,
                mach: condition.mach,
                dynamic_pressure: pressure(v),
            });
        }
    }
    Ok(found)
}

fn refine(
    solver: &dyn RootSolver,
    start: (f64, &[Root]),
    right: (f64, f64),
    g_left: f64,
    mode: usize,
    pressure: &dyn Fn(f64) -> f64,
) -> Result<(f64, Root), Error> {
    let (v0, roots0) = start;
    let (mut a, mut ga) = (v0, g_left);
    let (mut b, mut gb) = right;
    let mut best = (b, roots0[mode].clone());
    let mut side = 0i32;
    for _ in 0..MAX_REFINEMENTS {
        let v = if gb != ga {
            b - gb * (b - a) / (gb - ga)
        } else {
            0.5 * (a + b)
        };
        let roots = continue_to(solver, roots0, (v0, pressure(v0)), (v, pressure(v)))?;
        let root = roots[mode].clone();
        let Some(g) = damping_g(root.p) else {
            return Ok((v, root));
        };
        best = (v, root);
        if g > 0.0 {
            (b, gb) = (v, g);
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        } else {
            (a, ga) = (v, g);
            if side == -1 {
                gb *= 0.5;
            }
            side = -1;
        }
        if (b - a).abs() <= VELOCITY_TOLERANCE * b.abs() || g == 0.0 {
            break;
        }
    }
    Ok(best)
}

/// Divergence dynamic pressures inside [q(V_first), q(V_last)], each with the mode whose
/// structural shape correlates best with the static null vector.
pub fn divergence_crossings(
    solver: &dyn RootSolver,
    structure: &Structure,
    velocities: &[f64],
    roots: &[Vec<Root>],
    condition: &Condition,
) -> Result<Vec<Crossing>, Error> {
    let (Some(&first), Some(&last)) = (velocities.first(), velocities.last()) else {
        return Ok(Vec::new());
    };
    let s = solver.static_forces()?;
    let n = structure.size();
    let m = structure.stiffness.full_piv_lu().solve(&s);
    if (0..n).any(|j| m.col(j).iter().any(|x| !x.is_finite())) {
        // a singular stiffness (free-free structure) diverges at q = 0: nothing to report
        return Ok(Vec::new());
    }
    let eigen = m
        .eigen()
        .map_err(|_| Error::NoConvergence("eigenvalues of the static aeroelastic problem"))?;
    let (lo, hi) = (
        0.5 * condition.density * first * first,
        0.5 * condition.density * last * last,
    );
    let mut found = Vec::new();
    for k in 0..n {
        let mu = eigen.S()[k];
        if mu.re <= 0.0 || mu.im.abs() > 1e-9 * mu.norm() {
            continue;
        }
        let q = 1.0 / mu.re;
        if q < lo || q > hi {
            continue;
        }
        let v = (2.0 * q / condition.density).sqrt();
        let shape: Vec<c64> = (0..n).map(|i| eigen.U()[(i, k)]).collect();
        let nearest = velocities
            .iter()
            .enumerate()
            .min_by(|x, y| (x.1 - v).abs().total_cmp(&(y.1 - v).abs()))
            .map_or(0, |(i, _)| i);
        let mode = (0..n)
            .max_by(|&x, &y| {
                let cx = mac(&shape, &roots[nearest][x].vector[..n]);
                let cy = mac(&shape, &roots[nearest][y].vector[..n]);
                cx.total_cmp(&cy)
            })
            .unwrap_or(0);
        found.push(Crossing {
            kind: CrossingKind::Divergence,
            mode,
            velocity: v,
            frequency_hz: 0.0,
            reduced_frequency: 0.0,
            density: condition.density,
            mach: condition.mach,
            dynamic_pressure: q,
        });
    }
    Ok(found)
}
