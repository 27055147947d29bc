//! What every request passes before a handler, against misuse found by probing the service
//! as an attacker would (issue 12, item 6): the Host allow-list, request-id sanitising, the
//! size of the request target and headers, the request timeout and the response headers
//! that stop browsers from reinterpreting answers.

pub mod host;
pub mod request_id;
pub mod sizes;
pub mod timeout;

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
    if let Some(refused) = host::refuse_host(&state.allowed_hosts, &request) {
        return refused;
    }
    if let Some(refused) = sizes::refuse_size(&state.config.server, &request) {
        return refused;
    }
    timeout::limit_time(&state.config.server, next.run(request)).await
}
