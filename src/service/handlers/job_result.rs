//! `GET /v1/jobs/{id}/result` and its plots: the analysis a flutter job produced (issue 22
//! item 3), kept with the job; other kinds of job make a model, which `model_id` names.

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::contract::flutter_result::FlutterResult;
use crate::plots::flutter::{self, FlutterPlotKind, FLUTTER_KINDS};
use crate::service::app::AppState;
use crate::service::auth::Caller;
use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::{PathId, QueryPairs};
use crate::service::handlers::models::BinaryFile;
use crate::service::handlers::plots::SVG;
use crate::service::schema::Problem;
use crate::service::store::{DeleteOutcome, JobStatus};

/// The stored document of a job's result, or why there is none (404 in every case: the
/// resource does not exist, yet or at all).
async fn stored_result(state: &AppState, tenant: &str, id: &str) -> ApiResult<String> {
    let job = state
        .store
        .get_job(tenant, id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    if job.has_result {
        if let Some(text) = state.store.get_job_result(tenant, id).await? {
            return Ok(text);
        }
    }
    let why = match (job.status, &job.model_id) {
        (JobStatus::Succeeded, Some(model)) => format!(
            "a {} job makes a model, not an analysis: GET /v1/models/{model}",
            job.kind
        ),
        (JobStatus::Succeeded, None) => format!(
            "the {} job has no result document (a result deleted with DELETE \
             /v1/jobs/{id}/result is not kept)",
            job.kind
        ),
        (JobStatus::Queued | JobStatus::Running, _) => format!(
            "job {id} is {}: its result is here once it succeeded",
            job.status.as_str()
        ),
        (status, _) => format!("job {id} ended {}: it has no result", status.as_str()),
    };
    Err(ApiError::new(StatusCode::NOT_FOUND, why))
}

#[utoipa::path(
    get, path = "/v1/jobs/{id}/result", operation_id = "get_job_result", tag = "jobs",
    summary = "The analysis a flutter job produced",
    description = "The flutter result document: per structural mode the frequency, damping \
        g = 2·Re p/|Im p| (NASTRAN's, positive: unstable), damping ratio and reduced frequency \
        at each velocity, and every flutter and divergence crossing. One (Mach, density) case \
        has its fields at the top, several are listed in `cases`. 404 until the job succeeded, \
        and for jobs that make a model (their `model_id` names it).",
    params(("id" = String, Path, description = "job id")),
    responses(
        (status = 200, body = FlutterResult),
        (status = 404, description = "unknown job, a job that has not succeeded (yet), or one that makes a model", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn result(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Response> {
    query.only(&[])?;
    let text = stored_result(&state, &caller.tenant, &id).await?;
    // served as stored: the document was written by this contract's own type
    Ok(([(header::CONTENT_TYPE, "application/json")], text).into_response())
}

#[utoipa::path(
    delete, path = "/v1/jobs/{id}/result", operation_id = "delete_job_result", tag = "jobs",
    summary = "Drop a flutter job's result document",
    description = "The result counts toward the tenant's storage quota \
        (auth.storage_quota_bytes) until it is deleted; the job's record stays, its result and \
        plots answer 404 afterwards.",
    params(("id" = String, Path, description = "job id")),
    responses(
        (status = 204, description = "deleted"),
        (status = 404, description = "unknown job, one without a result (yet, or any more), or one that makes a model", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_result(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<StatusCode> {
    query.only(&[])?;
    // the same 404s, with their reasons, as reading a result that is not there
    stored_result(&state, &caller.tenant, &id).await?;
    match state
        .store
        .delete_job_result(&caller.tenant, &id, caller.only_owner())
        .await?
    {
        DeleteOutcome::Deleted => Ok(StatusCode::NO_CONTENT),
        DeleteOutcome::NotOwner => Err(ApiError::not_owner("job", &id)),
        DeleteOutcome::NotFound | DeleteOutcome::InUse => {
            Err(ApiError::not_found("job result", &id))
        }
    }
}

#[utoipa::path(
    get, path = "/v1/jobs/{id}/result/plots/{kind}.svg", operation_id = "get_job_result_plot", tag = "jobs",
    summary = "A picture of a flutter result (SVG)",
    description = "`v-g`: damping g over velocity, one curve per structural mode, flutter \
        (black) and divergence (gray) points on g = 0; |g| above 2 (roots near the real axis) \
        is left out. `v-f`: frequency over velocity, same curves and points. \
        `flutter-boundary`: the lowest flutter speed of each case (top) and its frequency \
        (bottom) over Mach (one curve per density), or over density when the cases have one Mach number; `mach` and `density` \
        narrow its cases.",
    params(
        ("id" = String, Path, description = "job id"),
        ("kind" = FlutterPlotKind, Path, description = "the picture (the path ends in .svg)"),
        ("mach" = Option<f64>, Query, description = "the case's Mach number (v-g, v-f: default the first case; flutter-boundary: only the cases at this Mach number)"),
        ("density" = Option<f64>, Query, description = "the case's density (v-g, v-f: default the first case; flutter-boundary: only the cases at this density)"),
    ),
    responses(
        (status = 200, description = "the picture", body = BinaryFile, content_type = "image/svg+xml"),
        (status = 404, description = "unknown job or plot kind, or no result (see GET /v1/jobs/{id}/result)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "an unknown option, or a Mach number or density that is not one of the cases (named in `errors`)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plot(
    State(state): State<AppState>,
    Caller(caller): Caller,
    path: Result<Path<(String, String)>, PathRejection>,
    query: QueryPairs,
) -> ApiResult<Response> {
    let Path((id, file)) =
        path.map_err(|r| ApiError::new(StatusCode::BAD_REQUEST, r.body_text()))?;
    let kind = file
        .strip_suffix(".svg")
        .and_then(FlutterPlotKind::parse)
        .ok_or_else(|| {
            let known: Vec<String> = FLUTTER_KINDS
                .iter()
                .map(|k| format!("{}.svg", k.as_str()))
                .collect();
            ApiError::new(
                StatusCode::NOT_FOUND,
                format!("no plot {file:?}; the plots are {}", known.join(", ")),
            )
        })?;
    let selection = flutter::parse_selection(kind, &query.0)?;
    let text = stored_result(&state, &caller.tenant, &id).await?;
    let svg = state
        .compute
        .run(move || {
            let result: FlutterResult = serde_json::from_str(&text).map_err(|e| {
                ApiError::internal(format!("the stored result cannot be read: {e}"))
            })?;
            Ok(flutter::render_flutter(kind, &result, &selection)?)
        })
        .await?;
    Ok(([(header::CONTENT_TYPE, SVG)], svg).into_response())
}
