//! What authentication adds to the OpenAPI document: the bearer scheme, the security of
//! every operation, and the 401, 403, 429 and 413 (storage quota) answers of the API
//! operations, added in one place rather than in every handler's annotation.
//!
//! The security requirement lists the bearer scheme and the empty requirement: a service
//! without configured tokens (the open mode) needs none, one with tokens needs it.

use utoipa::openapi::header::HeaderBuilder;
use utoipa::openapi::path::Operation;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityRequirement, SecurityScheme};
use utoipa::openapi::{
    ContentBuilder, Object, OpenApi, Ref, RefOr, Response, ResponseBuilder, Type,
};
use utoipa::Modify;

pub struct Security;

pub(crate) fn problem(description: &str) -> ResponseBuilder {
    ResponseBuilder::new().description(description).content(
        "application/problem+json",
        ContentBuilder::new()
            .schema(Some(Ref::from_schema_name("Problem")))
            .build(),
    )
}

pub(crate) fn header(description: &str, ty: Type) -> utoipa::openapi::header::Header {
    HeaderBuilder::new()
        .schema(Object::with_type(ty))
        .description(Some(description))
        .build()
}

fn unauthorized() -> Response {
    problem("no token, or one that is not valid (only when tokens are configured)")
        .header(
            "WWW-Authenticate",
            header("Bearer realm=\"aerorom\" and the error", Type::String),
        )
        .build()
}

fn forbidden() -> Response {
    problem("the token lacks the scope (read or write), or the object is another token's and the token is no admin")
        .header(
            "WWW-Authenticate",
            header("Bearer … error=\"insufficient_scope\" (scope errors)", Type::String),
        )
        .build()
}

fn rate_limited() -> Response {
    problem("the token is over its request rate (auth.requests_per_second); for POST /v1/jobs also the queue is full or the token has auth.max_active_jobs jobs queued or running")
        .header("Retry-After", header("seconds", Type::Integer))
        .build()
}

fn over_quota() -> Response {
    problem("the tenant is over its storage quota (auth.storage_quota_bytes); the document has `quota_bytes`, `used_bytes` and `request_bytes`")
        .build()
}

pub(crate) fn add(op: &mut Operation, status: &str, response: Response) {
    // a handler's own description of the status wins (e.g. 429 queue full, 413 body limit)
    op.responses
        .responses
        .entry(status.to_string())
        .or_insert(RefOr::T(response));
}

pub(crate) fn operations(
    item: &mut utoipa::openapi::PathItem,
) -> Vec<(&'static str, &mut Operation)> {
    let mut out = Vec::new();
    if let Some(op) = item.get.as_mut() {
        out.push(("GET", op));
    }
    if let Some(op) = item.post.as_mut() {
        out.push(("POST", op));
    }
    if let Some(op) = item.delete.as_mut() {
        out.push(("DELETE", op));
    }
    out
}

impl Modify for Security {
    fn modify(&self, doc: &mut OpenApi) {
        let scheme = HttpBuilder::new()
            .scheme(HttpAuthScheme::Bearer)
            .description(Some(
                "A secret from `aerorom token create`; required when the service has \
                 [[auth.tokens]] configured, ignored in the open mode (none configured).",
            ))
            .build();
        doc.components
            .get_or_insert_with(Default::default)
            .add_security_scheme("bearer", SecurityScheme::Http(scheme));
        let optional = vec![
            SecurityRequirement::new("bearer", Vec::<String>::new()),
            SecurityRequirement::default(),
        ];
        for (path, item) in doc.paths.paths.iter_mut() {
            let probe = matches!(path.as_str(), "/healthz" | "/readyz");
            let api = path.starts_with("/v1/");
            for (method, op) in operations(item) {
                if probe {
                    // always open: no `security` at all (the document has no global one), so
                    // that generated clients do not ask for a token; `[{}]` would make them
                    op.security = None;
                    continue;
                }
                op.security = Some(optional.clone());
                add(op, "401", unauthorized());
                if api {
                    add(op, "403", forbidden());
                    add(op, "429", rate_limited());
                }
                if method == "POST"
                    && matches!(path.as_str(), "/v1/datasets" | "/v1/models" | "/v1/jobs")
                {
                    add(op, "413", over_quota());
                }
            }
        }
    }
}
