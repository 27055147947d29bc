//! The `realize` options of API.md: one type for the JSON shape (strict: an unknown name is an
//! error, so a typo never falls back to a default), the rules between options checked on the
//! typed value, and the resolved form recorded on jobs — the same type, every default filled.

use std::fmt;

use faer::c64;

use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::contract::names::{Form, Stabilize};
use crate::contract::problem::Errors;
use crate::contract::typed::{checked, count, nullable, parse_object};
use crate::contract::Problem;
use crate::numerics::jobs::{Comparison, RealizeJob};
use crate::numerics::models::quality::Refinement;
use crate::numerics::parametric::Method;
use crate::numerics::realization::Lags;
use crate::numerics::realization::START_ITERATIONS;
use crate::numerics::realization::{self as engine_realize, FitMethod, Selection};
use crate::numerics::realization::{real_states, unpaired, upper_half, Complement, SubspaceMethod};
use crate::numerics::{self, Partition as EnginePartition, Tangential as EngineTangential};

/// Resolved `realize` options: the engine's, plus the parametric choice.
pub type RealizeOptions = RealizeJob;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RealizeMethod {
    Loewner,
    MinimumState,
    Roger,
    Subspace,
    StableSubspace,
    Sidort,
    Sidpev,
}

/// How `sidort` completes the imposed eigenvectors to a basis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SidortComplement {
    /// The free eigenvectors orthogonal to the imposed poles' left eigenvectors (exact when
    /// the data contain the imposed poles).
    LeftEigenvectors,
    /// Paper 001 eqs. (42)–(43): the free eigenvectors orthogonal to the imposed ones.
    Orthogonal,
}

/// `imposed_poles`: the poles themselves (`re`, `im`), or a finished flutter job's structural
/// roots at one velocity (`flutter_job_id`, `velocity`, optionally `modes`), which the service
/// resolves at `POST /v1/jobs` into `re`/`im` — the job records the list, so that it does not
/// depend on the flutter job afterwards (docs/methods/subspace.md).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ImposedPolesInput {
    /// Real parts, continuous time, in the data's frequency variable (rad/s for `hz` and
    /// `rad/s` data, reduced for `reduced`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub re: Option<Vec<f64>>,
    /// Imaginary parts, as many as `re`; a complex pole stands for its pair when no pole has
    /// Im < 0, else every pair is given both ways.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub im: Option<Vec<f64>>,
    /// Instead of `re`/`im`: the id of a succeeded flutter job of the caller's tenant, whose
    /// structural roots at `velocity` in one of its (Mach, density) cases are imposed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flutter_job_id: Option<String>,
    /// With `flutter_job_id`: the velocity, within the analysed ones (linear interpolation of
    /// each root between the two neighbouring velocities), in the flutter job's unit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
    /// With `flutter_job_id`: the indices of the result's `modes` to impose (e.g. the flutter
    /// crossing's `mode` for the flutter pair alone); default every structural mode, as paper
    /// 001 imposes the aeroelastic roots.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modes: Option<Vec<u64>>,
    /// With `flutter_job_id`: the Mach number of the case whose roots are imposed (equal to
    /// the result's to 1e-9 relative); required when the flutter job analysed several Mach
    /// numbers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mach: Option<f64>,
    /// With `flutter_job_id`: the density of the case whose roots are imposed (equal to the
    /// result's to 1e-9 relative); required when the flutter job analysed several densities
    /// (at the selected Mach number).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// Written by the service, never sent: on a job (and its model's `source.options`) whose
    /// `re`/`im` were resolved from a flutter job, where they come from. The engine reads the
    /// `re`/`im` only; a request that carries this field is refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from_flutter: Option<ImposedFlutterRoots>,
}

/// Where resolved `imposed_poles` come from (`imposed_poles.from_flutter` of a job's
/// options): the flutter job, the case and velocity whose structural roots they are, one
/// pole per mode of `modes`, in order.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ImposedFlutterRoots {
    /// The flutter job whose result was read at `POST /v1/jobs`.
    pub flutter_job_id: String,
    /// The velocity of the roots, in the flutter job's unit.
    pub velocity: f64,
    /// The result's mode indices imposed, `re[i]`/`im[i]` being the root of `modes[i]`.
    pub modes: Vec<u64>,
    /// The case's Mach number as the result stores it (null: the flutter job read a
    /// non-parametric model or dataset).
    pub mach: Option<f64>,
    /// The case's density as the result stores it.
    pub density: f64,
    /// The factor from the analysis' rad/s to the data's variable: 1 for `hz` and `rad/s`
    /// data, b/V (the flutter job's `reference_length` over `velocity`) for `reduced` data.
    pub scale: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Tangential {
    Auto,
    Block,
    Random,
    Svd,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Partition {
    Alternate,
    Halves,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ParametricMethod {
    GlobalBasis,
    TmInterpolation,
    /// one set of minimum-state lags (poles) for every Mach, with `states` or `lags`
    CommonPoles,
    /// local models of `states` states in one consistent modal basis, their matrices
    /// polynomials of `degree` in Mach (GET /v1/models/{id}/lpv)
    Lpv,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    Lagrange,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParametricOptions {
    pub method: ParametricMethod,
    pub interpolation: Option<Interpolation>,
    /// `lpv` only, and required there: the degree d of the polynomials in Mach, less than the
    /// number of training Mach numbers (d + 1 of them: interpolation; fewer: least squares).
    /// They are Chebyshev polynomials Tᵢ(x) of x = (M − centre)/half_width, the training range
    /// mapped onto [−1, 1].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub degree: Option<u64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    Relative,
    Absolute,
}

/// Every method at every number of states (up to 16 numbers).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CompareOptions {
    pub methods: Vec<RealizeMethod>,
    pub states: Vec<u64>,
}

/// `order` of `realize`: a number of states, or `"auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum OrderOption {
    /// ≥ 1: the Loewner step's order
    Count(u64),
    /// chosen by held-out error
    Auto(AutoOrder),
}

/// The automatic choice of an order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum AutoOrder {
    Auto,
}

/// An untagged enum would only say that no variant matched; this says what would.
impl<'de> Deserialize<'de> for OrderOption {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Expecting;
        impl de::Visitor<'_> for Expecting {
            type Value = OrderOption;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an integer ≥ 1, \"auto\" or null")
            }
            fn visit_u64<E: de::Error>(self, n: u64) -> Result<OrderOption, E> {
                Ok(OrderOption::Count(n))
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<OrderOption, E> {
                match s {
                    "auto" => Ok(OrderOption::Auto(AutoOrder::Auto)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(s), &self)),
                }
            }
        }
        deserializer.deserialize_any(Expecting)
    }
}

/// `lags`: a count, the roots, or both ways with the choice to optimize them.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum LagsInput {
    /// This many lags, at Karpel & Strul's roots 1.7·k_max·(j/(n+1))².
    Count(u64),
    /// These distinct positive roots.
    Roots(Vec<f64>),
    Spec(LagsSpec),
}

const LAGS_EXPECTED: &str = "a number of lags (integer ≥ 1), a list of positive lag roots, or \
                             {\"count\" | \"roots\", \"optimize\"}";

/// Dispatched on the JSON shape by a visitor, so that errors inside keep their path
/// (`options.lags.optimize`, `options.lags[1]`).
impl<'de> Deserialize<'de> for LagsInput {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Shapes;
        impl<'de> de::Visitor<'de> for Shapes {
            type Value = LagsInput;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(LAGS_EXPECTED)
            }
            fn visit_u64<E: de::Error>(self, n: u64) -> Result<LagsInput, E> {
                Ok(LagsInput::Count(n))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<LagsInput, A::Error> {
                Vec::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(LagsInput::Roots)
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<LagsInput, A::Error> {
                LagsSpec::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(LagsInput::Spec)
            }
        }
        deserializer.deserialize_any(Shapes)
    }
}

/// `count` or `roots` (neither: as many lags as `states`, or chosen by held-out error), and
/// `optimize`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LagsSpec {
    /// Integer ≥ 1: this many lags, started at Karpel & Strul's roots.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// Distinct positive roots (the start, when optimized).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roots: Option<Vec<f64>>,
    /// `minimum_state` only, default false: move the roots to the lowest weighted least-squares
    /// cost — variable projection on (ln bⱼ, E), the polynomial part and D eliminated by
    /// linear least squares, Levenberg–Marquardt from Karpel & Strul's roots and from roots
    /// geometric over the band (for `count`; from the roots given for `roots`), the best kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimize: Option<bool>,
}

/// The stage of a minimal-state fit an option pins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RefinementChoice {
    Auto,
    Minimax,
    LeastSquares,
    MinimumStateStart,
    RogerStart,
}

/// Options of a `realize` job; an unknown name is a 422.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = RealizeOptions)]
pub struct RealizeOptionsBody {
    /// Default `loewner`; `subspace`, `stable_subspace`, `sidort`, `sidpev`: paper 001's
    /// subspace family (docs/methods/subspace.md).
    pub method: Option<RealizeMethod>,
    /// Integer ≥ 1: the Loewner step's order (full residues); null: chosen by `tolerance`;
    /// `"auto"` (the default unless `tolerance` is given): chosen by held-out error — the
    /// tolerance model when the data determine it (two real equations per unknown or more),
    /// else the fewest states within one standard error of the smallest mean held-out error.
    #[serde(
        default,
        deserialize_with = "nullable",
        skip_serializing_if = "Option::is_none"
    )]
    #[schema(value_type = Option<OrderOption>)]
    pub order: Option<Option<OrderOption>>,
    /// Exactly this many states in the returned ODE-form model (rank-one residues, explicit
    /// polynomial part, poles and residues refined together). Excludes an integer `order`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub states: Option<u64>,
    /// At most this many states: the fewest whose held-out error is at most `target_error`,
    /// else the choice of `"auto"` (one-standard-error rule) among at most this many.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_states: Option<u64>,
    /// With `max_states`: the held-out error to reach.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_error: Option<f64>,
    /// `minimum_state` and `roger`: a number of lags (roots 1.7·k_max·(j/(n+1))², Karpel &
    /// Strul's placement), the lag roots themselves in the data's frequency variable, or
    /// `{"count": n | "roots": [...], "optimize": bool}`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lags: Option<LagsInput>,
    /// `minimum_state` only, default false: shorthand of `lags.optimize` (both given must
    /// agree).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimize_lags: Option<bool>,
    /// What the fits minimize at each frequency: `relative` (default, ‖Ĥ−H‖_F/‖H‖_F) or
    /// `absolute` (‖Ĥ−H‖_F).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weighting: Option<Weighting>,
    /// Default true: compute `quality.validation_error` (one refit per left-out frequency).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<bool>,
    /// ≥ 0, default 0: for a fit with a given number of states on sparse data (fewer than 4
    /// real equations per unknown), the weight, per interval between two samples and relative
    /// to one sample, of the data's shape-preserving cubic interpolant: it keeps large models
    /// from oscillating between samples, at the price of a bias where the data are resolved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smoothing: Option<f64>,
    /// ≥ 1 or null, default 2: an automatic choice (`order: "auto"`, `max_states`) considers
    /// only models whose held-out error is at most this multiple of their fit error, when any
    /// is — a model that predicts much worse between the samples than at them has begun to
    /// interpolate, and its fit error would mislead. Null: no bound.
    #[serde(
        default,
        deserialize_with = "nullable",
        skip_serializing_if = "Option::is_none"
    )]
    #[schema(value_type = Option<f64>)]
    pub max_validation_ratio: Option<Option<f64>>,
    /// Default `auto`: the stage of a Loewner fit with a number of states (`states`,
    /// `max_states`, `order: "auto"`) to return — by default the one with the smallest
    /// held-out error (`quality.validation_error.refinement`), the minimax one without
    /// validation. Pinning it refits exactly one procedure, e.g. to reproduce a held-out error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refinement: Option<RefinementChoice>,
    /// 0 to 30, default 0; only with `minimum_state_start` or `roger_start`: iterations of the
    /// joint refinement from that incumbent's fit.
    #[schema(minimum = 0, maximum = 30)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refinement_iterations: Option<u64>,
    /// `sidort` and `sidpev` only, required: poles the model contains exactly, `{"re": [...],
    /// "im": [...]}` or `{"flutter_job_id": "...", "velocity": V}` (with `mach`, `density` for
    /// one case of several; recorded on the job as the `re`/`im` it resolves to, with their
    /// origin in `from_flutter`; docs/methods/subspace.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imposed_poles: Option<ImposedPolesInput>,
    /// `sidort` only, default `left_eigenvectors`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sidort_complement: Option<SidortComplement>,
    /// Other methods at other numbers of states, reported in `quality.comparison`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compare: Option<CompareOptions>,
    /// In (0, 1), default 1e-8: keep σ_i with σ_i/σ_1 > tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Default `auto`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tangential: Option<Tangential>,
    /// Default `alternate`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub partition: Option<Partition>,
    /// Default `ode`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub form: Option<Form>,
    /// 0, 1 or 2 (default 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub polynomial_degree: Option<u8>,
    /// > 0; default (null) derived from the data's highest frequency.
    pub pole_cutoff: Option<f64>,
    /// Default `mirror`. `hinf` returns Köhler's optimal RH∞ projection (paper 002 eq. 8) in
    /// either form: at H∞ distance σ₁ (the largest Hankel singular value of the anti-stable
    /// part) from the unstabilized model, with at most its number of states.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stabilize: Option<Stabilize>,
    /// Default false; only with `stabilize: "hinf"` and the ODE form: refit the projection's
    /// input directions and constant term D0 to the data, its poles, output directions, D1 and
    /// D2 kept (no state added, a fit error that cannot grow; the distance σ₁ is given up).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hinf_refit: Option<bool>,
    /// Only for a parametric dataset.
    pub parametric: Option<ParametricOptions>,
}

/// Parses `options` (absent or null: all defaults). Field paths are `options.<name>`.
pub fn parse_realize_options(v: Option<&Value>) -> Result<RealizeOptions, Problem> {
    let empty = Map::new();
    let body = match v {
        None | Some(Value::Null) => &empty,
        Some(Value::Object(map)) => map,
        Some(_) => return Err(Problem::invalid_field("options", "must be a JSON object")),
    };
    let mut errors = Errors::default();
    let typed = parse_object::<RealizeOptionsBody>(body, "options", &mut errors);
    let job = typed.map(|input| resolve(&input, &mut errors));
    errors.into_result("the options")?;
    job.ok_or_else(|| Problem::invalid_field("options", "must be a JSON object"))
}

/// The engine's options from the typed ones, and every rule between them.
fn resolve(input: &RealizeOptionsBody, errors: &mut Errors) -> RealizeJob {
    let (order, mut selection) = size_rule(input, errors);
    let fit_method = method(input, errors);
    // the subspace family's default size is its own rule on the singular values, like the
    // Loewner step's `tolerance`
    let no_size = input.order.is_none() && input.states.is_none() && input.max_states.is_none();
    if matches!(fit_method, FitMethod::Subspace { .. }) && no_size {
        selection = Selection::Loewner;
    }
    let defaults = numerics::RealizeOptions::default();
    let mut engine = numerics::RealizeOptions {
        method: fit_method,
        order,
        selection,
        ..defaults.clone()
    };
    engine.tolerance = checked(
        input.tolerance,
        "options.tolerance",
        |t| t > 0.0 && t < 1.0,
        "must be a number in (0, 1)",
        errors,
    )
    .unwrap_or(defaults.tolerance);
    engine.weighting = match input.weighting {
        Some(Weighting::Absolute) => engine_realize::Weighting::Absolute,
        Some(Weighting::Relative) => engine_realize::Weighting::Relative,
        None => defaults.weighting,
    };
    engine.validate = input.validation.unwrap_or(true);
    engine.smoothing = checked(
        input.smoothing,
        "options.smoothing",
        |w| w >= 0.0,
        "must be a number ≥ 0",
        errors,
    )
    .unwrap_or(0.0);
    engine.max_validation_ratio = match input.max_validation_ratio {
        None => defaults.max_validation_ratio,
        Some(bound) => checked(
            bound,
            "options.max_validation_ratio",
            |r| r >= 1.0,
            "must be a number ≥ 1 (held-out error over fit error), or null for no bound",
            errors,
        ),
    };
    engine.refinement = refinement(input, &engine, errors);
    engine.tangential = input.tangential.map_or(defaults.tangential, tangential);
    engine.partition = match input.partition {
        Some(Partition::Halves) => EnginePartition::Halves,
        Some(Partition::Alternate) => EnginePartition::Alternate,
        None => defaults.partition,
    };
    engine.form = input.form.map_or(defaults.form, Form::into);
    engine.stabilize = input.stabilize.map_or(defaults.stabilize, Stabilize::into);
    engine.hinf_refit = input.hinf_refit.unwrap_or(false);
    engine.polynomial_degree = match input.polynomial_degree {
        None => 2,
        Some(d) if d <= 2 => usize::from(d),
        Some(_) => {
            errors.push("options.polynomial_degree", "must be 0, 1 or 2");
            2
        }
    };
    engine.pole_cutoff = checked(
        input.pole_cutoff,
        "options.pole_cutoff",
        |c| c > 0.0,
        "must be a positive number",
        errors,
    );
    let job = RealizeJob {
        options: engine,
        parametric: input
            .parametric
            .as_ref()
            .map(|p| parametric_method(p, errors)),
        compare: compare(input.compare.as_ref(), errors),
    };
    combination_rules(&job, errors);
    job
}

/// Rules between the stabilization, the form and the parametric choice.
fn combination_rules(job: &RealizeJob, errors: &mut Errors) {
    let e = &job.options;
    if e.hinf_refit && e.stabilize != numerics::Stabilize::Hinf {
        errors.push("options.hinf_refit", "goes with \"stabilize\": \"hinf\"");
    }
    if e.hinf_refit && e.form == numerics::Form::Descriptor {
        errors.push(
            "options.hinf_refit",
            "refits the ODE form; the descriptor form is the projection itself",
        );
    }
    if job.parametric.is_some() && e.stabilize == numerics::Stabilize::Hinf {
        errors.push(
            "options.stabilize",
            "\"hinf\" is for non-parametric datasets: the optimal RH∞ projection changes the \
             number of poles from one Mach value to the next; use \"mirror\" or \"drop\"",
        );
    }
    if job.parametric == Some(Method::CommonPoles) {
        common_pole_rules(e, errors);
    } else if matches!(job.parametric, Some(Method::Lpv { .. })) {
        lpv_rules(e, errors);
    } else if job.parametric.is_some() && e.method != FitMethod::Loewner {
        errors.push(
            "options.method",
            "parametric models are built with the Loewner framework (\"loewner\")",
        );
    }
    if job.parametric.is_some() && job.compare.is_some() {
        errors.push("options.compare", "only for a non-parametric dataset");
    }
    imposed_within_order(e, errors);
}

/// More imposed states (a pair takes two) than the model's order cannot be.
fn imposed_within_order(e: &numerics::RealizeOptions, errors: &mut Errors) {
    let FitMethod::Subspace { imposed, .. } = &e.method else {
        return;
    };
    let order = match e.selection {
        Selection::Loewner => e.order,
        Selection::States(s) => Some(s),
        Selection::MaxStates { max, .. } => Some(max),
        Selection::Auto => None,
    };
    let states = real_states(&upper_half(imposed));
    if let Some(order) = order.filter(|&o| states > o) {
        errors.push(
            "options.imposed_poles",
            format!("{states} imposed states (a pair takes two) exceed the order {order}"),
        );
    }
}

/// A common-pole model: minimum-state lags, sized by `states` or `lags` (one state per lag),
/// in the ODE form it is built in.
fn common_pole_rules(e: &numerics::RealizeOptions, errors: &mut Errors) {
    let FitMethod::MinimumState { lags, .. } = &e.method else {
        errors.push(
            "options.method",
            "a common-pole model is a minimum-state fit: \"minimum_state\" (the default)",
        );
        return;
    };
    match (lags, e.selection) {
        (Some(Lags::Count(n)), Selection::States(s)) if *n != s => errors.push(
            "options.states",
            format!("a common-pole model has one state per lag: {s} states but {n} lags"),
        ),
        (Some(Lags::Roots(r)), Selection::States(s)) if r.len() != s => errors.push(
            "options.states",
            format!(
                "a common-pole model has one state per lag: {s} states but {} lag roots",
                r.len()
            ),
        ),
        (_, Selection::MaxStates { .. }) => errors.push(
            "options.max_states",
            "a common-pole model has exactly `states` states (or one per lag of `lags`)",
        ),
        (None, Selection::States(_)) | (Some(_), _) => {}
        (None, _) => errors.push(
            "options.states",
            "a common-pole model needs `states` or `lags`",
        ),
    }
    if e.form == numerics::Form::Descriptor {
        errors.push(
            "options.form",
            "a common-pole model is built in the ODE form (\"ode\"): it has no Loewner descriptor",
        );
    }
}

/// An LPV model: local fits of exactly `states` states (Loewner or minimum-state, whose states
/// are one per pole, so that the modal basis has one mode per state), in the ODE form.
fn lpv_rules(e: &numerics::RealizeOptions, errors: &mut Errors) {
    match &e.method {
        FitMethod::Loewner | FitMethod::MinimumState { lags: None, .. } => {}

        FitMethod::MinimumState { .. } => errors.push(
            "options.lags",
            "an LPV model is sized by `states` (one state per lag): give `states`, not `lags`",
        ),
        _ => errors.push(
            "options.method",
            "the local models of an LPV model are \"loewner\" (the default) or \"minimum_state\" fits",
        ),
    }
    if !matches!(e.selection, Selection::States(_)) {
        errors.push(
            "options.states",
            "an LPV model has the same order at every Mach: give `states`",
        );
    }
    if e.form == numerics::Form::Descriptor {
        errors.push(
            "options.form",
            "an LPV model is built in the ODE form (\"ode\"): its local fits have no descriptor",
        );
    }
}

fn tangential(t: Tangential) -> EngineTangential {
    match t {
        Tangential::Auto => EngineTangential::Auto,
        Tangential::Block => EngineTangential::Block,
        Tangential::Random => EngineTangential::Random,
        Tangential::Svd => EngineTangential::Svd,
    }
}

/// The engine's method; `degree` required for, and only for, `lpv`.
fn parametric_method(p: &ParametricOptions, errors: &mut Errors) -> Method {
    let field = "options.parametric.degree";
    if p.method != ParametricMethod::Lpv && p.degree.is_some() {
        errors.push(field, "only with \"method\": \"lpv\"");
    }
    match p.method {
        ParametricMethod::GlobalBasis => Method::GlobalBasis,
        ParametricMethod::TmInterpolation => Method::TmInterpolation,
        ParametricMethod::CommonPoles => Method::CommonPoles,
        ParametricMethod::Lpv => {
            let degree = p.degree.and_then(|d| usize::try_from(d).ok());
            if degree.is_none() {
                errors.push(
                    field,
                    "an LPV model needs `degree`, the degree of its polynomials in Mach (less \
                     than the number of training Mach numbers)",
                );
            }
            Method::Lpv {
                degree: degree.unwrap_or(0),
            }
        }
    }
}

/// `refinement` and `refinement_iterations`: the stage of a minimal-state fit to return, for
/// a Loewner fit with a number of states (`states`, `max_states`, `order: "auto"`).
fn refinement(
    input: &RealizeOptionsBody,
    engine: &numerics::RealizeOptions,
    errors: &mut Errors,
) -> Option<Refinement> {
    let choice = input.refinement.unwrap_or(RefinementChoice::Auto);
    let from_incumbent = matches!(
        choice,
        RefinementChoice::MinimumStateStart | RefinementChoice::RogerStart
    );
    let iterations = match input.refinement_iterations {
        None => 0,
        Some(n) if n as usize > START_ITERATIONS => {
            errors.push(
                "options.refinement_iterations",
                format!("must be an integer from 0 to {START_ITERATIONS}"),
            );
            0
        }
        Some(n) if from_incumbent => n as usize,
        Some(_) => {
            errors.push(
                "options.refinement_iterations",
                "only with \"refinement\": \"minimum_state_start\" or \"roger_start\"",
            );
            0
        }
    };
    let explicit = choice != RefinementChoice::Auto;
    if explicit && engine.method != FitMethod::Loewner {
        errors.push(
            "options.refinement",
            "only for \"method\": \"loewner\" (the incumbents have no stages)",
        );
    }
    if explicit && engine.selection == Selection::Loewner {
        errors.push(
            "options.refinement",
            "applies to fits with a number of states (`states`, `max_states`, `order`: \"auto\"), \
             not to the Loewner step's `order` or `tolerance`",
        );
    }
    match choice {
        RefinementChoice::Auto => None,
        RefinementChoice::Minimax => Some(Refinement::Minimax),
        RefinementChoice::LeastSquares => Some(Refinement::LeastSquares),
        RefinementChoice::MinimumStateStart => Some(Refinement::MinimumStateStart { iterations }),
        RefinementChoice::RogerStart => Some(Refinement::RogerStart { iterations }),
    }
}

/// The fit method, with the lags of the incumbents and the rules on who may have them.
fn method(input: &RealizeOptionsBody, errors: &mut Errors) -> FitMethod {
    // a common-pole model is a minimum-state fit over Mach, its lags optimized by default; an
    // LPV model's local fits too (Loewner fits change their numbers of real poles and complex
    // pairs from one Mach to the next on the reference data)
    let common = input.parametric.as_ref().is_some_and(|p| {
        matches!(
            p.method,
            ParametricMethod::CommonPoles | ParametricMethod::Lpv
        )
    });
    let name = input.method.unwrap_or(if common {
        RealizeMethod::MinimumState
    } else {
        RealizeMethod::Loewner
    });
    let spec = input
        .lags
        .as_ref()
        .map(|l| lags(l, errors))
        .unwrap_or_default();
    if name != RealizeMethod::MinimumState {
        if input.optimize_lags.is_some() {
            errors.push(
                "options.optimize_lags",
                "only for \"method\": \"minimum_state\"",
            );
        }
        if spec.optimize.is_some() {
            errors.push(
                "options.lags.optimize",
                "only for \"method\": \"minimum_state\"",
            );
        }
    }
    if let Some(method) = subspace_method(name) {
        return subspace_fit(input, method, spec.lags.is_some(), errors);
    }
    imposed_only_for_subspace(input, errors);
    match name {
        RealizeMethod::MinimumState => FitMethod::MinimumState {
            optimize_lags: optimize_lags(input.optimize_lags, spec.optimize, errors)
                .unwrap_or(common),
            lags: spec.lags,
        },
        RealizeMethod::Roger => FitMethod::Roger { lags: spec.lags },
        RealizeMethod::Loewner => {
            if input.lags.is_some() {
                errors.push(
                    "options.lags",
                    "only for \"method\": \"minimum_state\" or \"roger\"",
                );
            }
            FitMethod::Loewner
        }
        _ => FitMethod::Loewner,
    }
}

fn subspace_method(name: RealizeMethod) -> Option<SubspaceMethod> {
    match name {
        RealizeMethod::Subspace => Some(SubspaceMethod::Subspace),
        RealizeMethod::StableSubspace => Some(SubspaceMethod::Stable),
        RealizeMethod::Sidort => Some(SubspaceMethod::Sidort),
        RealizeMethod::Sidpev => Some(SubspaceMethod::Sidpev),
        _ => None,
    }
}

fn imposed_only_for_subspace(input: &RealizeOptionsBody, errors: &mut Errors) {
    if input.imposed_poles.is_some() {
        errors.push(
            "options.imposed_poles",
            "only for \"method\": \"sidort\" or \"sidpev\"",
        );
    }
    if input.sidort_complement.is_some() {
        errors.push(
            "options.sidort_complement",
            "only for \"method\": \"sidort\"",
        );
    }
}

/// The subspace family with its imposed poles (the flutter form is resolved by the service
/// before the options come here).
fn subspace_fit(
    input: &RealizeOptionsBody,
    method: SubspaceMethod,
    lags: bool,
    errors: &mut Errors,
) -> FitMethod {
    if lags {
        errors.push(
            "options.lags",
            "only for \"method\": \"minimum_state\" or \"roger\"",
        );
    }
    let imposed = match (&input.imposed_poles, method.imposes_poles()) {
        (Some(_), false) => {
            errors.push(
                "options.imposed_poles",
                "only for \"method\": \"sidort\" or \"sidpev\"",
            );
            Vec::new()
        }
        (Some(poles), true) => imposed_poles(poles, errors),
        (None, true) => {
            errors.push(
                "options.imposed_poles",
                "is required for \"sidort\" and \"sidpev\": {\"re\": [...], \"im\": [...]} or \
                 {\"flutter_job_id\": \"...\", \"velocity\": V}",
            );
            Vec::new()
        }
        (None, false) => Vec::new(),
    };
    if input.sidort_complement.is_some() && method != SubspaceMethod::Sidort {
        errors.push(
            "options.sidort_complement",
            "only for \"method\": \"sidort\"",
        );
    }
    FitMethod::Subspace {
        method,
        imposed,
        complement: match input.sidort_complement {
            Some(SidortComplement::Orthogonal) => Complement::Orthogonal,
            _ => Complement::LeftEigenvectors,
        },
    }
}

/// The poles of `{"re", "im"}`, checked: finite, as many of each, closed under conjugation
/// when given both ways. The flutter form reaches here unresolved only outside the service
/// (the command line): it names a stored job, which only the service can read.
fn imposed_poles(input: &ImposedPolesInput, errors: &mut Errors) -> Vec<c64> {
    if input.flutter_job_id.is_some() {
        flutter_form_unresolved(input, errors);
        return Vec::new();
    }
    let flutter_fields = [
        ("velocity", input.velocity.is_some()),
        ("modes", input.modes.is_some()),
        ("mach", input.mach.is_some()),
        ("density", input.density.is_some()),
    ];
    if let Some((field, _)) = flutter_fields.iter().find(|(_, given)| *given) {
        errors.push(
            format!("options.imposed_poles.{field}"),
            "goes with `flutter_job_id`",
        );
    }
    match (&input.re, &input.im) {
        (Some(re), Some(im)) => listed_poles(re, im, errors),
        _ => {
            errors.push("options.imposed_poles", "needs both `re` and `im`");
            Vec::new()
        }
    }
}

fn flutter_form_unresolved(input: &ImposedPolesInput, errors: &mut Errors) {
    if input.re.is_some() || input.im.is_some() {
        errors.push("options.imposed_poles", FLUTTER_OR_LIST);
        return;
    }
    errors.push(
        "options.imposed_poles.flutter_job_id",
        "names a stored flutter job, which only the service reads (POST /v1/jobs resolves it \
         into `re`/`im`); without the service give the roots as `re`/`im` (e.g. from the \
         flutter result document, p = 2πf·(g/2 + i) in rad/s)",
    );
}

/// Both forms of `imposed_poles` in one request.
pub const FLUTTER_OR_LIST: &str =
    "give the poles (`re`, `im`) or a flutter job's roots (`flutter_job_id`, `velocity`), not both";

fn listed_poles(re: &[f64], im: &[f64], errors: &mut Errors) -> Vec<c64> {
    let field = "options.imposed_poles";
    if re.len() != im.len() || re.is_empty() {
        errors.push(
            field,
            "`re` and `im` must be non-empty lists of the same length",
        );
        return Vec::new();
    }
    let poles: Vec<c64> = re.iter().zip(im).map(|(&r, &i)| c64::new(r, i)).collect();
    if poles
        .iter()
        .any(|p| !(p.re.is_finite() && p.im.is_finite()))
    {
        errors.push(field, "every pole must be finite");
        return Vec::new();
    }
    if let Some(p) = unpaired(&poles) {
        errors.push(
            field,
            format!(
                "{} {:+}i has no conjugate in the list, while other pairs are given both ways: \
                 a real model needs both (or give each pair once, Im ≥ 0)",
                p.re, p.im
            ),
        );
    }
    poles
}

/// `lags` as given: the roots (None: as many as `states` asks, or chosen by held-out error)
/// and, in the object form, whether to optimize them.
#[derive(Default)]
struct LagsOption {
    lags: Option<Lags>,
    optimize: Option<bool>,
}

fn lags(input: &LagsInput, errors: &mut Errors) -> LagsOption {
    match input {
        LagsInput::Count(n) => LagsOption {
            lags: lag_count(*n, "options.lags", errors),
            optimize: None,
        },
        LagsInput::Roots(r) => LagsOption {
            lags: lag_roots(r, "options.lags", errors),
            optimize: None,
        },
        LagsInput::Spec(spec) => {
            if spec.count.is_some() && spec.roots.is_some() {
                errors.push(
                    "options.lags",
                    "give `count` or `roots`, not both (the roots fix the count)",
                );
            }
            let count = spec
                .count
                .and_then(|n| lag_count(n, "options.lags.count", errors));
            let roots = spec
                .roots
                .as_ref()
                .and_then(|r| lag_roots(r, "options.lags.roots", errors));
            LagsOption {
                lags: count.or(roots),
                optimize: spec.optimize,
            }
        }
    }
}

fn lag_count(n: u64, field: &str, errors: &mut Errors) -> Option<Lags> {
    if n >= 1 {
        Some(Lags::Count(n as usize))
    } else {
        errors.push(field, "must be an integer ≥ 1");
        None
    }
}

fn lag_roots(roots: &[f64], field: &str, errors: &mut Errors) -> Option<Lags> {
    if !roots.is_empty() && roots.iter().all(|r| r.is_finite() && *r > 0.0) {
        Some(Lags::Roots(roots.to_vec()))
    } else {
        errors.push(field, "must be a non-empty list of positive lag roots");
        None
    }
}

/// `lags.optimize`, or its shorthand `optimize_lags`; both given must agree.
/// None when neither is given (the default is the caller's).
fn optimize_lags(
    shorthand: Option<bool>,
    in_lags: Option<bool>,
    errors: &mut Errors,
) -> Option<bool> {
    match (in_lags, shorthand) {
        (Some(a), Some(b)) if a != b => {
            errors.push(
                "options.optimize_lags",
                "contradicts `lags.optimize`: give one of them",
            );
            Some(a)
        }
        (a, b) => a.or(b),
    }
}

/// `order`, `states`, `max_states`, `target_error`, `tolerance`: at most one way to size the
/// model. Without any, "auto"; with only `tolerance`, the tolerance rule as before.
fn size_rule(input: &RealizeOptionsBody, errors: &mut Errors) -> (Option<usize>, Selection) {
    let states = count(input.states, "options.states", errors);
    let max_states = count(input.max_states, "options.max_states", errors);
    let target = checked(
        input.target_error,
        "options.target_error",
        |t| t > 0.0,
        "must be a positive number",
        errors,
    );
    if input.target_error.is_some() && input.max_states.is_none() {
        errors.push("options.target_error", "goes with `max_states`");
    }
    if input.states.is_some() && input.max_states.is_some() {
        errors.push(
            "options.max_states",
            "give `states` or `max_states`, not both",
        );
    }
    let sized = input.states.is_some() || input.max_states.is_some();
    let automatic = (None, auto(states, max_states, target));
    match input.order {
        Some(Some(OrderOption::Auto(_))) => automatic,
        Some(Some(OrderOption::Count(n))) => {
            let order = count(Some(n), "options.order", errors);
            if sized {
                errors.push(
                    "options.order",
                    "the Loewner order and a number of states exclude each other: give one",
                );
                return automatic;
            }
            (order, Selection::Loewner)
        }
        // the descriptor form is the Loewner realization: without a size, its tolerance rule
        None if sized || !(input.tolerance.is_some() || input.form == Some(Form::Descriptor)) => {
            automatic
        }
        _ => (None, Selection::Loewner),
    }
}

fn auto(states: Option<usize>, max_states: Option<usize>, target: Option<f64>) -> Selection {
    match (states, max_states) {
        (Some(s), _) => Selection::States(s),
        (None, Some(max)) => Selection::MaxStates { max, target },
        (None, None) => Selection::Auto,
    }
}

/// A comparison refits every cell once per held-out fold: a bound keeps a job finite.
pub const MAX_COMPARED_SIZES: usize = 16;

/// `compare`: every method at every number of states.
fn compare(input: Option<&CompareOptions>, errors: &mut Errors) -> Option<Comparison> {
    let input = input?;
    if input.methods.is_empty() {
        errors.push(
            "options.compare.methods",
            "must be a non-empty list of \"loewner\", \"minimum_state\", \"roger\", \"subspace\", \"stable_subspace\", \"sidort\", \"sidpev\"",
        );
    }
    let sizes_ok = (1..=MAX_COMPARED_SIZES).contains(&input.states.len())
        && input.states.iter().all(|s| *s >= 1);
    if !sizes_ok {
        errors.push(
            "options.compare.states",
            format!("must be a list of 1 to {MAX_COMPARED_SIZES} integers ≥ 1"),
        );
    }
    (!input.methods.is_empty() && sizes_ok).then(|| Comparison {
        methods: input.methods.iter().map(|m| method_of(*m)).collect(),
        states: input.states.iter().map(|s| *s as usize).collect(),
    })
}

/// A method by itself, with default lags.
fn method_of(m: RealizeMethod) -> FitMethod {
    if let Some(method) = subspace_method(m) {
        return FitMethod::Subspace {
            method,
            imposed: Vec::new(),
            complement: Complement::LeftEigenvectors,
        };
    }
    match m {
        RealizeMethod::Loewner => FitMethod::Loewner,
        RealizeMethod::MinimumState => FitMethod::MinimumState {
            lags: None,
            optimize_lags: false,
        },
        _ => FitMethod::Roger { lags: None },
    }
}

fn method_name(m: &FitMethod) -> RealizeMethod {
    match m {
        FitMethod::Loewner => RealizeMethod::Loewner,
        FitMethod::MinimumState { .. } => RealizeMethod::MinimumState,
        FitMethod::Roger { .. } => RealizeMethod::Roger,
        FitMethod::Subspace { method, .. } => match method {
            SubspaceMethod::Subspace => RealizeMethod::Subspace,
            SubspaceMethod::Stable => RealizeMethod::StableSubspace,
            SubspaceMethod::Sidort => RealizeMethod::Sidort,
            SubspaceMethod::Sidpev => RealizeMethod::Sidpev,
        },
    }
}

/// The imposed poles as recorded: `re`/`im` as resolved.
fn resolved_imposed(method: &FitMethod) -> Option<ImposedPolesInput> {
    match method {
        FitMethod::Subspace { imposed, .. } if !imposed.is_empty() => Some(ImposedPolesInput {
            re: Some(imposed.iter().map(|p| p.re).collect()),
            im: Some(imposed.iter().map(|p| p.im).collect()),
            ..ImposedPolesInput::default()
        }),
        _ => None,
    }
}

fn resolved_complement(method: &FitMethod) -> Option<SidortComplement> {
    match method {
        FitMethod::Subspace {
            method: SubspaceMethod::Sidort,
            complement,
            ..
        } => Some(match complement {
            Complement::Orthogonal => SidortComplement::Orthogonal,
            Complement::LeftEigenvectors => SidortComplement::LeftEigenvectors,
        }),
        _ => None,
    }
}

/// The options as recorded on a job: every default filled in.
pub fn resolved_options_json(options: &RealizeOptions) -> Value {
    serde_json::to_value(resolved_options(options)).unwrap_or(Value::Null)
}

/// The typed form of the resolved options, which parses back to the same job.
pub fn resolved_options(options: &RealizeOptions) -> RealizeOptionsBody {
    let e = &options.options;
    let (states, max_states, target_error) = match e.selection {
        Selection::States(s) => (Some(s as u64), None, None),
        Selection::MaxStates { max, target } => (None, Some(max as u64), target),
        _ => (None, None, None),
    };
    RealizeOptionsBody {
        method: Some(method_name(&e.method)),
        order: Some(match e.selection {
            Selection::Loewner => e.order.map(|n| OrderOption::Count(n as u64)),
            _ => Some(OrderOption::Auto(AutoOrder::Auto)),
        }),
        states,
        max_states,
        target_error,
        lags: resolved_lags(&e.method),
        optimize_lags: None,
        weighting: Some(match e.weighting {
            engine_realize::Weighting::Relative => Weighting::Relative,
            engine_realize::Weighting::Absolute => Weighting::Absolute,
        }),
        validation: Some(e.validate),
        smoothing: Some(e.smoothing),
        max_validation_ratio: Some(e.max_validation_ratio),
        refinement: Some(
            e.refinement
                .map_or(RefinementChoice::Auto, refinement_choice),
        ),
        refinement_iterations: e
            .refinement
            .and_then(Refinement::iterations)
            .map(|n| n as u64),
        imposed_poles: resolved_imposed(&e.method),
        sidort_complement: resolved_complement(&e.method),
        compare: options.compare.as_ref().map(|c| CompareOptions {
            methods: c.methods.iter().map(method_name).collect(),
            states: c.states.iter().map(|s| *s as u64).collect(),
        }),
        tolerance: Some(e.tolerance),
        tangential: Some(match e.tangential {
            EngineTangential::Auto => Tangential::Auto,
            EngineTangential::Block => Tangential::Block,
            EngineTangential::Random => Tangential::Random,
            EngineTangential::Svd => Tangential::Svd,
        }),
        partition: Some(match e.partition {
            EnginePartition::Alternate => Partition::Alternate,
            EnginePartition::Halves => Partition::Halves,
        }),
        form: Some(e.form.into()),
        polynomial_degree: u8::try_from(e.polynomial_degree).ok(),
        pole_cutoff: e.pole_cutoff,
        stabilize: Some(e.stabilize.into()),
        hinf_refit: Some(e.hinf_refit),
        parametric: options.parametric.map(|m| ParametricOptions {
            method: match m {
                Method::GlobalBasis => ParametricMethod::GlobalBasis,
                Method::TmInterpolation => ParametricMethod::TmInterpolation,
                Method::CommonPoles => ParametricMethod::CommonPoles,
                Method::Lpv { .. } => ParametricMethod::Lpv,
            },
            interpolation: Some(Interpolation::Lagrange),
            degree: match m {
                Method::Lpv { degree } => Some(degree as u64),
                _ => None,
            },
        }),
    }
}

fn refinement_choice(r: Refinement) -> RefinementChoice {
    match r {
        Refinement::Minimax => RefinementChoice::Minimax,
        Refinement::LeastSquares => RefinementChoice::LeastSquares,
        Refinement::MinimumStateStart { .. } => RefinementChoice::MinimumStateStart,
        Refinement::RogerStart { .. } => RefinementChoice::RogerStart,
    }
}

/// The incumbents' lags; minimum-state's in the object form, which alone says both.
fn resolved_lags(method: &FitMethod) -> Option<LagsInput> {
    match method {
        FitMethod::MinimumState {
            lags,
            optimize_lags,
        } => Some(LagsInput::Spec(LagsSpec {
            count: match lags {
                Some(Lags::Count(n)) => Some(*n as u64),
                _ => None,
            },
            roots: match lags {
                Some(Lags::Roots(r)) => Some(r.clone()),
                _ => None,
            },
            optimize: Some(*optimize_lags),
        })),
        FitMethod::Roger { lags: Some(l) } => Some(match l {
            Lags::Count(n) => LagsInput::Count(*n as u64),
            Lags::Roots(r) => LagsInput::Roots(r.clone()),
        }),
        _ => None,
    }
}

/// The options must fit the dataset: `parametric` exactly for parametric data.
pub fn check_against_dataset(
    options: &RealizeOptions,
    parametric_data: bool,
) -> Result<(), Problem> {
    match (options.parametric.is_some(), parametric_data) {
        (true, false) => Err(Problem::invalid_field(
            "options.parametric",
            "only for a parametric dataset",
        )),
        (false, true) => Err(Problem::invalid_field(
            "options.parametric",
            "is required for a parametric dataset: {\"method\": \"global_basis\"}, {\"method\": \"tm_interpolation\"}, {\"method\": \"common_poles\", \"states\": n} or {\"method\": \"lpv\", \"degree\": d, \"states\": n}",
        )),
        _ => Ok(()),
    }
}

/// An LPV model's `degree` must be less than the dataset's number of Mach numbers: d + 1
/// coefficients per matrix entry need d + 1 samples of it.
pub fn check_degree_against_dataset(
    options: &RealizeOptions,
    n_mach: usize,
) -> Result<(), Problem> {
    match options.parametric {
        Some(Method::Lpv { degree }) if degree >= n_mach => Err(Problem::invalid_field(
            "options.parametric.degree",
            format!(
                "{degree} is not less than the dataset's {n_mach} Mach numbers: a polynomial of \
                 degree d needs d + 1 of them"
            ),
        )),
        _ => Ok(()),
    }
}
