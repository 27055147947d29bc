//! How well a model reproduces the data it was built from: the normalized response error of
//! paper 001 eq. (53), the largest absolute error, the singular values an order is chosen
//! from, stability, and what the data needed fixing before it could be used.

use crate::numerics::models::stability::Stabilize;

/// The error at one training Mach of a parametric model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachError {
    pub mach: f64,
    pub normalized_error: f64,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Quality {
    pub normalized_error: f64,
    pub max_abs_error: f64,
    /// σᵢ/σ₁ of the Loewner pencil, decreasing
    pub singular_values: Vec<f64>,
    pub stable: bool,
    /// parametric models: the error at every training Mach
    pub per_mach: Vec<MachError>,
    /// what was changed in the data or the options to build the model, in words
    pub warnings: Vec<String>,
    /// states of the returned model (its ODE form, or the descriptor's order)
    pub states: usize,
    /// the worst relative error ‖Ĥ − H‖_F/‖H‖_F over the data's frequencies
    pub fit_error: f64,
    /// the held-out error of the same method and options (None: not computed, see warnings)
    pub validation: Option<HeldOut>,
    /// the numbers of states a selection tried, with their errors
    pub candidates: Vec<Candidate>,
    /// other methods on the same data, as `compare` asked
    pub comparison: Vec<ComparisonRow>,
    /// models made by a reduce job: how the reduction went
    pub reduction: Option<ReductionQuality>,
    /// models made by a discretize job: the sampled model's error (paper 004 eq. 36)
    pub discretization: Option<DiscretizationQuality>,
}

/// What a discretize job reports beside the model: the discretization error of paper 004
/// eq. (36) on a grid of (0, ω_N), the grid, and the poles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiscretizationQuality {
    /// `zoh`, `foh`, `tustin` or `loewner`
    pub method: &'static str,
    /// h in seconds
    pub sampling_time: f64,
    /// ω_N = π/h in rad/s
    pub nyquist_frequency: f64,
    /// eq. (36): max ‖K(iω) − R(iω)K_d(e^{iωh})‖₂ / max ‖K(iω)‖₂ over the grid
    pub error: f64,
    /// the numerator of `error`
    pub absolute_error: f64,
    /// where it peaks, rad/s
    pub error_frequency: f64,
    /// max ‖K(iω)‖₂ over the grid, the denominator
    pub peak_gain: f64,
    /// uniform midpoints (k − ½)·spacing of (0, ω_N)…
    pub grid_points: usize,
    pub grid_spacing: f64,
    pub grid_first: f64,
    pub grid_last: f64,
    /// …and the local refinement around the largest error and the largest gain
    pub refinement_points: usize,
    pub states: usize,
    pub input_states: usize,
    /// max |z| over the discrete model's poles
    pub largest_pole_modulus: f64,
    /// whether the continuous model's poles are all in the open left half plane
    pub input_stable: bool,
    /// max |p| over the continuous model's poles, rad/s
    pub input_fastest_pole: f64,
    /// `loewner`: the resolved points, size and stabilization
    pub loewner: Option<LoewnerDriven>,
    /// `tustin`: the prewarp frequency, rad/s
    pub prewarp: Option<f64>,
    pub method_seconds: f64,
    pub error_seconds: f64,
}

/// How large the discrete model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoewnerSize {
    /// exactly this many states: the minimal-state fit (stable by construction)
    States(usize),
    /// the Loewner step's order, then the ODE form with the stabilization rule (Algorithm 1
    /// steps 3–6 as written)
    Order(usize),
}

/// The Loewner-driven discretization's settings (paper 004 Algorithm 1), defined here because
/// its quality records them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoewnerDriven {
    /// frequencies sampled on (0, ω_N)
    pub points: usize,
    /// None: as many states as the continuous model has finite poles
    pub size: Option<LoewnerSize>,
    pub stabilize: Stabilize,
}

/// What a reduce job reports beside the model. The relative errors are those of the error
/// system G − G_r, measured, divided by the norm of the part of G that was reduced (the
/// stable strictly proper part; the rest is kept exactly and cancels in G − G_r).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReductionQuality {
    /// `balanced_truncation`, `irka` or `frequency_limited`
    pub method: &'static str,
    /// states of the reduced model, kept ones included
    pub states: usize,
    /// states of the input model
    pub input_states: usize,
    /// of the stable part, decreasing (every method reports them: they are cheap beside the
    /// reduction and tell what an order costs)
    pub hankel_singular_values: Vec<f64>,
    /// balanced truncation: 2·Σ of the discarded Hankel singular values (absolute H∞ bound)
    pub hinf_bound: Option<f64>,
    /// ‖G − G_r‖_H2 / ‖G_s‖_H2 from the Gramians of the error system
    pub h2_error: f64,
    /// max over the grid of σ_max(G − G_r) / max over the grid of σ_max(G_s)
    pub hinf_error: f64,
    /// frequency_limited: the H2 error over the band, relative to G_s's over the band
    pub band_h2_error: Option<f64>,
    /// frequency points of the H∞ grid (dense around every pole of G and G_r)
    pub hinf_grid_points: usize,
    /// states kept exactly: poles on or right of the imaginary axis
    pub unstable_states_kept: usize,
    /// iterative methods: iterations run, and whether the points converged
    pub iterations: Option<usize>,
    pub converged: Option<bool>,
    /// seconds spent in each stage (Schur, Lyapunov, SVD, projection, errors; balanced truncation
    /// of a large dense model has "eigenvalues" in place of "Schur")
    pub stage_seconds: Vec<(&'static str, f64)>,
}

/// How the held-out error was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// each interior frequency left out once
    LeaveOneOut,
    /// every `folds`-th interior frequency left out together, `folds` refits
    Interleaved { folds: usize },
    /// parametric models: each interior training Mach left out once, its normalized error
    LeaveOneMachOut,
}

impl Scheme {
    pub fn as_str(self) -> &'static str {
        match self {
            Scheme::LeaveOneOut => "leave_one_out",
            Scheme::Interleaved { .. } => "interleaved_folds",
            Scheme::LeaveOneMachOut => "leave_one_mach_out",
        }
    }
}

/// The stage of a minimal-state fit a model is taken from. Each is a procedure of its own, so
/// the held-out error can choose between them: on sparse data a later stage fits the samples
/// more closely without always predicting the frequencies between them better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refinement {
    /// the least-squares fit made minimax by Lawson's iteration (the default)
    Minimax,
    /// the joint least-squares refinement of the best start
    LeastSquares,
    /// Karpel's minimum-state fit the refinement can start from, after this many iterations
    /// of the joint refinement from it (0: as Karpel's method leaves it)
    MinimumStateStart { iterations: usize },
    /// Roger's fit the refinement can start from, the same way
    RogerStart { iterations: usize },
}

impl Refinement {
    pub fn as_str(self) -> &'static str {
        match self {
            Refinement::Minimax => "minimax",
            Refinement::LeastSquares => "least_squares",
            Refinement::MinimumStateStart { .. } => "minimum_state_start",
            Refinement::RogerStart { .. } => "roger_start",
        }
    }

    /// Iterations of the joint refinement from an incumbent's start; None for the other stages.
    pub fn iterations(self) -> Option<usize> {
        match self {
            Refinement::MinimumStateStart { iterations }
            | Refinement::RogerStart { iterations } => Some(iterations),
            _ => None,
        }
    }
}

/// Leave frequencies out, refit with the same options, measure at them.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOut {
    /// the worst relative error at a left-out frequency
    pub error: f64,
    /// the same ratio's mean over the left-out frequencies
    pub mean: f64,
    /// the standard error of that mean (sample deviation / √points)
    pub standard_error: f64,
    pub scheme: Scheme,
    /// number of refits
    pub refits: usize,
    /// number of frequencies left out in all
    pub points: usize,
    /// the stage of the fit these figures are for, when the held-out error chose it
    pub refinement: Option<Refinement>,
    /// every stage's worst held-out error, when there was a choice
    pub alternatives: Vec<(Refinement, f64)>,
}

impl HeldOut {
    /// The leave-one-Mach-out figures of a parametric model: `errors` the normalized error at
    /// each left-out training Mach, each over `frequencies` points.
    pub fn over_mach(errors: &[f64], frequencies: usize) -> HeldOut {
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let spread = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        HeldOut {
            error: errors.iter().copied().fold(0.0, f64::max),
            mean,
            standard_error: (spread / n).sqrt(),
            scheme: Scheme::LeaveOneMachOut,
            refits: errors.len(),
            points: errors.len() * frequencies,
            refinement: None,
            alternatives: Vec::new(),
        }
    }
}

/// One number of states a selection tried.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub states: usize,
    pub fit_error: f64,
    pub validation_error: Option<f64>,
}

/// One line of a comparison table.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonRow {
    pub method: &'static str,
    pub states: usize,
    /// None when the method cannot make this many states from these data (see `note`)
    pub fit_error: Option<f64>,
    pub validation_error: Option<f64>,
    pub seconds: f64,
    pub note: Option<String>,
}
