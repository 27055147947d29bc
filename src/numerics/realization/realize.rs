//! The `realize` job for one sample set: Loewner pencil → SVD projection → descriptor model
//! (paper 000 eq. 7) → stable ODE form (paper 000 §4.1), with the quality block of API.md.

use faer::{c64, Mat};

use crate::numerics::linalg::svd::RankRule;
use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::{max_abs_error, normalized_error};
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::poles::{descriptor_poles, finite_poles};
use crate::numerics::models::quality::{Quality, Refinement};
use crate::numerics::models::response::{descriptor_response, fit_grid, frequency_scale};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::stability::{is_stable, Stabilize};
use crate::numerics::models::state_space::{Descriptor, Form, StateSpace};
use crate::numerics::monitor::{begin_stage, checkpoint};
use crate::numerics::realization::hinf_projection::projected_descriptor;
use crate::numerics::realization::lags::Lags;
use crate::numerics::realization::loewner::{
    build_pencil, order_too_large, projection_bases, LoewnerPencil, Side,
};
use crate::numerics::realization::model_selection::realize_selected;
use crate::numerics::realization::ode_form::{ode_form, FitSet, OdeSettings};
use crate::numerics::realization::subspace::{Complement, SubspaceMethod};
use crate::numerics::realization::tangential::{
    directions, pencil_size, resolve, split, Partition, Tangential,
};
use crate::numerics::{Error, FrequencyData, Monitor};

/// The default pole cut-off is this multiple of the largest sampled |s|: about ten keeps the
/// accuracy on the reference data, while paper 000's ρ∞ = 2 belongs to its own scaling.
pub const DEFAULT_CUTOFF_FACTOR: f64 = 10.0;
/// Directions and sketches are pseudo-random but fixed: the same request gives the same model.
pub const SEED: u64 = 0x0AE9_0F0A_11CE_5EED;

/// The `realize` options of API.md, defaults resolved.
/// A model chosen for the user predicts between the samples within twice its error at them
/// (issue 8's requirement for the defaults): its fit error is then a fair account of it.
pub const DEFAULT_MAX_VALIDATION_RATIO: f64 = 2.0;

#[derive(Debug, Clone, PartialEq)]
pub struct RealizeOptions {
    pub order: Option<usize>,
    pub tolerance: f64,
    pub tangential: Tangential,
    pub partition: Partition,
    pub form: Form,
    pub polynomial_degree: usize,
    /// in the model's variable (rad/s for physical units); None: DEFAULT_CUTOFF_FACTOR·max|s|
    pub pole_cutoff: Option<f64>,
    pub stabilize: Stabilize,
    /// with `Stabilize::Hinf`, the ODE form's input directions and D0 refitted to the data on
    /// the projection's poles, output directions, D1 and D2 (no state added; the
    /// projection's optimality given up for a smaller fit error)
    pub hinf_refit: bool,
    /// what the fits of `states`, `max_states` and the incumbent methods minimize
    pub weighting: Weighting,
    pub method: FitMethod,
    pub selection: Selection,
    /// compute the held-out error of the returned model (refits the data once per fold)
    pub validate: bool,
    /// weight, per interval between two samples and relative to one sample, of the
    /// shape-preserving interpolant of the data in a fit with a given number of states on
    /// sparse data (0: the samples alone)
    pub smoothing: f64,
    /// automatic choices (`"auto"`, `max_states`) consider only the models whose held-out
    /// error is at most this multiple of their fit error, when any is; None: all
    pub max_validation_ratio: Option<f64>,
    /// the stage of a minimal-state fit to return; None: the one the held-out error chooses
    /// (the minimax one without validation)
    pub refinement: Option<Refinement>,
}

/// How the model is built: the Loewner framework, or an incumbent rational-function fit.
#[derive(Debug, Clone, PartialEq)]
pub enum FitMethod {
    Loewner,
    /// Karpel's minimum-state: one state per lag
    MinimumState {
        lags: Option<Lags>,
        optimize_lags: bool,
    },
    /// Roger: min(n_y, n_u) states per lag
    Roger {
        lags: Option<Lags>,
    },
    /// the subspace family of paper 001 (§III.A, §IV, §V, §VI.A)
    Subspace {
        method: SubspaceMethod,
        /// continuous-time poles in the model's variable
        imposed: Vec<c64>,
        complement: Complement,
    },
}

impl FitMethod {
    pub fn as_str(&self) -> &'static str {
        match self {
            FitMethod::Loewner => "loewner",
            FitMethod::MinimumState { .. } => "minimum_state",
            FitMethod::Roger { .. } => "roger",
            FitMethod::Subspace { method, .. } => method.as_str(),
        }
    }
}

/// How the size of the model is decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Selection {
    /// the Loewner step's `order`, or `tolerance` on its singular values (order: integer/null)
    Loewner,
    /// by held-out error (order: "auto")
    Auto,
    /// exactly this many states
    States(usize),
    /// at most `max` states: the fewest whose held-out error reaches `target`, else the best
    MaxStates { max: usize, target: Option<f64> },
}

/// The error a least-squares fit minimizes, point by point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weighting {
    /// ‖Ĥ − H‖_F / ‖H‖_F at each frequency: every frequency counts alike, however small H is
    Relative,
    /// ‖Ĥ − H‖_F: the largest values dominate (for a bound on the absolute error)
    Absolute,
}

impl Weighting {
    pub fn as_str(self) -> &'static str {
        match self {
            Weighting::Relative => "relative",
            Weighting::Absolute => "absolute",
        }
    }
}

impl Default for RealizeOptions {
    fn default() -> Self {
        RealizeOptions {
            order: None,
            tolerance: 1e-8,
            tangential: Tangential::Auto,
            partition: Partition::Alternate,
            form: Form::Ode,
            polynomial_degree: 2,
            pole_cutoff: None,
            stabilize: Stabilize::Mirror,
            hinf_refit: false,
            weighting: Weighting::Relative,
            method: FitMethod::Loewner,
            // the engine's default is the Loewner step as configured; the API's is "auto"
            selection: Selection::Loewner,
            validate: true,
            smoothing: 0.0,
            max_validation_ratio: Some(DEFAULT_MAX_VALIDATION_RATIO),
            refinement: None,
        }
    }
}

impl RealizeOptions {
    pub fn check(&self) -> Result<(), Error> {
        self.check_selection()?;
        if self.order == Some(0) {
            return Err(Error::option("order", "must be at least 1"));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::option("tolerance", "must lie in (0, 1)"));
        }
        if self.polynomial_degree > 2 {
            return Err(Error::option("polynomial_degree", "must be 0, 1 or 2"));
        }
        if self.hinf_refit && self.stabilize != Stabilize::Hinf {
            return Err(Error::option(
                "hinf_refit",
                "goes with \"stabilize\": \"hinf\"",
            ));
        }
        if self
            .pole_cutoff
            .is_some_and(|c| !(c > 0.0 && c.is_finite()))
        {
            return Err(Error::option("pole_cutoff", "must be a positive number"));
        }
        Ok(())
    }
}

impl RealizeOptions {
    fn check_selection(&self) -> Result<(), Error> {
        let loewner_only =
            self.method == FitMethod::Loewner && self.selection == Selection::Loewner;
        if self.form == Form::Descriptor && !loewner_only {
            return Err(Error::option(
                "form",
                "\"descriptor\" is the Loewner realization (E, A, B, C) of an `order` or                  `tolerance`; models with a chosen number of states and the incumbent methods                  exist in ODE form only",
            ));
        }
        match self.selection {
            Selection::States(0) => Err(Error::option("states", "must be at least 1")),
            Selection::MaxStates { max: 0, .. } => {
                Err(Error::option("max_states", "must be at least 1"))
            }
            Selection::MaxStates {
                target: Some(t), ..
            } if !(t > 0.0 && t.is_finite()) => {
                Err(Error::option("target_error", "must be a positive number"))
            }
            _ => Ok(()),
        }
    }
}

/// A model realized from one sample set: both forms are kept, `form` says which was asked for.
#[derive(Debug, Clone)]
pub struct RealizedModel {
    pub form: Form,
    /// (E, A, B, C) with D = 0, in the model's variable; None for the fits that exist in ODE
    /// form only (a given number of states, minimum-state, Roger)
    pub descriptor: Option<StateSpace>,
    pub ode: PoleResidue,
    pub quality: Quality,
    /// the directions actually used (`auto` resolved)
    pub tangential: Tangential,
}

impl RealizedModel {
    /// The realization in the asked-for form.
    pub fn state_space(&self, form: Form) -> StateSpace {
        match form {
            Form::Descriptor => match &self.descriptor {
                Some(d) => d.clone(),
                None => self.ode.to_state_space(),
            },
            Form::Ode => self.ode.to_state_space(),
        }
    }

    pub fn evaluator(&self, form: Form) -> Evaluator {
        match (form, &self.descriptor) {
            (Form::Descriptor, Some(d)) => Evaluator::from_state_space(d),
            _ => Evaluator::from_pole_residue(&self.ode),
        }
    }

    pub fn poles(&self, form: Form) -> Result<Vec<c64>, Error> {
        match (form, &self.descriptor) {
            (Form::Descriptor, Some(d)) => descriptor_poles(d),
            _ => Ok(self.ode.poles()),
        }
    }
}

/// Real copies of the pencil a realization holds at its peak: 𝕃 and 𝕃σ, their two stacked
/// copies and the four complex products they are assembled from.
pub const PENCIL_COPIES: u64 = 10;

/// What a realization of this data with these options will be like, known before the pencil
/// is built: the directions `auto` resolves to and the pencil's size.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    pub tangential: Tangential,
    pub rows: usize,
    pub cols: usize,
}

impl Plan {
    pub fn new(
        omegas: &[f64],
        n_outputs: usize,
        n_inputs: usize,
        options: &RealizeOptions,
    ) -> Plan {
        let (left, right) = split(omegas.len(), options.partition);
        let tangential = resolve(
            options.tangential,
            omegas,
            &left,
            &right,
            n_outputs,
            n_inputs,
        );
        let (rows, cols) = pencil_size(tangential, omegas, &left, &right, n_outputs, n_inputs);
        Plan {
            tangential,
            rows,
            cols,
        }
    }

    /// The largest order the pencil supports: its smaller side.
    pub fn largest_order(&self) -> usize {
        self.rows.min(self.cols)
    }

    /// Bytes the realization needs at its peak: 𝕃 and 𝕃σ, their two stacked copies and the
    /// four complex products they are assembled from, about ten real copies of the pencil.
    pub fn memory_bytes(&self) -> u64 {
        PENCIL_COPIES.saturating_mul(self.pencil_bytes())
    }

    /// One real copy of the pencil.
    pub fn pencil_bytes(&self) -> u64 {
        8u64.saturating_mul(self.rows as u64)
            .saturating_mul(self.cols as u64)
    }

    /// The plan for a data set known only by its shape (before it is read): every frequency
    /// taken as non-zero, which makes the pencil at most one row and column too large.
    pub fn of_shape(
        n_frequencies: usize,
        n_outputs: usize,
        n_inputs: usize,
        options: &RealizeOptions,
    ) -> Plan {
        let omegas: Vec<f64> = (1..=n_frequencies).map(|k| k as f64).collect();
        Plan::new(&omegas, n_outputs, n_inputs, options)
    }

    /// A realization that would need more than `limit` bytes is refused before it starts,
    /// saying what would make it fit.
    pub fn check_memory(&self, copies: u64, limit: u64) -> Result<(), Error> {
        let needed = copies.saturating_mul(self.pencil_bytes());
        if needed <= limit {
            return Ok(());
        }
        let (directions, field) = match self.tangential {
            Tangential::Svd | Tangential::Random => (String::new(), "dataset_id"),
            _ => (
                "\"tangential\": \"svd\" or \"random\" (one row and column per frequency), "
                    .to_string(),
                "options.tangential",
            ),
        };
        Err(Error::TooLarge {
            needed,
            limit,
            field,
            advice: format!(
                "the Loewner pencil is {} × {}; use {directions}fewer frequencies, or raise \
                 jobs.memory_limit_bytes",
                self.rows, self.cols
            ),
        })
    }

    /// An order above what the pencil supports is refused before anything is built.
    pub fn check_order(&self, options: &RealizeOptions) -> Result<(), Error> {
        match options.order {
            Some(order) if order > self.largest_order() => {
                Err(order_too_large(self.largest_order()))
            }
            _ => Ok(()),
        }
    }
}

/// Realizes a non-parametric data set.
pub fn realize(
    data: &FrequencyData,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    options.check()?;
    if data.is_parametric() {
        return Err(Error::option(
            "parametric",
            "a parametric data set needs the `parametric` option",
        ));
    }
    let mut model = realize_selected(&Response::from_data(data, 0), options, monitor)?;
    model.quality.warnings.extend(data.warnings.iter().cloned());
    Ok(model)
}

/// Everything of `realize` after the data checks; the parametric methods reuse it.
///
/// The data are normalized first (`models::scaling`: units must not change the model) and the
/// frequencies scaled to a largest |s| of one; both are undone in the returned model.
pub fn realize_response(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    begin_stage(monitor, "pencil", 0.0)?;
    let scale = frequency_scale(&response.omegas);
    let scaled: Vec<f64> = response.omegas.iter().map(|w| w / scale).collect();
    let plan = Plan::new(&scaled, response.n_outputs(), response.n_inputs(), options);
    plan.check_order(options)?;
    let units = Scaling::of(&response.values);
    let normalized: Vec<Mat<c64>> = response.values.iter().map(|h| units.normalize(h)).collect();
    let (descriptor, singular_values) =
        descriptor_realization(&normalized, &scaled, plan.tangential, options, monitor)?;
    begin_stage(monitor, "ODE form", 0.7)?;

    // the optimal RH∞ projection is optimal in the data's units: the normalization's row and
    // column factors would change the H∞ norm it minimizes, so it works on the data scaled by
    // one power of two only
    let (descriptor, normalized, units) = match options.stabilize {
        Stabilize::Hinf => {
            let relative = units.relative_to_uniform();
            let values = normalized.iter().map(|h| relative.restore(h)).collect();
            (
                relative.restore_descriptor(descriptor),
                values,
                units.uniform(),
            )
        }
        _ => (descriptor, normalized, units),
    };
    let settings = ode_settings(options, scale);
    let (fit_omegas, fit_values) = fit_points(&descriptor, &scaled, &normalized, &settings)?;
    let fit = FitSet {
        omegas: &fit_omegas,
        values: &fit_values,
    };
    let ode = units.restore_pole_residue(ode_form(&descriptor, &fit, &settings)?.rescaled(scale));
    begin_stage(monitor, "quality", 0.9)?;

    let descriptor =
        units.restore_state_space(stabilized_descriptor(descriptor, options.stabilize, scale)?);
    let mut model = RealizedModel {
        form: options.form,
        descriptor: Some(descriptor),
        ode,
        quality: Quality::default(),
        tangential: plan.tangential,
    };
    model.quality = quality(&model, response, singular_values)?;
    checkpoint(monitor, 1.0)?;
    Ok(model)
}

/// The descriptor form in the model's variable: Köhler's projection for `hinf` (paper 002
/// eq. 8), the Loewner realization itself otherwise (`mirror` and `drop` act on the ODE form's
/// poles; a descriptor model has no such poles to move).
fn stabilized_descriptor(
    descriptor: Descriptor,
    stabilize: Stabilize,
    scale: f64,
) -> Result<StateSpace, Error> {
    if stabilize != Stabilize::Hinf {
        return Ok(descriptor.into_physical(scale));
    }
    let projected = projected_descriptor(&descriptor)?;
    let mut physical = projected.descriptor.into_physical(scale);
    physical.d = projected.d;
    // D1 s′ + D2 s′² with s′ = s/scale, the variable the pencil was realized in
    physical.d1 = projected.d1.map(|d1| d1 * faer::Scale(1.0 / scale));
    physical.d2 = projected
        .d2
        .map(|d2| d2 * faer::Scale(1.0 / (scale * scale)));
    Ok(physical)
}

/// The least-squares step of the ODE form needs several times more equations than unknowns,
/// or it oscillates between the samples: with fewer, the descriptor model's own response (which
/// interpolates the data) is added between consecutive samples.
pub const EQUATIONS_PER_UNKNOWN: usize = 4;

fn fit_points(
    descriptor: &Descriptor,
    scaled: &[f64],
    values: &[Mat<c64>],
    settings: &OdeSettings,
) -> Result<(Vec<f64>, Vec<Mat<c64>>), Error> {
    let poles = finite_poles(descriptor, settings.cutoff)?;
    let unknowns: usize = poles
        .iter()
        .map(|p| if p.im == 0.0 { 1 } else { 2 })
        .sum::<usize>()
        + settings.polynomial_degree
        + 1;
    if 2 * scaled.len() >= EQUATIONS_PER_UNKNOWN * unknowns {
        return Ok((scaled.to_vec(), values.to_vec()));
    }
    let between: Vec<f64> = fit_grid(scaled, 1.0)
        .into_iter()
        .filter(|w| scaled.binary_search_by(|x| x.total_cmp(w)).is_err())
        .collect();
    let mut omegas = scaled.to_vec();
    let mut fit_values = values.to_vec();
    omegas.extend_from_slice(&between);
    fit_values.extend(descriptor_response(descriptor, &between)?);
    Ok((omegas, fit_values))
}

pub fn ode_settings(options: &RealizeOptions, scale: f64) -> OdeSettings {
    OdeSettings {
        cutoff: options
            .pole_cutoff
            .map_or(DEFAULT_CUTOFF_FACTOR, |c| c / scale),
        stabilize: options.stabilize,
        hinf_refit: options.hinf_refit,
        polynomial_degree: options.polynomial_degree,
        pole_count: None,
        truncate_residues: true,
    }
}

/// The real Loewner pencil of (normalized) data at scaled frequencies, with the partition and
/// directions a realization uses: what the rank decision is taken on.
pub fn loewner_pencil(
    values: &[Mat<c64>],
    scaled: &[f64],
    tangential: Tangential,
    partition: Partition,
    monitor: &dyn Monitor,
) -> Result<LoewnerPencil, Error> {
    let (left, right) = split(scaled.len(), partition);
    let dirs = directions(tangential, values, scaled, &left, &right, SEED);
    let side = |nodes: &[usize], directions| Side {
        omegas: nodes.iter().map(|&k| scaled[k]).collect(),
        values: nodes.iter().map(|&k| &values[k]).collect(),
        directions,
    };
    build_pencil(
        &side(&left, &dirs.left),
        &side(&right, &dirs.right),
        monitor,
    )
}

fn descriptor_realization(
    values: &[Mat<c64>],
    scaled: &[f64],
    tangential: Tangential,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<(Descriptor, Vec<f64>), Error> {
    let pencil = loewner_pencil(values, scaled, tangential, options.partition, monitor)?;
    begin_stage(monitor, "singular values", 0.15)?;
    let rule = RankRule {
        order: options.order,
        tolerance: options.tolerance,
    };
    let bases = projection_bases(
        pencil.horizontal().as_ref(),
        pencil.vertical_transposed().as_ref(),
        rule,
        SEED,
        monitor,
    )?;
    checkpoint(monitor, 0.6)?;
    Ok((
        pencil.project(bases.y.as_ref(), bases.x.as_ref()),
        bases.singular_values,
    ))
}

fn quality(
    model: &RealizedModel,
    response: &Response,
    singular_values: Vec<f64>,
) -> Result<Quality, Error> {
    let values = model
        .evaluator(model.form)
        .eval_imaginary_axis(&response.omegas)?;
    Ok(Quality {
        normalized_error: normalized_error(&response.values, &values)?,
        max_abs_error: max_abs_error(&response.values, &values)?,
        singular_values,
        stable: is_stable(&model.poles(model.form)?),
        ..Quality::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::jacobi::accurate_left_svd;
    use crate::numerics::linalg::svd::dominant_left_subspace;
    use crate::numerics::NoMonitor;

    /// A flexible 3 × 2 model with an input delay (paper 004 §2): irrational, so its Loewner
    /// singular values decay slowly, with no gap for a rank decision to hide in.
    fn delayed(n: usize) -> (Vec<f64>, Vec<Mat<c64>>) {
        let omegas: Vec<f64> = (0..n).map(|k| 0.01 + 40.0 * k as f64 / n as f64).collect();
        let values = omegas
            .iter()
            .map(|&w| {
                let s = c64::new(0.0, w);
                let delay = c64::new((0.2 * w).cos(), -(0.2 * w).sin());
                Mat::from_fn(3, 2, |i, j| {
                    let mut h = c64::new(0.0, 0.0);
                    for mode in 0..12 {
                        let wn = 1.0 + 3.0 * mode as f64;
                        let gain = ((i + 1) as f64 * (mode + j + 1) as f64).sin();
                        h += c64::new(gain, 0.0) / (s * s + s * (0.04 * wn) + wn * wn);
                    }
                    h * delay
                })
            })
            .collect();
        (omegas, values)
    }

    /// The order a tolerance selects on real Loewner pencils (one direction per point, large
    /// enough for the randomized path) equals the count of a dense, accurate SVD of the same
    /// pencil at every tolerance down to 1e-12, and every value down to the tolerance is listed.
    #[test]
    fn rank_equals_the_dense_rank_on_real_pencils() {
        for (n, tangential) in [(700, Tangential::Svd), (1000, Tangential::Random)] {
            let (omegas, values) = delayed(n);
            let scale = frequency_scale(&omegas);
            let scaled: Vec<f64> = omegas.iter().map(|w| w / scale).collect();
            let pencil = loewner_pencil(
                &values,
                &scaled,
                tangential,
                Partition::Alternate,
                &NoMonitor,
            )
            .expect("pencil");
            let horizontal = pencil.horizontal();
            let (_, dense) =
                accurate_left_svd(horizontal.as_ref(), 1e-13, &NoMonitor).expect("dense");
            for tolerance in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
                let expected = dense.iter().filter(|&&s| s > tolerance * dense[0]).count();
                let rule = RankRule {
                    order: None,
                    tolerance,
                };
                let found = dominant_left_subspace(horizontal.as_ref(), rule, SEED, &NoMonitor)
                    .expect("subspace");
                assert_eq!(
                    found.basis.ncols(),
                    expected,
                    "n = {n}, {tangential:?}, tolerance {tolerance:e}"
                );
                let listed = found
                    .sigmas
                    .iter()
                    .filter(|&&s| s > tolerance * found.sigmas[0])
                    .count();
                assert_eq!(listed, expected, "listed values, tolerance {tolerance:e}");
            }
        }
    }
}
