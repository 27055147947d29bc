//! The request target and the request headers are bounded here, below hyper's own buffer
//! limit, so that a client sending too much gets a problem document (414, 431) like every
//! other error rather than hyper's bare status line.

use axum::extract::Request;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use crate::config::ServerConfig;
use crate::service::error::ApiError;

/// The 414 or 431 for a request over the configured sizes, or None.
pub fn refuse_size(server: &ServerConfig, request: &Request) -> Option<Response> {
    let target = request
        .uri()
        .path_and_query()
        .map_or(0, |pq| pq.as_str().len());
    if target > server.max_uri_bytes {
        return Some(
            ApiError::new(
                StatusCode::URI_TOO_LONG,
                format!(
                    "the request target has {target} bytes; at most {} (server.max_uri_bytes)",
                    server.max_uri_bytes
                ),
            )
            .into_response(),
        );
    }
    let headers: usize = request
        .headers()
        .iter()
        .map(|(name, value)| name.as_str().len() + value.len())
        .sum();
    if headers > server.max_header_bytes {
        return Some(
            ApiError::new(
                StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
                format!(
                "the request headers have {headers} bytes; at most {} (server.max_header_bytes)",
                server.max_header_bytes
            ),
            )
            .into_response(),
        );
    }
    None
}
