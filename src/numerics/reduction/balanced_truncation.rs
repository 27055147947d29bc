//! Balanced truncation by the square-root method (paper 003 §2; Tombs & Postlethwaite 1987,
//! Laub et al. 1987): Cholesky factors P = Z Zᵀ, Q = L Lᵀ of the Gramians by Hammarling's
//! method, Lᵀ Z = U Σ Vᵀ, W = L U₁ Σ₁^{-1/2}, V = Z V₁ Σ₁^{-1/2}, G_r = (WᵀAV, WᵀB, CV), and
//! the a-priori bound ‖G − G_r‖_H∞ ≤ 2 Σ_{i>r} σᵢ. Large dense models get the factors without
//! a Schur form, by the sign function (linalg/sign_function.rs; Benner, Quintana-Ortí &
//! Quintana-Ortí, MCMDS 6, 2000): low-rank Z and L, so Lᵀ Z is small.

use std::time::Instant;

use faer::Mat;

use crate::numerics::linalg::jacobi::accurate_left_svd;
use crate::numerics::linalg::lyapunov::{controllability_factor, observability_factor};
use crate::numerics::linalg::schur::RealSchur;
use crate::numerics::linalg::sign_function::gramian_factors;
use crate::numerics::monitor::{begin_stage, Monitor};
use crate::numerics::reduction::decomposition::StrictlyProper;
use crate::numerics::reduction::TargetOrder;
use crate::numerics::Error;

/// The reduced stable part and what it was chosen from.
pub struct Truncated {
    pub reduced: StrictlyProper,
    /// Hankel singular values of the stable part, decreasing
    pub hankel: Vec<f64>,
    /// 2 Σ of the discarded ones
    pub hinf_bound: f64,
    /// X = Z Zᵀ, kept for the error measurement
    pub controllability: Mat<f64>,
    /// Y = L Lᵀ, the observability Gramian's factor (the iterative methods project with it)
    pub observability: Mat<f64>,
    pub stage_seconds: Vec<(&'static str, f64)>,
}

/// Hankel singular values below n·ε·σ₁ are rounding noise of the factors (accurate to ε
/// normwise): states behind them are neither controllable nor observable to working
/// precision and are never kept, whatever the order asks.
fn noise_level(n: usize) -> f64 {
    (n.max(1) as f64) * f64::EPSILON
}

/// Balanced truncation of a stable strictly proper part given in real Schur coordinates.
pub fn balanced_truncation(
    stable: &StrictlyProper,
    schur: &RealSchur,
    target: TargetOrder,
    monitor: &dyn Monitor,
) -> Result<Truncated, Error> {
    let mut stages = Vec::new();
    begin_stage(monitor, "Lyapunov", 0.2)?;
    let clock = Instant::now();
    let z = controllability_factor(schur, stable.b.as_ref())?;
    let l = observability_factor(schur, stable.c.as_ref())?;
    stages.push(("Lyapunov", clock.elapsed().as_secs_f64()));
    truncate(stable, z, l, target, stages, monitor)
}

/// Balanced truncation of a stable strictly proper part with a dense A (no Schur form): the
/// Gramian factors by the sign function, of the Gramians' numerical ranks. The Hankel values
/// beyond min(rank X, rank Y) are below ε·σ₁ and reported as zeros, n values as always.
pub fn balanced_truncation_dense(
    stable: &StrictlyProper,
    target: TargetOrder,
    monitor: &dyn Monitor,
) -> Result<Truncated, Error> {
    let mut stages = Vec::new();
    begin_stage(monitor, "Lyapunov", 0.2)?;
    let clock = Instant::now();
    let (a, b, c) = (stable.a.as_ref(), stable.b.as_ref(), stable.c.as_ref());
    let (z, l) = gramian_factors(a, b, c, monitor)?;
    stages.push(("Lyapunov", clock.elapsed().as_secs_f64()));
    let mut truncated = truncate(stable, z, l, target, stages, monitor)?;
    truncated.hankel.resize(stable.a.nrows(), 0.0);
    Ok(truncated)
}

/// The square-root step from the factors Z and L (any number of columns).
fn truncate(
    stable: &StrictlyProper,
    z: Mat<f64>,
    l: Mat<f64>,
    target: TargetOrder,
    mut stages: Vec<(&'static str, f64)>,
    monitor: &dyn Monitor,
) -> Result<Truncated, Error> {
    let n = stable.a.nrows();
    begin_stage(monitor, "SVD", 0.5)?;
    let clock = Instant::now();
    let product = l.transpose() * &z;
    let (u, sigmas) = accurate_left_svd(product.as_ref(), f64::EPSILON, monitor)?;
    stages.push(("SVD", clock.elapsed().as_secs_f64()));

    let order = kept_order(&sigmas, target, n)?;
    begin_stage(monitor, "projection", 0.6)?;
    let clock = Instant::now();
    let reduced = project(stable, &product, &l, &z, &u, &sigmas, order);
    stages.push(("projection", clock.elapsed().as_secs_f64()));
    let hinf_bound = 2.0 * sigmas[order..].iter().sum::<f64>();
    Ok(Truncated {
        reduced,
        hankel: sigmas,
        hinf_bound,
        controllability: z,
        observability: l,
        stage_seconds: stages,
    })
}

/// The number of states the target asks for, at most the numerically nonzero Hankel values.
fn kept_order(sigmas: &[f64], target: TargetOrder, n: usize) -> Result<usize, Error> {
    let first = sigmas.first().copied().unwrap_or(0.0);
    let resolved = sigmas
        .iter()
        .take_while(|&&s| first > 0.0 && s > noise_level(n) * first)
        .count();
    match target {
        TargetOrder::Order(k) => Ok(k.min(resolved)),
        TargetOrder::Tolerance(t) => Ok(sigmas
            .iter()
            .take(resolved)
            .take_while(|&&s| s > t * first)
            .count()),
    }
}

/// W = L U₁ Σ₁^{-1/2}, V = Z V₁ Σ₁^{-1/2} with V₁ = (LᵀZ)ᵀ U₁ Σ₁⁻¹, so that WᵀV = I.
fn project(
    m: &StrictlyProper,
    product: &Mat<f64>,
    l: &Mat<f64>,
    z: &Mat<f64>,
    u: &Mat<f64>,
    sigmas: &[f64],
    order: usize,
) -> StrictlyProper {
    let u1 = u.subcols(0, order);
    let right = product.transpose() * u1;
    let lu = l * u1;
    let w = Mat::from_fn(l.nrows(), order, |i, j| lu[(i, j)] / sigmas[j].sqrt());
    let zv = z * &right;
    let v = Mat::from_fn(z.nrows(), order, |i, j| {
        zv[(i, j)] / (sigmas[j] * sigmas[j].sqrt())
    });
    StrictlyProper {
        a: w.transpose() * &m.a * &v,
        b: w.transpose() * &m.b,
        c: &m.c * &v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::NoMonitor;

    /// G(s) = b c/(s + a): one state with Hankel singular value |b c|/(2a) (P = b²/2a,
    /// Q = c²/2a); truncation to one state is exact and to zero leaves the bound 2σ₁ = ‖G‖_H∞.
    #[test]
    fn first_order_system() {
        let (a, b, c) = (-3.0, 2.0, -1.5);
        let stable = StrictlyProper {
            a: Mat::from_fn(1, 1, |_, _| a),
            b: Mat::from_fn(1, 1, |_, _| b),
            c: Mat::from_fn(1, 1, |_, _| c),
        };
        let schur = RealSchur {
            t: stable.a.clone(),
            q: Mat::identity(1, 1),
        };
        let full = balanced_truncation(&stable, &schur, TargetOrder::Order(1), &NoMonitor).unwrap();
        let sigma = (b * c).abs() / (2.0 * a.abs());
        assert!((full.hankel[0] - sigma).abs() < 1e-15);
        let r = &full.reduced;
        assert!((r.a[(0, 0)] - a).abs() < 1e-14);
        assert!((r.b[(0, 0)] * r.c[(0, 0)] - b * c).abs() < 1e-14);
        assert!(
            (r.b[(0, 0)].abs() - r.c[(0, 0)].abs()).abs() < 1e-14,
            "balanced"
        );
        let none = balanced_truncation(&stable, &schur, TargetOrder::Order(0), &NoMonitor).unwrap();
        assert!((none.hinf_bound - (b * c).abs() / a.abs()).abs() < 1e-14);
    }

    /// A diagonal system with b = c: the Gramians of ẋ = −λᵢ xᵢ + bᵢ u, y = Σ bᵢ xᵢ are both the
    /// Cauchy matrix bᵢbⱼ/(λᵢ+λⱼ), so the Hankel singular values are its eigenvalues (P = Q).
    #[test]
    fn symmetric_diagonal_system() {
        let lambdas = [0.5, 1.0, 3.0, 8.0, 20.0];
        let bs = [1.0, 0.7, 1.3, 0.4, 2.0];
        let n = lambdas.len();
        let stable = StrictlyProper {
            a: Mat::from_fn(n, n, |i, j| if i == j { -lambdas[i] } else { 0.0 }),
            b: Mat::from_fn(n, 1, |i, _| bs[i]),
            c: Mat::from_fn(1, n, |_, j| bs[j]),
        };
        let schur = RealSchur {
            t: stable.a.clone(),
            q: Mat::identity(n, n),
        };
        let found =
            balanced_truncation(&stable, &schur, TargetOrder::Order(2), &NoMonitor).unwrap();
        let cauchy = Mat::from_fn(n, n, |i, j| bs[i] * bs[j] / (lambdas[i] + lambdas[j]));
        let mut expected: Vec<f64> = cauchy
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .unwrap()
            .into_iter()
            .collect();
        expected.sort_by(|a, b| b.total_cmp(a));
        for (k, (f, e)) in found.hankel.iter().zip(&expected).enumerate() {
            assert!((f - e).abs() < 1e-13 * expected[0], "σ_{k}: {f} vs {e}");
        }
        assert_eq!(found.reduced.a.nrows(), 2);
        let bound: f64 = 2.0 * expected[2..].iter().sum::<f64>();
        assert!((found.hinf_bound - bound).abs() < 1e-13);
    }
}
