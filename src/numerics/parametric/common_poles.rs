//! Common-pole minimum-state model over Mach: Karpel's Q(p, M) ≈ Σ A_c(M) p^c + D(M)(pI − R)⁻¹E p
//! (Karpel 1982; Tiffany & Adams 1988, NASA TP-2776), R and E shared, A_c, D interpolated by paper 000 eq. (10).
//!
//! The lag roots R = diag(bⱼ) and the input factor E are fitted jointly to every training Mach: stacking the Mach
//! numbers' responses as rows of one tall matrix [c₁Q₁; …; c_PQ_P] turns the joint problem into
//! one minimum-state fit whose output rows are (Mach, output) pairs — its variable projection
//! eliminates every Mach's (A_c, D) and optimizes (ln b, E) for all of them at once
//! (`realization::lag_optimization`), so the machinery is the non-parametric one. The factors
//! c_m weigh each Mach by what a fit of the same size reaches there alone (`mach_weights`),
//! then are reweighted by Lawson's rule until the worst Mach relative to that is least
//! (`balanced_fit`: minimax over Mach). With R and E fixed, each Mach's (A_c, D) is then fitted to its own data with its own
//! relative weights by linear least squares (`per_mach`), and an instance is the barycentric Lagrange interpolation
//! of those coefficients at the training nodes (Chebyshev–Lobatto in the reference data, where
//! Lagrange interpolation is well conditioned; a smoothing spline would not reproduce the
//! training data). Every instance has the poles −bⱼ < 0: stable at every Mach by construction,
//! with one state per lag.

use faer::{c64, Mat};

use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::normalized_error;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::monitor::{checkpoint, CancelOnly};
use crate::numerics::parametric::lagrange::{barycentric_weights, lagrange_coefficients};
use crate::numerics::parametric::model::leave_one_mach_out;
use crate::numerics::parametric::ParametricModel;
#[cfg(test)]
use crate::numerics::realization::alternate;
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
    let (local, factors) = fitted(model, &spec, monitor)?;
    model.pole_count = Some(local.first().map_or(0, PoleResidue::order));
    model.local_ode = local;
    model.validation = if model.options.validate {
        leave_one_mach_out(model, monitor, |m, monitor| {
            held_out_at(model, m, &factors, &spec, monitor)
        })?
    } else {
        None
    };
    Ok(())
}

/// Every training Mach's minimum-state model with the common lags and E (what `build` keeps),
/// without the leave-one-Mach-out error, and the Mach factors of the joint fit: the local
/// models of an LPV model.
pub fn local_models(
    model: &ParametricModel,
    monitor: &dyn Monitor,
) -> Result<(Vec<PoleResidue>, Vec<f64>), Error> {
    let (lags, optimize) = lag_spec(&model.options)?;
    let spec = LagChoice {
        lags: &lags,
        degree: model.options.polynomial_degree,
        optimize,
    };
    fitted(model, &spec, monitor)
}

/// The local models of the training Mach numbers other than `m`, with the lags and E fitted
/// jointly to them alone (the full fit's Mach `factors`): what a model built without Mach `m`
/// would hold.
pub fn local_models_without(
    model: &ParametricModel,
    m: usize,
    factors: &[f64],
    monitor: &dyn Monitor,
) -> Result<Vec<PoleResidue>, Error> {
    let (lags, optimize) = lag_spec(&model.options)?;
    let spec = LagChoice {
        lags: &lags,
        degree: model.options.polynomial_degree,
        optimize,
    };
    Ok(refitted_without(model, m, factors, &spec, monitor)?.1)
}

/// The per-Mach models and the Mach factors of the joint fit.
fn fitted(
    model: &ParametricModel,
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<(Vec<PoleResidue>, Vec<f64>), Error> {
    let (shared, factors) = shared_lags(model, spec, monitor)?;
    let local = per_mach(&model.omegas, &model.samples, &shared)?;
    Ok((local, factors))
}

/// The joint fit (roots and E shared by every Mach) and its balanced Mach factors.
fn shared_lags(
    model: &ParametricModel,
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<(LagFit, Vec<f64>), Error> {
    let weights = mach_weights(&model.omegas, &model.samples, spec, monitor)?;
    checkpoint(monitor, 0.2)?;
    let balanced = balanced_fit(
        &model.omegas,
        &model.samples,
        &weights,
        spec,
        BALANCE_SWEEPS,
        monitor,
    )?;
    checkpoint(monitor, 0.3)?;
    Ok(balanced)
}

/// Lawson reweightings of `balanced_fit` after the first joint fit. Chosen before measuring
/// (not tuned on the check data): each sweep is one more joint fit, and on possio_train.json
/// the best fit was found within 3 (6 sweeps, measured with another start, kept the fit of
/// sweep ≤ 3 at 8 and at 12 lags).
const BALANCE_SWEEPS: usize = 3;

/// The joint fit whose worst training Mach, relative to what that Mach reaches alone, is
/// least (minimax over Mach, by Lawson's iteratively reweighted least squares): after each
/// joint fit every Mach's ratio r_m = error_m/ε_m of its own (A_c, D) refit (`per_mach`) is
/// measured and its factor reweighted, c_m² ← c_m² · r_m, so that Mach numbers left far from
/// what they reach alone count more in the next fit; of the `sweeps` + 1 fits, the one with
/// the lowest worst ratio is kept with its factors. The plain sum Σ (error_m/ε_m)² lets the
/// low-Mach end (whose lags differ from the rest's) lose: on possio_train.json the worst
/// ratio is 5.6 at 8 lags (Mach 0.1) and 5.2 at 12, 3.9 and 2.9 after the reweighting.
fn balanced_fit(
    omegas: &[f64],
    samples: &[Vec<Mat<c64>>],
    weights: &[f64],
    spec: &LagChoice<'_>,
    sweeps: usize,
    monitor: &dyn Monitor,
) -> Result<(LagFit, Vec<f64>), Error> {
    let mut factors = weights.to_vec();
    let mut best: Option<(f64, LagFit, Vec<f64>)> = None;
    for _ in 0..=sweeps {
        let shared = joint_fit(omegas, samples, &factors, spec, monitor)?;
        let ratios = ratios_to_alone(omegas, samples, weights, &shared)?;
        let worst = ratios.iter().copied().fold(0.0, f64::max);
        if best.as_ref().is_none_or(|b| worst < b.0) {
            best = Some((worst, shared, factors.clone()));
        }
        for (c, r) in factors.iter_mut().zip(&ratios) {
            *c *= r.sqrt();
        }
    }
    best.map(|(_, shared, factors)| (shared, factors))
        .ok_or(Error::NoConvergence("common-pole joint fit"))
}

/// error_m/ε_m at every training Mach for the per-Mach refits with the shared lags and E;
/// ε_m = 1/(c_m maxₖ‖Q_m‖_F) from the factors of `mach_weights`.
fn ratios_to_alone(
    omegas: &[f64],
    samples: &[Vec<Mat<c64>>],
    weights: &[f64],
    shared: &LagFit,
) -> Result<Vec<f64>, Error> {
    let local = per_mach(omegas, samples, shared)?;
    let mut ratios = Vec::with_capacity(local.len());
    for ((model, values), &c) in local.iter().zip(samples).zip(weights) {
        let fitted = Evaluator::from_pole_residue(model).eval_imaginary_axis(omegas)?;
        ratios.push(normalized_error(values, &fitted)? * c / unit_factor(values));
    }
    Ok(ratios)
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
/// weights, the shared roots and E fixed: linear in the data, so the coefficients vary with
/// Mach as smoothly as the data do, and their interpolation is that of the data (measured on
/// possio_train.json: the interpolated instance at Mach 0.15 and 0.52 equals, to three
/// digits, the fit of these lags and E to the training data interpolated in Mach).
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

/// The normalized error at training Mach `m` of the model fitted without it: the lags, E and
/// coefficients refitted to the others, the instance at M_m interpolated from them.
fn held_out_at(
    model: &ParametricModel,
    m: usize,
    factors: &[f64],
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<f64, Error> {
    let (mach, local) = refitted_without(model, m, factors, spec, monitor)?;
    let phi = lagrange_coefficients(&mach, &barycentric_weights(&mach), model.mach[m]);
    let values = Evaluator::from_pole_residue(&interpolate(&local, &phi))
        .eval_imaginary_axis(&model.omegas)?;
    normalized_error(&model.samples[m], &values)
}

/// The training Mach numbers other than `m` and their local models, the lags and E refitted
/// to them with the full fit's factors.
fn refitted_without(
    model: &ParametricModel,
    m: usize,
    factors: &[f64],
    spec: &LagChoice<'_>,
    monitor: &dyn Monitor,
) -> Result<(Vec<f64>, Vec<PoleResidue>), Error> {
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
        .map(|k| factors[k])
        .collect();
    let shared = joint_fit(&model.omegas, &samples, &weights, spec, monitor)?;
    let local = per_mach(&model.omegas, &samples, &shared)?;
    Ok((mach, local))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::dataset::validate_dataset;
    use crate::contract::options::parse_realize_options;
    use crate::numerics::model::Model;
    use crate::numerics::models::data::FrequencyData;
    use crate::numerics::NoMonitor;
    use serde_json::json;

    fn data(name: &str) -> FrequencyData {
        let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        validate_dataset(&v).unwrap().data
    }

    fn error_of(model: &PoleResidue, omegas: &[f64], values: &[Mat<c64>]) -> f64 {
        let fitted = Evaluator::from_pole_residue(model)
            .eval_imaginary_axis(omegas)
            .unwrap();
        normalized_error(values, &fitted).unwrap()
    }

    fn data_in_mach(samples: &[Vec<Mat<c64>>], phi: &[f64]) -> Vec<Mat<c64>> {
        (0..samples[0].len())
            .map(|k| {
                let mut h = Mat::<c64>::zeros(samples[0][k].nrows(), samples[0][k].ncols());
                for (s, &w) in samples.iter().zip(phi) {
                    h += &s[k] * faer::Scale(c64::new(w, 0.0));
                }
                h
            })
            .collect()
    }

    fn oracle(check: &FrequencyData, k: usize, states: usize) -> f64 {
        let values = &check.samples[k].values;
        let oracle_job = parse_realize_options(Some(&json!({
            "method": "minimum_state", "states": states, "optimize_lags": true,
            "validation": false
        })))
        .unwrap();
        let single = FrequencyData {
            unit: check.unit,
            frequencies: check.frequencies.clone(),
            samples: vec![crate::numerics::models::data::Sample {
                mach: None,
                values: values.clone(),
            }],
            warnings: Vec::new(),
        };
        let oracle = match crate::numerics::jobs::realize(&single, &oracle_job, &NoMonitor).unwrap()
        {
            Model::Linear(m) => m.ode.unwrap(),
            Model::Parametric(_) => unreachable!(),
        };
        let oracle_values = Evaluator::from_state_space(&oracle)
            .eval_imaginary_axis(&check.angular_frequencies())
            .unwrap();
        normalized_error(values, &oracle_values).unwrap()
    }

    /// Issue 26's diagnosis (--ignored --nocapture), as ratios to (c) the oracle (a
    /// minimum-state fit of the same size made on the check data): at each check Mach, (a) the
    /// shared lags and E with (A_c, D) fitted to the check data (the best those lags allow;
    /// with E refitted too, what per-Mach input factors would allow), (b) the interpolated
    /// instance, and the shared lags and E fitted to the training data interpolated in Mach
    /// (equal to (b): the Mach interpolation loses nothing, the training grid does); without
    /// and with the Lawson reweighting.
    #[test]
    #[ignore = "slow (eight joint fits and four oracles); prints issue 26's diagnosis"]
    fn the_gap_to_the_oracle_is_the_training_grid_not_the_interpolation_in_mach() {
        let train = data("possio_train.json");
        let check = data("possio_check.json");
        let check_omegas = check.angular_frequencies();
        for states in [8usize, 12] {
            let oracles = [oracle(&check, 0, states), oracle(&check, 1, states)];
            let job = parse_realize_options(Some(&json!({
                "parametric": {"method": "common_poles"}, "states": states, "validation": false
            })))
            .unwrap();
            let model = crate::numerics::parametric::build(
                &train,
                job.parametric.unwrap(),
                &job.options,
                &NoMonitor,
            )
            .unwrap();
            let (lags, _) = lag_spec(&model.options).unwrap();
            let spec = LagChoice {
                lags: &lags,
                degree: model.options.polynomial_degree,
                optimize: true,
            };
            let weights = mach_weights(&model.omegas, &model.samples, &spec, &NoMonitor).unwrap();
            for sweeps in [0, BALANCE_SWEEPS] {
                let clock = std::time::Instant::now();
                let (shared, _) = balanced_fit(
                    &model.omegas,
                    &model.samples,
                    &weights,
                    &spec,
                    sweeps,
                    &NoMonitor,
                )
                .unwrap();
                let took = clock.elapsed();
                let ratios =
                    ratios_to_alone(&model.omegas, &model.samples, &weights, &shared).unwrap();
                let worst = ratios.iter().copied().fold(0.0, f64::max);
                println!(
                    "{states} states, {sweeps} Lawson sweeps ({took:?}): roots {:?}; worst \
                     training ratio to the Mach alone {worst:.2}; ratios {ratios:.2?}",
                    shared.roots
                );
                let local = per_mach(&model.omegas, &model.samples, &shared).unwrap();
                for (k, oracle) in oracles.iter().enumerate() {
                    let mach = check.samples[k].mach.unwrap();
                    let values = &check.samples[k].values;
                    let refit = |values: &[Mat<c64>], omegas: &[f64], free_e: bool| {
                        let data = Weighted::new(&FitSet { omegas, values }).unwrap();
                        let (roots, e) = (shared.roots.clone(), shared.e.clone());
                        let degree = shared.poly.len() - 1;
                        let fit = if free_e {
                            alternate(&data, roots, degree, e, &NoMonitor, (0.0, 1.0))
                        } else {
                            project(&data, degree, roots, e)
                        };
                        to_pole_residue(&fit.unwrap())
                    };
                    let ratio = |m: &PoleResidue| error_of(m, &check_omegas, values) / oracle;
                    let phi = lagrange_coefficients(&model.mach, &model.weights, mach);
                    let interpolated = data_in_mach(&model.samples, &phi);
                    let instance = ratio(&interpolate(&local, &phi));
                    let of_interpolated_data = ratio(&refit(&interpolated, &model.omegas, false));
                    println!(
                        "  Mach {mach:.2}, oracle {oracle:.3e}: (a) A_c, D fitted to the check \
                         data {:.2}; with E too {:.2}; (b) interpolated instance {instance:.2}; \
                         the lags and E fitted to the training data interpolated in Mach \
                         {of_interpolated_data:.2}",
                        ratio(&refit(values, &check_omegas, false)),
                        ratio(&refit(values, &check_omegas, true)),
                    );
                    // the per-Mach fit is linear in the data but for its relative weights, so
                    // interpolating its coefficients is nearly fitting the interpolated data
                    assert!(
                        (instance / of_interpolated_data - 1.0).abs() < 1e-2,
                        "{states} states, Mach {mach}: {instance} vs {of_interpolated_data}"
                    );
                }
            }
        }
    }
}
