//! Which model to return: the size a request fixes (`order`/`tolerance`, `states`) or one chosen
//! by held-out error (`order: "auto"`, `max_states`), for the Loewner fits and the incumbents.

use std::time::Instant;

use faer::{c64, Mat};

use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::{max_abs_error, normalized_error, relative_errors};
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::quality::{Candidate, ComparisonRow, HeldOut, Quality, Refinement};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::StateSpace;
use crate::numerics::monitor::{begin_stage, checkpoint};
use crate::numerics::realization::lags::Lags;
use crate::numerics::realization::loewner_realization::realize_response;
use crate::numerics::realization::minimal_state::{fit_states_cached, unknowns, FitCache, Search};
use crate::numerics::realization::minimum_state::{minimum_state, MinimumStateOptions};
use crate::numerics::realization::options::{FitMethod, RealizeOptions, RealizedModel, Selection};
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::realization::roger::{roger, RogerOptions};
use crate::numerics::realization::subspace::{Complement, SubspaceMethod, SubspaceOptions};
use crate::numerics::realization::subspace_family::identify;
use crate::numerics::realization::validation::{held_out_error, held_out_errors_unless, Partial};
use crate::numerics::{Error, Form, Monitor, NoMonitor};

/// A held-out minimum that has stood for this many larger candidates ends an automatic sweep:
/// the held-out error of ever larger models only grows once they start to interpolate.
const PATIENCE: usize = 3;

/// What one fit produced, before its quality is measured.
struct Fitted {
    ode: PoleResidue,
    /// a minimal-state fit's stages, `ode` (the minimax one) among them; empty otherwise
    stages: Vec<(Refinement, PoleResidue)>,
    descriptor: Option<StateSpace>,
    singular_values: Vec<f64>,
}

/// Realizes one response with the method and selection of `options`.
pub fn realize_selected(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    // the fits of this request share their Loewner starts (`FitCache`)
    let cache = FitCache::default();
    if matches!(options.method, FitMethod::Subspace { .. })
        && options.selection == Selection::Loewner
    {
        let model = realize_subspace(response, options, options.order, monitor)?;
        let refit = |kept: &Response| -> Result<Evaluator, Error> {
            Ok(realize_subspace(kept, options, options.order, &NoMonitor)?.evaluator(Form::Ode))
        };
        let validation = match options.validate {
            true => undefined_if_unfittable(held_out_error(response, &refit, monitor))?,
            false => None,
        };
        return finish(model, response, validation, Vec::new());
    }
    let (chosen, candidates, validation) = match options.selection {
        Selection::Loewner if options.method == FitMethod::Loewner => {
            let model = realize_response(response, options, monitor)?;
            let validation = validate(response, options, monitor)?;
            return finish(model, response, validation, Vec::new());
        }
        Selection::Loewner | Selection::Auto => select(response, options, None, &cache, monitor)?,
        Selection::States(states) => {
            check_states(options, states, shape(&response.values))?;
            (Chosen::States(vec![states]), Vec::new(), None)
        }
        Selection::MaxStates { max, target } => {
            select(response, options, Some((max, target)), &cache, monitor)?
        }
    };
    let preference = match chosen {
        Chosen::Loewner(model) => {
            return finish(*model, response, validation, candidates);
        }
        Chosen::States(preference) => preference,
    };
    // a size the sweep chose was validated with the quick search: the model returned is fitted,
    // and validated again, with the thorough one
    begin_stage(monitor, "final fit and held-out error", 0.8)?;
    // a number of states asked for gets the stage that predicts best; a choice made for the
    // user also keeps its fit error honest
    let ratio = match options.selection {
        Selection::States(_) => None,
        _ => options.max_validation_ratio,
    };
    let settled = settle_first_honest(response, options, &preference, ratio, &cache, monitor)?;
    let model = RealizedModel {
        form: Form::Ode,
        descriptor: settled.fitted.descriptor,
        ode: settled.fitted.ode,
        quality: Quality {
            singular_values: settled.fitted.singular_values,
            ..Quality::default()
        },
        tangential: options.tangential,
    };
    finish(model, response, settled.held, candidates)
}

enum Chosen {
    /// the tolerance model of the Loewner pipeline, which the data determine
    Loewner(Box<RealizedModel>),
    /// numbers of states, the preferred first, then those to try if its thorough fit does
    /// not keep the held-out error within the ratio
    States(Vec<usize>),
}

/// The thorough fit of the first size in `preference` whose held-out error is within `ratio`
/// times its fit error; the first size's if none is.
fn settle_first_honest(
    response: &Response,
    options: &RealizeOptions,
    preference: &[usize],
    ratio: Option<f64>,
    cache: &FitCache,
    monitor: &dyn Monitor,
) -> Result<Settled, Error> {
    let mut first = None;
    for &states in preference {
        let settled = fit_and_validate(
            response,
            options,
            states,
            Search::Thorough,
            ratio,
            cache,
            None,
            monitor,
        )?;
        let honest = match (ratio, &settled.held) {
            (Some(r), Some(h)) => h.error <= r * settled.fit_error,
            _ => true,
        };
        if honest {
            return Ok(settled);
        }
        first.get_or_insert(settled);
    }
    first.ok_or(Error::InvalidData("no number of states to fit".into()))
}

/// An automatic choice. Loewner first tries its tolerance model: if the data determine it
/// (each of its unknowns has two real equations or more), that model is returned. Otherwise,
/// and for the incumbents, the numbers of states are swept and the one-standard-error rule
/// chooses among them; with a target, the fewest states that reach it.
fn select(
    response: &Response,
    options: &RealizeOptions,
    bound: Option<(usize, Option<f64>)>,
    cache: &FitCache,
    monitor: &dyn Monitor,
) -> Result<(Chosen, Vec<Candidate>, Option<HeldOut>), Error> {
    let (n_y, n_u) = shape(&response.values);
    let equations = 2 * response.omegas.len() * n_y * n_u;
    if bound.is_none() && options.method == FitMethod::Loewner {
        let tolerance = RealizeOptions {
            selection: Selection::Loewner,
            order: None,
            ..options.clone()
        };
        let model = realize_response(response, &tolerance, monitor)?;
        if 2 * unknowns(model.ode.order(), n_y, n_u, options.polynomial_degree) <= equations {
            let validation = validate(response, &tolerance, monitor)?;
            return Ok((Chosen::Loewner(Box::new(model)), Vec::new(), validation));
        }
    }
    let largest = largest_determined(equations, n_y, n_u, options.polynomial_degree);
    let largest = bound.map_or(largest, |(max, _)| max.min(largest.max(1)));
    let counts = match fixed_size(&options.method, n_y, n_u) {
        Some(states) => vec![states],
        None => sweep_counts(largest, step_of(&options.method, n_y, n_u)),
    };
    if counts.is_empty() {
        return Err(Error::option(
            "max_states",
            format!(
                "the data ({} frequencies of a {n_y} × {n_u} matrix) determine no model of this \
                 method with so few states",
                response.omegas.len()
            ),
        ));
    }
    let target = bound.and_then(|(_, t)| t);
    let mut candidates: Vec<Candidate> = Vec::new();
    let mut tried: Vec<(usize, f64, HeldOut)> = Vec::new();
    let mut best_mean = f64::INFINITY;
    let mut since_best = 0;
    for (n, &states) in counts.iter().enumerate() {
        checkpoint(monitor, 0.9 * n as f64 / counts.len() as f64)?;
        let ratio = options.max_validation_ratio;
        let abandon = ratio
            .filter(|r| tried.iter().any(|(_, fit, h)| h.error <= r * fit))
            .map(|ratio| Abandon {
                ratio,
                best_mean,
                target,
                mean_matters: mean_matters(target, since_best, counts.len() - n - 1),
            });
        let settled = match fit_and_validate(
            response,
            options,
            states,
            Search::Quick,
            ratio,
            cache,
            abandon,
            monitor,
        ) {
            Ok(settled) => settled,
            Err(Error::Cancelled) => return Err(Error::Cancelled),
            Err(_) => continue,
        };
        let (fit_error, held) = (settled.fit_error, settled.held);
        let value = held.as_ref().map(|h| h.error);
        candidates.push(Candidate {
            states,
            fit_error,
            validation_error: value,
        });
        if settled.abandoned {
            // its mean would not have been a new best (`Abandon`)
            since_best += 1;
            if target.is_none() && since_best >= PATIENCE {
                break;
            }
            continue;
        }
        let Some(held) = held else {
            continue;
        };
        if target.is_some_and(|t| held.error <= t) {
            return Ok((Chosen::States(vec![states]), candidates, Some(held)));
        }
        if held.mean < best_mean {
            (best_mean, since_best) = (held.mean, 0);
        } else {
            since_best += 1;
        }
        tried.push((states, fit_error, held));
        if target.is_none() && since_best >= PATIENCE {
            break;
        }
    }
    let ratio = options.max_validation_ratio;
    match one_standard_error_choice(tried.clone(), ratio) {
        Some((states, held)) => {
            let preference = std::iter::once(states)
                .chain(fallbacks(tried, ratio, states))
                .collect();
            Ok((Chosen::States(preference), candidates, Some(held)))
        }
        None => match candidates.first() {
            Some(c) => Ok((Chosen::States(vec![c.states]), candidates, None)),
            None => Err(Error::InvalidData(
                "no number of states could be fitted to these data".into(),
            )),
        },
    }
}

/// The final fit searches harder than the sweep, and usually fits the data more closely than
/// the sweep's fit of the same size did: its held-out error can then exceed the ratio. The
/// sizes tried next are the other ones the sweep found within the ratio, by mean held-out
/// error, at most this many of them (each is a thorough fit and validation).
const FALLBACKS: usize = 2;

fn fallbacks(tried: Vec<(usize, f64, HeldOut)>, ratio: Option<f64>, chosen: usize) -> Vec<usize> {
    let Some(r) = ratio else {
        return Vec::new();
    };
    let mut others: Vec<(usize, f64, HeldOut)> = tried
        .into_iter()
        .filter(|(s, fit, h)| *s != chosen && h.error <= r * fit)
        .collect();
    others.sort_by(|a, b| a.2.mean.total_cmp(&b.2.mean));
    others
        .into_iter()
        .take(FALLBACKS)
        .map(|(s, _, _)| s)
        .collect()
}

/// The fewest states whose mean held-out error is within one standard error of the smallest
/// mean: the one-standard-error rule of cross-validation (Breiman et al. 1984; Hastie,
/// Tibshirani & Friedman §7.10) — models the held-out errors cannot tell apart from the best,
/// of which the simplest generalizes most reliably. With `ratio`, only the models whose
/// held-out error is at most `ratio` times their fit error take part, if any does: a model
/// that predicts much worse between the samples than at them has begun to interpolate, and
/// its fit error would mislead whoever reads it.
fn one_standard_error_choice(
    tried: Vec<(usize, f64, HeldOut)>,
    ratio: Option<f64>,
) -> Option<(usize, HeldOut)> {
    let consistent = |(_, fit, h): &(usize, f64, HeldOut)| ratio.is_none_or(|r| h.error <= r * fit);
    let tried = if tried.iter().any(consistent) {
        tried.into_iter().filter(consistent).collect()
    } else {
        tried
    };
    let best = tried.iter().min_by(|a, b| a.2.mean.total_cmp(&b.2.mean))?;
    let bound = best.2.mean + best.2.standard_error;
    tried
        .into_iter()
        .find(|(_, _, h)| h.mean <= bound)
        .map(|(states, _, h)| (states, h))
}

/// `states` must be a count the method can make: a multiple of Roger's states per lag, the
/// number of explicit lag roots.
fn check_states(
    options: &RealizeOptions,
    states: usize,
    (n_y, n_u): (usize, usize),
) -> Result<(), Error> {
    let per_lag = n_y.min(n_u).max(1);
    match &options.method {
        FitMethod::Roger { lags: Some(Lags::Roots(r)) } if r.len() * per_lag != states => Err(
            Error::option("states", format!("{} lag roots give {} states", r.len(), r.len() * per_lag)),
        ),
        FitMethod::Roger { .. } if states % per_lag != 0 => Err(Error::option(
            "states",
            format!("Roger's method has min(n_y, n_u) = {per_lag} states per lag: use a multiple of {per_lag}"),
        )),
        FitMethod::MinimumState { lags: Some(Lags::Roots(r)), .. } if r.len() != states => Err(
            Error::option("states", format!("{} lag roots give {} states", r.len(), r.len())),
        ),
        _ => Ok(()),
    }
}

/// States per step of a sweep: Roger's lags come with min(n_y, n_u) states each.
/// The number of states of an incumbent whose lags are given: every swept size would fit
/// the same model (measured: the 16-lag minimum-state fit of the 12-frequency wing repeated
/// 12 times), so there is one size to validate.
fn fixed_size(method: &FitMethod, n_y: usize, n_u: usize) -> Option<usize> {
    let (lags, per_lag) = match method {
        FitMethod::MinimumState {
            lags: Some(lags), ..
        } => (lags, 1),
        FitMethod::Roger { lags: Some(lags) } => (lags, n_y.min(n_u).max(1)),
        _ => return None,
    };
    let count = match lags {
        Lags::Count(n) => *n,
        Lags::Roots(roots) => roots.len(),
    };
    Some(count * per_lag)
}

fn step_of(method: &FitMethod, n_y: usize, n_u: usize) -> usize {
    match method {
        FitMethod::Roger { .. } => n_y.min(n_u).max(1),
        _ => 1,
    }
}

/// 1, 2, … 8 times the step, then about 25 % more each time, up to `largest`.
fn sweep_counts(largest: usize, step: usize) -> Vec<usize> {
    let mut counts = Vec::new();
    let mut k = 1;
    while k * step <= largest {
        counts.push(k * step);
        k = if k < 8 { k + 1 } else { (k * 5).div_ceil(4) };
    }
    counts
}

/// The most states whose unknowns have two real equations each.
fn largest_determined(equations: usize, n_y: usize, n_u: usize, degree: usize) -> usize {
    let poly = (degree + 1) * n_y * n_u;
    (equations / 2).saturating_sub(poly) / (n_y + n_u).max(1)
}

fn shape(values: &[Mat<c64>]) -> (usize, usize) {
    values.first().map_or((0, 0), |h| (h.nrows(), h.ncols()))
}

/// The ODE form with `states` states by the method of `options` (parametric instances).
pub fn fit_pole_residue(
    response: &Response,
    options: &RealizeOptions,
    states: usize,
    monitor: &dyn Monitor,
) -> Result<PoleResidue, Error> {
    let cache = FitCache::default();
    Ok(fit(response, options, states, Search::Thorough, &cache, monitor)?.ode)
}

/// The number of states `max_states` (or `"auto"`) chooses on one response.
pub fn choose_count(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<usize, Error> {
    let bound = match options.selection {
        Selection::MaxStates { max, target } => Some((max, target)),
        _ => None,
    };
    match select(response, options, bound, &FitCache::default(), monitor)?.0 {
        Chosen::States(preference) => preference
            .first()
            .copied()
            .ok_or(Error::InvalidData("no number of states to fit".into())),
        Chosen::Loewner(model) => Ok(model.ode.order()),
    }
}

/// One fit with `states` states by the method of `options`, in normalized units (units must
/// not change a model: `models::scaling`), carried back to the data's.
fn fit(
    response: &Response,
    options: &RealizeOptions,
    states: usize,
    search: Search,
    cache: &FitCache,
    monitor: &dyn Monitor,
) -> Result<Fitted, Error> {
    let units = Scaling::of(&response.values);
    let normalized = Response {
        omegas: response.omegas.clone(),
        values: response.values.iter().map(|h| units.normalize(h)).collect(),
    };
    let mut fitted = fit_normalized(&normalized, options, states, search, cache, monitor)?;
    fitted.ode = units.restore_pole_residue(fitted.ode);
    fitted.stages = std::mem::take(&mut fitted.stages)
        .into_iter()
        .map(|(stage, model)| (stage, units.restore_pole_residue(model)))
        .collect();
    Ok(fitted)
}

fn fit_normalized(
    response: &Response,
    options: &RealizeOptions,
    states: usize,
    search: Search,
    cache: &FitCache,
    monitor: &dyn Monitor,
) -> Result<Fitted, Error> {
    let fit_set = FitSet {
        omegas: &response.omegas,
        values: &response.values,
    };
    let degree = options.polynomial_degree;
    let (n_y, n_u) = shape(&response.values);
    let ode = match &options.method {
        FitMethod::Loewner => {
            let fitted = fit_states_cached(response, states, options, search, cache, monitor)?;
            return Ok(Fitted {
                ode: fitted.model,
                stages: fitted.stages,
                descriptor: None,
                singular_values: fitted.singular_values,
            });
        }
        FitMethod::MinimumState {
            lags,
            optimize_lags,
        } => minimum_state(
            &fit_set,
            &MinimumStateOptions {
                lags: lags.clone().unwrap_or(Lags::Count(states)),
                polynomial_degree: degree,
                optimize_lags: *optimize_lags,
                polish_lags: true,
            },
            monitor,
        )?,
        FitMethod::Subspace { .. } => {
            let fit = identify(response, &subspace_options(options, Some(states)), monitor)?;
            return Ok(Fitted {
                ode: fit.ode,
                stages: Vec::new(),
                descriptor: None,
                singular_values: fit.singular_values,
            });
        }
        FitMethod::Roger { lags } => {
            let per_lag = n_y.min(n_u).max(1);
            roger(
                &fit_set,
                &RogerOptions {
                    lags: lags.clone().unwrap_or(Lags::Count(states / per_lag)),
                    polynomial_degree: degree,
                },
            )?
        }
    };
    Ok(Fitted {
        ode,
        stages: Vec::new(),
        descriptor: None,
        singular_values: Vec::new(),
    })
}

/// The subspace family's options of a request, with this order (None: by `tolerance`).
fn subspace_options(options: &RealizeOptions, order: Option<usize>) -> SubspaceOptions {
    let (method, imposed, complement) = match &options.method {
        FitMethod::Subspace {
            method,
            imposed,
            complement,
        } => (*method, imposed.clone(), *complement),
        _ => (
            SubspaceMethod::Subspace,
            Vec::new(),
            Complement::LeftEigenvectors,
        ),
    };
    SubspaceOptions {
        method,
        order,
        tolerance: options.tolerance,
        imposed,
        complement,
    }
}

/// A subspace-family model of one response, in normalized units (`models::scaling`) and back.
fn realize_subspace(
    response: &Response,
    options: &RealizeOptions,
    order: Option<usize>,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    begin_stage(monitor, "subspace", 0.0)?;
    let units = Scaling::of(&response.values);
    let normalized = Response {
        omegas: response.omegas.clone(),
        values: response.values.iter().map(|h| units.normalize(h)).collect(),
    };
    let fit = identify(&normalized, &subspace_options(options, order), monitor)?;
    Ok(RealizedModel {
        form: Form::Ode,
        descriptor: None,
        ode: units.restore_pole_residue(fit.ode),
        quality: Quality {
            singular_values: fit.singular_values,
            ..Quality::default()
        },
        tangential: options.tangential,
    })
}

/// The held-out error of the Loewner pipeline's own order rule; None when not asked for or not
/// defined.
fn validate(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<Option<HeldOut>, Error> {
    if !options.validate {
        return Ok(None);
    }
    let refit = |kept: &Response| -> Result<Evaluator, Error> {
        Ok(realize_response(kept, options, &NoMonitor)?.evaluator(options.form))
    };
    undefined_if_unfittable(held_out_error(response, &refit, monitor))
}

/// A fold the method cannot fit (too few frequencies left for the order) leaves the held-out
/// error undefined rather than failing the whole job.
fn undefined_if_unfittable<T>(held: Result<Option<T>, Error>) -> Result<Option<T>, Error> {
    match held {
        Ok(held) => Ok(held),
        Err(Error::Cancelled) => Err(Error::Cancelled),
        Err(_) => Ok(None),
    }
}

/// A fit with `states` states, its held-out error and its fit error at the data.
struct Settled {
    /// `ode` is the stage chosen
    fitted: Fitted,
    fit_error: f64,
    held: Option<HeldOut>,
    /// the refits were stopped early (`Abandon`): `held` is None
    abandoned: bool,
}

/// When a size of a sweep is left before all its refits are done. A size the sweep already
/// tried is within the ratio, so only sizes within it take part in the choice and the
/// fallbacks (`one_standard_error_choice`, `fallbacks`); a size none of whose stages can still
/// be within it — the worst error of the folds refitted so far already exceeds `ratio` times
/// the stage's fit error — takes no part. If also no stage can reach `target` and the errors
/// measured so far already make every stage's mean at least `best_mean` (the sweep's best so
/// far, whose patience it would reset), the remaining refits cannot change what the sweep
/// chooses, nor where it stops: they are not made. Where the sweep stops cannot depend on the
/// mean at all when it goes on to its last size whether or not the patience is reset
/// (`mean_matters`): then the first condition settles it.
#[derive(Debug, Clone, Copy)]
struct Abandon {
    ratio: f64,
    best_mean: f64,
    target: Option<f64>,
    mean_matters: bool,
}

/// Whether a new best mean at this size could change which sizes the sweep tries next, with
/// `since_best` sizes since the best so far and `remaining` sizes after this one. With a
/// target the sweep never stops on patience. Without one, a size that is no new best leaves
/// PATIENCE − since_best − 1 more sizes to try, one that is leaves PATIENCE: they differ only
/// if more sizes than the first number remain. (A stale `best_mean` then only makes later sizes
/// harder to abandon, and a size that is abandoned anyway is outside the ratio, so it never
/// takes part in the choice: the choice is the same.)
fn mean_matters(target: Option<f64>, since_best: usize, remaining: usize) -> bool {
    target.is_none() && since_best + 1 + remaining > PATIENCE
}

impl Abandon {
    /// Whether the folds so far settle it, for stages of the given fit errors at the data
    /// (None: the fit has no such stage).
    fn settled(&self, fit_errors: &[Option<f64>], partial: &Partial) -> bool {
        let total = partial.total_points as f64;
        fit_errors.iter().enumerate().all(|(m, fit)| {
            match (
                fit,
                partial.worst.get(m).copied().flatten(),
                partial.sum.get(m).copied().flatten(),
            ) {
                (Some(fit), Some(worst), Some(sum)) => {
                    worst > self.ratio * fit
                        && self.target.is_none_or(|t| worst > t)
                        && (!self.mean_matters || sum >= self.best_mean * total)
                }
                // a stage the fit or a fold could not make has no held-out error
                _ => true,
            }
        })
    }
}

/// Fits `states` states and measures the held-out error from refits with the same options. A
/// minimal-state fit's stages are each measured from the same refits; the one returned has
/// the smallest worst held-out error among those within `ratio` times their fit error (among
/// all, if none is or without a ratio).
#[allow(clippy::too_many_arguments)]
fn fit_and_validate(
    response: &Response,
    options: &RealizeOptions,
    states: usize,
    search: Search,
    ratio: Option<f64>,
    cache: &FitCache,
    abandon: Option<Abandon>,
    monitor: &dyn Monitor,
) -> Result<Settled, Error> {
    let mut fitted = pinned(
        fit(response, options, states, search, cache, monitor)?,
        options,
    )?;
    // in the order of the fit's stages, which decides a tie: minimax first
    let stages: Vec<Option<Refinement>> = if fitted.stages.is_empty() {
        vec![None]
    } else {
        fitted.stages.iter().map(|(s, _)| Some(*s)).collect()
    };
    let refits = |kept: &Response| -> Result<Vec<Option<Evaluator>>, Error> {
        let refit = fit(kept, options, states, search, cache, &NoMonitor)?;
        Ok(stages
            .iter()
            .map(|stage| stage_model(&refit, *stage).map(Evaluator::from_pole_residue))
            .collect())
    };
    let mut fit_errors = Vec::with_capacity(stages.len());
    for stage in &stages {
        fit_errors.push(match stage_model(&fitted, *stage) {
            Some(model) => Some(worst_relative(response, model)?),
            None => None,
        });
    }
    let settles = |partial: &Partial| abandon.is_some_and(|a| a.settled(&fit_errors, partial));
    let held = if options.validate {
        let held = held_out_errors_unless(response, &refits, stages.len(), &settles, monitor);
        match undefined_if_unfittable(held)? {
            Some(Err(_abandoned)) => {
                let fit_error = worst_relative(response, &fitted.ode)?;
                return Ok(Settled {
                    fitted,
                    fit_error,
                    held: None,
                    abandoned: true,
                });
            }
            Some(Ok(all)) => Some(all),
            None => None,
        }
    } else {
        None
    };
    let mut measured = Vec::new();
    for ((stage, held), fit) in stages.iter().zip(held.unwrap_or_default()).zip(&fit_errors) {
        if let (Some(fit), Some(held)) = (fit, held) {
            measured.push((*stage, *fit, held));
        }
    }
    let alternatives: Vec<(Refinement, f64)> = measured
        .iter()
        .filter_map(|(stage, _, h)| stage.map(|s| (s, h.error)))
        .collect();
    let consistent = |(_, fit, h): &&(Option<Refinement>, f64, HeldOut)| {
        ratio.is_none_or(|r| h.error <= r * fit)
    };
    let pool: Vec<_> = if measured.iter().any(|m| consistent(&m)) {
        measured.iter().filter(consistent).collect()
    } else {
        measured.iter().collect()
    };
    // min_by keeps the first of equal errors: the order of STAGES decides a tie
    let Some((stage, fit_error, held)) = pool
        .into_iter()
        .min_by(|a, b| a.2.error.total_cmp(&b.2.error))
        .cloned()
    else {
        let fit_error = worst_relative(response, &fitted.ode)?;
        return Ok(Settled {
            fitted,
            fit_error,
            held: None,
            abandoned: false,
        });
    };
    if let Some(model) = stage_model(&fitted, stage) {
        fitted.ode = model.clone();
    }
    let held = HeldOut {
        refinement: stage,
        alternatives: if alternatives.len() > 1 {
            alternatives
        } else {
            Vec::new()
        },
        ..held
    };
    Ok(Settled {
        fitted,
        fit_error,
        held: Some(held),
        abandoned: false,
    })
}

/// A fit reduced to the stage `options.refinement` pins, when it does; an error naming the
/// option when the fit has no such stage (Roger's start needs a multiple of min(n_y, n_u)
/// states; the incumbents' fits can fail on some data).
fn pinned(mut fitted: Fitted, options: &RealizeOptions) -> Result<Fitted, Error> {
    let Some(stage) = options.refinement else {
        return Ok(fitted);
    };
    let Some(model) = stage_model(&fitted, Some(stage)).cloned() else {
        return Err(Error::option(
            "refinement",
            format!(
                "this fit has no stage \"{}\" (available: {})",
                stage.as_str(),
                available_stages(&fitted)
            ),
        ));
    };
    fitted.ode = model.clone();
    fitted.stages = vec![(stage, model)];
    Ok(fitted)
}

fn available_stages(fitted: &Fitted) -> String {
    let mut names: Vec<&str> = fitted.stages.iter().map(|(s, _)| s.as_str()).collect();
    names.dedup();
    names.join(", ")
}

/// The model of a stage of the fit, or the fit's own model for None.
fn stage_model(fitted: &Fitted, stage: Option<Refinement>) -> Option<&PoleResidue> {
    match stage {
        None => Some(&fitted.ode),
        Some(stage) => fitted
            .stages
            .iter()
            .find(|(s, _)| *s == stage)
            .map(|(_, m)| m),
    }
}

fn worst_relative(response: &Response, model: &PoleResidue) -> Result<f64, Error> {
    let got = Evaluator::from_pole_residue(model).eval_imaginary_axis(&response.omegas)?;
    Ok(relative_errors(&response.values, &got)?
        .into_iter()
        .fold(0.0, f64::max))
}

/// The quality block: errors at the data in the model's form, states, held-out error.
fn finish(
    mut model: RealizedModel,
    response: &Response,
    validation: Option<HeldOut>,
    candidates: Vec<Candidate>,
) -> Result<RealizedModel, Error> {
    let values = model
        .evaluator(model.form)
        .eval_imaginary_axis(&response.omegas)?;
    let stable = is_stable(&model.poles(model.form)?);
    let states = match model.form {
        Form::Ode => model.ode.order(),
        Form::Descriptor => model.descriptor.as_ref().map_or(0, |d| d.a.nrows()),
    };
    let q = &mut model.quality;
    q.normalized_error = normalized_error(&response.values, &values)?;
    q.max_abs_error = max_abs_error(&response.values, &values)?;
    q.fit_error = relative_errors(&response.values, &values)?
        .into_iter()
        .fold(0.0, f64::max);
    q.stable = stable;
    q.states = states;
    if validation.is_none() && response.omegas.len() > 2 {
        q.warnings.push(
            "the held-out error was not computed: the method could not be refitted with a \
             frequency left out (or validation was turned off)"
                .into(),
        );
    }
    q.validation = validation;
    q.candidates = candidates;
    Ok(model)
}

/// Fits each method at each number of states and measures fit and held-out error: the table
/// users choose a method and a size from.
pub fn compare(
    response: &Response,
    options: &RealizeOptions,
    methods: &[FitMethod],
    states: &[usize],
    monitor: &dyn Monitor,
) -> Result<Vec<ComparisonRow>, Error> {
    let mut rows = Vec::with_capacity(methods.len() * states.len());
    let cache = FitCache::default();
    let total = (methods.len() * states.len()).max(1);
    for method in methods {
        for &s in states {
            checkpoint(monitor, rows.len() as f64 / total as f64)?;
            let options = RealizeOptions {
                method: method.clone(),
                selection: Selection::States(s),
                validate: true,
                ..options.clone()
            };
            let start = Instant::now();
            let row = match fit_and_validate(
                response,
                &options,
                s,
                Search::Thorough,
                None,
                &cache,
                None,
                monitor,
            ) {
                Ok(settled) if settled.fitted.ode.order() == s => ComparisonRow {
                    method: method.as_str(),
                    states: s,
                    fit_error: Some(settled.fit_error),
                    validation_error: settled.held.map(|h| h.error),
                    seconds: start.elapsed().as_secs_f64(),
                    note: None,
                },
                Ok(settled) => unavailable(
                    method,
                    s,
                    format!("gives {} states", settled.fitted.ode.order()),
                ),
                Err(Error::Cancelled) => return Err(Error::Cancelled),
                Err(e) => unavailable(method, s, e.to_string()),
            };
            rows.push(row);
        }
    }
    Ok(rows)
}

fn unavailable(method: &FitMethod, states: usize, note: String) -> ComparisonRow {
    ComparisonRow {
        method: method.as_str(),
        states,
        fit_error: None,
        validation_error: None,
        seconds: 0.0,
        note: Some(note),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::models::quality::Scheme;

    fn held(error: f64, mean: f64, standard_error: f64) -> HeldOut {
        HeldOut {
            error,
            mean,
            standard_error,
            scheme: Scheme::LeaveOneOut,
            refits: 10,
            points: 10,
            refinement: None,
            alternatives: Vec::new(),
        }
    }

    /// How many of the `later` sizes a sweep tries after one that was a new best (`reset`) or
    /// not, `since_best` sizes after the best before it: the loop's rule, size by size, each
    /// later size a new best or not as `later` says.
    fn sizes_tried_after(since_best: usize, reset: bool, later: &[bool]) -> usize {
        let mut since = if reset { 0 } else { since_best + 1 };
        if since >= PATIENCE {
            return 0;
        }
        for (tried, &best) in later.iter().enumerate() {
            since = if best { 0 } else { since + 1 };
            if since >= PATIENCE {
                return tried + 1;
            }
        }
        later.len()
    }

    /// The mean of a size matters exactly when, for some pattern of new bests among the sizes
    /// after it, the sweep tries a different number of them with it a new best than without.
    #[test]
    fn the_mean_matters_only_where_it_changes_the_sizes_tried() {
        for since_best in 0..PATIENCE {
            for remaining in 0..7 {
                let differs = (0..1u32 << remaining).any(|pattern| {
                    let later: Vec<bool> = (0..remaining).map(|i| pattern >> i & 1 == 1).collect();
                    sizes_tried_after(since_best, true, &later)
                        != sizes_tried_after(since_best, false, &later)
                });
                assert_eq!(
                    mean_matters(None, since_best, remaining),
                    differs,
                    "since_best {since_best}, remaining {remaining}"
                );
                assert!(!mean_matters(Some(1e-2), since_best, remaining));
            }
        }
    }

    /// Sizes 4, 8, 10 with means 3e-2, 1.1e-2 ± 1e-3, 1e-2 ± 1e-3: 8 is within one standard
    /// error of the best mean (10's), so it is chosen. If 8 and 10 predicted more than twice
    /// worse than they fit, the ratio leaves 4 alone; if no size is within the ratio, the
    /// rule falls back to all of them.
    #[test]
    fn one_standard_error_rule_and_the_ratio() {
        let sweep = |fits: [f64; 3]| {
            vec![
                (4, fits[0], held(3.5e-2, 3e-2, 2e-3)),
                (8, fits[1], held(1.4e-2, 1.1e-2, 1e-3)),
                (10, fits[2], held(1.3e-2, 1e-2, 1e-3)),
            ]
        };
        let chosen = |fits, ratio| one_standard_error_choice(sweep(fits), ratio).map(|c| c.0);
        assert_eq!(chosen([3e-2, 1e-2, 8e-3], Some(2.0)), Some(8));
        assert_eq!(chosen([3e-2, 1e-2, 8e-3], None), Some(8));
        assert_eq!(chosen([3e-2, 5e-3, 4e-3], Some(2.0)), Some(4));
        assert_eq!(chosen([3e-2, 5e-3, 4e-3], None), Some(8));
        assert_eq!(chosen([1e-2, 5e-3, 4e-3], Some(2.0)), Some(8));
    }
}
