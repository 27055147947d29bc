//! HTTP handlers, one file per resource; each is annotated for the OpenAPI document.

pub mod datasets;
pub mod health;
pub mod job_result;
pub mod jobs;
pub mod models;
pub mod plots;
pub mod structures;

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;

use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::QueryPairs;
use crate::service::store::{Cursor, PageRequest};

/// A JSON body: parsed here when small, on the compute pool from `server.inline_json_bytes`
/// on, so that a large body does not hold a thread that answers requests.
pub async fn parse_body(
    state: &crate::service::app::AppState,
    body: axum::body::Bytes,
) -> ApiResult<serde_json::Value> {
    if body.len() < state.config.server.inline_json_bytes {
        return crate::service::engine::parse_json(&body);
    }
    state
        .compute
        .run(move || crate::service::engine::parse_json(&body))
        .await
}

pub const DEFAULT_LIMIT: u32 = 50;
pub const MAX_LIMIT: u32 = 500;

/// The page a list request asks for. The store is asked for one item more than the limit,
/// which tells whether a next page exists without a count query.
pub fn page_request(query: &QueryPairs) -> ApiResult<(PageRequest, u32)> {
    let limit = match query.get("limit") {
        None => DEFAULT_LIMIT,
        Some(text) => match text.parse::<u32>() {
            Ok(n) if (1..=MAX_LIMIT).contains(&n) => n,
            _ => {
                return Err(ApiError::invalid(
                    "limit",
                    format!("must be an integer from 1 to {MAX_LIMIT}"),
                ))
            }
        },
    };
    let after = match query.get("cursor") {
        None => None,
        Some(text) => Some(
            Cursor::decode(text)
                .ok_or_else(|| ApiError::invalid("cursor", "not a cursor this service issued"))?,
        ),
    };
    Ok((
        PageRequest {
            limit: limit + 1,
            after,
        },
        limit,
    ))
}

/// Cuts the extra item off and makes the cursor that continues after the last one kept.
pub fn finish_page<T>(
    mut items: Vec<T>,
    limit: u32,
    key: impl Fn(&T) -> Cursor,
) -> (Vec<T>, Option<String>) {
    let limit = limit as usize;
    if items.len() > limit {
        items.truncate(limit);
        let next = items.last().map(|last| key(last).encode());
        (items, next)
    } else {
        (items, None)
    }
}

/// A 201 (or 202) with a `Location` header and a JSON body.
pub fn with_location(status: StatusCode, location: &str, body: impl Serialize) -> Response {
    let mut response = (status, Json(body)).into_response();
    if let Ok(value) = HeaderValue::from_str(location) {
        response.headers_mut().insert(header::LOCATION, value);
    }
    response
}
