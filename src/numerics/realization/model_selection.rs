//! Which model to return: the size a request fixes (`order`/`tolerance`, `states`) or one chosen
//! by held-out error (`order: "auto"`, `max_states`), for the Loewner fits and the incumbents.

use std::time::Instant;

use faer::{c64, Mat};

use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::{max_abs_error, normalized_error, relative_errors};
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::quality::{Candidate, ComparisonRow, HeldOut, Quality};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::StateSpace;
use crate::numerics::monitor::{begin_stage, checkpoint};
use crate::numerics::realization::lags::Lags;
use crate::numerics::realization::minimal_state::{fit_states, unknowns, Search};
use crate::numerics::realization::minimum_state::{minimum_state, MinimumStateOptions};
use crate::numerics::realization::ode_form::FitSet;
use crate::numerics::realization::realize::{
    realize_response, FitMethod, RealizeOptions, RealizedModel, Selection,
};
use crate::numerics::realization::roger::{roger, RogerOptions};
use crate::numerics::realization::validation::held_out_error;
use crate::numerics::{Error, Form, Monitor, NoMonitor};

/// A held-out minimum that has stood for this many larger candidates ends an automatic sweep:
/// the held-out error of ever larger models only grows once they start to interpolate.
const PATIENCE: usize = 3;

/// What one fit produced, before its quality is measured.
struct Fitted {
    ode: PoleResidue,
    descriptor: Option<StateSpace>,
    singular_values: Vec<f64>,
}

/// Realizes one response with the method and selection of `options`.
pub fn realize_selected(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    let (chosen, candidates, validation) = match options.selection {
        Selection::Loewner if options.method == FitMethod::Loewner => {
            let model = realize_response(response, options, monitor)?;
            let validation = validate(response, options, None, Search::Thorough, monitor)?;
            return finish(model, response, validation, Vec::new());
        }
        Selection::Loewner | Selection::Auto => select(response, options, None, monitor)?,
        Selection::States(states) => {
            check_states(options, states, shape(&response.values))?;
            let validation = validate(response, options, Some(states), Search::Thorough, monitor)?;
            (Chosen::States(states), Vec::new(), validation)
        }
        Selection::MaxStates { max, target } => {
            select(response, options, Some((max, target)), monitor)?
        }
    };
    let chosen = match chosen {
        Chosen::Loewner(model) => {
            return finish(*model, response, validation, candidates);
        }
        Chosen::States(states) => states,
    };
    // a size the sweep chose was validated with the quick search: the model returned is fitted,
    // and validated again, with the thorough one
    let validation = match options.selection {
        Selection::States(_) => validation,
        _ => {
            begin_stage(monitor, "held-out error", 0.8)?;
            validate(response, options, Some(chosen), Search::Thorough, monitor)?
        }
    };
    begin_stage(monitor, "final fit", 0.9)?;
    let fitted = fit(response, options, chosen, Search::Thorough, monitor)?;
    let model = RealizedModel {
        form: Form::Ode,
        descriptor: fitted.descriptor,
        ode: fitted.ode,
        quality: Quality {
            singular_values: fitted.singular_values,
            ..Quality::default()
        },
        tangential: options.tangential,
    };
    finish(model, response, validation, candidates)
}

enum Chosen {
    /// the tolerance model of the Loewner pipeline, which the data determine
    Loewner(Box<RealizedModel>),
    States(usize),
}

/// An automatic choice. Loewner first tries its tolerance model: if the data determine it
/// (each of its unknowns has two real equations or more), that model is returned. Otherwise,
/// and for the incumbents, the numbers of states are swept and the one-standard-error rule
/// chooses among them; with a target, the fewest states that reach it.
fn select(
    response: &Response,
    options: &RealizeOptions,
    bound: Option<(usize, Option<f64>)>,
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
            let validation = validate(response, &tolerance, None, Search::Thorough, monitor)?;
            return Ok((Chosen::Loewner(Box::new(model)), Vec::new(), validation));
        }
    }
    let largest = largest_determined(equations, n_y, n_u, options.polynomial_degree);
    let largest = bound.map_or(largest, |(max, _)| max.min(largest.max(1)));
    let counts = sweep_counts(largest, step_of(&options.method, n_y, n_u));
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
    let mut tried: Vec<(usize, HeldOut)> = Vec::new();
    let mut best_mean = f64::INFINITY;
    let mut since_best = 0;
    for (n, &states) in counts.iter().enumerate() {
        checkpoint(monitor, 0.9 * n as f64 / counts.len() as f64)?;
        let attempt = fit(response, options, states, Search::Quick, &NoMonitor)
            .and_then(|f| Ok((worst_relative(response, &f.ode)?, f)));
        let Ok((fit_error, _)) = attempt else {
            continue;
        };
        let held = validate(response, options, Some(states), Search::Quick, monitor)?;
        let value = held.as_ref().map(|h| h.error);
        candidates.push(Candidate {
            states,
            fit_error,
            validation_error: value,
        });
        let Some(held) = held else {
            continue;
        };
        if target.is_some_and(|t| held.error <= t) {
            return Ok((Chosen::States(states), candidates, Some(held)));
        }
        if held.mean < best_mean {
            (best_mean, since_best) = (held.mean, 0);
        } else {
            since_best += 1;
        }
        tried.push((states, held));
        if target.is_none() && since_best >= PATIENCE {
            break;
        }
    }
    match one_standard_error_choice(tried) {
        Some((states, held)) => Ok((Chosen::States(states), candidates, Some(held))),
        None => match candidates.first() {
            Some(c) => Ok((Chosen::States(c.states), candidates, None)),
            None => Err(Error::InvalidData(
                "no number of states could be fitted to these data".into(),
            )),
        },
    }
}

/// The fewest states whose mean held-out error is within one standard error of the smallest
/// mean: the one-standard-error rule of cross-validation (Breiman et al. 1984; Hastie,
/// Tibshirani & Friedman §7.10) — models the held-out errors cannot tell apart from the best,
/// of which the simplest generalizes most reliably.
fn one_standard_error_choice(tried: Vec<(usize, HeldOut)>) -> Option<(usize, HeldOut)> {
    let best = tried.iter().min_by(|a, b| a.1.mean.total_cmp(&b.1.mean))?;
    let bound = best.1.mean + best.1.standard_error;
    tried.into_iter().find(|(_, h)| h.mean <= bound)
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
    Ok(fit(response, options, states, Search::Thorough, monitor)?.ode)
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
    match select(response, options, bound, monitor)?.0 {
        Chosen::States(states) => Ok(states),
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
    monitor: &dyn Monitor,
) -> Result<Fitted, Error> {
    let units = Scaling::of(&response.values);
    let normalized = Response {
        omegas: response.omegas.clone(),
        values: response.values.iter().map(|h| units.normalize(h)).collect(),
    };
    let mut fitted = fit_normalized(&normalized, options, states, search, monitor)?;
    fitted.ode = units.restore_pole_residue(fitted.ode);
    Ok(fitted)
}

fn fit_normalized(
    response: &Response,
    options: &RealizeOptions,
    states: usize,
    search: Search,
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
            let fitted = fit_states(response, states, options, search, monitor)?;
            return Ok(Fitted {
                ode: fitted.model,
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
            },
            monitor,
        )?,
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
        descriptor: None,
        singular_values: Vec::new(),
    })
}

/// The held-out error of the same method and options (`states` fixed, or the Loewner
/// pipeline's own order rule when None); None when not asked for or not defined.
fn validate(
    response: &Response,
    options: &RealizeOptions,
    states: Option<usize>,
    search: Search,
    monitor: &dyn Monitor,
) -> Result<Option<HeldOut>, Error> {
    if !options.validate {
        return Ok(None);
    }
    let refit = |kept: &Response| -> Result<Evaluator, Error> {
        match states {
            Some(s) => Ok(Evaluator::from_pole_residue(
                &fit(kept, options, s, search, &NoMonitor)?.ode,
            )),
            None => Ok(realize_response(kept, options, &NoMonitor)?.evaluator(options.form)),
        }
    };
    // a fold the method cannot fit (too few frequencies left for the order) leaves the
    // held-out error undefined rather than failing the whole job
    match held_out_error(response, &refit, monitor) {
        Ok(held) => Ok(held),
        Err(Error::Cancelled) => Err(Error::Cancelled),
        Err(_) => Ok(None),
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
            let row = match fit(response, &options, s, Search::Thorough, &NoMonitor)
                .and_then(|f| worst_relative(response, &f.ode).map(|e| (e, f.ode.order())))
            {
                Ok((fit_error, order)) if order == s => {
                    let held = validate(response, &options, Some(s), Search::Thorough, monitor)?;
                    ComparisonRow {
                        method: method.as_str(),
                        states: s,
                        fit_error: Some(fit_error),
                        validation_error: held.map(|h| h.error),
                        seconds: start.elapsed().as_secs_f64(),
                        note: None,
                    }
                }
                Ok((_, order)) => unavailable(method, s, format!("gives {order} states")),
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
