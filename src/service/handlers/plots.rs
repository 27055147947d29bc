//! `GET /v1/models/{id}/plots/{kind}.svg`: a picture of a model (`crate::plots`), drawn on
//! the blocking pool from the stored model and, when the model was realized from a dataset
//! that still exists, that dataset.

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::Value;

use crate::plots::{self, PlotKind};
use crate::service::app::AppState;
use crate::service::auth::Caller;
use crate::service::engine;
use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::QueryPairs;
use crate::service::handlers::models::{self, BinaryFile};
use crate::service::schema::Problem;

pub const SVG: &str = "image/svg+xml";

#[utoipa::path(
    get, path = "/v1/models/{id}/plots/{kind}.svg", operation_id = "get_model_plot", tag = "models",
    summary = "A picture of the model (SVG)",
    description = "`bode`: gain (dB) and phase (deg) per output-input pair over frequency, with the \
        data's samples as dots when the model was realized from a dataset that still exists; \
        `sigma`: singular values of H over frequency (dB); `poles`: pole map with the stability \
        boundary (imaginary axis, or unit circle for a discrete-time model); `singular-values`: \
        the normalized Loewner singular values σᵢ/σ₁ with the chosen order marked (models \
        realized from data); `error`: ‖Ĥ − H‖_F/‖H‖_F at the data's frequencies (models whose \
        dataset still exists); `mach-sweep` (parametric models): one entry's gain over \
        frequency at several Mach numbers. Frequencies are in the model's unit (rad/s, Hz or \
        reduced frequency k); a discrete-time model is drawn up to π/h.",
    params(
        ("id" = String, Path, description = "model id"),
        ("kind" = PlotKind, Path, description = "the picture (the path ends in .svg)"),
        ("mach" = Option<String>, Query, description = "parametric models: the Mach number (required for bode, sigma, poles); for mach-sweep and error a comma-separated list (default: five values over mach_range; every Mach of the data)"),
        ("frequencies" = Option<String>, Query, description = "lo,hi: the frequency range in the model's unit, 0 < lo < hi (at most π/h for a discrete-time model); default: the data's range, else a decade beyond the poles (bode, sigma, error, mach-sweep)"),
        ("channels" = Option<String>, Query, description = "bode: output-input pairs counted from 1, e.g. 1-2,3-1 (default: every pair, at most 16)"),
        ("entry" = Option<String>, Query, description = "mach-sweep: the output-input pair, e.g. 2-1 (default 1-1)"),
    ),
    responses(
        (status = 200, description = "the picture", body = BinaryFile, content_type = "image/svg+xml"),
        (status = 404, description = "unknown model id or plot kind", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "an option the kind does not take or a bad value (named in `errors`), or a kind the model cannot have (`kind`: mach-sweep of a non-parametric model, singular-values without stored singular values, error without data)", body = Problem, content_type = "application/problem+json"),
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
        .and_then(PlotKind::parse)
        .ok_or_else(|| {
            let known: Vec<String> = plots::KINDS
                .iter()
                .map(|k| format!("{}.svg", k.as_str()))
                .collect();
            ApiError::new(
                StatusCode::NOT_FOUND,
                format!("no plot {file:?}; the plots are {}", known.join(", ")),
            )
        })?;
    let options = plots::parse_options(kind, &query.0)?;
    let record = state
        .store
        .get_model(&caller.tenant, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("model", &id))?;
    let body = models::model_body(&state, &caller.tenant, &id).await?;
    let (dataset, no_data) = dataset_of(&state, &caller.tenant, record.source.as_ref()).await?;
    let svg = state
        .compute
        .run(move || engine::plot(kind, &body, dataset.as_deref(), no_data, &options))
        .await?;
    Ok(([(header::CONTENT_TYPE, SVG)], svg).into_response())
}

/// The dataset a model was realized from, or why there is none.
async fn dataset_of(
    state: &AppState,
    tenant: &str,
    source: Option<&Value>,
) -> ApiResult<(Option<String>, String)> {
    let Some(source) = source else {
        return Ok((
            None,
            "the model was imported, not realized from data".into(),
        ));
    };
    if let Some(id) = source.get("dataset_id").and_then(Value::as_str) {
        return Ok(match state.store.get_dataset_body(tenant, id).await? {
            Some(body) => (Some(body), String::new()),
            None => (None, format!("its dataset {id} has been deleted")),
        });
    }
    let parent = source
        .get("model_id")
        .and_then(Value::as_str)
        .unwrap_or("?");
    Ok((
        None,
        format!("the model was made by a job from model {parent}, not realized from data"),
    ))
}
