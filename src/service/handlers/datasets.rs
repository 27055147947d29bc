//! `/v1/datasets`: create (validated completely), list, get, get as posted, delete.

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;

use crate::contract::dataset::DatasetInput;
use crate::contract::dataset::DatasetLimits;
use crate::contract::op4_dataset::{op4_request_from_query, OP4_CONTENT_TYPE};
use crate::service::app::AppState;
use crate::service::auth::{quota, Caller};
use crate::service::engine;
use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::{DatasetBody, PathId, QueryPairs};
use crate::service::handlers::{finish_page, page_request, with_location};
use crate::service::schema::{DatasetPage, DatasetSummary, Problem};
use crate::service::store::{Cursor, DeleteOutcome};

#[utoipa::path(
    post, path = "/v1/datasets", operation_id = "create_dataset", tag = "datasets",
    summary = "Store a dataset after validating it completely",
    description = "A JSON dataset (application/json), or an ASCII NASTRAN OUTPUT4 file \
        (application/x-nastran-op4) holding the generalized aerodynamic matrix as an aeroelastic \
        solution writes it, in either layout: one matrix of n_h rows and n_h · N columns, block j \
        being Q(i·k_j) for the j-th (Mach, k) pair in the order of the MKAERO cards (Mach-major; \
        the query gives `k` and `mach`), or MSC NASTRAN's own, one n_h × n_h record per \
        (Mach, k), all of the same name, in the order of the MKAERO1 cards (the query gives the \
        cards as `mkaero`). The dataset is stored in reduced frequency, as the JSON that \
        GET /v1/datasets/{id}/data returns.",
    params(
        ("matrix" = Option<String>, Query, description = "OP4 body only (required): the name of the matrix in the file, e.g. QHH"),
        ("k" = Option<String>, Query, description = "OP4 body in the one-matrix layout (required there): the reduced frequencies of the blocks, comma-separated, strictly increasing, e.g. 0.001,0.01,0.1"),
        ("mach" = Option<String>, Query, description = "OP4 body only: the Mach numbers of the blocks, comma-separated; two or more make a parametric dataset (blocks Mach-major)"),
        ("mkaero" = Option<String>, Query, description = "OP4 body in NASTRAN's layout of one record per (Mach, k), instead of k and mach: the MKAERO1 cards in file order as JSON (URL-encoded), each card's records being its Mach numbers × its reduced frequencies, Mach-major, e.g. [{\"mach\": [0.5, 0.8], \"k\": [0.1, 0.3]}]. Every Mach number needs the same reduced frequencies (over all cards)."),
        ("name" = Option<String>, Query, description = "OP4 body only: the dataset's name (default: the matrix's)"),
    ),
    request_body(content(
        (DatasetInput = "application/json"),
        (String = "application/x-nastran-op4", example = "       6       3       2       4QHH     1P,3E23.16\n       1       1       6\n ..."),
    )),
    responses(
        (status = 201, description = "stored", body = DatasetSummary,
         headers(("Location" = String, description = "/v1/datasets/{id}"))),
        (status = 400, description = "malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "neither application/json nor application/x-nastran-op4", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "invalid; every error with its field path (for an OP4 body: the query parameter, or `body` with the OP4 line and why)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create(
    State(state): State<AppState>,
    Caller(caller): Caller,
    query: QueryPairs,
    body: DatasetBody,
) -> ApiResult<Response> {
    quota::check(&state, &caller.tenant, body.len() as u64).await?;
    let owner = caller.owner();
    let id = uuid::Uuid::new_v4().to_string();
    let now = chrono::Utc::now();
    let limits = DatasetLimits {
        max_points: state.config.limits.max_points_per_dataset,
    };
    let (record, text) = match body {
        DatasetBody::Json(body) => {
            if let Some((name, _)) = query
                .0
                .iter()
                .find(|(n, _)| OP4_PARAMETERS.contains(&n.as_str()))
            {
                return Err(ApiError::invalid(
                    name,
                    format!("only with Content-Type {OP4_CONTENT_TYPE} (an OP4 body)"),
                ));
            }
            // Large bodies are parsed a few at a time, so that memory follows the limit, not
            // the number of clients.
            let _permit = state.parsing.acquire_for(body.len()).await?;
            state
                .compute
                .run(move || engine::dataset_record(&id, &body, limits, now, &owner))
                .await?
        }
        DatasetBody::Op4(body) => {
            query.only(&OP4_PARAMETERS)?;
            let request = op4_request_from_query(|name| query.get(name))?;
            let _permit = state.parsing.acquire_for(body.len()).await?;
            state
                .compute
                .run(move || engine::op4_dataset_record(&id, &body, &request, limits, now, &owner))
                .await?
        }
    };
    state.store.insert_dataset(&record, &text).await?;
    let location = format!("/v1/datasets/{}", record.id);
    Ok(with_location(
        StatusCode::CREATED,
        &location,
        DatasetSummary::from(&record),
    ))
}

/// The query parameters of an OP4 body.
const OP4_PARAMETERS: [&str; 5] = ["matrix", "k", "mach", "mkaero", "name"];

#[utoipa::path(
    get, path = "/v1/datasets", operation_id = "list_datasets", tag = "datasets",
    summary = "List dataset summaries, newest first",
    params(
        ("limit" = Option<u32>, Query, minimum = 1, maximum = 500, description = "1 to 500, default 50"),
        ("cursor" = Option<String>, Query, description = "next_cursor of the previous page"),
    ),
    responses(
        (status = 200, body = DatasetPage),
        (status = 422, description = "bad limit or cursor", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list(
    State(state): State<AppState>,
    Caller(caller): Caller,
    query: QueryPairs,
) -> ApiResult<Json<DatasetPage>> {
    query.only(&["limit", "cursor"])?;
    let (page, limit) = page_request(&query)?;
    let records = state.store.list_datasets(&caller.tenant, &page).await?;
    let (records, next_cursor) = finish_page(records, limit, |d| Cursor {
        created_at: d.created_at,
        id: d.id.clone(),
    });
    let items = records.iter().map(DatasetSummary::from).collect();
    Ok(Json(DatasetPage { items, next_cursor }))
}

#[utoipa::path(
    get, path = "/v1/datasets/{id}", operation_id = "get_dataset", tag = "datasets",
    summary = "A dataset's summary",
    params(("id" = String, Path, description = "dataset id")),
    responses(
        (status = 200, body = DatasetSummary),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Json<DatasetSummary>> {
    query.only(&[])?;
    let record = state
        .store
        .get_dataset(&caller.tenant, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("dataset", &id))?;
    Ok(Json(DatasetSummary::from(&record)))
}

#[utoipa::path(
    get, path = "/v1/datasets/{id}/data", operation_id = "get_dataset_data", tag = "datasets",
    summary = "The dataset exactly as posted",
    params(("id" = String, Path, description = "dataset id")),
    responses(
        (status = 200, body = DatasetInput),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn data(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Response> {
    query.only(&[])?;
    let body = state
        .store
        .get_dataset_body(&caller.tenant, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("dataset", &id))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
}

#[utoipa::path(
    delete, path = "/v1/datasets/{id}", operation_id = "delete_dataset", tag = "datasets",
    summary = "Delete a dataset no queued or running job uses",
    params(("id" = String, Path, description = "dataset id")),
    responses(
        (status = 204, description = "deleted"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "a queued or running job uses it", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<StatusCode> {
    query.only(&[])?;
    let outcome = state
        .store
        .delete_dataset(&caller.tenant, &id, caller.only_owner())
        .await?;
    match outcome {
        DeleteOutcome::Deleted => Ok(StatusCode::NO_CONTENT),
        DeleteOutcome::NotFound => Err(ApiError::not_found("dataset", &id)),
        DeleteOutcome::NotOwner => Err(ApiError::not_owner("dataset", &id)),
        DeleteOutcome::InUse => Err(ApiError::conflict(format!(
            "dataset {id} is used by a queued or running job; cancel it or wait for it to finish"
        ))),
    }
}
