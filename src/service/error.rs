//! The service error: a problem document (RFC 9457) as an axum response.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::contract::Problem;
use crate::service::store::StoreError;

pub const PROBLEM_JSON: &str = "application/problem+json";

#[derive(Debug)]
pub struct ApiError {
    pub problem: Problem,
    /// Seconds for a `Retry-After` header (429, 503). u32, not u64: every handler's
    /// `Result` carries an ApiError, which stays under clippy's large-error bound with it.
    pub retry_after: Option<u32>,
}

pub type ApiResult<T> = Result<T, ApiError>;

impl ApiError {
    pub fn new(status: StatusCode, detail: impl Into<String>) -> ApiError {
        // Lower case like the contract layer's own titles ("not found", "validation failed").
        let title = status
            .canonical_reason()
            .unwrap_or("error")
            .to_ascii_lowercase();
        ApiError::from(Problem::new(status.as_u16(), &title, detail))
    }

    pub fn not_found(what: &str, id: &str) -> ApiError {
        ApiError::from(Problem::not_found(format!("no {what} with id {id:?}")))
    }

    /// 403: the object is the tenant's, but another token created it and this one is no
    /// admin (only said within the tenant, so it reveals nothing across tenants).
    pub fn not_owner(what: &str, id: &str) -> ApiError {
        ApiError::new(
            StatusCode::FORBIDDEN,
            format!("{what} {id} was created by another token; only it or an admin token of the tenant may remove it"),
        )
    }

    pub fn conflict(detail: impl Into<String>) -> ApiError {
        ApiError::from(Problem::conflict(detail))
    }

    /// A 422 naming one field.
    pub fn invalid(field: &str, message: impl Into<String>) -> ApiError {
        ApiError::from(Problem::invalid_field(field, message))
    }

    pub fn too_many(detail: impl Into<String>, retry_after: u64) -> ApiError {
        let mut e = ApiError::new(StatusCode::TOO_MANY_REQUESTS, detail);
        e.retry_after = Some(u32::try_from(retry_after).unwrap_or(u32::MAX));
        e
    }

    pub fn internal(detail: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, detail)
    }

    pub fn status(&self) -> StatusCode {
        StatusCode::from_u16(self.problem.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
    }
}

impl From<Problem> for ApiError {
    fn from(problem: Problem) -> ApiError {
        ApiError {
            problem,
            retry_after: None,
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> ApiError {
        if e.unavailable {
            tracing::warn!(error = %e, "store unavailable");
            let mut a = ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "the store is not reachable right now; retry later",
            );
            a.retry_after = Some(1);
            return a;
        }
        tracing::error!(error = %e, "store failure");
        ApiError::internal("the store failed; the request was not applied")
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let body = serde_json::to_vec(&self.problem).unwrap_or_else(|_| b"{}".to_vec());
        let mut response = (status, body).into_response();
        let headers = response.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            // The rest of the body was never read, so the connection cannot carry another
            // request; saying so keeps clients from reusing it.
            headers.insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        if let Some(seconds) = self.retry_after {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        response
    }
}
