//! What every request passes before a handler, against misuse found by probing the service
//! as an attacker would (issue 12, item 6): the Host allow-list, request-id sanitising, the
//! size of the request target and headers, the request timeout and the response headers
//! that stop browsers from reinterpreting answers.

pub mod host;
pub mod request_id;
pub mod sizes;
pub mod timeout;

use axum::http::{HeaderName, HeaderValue};

pub const NOSNIFF: (HeaderName, HeaderValue) = (
    axum::http::header::X_CONTENT_TYPE_OPTIONS,
    HeaderValue::from_static("nosniff"),
);
