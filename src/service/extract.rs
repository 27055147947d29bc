//! Request extractors whose rejections are problem documents (axum's own are plain text).

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{FromRequest, FromRequestParts, Query, Request};
use axum::http::request::Parts;
use axum::http::{header, StatusCode};

use crate::service::error::ApiError;

/// A request body that declared itself JSON and fits the configured limit.
///
/// Parsing is left to the handler, which does it off the async threads for large bodies.
pub struct JsonBytes(pub Bytes);

fn is_json(content_type: &str) -> bool {
    let essence = content_type
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

impl<S: Send + Sync> FromRequest<S> for JsonBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        if !is_json(content_type) {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                format!("expected Content-Type application/json, got {content_type:?}"),
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(body_error)?;
        Ok(JsonBytes(bytes))
    }
}

/// Why a body could not be read: over the limit (413), too slow (408: the body paused longer
/// than `server.body_timeout_seconds`), or broken off.
fn body_error(rejection: BytesRejection) -> ApiError {
    if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
        return ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "the request body is larger than the configured limit (server.body_limit_bytes)",
        );
    }
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(&rejection);
    while let Some(error) = cause {
        if error.is::<tower_http::timeout::TimeoutError>() {
            return ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                "the request body paused longer than server.body_timeout_seconds",
            );
        }
        cause = error.source();
    }
    ApiError::new(rejection.status(), rejection.body_text())
}

/// The body of `POST /v1/datasets`: a JSON dataset, or an OP4 file
/// (`application/x-nastran-op4`) whose matrix the query describes.
pub enum DatasetBody {
    Json(Bytes),
    Op4(Bytes),
}

impl DatasetBody {
    /// The body's size in bytes, whatever its format.
    pub fn len(&self) -> usize {
        match self {
            DatasetBody::Json(b) | DatasetBody::Op4(b) => b.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<S: Send + Sync> FromRequest<S> for DatasetBody {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        let essence = content_type.split(';').next().unwrap_or("").trim();
        if !essence.eq_ignore_ascii_case(crate::contract::op4_dataset::OP4_CONTENT_TYPE) {
            return match JsonBytes::from_request(req, state).await {
                Ok(JsonBytes(bytes)) => Ok(DatasetBody::Json(bytes)),
                Err(e) if e.problem.status == 415 => Err(ApiError::new(
                    StatusCode::UNSUPPORTED_MEDIA_TYPE,
                    format!(
                        "expected Content-Type application/json or {}, got {content_type:?}",
                        crate::contract::op4_dataset::OP4_CONTENT_TYPE
                    ),
                )),
                Err(e) => Err(e),
            };
        }
        let bytes = Bytes::from_request(req, state).await.map_err(body_error)?;
        Ok(DatasetBody::Op4(bytes))
    }
}

/// Query parameters as name/value pairs, so handlers can reject unknown names and report
/// bad values as 422 naming the parameter.
pub struct QueryPairs(pub Vec<(String, String)>);

impl<S: Send + Sync> FromRequestParts<S> for QueryPairs {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        let Query(pairs) = Query::<Vec<(String, String)>>::from_request_parts(parts, state)
            .await
            .map_err(|r| ApiError::new(StatusCode::BAD_REQUEST, r.body_text()))?;
        Ok(QueryPairs(pairs))
    }
}

impl QueryPairs {
    /// Fails with a 422 for a name outside `allowed` or one given twice.
    pub fn only(&self, allowed: &[&str]) -> Result<(), ApiError> {
        for (i, (name, _)) in self.0.iter().enumerate() {
            if !allowed.contains(&name.as_str()) {
                let known = allowed.join(", ");
                let message = if known.is_empty() {
                    "unknown query parameter (this endpoint takes none)".to_string()
                } else {
                    format!("unknown query parameter (known: {known})")
                };
                return Err(ApiError::invalid(name, message));
            }
            if self.0[..i].iter().any(|(n, _)| n == name) {
                return Err(ApiError::invalid(name, "given more than once"));
            }
        }
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&str> {
        self.0
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// The `{id}` segment of a path; ids are opaque, so any text is looked up (and a 404 if
/// unknown).
pub struct PathId(pub String);

impl<S: Send + Sync> FromRequestParts<S> for PathId {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        let axum::extract::Path(id) =
            axum::extract::Path::<String>::from_request_parts(parts, state)
                .await
                .map_err(|r| ApiError::new(StatusCode::BAD_REQUEST, r.body_text()))?;
        Ok(PathId(id))
    }
}

#[cfg(test)]
mod tests {
    use super::is_json;

    #[test]
    fn json_content_types() {
        assert!(is_json("application/json"));
        assert!(is_json("Application/JSON; charset=utf-8"));
        assert!(is_json("application/merge-patch+json"));
        assert!(!is_json("text/plain"));
        assert!(!is_json(""));
    }
}
