//! SIDPEV, subspace identification with imposed poles and stable pseudo-eigenvalues (paper
//! 001 §VI.A, eqs. 46–48).
//!
//! The imposed eigenvectors are those of SIDORT (eq. 40). Each free eigenpair minimizes
//! ‖O̲†Ō p − λp‖ over ‖p‖ = 1 and λ in the stable region (eq. 47): for a fixed λ the minimum
//! over p is the smallest singular value σ(λ) of M(λ) = O̲†Ō − λI, with p its right singular
//! vector, so the problem is the minimization of σ(λ) over λ alone (two real variables, one
//! for a real pole). The region is the closed disk |z| ≤ 1 − κ of the discrete variable,
//! κ = √ε: the bilinear map keeps the left half plane, and on the disk's edge Re s is still
//! negative after rounding (the map back to s loses a relative ε/κ of Re s). Each free pole
//! starts from an eigenvalue of O̲†Ō that no imposed pole claims: a stable one is already a
//! minimum (σ = 0), an unstable one starts on the edge and descends along the projected
//! gradient, ∂σ/∂Re λ = −Re(u*v), ∂σ/∂Im λ = Im(u*v) for the singular pair (u, v). The rank
//! constraint of eq. (48) is the smallest singular value of the unit eigenvectors, ≥ 1e-7 as in
//! paper 001 §VII.A. The model is written in the eigenvector basis: poles as exact real blocks
//! in s, C = C_d [P̄, P].

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::eigen::eigenvalues;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::realization::sidort::{check_rank, pole_blocks, real_columns, Imposed};
use crate::numerics::realization::subspace::{
    imposed_discrete, smallest_right_singular_vector, Observability, SubspaceOptions,
};
use crate::numerics::Error;

/// Projected-gradient steps per free pole at most: each halves the step until σ decreases, so
/// a step below ε·|λ| (no representable progress) ends the descent long before.
const MAX_STEPS: usize = 200;

/// (A_c, C_c) with the imposed poles and the free stable ones as exact blocks.
pub fn state_and_output(
    observed: &Observability,
    options: &SubspaceOptions,
    monitor: &dyn Monitor,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let imposed = Imposed::of(observed, options)?;
    let a = observed.shift_matrix();
    let starts = free_starts(a.as_ref(), &imposed_discrete(options, observed.map))?;
    let radius = 1.0 - f64::EPSILON.sqrt();
    let mut free = Vec::with_capacity(starts.len());
    for z in starts {
        check_cancelled(monitor)?;
        free.push(pseudo_eigenvalue(a.as_ref(), z, radius)?);
    }
    let vectors: Vec<Mat<c64>> = free
        .iter()
        .map(|&z| shifted(a.as_ref(), z).and_then(|m| smallest_right_singular_vector(m.as_ref())))
        .collect::<Result<_, _>>()?;
    let n = observed.order();
    let free_poles: Vec<c64> = free
        .iter()
        .map(|&z| observed.map.s(z))
        .map(|s| {
            if s.im.abs() > 0.0 && free_is_real(s) {
                c64::new(s.re, 0.0)
            } else {
                s
            }
        })
        .collect();
    let free_vectors = real_columns(&free_poles, &vectors, n);
    let mut all = Mat::<f64>::zeros(n, imposed.vectors.ncols() + free_vectors.ncols());
    all.subcols_mut(0, imposed.vectors.ncols())
        .copy_from(&imposed.vectors);
    all.subcols_mut(imposed.vectors.ncols(), free_vectors.ncols())
        .copy_from(&free_vectors);
    check_rank(all.as_ref()).map_err(|_| dependent())?;
    if all.ncols() != n {
        return Err(Error::NoConvergence(
            "sidpev (the free poles do not complete the imposed ones to the order)",
        ));
    }
    let free_a = pole_blocks(&free_poles);
    let free_c = observed.c() * &free_vectors;
    Ok(imposed.assemble(observed, free_a.as_ref(), free_c.as_ref()))
}

/// A real discrete pole maps to a real s; rounding may leave a tiny imaginary part.
fn free_is_real(s: c64) -> bool {
    s.im.abs() <= f64::EPSILON * s.norm()
}

fn dependent() -> Error {
    Error::Unsupported(
        "sidpev: two free pseudo-eigenvalues met on the stability boundary with the same \
         eigenvector; a smaller order, or more imposed poles, leaves fewer free poles to place"
            .into(),
    )
}

/// The eigenvalues of A (one per pair, Im ≥ 0) that no imposed pole claims: each imposed pole
/// takes the nearest unclaimed eigenvalue of its kind (real for a real pole, complex for a pair).
fn free_starts(a: MatRef<'_, f64>, imposed: &[c64]) -> Result<Vec<c64>, Error> {
    let mut candidates: Vec<c64> = eigenvalues(a)?
        .into_iter()
        .filter(|z| z.im >= 0.0)
        .collect();
    for &target in imposed {
        let real = target.im == 0.0;
        let nearest = candidates
            .iter()
            .enumerate()
            .filter(|(_, z)| (z.im == 0.0) == real)
            .min_by(|(_, x), (_, y)| (**x - target).norm().total_cmp(&(**y - target).norm()))
            .map(|(k, _)| k);
        match nearest {
            Some(k) => {
                candidates.swap_remove(k);
            }
            None => return Err(no_match(target)),
        }
    }
    Ok(candidates)
}

fn no_match(_target: c64) -> Error {
    Error::option(
        "imposed_poles",
        "sidpev: the identified model has too few eigenvalues of the imposed poles' kind \
         (real or complex) for them to replace; raise the order",
    )
}

/// M(λ) = A − λI.
fn shifted(a: MatRef<'_, f64>, z: c64) -> Result<Mat<c64>, Error> {
    let n = a.nrows();
    Ok(Mat::<c64>::from_fn(n, n, |i, j| {
        let diagonal = if i == j { z } else { c64::new(0.0, 0.0) };
        c64::new(a[(i, j)], 0.0) - diagonal
    }))
}

/// σ(λ) and its gradient (∂/∂Re λ, ∂/∂Im λ).
fn sigma_and_gradient(a: MatRef<'_, f64>, z: c64) -> Result<(f64, c64), Error> {
    let m = shifted(a, z)?;
    let svd = m
        .svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let last = svd
        .S()
        .column_vector()
        .nrows()
        .checked_sub(1)
        .ok_or(Error::ZeroRank)?;
    let sigma = svd.S().column_vector()[last].re;
    let (u, v) = (svd.U().col(last), svd.V().col(last));
    let g = (0..u.nrows()).fold(c64::new(0.0, 0.0), |acc, i| acc + u[i].conj() * v[i]);
    Ok((sigma, c64::new(-g.re, g.im)))
}

/// The projection on the disk |z| ≤ radius, real poles kept on the real axis.
fn project(z: c64, radius: f64, real: bool) -> c64 {
    let z = if real { c64::new(z.re, 0.0) } else { z };
    let r = z.norm();
    if r > radius {
        z * (radius / r)
    } else {
        z
    }
}

/// The free pole from a start: the start itself inside the disk, else the minimum of σ over
/// the disk reached by projected gradient descent from the start's projection.
fn pseudo_eigenvalue(a: MatRef<'_, f64>, start: c64, radius: f64) -> Result<c64, Error> {
    if start.norm() <= radius {
        return Ok(start);
    }
    let real = start.im == 0.0;
    let mut z = project(start, radius, real);
    let (mut sigma, mut gradient) = sigma_and_gradient(a, z)?;
    // σ is 1-Lipschitz in λ: a step of σ is the largest that can reach a zero of σ
    let mut step = sigma.max(f64::EPSILON);
    for _ in 0..MAX_STEPS {
        if step <= f64::EPSILON * z.norm().max(1.0) {
            break;
        }
        let direction = if real {
            c64::new(gradient.re, 0.0)
        } else {
            gradient
        };
        let trial = project(z - direction * step, radius, real);
        let (s, g) = sigma_and_gradient(a, trial)?;
        if s < sigma {
            (z, sigma, gradient) = (trial, s, g);
            step *= 2.0;
        } else {
            step *= 0.5;
        }
    }
    Ok(z)
}
