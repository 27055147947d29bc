//! The router: routes, shared state, and the layers every request passes (request-id
//! sanitising and assignment, tracing span, panic guard, metrics, Host allow-list, target and
//! header sizes, request timeout, body timeout and limit, authentication; nosniff on every
//! response).

use std::sync::Arc;

use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderName, Request, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::set_header::SetResponseHeaderLayer;
use tower_http::timeout::RequestBodyTimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};

use crate::config::Config;
use crate::service::cache::{Cache, InstanceKey};
use crate::service::engine::Instance;
use crate::service::error::ApiError;
use crate::service::guards::host::AllowedHosts;
use crate::service::guards::{self, NOSNIFF};
use crate::service::handlers::{datasets, health, job_result, jobs, models, plots, structures};
use crate::service::jobs::JobSystem;
use crate::service::metrics::{self, Metrics};
use crate::service::single_flight::SingleFlight;
use crate::service::store::Store;

pub const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// What every handler and layer reads, behind one `Arc`: axum clones the state for every
/// request and every `from_fn_with_state` layer, and cloning (then dropping) a dozen shared
/// counters per clone cost a third of a cached request's time (measured with perf).
#[derive(Clone)]
pub struct AppState(Arc<Shared>);

impl AppState {
    pub fn new(shared: Shared) -> AppState {
        AppState(Arc::new(shared))
    }
}

impl std::ops::Deref for AppState {
    type Target = Shared;

    fn deref(&self) -> &Shared {
        &self.0
    }
}

pub struct Shared {
    pub config: Arc<Config>,
    pub store: Arc<dyn Store>,
    pub jobs: Arc<JobSystem>,
    pub cache: Arc<Cache<Instance>>,
    pub metrics: Arc<Metrics>,
    /// The OpenAPI document, rendered once.
    pub openapi: Arc<String>,
    /// how many large dataset bodies are parsed at once
    pub parsing: Arc<crate::service::gate::ParseGate>,
    /// the configured tokens (none: the open mode)
    pub auth: Arc<crate::service::auth::Tokens>,
    /// the bounded pool requests compute on
    pub compute: Arc<crate::service::compute::ComputePool>,
    /// instances being built, so that concurrent misses of one key build it once
    pub flights: Arc<SingleFlight<InstanceKey, Arc<Instance>>>,
    /// the Host names served
    pub allowed_hosts: Arc<AllowedHosts>,
}

pub fn router(state: AppState) -> Router {
    let body_limit = state.config.server.body_limit_bytes;
    let body_timeout = std::time::Duration::from_secs_f64(state.config.server.body_timeout_seconds);
    let (nosniff_name, nosniff_value) = NOSNIFF;
    Router::new()
        .route("/healthz", get(health::healthz))
        .route("/readyz", get(health::readyz))
        .route("/metrics", get(health::metrics))
        .route("/openapi.json", get(health::openapi))
        .route("/docs", get(health::docs))
        .route("/v1/datasets", get(datasets::list).post(datasets::create))
        .route(
            "/v1/datasets/{id}",
            get(datasets::get).delete(datasets::delete),
        )
        .route("/v1/datasets/{id}/data", get(datasets::data))
        .route("/v1/models", get(models::list).post(models::import))
        .route("/v1/models/{id}", get(models::get).delete(models::delete))
        .route("/v1/models/{id}/state-space", get(models::state_space))
        .route("/v1/models/{id}/lpv", get(models::lpv))
        .route("/v1/models/{id}/lfr", get(models::lfr))
        .route(
            "/v1/models/{id}/state-space.mat",
            get(models::state_space_mat),
        )
        .route(
            "/v1/models/{id}/state-space.npz",
            get(models::state_space_npz),
        )
        .route(
            "/v1/models/{id}/evaluate",
            axum::routing::post(models::evaluate),
        )
        .route(
            "/v1/models/{id}/simulate",
            axum::routing::post(models::simulate),
        )
        .route("/v1/models/{id}/plots/{file}", get(plots::plot))
        .route("/v1/jobs", get(jobs::list).post(jobs::create))
        .route("/v1/jobs/{id}", get(jobs::get).delete(jobs::cancel))
        .route("/v1/structures", axum::routing::post(structures::from_op4))
        .route(
            "/v1/jobs/{id}/result",
            get(job_result::result).delete(job_result::delete_result),
        )
        .route("/v1/jobs/{id}/result/plots/{file}", get(job_result::plot))
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        // innermost: 401/403/429 are traced, counted and carry the request id like the rest
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            crate::service::auth::layer::authorize,
        ))
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(RequestBodyTimeoutLayer::new(body_timeout))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guards::screen,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            metrics::track,
        ))
        .layer(CatchPanicLayer::custom(panic_response))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(request_span)
                .on_response(DefaultOnResponse::new().level(tracing::Level::INFO)),
        )
        .layer(PropagateRequestIdLayer::new(REQUEST_ID))
        .layer(SetRequestIdLayer::new(REQUEST_ID, MakeRequestUuid))
        .layer(axum::middleware::from_fn(guards::request_id::sanitize))
        .layer(SetResponseHeaderLayer::overriding(
            nosniff_name,
            nosniff_value,
        ))
        .with_state(state)
}

fn request_span<B>(req: &Request<B>) -> tracing::Span {
    let id = req
        .headers()
        .get(REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!("request", request_id = %id, method = %req.method(), path = %req.uri().path())
}

async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "no such endpoint (see /openapi.json)",
    )
}

async fn method_not_allowed() -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method not allowed on this endpoint",
    )
}

fn panic_response(_payload: Box<dyn std::any::Any + Send + 'static>) -> Response {
    tracing::error!("a request handler panicked");
    ApiError::internal("the request failed inside the service").into_response()
}
