//! The JSON shapes of API.md as Rust types for the OpenAPI document.
//!
//! Response types the service builds itself (summaries, jobs, pages) are the real serialized
//! types. Bodies that the contract layer parses or produces (datasets, model imports, state
//! spaces, evaluations, options) are described here for the document only: the contract
//! layer is the truth for their validation.

#![allow(dead_code)]

use serde::Serialize;
use serde_json::Value;
use utoipa::ToSchema;

use crate::contract::names::{DiscretizeMethod, ReduceMethod, Stabilize};
use crate::contract::quality::Quality;
use crate::service::store::{timestamp, DatasetRecord, JobRecord, ModelRecord};

#[derive(Serialize, ToSchema)]
pub enum FrequencyUnit {
    #[serde(rename = "reduced")]
    Reduced,
    #[serde(rename = "rad/s")]
    RadPerS,
    #[serde(rename = "hz")]
    Hz,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    Mach,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    StateSpace,
    Parametric,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum TimeDomain {
    Continuous,
    Discrete,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Form {
    Descriptor,
    Ode,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Realize,
    Reduce,
    Discretize,
    Aeroelastic,
    Flutter,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

/// A field-level validation error.
#[derive(Serialize, ToSchema)]
pub struct FieldError {
    /// Path of the offending field, e.g. `samples[3].re[2][0][1]`.
    pub field: String,
    pub message: String,
}

/// An RFC 9457 problem document (`application/problem+json`).
#[derive(Serialize, ToSchema)]
pub struct Problem {
    #[serde(rename = "type")]
    pub type_: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    /// Present for validation errors (422): every error found, with its field path.
    pub errors: Option<Vec<FieldError>>,
    /// Storage quota refusals (413): the tenant's quota in bytes (auth.storage_quota_bytes).
    pub quota_bytes: Option<u64>,
    /// Storage quota refusals (413): the bytes the tenant stores now.
    pub used_bytes: Option<u64>,
    /// Storage quota refusals (413): the bytes the request would add (0 for a job).
    pub request_bytes: Option<u64>,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum HealthStatus {
    /// Liveness.
    Ok,
    /// Readiness.
    Ready,
}

#[derive(Serialize, ToSchema)]
pub struct Health {
    pub status: HealthStatus,
}

/// The one sample set of a dataset without a parameter: H at every frequency.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SampleInput {
    /// `[n_frequencies][n_outputs][n_inputs]`
    pub re: Vec<Vec<Vec<f64>>>,
    /// Same shape as `re`.
    pub im: Vec<Vec<Vec<f64>>>,
}

/// One sample set of a parametric dataset: H at every frequency at one Mach number.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MachSampleInput {
    /// Distinct across the samples.
    #[schema(minimum = 0.0, exclusive_maximum = 1.0)]
    pub mach: f64,
    /// `[n_frequencies][n_outputs][n_inputs]`
    pub re: Vec<Vec<Vec<f64>>>,
    /// Same shape as `re`.
    pub im: Vec<Vec<Vec<f64>>>,
}

/// Body of `POST /v1/datasets` (and of `GET /v1/datasets/{id}/data`): one frequency response,
/// or a parametric dataset of one response per Mach number. Every sample has one entry per
/// frequency, of n_outputs rows of n_inputs numbers (the same for all samples), which JSON
/// Schema cannot say: a body with other lengths is a 422 naming the sample. The parametric
/// variant comes first and requires `parameter`, which the other does not have: a client that
/// tries the variants in order (as generated clients do) reads each body as its own kind.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum DatasetInput {
    Parametric(ParametricDataset),
    Response(ResponseDataset),
}

/// A dataset of one frequency response.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "first-order lag", "description": "H(s) = 1/(s + 1) at three frequencies",
    "inputs": ["u"], "outputs": ["y"], "frequency_unit": "rad/s",
    "frequencies": [0.0, 1.0, 10.0],
    "samples": [{"re": [[[1.0]], [[0.5]], [[0.0099009901]]],
                 "im": [[[0.0]], [[-0.5]], [[-0.099009901]]]}]
}))]
pub struct ResponseDataset {
    #[schema(min_length = 1)]
    pub name: String,
    pub description: Option<String>,
    /// Optional input names; the length must be n_inputs.
    pub inputs: Option<Vec<String>>,
    /// Optional output names; the length must be n_outputs.
    pub outputs: Option<Vec<String>>,
    pub frequency_unit: FrequencyUnit,
    /// At least 2, finite, non-negative, strictly increasing.
    #[schema(min_items = 2)]
    pub frequencies: Vec<f64>,
    #[schema(min_items = 1, max_items = 1)]
    pub samples: Vec<SampleInput>,
}

/// A parametric dataset: one frequency response per Mach number, on common frequencies.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "lag over Mach", "frequency_unit": "reduced", "frequencies": [0.0, 1.0],
    "parameter": "mach",
    "samples": [
        {"mach": 0.3, "re": [[[1.0]], [[0.5]]], "im": [[[0.0]], [[-0.5]]]},
        {"mach": 0.6, "re": [[[1.2]], [[0.6]]], "im": [[[0.0]], [[-0.6]]]}
    ]
}))]
pub struct ParametricDataset {
    #[schema(min_length = 1)]
    pub name: String,
    pub description: Option<String>,
    /// Optional input names; the length must be n_inputs.
    pub inputs: Option<Vec<String>>,
    /// Optional output names; the length must be n_outputs.
    pub outputs: Option<Vec<String>>,
    pub frequency_unit: FrequencyUnit,
    /// At least 2, finite, non-negative, strictly increasing.
    #[schema(min_items = 2)]
    pub frequencies: Vec<f64>,
    pub parameter: Parameter,
    /// Two or more, with distinct Mach numbers.
    #[schema(min_items = 2)]
    pub samples: Vec<MachSampleInput>,
}

#[derive(Serialize, ToSchema)]
pub struct DatasetSummary {
    pub id: String,
    pub name: String,
    pub description: Option<String>,
    pub n_inputs: u64,
    pub n_outputs: u64,
    pub n_frequencies: u64,
    #[schema(value_type = FrequencyUnit)]
    pub frequency_unit: String,
    #[schema(value_type = Option<Parameter>)]
    pub parameter: Option<String>,
    pub mach: Option<Vec<f64>>,
    /// RFC 3339 UTC.
    #[schema(format = DateTime)]
    pub created_at: String,
    /// Size of the dataset as posted.
    pub size_bytes: u64,
}

impl From<&DatasetRecord> for DatasetSummary {
    fn from(d: &DatasetRecord) -> DatasetSummary {
        DatasetSummary {
            id: d.id.clone(),
            name: d.name.clone(),
            description: d.description.clone(),
            n_inputs: d.n_inputs,
            n_outputs: d.n_outputs,
            n_frequencies: d.n_frequencies,
            frequency_unit: d.frequency_unit.clone(),
            parameter: d.parameter.clone(),
            mach: d.mach.clone(),
            created_at: timestamp(d.created_at),
            size_bytes: d.size_bytes,
        }
    }
}

#[derive(Serialize, ToSchema)]
pub struct DatasetPage {
    pub items: Vec<DatasetSummary>,
    /// Pass as `?cursor=` for the next page; null on the last page.
    pub next_cursor: Option<String>,
}

/// Body of `POST /v1/models`: a state-space model to import, in continuous or discrete time.
/// Matrices are arrays of rows: A is n × n with n ≥ 1, B n × m, C p × n, D (and D1, D2) p × m,
/// E n × n, with m, p ≥ 1 (sizes JSON Schema cannot relate: other sizes are a 422 naming the
/// matrix).
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum ModelImport {
    Continuous(ContinuousModelImport),
    Discrete(DiscreteModelImport),
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContinuousTime {
    Continuous,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiscreteTime {
    Discrete,
}

/// The JSON null (a field that must be null or absent).
fn null_schema() -> utoipa::openapi::Object {
    utoipa::openapi::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::Null)
        .build()
}

/// A continuous-time model: H(s) = C (sE − A)⁻¹ B + D + D1 s + D2 s².
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "controller", "time": "continuous", "sampling_time": null, "frequency_unit": "rad/s",
    "inputs": ["y1", "y2"], "outputs": ["u1", "u2"], "E": null,
    "A": [[-1.0, 0.0], [0.0, -2.0]], "B": [[1.0, 0.0], [0.0, 1.0]],
    "C": [[1.0, 0.0], [0.0, 1.0]], "D": [[0.0, 0.0], [0.0, 0.0]], "D1": null, "D2": null
}))]
pub struct ContinuousModelImport {
    #[schema(min_length = 1, pattern = "\\S")]
    pub name: String,
    /// Absent: continuous.
    pub time: Option<ContinuousTime>,
    /// Null or absent in continuous time.
    #[schema(schema_with = null_schema)]
    pub sampling_time: Option<f64>,
    pub frequency_unit: Option<FrequencyUnit>,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    /// Null or omitted: the identity.
    #[serde(rename = "E")]
    pub e: Option<Vec<Vec<f64>>>,
    #[serde(rename = "A")]
    #[schema(min_items = 1)]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    #[schema(min_items = 1)]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    #[schema(min_items = 1)]
    pub c: Vec<Vec<f64>>,
    /// Null or omitted: zero.
    #[serde(rename = "D")]
    pub d: Option<Vec<Vec<f64>>>,
    #[serde(rename = "D1")]
    pub d1: Option<Vec<Vec<f64>>>,
    #[serde(rename = "D2")]
    pub d2: Option<Vec<Vec<f64>>>,
}

/// A discrete-time model with sampling time h: H(z) = C (zE − A)⁻¹ B + D.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "sampled lag", "time": "discrete", "sampling_time": 0.05, "frequency_unit": "rad/s",
    "A": [[0.95]], "B": [[1.0]], "C": [[0.05]], "D": [[0.0]]
}))]
pub struct DiscreteModelImport {
    #[schema(min_length = 1, pattern = "\\S")]
    pub name: String,
    pub time: DiscreteTime,
    /// h in seconds.
    #[schema(exclusive_minimum = 0.0)]
    pub sampling_time: f64,
    pub frequency_unit: Option<FrequencyUnit>,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    /// Null or omitted: the identity.
    #[serde(rename = "E")]
    pub e: Option<Vec<Vec<f64>>>,
    #[serde(rename = "A")]
    #[schema(min_items = 1)]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    #[schema(min_items = 1)]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    #[schema(min_items = 1)]
    pub c: Vec<Vec<f64>>,
    /// Null or omitted: zero.
    #[serde(rename = "D")]
    pub d: Option<Vec<Vec<f64>>>,
    /// Null or absent in discrete time.
    #[serde(rename = "D1")]
    #[schema(schema_with = null_schema)]
    pub d1: Option<Vec<Vec<f64>>>,
    /// Null or absent in discrete time.
    #[serde(rename = "D2")]
    #[schema(schema_with = null_schema)]
    pub d2: Option<Vec<Vec<f64>>>,
}

/// The stage of a minimal-state fit an option pins.
#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RefinementChoice {
    Auto,
    Minimax,
    LeastSquares,
    MinimumStateStart,
    RogerStart,
}

#[derive(Serialize, ToSchema)]
pub struct ModelSource {
    pub job_id: String,
    /// The dataset a realize job read.
    pub dataset_id: Option<String>,
    /// The model a reduce or discretize job read.
    pub model_id: Option<String>,
    /// The job's resolved options.
    #[schema(value_type = Object)]
    pub options: Value,
}

#[derive(Serialize, ToSchema)]
pub struct ModelSummary {
    pub id: String,
    pub name: String,
    #[schema(value_type = ModelKind)]
    pub kind: String,
    #[schema(value_type = TimeDomain)]
    pub time: String,
    pub sampling_time: Option<f64>,
    #[schema(value_type = FrequencyUnit)]
    pub frequency_unit: String,
    #[schema(value_type = Form)]
    pub form: String,
    pub order: u64,
    pub n_inputs: u64,
    pub n_outputs: u64,
    /// `[lo, hi]` of a parametric model, null otherwise.
    #[schema(value_type = Option<Vec<f64>>)]
    pub mach_range: Option<[f64; 2]>,
    #[schema(value_type = Option<ModelSource>)]
    pub source: Option<Value>,
    #[schema(value_type = Option<Quality>)]
    pub quality: Option<Value>,
    #[schema(format = DateTime)]
    pub created_at: String,
}

impl From<&ModelRecord> for ModelSummary {
    fn from(m: &ModelRecord) -> ModelSummary {
        ModelSummary {
            id: m.id.clone(),
            name: m.name.clone(),
            kind: m.kind.clone(),
            time: m.time.clone(),
            sampling_time: m.sampling_time,
            frequency_unit: m.frequency_unit.clone(),
            form: m.form.clone(),
            order: m.order,
            n_inputs: m.n_inputs,
            n_outputs: m.n_outputs,
            mach_range: m.mach_range,
            source: m.source.clone(),
            quality: m.quality.clone(),
            created_at: timestamp(m.created_at),
        }
    }
}

#[derive(Serialize, ToSchema)]
pub struct ModelPage {
    pub items: Vec<ModelSummary>,
    pub next_cursor: Option<String>,
}

#[derive(Serialize, ToSchema)]
pub struct ComplexVector {
    pub re: Vec<f64>,
    pub im: Vec<f64>,
}

/// Body of `GET /v1/models/{id}/state-space`. For `form=ode` E is null and the polynomial
/// part sits in D, D1, D2; for `form=descriptor` D1 and D2 are null.
#[derive(Serialize, ToSchema)]
pub struct StateSpace {
    pub model_id: String,
    pub mach: Option<f64>,
    pub time: TimeDomain,
    pub sampling_time: Option<f64>,
    pub frequency_unit: FrequencyUnit,
    pub form: Form,
    pub order: u64,
    /// The model's input names; null when it has none.
    pub inputs: Option<Vec<String>>,
    /// The model's output names; null when it has none.
    pub outputs: Option<Vec<String>>,
    #[serde(rename = "E")]
    pub e: Option<Vec<Vec<f64>>>,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    #[serde(rename = "D1")]
    pub d1: Option<Vec<Vec<f64>>>,
    #[serde(rename = "D2")]
    pub d2: Option<Vec<Vec<f64>>>,
    pub poles: ComplexVector,
    pub stable: bool,
}

/// Body of `POST /v1/models/{id}/evaluate`.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"mach": 0.45, "frequencies": [0.01, 0.1, 1.0], "frequency_unit": "reduced"}))]
pub struct EvaluateRequest {
    /// Required for a parametric model (within mach_range), forbidden otherwise.
    pub mach: Option<f64>,
    /// At most `server.evaluate_max_points` values. A discrete-time model (sampling time h) is
    /// evaluated at z = e^{iωh}; a frequency above its Nyquist frequency π/h (|ω| > π/h, or
    /// |f| > 1/(2h) in Hz) is a 422 naming `frequencies`.
    pub frequencies: Vec<f64>,
    /// Defaults to the model's; rad/s ↔ hz converts, reduced ↔ physical is a 422.
    pub frequency_unit: Option<FrequencyUnit>,
}

#[derive(Serialize, ToSchema)]
pub struct EvaluateResponse {
    pub mach: Option<f64>,
    pub frequency_unit: FrequencyUnit,
    pub frequencies: Vec<f64>,
    /// `[n_frequencies][n_outputs][n_inputs]`
    pub re: Vec<Vec<Vec<f64>>>,
    /// Same shape as `re`.
    pub im: Vec<Vec<Vec<f64>>>,
}

/// Body of `POST /v1/models/{id}/simulate`: inputs sampled every `time_step`, linear in
/// between (exact first-order hold of a continuous model; a discrete model's recursion, with
/// `time_step` its sampling time). A model with a D2 term (it needs the input's second
/// derivative) is a 422 naming `model_id`: assemble it into an aeroelastic model first, or
/// realize it with `polynomial_degree` ≤ 1.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"time_step": 0.012, "inputs": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.01]], "initial_state": null}))]
pub struct SimulateRequest {
    /// Seconds between input rows, > 0.
    pub time_step: f64,
    /// `[n_steps][n_inputs]`, u(t_k) at t_k = k·time_step; at most `server.simulate_max_steps`
    /// rows.
    pub inputs: Vec<Vec<f64>>,
    /// x(0), one value per state of the model's ODE form (zero when absent).
    pub initial_state: Option<Vec<f64>>,
    /// Required for a parametric model, forbidden otherwise.
    pub mach: Option<f64>,
}

#[derive(Serialize, ToSchema)]
pub struct SimulateResponse {
    /// t_k = k·time_step
    pub time: Vec<f64>,
    /// `[n_steps][n_outputs]`
    pub outputs: Vec<Vec<f64>>,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RealizeMethod {
    Loewner,
    MinimumState,
    Roger,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Tangential {
    Auto,
    Block,
    Random,
    Svd,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Partition {
    Alternate,
    Halves,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ParametricMethod {
    GlobalBasis,
    TmInterpolation,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    Lagrange,
}

#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParametricOptions {
    pub method: ParametricMethod,
    pub interpolation: Option<Interpolation>,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    Relative,
    Absolute,
}

/// Every method at every number of states (up to 16 numbers).
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CompareOptions {
    pub methods: Vec<RealizeMethod>,
    pub states: Vec<u64>,
}

/// `order` of `realize`: a number of states, or `"auto"`.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum OrderOption {
    /// ≥ 1: the Loewner step's order
    Count(u64),
    /// chosen by held-out error
    Auto(AutoOrder),
}

/// The automatic choice of an order.
#[derive(Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum AutoOrder {
    Auto,
}

/// `lags`: a count, the roots, or both ways with the choice to optimize them.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum LagsInput {
    /// This many lags, at Karpel & Strul's roots 1.7·k_max·(j/(n+1))².
    Count(u64),
    /// These distinct positive roots.
    Roots(Vec<f64>),
    Spec(LagsSpec),
}

/// `count` or `roots` (neither: as many lags as `states`, or chosen by held-out error), and
/// `optimize`.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LagsSpec {
    /// Integer ≥ 1: this many lags, started at Karpel & Strul's roots.
    pub count: Option<u64>,
    /// Distinct positive roots (the start, when optimized).
    pub roots: Option<Vec<f64>>,
    /// `minimum_state` only, default false: move the roots to the lowest weighted least-squares
    /// cost — variable projection on (ln bⱼ, E), the polynomial part and D eliminated by
    /// linear least squares, Levenberg–Marquardt from Karpel & Strul's roots and from roots
    /// geometric over the band (for `count`; from the roots given for `roots`), the best kept.
    pub optimize: Option<bool>,
}

/// Options of a `realize` job; an unknown name is a 422.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RealizeOptions {
    /// Default `loewner`.
    pub method: Option<RealizeMethod>,
    /// Integer ≥ 1: the Loewner step's order (full residues); null: chosen by `tolerance`;
    /// `"auto"` (the default unless `tolerance` is given): chosen by held-out error — the
    /// tolerance model when the data determine it (two real equations per unknown or more),
    /// else the fewest states within one standard error of the smallest mean held-out error.
    pub order: Option<OrderOption>,
    /// Exactly this many states in the returned ODE-form model (rank-one residues, explicit
    /// polynomial part, poles and residues refined together). Excludes an integer `order`.
    pub states: Option<u64>,
    /// At most this many states: the fewest whose held-out error is at most `target_error`,
    /// else the choice of `"auto"` (one-standard-error rule) among at most this many.
    pub max_states: Option<u64>,
    /// With `max_states`: the held-out error to reach.
    pub target_error: Option<f64>,
    /// `minimum_state` and `roger`: a number of lags (roots 1.7·k_max·(j/(n+1))², Karpel &
    /// Strul's placement), the lag roots themselves in the data's frequency variable, or
    /// `{"count": n | "roots": [...], "optimize": bool}`.
    pub lags: Option<LagsInput>,
    /// `minimum_state` only, default false: shorthand of `lags.optimize` (both given must
    /// agree).
    pub optimize_lags: Option<bool>,
    /// What the fits minimize at each frequency: `relative` (default, ‖Ĥ−H‖_F/‖H‖_F) or
    /// `absolute` (‖Ĥ−H‖_F).
    pub weighting: Option<Weighting>,
    /// Default true: compute `quality.validation_error` (one refit per left-out frequency).
    pub validation: Option<bool>,
    /// ≥ 0, default 0: for a fit with a given number of states on sparse data (fewer than 4
    /// real equations per unknown), the weight, per interval between two samples and relative
    /// to one sample, of the data's shape-preserving cubic interpolant: it keeps large models
    /// from oscillating between samples, at the price of a bias where the data are resolved.
    pub smoothing: Option<f64>,
    /// ≥ 1 or null, default 2: an automatic choice (`order: "auto"`, `max_states`) considers
    /// only models whose held-out error is at most this multiple of their fit error, when any
    /// is — a model that predicts much worse between the samples than at them has begun to
    /// interpolate, and its fit error would mislead. Null: no bound.
    pub max_validation_ratio: Option<f64>,
    /// Default `auto`: the stage of a Loewner fit with a number of states (`states`,
    /// `max_states`, `order: "auto"`) to return — by default the one with the smallest
    /// held-out error (`quality.validation_error.refinement`), the minimax one without
    /// validation. Pinning it refits exactly one procedure, e.g. to reproduce a held-out error.
    pub refinement: Option<RefinementChoice>,
    /// 0 to 30, default 0; only with `minimum_state_start` or `roger_start`: iterations of the
    /// joint refinement from that incumbent's fit.
    #[schema(minimum = 0, maximum = 30)]
    pub refinement_iterations: Option<u64>,
    /// Other methods at other numbers of states, reported in `quality.comparison`.
    pub compare: Option<CompareOptions>,
    /// In (0, 1), default 1e-8: keep σ_i with σ_i/σ_1 > tolerance.
    pub tolerance: Option<f64>,
    /// Default `auto`.
    pub tangential: Option<Tangential>,
    /// Default `alternate`.
    pub partition: Option<Partition>,
    /// Default `ode`.
    pub form: Option<Form>,
    /// 0, 1 or 2 (default 2).
    pub polynomial_degree: Option<u8>,
    /// > 0; default derived from the data's highest frequency.
    pub pole_cutoff: Option<f64>,
    /// Default `mirror`. `hinf` returns Köhler's optimal RH∞ projection (paper 002 eq. 8) in
    /// either form: at H∞ distance σ₁ (the largest Hankel singular value of the anti-stable
    /// part) from the unstabilized model, with at most its number of states.
    pub stabilize: Option<Stabilize>,
    /// Default false; only with `stabilize: "hinf"` and the ODE form: refit the projection's
    /// input directions and constant term D0 to the data, its poles, output directions, D1 and
    /// D2 kept (no state added, a fit error that cannot grow; the distance σ₁ is given up).
    pub hinf_refit: Option<bool>,
    /// Only for a parametric dataset.
    pub parametric: Option<ParametricOptions>,
}

/// Options of a `reduce` job; an unknown name is a 422, a null is the same as an absent
/// option (so the resolved options of a job can be sent again). `order` or `tolerance`,
/// exactly one.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"method": "balanced_truncation", "order": 20}))]
pub struct ReduceOptions {
    /// Default `balanced_truncation` (square-root method, paper 003 §2); `irka`: H2-optimal
    /// tangential interpolation (paper 003 Box 1); `frequency_limited`: H2 over `band`
    /// (paper 004 §3.3–3.4, FL-ISTIA).
    pub method: Option<ReduceMethod>,
    /// Integer ≥ 1: states of the reduced stable part (unstable poles are kept exactly, in
    /// addition); at most the model's order.
    #[schema(minimum = 1)]
    pub order: Option<u64>,
    /// Balanced truncation only, in (0, 1): drop the Hankel singular values below
    /// tolerance · σ₁.
    pub tolerance: Option<f64>,
    /// `frequency_limited` only (and required there): `[ω_lo, ω_hi]`, 0 ≤ ω_lo < ω_hi, in the
    /// model's frequency unit.
    #[schema(min_items = 2, max_items = 2)]
    pub band: Option<Vec<f64>>,
    /// Required for a parametric model (the instance at this Mach, within `mach_range`, is
    /// reduced), forbidden otherwise.
    pub mach: Option<f64>,
    /// `irka`, `frequency_limited`: at most this many iterations (integer ≥ 1, default 100).
    #[schema(minimum = 1)]
    pub max_iterations: Option<u64>,
    /// `irka`, `frequency_limited`: stop when the interpolation points move less than this,
    /// relatively; in (0, 1), default 1e-6.
    pub convergence_tolerance: Option<f64>,
}

/// Options of a `discretize` job; an unknown name is a 422, a null is the same as an absent
/// option. The result is a discrete-time ODE-form model (`"time": "discrete"`,
/// `sampling_time` h) whose `quality.discretization` reports paper 004 eq. (36). The input
/// must be continuous-time (a discrete one is a 422 naming `model_id`).
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"sampling_time": 0.05, "method": "loewner"}))]
pub struct DiscretizeOptions {
    /// Required, > 0: h in seconds (for a model in reduced frequency also `velocity` and
    /// `reference_length`). A model whose fastest pole is beyond π/h is discretized, with a
    /// warning in the quality.
    pub sampling_time: f64,
    /// Default `loewner` (paper 004 Algorithm 1: a stable discrete model fitted to
    /// R(iω)⁻¹K(iω) on (0, ω_N), through the bilinear map, by the realization engine);
    /// `zoh` / `foh`: exact zero-order / first-order (triangle, scipy's `foh`) hold from the
    /// matrix exponential; `tustin`: the bilinear map. The exact methods need a proper state
    /// space (no D1, D2; an invertible E): otherwise a 422 naming `model_id`.
    pub method: Option<DiscretizeMethod>,
    /// `tustin` only: the prewarp frequency ω_p in rad/s, 0 < ω_p < π/h (the discrete
    /// response equals the continuous one there).
    pub prewarp: Option<f64>,
    /// `loewner` only: frequencies sampled on (0, ω_N), default 200 (midpoints, so the
    /// spacing is ω_N/200). Too few for the size asked for is a 422 naming `options.points`.
    #[schema(minimum = 2)]
    pub points: Option<u64>,
    /// `loewner` only: the Loewner step's order (Algorithm 1 step 4 with r = order), then
    /// the stable ODE form by `stabilize`. Excludes `states`.
    #[schema(minimum = 1)]
    pub order: Option<u64>,
    /// `loewner` only: exactly this many states (minimal-state fit with stable pole
    /// refinement and minimax weights). Default, when neither `order` nor `states` is
    /// given: as many states as the continuous model has finite poles.
    #[schema(minimum = 1)]
    pub states: Option<u64>,
    /// `loewner` with `order` only, default `mirror`: unstable poles of the fit (outside the
    /// unit circle) mirrored to 1/z̄, dropped, replaced by the optimal L∞ (Nehari) stable
    /// projection (`hinf`, eq. 40), or kept (`none`).
    pub stabilize: Option<Stabilize>,
    /// For, and only for, a model in reduced frequency k = ωb/V: the velocity V.
    pub velocity: Option<f64>,
    /// For, and only for, a model in reduced frequency: the reference length b (same length
    /// unit as `velocity`; b/V is the model's time unit in seconds).
    pub reference_length: Option<f64>,
    /// Required for a parametric model (the instance at this Mach is discretized), forbidden
    /// otherwise.
    pub mach: Option<f64>,
}

/// Body of `POST /v1/jobs`: one shape per kind.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum JobRequest {
    Realize(RealizeJobRequest),
    Reduce(ReduceJobRequest),
    Discretize(DiscretizeJobRequest),
    Aeroelastic(AeroelasticJobRequest),
    FlutterOfModel(FlutterModelJobRequest),
    FlutterOfDataset(FlutterDatasetJobRequest),
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RealizeKind {
    Realize,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ReduceKind {
    Reduce,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiscretizeKind {
    Discretize,
}

/// A realize job: a model from a dataset.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "realize", "dataset_id": "…", "options": {"order": 8}}))]
pub struct RealizeJobRequest {
    pub kind: RealizeKind,
    #[schema(min_length = 1)]
    pub dataset_id: String,
    pub options: Option<RealizeOptions>,
}

/// A reduce job: a smaller model of a stored one.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "reduce", "model_id": "…", "options": {"method": "balanced_truncation", "order": 20}}))]
pub struct ReduceJobRequest {
    pub kind: ReduceKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    pub options: Option<ReduceOptions>,
}

/// A discretize job: a discrete-time model of a stored continuous-time one.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "discretize", "model_id": "…", "options": {"sampling_time": 0.05}}))]
pub struct DiscretizeJobRequest {
    pub kind: DiscretizeKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    pub options: Option<DiscretizeOptions>,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AeroelasticKind {
    Aeroelastic,
}

/// The structure of an aeroelastic model: n_s × n_s real matrices in the generalized
/// coordinates that are the aerodynamic model's (dataset's) first n_s inputs and outputs (n_s
/// is the size of `mass`); further inputs are external inputs (control surfaces, gust),
/// further outputs are loads. M ü + C u̇ + K u = q·diag(output_scale)·Q(ik)·u + f, with
/// q = ρV²/2 and k = ωb/V (NASTRAN's MHH, BHH, KHH and QHH convention). A size that does not
/// match the model, or a mass matrix that is not symmetric positive definite, is a 422
/// naming the field.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Structure {
    /// M, symmetric positive definite (array of rows).
    pub mass: Vec<Vec<f64>>,
    /// K (array of rows).
    pub stiffness: Vec<Vec<f64>>,
    /// C (array of rows); zero when absent.
    pub damping: Option<Vec<Vec<f64>>>,
    /// Modal damping ratios ζ_i, adding 2ζ_i√(k_ii m_ii) on the diagonal of C (modal
    /// coordinates: M and K diagonal).
    pub damping_ratios: Option<Vec<f64>>,
    /// One factor per generalized force (n_s) or per aerodynamic output (the loads too);
    /// default ones. Paper 000's typical section: [−1, 2, 2] with a density of 2κ/(πb²).
    pub output_scale: Option<Vec<f64>>,
}

/// Options of an `aeroelastic` job: the continuous-time aeroelastic state space in seconds
/// at one flight condition (paper 000 eq. 2), state x = [u, u̇, x_a], inputs [external
/// inputs, generalized forces], outputs [u, u̇, loads].
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AeroelasticOptions {
    pub structure: Structure,
    /// b of k = ωb/V (NASTRAN's REFC/2), > 0.
    pub reference_length: f64,
    /// ρ, > 0.
    pub density: f64,
    /// V, > 0 (reference lengths per second).
    pub velocity: f64,
    /// Required for a parametric model (the instance at this Mach), forbidden otherwise.
    pub mach: Option<f64>,
}

/// An aeroelastic job: the aeroelastic model of a stored aerodynamic model in reduced
/// frequency with a structure, at one flight condition.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "aeroelastic", "model_id": "…", "options": {"structure": {"mass": [[1.0, 0.2], [0.2, 0.5]], "stiffness": [[3684.5, 0.0], [0.0, 5000.0]]}, "reference_length": 0.5, "density": 0.2114, "velocity": 60.0}}))]
pub struct AeroelasticJobRequest {
    pub kind: AeroelasticKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    pub options: AeroelasticOptions,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FlutterKind {
    Flutter,
}

#[derive(Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FlutterMethod {
    /// eigenvalues of the aeroelastic A(V) of a model (the default for a model)
    StateSpace,
    /// NASTRAN's PK iteration (the default for a dataset; on a model, its exact response)
    Pk,
}

/// `count` velocities evenly spaced from `from` to `to`.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VelocityRange {
    #[schema(exclusive_minimum = 0.0)]
    pub from: f64,
    #[schema(exclusive_minimum = 0.0)]
    pub to: f64,
    #[schema(minimum = 2, maximum = 10000)]
    pub count: u32,
}

#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum Velocities {
    /// positive, strictly increasing
    List(Vec<f64>),
    Range(VelocityRange),
}

#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum NumberOrList {
    One(f64),
    List(Vec<f64>),
}

/// Options of a `flutter` job: the roots of the aeroelastic system over velocities, tracked
/// by eigenvector correlation, with every flutter and divergence crossing; one analysis per
/// (Mach, density).
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FlutterOptions {
    pub structure: Structure,
    /// b of k = ωb/V (NASTRAN's REFC/2), > 0.
    pub reference_length: f64,
    /// ρ > 0, or a list of densities.
    pub density: NumberOrList,
    pub velocities: Velocities,
    /// Parametric inputs: a Mach number or a list (for a dataset, some of its Mach numbers);
    /// forbidden otherwise.
    pub mach: Option<NumberOrList>,
    /// Default: `state_space` for a model, `pk` for a dataset (which only `pk` reads).
    pub method: Option<FlutterMethod>,
    /// `pk`: the relative convergence of k in the iteration, in (0, 1); default 1e-8.
    pub tolerance: Option<f64>,
}

/// A flutter job on a stored aerodynamic model in reduced frequency.
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "flutter", "model_id": "…", "options": {"structure": {"mass": [[1.0, 0.2], [0.2, 0.5]], "stiffness": [[3684.5, 0.0], [0.0, 5000.0]]}, "reference_length": 0.5, "density": 1.225, "velocities": {"from": 10.0, "to": 200.0, "count": 100}}}))]
pub struct FlutterModelJobRequest {
    pub kind: FlutterKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    pub options: FlutterOptions,
}

/// A flutter job (p-k) on a stored dataset of generalized aerodynamic forces Q(ik).
#[derive(Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FlutterDatasetJobRequest {
    pub kind: FlutterKind,
    #[schema(min_length = 1)]
    pub dataset_id: String,
    pub options: FlutterOptions,
}

/// Why a job failed: the problem the job ended with, as a 422 at POST would have said it.
#[derive(Serialize, ToSchema)]
pub struct JobErrorView {
    pub title: String,
    pub detail: String,
    /// The field errors, as in a problem document (empty when the error names no field).
    pub errors: Vec<FieldError>,
}

#[derive(Serialize, ToSchema)]
pub struct Job {
    pub id: String,
    #[schema(value_type = JobKind)]
    pub kind: String,
    #[schema(value_type = JobState)]
    pub status: String,
    /// 0.0 to 1.0.
    pub progress: f64,
    /// The name of the stage a running job is in ("pencil", "singular values", "ODE form",
    /// "quality", …, as of the last lease renewal); null while queued and once ended.
    pub stage: Option<String>,
    #[schema(format = DateTime)]
    pub created_at: String,
    #[schema(format = DateTime)]
    pub started_at: Option<String>,
    #[schema(format = DateTime)]
    pub finished_at: Option<String>,
    /// The model the job built, once it succeeded (null for a flutter job: its product is
    /// an analysis, at `result_url`).
    pub model_id: Option<String>,
    /// Where a succeeded flutter job's result document is (`/v1/jobs/{id}/result`); null
    /// for other jobs and until it succeeded.
    pub result_url: Option<String>,
    pub error: Option<JobErrorView>,
    /// The resolved options, defaults filled in.
    #[schema(value_type = Object)]
    pub options: Value,
    /// The dataset a realize (or flutter) job reads.
    pub dataset_id: Option<String>,
    /// The model a reduce, discretize, aeroelastic (or flutter) job reads.
    pub input_model_id: Option<String>,
    /// Claims so far (a job whose worker died is claimed again).
    pub attempts: u32,
    /// A cancel was asked for; the job stops at its next checkpoint.
    pub cancel_requested: bool,
}

impl From<&JobRecord> for Job {
    fn from(j: &JobRecord) -> Job {
        Job {
            id: j.id.clone(),
            kind: j.kind.clone(),
            status: j.status.as_str().to_string(),
            progress: j.progress,
            stage: j.stage.clone(),
            created_at: timestamp(j.created_at),
            started_at: j.started_at.map(timestamp),
            finished_at: j.finished_at.map(timestamp),
            model_id: j.model_id.clone(),
            result_url: j.has_result.then(|| format!("/v1/jobs/{}/result", j.id)),
            error: j.error.as_ref().map(|e| JobErrorView {
                title: e.title.clone(),
                detail: e.detail.clone(),
                errors: e
                    .fields
                    .iter()
                    .map(|(field, message)| FieldError {
                        field: field.clone(),
                        message: message.clone(),
                    })
                    .collect(),
            }),
            options: j.resolved_options.clone(),
            dataset_id: j.dataset_id.clone(),
            input_model_id: j.input_model_id.clone(),
            attempts: j.attempts,
            cancel_requested: j.cancel_requested,
        }
    }
}

#[derive(Serialize, ToSchema)]
pub struct JobPage {
    pub items: Vec<Job>,
    pub next_cursor: Option<String>,
}
