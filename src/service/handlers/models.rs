//! `/v1/models`: import, list, get, delete, and the realization and response of a model at
//! a Mach number (through the instance cache).

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::Value;

use crate::contract::aeroelastic_options::{SimulateRequest, SimulateResponse};
use crate::contract::import::ModelImport;
use crate::contract::instance::{EvaluateRequest, EvaluateResponse, StateSpace};
use crate::contract::lfr::LfrModel;
use crate::contract::lpv::LpvModel;
use crate::contract::names::Form;
use crate::contract::state_space_export::{export_file_name, export_state_space, ExportFormat};
use crate::service::app::AppState;
use crate::service::auth::{quota, Caller};
use crate::service::cache::InstanceKey;
use crate::service::engine::{self, Instance};
use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::{JsonBytes, PathId, QueryPairs};
use crate::service::handlers::{finish_page, page_request, with_location};
use crate::service::schema::{ModelPage, ModelSummary, Problem};
use crate::service::store::{Cursor, DeleteOutcome};

#[utoipa::path(
    post, path = "/v1/models", operation_id = "import_model", tag = "models",
    summary = "Import a state-space model",
    request_body(content = ModelImport, content_type = "application/json"),
    responses(
        (status = 201, description = "stored", body = ModelSummary,
         headers(("Location" = String, description = "/v1/models/{id}"))),
        (status = 400, description = "malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "not application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "invalid model", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn import(
    State(state): State<AppState>,
    Caller(caller): Caller,
    JsonBytes(body): JsonBytes,
) -> ApiResult<Response> {
    quota::check(&state, &caller.tenant, body.len() as u64).await?;
    let id = uuid::Uuid::new_v4().to_string();
    let now = chrono::Utc::now();
    let owner = caller.owner();
    let (record, text) = state
        .compute
        .run(move || engine::import_model(&id, &body, now, &owner))
        .await?;
    state.store.insert_model(&record, &text).await?;
    let location = format!("/v1/models/{}", record.id);
    Ok(with_location(
        StatusCode::CREATED,
        &location,
        ModelSummary::from(&record),
    ))
}

#[utoipa::path(
    get, path = "/v1/models", operation_id = "list_models", tag = "models",
    summary = "List model summaries, newest first",
    params(
        ("limit" = Option<u32>, Query, minimum = 1, maximum = 500, description = "1 to 500, default 50"),
        ("cursor" = Option<String>, Query, description = "next_cursor of the previous page"),
    ),
    responses(
        (status = 200, body = ModelPage),
        (status = 422, description = "bad limit or cursor", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list(
    State(state): State<AppState>,
    Caller(caller): Caller,
    query: QueryPairs,
) -> ApiResult<Json<ModelPage>> {
    query.only(&["limit", "cursor"])?;
    let (page, limit) = page_request(&query)?;
    let records = state.store.list_models(&caller.tenant, &page).await?;
    let (records, next_cursor) = finish_page(records, limit, |m| Cursor {
        created_at: m.created_at,
        id: m.id.clone(),
    });
    let items = records.iter().map(ModelSummary::from).collect();
    Ok(Json(ModelPage { items, next_cursor }))
}

#[utoipa::path(
    get, path = "/v1/models/{id}", operation_id = "get_model", tag = "models",
    summary = "A model's summary",
    params(("id" = String, Path, description = "model id")),
    responses(
        (status = 200, body = ModelSummary),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Json<ModelSummary>> {
    query.only(&[])?;
    let record = state
        .store
        .get_model(&caller.tenant, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("model", &id))?;
    Ok(Json(ModelSummary::from(&record)))
}

#[utoipa::path(
    delete, path = "/v1/models/{id}", operation_id = "delete_model", tag = "models",
    summary = "Delete a model and its cached instances",
    params(("id" = String, Path, description = "model id")),
    responses(
        (status = 204, description = "deleted"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "a queued or running job reads it", body = Problem, content_type = "application/problem+json"),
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
        .delete_model(&caller.tenant, &id, caller.only_owner())
        .await?;
    match outcome {
        DeleteOutcome::Deleted => {
            // Purged after the delete, and barred from coming back, so no instance outlives it.
            state.cache.remove_model(&id);
            Ok(StatusCode::NO_CONTENT)
        }
        DeleteOutcome::NotFound => Err(ApiError::not_found("model", &id)),
        DeleteOutcome::NotOwner => Err(ApiError::not_owner("model", &id)),
        DeleteOutcome::InUse => Err(ApiError::conflict(format!(
            "model {id} is read by a queued or running job; cancel it or wait for it to finish"
        ))),
    }
}

#[utoipa::path(
    get, path = "/v1/models/{id}/state-space", operation_id = "get_state_space", tag = "models",
    summary = "The realization, at a Mach number for a parametric model",
    description = "The same numbers as files: GET /v1/models/{id}/state-space.mat (MATLAB) and \
        /state-space.npz (NumPy); `format=mat|npz` here is still read, for older scripts.",
    params(
        ("id" = String, Path, description = "model id"),
        ("mach" = Option<f64>, Query, description = "required for a parametric model (within mach_range), forbidden otherwise"),
        ("form" = Option<Form>, Query, description = "default: the form the model was built in"),
    ),
    responses(
        (status = 200, description = "the realization", body = StateSpace, content_type = "application/json"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "mach missing, forbidden or outside mach_range; bad form", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn state_space(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Response> {
    query.only(&["mach", "form", "format"])?;
    let format = ExportFormat::parse(query.get("format"))?;
    let instance = state_space_instance(&state, &caller.tenant, &id, &query).await?;
    let Some(format) = format else {
        // A 2 000-state model's body is tens of megabytes of text: written on the pool. A
        // small one (a number takes about 24 characters of JSON, its f64 8 bytes) is written
        // here, as the hop to the pool would cost more than the writing.
        let json_estimate = instance.engine.state_space.heap_bytes() * 3;
        if json_estimate < state.config.server.inline_json_bytes as u64 {
            return Ok(Json(engine::state_space(&instance, &id)).into_response());
        }
        let body = state
            .compute
            .run(move || json_bytes(&engine::state_space(&instance, &id)))
            .await?;
        return Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response());
    };
    state_space_file(&state, instance, id, format).await
}

#[utoipa::path(
    get, path = "/v1/models/{id}/state-space.mat", operation_id = "get_state_space_mat", tag = "models",
    summary = "The realization as a MATLAB v5 MAT-file",
    description = "The same numbers as the JSON: A, B, C, D, E, D1, D2 (those the model has), Ts \
        (sampling time, 0 in continuous time), InputName and OutputName (cell arrays of char), \
        time, frequency_unit, form, model_id, and mach for a parametric model's instance.",
    params(
        ("id" = String, Path, description = "model id"),
        ("mach" = Option<f64>, Query, description = "required for a parametric model (within mach_range), forbidden otherwise"),
        ("form" = Option<Form>, Query, description = "default: the form the model was built in"),
    ),
    responses(
        (status = 200, description = "the file, with Content-Disposition", body = BinaryFile, content_type = "application/x-matlab-data"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "mach missing, forbidden or outside mach_range; bad form", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn state_space_mat(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Response> {
    query.only(&["mach", "form"])?;
    let instance = state_space_instance(&state, &caller.tenant, &id, &query).await?;
    state_space_file(&state, instance, id, ExportFormat::Mat).await
}

#[utoipa::path(
    get, path = "/v1/models/{id}/state-space.npz", operation_id = "get_state_space_npz", tag = "models",
    summary = "The realization as a NumPy archive",
    description = "The same numbers as the JSON: A, B, C, D, E, D1, D2 (those the model has), Ts \
        (sampling time, 0 in continuous time), InputName and OutputName (arrays of str), time, \
        frequency_unit, form, model_id, and mach for a parametric model's instance.",
    params(
        ("id" = String, Path, description = "model id"),
        ("mach" = Option<f64>, Query, description = "required for a parametric model (within mach_range), forbidden otherwise"),
        ("form" = Option<Form>, Query, description = "default: the form the model was built in"),
    ),
    responses(
        (status = 200, description = "the file, with Content-Disposition", body = BinaryFile, content_type = "application/octet-stream"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "mach missing, forbidden or outside mach_range; bad form", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn state_space_npz(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Response> {
    query.only(&["mach", "form"])?;
    let instance = state_space_instance(&state, &caller.tenant, &id, &query).await?;
    state_space_file(&state, instance, id, ExportFormat::Npz).await
}

/// The instance the state-space endpoints answer with: `mach` and `form` of the query.
async fn state_space_instance(
    state: &AppState,
    tenant: &str,
    id: &str,
    query: &QueryPairs,
) -> ApiResult<Arc<Instance>> {
    let mach = match query.get("mach") {
        None => None,
        Some(text) => Some(parse_mach(text)?),
    };
    let form = match query.get("form") {
        None => None,
        Some(f @ ("descriptor" | "ode")) => Some(f.to_string()),
        Some(_) => {
            return Err(ApiError::invalid(
                "form",
                "must be \"descriptor\" or \"ode\"",
            ))
        }
    };
    instance(state, tenant, id, mach, form).await
}

async fn state_space_file(
    state: &AppState,
    instance: Arc<Instance>,
    id: String,
    format: ExportFormat,
) -> ApiResult<Response> {
    let file_name = export_file_name(&id, instance.engine.mach, format);
    let bytes = state
        .compute
        .run(move || Ok(export_state_space(&instance, &id, format)?))
        .await?;
    Ok((
        [
            (header::CONTENT_TYPE, format.content_type().to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{file_name}\""),
            ),
        ],
        bytes,
    )
        .into_response())
}

#[utoipa::path(
    get, path = "/v1/models/{id}/lpv", operation_id = "get_lpv", tag = "models",
    summary = "The coefficient matrices of an LPV model",
    description = "A realize job with \"parametric\": {\"method\": \"lpv\"} makes a model whose \
        state space at Mach M is Σᵢ Tᵢ(x)·(Aᵢ, Bᵢ, Cᵢ, Dᵢ, D1ᵢ, D2ᵢ), Tᵢ the Chebyshev \
        polynomials and x = (M − centre)/half_width: what GET /v1/models/{id}/state-space?mach=M \
        returns, to rounding.",
    params(("id" = String, Path, description = "model id")),
    responses(
        (status = 200, body = LpvModel),
        (status = 404, description = "unknown id, or a model that is not an LPV model (the detail says what it is)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn lpv(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Json<LpvModel>> {
    query.only(&[])?;
    let body = model_body(&state, &caller.tenant, &id).await?;
    // the stored model is parsed on the pool: its training data are megabytes of JSON
    let coefficients = state.compute.run(move || engine::lpv(&body, &id)).await?;
    Ok(Json(coefficients))
}

#[utoipa::path(
    get, path = "/v1/models/{id}/lfr", operation_id = "get_lfr", tag = "models",
    summary = "An LPV model as a linear fractional representation",
    description = "The system matrix S(x) = [[A, B, 0, 0], [C, D, D1, D2]] of an LPV model \
        (GET /v1/models/{id}/lpv) as M11 + M12·Δ·(I − M22·Δ)⁻¹·M21 with Δ = x·I, \
        x = (M − centre)/half_width: paper 003's generalized Morton method (one chain of \
        blocks of x per power of x, each of the rank of that power's coefficient matrix) or \
        one chain shared by every power, whichever Δ is smaller.",
    params(("id" = String, Path, description = "model id")),
    responses(
        (status = 200, body = LfrModel),
        (status = 404, description = "unknown id, or a model that is not an LPV model (the detail says what it is)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn lfr(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
) -> ApiResult<Json<LfrModel>> {
    query.only(&[])?;
    let body = model_body(&state, &caller.tenant, &id).await?;
    let representation = state.compute.run(move || engine::lfr(&body, &id)).await?;
    Ok(Json(representation))
}

/// A stored model's body, or the 404 naming its id.
pub(crate) async fn model_body(state: &AppState, tenant: &str, id: &str) -> ApiResult<String> {
    state
        .store
        .get_model_body(tenant, id)
        .await?
        .ok_or_else(|| ApiError::not_found("model", id))
}

/// A file's bytes (for the document).
#[derive(utoipa::ToSchema)]
#[schema(value_type = String, format = Binary)]
#[allow(dead_code)]
pub struct BinaryFile(Vec<u8>);

#[utoipa::path(
    post, path = "/v1/models/{id}/evaluate", operation_id = "evaluate_model", tag = "models",
    summary = "The frequency response at given frequencies (at z = e^{iωh} for a discrete-time model)",
    params(("id" = String, Path, description = "model id")),
    request_body(content = EvaluateRequest, content_type = "application/json"),
    responses(
        (status = 200, body = EvaluateResponse),
        (status = 400, description = "malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "not application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "invalid request, too many points, mach rules, unit conversion, a frequency above the Nyquist frequency π/h of a discrete-time model (`frequencies`)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn evaluate(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
    JsonBytes(body): JsonBytes,
) -> ApiResult<Response> {
    query.only(&[])?;
    let request = crate::service::handlers::parse_body(&state, body).await?;
    at_most(
        &request,
        "frequencies",
        "points",
        state.config.server.evaluate_max_points,
        "server.evaluate_max_points",
    )?;
    let mach = match request.get("mach") {
        None | Some(Value::Null) => None,
        Some(Value::Number(n)) => n.as_f64(),
        Some(_) => return Err(ApiError::invalid("mach", "must be a number")),
    };
    let instance = instance(&state, &caller.tenant, &id, mach, None).await?;
    // evaluated and written out on the pool: 100 000 points are megabytes of text
    let body = state
        .compute
        .run(move || json_bytes(&engine::evaluate(&instance, &request)?))
        .await?;
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
}

fn json_bytes(value: &Value) -> ApiResult<Vec<u8>> {
    serde_json::to_vec(value)
        .map_err(|e| ApiError::internal(format!("cannot write the response: {e}")))
}

fn parse_mach(text: &str) -> ApiResult<f64> {
    match text.parse::<f64>() {
        Ok(m) if m.is_finite() => Ok(m),
        _ => Err(ApiError::invalid("mach", "must be a finite number")),
    }
}

/// The model at (mach, form): from the cache, or instantiated on the compute pool and
/// cached; concurrent misses of one key instantiate once (single flight). The key holds the
/// tenant, so an entry filled by one tenant is never a hit for another: a foreign id misses
/// and the store, asked with the caller's tenant, finds nothing.
async fn instance(
    state: &AppState,
    tenant: &str,
    id: &str,
    mach: Option<f64>,
    form: Option<String>,
) -> ApiResult<Arc<Instance>> {
    let key = InstanceKey::new(id, mach, form.as_deref()).for_tenant(tenant);
    if let Some(hit) = state.cache.get(&key) {
        // Another instance may have deleted the model: on a shared store, a hit is served
        // only while the model exists (cache.check_store_on_hit).
        if state.store.is_shared()
            && state.config.cache.check_store_on_hit
            && !state.store.model_exists(tenant, id).await?
        {
            state.cache.remove_model(id);
            return Err(ApiError::not_found("model", id));
        }
        return Ok(hit);
    }
    state
        .flights
        .run(&key, || build_instance(state, &key, mach, form))
        .await
}

async fn build_instance(
    state: &AppState,
    key: &InstanceKey,
    mach: Option<f64>,
    form: Option<String>,
) -> ApiResult<Arc<Instance>> {
    // a flight that landed between this request's miss and its joining left its result here
    if let Some(hit) = state.cache.peek(key) {
        return Ok(hit);
    }
    let body = model_body(state, &key.tenant, &key.model_id).await?;
    let built = state
        .compute
        .run(move || engine::instantiate(&body, mach, form.as_deref()))
        .await?;
    state.metrics.instance_built();
    let built = Arc::new(built);
    state.cache.insert(key.clone(), built.clone());
    Ok(built)
}

#[utoipa::path(
    post, path = "/v1/models/{id}/simulate", operation_id = "simulate_model", tag = "models",
    summary = "The time response to inputs sampled every time_step, linear in between (exact first-order hold of a continuous model; a discrete model's recursion)",
    params(("id" = String, Path, description = "model id")),
    request_body(content = SimulateRequest, content_type = "application/json"),
    responses(
        (status = 200, body = SimulateResponse),
        (status = 400, description = "malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "unknown id", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "not application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "invalid request (`time_step`, `inputs`, `initial_state`, `mach`), more steps than server.simulate_max_steps, a model with a D2 term or a singular descriptor E (`model_id`)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn simulate(
    State(state): State<AppState>,
    Caller(caller): Caller,
    PathId(id): PathId,
    query: QueryPairs,
    JsonBytes(body): JsonBytes,
) -> ApiResult<Response> {
    query.only(&[])?;
    let request = crate::service::handlers::parse_body(&state, body).await?;
    at_most(
        &request,
        "inputs",
        "steps",
        state.config.server.simulate_max_steps,
        "server.simulate_max_steps",
    )?;
    let model_body = model_body(&state, &caller.tenant, &id).await?;
    // parsed, integrated and written out on the pool: 10⁶ steps are tens of megabytes
    let body = state
        .compute
        .run(move || json_bytes(&engine::simulate(&model_body, &request)?))
        .await?;
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
}

/// A request whose list `field` has more than `limit` entries is refused before it is parsed
/// further, naming the field and the setting that bounds it.
fn at_most(request: &Value, field: &str, what: &str, limit: usize, setting: &str) -> ApiResult<()> {
    let count = request
        .get(field)
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    if count > limit {
        return Err(ApiError::invalid(
            field,
            format!("{count} {what}; at most {limit} per request ({setting})"),
        ));
    }
    Ok(())
}
