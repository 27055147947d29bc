//! `/v1/jobs`: queue a job (202), list, get, cancel.

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use axum::Json;
use serde_json::Value;

use crate::contract::aeroelastic::DatasetFacts;
use crate::contract::imposed_flutter;
use crate::contract::job_request::{parse_job_request, JobInputId, JobRequest};
use crate::contract::jobs::{self, InputFacts, JobKind};
use crate::contract::options::ImposedFlutterRoots;
use crate::contract::reduce::ModelFacts;
use crate::numerics::jobs::realize::DataShape;
use crate::service::app::AppState;
use crate::service::auth::{quota, Caller, Principal};
use crate::service::engine;
use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::{JsonBytes, PathId, QueryPairs};
use crate::service::handlers::{finish_page, page_request, with_location};
use crate::service::schema::{Job, JobPage, JobState, Problem};
use crate::service::store::{
    CancelOutcome, Cursor, EnqueueLimits, EnqueueOutcome, JobInput, JobRecord, JobStatus, NewJob,
};

#[utoipa::path(
    post, path = "/v1/jobs", operation_id = "create_job", tag = "jobs",
    summary = "Queue a job; the work runs on the worker pool",
    request_body(content = JobRequest, content_type = "application/json"),
    responses(
        (status = 202, description = "queued", body = Job,
         headers(("Location" = String, description = "/v1/jobs/{id}"))),
        (status = 400, description = "malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "unknown dataset_id or model_id (or `options.imposed_poles.flutter_job_id`)", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "not application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "invalid request or options (unknown names included), options that do not fit the input (e.g. `mach` for a non-parametric model, a discrete-time model to reduce or discretize, too few `points` for a discretize `states`, an `imposed_poles.flutter_job_id` of a flutter job that has not succeeded or has no result, a `velocity` outside its analysed ones, a `mach` or `density` that no case of it has or that is needed to pick one of its cases, the flutter form on a parametric dataset, a `from_flutter` sent)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "queue full", body = Problem, content_type = "application/problem+json",
         headers(("Retry-After" = u64, description = "seconds"))),
    )
)]
pub async fn create(
    State(state): State<AppState>,
    Caller(caller): Caller,
    query: QueryPairs,
    JsonBytes(body): JsonBytes,
) -> ApiResult<Response> {
    query.only(&[])?;
    let request = crate::service::handlers::parse_body(&state, body).await?;
    let fields = request
        .as_object()
        .ok_or_else(|| ApiError::invalid("", "the body must be a JSON object"))?;
    let parsed = parse_job_request(fields)?;
    let kind = parsed.kind;
    let input = match parsed.input {
        JobInputId::Dataset(id) => JobInput::Dataset(id),
        JobInputId::Model(id) => JobInput::Model(id),
    };
    let facts = input_facts(&state, &caller.tenant, &input).await?;
    // the job's model will be stored in the tenant: refused while it is at its quota
    quota::check(&state, &caller.tenant, 0).await?;
    let (options, origin) =
        flutter_poles(&state, &caller.tenant, kind, parsed.options, &facts).await?;
    let options = options.as_ref();
    let (request_options, resolved_options) =
        engine::job_options(kind, options, &facts, state.config.jobs.memory_limit_bytes)?;
    let resolved_options = match origin {
        Some(origin) => imposed_flutter::record_origin(&resolved_options, origin)?,
        None => resolved_options,
    };
    check_matrices(&state, &caller.tenant, kind, &input, options).await?;
    let job = NewJob {
        id: uuid::Uuid::new_v4().to_string(),
        kind: kind.as_str().into(),
        input,
        request_options,
        resolved_options,
        created_at: chrono::Utc::now(),
        tenant: caller.tenant.clone(),
        owner: caller.name.clone(),
    };
    let queue_length = state.config.jobs.queue_length;
    let limits = EnqueueLimits {
        queue_length,
        owner_active: caller.max_active_jobs,
    };
    match state.store.enqueue_job(&job, limits).await? {
        EnqueueOutcome::Queued => {}
        EnqueueOutcome::OwnerLimit => return Err(owner_limit(&state, &caller)),
        EnqueueOutcome::QueueFull => {
            return Err(ApiError::too_many(
                format!("the job queue is full ({queue_length} queued); retry later"),
                state.config.jobs.retry_after_seconds,
            ))
        }
        EnqueueOutcome::InputMissing => return Err(unknown_input(&job.input)),
    }
    state.jobs.job_queued();
    let location = format!("/v1/jobs/{}", job.id);
    Ok(with_location(
        StatusCode::ACCEPTED,
        &location,
        Job::from(&queued(job)),
    ))
}

/// What the model's matrices say the job cannot do (e.g. an exact hold of a model with a
/// polynomial part): checked on the compute pool from the stored body, only for the options
/// that need it, so that the job is refused now instead of failing in the queue.
async fn check_matrices(
    state: &AppState,
    tenant: &str,
    kind: JobKind,
    input: &JobInput,
    options: Option<&Value>,
) -> ApiResult<()> {
    let JobInput::Model(id) = input else {
        return Ok(());
    };
    if !jobs::needs_matrices(kind, options) {
        return Ok(());
    }
    let body = state.store.get_model_body(tenant, id).await?;
    let body = body.ok_or_else(|| unknown_input(input))?;
    let options = options.cloned();
    state
        .compute
        .run(move || {
            Ok(jobs::check_job_against_matrices(
                kind,
                options.as_ref(),
                &body,
            )?)
        })
        .await
}

fn owner_limit(state: &AppState, caller: &Principal) -> ApiError {
    ApiError::too_many(
        format!(
            "token {:?} has {} jobs queued or running, its limit (auth.max_active_jobs); \
             retry when one finished",
            caller.name,
            caller.max_active_jobs.unwrap_or_default()
        ),
        state.config.jobs.retry_after_seconds,
    )
}

/// What the options are checked against: the kind of dataset or model the job reads, looked
/// up in the caller's tenant only (another tenant's id is as unknown as a missing one).
async fn input_facts(state: &AppState, tenant: &str, input: &JobInput) -> ApiResult<InputFacts> {
    match input {
        JobInput::Dataset(id) => {
            let dataset = state.store.get_dataset(tenant, id).await?;
            let dataset = dataset.ok_or_else(|| unknown_input(input))?;
            Ok(InputFacts::Dataset {
                shape: DataShape {
                    n_frequencies: dataset.n_frequencies as usize,
                    n_outputs: dataset.n_outputs as usize,
                    n_inputs: dataset.n_inputs as usize,
                    n_mach: dataset.mach.as_ref().map_or(1, Vec::len),
                },
                facts: DatasetFacts {
                    frequency_unit: dataset.frequency_unit,
                    n_outputs: dataset.n_outputs as usize,
                    n_inputs: dataset.n_inputs as usize,
                    mach: dataset.mach,
                },
            })
        }
        JobInput::Model(id) => {
            let model = state.store.get_model(tenant, id).await?;
            let model = model.ok_or_else(|| unknown_input(input))?;
            Ok(InputFacts::Model(ModelFacts {
                parametric: model.kind == "parametric",
                time: model.time,
                order: model.order as usize,
                mach_range: model.mach_range,
                frequency_unit: model.frequency_unit,
                n_outputs: model.n_outputs as usize,
                n_inputs: model.n_inputs as usize,
            }))
        }
    }
}

/// A realize job imposing a flutter job's roots (`imposed_poles.flutter_job_id`): the flutter
/// job is looked up in the caller's tenant now and its roots written into the options, which
/// the job then runs with — it does not read the flutter job again; where they come from is
/// returned for the job's record.
async fn flutter_poles(
    state: &AppState,
    tenant: &str,
    kind: JobKind,
    options: Option<Value>,
    facts: &InputFacts,
) -> ApiResult<(Option<Value>, Option<ImposedFlutterRoots>)> {
    let (JobKind::Realize, InputFacts::Dataset { facts: dataset, .. }) = (kind, facts) else {
        return Ok((options, None));
    };
    let Some(request) = imposed_flutter::flutter_poles_request(options.as_ref())? else {
        return Ok((options, None));
    };
    imposed_flutter::check_not_parametric(dataset.mach.as_deref(), request.mach)?;
    let id = &request.job_id;
    let job = state.store.get_job(tenant, id).await?;
    let job = job.ok_or_else(|| unknown_flutter_job(id))?;
    let refuse = |why: String| ApiError::invalid(imposed_flutter::FIELD, why);
    if job.kind != JobKind::Flutter.as_str() {
        return Err(refuse(format!(
            "job {id} is a {} job: the roots come from a flutter job",
            job.kind
        )));
    }
    if job.status != JobStatus::Succeeded {
        return Err(refuse(format!(
            "flutter job {id} is {}: its roots can be imposed once it succeeded",
            job.status.as_str()
        )));
    }
    let text = match job.has_result {
        true => state.store.get_job_result(tenant, id).await?,
        false => None,
    };
    let text = text.ok_or_else(|| {
        refuse(format!(
            "flutter job {id} has no result document (it was deleted): run the analysis again"
        ))
    })?;
    let source = imposed_flutter::FlutterSource {
        result: &text,
        options: &job.resolved_options,
    };
    let body = options.unwrap_or_default();
    let (resolved, origin) =
        imposed_flutter::resolve_flutter_poles(&body, &request, &source, &dataset.frequency_unit)?;
    Ok((Some(resolved), Some(origin)))
}

/// As an unknown dataset or model: another tenant's job is as unknown as a missing one.
fn unknown_flutter_job(id: &str) -> ApiError {
    let mut e = ApiError::not_found("flutter job", id);
    e.problem.errors.push(crate::contract::FieldError {
        field: imposed_flutter::FIELD.into(),
        message: "no flutter job with this id".into(),
    });
    e
}

fn unknown_input(input: &JobInput) -> ApiError {
    let (what, field, id) = match input {
        JobInput::Dataset(id) => ("dataset", "dataset_id", id),
        JobInput::Model(id) => ("model", "model_id", id),
    };
    let mut e = ApiError::not_found(what, id);
    e.problem.errors.push(crate::contract::FieldError {
        field: field.into(),
        message: format!("no {what} with this id"),
    });
    e
}

fn queued(job: NewJob) -> JobRecord {
    JobRecord {
        id: job.id,
        kind: job.kind,
        dataset_id: job.input.dataset_id().map(str::to_string),
        input_model_id: job.input.model_id().map(str::to_string),
        status: JobStatus::Queued,
        progress: 0.0,
        stage: None,
        request_options: job.request_options,
        resolved_options: job.resolved_options,
        error: None,
        model_id: None,
        has_result: false,
        attempts: 0,
        cancel_requested: false,
        created_at: job.created_at,
        started_at: None,
        finished_at: None,
        tenant: job.tenant,
        owner: job.owner,
    }
}

#[utoipa::path(
    get, path = "/v1/jobs", operation_id = "list_jobs", tag = "jobs",
    summary = "List jobs, newest first",
    params(
        ("status" = Option<JobState>, Query, description = "only jobs in this state"),
        ("limit" = Option<u32>, Query, minimum = 1, maximum = 500, description = "1 to 500, default 50"),
        ("cursor" = Option<String>, Query, description = "next_cursor of the previous page"),
    ),
    responses(
        (status = 200, body = JobPage),
        (status = 422, description = "bad status, limit or cursor", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list(
    State(state): State<AppState>,
    Caller(caller): Caller,
    query: QueryPairs,
) -> ApiResult<Json<JobPage>> {
    query.only(&["status", "limit", "cursor"])?;
    let status = match query.get("status") {
        None => None,
        Some(text) => Some(JobStatus::parse(text).ok_or_else(|| {
            ApiError::invalid(
                "status",
                "one of queued, running, succeeded, failed, cancelled",
            )
        })?),
    };
    let (page, limit) = page_request(&query)?;
    // a token lists the jobs it queued; an admin token every job of the tenant
    let records = state
        .store
        .list_jobs(&caller.tenant, caller.only_owner(), status, &page)
        .await?;
    let (records, next_cursor) = finish_page(records, limit, |j| Cursor {
        created_at: j.created_at,
        id: j.id.clone(),
    });
    let items = records.iter().map(Job::from).collect();
    Ok(Json(JobPage { items, next_cursor }))
}

#[utoipa::path(
    get, path = "/v1/jobs/{id}", operation_id = "get_job", tag = "jobs",
    summary = "A job: status, progress, result or error",
    params(("id" = String, Path, description = "job id")),
    responses(
        (status = 200, body = Job),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Json<Job>> {
    query.only(&[])?;
    let job = state
        .store
        .get_job(&caller.tenant, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", &id))?;
    Ok(Json(Job::from(&job)))
}

#[utoipa::path(
    delete, path = "/v1/jobs/{id}", operation_id = "cancel_job", tag = "jobs",
    summary = "Cancel a queued job (at once) or a running one (at its next checkpoint)",
    params(("id" = String, Path, description = "job id")),
    responses(
        (status = 200, description = "the job was queued and is cancelled", body = Job),
        (status = 202, description = "the job is running; it ends cancelled at its next checkpoint", body = Job),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "the job already finished", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<(StatusCode, Json<Job>)> {
    query.only(&[])?;
    let outcome = state
        .store
        .cancel_job(&caller.tenant, &id, caller.only_owner(), chrono::Utc::now())
        .await?;
    match outcome {
        CancelOutcome::Cancelled(job) => Ok((StatusCode::OK, Json(Job::from(&job)))),
        CancelOutcome::Requested(job) => {
            state.jobs.cancel_local(&id);
            Ok((StatusCode::ACCEPTED, Json(Job::from(&job))))
        }
        CancelOutcome::Finished(job) => Err(ApiError::conflict(format!(
            "job {id} already finished ({})",
            job.status.as_str()
        ))),
        CancelOutcome::NotFound => Err(ApiError::not_found("job", &id)),
        CancelOutcome::NotOwner => Err(ApiError::not_owner("job", &id)),
    }
}
