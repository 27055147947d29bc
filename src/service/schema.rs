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

use crate::contract::names::{Form, FrequencyUnit, TimeDomain};
pub use crate::contract::problem::{FieldError, Problem};
use crate::contract::quality::Quality;
use crate::service::store::{timestamp, DatasetRecord, JobRecord, ModelRecord};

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
