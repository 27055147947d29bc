//! The one place the service touches the contract layer and the engine: parsing and
//! validating bodies, building store records from engine models, instantiating models and
//! running a realize job on its thread.

use chrono::{DateTime, Utc};
use serde_json::{json, Value};

use crate::contract::dataset::{parse_dataset, Dataset, DatasetLimits};
use crate::contract::jobs::{self, InputFacts, JobData, JobKind, JobProduct};
use crate::contract::model::StoredModel;
use crate::contract::op4_dataset::{op4_dataset, Op4Request};
use crate::contract::{parse_json_lenient, Problem};
use crate::numerics::Monitor;
use crate::service::error::{ApiError, ApiResult};
use crate::service::jobs::JobMonitor;
use crate::service::store::{
    DatasetRecord, JobError, JobInput as StoreInput, JobOutcome, ModelRecord,
};

/// Whose a new record is: the tenant and the name of the token that made it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Owner {
    pub tenant: String,
    pub name: String,
}

pub use crate::contract::instance::Instance;

impl Monitor for JobMonitor {
    fn progress(&self, fraction: f64) {
        self.set_progress(fraction);
        self.hooks.at_checkpoint();
    }

    fn is_cancelled(&self) -> bool {
        self.should_stop()
    }

    fn stage(&self, name: &'static str) {
        self.set_stage(name);
    }
}

impl crate::service::cache::Weight for Instance {
    fn weight_bytes(&self) -> u64 {
        self.heap_bytes()
    }
}

pub fn parse_json(body: &[u8]) -> ApiResult<Value> {
    Ok(parse_json_lenient(body)?)
}

/// Validates a posted dataset completely and summarizes it; the text is stored as posted.
pub fn dataset_record(
    id: &str,
    body: &[u8],
    limits: DatasetLimits,
    now: DateTime<Utc>,
    owner: &Owner,
) -> ApiResult<(DatasetRecord, String)> {
    let dataset = parse_dataset(body, limits)?;
    let text = String::from_utf8(body.to_vec())
        .map_err(|_| ApiError::new(axum::http::StatusCode::BAD_REQUEST, "body is not UTF-8"))?;
    Ok((
        dataset_summary_record(id, &dataset, text.len(), now, owner),
        text,
    ))
}

/// Reads the matrix of an OP4 body into a dataset (validated as a posted one); the dataset's
/// JSON text is what is stored.
pub fn op4_dataset_record(
    id: &str,
    body: &[u8],
    request: &Op4Request,
    limits: DatasetLimits,
    now: DateTime<Utc>,
    owner: &Owner,
) -> ApiResult<(DatasetRecord, String)> {
    let (dataset, text) = op4_dataset(body, request, limits)?;
    Ok((
        dataset_summary_record(id, &dataset, text.len(), now, owner),
        text,
    ))
}

fn dataset_summary_record(
    id: &str,
    dataset: &Dataset,
    size_bytes: usize,
    now: DateTime<Utc>,
    owner: &Owner,
) -> DatasetRecord {
    DatasetRecord {
        id: id.to_string(),
        name: dataset.name.clone(),
        description: dataset.description.clone(),
        n_inputs: dataset.n_inputs as u64,
        n_outputs: dataset.n_outputs as u64,
        n_frequencies: dataset.n_frequencies as u64,
        frequency_unit: dataset.frequency_unit.as_str().to_string(),
        parameter: dataset.parameter.clone(),
        mach: dataset.mach.clone(),
        size_bytes: size_bytes as u64,
        created_at: now,
        tenant: owner.tenant.clone(),
        owner: owner.name.clone(),
    }
}

/// The options as sent (what the worker parses again) and resolved (what the job shows),
/// checked against the input they are for.
pub fn job_options(
    kind: JobKind,
    options: Option<&Value>,
    input: &InputFacts,
    memory_limit: u64,
) -> ApiResult<(Value, Value)> {
    Ok(jobs::job_options(kind, options, input, memory_limit)?)
}

pub fn import_model(
    id: &str,
    body: &[u8],
    now: DateTime<Utc>,
    owner: &Owner,
) -> ApiResult<(ModelRecord, String)> {
    let value = parse_json(body)?;
    let model = StoredModel::import(&value)?;
    model_record(id, &model, None, now, owner).map_err(ApiError::internal)
}

/// The store row of an engine model and the model's serialized form.
fn model_record(
    id: &str,
    model: &StoredModel,
    source: Option<Value>,
    now: DateTime<Utc>,
    owner: &Owner,
) -> Result<(ModelRecord, String), String> {
    let body =
        serde_json::to_string(model).map_err(|e| format!("cannot serialize the model: {e}"))?;
    let record = ModelRecord {
        id: id.to_string(),
        name: model.name().to_string(),
        kind: model.kind().to_string(),
        time: model.time().to_string(),
        sampling_time: model.sampling_time(),
        frequency_unit: model.frequency_unit().to_string(),
        form: model.form().to_string(),
        order: model.order() as u64,
        n_inputs: model.n_inputs() as u64,
        n_outputs: model.n_outputs() as u64,
        mach_range: model.mach_range(),
        source,
        quality: model.quality_json(),
        created_at: now,
        tenant: owner.tenant.clone(),
        owner: owner.name.clone(),
    };
    Ok((record, body))
}

pub fn instantiate(body: &str, mach: Option<f64>, form: Option<&str>) -> ApiResult<Instance> {
    let model: StoredModel = serde_json::from_str(body)
        .map_err(|e| ApiError::internal(format!("the stored model cannot be read: {e}")))?;
    Ok(model.instantiate(mach, form)?)
}

/// The coefficients of a stored LPV model (`GET /v1/models/{id}/lpv`).
pub fn lpv(body: &str, model_id: &str) -> ApiResult<crate::contract::lpv::LpvModel> {
    let model: StoredModel = serde_json::from_str(body)
        .map_err(|e| ApiError::internal(format!("the stored model cannot be read: {e}")))?;
    Ok(model.lpv(model_id)?)
}

/// A stored LPV model as an LFR (`GET /v1/models/{id}/lfr`).
pub fn lfr(body: &str, model_id: &str) -> ApiResult<crate::contract::lfr::LfrModel> {
    let model: StoredModel = serde_json::from_str(body)
        .map_err(|e| ApiError::internal(format!("the stored model cannot be read: {e}")))?;
    Ok(model.lfr(model_id)?)
}

pub fn state_space(instance: &Instance, model_id: &str) -> Value {
    instance.state_space_json(model_id)
}

pub fn evaluate(instance: &Instance, request: &Value) -> ApiResult<Value> {
    Ok(instance.evaluate_json(request)?)
}

/// The time response of a stored model (`POST /v1/models/{id}/simulate`).
pub fn simulate(model_body: &str, request: &Value) -> ApiResult<Value> {
    use crate::contract::aeroelastic::{parse_simulate_request, run_simulate};
    let model: StoredModel = serde_json::from_str(model_body)
        .map_err(|e| ApiError::internal(format!("the stored model cannot be read: {e}")))?;
    let request = parse_simulate_request(request)?;
    Ok(run_simulate(&model, &request)?)
}

/// What a job needs on its thread.
pub struct JobInput {
    pub job_id: String,
    pub kind: JobKind,
    pub input: StoreInput,
    /// the dataset as posted, or the serialized model
    pub input_body: String,
    pub request_options: Value,
    pub resolved_options: Value,
    /// jobs.memory_limit_bytes
    pub memory_limit: u64,
    /// the job's tenant and token, which the model it builds belongs to
    pub owner: Owner,
}

fn job_error(title: &str, detail: impl Into<String>) -> JobError {
    JobError::new(title, detail)
}

/// A job's error from the problem it failed with, its field errors included.
fn job_problem(problem: Problem) -> JobError {
    JobError {
        title: problem.title,
        detail: problem.detail,
        fields: problem
            .errors
            .into_iter()
            .map(|e| (e.field, e.message))
            .collect(),
    }
}

/// The body of a job's thread: the contract validates the stored input again and runs the
/// engine's entry point for the kind; a model becomes the model's row, an analysis the job's
/// result document.
pub fn run_job(input: &JobInput, monitor: &JobMonitor) -> Result<JobOutcome, JobError> {
    monitor.hooks.before_job(&input.input_body);
    let data = match &input.input {
        StoreInput::Dataset(_) => JobData::Dataset(&input.input_body),
        StoreInput::Model(_) => JobData::Model(&input.input_body),
    };
    let product = jobs::run_job(
        input.kind,
        data,
        &input.request_options,
        input.memory_limit,
        monitor,
    )
    .map_err(job_problem)?;
    let model = match product {
        JobProduct::Model(model) => model,
        JobProduct::Analysis(result) => {
            let result = serde_json::to_string(&result).map_err(|e| {
                job_error("internal error", format!("cannot write the result: {e}"))
            })?;
            return Ok(JobOutcome::Analysed { result });
        }
    };
    let mut source = json!({
        "job_id": input.job_id,
        "options": input.resolved_options,
    });
    match &input.input {
        StoreInput::Dataset(id) => source["dataset_id"] = json!(id),
        StoreInput::Model(id) => source["model_id"] = json!(id),
    }
    let id = uuid::Uuid::new_v4().to_string();
    let (model, body) = model_record(&id, &model, Some(source), Utc::now(), &input.owner)
        .map_err(|e| job_error("internal error", e))?;
    Ok(JobOutcome::Succeeded { model, body })
}

/// A plot of a stored model (`crate::plots`), with the dataset it was realized from when
/// that still exists.
pub fn plot(
    kind: crate::plots::PlotKind,
    model_body: &str,
    dataset_body: Option<&str>,
    no_data: String,
    options: &crate::plots::PlotOptions,
) -> ApiResult<String> {
    let model: StoredModel = serde_json::from_str(model_body)
        .map_err(|e| ApiError::internal(format!("the stored model cannot be read: {e}")))?;
    let dataset = dataset_body
        .map(|b| parse_dataset(b.as_bytes(), DatasetLimits::default()))
        .transpose()?;
    let subject = crate::plots::Subject {
        model: &model,
        data: dataset.as_ref().map(|d| &d.data),
        no_data,
    };
    Ok(crate::plots::render(kind, &subject, options)?)
}
