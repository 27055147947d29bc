//! What every request passes before a handler, against misuse found by probing the service
//! as an attacker would (issue 12, item 6): the Host allow-list, request-id sanitising, the
//! size of the request target and headers, the request timeout and the response headers
//! that stop browsers from reinterpreting answers, and the reading of bodies left unread by
//! an early answer (issue 23).

pub mod drain;
pub mod host;
pub mod openapi;
pub mod request_id;
pub mod sizes;
pub mod timeout;

use std::time::Duration;

use axum::extract::{Request, State};
use axum::http::{HeaderName, HeaderValue};
use axum::middleware::Next;
use axum::response::Response;

use crate::service::app::AppState;

pub const NOSNIFF: (HeaderName, HeaderValue) = (
    axum::http::header::X_CONTENT_TYPE_OPTIONS,
    HeaderValue::from_static("nosniff"),
);

/// The Host allow-list, the sizes and the request timeout, in one layer (each layer is cloned
/// per request).
pub async fn screen(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let server = &state.config.server;
    let (request, unread) = drain::tap(request);
    let response = match host::refuse_host(&state.allowed_hosts, &request)
        .or_else(|| sizes::refuse_size(server, &request))
    {
        Some(refused) => refused,
        None => timeout::limit_time(server, next.run(request)).await,
    };
    drain::drain_rest(
        unread,
        response,
        server.body_limit_bytes,
        Duration::from_secs_f64(server.body_timeout_seconds),
    )
    .await
}
