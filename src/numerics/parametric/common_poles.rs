//! Common-pole minimum-state model over Mach: Karpel's Q(p, M) ≈ Σ A_c(M) p^c + D(M)(pI − R)⁻¹E p
//! (Karpel 1982; Tiffany & Adams 1988, NASA TP-2776), R and E shared, A_c, D interpolated by paper 000 eq. (10).
//!
//! The lag roots R = diag(bⱼ) and the input factor E are fitted jointly to every training Mach: stacking the Mach
//! numbers' responses as rows of one tall matrix [c₁Q₁; …; c_PQ_P] turns the joint problem into
//! one minimum-state fit whose output rows are (Mach, output) pairs — its variable projection
//! eliminates every Mach's (A_c, D) and optimizes (ln b, E) for all of them at once
//! (`realization::lag_optimization`), so the machinery is the non-parametric one. The factors
//! c_m weigh each Mach by what a fit of the same size reaches there alone (`mach_weights`).
//! With R and E fixed, each Mach's (A_c, D) is then fitted to its own data with its own
//! relative weights by linear least squares (`per_mach`), and an instance is the barycentric Lagrange interpolation
//! of those coefficients at the training nodes (Chebyshev–Lobatto in the reference data, where
//! Lagrange interpolation is well conditioned; a smoothing spline would not reproduce the
//! training data). Every instance has the poles −bⱼ < 0: stable at every Mach by construction,
//! with one state per lag.

use faer::{c64, Mat};

use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::normalized_error;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::quality::{HeldOut, Scheme};
use crate::numerics::monitor::{checkpoint, CancelOnly};
use crate::numerics::parametric::lagrange::{barycentric_weights, lagrange_coefficients};
use crate::numerics::parametric::ParametricModel;
use crate::numerics::realization::FitSet;
use crate::numerics::realization::RealizeOptions;
use crate::numerics::realization::{
    minimum_state, minimum_state_fit, to_pole_residue, MinimumStateOptions,
};
use crate::numerics::realization::{project, LagFit};
use crate::numerics::realization::{FitMethod, Selection};
use crate::numerics::realization::{Lags, Weighted};
use crate::numerics::{Error, Monitor};

/// The lags of a common-pole model and whether to optimize them: `lags`, or `states` lags
/// placed by the default rule.
pub fn lag_spec(options: &RealizeOptions) -> Result<(Lags, bool), Error> {
    let FitMethod::MinimumState {
        lags,
        optimize_lags,
    } = &options.method
    else {
        return Err(Error::option(
            "method",
            "common_poles fits minimum-state lags (\"minimum_state\")",
        ));
    };
    match (lags, options.selection) {
        (Some(Lags::Count(n)), Selection::States(s)) if *n != s => Err(Error::option(
            "states",
            format!("a common-pole model has one state per lag: {s} states but {n} lags"),
        )),
        (Some(l), _) => Ok((l.clone(), *optimize_lags)),
        (None, Selection::States(n)) => Ok((Lags::Count(n), *optimize_lags)),
        _ => Err(Error::option(
            "states",
            "a common-pole model needs `states` or `lags`",
        )),
    }
}

/// Fits the common lags and every training Mach's coefficients; with `validate`, the
/// leave-one-Mach-out error.
pub fn build(model: &mut ParametricModel, monitor: &dyn Monitor) -> Result<(), Error> {
    let (lags, optimize) = lag_spec(&model.options)?;
    let degree = model.options.polynomial_degree;
    let spec = LagChoice {
        lags: &lags,
        degree,
        optimize,
    };
    let (local, weights) = fitted(model, &spec, monitor)?;
    model.pole_count = Some(local.first().map_or(0, PoleResidue::order));
    model.local_ode = local;
    model.validation = if model.options.validate {
        leave_one_mach_out(model, &weights, &spec, monitor)?
    } else {
        None
    };
    Ok(())
}

/// Every training Mach's minimum-state model with the common lags and E (what `build` keeps),
/// without the leave-one-Mach-out error: the local models of an LPV model.
pub fn local_models(
    model: &ParametricModel,
    monitor: &dyn Monitor,
) -> Result<Vec<PoleResidue>, Error> {
    let (lags, optimize) = lag_spec(&model.options)?;
    let spec = LagChoice {
        lags: &lags,
        degree: model.options.polynomial_degree,
        optimize,
    };
    Ok(fitted(model, &spec, monitor)?.0)
}

/// The per-Mach models and the Mach weights of the joint fit.
fn fitted(
    model: &ParametricModel,
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<(Vec<PoleResidue>, Vec<f64>), Error> {
    let weights = mach_weights(&model.omegas, &model.samples, spec, monitor)?;
    checkpoint(monitor, 0.2)?;
    let shared = joint_fit(&model.omegas, &model.samples, &weights, spec, monitor)?;
    checkpoint(monitor, 0.3)?;
    Ok((per_mach(&model.omegas, &model.samples, &shared)?, weights))
}

/// The lags asked for, the polynomial degree and whether the lags are optimized.
struct LagChoice<'a> {
    lags: &'a Lags,
    degree: usize,
    optimize: bool,
}

impl LagChoice<'_> {
    fn options(&self) -> MinimumStateOptions {
        MinimumStateOptions {
            lags: self.lags.clone(),
            polynomial_degree: self.degree,
            optimize_lags: self.optimize,
            polish_lags: true,
        }
    }
}

/// Each Mach's factor c_m in the stacked fit: 1/(maxₖ‖Q_m(iωₖ)‖_F · ε_m), with ε_m the
/// normalized error (paper 001 eq. 53) of a minimum-state fit with the same lags to that Mach
/// alone. The joint cost is then Σ_m (error_m/ε_m)², each Mach's error measured against what
/// a model of the same size could reach there: lags common to Mach numbers that ask for
/// different lag dynamics (few at low Mach, near incompressible flow; more where the
/// compressible lags spread) are shared in proportion, not to the Mach whose response is
/// largest or easiest. ε_m is floored at machine precision (exactly fitted data).
fn mach_weights(
    omegas: &[f64],
    samples: &[Vec<Mat<c64>>],
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<Vec<f64>, Error> {
    let cancel = CancelOnly(monitor);
    let alone = |values: &Vec<Mat<c64>>| -> Result<f64, Error> {
        let fit = FitSet { omegas, values };
        let model = minimum_state(&fit, &spec.options(), &cancel)?;
        let fitted = Evaluator::from_pole_residue(&model).eval_imaginary_axis(omegas)?;
        let epsilon = normalized_error(values, &fitted)?.max(f64::EPSILON);
        Ok(unit_factor(values) / epsilon)
    };
    crate::numerics::threads::map_parallel(samples, alone, || {
        Err(Error::NoConvergence(
            "a single-Mach minimum-state fit (it panicked)",
        ))
    })
    .into_iter()
    .collect()
}

/// The lags and E shared by every Mach: one minimum-state fit of the stacked responses
/// [c₁Q₁; …; c_PQ_P].
fn joint_fit(
    omegas: &[f64],
    samples: &[Vec<Mat<c64>>],
    factors: &[f64],
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<LagFit, Error> {
    let stacked: Vec<Mat<c64>> = (0..omegas.len())
        .map(|k| stack(samples.iter().map(|s| &s[k]), factors))
        .collect();
    let fit = FitSet {
        omegas,
        values: &stacked,
    };
    minimum_state_fit(&fit, &spec.options(), monitor)
}

/// 1/maxₖ‖Hₖ‖_F, or 1 when the response is zero.
fn unit_factor(values: &[Mat<c64>]) -> f64 {
    let top = values.iter().map(|h| h.norm_l2()).fold(0.0, f64::max);
    if top > 0.0 && top.is_finite() {
        1.0 / top
    } else {
        1.0
    }
}

/// [c₁H₁; …; c_PH_P].
fn stack<'a>(blocks: impl Iterator<Item = &'a Mat<c64>>, factors: &[f64]) -> Mat<c64> {
    let blocks: Vec<&Mat<c64>> = blocks.collect();
    let (n_y, n_u) = (blocks[0].nrows(), blocks[0].ncols());
    Mat::from_fn(blocks.len() * n_y, n_u, |r, l| {
        blocks[r / n_y][(r % n_y, l)] * factors[r / n_y]
    })
}

/// Every Mach's (A_c, D) by linear least squares on its own data with its own relative
/// weights, the shared roots and E fixed. (Refitting E per Mach as well lowers the training
/// error, but the rank-one factors dⱼ, eⱼ are then defined up to a scale and sign per Mach and
/// per lag, and their interpolation in Mach is not continuous: measured, the instances between
/// training Mach values were far off.)
fn per_mach(
    omegas: &[f64],
    samples: &[Vec<Mat<c64>>],
    shared: &LagFit,
) -> Result<Vec<PoleResidue>, Error> {
    let degree = shared.poly.len() - 1;
    samples
        .iter()
        .map(|values| {
            let data = Weighted::new(&FitSet { omegas, values })?;
            let local = project(&data, degree, shared.roots.clone(), shared.e.clone())?;
            Ok(to_pole_residue(&local))
        })
        .collect()
}

/// Σ φ_m (residues, D0, D1, D2)_m: the poles and input factors are the same at every Mach.
pub fn interpolate(local: &[PoleResidue], phi: &[f64]) -> PoleResidue {
    let combine = |pick: &dyn Fn(&PoleResidue) -> &Mat<f64>| {
        let first = pick(&local[0]);
        let mut out = Mat::<f64>::zeros(first.nrows(), first.ncols());
        for (model, &w) in local.iter().zip(phi) {
            if w != 0.0 {
                out += pick(model) * faer::Scale(w);
            }
        }
        out
    };
    let mut out = local[0].clone();
    for (j, term) in out.real_terms.iter_mut().enumerate() {
        term.c = combine(&|m| &m.real_terms[j].c);
    }
    out.d0 = combine(&|m| &m.d0);
    out.d1 = combine(&|m| &m.d1);
    out.d2 = combine(&|m| &m.d2);
    out
}

/// Each interior training Mach left out in turn: the lags, E and coefficients refitted to the
/// others, the instance at the left-out Mach interpolated from them and compared with its data
/// (normalized error, paper 001 eq. 53). The end Mach values are not left out: without them
/// the instance would be extrapolated, which a model over [M_min, M_max] never is. None with
/// fewer than three training Mach values.
fn leave_one_mach_out(
    model: &ParametricModel,
    weights: &[f64],
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<Option<HeldOut>, Error> {
    let count = model.mach.len();
    if count < 3 {
        return Ok(None);
    }
    let interior: Vec<usize> = (1..count - 1).collect();
    let cancel = CancelOnly(monitor);
    let errors: Vec<Result<f64, Error>> = crate::numerics::threads::map_parallel(
        &interior,
        |&m| held_out_at(model, m, weights, spec, &cancel),
        || {
            Err(Error::NoConvergence(
                "a leave-one-Mach-out fit (it panicked)",
            ))
        },
    );
    let errors: Vec<f64> = errors.into_iter().collect::<Result<_, _>>()?;
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let spread = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    Ok(Some(HeldOut {
        error: errors.iter().copied().fold(0.0, f64::max),
        mean,
        standard_error: (spread / n).sqrt(),
        scheme: Scheme::LeaveOneMachOut,
        refits: errors.len(),
        points: errors.len() * model.omegas.len(),
        refinement: None,
        alternatives: Vec::new(),
    }))
}

/// The normalized error at training Mach `m` of the model fitted without it.
fn held_out_at(
    model: &ParametricModel,
    m: usize,
    weights: &[f64],
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<f64, Error> {
    let keep = |k: &usize| *k != m;
    let samples: Vec<Vec<Mat<c64>>> = (0..model.mach.len())
        .filter(keep)
        .map(|k| model.samples[k].clone())
        .collect();
    let mach: Vec<f64> = (0..model.mach.len())
        .filter(keep)
        .map(|k| model.mach[k])
        .collect();
    let weights: Vec<f64> = (0..model.mach.len())
        .filter(keep)
        .map(|k| weights[k])
        .collect();
    let shared = joint_fit(&model.omegas, &samples, &weights, spec, monitor)?;
    let local = per_mach(&model.omegas, &samples, &shared)?;
    let phi = lagrange_coefficients(&mach, &barycentric_weights(&mach), model.mach[m]);
    let values = Evaluator::from_pole_residue(&interpolate(&local, &phi))
        .eval_imaginary_axis(&model.omegas)?;
    normalized_error(&model.samples[m], &values)
}
