//! The options of a realization with their defaults and checks, the realized model, and the
//! plan (directions, pencil size) a request implies before anything is computed.

use faer::c64;

use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::loewner::order_too_large;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::quality::{Quality, Refinement};
use crate::numerics::models::stability::Stabilize;
use crate::numerics::models::state_space::{Form, StateSpace};
use crate::numerics::models::tangential::{pencil_size, resolve, split, Partition, Tangential};
use crate::numerics::realization::lags::Lags;
use crate::numerics::realization::subspace::{Complement, SubspaceMethod};
use crate::numerics::Error;

/// The default pole cut-off is this multiple of the largest sampled |s|: about ten keeps the
/// accuracy on the reference data, while paper 000's ρ∞ = 2 belongs to its own scaling.
pub const DEFAULT_CUTOFF_FACTOR: f64 = 10.0;
/// Directions and sketches are pseudo-random but fixed: the same request gives the same model.
pub const SEED: u64 = 0x0AE9_0F0A_11CE_5EED;

/// A model chosen for the user predicts between the samples within twice its error at them
/// (issue 8's requirement for the defaults): its fit error is then a fair account of it.
pub const DEFAULT_MAX_VALIDATION_RATIO: f64 = 2.0;

/// The `realize` options of API.md, defaults resolved.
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
