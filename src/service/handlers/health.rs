//! Liveness, readiness, metrics and the API document.

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::Json;

use crate::service::app::AppState;
use crate::service::error::ApiError;
use crate::service::metrics::Snapshot;
use crate::service::schema::{Health, HealthStatus, Problem};

#[utoipa::path(
    get, path = "/healthz", tag = "service",
    summary = "Liveness: 200 while the process runs",
    responses((status = 200, body = Health))
)]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: HealthStatus::Ok,
    })
}

#[utoipa::path(
    get, path = "/readyz", tag = "service",
    summary = "Readiness: the store is reachable and the worker pool runs",
    responses(
        (status = 200, body = Health),
        (status = 503, description = "not ready", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    let not_ready = |detail: String| {
        let mut e = ApiError::new(StatusCode::SERVICE_UNAVAILABLE, detail);
        e.retry_after = Some(1);
        e
    };
    if let Err(e) = state.store.ping().await {
        return Err(not_ready(format!("the store is not reachable: {e}")));
    }
    if !state.jobs.is_running() {
        return Err(not_ready(
            "the worker pool is not running (starting or shutting down)".into(),
        ));
    }
    Ok(Json(Health {
        status: HealthStatus::Ready,
    }))
}

#[utoipa::path(
    get, path = "/metrics", tag = "service",
    summary = "Prometheus text format: requests, latencies, jobs, queue depth, workers, cache",
    responses((status = 200, description = "Prometheus text exposition format 0.0.4", body = String, content_type = "text/plain"))
)]
pub async fn metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
    let jobs = state.store.job_counts().await?;
    let text = state.metrics.render(&Snapshot {
        instance: state.jobs.instance().to_string(),
        jobs,
        workers: state.jobs.workers(),
        busy_workers: state.jobs.busy(),
        cache_hits: state.cache.hits(),
        cache_misses: state.cache.misses(),
        cache_entries: state.cache.len(),
        cache_bytes: state.cache.bytes(),
        compute_threads: state.compute.threads(),
        compute_pending: state.compute.pending(),
        compute_running: state.compute.running(),
    });
    let content_type = "text/plain; version=0.0.4; charset=utf-8";
    Ok(([(header::CONTENT_TYPE, content_type)], text).into_response())
}

#[utoipa::path(
    get, path = "/openapi.json", tag = "service",
    summary = "This OpenAPI 3.1 document",
    responses((status = 200, description = "the document", body = Object))
)]
pub async fn openapi(State(state): State<AppState>) -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        state.openapi.as_ref().clone(),
    )
        .into_response()
}

#[utoipa::path(
    get, path = "/docs", tag = "service",
    summary = "Interactive documentation rendered from /openapi.json (no external assets)",
    responses((status = 200, description = "an HTML page", body = String, content_type = "text/html"))
)]
pub async fn docs() -> Response {
    (
        [(
            header::CONTENT_SECURITY_POLICY,
            crate::service::docs::content_security_policy(),
        )],
        Html(crate::service::docs::PAGE),
    )
        .into_response()
}
