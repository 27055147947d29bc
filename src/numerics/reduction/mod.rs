//! Model reduction: from a state-space model to a smaller one. Balanced truncation by the
//! square-root method (paper 003 §2), IRKA / ISTIA (paper 003 Box 1) and frequency-limited H2
//! reduction (paper 004 §3.3–3.4). The unstable part and the polynomial part are kept exactly.

pub mod balanced_truncation;
pub mod decomposition;
pub mod error_norms;
pub mod frequency_limited;
pub mod irka;

use std::time::Instant;

use crate::numerics::linalg::schur::RealSchur;
use crate::numerics::models::quality::ReductionQuality;
use crate::numerics::monitor::{begin_stage, checkpoint};
use crate::numerics::{Error, Monitor, StateSpace};

use balanced_truncation::{balanced_truncation, balanced_truncation_dense, Truncated};
use decomposition::{decompose, decompose_dense, Decomposition, DenseStable, StrictlyProper};
use error_norms::{relative_errors, relative_errors_dense, ErrorNorms};
use frequency_limited::frequency_limited;
use irka::{irka, Iterated};

/// Balanced truncation of a model with at least this many states skips the Schur form when
/// every pole is safely stable (decomposition::decompose_dense): eigenvalues by faer's QR
/// iteration, Gramian factors by the sign function. The speed crossover measured with
/// `bench_reduce --crossover` (2 cores, load 6–7) is 120–140 states; from 150 on the sign path
/// is at least twice as fast (0.18 s vs 0.90 s at 300, 0.32 s vs 5.0 s at 500). The threshold
/// is higher on purpose: up to a few hundred states (the reference model flexible300 has 300)
/// the Schur path costs at most about 2 s, and there balanced truncation, IRKA and
/// frequency-limited reduction — which need the Schur form anyway — report bit-identical
/// Hankel values for the same model.
pub const DENSE_MIN_ORDER: usize = 400;

/// Which reduction to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReduceMethod {
    BalancedTruncation,
    /// H2-optimal tangential interpolation (IRKA; ISTIA for the one-sided variant)
    Irka,
    /// H2 over the band [lo, hi] (rad per unit of the model's frequency), FL-ISTIA
    FrequencyLimited {
        band: (f64, f64),
    },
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

/// Reduces a continuous-time model (ODE or descriptor form, with or without polynomial part):
/// decompose (polynomial part and poles on or right of the imaginary axis kept exactly),
/// reduce the stable strictly proper part with the method, reassemble, measure.
pub fn reduce(
    model: &StateSpace,
    options: &ReduceOptions,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    reduce_with_dense_threshold(model, options, DENSE_MIN_ORDER, monitor)
}

/// `reduce` with balanced truncation's Schur-free path from `dense_min_order` states on
/// instead of DENSE_MIN_ORDER: 0 forces it whenever the poles allow, usize::MAX never takes
/// it (benchmarks and tests compare the two).
pub fn reduce_with_dense_threshold(
    model: &StateSpace,
    options: &ReduceOptions,
    dense_min_order: usize,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    check_target(options.target)?;
    check_method(options)?;
    let clock = Instant::now();
    if options.method == ReduceMethod::BalancedTruncation && model.order() >= dense_min_order {
        begin_stage(monitor, "eigenvalues", 0.0)?;
        if let Some(dense) = decompose_dense(model)? {
            match reduce_dense(model, &dense, options.target, clock, monitor) {
                // the sign function met rounding it cannot resolve (an eigenvalue close to the
                // axis for its conditioning): Hammarling's method on the Schur form can
                Err(Error::NoConvergence(_) | Error::NonFinite(_)) => {}
                done => return done,
            }
        }
        // a pole near or right of the axis: the Schur path decides and keeps it (the time
        // spent so far counts towards its Schur stage)
    }
    begin_stage(monitor, "Schur", 0.0)?;
    let parts = decompose(model)?;
    let schur_seconds = clock.elapsed().as_secs_f64();
    check_order(options.target, parts.stable.a.nrows(), parts.kept.a.nrows())?;
    let schur = parts.stable_schur();
    let truncated = balanced_truncation(&parts.stable, &schur, options.target, monitor)?;
    let mut stage_seconds = vec![("Schur", schur_seconds)];
    stage_seconds.extend(truncated.stage_seconds.iter().copied());
    let gain = parts.scaling.gain();
    let quality = ReductionQuality {
        method: options.method.as_str(),
        hankel_singular_values: truncated.hankel.iter().map(|s| s * gain).collect(),
        stage_seconds,
        ..ReductionQuality::default()
    };
    match options.method {
        ReduceMethod::BalancedTruncation => {
            let reduced = Reduced {
                stable: &truncated.reduced,
                controllability: Some(&truncated.controllability),
                quality: ReductionQuality {
                    hinf_bound: Some(truncated.hinf_bound * gain),
                    ..quality
                },
            };
            finish(model, &parts, &schur, reduced, monitor)
        }
        ReduceMethod::Irka => {
            let clock = Instant::now();
            let iterated = irka(
                &parts.stable,
                &schur,
                &truncated,
                parts.margin,
                options.max_iterations,
                options.convergence_tolerance,
                monitor,
            )?;
            let quality = iterative_quality(quality, &iterated, clock);
            finish_iterated(
                model, &parts, &schur, &truncated, &iterated, quality, monitor,
            )
        }
        ReduceMethod::FrequencyLimited { band } => {
            let clock = Instant::now();
            // the decomposition works in s/τ: ω in the model's variable is ω/τ there
            let time = parts.scaling.time;
            let scaled = (band.0 / time, band.1 / time);
            let found = frequency_limited(
                &parts.stable,
                &schur,
                &truncated,
                scaled,
                parts.margin,
                options.max_iterations,
                options.convergence_tolerance,
                monitor,
            )?;
            let quality = ReductionQuality {
                band_h2_error: Some(found.band_h2_error),
                ..iterative_quality(quality, &found.iterated, clock)
            };
            finish_iterated(
                model,
                &parts,
                &schur,
                &truncated,
                &found.iterated,
                quality,
                monitor,
            )
        }
    }
}

/// Balanced truncation of a model whose poles are all safely stable, without a Schur form:
/// the stages are "eigenvalues", "Lyapunov", "SVD", "projection", "errors".
fn reduce_dense(
    model: &StateSpace,
    dense: &DenseStable,
    target: TargetOrder,
    clock: Instant,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    let eigenvalue_seconds = clock.elapsed().as_secs_f64();
    check_order(target, dense.stable.a.nrows(), 0)?;
    let truncated = balanced_truncation_dense(&dense.stable, target, monitor)?;
    let mut stage_seconds = vec![("eigenvalues", eigenvalue_seconds)];
    stage_seconds.extend(truncated.stage_seconds.iter().copied());
    let gain = dense.scaling().gain();
    let quality = ReductionQuality {
        method: ReduceMethod::BalancedTruncation.as_str(),
        hankel_singular_values: truncated.hankel.iter().map(|s| s * gain).collect(),
        hinf_bound: Some(truncated.hinf_bound * gain),
        stage_seconds,
        ..ReductionQuality::default()
    };
    begin_stage(monitor, "errors", 0.8)?;
    let clock = Instant::now();
    let errors = relative_errors_dense(
        &dense.stable,
        &dense.poles,
        &truncated.reduced,
        &truncated.controllability,
        monitor,
    )?;
    let assembled = dense.reassemble(&truncated.reduced);
    complete(model, assembled, &errors, quality, 0, clock, monitor)
}

fn iterative_quality(
    quality: ReductionQuality,
    iterated: &Iterated,
    clock: Instant,
) -> ReductionQuality {
    let mut stage_seconds = quality.stage_seconds.clone();
    stage_seconds.push(("iterations", clock.elapsed().as_secs_f64()));
    ReductionQuality {
        iterations: Some(iterated.iterations),
        converged: Some(iterated.converged),
        stage_seconds,
        ..quality
    }
}

fn finish_iterated(
    model: &StateSpace,
    parts: &Decomposition,
    schur: &RealSchur,
    truncated: &Truncated,
    iterated: &Iterated,
    quality: ReductionQuality,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    let reduced = Reduced {
        stable: &iterated.reduced,
        controllability: Some(&truncated.controllability),
        quality,
    };
    finish(model, parts, schur, reduced, monitor)
}

/// A reduced stable part (in the decomposition's scaled variables) and what the method
/// reports; `finish` adds the sizes and the measured errors.
pub struct Reduced<'a> {
    pub stable: &'a StrictlyProper,
    /// the controllability factor of the full stable part, if the method computed it
    pub controllability: Option<&'a faer::Mat<f64>>,
    pub quality: ReductionQuality,
}

/// Reassembles the reduced model and measures it: shared by every method.
pub fn finish(
    model: &StateSpace,
    parts: &Decomposition,
    stable_schur: &RealSchur,
    reduced: Reduced<'_>,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    begin_stage(monitor, "errors", 0.8)?;
    let clock = Instant::now();
    let errors = relative_errors(
        &parts.stable,
        stable_schur,
        reduced.stable,
        reduced.controllability,
    )?;
    let assembled = parts.reassemble(reduced.stable);
    let kept = parts.kept.a.nrows();
    complete(
        model,
        assembled,
        &errors,
        reduced.quality,
        kept,
        clock,
        monitor,
    )
}

/// The reduction with its sizes and measured errors; `clock` started with the errors stage.
fn complete(
    model: &StateSpace,
    assembled: StateSpace,
    errors: &ErrorNorms,
    mut quality: ReductionQuality,
    unstable_states_kept: usize,
    clock: Instant,
    monitor: &dyn Monitor,
) -> Result<Reduction, Error> {
    quality
        .stage_seconds
        .push(("errors", clock.elapsed().as_secs_f64()));
    quality.states = assembled.order();
    quality.input_states = model.order();
    quality.h2_error = errors.h2_error;
    quality.hinf_error = errors.hinf_error;
    quality.hinf_grid_points = errors.grid_points;
    quality.unstable_states_kept = unstable_states_kept;
    checkpoint(monitor, 1.0)?;
    Ok(Reduction {
        model: assembled,
        quality,
    })
}

fn check_target(target: TargetOrder) -> Result<(), Error> {
    match target {
        TargetOrder::Order(0) => Err(Error::option(
            "order",
            "must be at least 1: a reduced model keeps at least one state of the stable part",
        )),
        TargetOrder::Tolerance(t) if !(t.is_finite() && t > 0.0 && t < 1.0) => Err(Error::option(
            "tolerance",
            format!("must lie in (0, 1), got {t}"),
        )),
        _ => Ok(()),
    }
}

/// Options only some methods take: a tolerance selects balanced truncation's Hankel values;
/// the band must be an interval 0 ≤ ω_lo < ω_hi; the iterative methods need an iteration.
fn check_method(options: &ReduceOptions) -> Result<(), Error> {
    let iterative = options.method != ReduceMethod::BalancedTruncation;
    if iterative {
        if let TargetOrder::Tolerance(_) = options.target {
            return Err(Error::option(
                "tolerance",
                format!(
                    "`{}` needs an order: a tolerance on the Hankel singular values selects \
                     balanced truncation's states only",
                    options.method.as_str()
                ),
            ));
        }
        if options.max_iterations == 0 {
            return Err(Error::option("max_iterations", "must be at least 1"));
        }
        let t = options.convergence_tolerance;
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::option(
                "convergence_tolerance",
                format!("must be positive and finite, got {t}"),
            ));
        }
    }
    if let ReduceMethod::FrequencyLimited { band: (lo, hi) } = options.method {
        if !(lo.is_finite() && lo >= 0.0 && hi > lo) {
            return Err(Error::option(
                "band",
                format!("must be [ω_lo, ω_hi] with 0 ≤ ω_lo < ω_hi, got [{lo}, {hi}]"),
            ));
        }
    }
    Ok(())
}

fn check_order(target: TargetOrder, stable: usize, kept: usize) -> Result<(), Error> {
    match target {
        TargetOrder::Order(k) if stable == 0 => Err(Error::option(
            "order",
            format!(
                "{k} states asked, but the model has no stable part to reduce (all {kept} \
                 states have poles on or right of the imaginary axis and are kept exactly)"
            ),
        )),
        TargetOrder::Order(k) if k > stable => Err(Error::option(
            "order",
            format!(
                "{k} is more than the stable part's {stable} states: the largest allowed is \
                 {stable} ({kept} states on or right of the imaginary axis are kept exactly \
                 beside them)"
            ),
        )),
        _ => Ok(()),
    }
}
