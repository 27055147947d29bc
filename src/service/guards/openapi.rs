//! What the guards add to the OpenAPI document: the answers any operation can get before (or
//! instead of) its handler's — a misdirected or Host-less request (421, 400), a target or
//! headers over their sizes (414, 431), a request not answered in time (503), and for bodies
//! one over the limit or one that paused too long (413, 408) — so that a client reading the
//! document knows every status it can meet. A handler's own description of a status wins.

use utoipa::openapi::{OpenApi, Type};
use utoipa::Modify;

use crate::service::auth::openapi::{add, header, operations, problem};

pub struct Guards;

impl Modify for Guards {
    fn modify(&self, doc: &mut OpenApi) {
        for item in doc.paths.paths.values_mut() {
            for (method, op) in operations(item) {
                add(
                    op,
                    "400",
                    problem("the request has no Host header, or is malformed").build(),
                );
                add(
                    op,
                    "421",
                    problem("the Host is not one the service answers for (server.allowed_hosts)")
                        .build(),
                );
                add(
                    op,
                    "414",
                    problem("the request target is over server.max_uri_bytes").build(),
                );
                add(
                    op,
                    "431",
                    problem("the request headers are over server.max_header_bytes").build(),
                );
                add(
                    op,
                    "503",
                    problem(
                        "not answered within server.request_timeout_seconds (busy: retry later), \
                         or, for the probes, not ready",
                    )
                    .header("Retry-After", header("seconds", Type::Integer))
                    .build(),
                );
                if method == "POST" {
                    add(
                        op,
                        "408",
                        problem("the request body paused longer than server.body_timeout_seconds")
                            .build(),
                    );
                    add(
                        op,
                        "413",
                        problem("the request body is over server.body_limit_bytes").build(),
                    );
                }
            }
        }
    }
}
