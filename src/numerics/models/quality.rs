//! How well a model reproduces the data it was built from: the normalized response error of
//! paper 001 eq. (53), the largest absolute error, the singular values an order is chosen
//! from, stability, and what the data needed fixing before it could be used.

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
}

/// How the held-out error was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// each interior frequency left out once
    LeaveOneOut,
    /// every `folds`-th interior frequency left out together, `folds` refits
    Interleaved { folds: usize },
}

impl Scheme {
    pub fn as_str(self) -> &'static str {
        match self {
            Scheme::LeaveOneOut => "leave_one_out",
            Scheme::Interleaved { .. } => "interleaved_folds",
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
