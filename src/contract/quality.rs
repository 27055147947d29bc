//! The `quality` block of API.md: one serialized type per shape, built from the engine's
//! `Quality`, and the same types describe it in the OpenAPI document (a non-finite number is
//! written as null, as serde_json writes it).

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::Value;
use utoipa::ToSchema;

use crate::contract::names::{DiscretizeMethod, ReduceMethod, Stabilize};
use crate::numerics::discretization::LoewnerSize;
use crate::numerics::models::quality::{self as engine, HeldOut as EngineHeldOut};

/// Singular values beyond this many carry no information for choosing an order.
const REPORTED_SINGULAR_VALUES: usize = 200;

const HELD_OUT_MEASURE: &str = "worst over the left-out frequencies of ‖Ĥ − H‖_F / ‖H‖_F, each \
                                refitted without it with the same options";
const MACH_HELD_OUT_MEASURE: &str = "worst over the interior training Mach numbers of the \
    normalized error (paper 001 eq. 53) at that Mach of the model refitted without it with the \
    same options, its instance interpolated from the other Mach numbers";
const DISCRETIZATION_MEASURE: &str = "paper 004 eq. (36): max over the grid of ‖K(iω) − \
    R(iω)·K_d(e^{iωh})‖₂ / max over the grid of ‖K(iω)‖₂, R(s) = (1 − e^{−sh})/(sh)";

#[derive(Serialize, ToSchema)]
pub struct PerMach {
    pub mach: f64,
    pub normalized_error: f64,
}

/// How good a model is. A model built from data (realize) has its fit (paper 001 eq. 53):
/// `normalized_error`, `max_abs_error`, `singular_values`, and from issue 8 on `states`,
/// `fit_error`, `validation_error`. A model made by a reduce job has `stable`, `states` and the
/// `reduction` block instead, one made by a discretize job `discretization`. Imported models
/// have no quality (null).
#[derive(Serialize, ToSchema)]
pub struct Quality {
    /// Models built from data: paper 001 eq. (53) over all frequencies (for a parametric
    /// model the largest over the training Mach values).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normalized_error: Option<f64>,
    /// Models built from data: the largest absolute error over the data.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_abs_error: Option<f64>,
    /// Models built from data: σᵢ/σ₁ of the Loewner pencil, decreasing (at most 200).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub singular_values: Option<Vec<f64>>,
    pub stable: bool,
    /// For a parametric model: the error at every training Mach.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub per_mach: Option<Vec<PerMach>>,
    /// What was changed in the data to make them usable (e.g. imaginary parts at s = 0 of
    /// rounding size set to zero), or what the model's figures do not show (an LPV model
    /// unstable between its training Mach numbers), in words; absent when nothing was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warnings: Option<Vec<String>>,
    /// States of the returned model (non-parametric models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub states: Option<usize>,
    /// The worst relative error ‖Ĥ − H‖_F/‖H‖_F over the data's frequencies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_error: Option<f64>,
    /// The held-out error of the same method and options; null when it could not be computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<ValidationError>)]
    pub validation_error: Option<Option<ValidationError>>,
    /// The numbers of states an automatic choice (`order: "auto"`, `max_states`) tried.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub candidates: Option<Vec<SelectionCandidate>>,
    /// The table asked for by the `compare` option.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comparison: Option<Vec<ComparisonRow>>,
    /// Models made by a reduce job: how the reduction went.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reduction: Option<ReductionQuality>,
    /// Models made by a discretize job: the discretization error (paper 004 eq. 36).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discretization: Option<DiscretizationQuality>,
}

/// Leave interior frequencies out, refit with the same options, measure at them.
#[derive(Serialize, ToSchema)]
pub struct ValidationError {
    /// The worst relative error ‖Ĥ − H‖_F/‖H‖_F at a left-out frequency.
    pub value: f64,
    /// The mean of the same ratio over the left-out frequencies.
    pub mean: f64,
    /// The standard error of that mean.
    pub standard_error: f64,
    /// `leave_one_out` (each interior frequency once, up to 40 of them),
    /// `interleaved_folds` (every tenth interior frequency together, 10 refits) or, for a
    /// common-pole or LPV parametric model, `leave_one_mach_out` (each interior training Mach
    /// once).
    pub method: String,
    pub refits: usize,
    /// Frequencies left out in all.
    pub points: usize,
    /// The definition, in words.
    pub measure: String,
    /// A model with a number of states: the stage of its fit that is returned, the one with
    /// the smallest `value` — `minimax` (least squares made minimax by Lawson's iteration),
    /// `least_squares` (the joint refinement alone), `minimum_state_start` or `roger_start`
    /// (Karpel's or Roger's fit, a start of the refinement, after `refinement_iterations`
    /// iterations of the refinement from it: early stopping).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refinement: Option<String>,
    /// With `minimum_state_start` and `roger_start`: iterations of the joint refinement from
    /// the incumbent's fit (0, 1, 2, 4, 8 or 16 are tried).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refinement_iterations: Option<usize>,
    /// Each stage's worst held-out error, from the same refits.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<RefinementError>,
}

/// One stage of a fit and its worst held-out error.
#[derive(Serialize, ToSchema)]
pub struct RefinementError {
    pub refinement: String,
    /// With `minimum_state_start` and `roger_start`: iterations of the refinement from it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    pub value: f64,
}

#[derive(Serialize, ToSchema)]
pub struct SelectionCandidate {
    pub states: usize,
    pub fit_error: f64,
    pub validation_error: Option<f64>,
}

/// One cell of a comparison: a method at a number of states.
#[derive(Serialize, ToSchema)]
pub struct ComparisonRow {
    /// `loewner`, `minimum_state`, `roger`, `subspace`, `stable_subspace`, `sidort` or `sidpev`.
    pub method: String,
    pub states: usize,
    /// Null when the method cannot make this many states from these data (see `note`).
    pub fit_error: Option<f64>,
    pub validation_error: Option<f64>,
    /// Wall time of the fit and its held-out refits.
    pub seconds: f64,
    pub note: Option<String>,
}

/// What a reduce job reports beside the model. The relative errors are those of the error
/// system G − G_r, measured, divided by the norm of the part of G that was reduced: its
/// stable strictly proper part G_s (the unstable and polynomial parts are kept exactly and
/// cancel in G − G_r). Every field is present; null where it does not apply.
#[derive(Serialize, ToSchema)]
pub struct ReductionQuality {
    pub method: ReduceMethod,
    /// States of the reduced model, kept unstable ones included.
    pub states: usize,
    /// States of the input model (of the instance at `mach` for a parametric one).
    pub input_states: usize,
    /// Hankel singular values of the stable part of the input model, decreasing, absolute
    /// (every method reports them).
    pub hankel_singular_values: Vec<f64>,
    /// Balanced truncation: 2·Σ of the discarded Hankel singular values, the a-priori bound on
    /// the absolute ‖G − G_r‖_H∞ (same units as H); null for the other methods.
    pub hinf_bound: Option<f64>,
    /// ‖G − G_r‖_H2 / ‖G_s‖_H2, from the Gramians of the error system.
    pub h2_error: f64,
    /// max σ_max(G − G_r)(iω) / max σ_max(G_s)(iω) over a frequency grid dense around every
    /// pole of G and G_r.
    pub hinf_error: f64,
    /// `frequency_limited`: the H2 error over the band, relative to G_s's H2 norm over the
    /// band; null for the other methods.
    pub band_h2_error: Option<f64>,
    /// Frequencies of the H∞ grid.
    pub hinf_grid_points: usize,
    /// States kept exactly: poles on or right of the imaginary axis.
    pub unstable_states_kept: usize,
    /// `irka`, `frequency_limited`: iterations run; null for balanced truncation.
    pub iterations: Option<usize>,
    /// `irka`, `frequency_limited`: whether the interpolation points moved less than
    /// `convergence_tolerance` before `max_iterations`; null for balanced truncation.
    pub converged: Option<bool>,
    /// Wall time of each stage in seconds, by stage name: Schur, Lyapunov, SVD, projection,
    /// errors; for a large stable dense model (the sign-function path) eigenvalues in place of
    /// Schur.
    pub stage_seconds: BTreeMap<String, f64>,
}

/// The uniform grid of (0, ω_N) eq. (36) is taken on: midpoints (k − ½)·spacing, k = 1 …
/// points, plus `refinement_points` around the largest error and the largest gain (spacing /
/// 32 apart, one grid spacing either side). The count resolves the narrowest resonance below
/// ω_N (8 points per half-power half-width |Re p|), between 4 096 and 65 536.
#[derive(Serialize, ToSchema)]
pub struct DiscretizationGrid {
    pub points: usize,
    /// rad/s
    pub spacing: f64,
    /// rad/s
    pub first: f64,
    /// rad/s
    pub last: f64,
    pub refinement_points: usize,
}

/// `loewner`: what the fit used.
#[derive(Serialize, ToSchema)]
pub struct LoewnerDiscretization {
    /// Frequencies sampled on (0, ω_N): midpoints (k − ½)·ω_N/points.
    pub points: usize,
    /// ω_N/points, rad/s.
    pub sample_spacing: f64,
    /// The Loewner order, when `order` was asked for.
    pub order: Option<usize>,
    /// The states of the fit, when `states` was asked for or by default.
    pub states: Option<usize>,
    pub stabilize: Stabilize,
}

#[derive(Serialize, ToSchema)]
pub struct DiscretizationStageSeconds {
    /// The discretization itself.
    pub method: f64,
    /// Measuring eq. (36).
    pub error: f64,
}

/// What a discretize job reports beside the discrete model. Every field is present; null
/// where it does not apply.
#[derive(Serialize, ToSchema)]
pub struct DiscretizationQuality {
    pub method: DiscretizeMethod,
    /// h, seconds.
    pub sampling_time: f64,
    /// ω_N = π/h, rad/s.
    pub nyquist_frequency: f64,
    /// Paper 004 eq. (36), relative: max over the grid of ‖K(iω) − R(iω)·K_d(e^{iωh})‖₂ /
    /// max over the grid of ‖K(iω)‖₂, R(s) = (1 − e^{−sh})/(sh) the zero-order hold, K the
    /// continuous model (in physical time), K_d the result.
    pub error: f64,
    /// The definition of `error`, in words.
    pub measure: String,
    /// The numerator of `error`.
    pub absolute_error: f64,
    /// Where the numerator peaks, rad/s.
    pub error_frequency: f64,
    /// The denominator of `error`: max ‖K(iω)‖₂ over the grid.
    pub peak_gain: f64,
    pub grid: DiscretizationGrid,
    /// States of the discrete model.
    pub states: usize,
    /// States of the continuous model (of the instance at `mach` for a parametric one).
    pub input_states: usize,
    /// max |z| over the discrete model's poles (stable: below 1).
    pub largest_pole_modulus: f64,
    /// Whether the continuous model's poles are all in the open left half plane.
    pub input_stable: bool,
    /// max |p| over the continuous model's poles, rad/s; beyond ω_N the quality warns.
    pub input_fastest_pole: f64,
    /// `tustin`: the prewarp frequency, rad/s.
    pub prewarp: Option<f64>,
    /// `loewner`: the resolved size and samples.
    pub loewner: Option<LoewnerDiscretization>,
    pub stage_seconds: DiscretizationStageSeconds,
}

/// Absent when empty, as the document says of every list of the block.
fn listed<T>(items: Vec<T>) -> Option<Vec<T>> {
    (!items.is_empty()).then_some(items)
}

impl From<&engine::Quality> for Quality {
    fn from(q: &engine::Quality) -> Quality {
        let warnings = listed(q.warnings.clone());
        let derived = Quality {
            normalized_error: None,
            max_abs_error: None,
            singular_values: None,
            stable: q.stable,
            per_mach: None,
            warnings,
            states: Some(q.states),
            fit_error: None,
            validation_error: None,
            candidates: None,
            comparison: None,
            reduction: q.reduction.as_ref().map(ReductionQuality::from),
            discretization: q.discretization.as_ref().map(DiscretizationQuality::from),
        };
        // a model made from another model: not fitted to data, so no data errors
        if derived.reduction.is_some() || derived.discretization.is_some() {
            return derived;
        }
        let fitted = q.states > 0;
        Quality {
            normalized_error: Some(q.normalized_error),
            max_abs_error: Some(q.max_abs_error),
            singular_values: Some(
                q.singular_values
                    .iter()
                    .take(REPORTED_SINGULAR_VALUES)
                    .copied()
                    .collect(),
            ),
            per_mach: listed(
                q.per_mach
                    .iter()
                    .map(|t| PerMach {
                        mach: t.mach,
                        normalized_error: t.normalized_error,
                    })
                    .collect(),
            ),
            states: fitted.then_some(q.states),
            fit_error: fitted.then_some(q.fit_error),
            validation_error: fitted.then(|| q.validation.as_ref().map(ValidationError::from)),
            candidates: listed(
                q.candidates
                    .iter()
                    .map(|c| SelectionCandidate {
                        states: c.states,
                        fit_error: c.fit_error,
                        validation_error: c.validation_error,
                    })
                    .collect(),
            ),
            comparison: listed(q.comparison.iter().map(ComparisonRow::from).collect()),
            ..derived
        }
    }
}

impl From<&EngineHeldOut> for ValidationError {
    fn from(h: &EngineHeldOut) -> ValidationError {
        ValidationError {
            value: h.error,
            mean: h.mean,
            standard_error: h.standard_error,
            method: h.scheme.as_str().to_string(),
            refits: h.refits,
            points: h.points,
            measure: match h.scheme {
                engine::Scheme::LeaveOneMachOut => MACH_HELD_OUT_MEASURE,
                _ => HELD_OUT_MEASURE,
            }
            .to_string(),
            refinement: h.refinement.map(|r| r.as_str().to_string()),
            refinement_iterations: h.refinement.and_then(|r| r.iterations()),
            alternatives: h
                .alternatives
                .iter()
                .map(|(r, e)| RefinementError {
                    refinement: r.as_str().to_string(),
                    iterations: r.iterations(),
                    value: *e,
                })
                .collect(),
        }
    }
}

impl From<&engine::ComparisonRow> for ComparisonRow {
    fn from(r: &engine::ComparisonRow) -> ComparisonRow {
        ComparisonRow {
            method: r.method.to_string(),
            states: r.states,
            fit_error: r.fit_error,
            validation_error: r.validation_error,
            seconds: r.seconds,
            note: r.note.clone(),
        }
    }
}

impl From<&engine::ReductionQuality> for ReductionQuality {
    fn from(r: &engine::ReductionQuality) -> ReductionQuality {
        let mut stage_seconds = BTreeMap::new();
        for (name, seconds) in &r.stage_seconds {
            *stage_seconds.entry(name.to_string()).or_insert(0.0) += seconds;
        }
        ReductionQuality {
            method: ReduceMethod::named(r.method),
            states: r.states,
            input_states: r.input_states,
            hankel_singular_values: r.hankel_singular_values.clone(),
            hinf_bound: r.hinf_bound,
            h2_error: r.h2_error,
            hinf_error: r.hinf_error,
            band_h2_error: r.band_h2_error,
            hinf_grid_points: r.hinf_grid_points,
            unstable_states_kept: r.unstable_states_kept,
            iterations: r.iterations,
            converged: r.converged,
            stage_seconds,
        }
    }
}

impl From<&engine::DiscretizationQuality> for DiscretizationQuality {
    fn from(d: &engine::DiscretizationQuality) -> DiscretizationQuality {
        let loewner = d.loewner.map(|l| {
            let (order, states) = match l.size {
                Some(LoewnerSize::Order(r)) => (Some(r), None),
                Some(LoewnerSize::States(n)) => (None, Some(n)),
                None => (None, None),
            };
            LoewnerDiscretization {
                points: l.points,
                sample_spacing: d.nyquist_frequency / l.points as f64,
                order,
                states,
                stabilize: Stabilize::from(l.stabilize),
            }
        });
        DiscretizationQuality {
            method: DiscretizeMethod::named(d.method),
            sampling_time: d.sampling_time,
            nyquist_frequency: d.nyquist_frequency,
            error: d.error,
            measure: DISCRETIZATION_MEASURE.to_string(),
            absolute_error: d.absolute_error,
            error_frequency: d.error_frequency,
            peak_gain: d.peak_gain,
            grid: DiscretizationGrid {
                points: d.grid_points,
                spacing: d.grid_spacing,
                first: d.grid_first,
                last: d.grid_last,
                refinement_points: d.refinement_points,
            },
            states: d.states,
            input_states: d.input_states,
            largest_pole_modulus: d.largest_pole_modulus,
            input_stable: d.input_stable,
            input_fastest_pole: d.input_fastest_pole,
            prewarp: d.prewarp,
            loewner,
            stage_seconds: DiscretizationStageSeconds {
                method: d.method_seconds,
                error: d.error_seconds,
            },
        }
    }
}

/// The block as JSON (stored with the model and served as it is).
pub fn quality_json(q: &engine::Quality) -> Value {
    serde_json::to_value(Quality::from(q)).unwrap_or(Value::Null)
}

pub fn comparison_json(r: &engine::ComparisonRow) -> Value {
    serde_json::to_value(ComparisonRow::from(r)).unwrap_or(Value::Null)
}
