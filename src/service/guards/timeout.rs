//! A request that has not been answered within `server.request_timeout_seconds` is answered
//! 503 with Retry-After instead of hanging: the client learns that the service is saturated
//! and may retry elsewhere, and its connection is free again.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use crate::config::ServerConfig;
use crate::service::error::ApiError;

/// Seconds advertised in Retry-After after a timeout.
const RETRY_AFTER_SECONDS: u32 = 1;

/// The response of `handling`, or a 503 once `server.request_timeout_seconds` have passed.
pub async fn limit_time(
    server: &ServerConfig,
    handling: impl std::future::Future<Output = Response>,
) -> Response {
    let limit = std::time::Duration::from_secs_f64(server.request_timeout_seconds);
    match tokio::time::timeout(limit, handling).await {
        Ok(response) => response,
        Err(_) => {
            let mut error = ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                format!(
                    "the request was not answered within {} s (server.request_timeout_seconds); \
                     the service is busy, retry later",
                    limit.as_secs_f64()
                ),
            );
            error.retry_after = Some(RETRY_AFTER_SECONDS);
            error.into_response()
        }
    }
}
