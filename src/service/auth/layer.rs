//! The authentication middleware: open paths, bearer token, rate limit, scope (issue 12
//! items 1, 2 and 4).
//!
//! 401 and 403 say nothing about the resource asked for (they come before any lookup), so
//! they cannot tell whether an id exists in another tenant; the tenant itself is enforced by
//! the store queries the handlers make with the principal's tenant.

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::config::AuthConfig;
use crate::service::app::AppState;
use crate::service::auth::principal::{Principal, Scopes};
use crate::service::auth::rate::retry_after_seconds;
use crate::service::error::ApiError;

/// What a route needs beyond a valid token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// /metrics, /docs, /openapi.json when they are not open: any valid token
    Token,
    Read,
    Write,
}

/// Paths served without a token: the probes always, the rest as configured.
pub fn is_open_path(auth: &AuthConfig, path: &str) -> bool {
    match path {
        "/healthz" | "/readyz" => true,
        "/metrics" => auth.open_metrics,
        "/docs" | "/openapi.json" => auth.open_docs,
        _ => false,
    }
}

/// GET and evaluate read; every other method on the API writes.
pub fn need(method: &Method, path: &str) -> Need {
    if matches!(path, "/metrics" | "/docs" | "/openapi.json") {
        return Need::Token;
    }
    let reads = method == Method::GET
        || method == Method::HEAD
        || (method == Method::POST
            && path.starts_with("/v1/models/")
            && path.ends_with("/evaluate"));
    if reads {
        Need::Read
    } else {
        Need::Write
    }
}

fn allows(scopes: Scopes, need: Need) -> bool {
    match need {
        Need::Token => true,
        Need::Read => scopes.read,
        Need::Write => scopes.write,
    }
}

enum Presented<'a> {
    Nothing,
    Malformed,
    Secret(&'a str),
}

fn bearer(headers: &HeaderMap) -> Presented<'_> {
    let Some(value) = headers.get(header::AUTHORIZATION) else {
        return Presented::Nothing;
    };
    let Ok(text) = value.to_str() else {
        return Presented::Malformed;
    };
    match text.split_once(' ') {
        Some((scheme, secret))
            if scheme.eq_ignore_ascii_case("bearer") && !secret.trim().is_empty() =>
        {
            Presented::Secret(secret.trim())
        }
        _ => Presented::Malformed,
    }
}

fn with_challenge(error: ApiError, challenge: &str) -> Response {
    let mut response = error.into_response();
    if let Ok(value) = HeaderValue::from_str(challenge) {
        response
            .headers_mut()
            .insert(header::WWW_AUTHENTICATE, value);
    }
    response
}

fn unauthorized(error: Option<&str>, detail: &str) -> Response {
    let challenge = match error {
        None => "Bearer realm=\"aerorom\"".to_string(),
        Some(code) => format!("Bearer realm=\"aerorom\", error=\"{code}\""),
    };
    with_challenge(ApiError::new(StatusCode::UNAUTHORIZED, detail), &challenge)
}

fn forbidden(need: Need) -> Response {
    let scope = if need == Need::Write { "write" } else { "read" };
    with_challenge(
        ApiError::new(
            StatusCode::FORBIDDEN,
            format!("this token lacks the {scope:?} scope this request needs"),
        ),
        &format!("Bearer realm=\"aerorom\", error=\"insufficient_scope\", scope=\"{scope}\""),
    )
}

/// The principal for the request, or the 401 to answer.
fn authenticate(state: &AppState, headers: &HeaderMap) -> Result<Arc<Principal>, Response> {
    if state.auth.is_open() {
        return Ok(state.auth.open_principal());
    }
    match bearer(headers) {
        Presented::Nothing => Err(unauthorized(
            None,
            "this request needs a token: Authorization: Bearer SECRET",
        )),
        Presented::Malformed => Err(unauthorized(
            Some("invalid_request"),
            "the Authorization header must be `Bearer SECRET`",
        )),
        Presented::Secret(s) => state
            .auth
            .find(s)
            .ok_or_else(|| unauthorized(Some("invalid_token"), "the token is not valid here")),
    }
}

pub async fn authorize(State(state): State<AppState>, mut req: Request, next: Next) -> Response {
    let path = req.uri().path().to_string();
    if is_open_path(&state.config.auth, &path) {
        return next.run(req).await;
    }
    let principal = match authenticate(&state, req.headers()) {
        Ok(p) => p,
        Err(response) => return response,
    };
    if let Some(limiter) = &principal.limiter {
        if let Err(wait) = limiter.check() {
            return ApiError::too_many(
                format!(
                    "token {:?} is over its request rate (auth.requests_per_second); retry later",
                    principal.name
                ),
                retry_after_seconds(wait),
            )
            .into_response();
        }
    }
    let needed = need(req.method(), &path);
    if !allows(principal.scopes, needed) {
        return forbidden(needed);
    }
    req.extensions_mut().insert(principal);
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routes_need_the_documented_scope() {
        assert_eq!(need(&Method::GET, "/v1/datasets"), Need::Read);
        assert_eq!(need(&Method::POST, "/v1/models/x/evaluate"), Need::Read);
        assert_eq!(need(&Method::POST, "/v1/models"), Need::Write);
        assert_eq!(need(&Method::DELETE, "/v1/jobs/x"), Need::Write);
        assert_eq!(need(&Method::GET, "/metrics"), Need::Token);
    }

    #[test]
    fn bearer_parsing() {
        let mut h = HeaderMap::new();
        assert!(matches!(bearer(&h), Presented::Nothing));
        h.insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("bearer abc"),
        );
        assert!(matches!(bearer(&h), Presented::Secret("abc")));
        h.insert(header::AUTHORIZATION, HeaderValue::from_static("Basic abc"));
        assert!(matches!(bearer(&h), Presented::Malformed));
        h.insert(header::AUTHORIZATION, HeaderValue::from_static("Bearer "));
        assert!(matches!(bearer(&h), Presented::Malformed));
    }
}
