//! The service's own responses (health, summaries, jobs, pages) as the types it serializes.
//! Bodies that the contract layer reads or writes (datasets, model imports, options, state
//! spaces, evaluations) are typed in `src/contract`.

use serde::Serialize;
use serde_json::Value;
use utoipa::ToSchema;

use crate::contract::dataset::Parameter;
use crate::contract::names::{Form, FrequencyUnit, TimeDomain};
pub use crate::contract::problem::{FieldError, Problem};
use crate::contract::quality::Quality;
use crate::service::store::{timestamp, DatasetRecord, JobRecord, ModelRecord};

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
