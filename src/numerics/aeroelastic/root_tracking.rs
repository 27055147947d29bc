//! Roots followed across velocities by eigenvector correlation (the modal assurance criterion,
//! MAC = |xᴴy|²/(‖x‖²‖y‖²)), not by sorting frequencies, so that two modes whose frequencies
//! cross stay on their own curves. At the first velocity the roots are continued from the
//! structure in vacuo (q = 0, where the aerodynamic lag roots have no structural component and
//! cannot be mistaken for modes) by raising the dynamic pressure in steps.

use faer::c64;

use crate::numerics::monitor::checkpoint;
use crate::numerics::{Error, Monitor};

/// Below this correlation between a root's eigenvector and its predecessor's, the velocity (or
/// dynamic-pressure) step is halved: consecutive eigenvectors of a smooth family differ by
/// O(step), so a well-resolved step keeps MAC near 1, and 0.9 leaves room for the eigenvector
/// rotation of a close approach of two modes while refusing a jump to another mode.
pub const MIN_CORRELATION: f64 = 0.9;
/// Largest number of halvings of one step before the best assignment found is accepted.
pub const MAX_HALVINGS: usize = 8;
/// Dynamic-pressure steps from the structure in vacuo to the first velocity.
pub const PRESSURE_STEPS: usize = 16;

/// A root p (1/s) of one structural mode with its eigenvector, in the solver's own state
/// space (structural coordinates first).
#[derive(Debug, Clone)]
pub struct Root {
    pub p: c64,
    pub vector: Vec<c64>,
}

/// A flutter method: the roots of every structural mode at (velocity, dynamic pressure),
/// continued from `previous`.
pub trait RootSolver {
    fn n_modes(&self) -> usize;
    /// The roots of the structure without aerodynamics (q = 0), one per mode, Im p ≥ 0.
    fn vacuum_roots(&self, velocity: f64) -> Result<Vec<Root>, Error>;
    /// One root per mode; `previous` holds one per mode at a nearby condition.
    fn solve(&self, velocity: f64, pressure: f64, previous: &[Root]) -> Result<Vec<Root>, Error>;
    /// Σ·Re Q(0): the static generalized aerodynamic stiffness per unit dynamic pressure.
    fn static_forces(&self) -> Result<faer::Mat<f64>, Error>;
}

pub fn mac(x: &[c64], y: &[c64]) -> f64 {
    let mut dot = c64::new(0.0, 0.0);
    let (mut nx, mut ny) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        dot += a.conj() * b;
        nx += a.norm_sqr();
        ny += b.norm_sqr();
    }
    if nx == 0.0 || ny == 0.0 {
        return 0.0;
    }
    dot.norm_sqr() / (nx * ny)
}

/// Candidate roots (Im p ≥ 0, a conjugate pair counted once) assigned to the tracked modes by
/// descending correlation, each candidate used at most once; with the smallest correlation.
pub fn assign(previous: &[Root], candidates: &[Root]) -> (Vec<Root>, f64) {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, r) in previous.iter().enumerate() {
        for (j, c) in candidates.iter().enumerate() {
            pairs.push((mac(&r.vector, &c.vector), i, j));
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut chosen: Vec<Option<(usize, f64)>> = vec![None; previous.len()];
    let mut used = vec![false; candidates.len()];
    for (m, i, j) in pairs {
        if chosen[i].is_none() && !used[j] {
            chosen[i] = Some((j, m));
            used[j] = true;
        }
    }
    let mut worst: f64 = 1.0;
    let roots = chosen
        .iter()
        .zip(previous)
        .map(|(c, prev)| match c {
            Some((j, m)) => {
                worst = worst.min(*m);
                candidates[*j].clone()
            }
            None => {
                worst = 0.0;
                prev.clone()
            }
        })
        .collect();
    (roots, worst)
}

/// The smallest correlation of each mode's root with its predecessor.
pub fn continuity(previous: &[Root], next: &[Root]) -> f64 {
    previous
        .iter()
        .zip(next)
        .map(|(a, b)| mac(&a.vector, &b.vector))
        .fold(1.0, f64::min)
}

/// From `roots` at condition `from` to condition `to`, (velocity, pressure) moved linearly,
/// halving the step while the eigenvectors jump.
pub fn continue_to(
    solver: &dyn RootSolver,
    roots: &[Root],
    from: (f64, f64),
    to: (f64, f64),
) -> Result<Vec<Root>, Error> {
    continue_with_depth(solver, roots, from, to, 0)
}

fn continue_with_depth(
    solver: &dyn RootSolver,
    roots: &[Root],
    from: (f64, f64),
    to: (f64, f64),
    depth: usize,
) -> Result<Vec<Root>, Error> {
    let next = solver.solve(to.0, to.1, roots)?;
    if depth >= MAX_HALVINGS || continuity(roots, &next) >= MIN_CORRELATION {
        return Ok(next);
    }
    let middle = (0.5 * (from.0 + to.0), 0.5 * (from.1 + to.1));
    let half = continue_with_depth(solver, roots, from, middle, depth + 1)?;
    continue_with_depth(solver, &half, middle, to, depth + 1)
}

/// The roots of every mode at every velocity (density fixed).
pub fn sweep(
    solver: &dyn RootSolver,
    velocities: &[f64],
    density: f64,
    monitor: &dyn Monitor,
) -> Result<Vec<Vec<Root>>, Error> {
    let Some(&first) = velocities.first() else {
        return Ok(Vec::new());
    };
    let pressure = |v: f64| 0.5 * density * v * v;
    let mut roots = solver.vacuum_roots(first)?;
    let target = pressure(first);
    for step in 1..=PRESSURE_STEPS {
        let from = target * (step - 1) as f64 / PRESSURE_STEPS as f64;
        let to = target * step as f64 / PRESSURE_STEPS as f64;
        roots = continue_to(solver, &roots, (first, from), (first, to))?;
    }
    let mut out = Vec::with_capacity(velocities.len());
    out.push(roots.clone());
    for (i, pair) in velocities.windows(2).enumerate() {
        checkpoint(monitor, (i + 1) as f64 / velocities.len() as f64)?;
        roots = continue_to(
            solver,
            &roots,
            (pair[0], pressure(pair[0])),
            (pair[1], pressure(pair[1])),
        )?;
        out.push(roots.clone());
    }
    Ok(out)
}

/// Roots of a real matrix's eigen-decomposition with Im p ≥ 0 (each conjugate pair once), the
/// eigenvector normalized; `imaginary_floor` is the |Im p| below which a root is real.
pub fn upper_roots(
    values: &[c64],
    vectors: faer::MatRef<'_, c64>,
    imaginary_floor: f64,
) -> Vec<Root> {
    values
        .iter()
        .enumerate()
        .filter(|(_, p)| p.im >= -imaginary_floor)
        .map(|(k, p)| {
            let vector: Vec<c64> = (0..vectors.nrows()).map(|i| vectors[(i, k)]).collect();
            Root {
                p: if p.im.abs() <= imaginary_floor {
                    c64::new(p.re, 0.0)
                } else {
                    *p
                },
                vector,
            }
        })
        .collect()
}
