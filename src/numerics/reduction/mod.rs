//! Model reduction: from a state-space model to a smaller one. Balanced truncation by the
//! square-root method (paper 003 §2), IRKA / ISTIA (paper 003 Box 1) and frequency-limited H2
//! reduction (paper 004 §3.3–3.4). The unstable part and the polynomial part are kept exactly.

use crate::numerics::models::quality::ReductionQuality;
use crate::numerics::{Error, Monitor, StateSpace};

/// Which reduction to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReduceMethod {
    BalancedTruncation,
    /// H2-optimal tangential interpolation (IRKA; ISTIA for the one-sided variant)
    Irka,
    /// H2 over the band [lo, hi] (rad per unit of the model's frequency), FL-ISTIA
    FrequencyLimited { band: (f64, f64) },
}

impl ReduceMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            ReduceMethod::BalancedTruncation => "balanced_truncation",
            ReduceMethod::Irka => "irka",
            ReduceMethod::FrequencyLimited { .. } => "frequency_limited",
        }
    }
}

/// The size of the reduced stable part: a number of states, or (balanced truncation) the
/// Hankel singular values kept above tolerance · σ₁.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetOrder {
    Order(usize),
    Tolerance(f64),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReduceOptions {
    pub method: ReduceMethod,
    pub target: TargetOrder,
    /// iterative methods: at most this many iterations
    pub max_iterations: usize,
    /// iterative methods: stop when the interpolation points move less than this, relatively
    pub convergence_tolerance: f64,
}

impl ReduceOptions {
    pub const DEFAULT_MAX_ITERATIONS: usize = 100;
    pub const DEFAULT_CONVERGENCE_TOLERANCE: f64 = 1e-6;

    pub fn new(method: ReduceMethod, target: TargetOrder) -> Self {
        ReduceOptions {
            method,
            target,
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            convergence_tolerance: Self::DEFAULT_CONVERGENCE_TOLERANCE,
        }
    }
}

/// The reduced model and how it was obtained.
#[derive(Debug, Clone)]
pub struct Reduction {
    pub model: StateSpace,
    pub quality: ReductionQuality,
}

/// Reduces a continuous-time model (ODE or descriptor form, with or without polynomial part).
pub fn reduce(
    model: &StateSpace,
    options: &ReduceOptions,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    let _ = (model, options, monitor);
    Err(Error::option("method", "reduction is being built (issue 9)"))
}
