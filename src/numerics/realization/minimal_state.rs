//! Models with a given number of states: Loewner starts (paper 000 §3.2, §4.1) cut to rank-one
//! residues, alternating least squares for the residue factors, then joint refinement of all.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Mutex, MutexGuard};

use faer::{c64, Mat};

use crate::numerics::linalg::solve::least_squares;
use crate::numerics::linalg::svd::seeding;
use crate::numerics::models::data::Response;
use crate::numerics::models::metrics::relative_weights;
use crate::numerics::models::pchip;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::quality::Refinement;
use crate::numerics::models::rank_one::{transposed_values, PairState, RankOneModel, RealState};
use crate::numerics::models::response::{fit_grid, frequency_scale, FIT_POINTS_PER_INTERVAL};
use crate::numerics::monitor::{check_cancelled, checkpoint, CancelOnly};
use crate::numerics::realization::lags::Lags;
use crate::numerics::realization::loewner_realization::{realize_response, EQUATIONS_PER_UNKNOWN};
use crate::numerics::realization::minimum_state::{minimum_state, MinimumStateOptions};
use crate::numerics::realization::options::{RealizeOptions, Selection, Weighting};
use crate::numerics::realization::pole_refinement::{
    refine, refine_path, WeightedData, MAX_ITERATIONS,
};
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::realization::roger::{roger, RogerOptions};
use crate::numerics::threads::map_parallel;
use crate::numerics::{Error, Form, Monitor, NoMonitor};

/// Alternations of the two linear steps before the joint refinement: enough to make the
/// rank-one factors of a truncated residue consistent with each other; the refinement does
/// the rest.
const ALTERNATIONS: usize = 3;
/// Every start is refined this far, and only the best to convergence: starts that differ
/// matter in the first iterations, and the full refinement of all of them was most of the
/// time of a fit.
pub const START_ITERATIONS: usize = 30;
/// A Lawson round starts from the previous round's model with slightly changed weights: a
/// few iterations follow it.
const LAWSON_ITERATIONS: usize = 20;
/// Points on the refinement's path from an incumbent's start kept as stages (early stopping):
/// one per doubling of the iterations, so the path is resolved evenly on the logarithmic scale
/// on which its cost falls, up to the START_ITERATIONS every start is refined by.
const PATH_ITERATIONS: [usize; 6] = [0, 1, 2, 4, 8, 16];

/// How hard a fit searches. A sweep over numbers of states refits every size once per
/// held-out fold, so it takes the quick search; a model that is returned (and its own
/// held-out error) takes the thorough one, which on sparse data adds Karpel's minimum-state
/// fit with optimized lags as a start: several times the cost of the others together.
///
/// `Continued` starts from the seed alone: a continuation of a fit of nearly the same data (a
/// refinement round that added a few samples between the old ones), whose poles are where the
/// new minimum is; without a seed it is the quick search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Search {
    Quick,
    Thorough,
    Continued,
}

/// A model with exactly `states` states and its weighted fit cost, in the data's variable.
#[derive(Debug, Clone)]
pub struct StatesFit {
    /// the minimax model, the last stage
    pub model: PoleResidue,
    /// every stage the fit passed through, the minimax model included (`Refinement`): the
    /// held-out error chooses among them
    pub stages: Vec<(Refinement, PoleResidue)>,
    /// Σₖ wₖ²‖Ĥ − Hₖ‖²_F with the relative weights
    pub cost: f64,
    /// σᵢ/σ₁ of the Loewner pencil the starts came from
    pub singular_values: Vec<f64>,
}

/// The best model with `states` states the starts lead to: Loewner realizations of several
/// orders (their finite poles, most important first), poles spread over the band, Karpel's
/// minimum-state fit and Roger's; each start refined, the lowest cost wins, and the winner is
/// made minimax by Lawson's iteration.
pub fn fit_states(
    response: &Response,
    states: usize,
    options: &RealizeOptions,
    search: Search,
    monitor: &dyn Monitor,
) -> Result<StatesFit, Error> {
    fit_states_weighted(response, None, states, options, search, monitor)
}

/// `fit_states` with the weight of each sample given (in place of the relative or absolute
/// weights of `options.weighting`): the fit minimizes max_k w_k‖Ĥ(iω_k) − H_k‖ (Lawson) from
/// the least-squares fit of the same weighted residuals. A discretization weighs the samples
/// by |R(iω_k)| so that the fit minimizes its own error measure (paper 004 eq. 36).
pub fn fit_states_weighted(
    response: &Response,
    weights: Option<&[f64]>,
    states: usize,
    options: &RealizeOptions,
    search: Search,
    monitor: &dyn Monitor,
) -> Result<StatesFit, Error> {
    fit_states_seeded(response, weights, states, options, search, &[], monitor)
}

/// `fit_states_weighted` with one more start: the poles `seed` (in the data's variable; a
/// pair by its upper pole, the conjugate ignored), cut or filled up to `states`. A caller that
/// knows where the poles should be (a discretization knows the continuous model's, mapped)
/// gives the refinement a start in the right basin, which the data-driven starts can miss on
/// lightly damped models.
pub fn fit_states_seeded(
    response: &Response,
    weights: Option<&[f64]>,
    states: usize,
    options: &RealizeOptions,
    search: Search,
    seed: &[c64],
    monitor: &dyn Monitor,
) -> Result<StatesFit, Error> {
    fit_states_in(
        response, weights, states, options, search, seed, None, monitor,
    )
}

/// `fit_states` that keeps what it computes on the way in `cache`, and takes from it what an
/// earlier fit of the same data (with the same options) computed: a sweep over numbers of
/// states and its held-out refits fit the same sample sets many times. The models are those
/// `fit_states` returns, bit for bit.
pub fn fit_states_cached(
    response: &Response,
    states: usize,
    options: &RealizeOptions,
    search: Search,
    cache: &FitCache,
    monitor: &dyn Monitor,
) -> Result<StatesFit, Error> {
    fit_states_in(
        response,
        None,
        states,
        options,
        search,
        &[],
        Some(cache),
        monitor,
    )
}

/// What fits of one sample set share, keyed by a fingerprint of the data (the bits of its
/// frequencies and values) and the order: the Loewner realizations the starts take their
/// poles from (orders states + q·min(n_y, n_u), so that a sweep over numbers of states asks
/// for most orders several times). One cache serves one set of options: a caller keeps it for
/// the fits of one request. Two threads that miss the same entry both compute it; the results
/// are equal.
#[derive(Default)]
pub struct FitCache {
    loewner: Mutex<HashMap<(u64, usize), Option<LoewnerStart>>>,
}

/// A Loewner realization's ODE form and normalized singular values.
#[derive(Clone)]
struct LoewnerStart {
    ode: PoleResidue,
    singular_values: Vec<f64>,
}

fn fingerprint(omegas: &[f64], values: &[Mat<c64>], weights: Option<&[f64]>) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    omegas.len().hash(&mut h);
    for w in omegas {
        w.to_bits().hash(&mut h);
    }
    for v in values {
        (v.nrows(), v.ncols()).hash(&mut h);
        for j in 0..v.ncols() {
            for i in 0..v.nrows() {
                v[(i, j)].re.to_bits().hash(&mut h);
                v[(i, j)].im.to_bits().hash(&mut h);
            }
        }
    }
    if let Some(weights) = weights {
        for w in weights {
            w.to_bits().hash(&mut h);
        }
    }
    h.finish()
}

#[allow(clippy::too_many_arguments)]
fn fit_states_in(
    response: &Response,
    weights: Option<&[f64]>,
    states: usize,
    options: &RealizeOptions,
    search: Search,
    seed: &[c64],
    cache: Option<&FitCache>,
    monitor: &dyn Monitor,
) -> Result<StatesFit, Error> {
    if states == 0 {
        return Err(Error::option("states", "must be at least 1"));
    }
    let mut prepared = Prepared::for_states(response, states, options);
    if let Some(given) = weights {
        if given.len() != prepared.n_data || given.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(Error::InvalidData(
                "one positive finite weight per sample is needed".into(),
            ));
        }
        prepared.weights[..prepared.n_data].copy_from_slice(given);
    }
    check_determined(&prepared, states, options.polynomial_degree)?;
    let mut singular_values = Vec::new();
    let seed = seeded_poles(seed, prepared.scale, states, &prepared.omegas);
    let grown = least_squares_fit(
        &prepared,
        states,
        options,
        &mut singular_values,
        monitor,
        search,
        &seed,
        cache,
    )?;
    let model = lawson(grown.least_squares.clone(), &prepared, monitor)?;
    let cost = prepared.weighted().cost(&model);
    let mut stages = vec![
        (Refinement::Minimax, prepared.restore(&model)),
        (
            Refinement::LeastSquares,
            prepared.restore(&grown.least_squares),
        ),
    ];
    let path = path_iterations(options);
    for (&iterations, karpel) in path.iter().zip(&grown.minimum_state_path) {
        let stage = Refinement::MinimumStateStart { iterations };
        stages.push((stage, prepared.restore(karpel)));
    }
    for (&iterations, roger) in path.iter().zip(&grown.roger_path) {
        stages.push((
            Refinement::RogerStart { iterations },
            prepared.restore(roger),
        ));
    }
    Ok(StatesFit {
        model: prepared.restore(&model),
        stages,
        cost,
        singular_values,
    })
}

/// The iterations after which the refinement from an incumbent's start is kept as a stage:
/// PATH_ITERATIONS, or the one a request pins.
fn path_iterations(options: &RealizeOptions) -> Vec<usize> {
    match options.refinement.and_then(Refinement::iterations) {
        Some(n) => vec![n],
        None => PATH_ITERATIONS.to_vec(),
    }
}

/// The least-squares model with `states` states, and the incumbents' starts it may have come
/// from.
struct LeastSquaresFit {
    least_squares: RankOneModel,
    /// Karpel's minimum-state fit made consistent in this model class, when it was a start, and
    /// its refinement after each of PATH_ITERATIONS (empty otherwise)
    minimum_state_path: Vec<RankOneModel>,
    /// Roger's fit, the same way
    roger_path: Vec<RankOneModel>,
}

/// The least-squares model with `states` states: every start refined START_ITERATIONS, the
/// best one to convergence.
///
/// The model with half as many states, grown by states of zero residue, was a start too, and
/// the fit of that smaller model a start of its own, down to one state: half of every fit's
/// time. It never won: in 1 100 fits (issue 8's table at 4, 8 and 16 states, the defaults'
/// sweep and its refits on the 4 × 4 wing, the discretization of two reduced models) no grown
/// start came within 1 % of the best start's cost, because the alternating least squares
/// that make a start consistent give the added states, whose c is zero, b = 0 as well, and a
/// state with c = b = 0 has a zero gradient: the grown start is the smaller model.
#[allow(clippy::too_many_arguments)]
fn least_squares_fit(
    prepared: &Prepared,
    states: usize,
    options: &RealizeOptions,
    singular_values: &mut Vec<f64>,
    monitor: &dyn Monitor,
    search: Search,
    seed: &PoleSet,
    cache: Option<&FitCache>,
) -> Result<LeastSquaresFit, Error> {
    let optimize_lags = search == Search::Thorough && prepared.sparse;
    let data = prepared.weighted();
    let degree = options.polynomial_degree;
    let (n_y, n_u) = shape(&prepared.values);
    let seeded =
        (!seed.is_empty()).then(|| with_residues(seed.clone(), prepared, n_y, n_u, degree));
    let (starts, karpel_index, roger_index) = match seeded {
        Some(start) if search == Search::Continued => (vec![start], None, None),
        seeded => {
            let (mut starts, loewner_values) = starts(prepared, states, options, cache)?;
            starts.extend(seeded);
            if singular_values.is_empty() {
                *singular_values = loewner_values;
            }
            let karpel = minimum_state_start(prepared, states, degree, optimize_lags, monitor)?;
            let karpel_index = karpel.is_some().then_some(starts.len());
            starts.extend(karpel);
            let roger = roger_start(prepared, states, degree);
            let roger_index = roger.is_some().then_some(starts.len());
            starts.extend(roger);
            (starts, karpel_index, roger_index)
        }
    };
    // the starts are independent: refined side by side within the thread budget (inside a
    // sweep's parallel folds the budget is one, and they run one after the other as before);
    // the workers only see cancellation; progress is reported here, before and after them
    checkpoint(monitor, 0.0)?;
    let cancel = CancelOnly(monitor);
    let indexed: Vec<(usize, RankOneModel)> = starts.into_iter().enumerate().collect();
    let outcomes = map_parallel(
        &indexed,
        |(n, start)| {
            check_cancelled(&cancel)?;
            let consistent = alternate(start.clone(), &data, &cancel)?;
            let incumbent = [karpel_index, roger_index].contains(&Some(*n));
            let snapshots = if incumbent {
                path_iterations(options)
            } else {
                Vec::new()
            };
            let (model, path) =
                refine_path(consistent, &data, START_ITERATIONS, &snapshots, &cancel)?;
            let path: Vec<RankOneModel> = path
                .into_iter()
                .take_while(|m| data.cost(m).is_finite())
                .collect();
            Ok((model, path))
        },
        || {
            Err(Error::NoConvergence(
                "the refinement of a start (it panicked)",
            ))
        },
    );
    let mut refined = Vec::with_capacity(outcomes.len());
    let (mut minimum_state_path, mut roger_path) = (Vec::new(), Vec::new());
    for (n, outcome) in outcomes.into_iter().enumerate() {
        let (model, path) = outcome?;
        if karpel_index == Some(n) {
            minimum_state_path = path;
        } else if roger_index == Some(n) {
            roger_path = path;
        }
        refined.push(model);
    }
    checkpoint(monitor, 1.0)?;
    // a start whose least squares broke down (a non-finite cost) is no candidate: total_cmp
    // would rank a negative NaN first
    let best = refined
        .into_iter()
        .map(|m| (data.cost(&m), m))
        .filter(|(cost, _)| cost.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, m)| m)
        .ok_or(Error::NoConvergence("the minimal-state fit"))?;
    Ok(LeastSquaresFit {
        least_squares: refine(best, &data, MAX_ITERATIONS, monitor)?,
        minimum_state_path,
        roger_path,
    })
}

/// Karpel's minimum-state fit with `states` lags, as a start: it is a model of this class
/// (real poles, rank-one residues). With its lags optimized (variable projection on the lag
/// roots, inside the band) it reaches minima that the joint refinement does not find from
/// the other starts on sparse data, and the refined model then fits at least as well as the
/// incumbent: on 12-frequency wing data with 16 states, held-out errors of 2e-2 instead of
/// 2e-1.
fn minimum_state_start(
    prepared: &Prepared,
    states: usize,
    degree: usize,
    optimize_lags: bool,
    monitor: &dyn Monitor,
) -> Result<Option<RankOneModel>, Error> {
    let samples = prepared.samples();
    let fit = FitSet {
        omegas: &samples.omegas,
        values: &samples.values,
    };
    let options = MinimumStateOptions {
        lags: Lags::Count(states),
        polynomial_degree: degree,
        optimize_lags,
        polish_lags: false,
    };
    // a fit that fails is one start fewer; a cancellation stops the whole fit
    match minimum_state(&fit, &options, &CancelOnly(monitor)) {
        Ok(model) => Ok(in_this_class(&model, states, degree)),
        Err(Error::Cancelled) => Err(Error::Cancelled),
        Err(_) => Ok(None),
    }
}

/// Roger's fit with states / min(n_y, n_u) lags at its default roots, as a start, when the
/// count is a multiple: its residues have full rank min(n_y, n_u), which is as many rank-one
/// states at the same pole. A linear least-squares fit, so it costs next to nothing, and where
/// its evenly placed lags predict better than the refined poles the held-out error says so.
fn roger_start(prepared: &Prepared, states: usize, degree: usize) -> Option<RankOneModel> {
    let samples = prepared.samples();
    let (n_y, n_u) = shape(&samples.values);
    let per_lag = n_y.min(n_u).max(1);
    if states % per_lag != 0 {
        return None;
    }
    let fit = FitSet {
        omegas: &samples.omegas,
        values: &samples.values,
    };
    let options = RogerOptions {
        lags: Lags::Count(states / per_lag),
        polynomial_degree: degree,
    };
    in_this_class(&roger(&fit, &options).ok()?, states, degree)
}

/// A model of real poles as rank-one states: each residue c·b split into the outer products
/// of c's columns with b's rows. None unless that gives exactly `states` stable states.
fn in_this_class(model: &PoleResidue, states: usize, degree: usize) -> Option<RankOneModel> {
    if !model.pair_terms.is_empty() {
        return None;
    }
    let poly = [&model.d0, &model.d1, &model.d2]
        .into_iter()
        .take(degree + 1)
        .cloned()
        .collect();
    let mut reals = Vec::new();
    for t in &model.real_terms {
        // a NaN pole is no stable state either
        if t.pole.is_nan() || t.pole >= 0.0 {
            return None;
        }
        for r in 0..t.c.ncols() {
            reals.push(RealState {
                pole: t.pole,
                c: (0..t.c.nrows()).map(|i| t.c[(i, r)]).collect(),
                b: (0..t.b.ncols()).map(|l| t.b[(r, l)]).collect(),
            });
        }
    }
    (reals.len() == states).then_some(RankOneModel {
        reals,
        pairs: Vec::new(),
        poly,
    })
}

/// Lawson rounds at most (Lawson 1961): each reweights the least-squares problem by the
/// errors it left, which moves the fit towards the smallest worst-case relative error…
const LAWSON_ROUNDS: usize = 30;
/// …stopping when the worst error has not improved by 1 % over this many rounds: Lawson's
/// iteration converges linearly, and the last percent is not worth a refit per round.
const LAWSON_PATIENCE: usize = 3;

/// The fit and held-out errors are worst cases over frequencies; least squares spreads
/// the error instead. Lawson's iteration turns the weighted least-squares fit into a minimax
/// one: the weight of each point grows with the error it keeps. The model with the smallest
/// worst relative error is kept (the least-squares one if no round improves on it).
fn lawson(
    start: RankOneModel,
    prepared: &Prepared,
    monitor: &dyn Monitor,
) -> Result<RankOneModel, Error> {
    let n = prepared.n_data;
    // the errors at the samples; the points between them keep their weights
    let worst = |m: &RankOneModel| -> Vec<f64> {
        m.response(&prepared.omegas[..n])
            .iter()
            .zip(&prepared.values[..n])
            .zip(&prepared.weights[..n])
            .map(|((h, d), w)| (h - d).norm_l2() * w)
            .collect()
    };
    let mut errors = worst(&start);
    let mut best_worst = errors.iter().copied().fold(0.0, f64::max);
    let mut best = start.clone();
    let mut model = start;
    let mut lawson = vec![1.0; n];
    let mut stalled = 0;
    for _ in 0..LAWSON_ROUNDS {
        check_cancelled(monitor)?;
        let total: f64 = lawson.iter().zip(&errors).map(|(l, e)| l * e).sum();
        if !(total > 0.0 && total.is_finite()) {
            break;
        }
        for (l, e) in lawson.iter_mut().zip(&errors) {
            *l *= e / total;
        }
        // normalized so that the samples keep their total weight against the points between
        let weights: Vec<f64> = prepared
            .weights
            .iter()
            .enumerate()
            .map(|(k, w)| {
                if k < n {
                    w * (n as f64 * lawson[k]).sqrt()
                } else {
                    *w
                }
            })
            .collect();
        let data = WeightedData {
            omegas: &prepared.omegas,
            values: &prepared.values,
            weights: &weights,
        };
        model = refine(model, &data, LAWSON_ITERATIONS, monitor)?;
        errors = worst(&model);
        let w = errors.iter().copied().fold(0.0, f64::max);
        if w < 0.99 * best_worst {
            stalled = 0;
        } else {
            stalled += 1;
        }
        if w < best_worst {
            (best_worst, best) = (w, model.clone());
        }
        if stalled >= LAWSON_PATIENCE {
            break;
        }
    }
    Ok(best)
}

/// The data in the variable x = s/scale and divided by their largest ‖H‖_F: the relative
/// weights do not change, and neither huge nor tiny data over- or underflow in the fit.
///
/// With `smoothing` > 0, on sparse data (fewer than EQUATIONS_PER_UNKNOWN real equations per
/// unknown of the model) the fit also sees, between consecutive samples, the shape-preserving
/// cubic interpolant of the data (`models::pchip`) at FIT_POINTS_PER_INTERVAL points, which
/// together weigh `smoothing` samples: where the data leave a large model free, it follows
/// the data's trend instead of oscillating between them.
struct Prepared {
    scale: f64,
    size: f64,
    /// the samples first, then the points between them
    omegas: Vec<f64>,
    values: Vec<Mat<c64>>,
    weights: Vec<f64>,
    /// how many of the points are samples
    n_data: usize,
    /// fewer than EQUATIONS_PER_UNKNOWN real equations per unknown of the model
    sparse: bool,
}

impl Prepared {
    fn for_states(response: &Response, states: usize, options: &RealizeOptions) -> Prepared {
        let mut prepared = Prepared::of(response, options.weighting);
        let (n_y, n_u) = shape(&prepared.values);
        let equations = 2 * prepared.n_data * n_y * n_u;
        let sparse = equations
            < EQUATIONS_PER_UNKNOWN * unknowns(states, n_y, n_u, options.polynomial_degree);
        if sparse && options.smoothing > 0.0 {
            prepared.add_between_samples(options.smoothing);
        }
        prepared.sparse = sparse;
        prepared
    }

    fn add_between_samples(&mut self, smoothing: f64) {
        let mut order: Vec<usize> = (0..self.n_data).collect();
        order.sort_by(|&a, &b| self.omegas[a].total_cmp(&self.omegas[b]));
        let sorted: Vec<f64> = order.iter().map(|&k| self.omegas[k]).collect();
        let sorted_values: Vec<Mat<c64>> = order.iter().map(|&k| self.values[k].clone()).collect();
        let between: Vec<f64> = fit_grid(&sorted, 1.0)
            .into_iter()
            .filter(|w| sorted.binary_search_by(|x| x.total_cmp(w)).is_err())
            .collect();
        let values = pchip::interpolate(&sorted, &sorted_values, &between);
        let share = (smoothing / FIT_POINTS_PER_INTERVAL as f64).sqrt();
        let relative = relative_weights(&values);
        for ((w, v), r) in between.into_iter().zip(values).zip(relative) {
            let weight = match self.weights.first() {
                Some(_) if self.weights.iter().all(|x| *x == 1.0) => share,
                _ => share * r,
            };
            self.omegas.push(w);
            self.values.push(v);
            self.weights.push(weight);
        }
    }

    fn of(response: &Response, weighting: Weighting) -> Prepared {
        let scale = frequency_scale(&response.omegas);
        let top = response
            .values
            .iter()
            .map(|h| h.norm_l2())
            .fold(0.0, f64::max);
        let size = if top > 0.0 && top.is_finite() {
            top
        } else {
            1.0
        };
        let values: Vec<Mat<c64>> = response
            .values
            .iter()
            .map(|h| h * faer::Scale(c64::new(1.0 / size, 0.0)))
            .collect();
        Prepared {
            scale,
            size,
            omegas: response.omegas.iter().map(|w| w / scale).collect(),
            weights: match weighting {
                Weighting::Relative => relative_weights(&values),
                Weighting::Absolute => vec![1.0; values.len()],
            },
            n_data: values.len(),
            sparse: false,
            values,
        }
    }

    /// The samples alone.
    fn samples(&self) -> Response {
        Response {
            omegas: self.omegas[..self.n_data].to_vec(),
            values: self.values[..self.n_data].to_vec(),
        }
    }

    fn weighted(&self) -> WeightedData<'_> {
        WeightedData {
            omegas: &self.omegas,
            values: &self.values,
            weights: &self.weights,
        }
    }

    fn restore(&self, model: &RankOneModel) -> PoleResidue {
        let mut pr = model.to_pole_residue().rescaled(self.scale);
        let size = self.size;
        for t in &mut pr.real_terms {
            t.c = &t.c * faer::Scale(size);
        }
        for t in &mut pr.pair_terms {
            t.c = &t.c * faer::Scale(c64::new(size, 0.0));
        }
        for d in [&mut pr.d0, &mut pr.d1, &mut pr.d2] {
            *d = &*d * faer::Scale(size);
        }
        pr
    }
}

/// Real unknowns of a model with `states` states: a real state has 1 + n_y + n_u of them (a
/// pair twice as many for two states), less one per state for the scale shared by c and b.
pub fn unknowns(states: usize, n_y: usize, n_u: usize, degree: usize) -> usize {
    states * (n_y + n_u) + (degree + 1) * n_y * n_u
}

fn check_determined(prepared: &Prepared, states: usize, degree: usize) -> Result<(), Error> {
    let (n_y, n_u) = shape(&prepared.values);
    let equations = 2 * prepared.n_data * n_y * n_u;
    let needed = unknowns(states, n_y, n_u, degree);
    if needed > equations {
        return Err(Error::option(
            "states",
            format!(
                "{states} states with a polynomial part of degree {degree} have {needed} real \
                 unknowns, more than the {equations} real equations of {} frequencies; ask \
                 for fewer states or a lower `polynomial_degree`",
                prepared.n_data
            ),
        ));
    }
    Ok(())
}

/// A cache's map; a thread that panicked while holding it left a map that is still whole.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn shape(values: &[Mat<c64>]) -> (usize, usize) {
    values.first().map_or((0, 0), |h| (h.nrows(), h.ncols()))
}

/// Loewner orders tried as starts: `states` itself, and larger ones, because the polynomial
/// part takes up to (degree + 1)·min(n_y, n_u) = (degree + 1)·m of a descriptor model's
/// states: `states + m` and `states + (degree + 1)·m`. The orders between (`states + q·m`,
/// 1 < q ≤ degree) were starts too until measured (issue 24): over the 551 fits of
/// `bench_states` on issue 8's sets, `states` won 56, `states + m` 7 and `states + 3m` 40
/// (degree 2), `states + 2m` none, nor came within 1 % of the best, so each fit ran one
/// refinement for nothing.
fn loewner_orders(states: usize, n_y: usize, n_u: usize, degree: usize) -> Vec<usize> {
    let m = n_y.min(n_u);
    let mut orders = vec![states, states + m, states + (degree + 1) * m];
    orders.dedup();
    orders
}

fn starts(
    prepared: &Prepared,
    states: usize,
    options: &RealizeOptions,
    cache: Option<&FitCache>,
) -> Result<(Vec<RankOneModel>, Vec<f64>), Error> {
    let (n_y, n_u) = shape(&prepared.values);
    let mut singular_values = Vec::new();
    let degree = options.polynomial_degree;
    let response = prepared.samples();
    let key = cache.map(|_| fingerprint(&response.omegas, &response.values, None));
    let mut starts = Vec::new();
    for order in loewner_orders(states, n_y, n_u, degree) {
        let realize = || {
            let loewner = RealizeOptions {
                order: Some(order),
                form: Form::Ode,
                selection: Selection::Loewner,
                ..options.clone()
            };
            // an order the data cannot support is simply not a start; the refinement makes up
            // for bases that are not accurate to rounding (`svd::seeding`)
            seeding(|| realize_response(&response, &loewner, &NoMonitor))
                .ok()
                .map(|realized| LoewnerStart {
                    ode: realized.ode,
                    singular_values: realized.quality.singular_values,
                })
        };
        let realized = match (cache, key) {
            (Some(cache), Some(key)) => {
                let hit = lock(&cache.loewner).get(&(key, order)).cloned();
                match hit {
                    Some(found) => found,
                    None => {
                        let found = realize();
                        lock(&cache.loewner).insert((key, order), found.clone());
                        found
                    }
                }
            }
            _ => realize(),
        };
        if let Some(realized) = realized {
            if singular_values.is_empty() {
                singular_values = realized.singular_values.clone();
            }
            let poles = important_poles(&realized.ode, states);
            starts.push(with_residues(poles, prepared, n_y, n_u, degree));
        }
    }
    starts.push(with_residues(
        spread_poles(states, &prepared.omegas),
        prepared,
        n_y,
        n_u,
        degree,
    ));
    Ok((starts, singular_values))
}

/// A start's poles: `None` real, `Some` a pair's upper pole.
type PoleSet = Vec<c64>;

/// The poles of a Loewner ODE form that matter most — by the peak gain σ₁/|Re p| of their
/// residue — filling exactly `states` states (a pair takes two); what is missing is filled
/// with real poles spread over the band.
fn important_poles(model: &PoleResidue, states: usize) -> PoleSet {
    let mut ranked: Vec<(f64, c64)> = Vec::new();
    for t in &model.real_terms {
        let gain = t.c.norm_l2() * t.b.norm_l2() / t.pole.abs().max(f64::MIN_POSITIVE);
        ranked.push((gain, c64::new(-t.pole.abs(), 0.0)));
    }
    for t in &model.pair_terms {
        let gain = t.c.norm_l2() * t.b.norm_l2() / t.pole.re.abs().max(f64::MIN_POSITIVE);
        ranked.push((gain, c64::new(-t.pole.re.abs(), t.pole.im.abs())));
    }
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut chosen = PoleSet::new();
    let mut used = 0;
    for (_, p) in &ranked {
        let size = if p.im == 0.0 { 1 } else { 2 };
        if used + size <= states {
            chosen.push(*p);
            used += size;
        } else if used < states {
            // one state left for a pair: its modulus as a real pole
            chosen.push(c64::new(-p.norm(), 0.0));
            used += 1;
        }
    }
    let top = ranked.iter().map(|(_, p)| p.norm()).fold(1.0, f64::max);
    for extra in spread_poles(states - used, &[top]) {
        chosen.push(extra);
    }
    chosen
}

/// A seed's poles in the scaled variable, filling exactly `states` states in the order given
/// (a pair takes two, a pair with one state left its modulus as a real pole), the rest spread
/// over the band; empty without a seed. Unstable or non-finite poles are no start.
fn seeded_poles(seed: &[c64], scale: f64, states: usize, omegas: &[f64]) -> PoleSet {
    let mut chosen = PoleSet::new();
    let mut used = 0;
    for p in seed {
        if !(p.re < 0.0 && p.re.is_finite() && p.im.is_finite()) || p.im < 0.0 || used == states {
            continue;
        }
        let p = *p / scale;
        if p.im > 0.0 && used + 2 <= states {
            chosen.push(p);
            used += 2;
        } else {
            chosen.push(c64::new(if p.im > 0.0 { -p.norm() } else { p.re }, 0.0));
            used += 1;
        }
    }
    if chosen.is_empty() {
        return chosen;
    }
    chosen.extend(spread_poles(states - used, omegas));
    chosen
}

/// `count` real poles −ω, geometric over the sampled band (the smallest positive frequency up
/// to the largest): one per band segment, where the data would place lags.
fn spread_poles(count: usize, omegas: &[f64]) -> PoleSet {
    let top = omegas
        .iter()
        .copied()
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let low = omegas
        .iter()
        .copied()
        .filter(|w| *w > 0.0)
        .fold(top, f64::min)
        .min(top / 10.0);
    (0..count)
        .map(|k| {
            let t = (k as f64 + 1.0) / (count as f64 + 1.0);
            c64::new(-low * (top / low).powf(t), 0.0)
        })
        .collect()
}

/// A rank-one model on the given poles: b all ones (every input excites every state), then c
/// and the polynomial part by least squares; `alternate` makes both factors consistent.
fn with_residues(
    poles: PoleSet,
    prepared: &Prepared,
    n_y: usize,
    n_u: usize,
    degree: usize,
) -> RankOneModel {
    let ones_real = vec![1.0; n_u];
    let ones_complex = vec![c64::new(1.0, 0.0); n_u];
    let mut model = RankOneModel {
        reals: Vec::new(),
        pairs: Vec::new(),
        poly: vec![Mat::zeros(n_y, n_u); degree + 1],
    };
    for p in poles {
        if p.im == 0.0 {
            model.reals.push(RealState {
                pole: p.re,
                c: vec![0.0; n_y],
                b: ones_real.clone(),
            });
        } else {
            model.pairs.push(PairState {
                pole: p,
                c: vec![c64::new(0.0, 0.0); n_y],
                b: ones_complex.clone(),
            });
        }
    }
    fit_left(&model, &prepared.weighted())
}

/// Alternating least squares on the factors with the poles fixed: c and D given b, then b and
/// D given c (the same step on the transposed problem).
fn alternate(
    mut model: RankOneModel,
    data: &WeightedData<'_>,
    monitor: &dyn Monitor,
) -> Result<RankOneModel, Error> {
    let transposed = transposed_values(data.values);
    let data_t = WeightedData {
        omegas: data.omegas,
        values: &transposed,
        weights: data.weights,
    };
    for _ in 0..ALTERNATIONS {
        check_cancelled(monitor)?;
        model = fit_left(&model.transposed(), &data_t).transposed();
        model = fit_left(&model, data);
    }
    Ok(model)
}

/// With the poles and b fixed, c and the polynomial part are linear: one least-squares problem
/// whose design is shared by all output rows.
fn fit_left(model: &RankOneModel, data: &WeightedData<'_>) -> RankOneModel {
    let (n_y, n_u) = (model.n_outputs(), model.n_inputs());
    let n_state_columns = model.reals.len() + 2 * model.pairs.len();
    let columns = n_state_columns + (model.degree() + 1) * n_u;
    let rows = 2 * data.omegas.len() * n_u;
    let mut design = Mat::<f64>::zeros(rows, columns);
    let mut rhs = Mat::<f64>::zeros(rows, n_y);
    let i_unit = c64::new(0.0, 1.0);
    for (k, &w) in data.omegas.iter().enumerate() {
        let s = c64::new(0.0, w);
        let weight = data.weights[k];
        for l in 0..n_u {
            let row = 2 * (k * n_u + l);
            let mut put = |col: usize, v: c64| {
                design[(row, col)] = v.re;
                design[(row + 1, col)] = v.im;
            };
            for (j, r) in model.reals.iter().enumerate() {
                put(j, r.b[l] * weight / (s - r.pole));
            }
            for (j, p) in model.pairs.iter().enumerate() {
                let f = p.b[l] * weight / (s - p.pole);
                let g = p.b[l].conj() * weight / (s - p.pole.conj());
                let col = model.reals.len() + 2 * j;
                put(col, f + g);
                put(col + 1, i_unit * (f - g));
            }
            let mut power = c64::new(weight, 0.0);
            for q in 0..=model.degree() {
                put(n_state_columns + q * n_u + l, power);
                power *= s;
            }
            for i in 0..n_y {
                let v = data.values[k][(i, l)] * weight;
                rhs[(row, i)] = v.re;
                rhs[(row + 1, i)] = v.im;
            }
        }
    }
    let x = least_squares(design.as_ref(), rhs.as_ref());
    let mut fitted = model.clone();
    for (j, r) in fitted.reals.iter_mut().enumerate() {
        r.c = (0..n_y).map(|i| x[(j, i)]).collect();
    }
    for (j, p) in fitted.pairs.iter_mut().enumerate() {
        let col = model.reals.len() + 2 * j;
        p.c = (0..n_y)
            .map(|i| c64::new(x[(col, i)], x[(col + 1, i)]))
            .collect();
    }
    for (q, d) in fitted.poly.iter_mut().enumerate() {
        *d = Mat::from_fn(n_y, n_u, |i, l| x[(n_state_columns + q * n_u + l, i)]);
    }
    fitted
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::models::evaluate::Evaluator;

    /// Data of a known 5-state, 3 × 2 model (one real pole, two lightly damped pairs, a
    /// polynomial part): five states reproduce it to rounding, from the Loewner starts.
    #[test]
    fn five_states_recover_a_five_state_model() {
        let truth = RankOneModel {
            reals: vec![RealState {
                pole: -0.8,
                c: vec![1.0, -0.5, 0.2],
                b: vec![0.7, 1.1],
            }],
            pairs: vec![
                PairState {
                    pole: c64::new(-0.05, 2.0),
                    c: vec![c64::new(0.3, 0.1), c64::new(-0.4, 0.2), c64::new(1.0, 0.0)],
                    b: vec![c64::new(0.2, -0.3), c64::new(0.5, 0.5)],
                },
                PairState {
                    pole: c64::new(-0.3, 5.0),
                    c: vec![c64::new(1.0, 1.0), c64::new(0.0, 0.6), c64::new(-0.2, 0.1)],
                    b: vec![c64::new(1.0, 0.0), c64::new(-0.7, 0.4)],
                },
            ],
            poly: vec![
                Mat::from_fn(3, 2, |i, l| 0.5 * i as f64 - l as f64),
                Mat::from_fn(3, 2, |i, l| 0.01 * (i + l) as f64),
                Mat::zeros(3, 2),
            ],
        };
        let omegas: Vec<f64> = (0..60).map(|k| 0.01 * 1.1f64.powi(k)).collect();
        let response = Response {
            values: truth.response(&omegas),
            omegas: omegas.clone(),
        };
        let fit = fit_states(
            &response,
            5,
            &RealizeOptions::default(),
            Search::Thorough,
            &NoMonitor,
        )
        .unwrap();
        assert_eq!(fit.model.order(), 5);
        let got = Evaluator::from_pole_residue(&fit.model)
            .eval_imaginary_axis(&omegas)
            .unwrap();
        for (h, m) in response.values.iter().zip(&got) {
            assert!(
                (h - m).norm_l2() < 1e-8 * h.norm_l2(),
                "{}",
                (h - m).norm_l2()
            );
        }
    }
}
