//! Dominant singular subspaces: the dense SVD, or for large matrices the adaptive randomized
//! range finder of Halko, Martinsson and Tropp (SIAM Review 2011, Algorithms 4.2 and 4.4 with
//! the a-posteriori error estimate of their Lemma 4.1), which grows its basis until what is
//! left of the matrix is certified to lie below the tolerance.

use std::cell::Cell;

use faer::{Mat, MatRef};

use crate::numerics::linalg::jacobi::accurate_left_svd;
use crate::numerics::linalg::qr::HouseholderQr;
use crate::numerics::linalg::rng::Rng;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::Error;

/// How many singular directions to keep.
#[derive(Debug, Clone, Copy)]
pub struct RankRule {
    /// fixed order, or None to choose by tolerance
    pub order: Option<usize>,
    /// keep σ_i with σ_i / σ_1 > tolerance
    pub tolerance: f64,
}

impl RankRule {
    /// The rank this rule selects from singular values in decreasing order.
    pub fn select(&self, sigmas: &[f64]) -> usize {
        let first = sigmas.first().copied().unwrap_or(0.0);
        if first.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return 0;
        }
        match self.order {
            Some(order) => order.min(sigmas.len()),
            None => sigmas
                .iter()
                .take_while(|&&s| s / first > self.tolerance)
                .count(),
        }
    }
}

/// Leading left singular vectors and the singular values that decided their number.
pub struct DominantSubspace {
    pub basis: Mat<f64>,
    /// singular values in decreasing order: every one the rule could select, down to the
    /// level below which the computation no longer resolves them
    pub sigmas: Vec<f64>,
}

/// Matrices whose smaller side is at most this are decomposed densely (QR, then one-sided
/// Jacobi on the triangle, a few tens of milliseconds): randomization would buy nothing.
const DENSE_LIMIT: usize = 300;
/// Subspace (power) iterations per block: two make the sketch resolve decaying singular
/// values to full precision (HMT §4.5) at three times the cost of one pass.
const POWER_ITERATIONS: usize = 2;
/// First block of directions, and the extra columns sketched beyond a fixed order.
const FIRST_BLOCK: usize = 32;
const OVERSAMPLING: usize = 16;
/// Gaussian probes of the residual: with 10 of them, ‖(I − QQᵀ)M‖ ≤ 10·√(2/π)·max‖(I − QQᵀ)Mωᵢ‖
/// fails with probability 10⁻¹⁰ (HMT Lemma 4.1).
const PROBES: usize = 10;
/// The residual must lie below this fraction of the tolerance level tol·σ₁: by Weyl's
/// inequality every σᵢ above tol·σ₁·(1 + this) is then counted, none below tol·σ₁.
const RESIDUAL_MARGIN: f64 = 0.1;
/// Once the basis would reach this fraction of the matrix's smaller side, a dense SVD is
/// cheaper than more sketching (measured by examples/bench_rank.rs): switch to it.
const DENSE_FRACTION: f64 = 0.25;

/// Dominant left singular subspace of `m`, with its rank chosen by `rule` exactly as a dense
/// SVD would choose it.
pub fn dominant_left_subspace(
    m: MatRef<'_, f64>,
    rule: RankRule,
    seed: u64,
    monitor: &dyn Monitor,
) -> Result<DominantSubspace, Error> {
    let small = m.nrows().min(m.ncols());
    if small <= DENSE_LIMIT {
        return dense_left_subspace(m, rule, monitor);
    }
    let switch = (DENSE_FRACTION * small as f64) as usize;
    let found = match rule.order {
        Some(order) if order + OVERSAMPLING > switch => None,
        Some(order) => Some(fixed_sketch(m, order + OVERSAMPLING, seed, monitor)?),
        None => adaptive_range(m, rule.tolerance, switch, seed, monitor)?,
    };
    let Some(q) = found else {
        return dense_left_subspace(m, rule, monitor);
    };
    project_and_decompose(m, &q, rule, monitor)
}

/// The SVD of the whole matrix: accurate to rounding (`linalg::jacobi`) where that is cheap,
/// faer's SVD (whose tail is only good to about 1e-12·σ₁) for the large matrices that reach
/// here only when their rank is a large part of their size, and for a fixed order inside
/// `seeding` (a start of a nonlinear fit, which the fit refines).
pub fn dense_left_subspace(
    m: MatRef<'_, f64>,
    rule: RankRule,
    monitor: &dyn Monitor,
) -> Result<DominantSubspace, Error> {
    let accurate = rule.order.is_none() || !SEEDING.with(Cell::get);
    let (u, sigmas) = if accurate && m.nrows().min(m.ncols()) <= DENSE_LIMIT {
        accurate_left_svd(m, resolution(rule), monitor)?
    } else {
        let svd = m
            .thin_svd()
            .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
        let sigmas: Vec<f64> = svd.S().column_vector().iter().copied().collect();
        (svd.U().to_owned(), sigmas)
    };
    if sigmas.iter().any(|s| !s.is_finite()) {
        return Err(Error::NoConvergence("singular value decomposition"));
    }
    let rank = rule.select(&sigmas);
    Ok(DominantSubspace {
        basis: u.subcols(0, rank).to_owned(),
        sigmas,
    })
}

thread_local! {
    static SEEDING: Cell<bool> = const { Cell::new(false) };
}

/// Runs `work` with fixed-order dense bases from faer's SVD instead of the Jacobi sweeps that
/// make them accurate to rounding. For realizations that only seed a nonlinear fit (the
/// minimal-state starts), which refines the poles they give: there the sweeps were a third of
/// a sweep's time over numbers of states on 10 × 10 data. Elsewhere the sweeps are needed: a
/// fixed order deep in the spectrum (a global parametric basis of order 40) has directions
/// whose accuracy faer's tail of about 1e-12·σ₁ over a small gap does not give (measured: 3.4e-6
/// against 7.8e-7 at a training Mach number).
pub fn seeding<R>(work: impl FnOnce() -> R) -> R {
    let previous = SEEDING.with(|s| s.replace(true));
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            SEEDING.with(|s| s.set(self.0));
        }
    }
    let _restore = Restore(previous);
    work()
}

/// Singular values below this fraction of σ₁ cannot change what the rule selects, so they need
/// not be resolved to rounding: a hundredth of the tolerance.
fn resolution(rule: RankRule) -> f64 {
    match rule.order {
        Some(_) => 1e-10,
        None => 0.01 * rule.tolerance,
    }
}

/// With Q's columns spanning the dominant range, M ≈ Q (QᵀM) and the SVD of the small QᵀM
/// gives the singular values and, through Q, the left singular vectors.
fn project_and_decompose(
    m: MatRef<'_, f64>,
    q: &Mat<f64>,
    rule: RankRule,
    monitor: &dyn Monitor,
) -> Result<DominantSubspace, Error> {
    let projected = q.transpose() * m;
    let (u, sigmas) = accurate_left_svd(projected.as_ref(), resolution(rule), monitor)?;
    if sigmas.iter().any(|s| !s.is_finite()) {
        return Err(Error::NoConvergence("singular value decomposition"));
    }
    let rank = rule.select(&sigmas);
    Ok(DominantSubspace {
        basis: q * u.subcols(0, rank),
        sigmas,
    })
}

/// An orthonormal basis of the range of `m` times a Gaussian block of `size` columns, refined
/// by subspace iteration.
fn fixed_sketch(
    m: MatRef<'_, f64>,
    size: usize,
    seed: u64,
    monitor: &dyn Monitor,
) -> Result<Mat<f64>, Error> {
    let mut rng = Rng::new(seed);
    let empty = Mat::<f64>::zeros(m.nrows(), 0);
    sketch_block(m, &empty, size, &mut rng, monitor)
}

/// HMT Algorithm 4.2 with blocks: grows Q block by block (each block orthogonal to the
/// previous ones and refined by subspace iteration) until the residual ‖(I − QQᵀ)M‖ is
/// certified below RESIDUAL_MARGIN·tolerance·σ₁. None: the basis would outgrow `switch`.
fn adaptive_range(
    m: MatRef<'_, f64>,
    tolerance: f64,
    switch: usize,
    seed: u64,
    monitor: &dyn Monitor,
) -> Result<Option<Mat<f64>>, Error> {
    let mut rng = Rng::new(seed);
    let mut q = Mat::<f64>::zeros(m.nrows(), 0);
    let mut block = FIRST_BLOCK.min(switch);
    let mut first = Vec::new();
    while q.ncols() + block <= switch && block > 0 {
        check_cancelled(monitor)?;
        let new = sketch_block(m, &q, block, &mut rng, monitor)?;
        if q.ncols() == 0 {
            first = singular_values_on(m, &new)?;
            if first.first().is_none_or(|&s| s == 0.0) {
                return Ok(Some(new));
            }
        }
        q = concat(&q, &new);
        let target = RESIDUAL_MARGIN * tolerance * first[0];
        let residual = residual_bound(m, &q, &mut rng);
        if residual <= target {
            return Ok(Some(q));
        }
        block = next_block(block, &first, residual, target).min(switch - q.ncols());
    }
    Ok(None)
}

/// How many directions to sketch next: as many as the decay of the first block's singular
/// values says the residual needs to fall to the target, plus OVERSAMPLING, and at most twice
/// the last block (HMT's doubling, which is all there is to go by when the first block shows
/// no decay). Doubling alone sketched 32 + 64 directions where the delayed 1 000-point set
/// needs about 60; a block too small costs one more block, and the residual's certificate,
/// not this estimate, decides when to stop.
fn next_block(block: usize, first: &[f64], residual: f64, target: f64) -> usize {
    let doubled = 2 * block;
    let half = first.len() / 2;
    let (Some(&last), Some(&middle)) = (first.last(), first.get(half)) else {
        return doubled;
    };
    // the logarithmic decay per direction over the block's second half
    let rate = (last / middle).ln() / (first.len() - 1 - half).max(1) as f64;
    let needed = ((target / residual).ln() / rate).ceil();
    if !(rate < 0.0 && needed.is_finite() && needed >= 0.0) {
        return doubled;
    }
    // a nearly flat block gives a huge count, which saturates rather than overflows
    (needed as usize).saturating_add(OVERSAMPLING).min(doubled)
}

/// `size` new orthonormal directions of the range of (I − QQᵀ)M.
fn sketch_block(
    m: MatRef<'_, f64>,
    q: &Mat<f64>,
    size: usize,
    rng: &mut Rng,
    monitor: &dyn Monitor,
) -> Result<Mat<f64>, Error> {
    let omega = Mat::from_fn(m.ncols(), size, |_, _| rng.normal());
    let mut y = orthonormal_against(q, m * &omega);
    for _ in 0..POWER_ITERATIONS {
        check_cancelled(monitor)?;
        let z = orthonormal_columns((m.transpose() * &y).as_ref());
        y = orthonormal_against(q, m * &z);
    }
    Ok(y)
}

/// The singular values of M's projection on the first block, largest first: σ₁ to full
/// precision (subspace iteration aligns the block with the dominant direction), the others
/// as the block resolves them, enough to see how fast they decay.
fn singular_values_on(m: MatRef<'_, f64>, q: &Mat<f64>) -> Result<Vec<f64>, Error> {
    let projected = q.transpose() * m;
    projected
        .singular_values()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))
}

/// HMT Lemma 4.1: an upper bound of ‖(I − QQᵀ)M‖ from Gaussian probes.
fn residual_bound(m: MatRef<'_, f64>, q: &Mat<f64>, rng: &mut Rng) -> f64 {
    let omega = Mat::from_fn(m.ncols(), PROBES, |_, _| rng.normal());
    let mut r = m * &omega;
    for _ in 0..2 {
        let coefficients = q.transpose() * &r;
        r -= q * &coefficients;
    }
    // a NaN must not vanish in the maximum: it makes the bound infinite, so nothing is accepted
    let largest = (0..PROBES)
        .map(|j| r.col(j).norm_l2())
        .fold(
            0.0,
            |m: f64, x| if x.is_nan() { f64::INFINITY } else { m.max(x) },
        );
    10.0 * (2.0 / std::f64::consts::PI).sqrt() * largest
}

/// Orthonormal columns spanning (I − QQᵀ)Y: projected twice ("twice is enough", Kahan),
/// then a thin QR.
fn orthonormal_against(q: &Mat<f64>, mut y: Mat<f64>) -> Mat<f64> {
    if q.ncols() > 0 {
        for _ in 0..2 {
            let coefficients = q.transpose() * &y;
            y -= q * &coefficients;
        }
    }
    let mut basis = orthonormal_columns(y.as_ref());
    if q.ncols() > 0 {
        let coefficients = q.transpose() * &basis;
        basis -= q * &coefficients;
        basis = orthonormal_columns(basis.as_ref());
    }
    basis
}

fn concat(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), a.ncols() + b.ncols());
    out.subcols_mut(0, a.ncols()).copy_from(a);
    out.subcols_mut(a.ncols(), b.ncols()).copy_from(b);
    out
}

/// An orthonormal basis of the column space of `y` (thin Householder QR that keeps directions
/// however small, see `linalg::qr`).
pub fn orthonormal_columns(y: MatRef<'_, f64>) -> Mat<f64> {
    HouseholderQr::new(y).thin_q()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::NoMonitor;

    /// M = U diag(σ) Vᵀ with orthonormal U, V and a chosen decay of σ.
    fn known(rows: usize, cols: usize, sigma: &[f64], seed: u64) -> (Mat<f64>, Mat<f64>) {
        let r = sigma.len();
        let mut rng = Rng::new(seed);
        let u = orthonormal_columns(Mat::from_fn(rows, r, |_, _| rng.normal()).as_ref());
        let v = orthonormal_columns(Mat::from_fn(cols, r, |_, _| rng.normal()).as_ref());
        let us = Mat::from_fn(rows, r, |i, k| u[(i, k)] * sigma[k]);
        (&us * v.transpose(), u)
    }

    /// Decays from slow (a factor 0.9 per value) to fast (10⁻¹⁴ over 30 values), each at every
    /// tolerance down to 1e-12: the randomized rank equals the count of known σᵢ/σ₁ above the
    /// tolerance and the dense SVD's rank, every known value above it is listed to full
    /// precision, and the basis spans the known leading singular vectors.
    #[test]
    fn randomized_rank_equals_the_dense_rank_on_known_spectra() {
        let (rows, cols) = (700, 1300);
        type Decay = (&'static str, fn(usize) -> f64);
        let decays: [Decay; 3] = [
            ("slow", |k| 0.9f64.powi(k as i32)),
            ("geometric", |k| 0.5f64.powi(k as i32)),
            ("cliff", |k| 10f64.powf(-14.0 * k as f64 / 29.0)),
        ];
        for (name, decay) in decays {
            let sigma: Vec<f64> = (0..260).map(decay).filter(|s| *s > 1e-15).collect();
            let (m, u) = known(rows, cols, &sigma, 3);
            let dense = dense_left_subspace(
                m.as_ref(),
                RankRule {
                    order: None,
                    tolerance: 1e-14,
                },
                &NoMonitor,
            )
            .unwrap()
            .sigmas;
            for tolerance in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
                let exact = sigma.iter().filter(|&&s| s > tolerance).count();
                // a value within rounding of the threshold decides nothing about the method
                if sigma.iter().any(|&s| (s / tolerance - 1.0).abs() < 0.05) {
                    continue;
                }
                let rule = RankRule {
                    order: None,
                    tolerance,
                };
                let found = dominant_left_subspace(m.as_ref(), rule, 11, &NoMonitor).unwrap();
                let rank = found.basis.ncols();
                assert_eq!(rank, exact, "{name}, tol {tolerance}: rank");
                assert_eq!(
                    rank,
                    rule.select(&dense),
                    "{name}, tol {tolerance}: dense rank"
                );
                for (k, (computed, known)) in found.sigmas.iter().zip(&sigma).take(rank).enumerate()
                {
                    let error = (computed - known).abs();
                    assert!(
                        error <= 1e-13,
                        "{name}, tol {tolerance}: σ_{k} off by {error}"
                    );
                }
                // a direction is determined to about ε·σ₁ / (its gap to the next σ): compare
                // those whose σ is far above rounding
                let resolved = sigma.iter().take(rank).filter(|&&s| s > 1e-6).count();
                let overlap = u.subcols(0, resolved).transpose() * found.basis.subcols(0, resolved);
                let cosines = overlap.singular_values().unwrap();
                let worst = cosines.iter().fold(1.0f64, |w, c| w.min(*c));
                assert!(
                    worst > 1.0 - 1e-8,
                    "{name}, tol {tolerance}: subspace angle {worst}"
                );
            }
        }
    }

    /// A fixed order takes exactly that many directions, through the sketch or densely.
    #[test]
    fn fixed_order_through_both_paths() {
        let sigma: Vec<f64> = (0..120).map(|k| 0.8f64.powi(k)).collect();
        let (m, u) = known(900, 1000, &sigma, 5);
        for order in [1, 7, 40, 300] {
            let rule = RankRule {
                order: Some(order),
                tolerance: 1e-8,
            };
            let found = dominant_left_subspace(m.as_ref(), rule, 2, &NoMonitor).unwrap();
            assert_eq!(found.basis.ncols(), order.min(found.sigmas.len()));
            let take = order.min(40);
            let overlap = u.subcols(0, take).transpose() * found.basis.subcols(0, take);
            let worst = overlap
                .singular_values()
                .unwrap()
                .into_iter()
                .fold(1.0, f64::min);
            assert!(worst > 1.0 - 1e-8, "order {order}: {worst}");
        }
    }

    /// A zero matrix has rank zero on both paths.
    #[test]
    fn zero_matrix() {
        let m = Mat::<f64>::zeros(800, 900);
        let rule = RankRule {
            order: None,
            tolerance: 1e-8,
        };
        let found = dominant_left_subspace(m.as_ref(), rule, 1, &NoMonitor).unwrap();
        assert_eq!(found.basis.ncols(), 0);
    }
}
