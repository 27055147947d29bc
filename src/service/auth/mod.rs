//! Who may do what, and how much (issue 12 items 1–4): bearer tokens configured as SHA-256
//! digests, scopes, the tenant and owner every request acts as, per-token request rates and
//! job counts, and the per-tenant storage quota.
//!
//! The middleware ([`layer::authorize`]) runs before every handler: it lets the open paths
//! through, resolves the token to a [`Principal`] (or the open mode's anonymous one), applies
//! the token's rate limit and the route's scope, and leaves the principal in the request's
//! extensions, where handlers take it with the [`Caller`] extractor and pass its tenant to
//! every store call.

pub mod create;
pub mod layer;
pub mod openapi;
pub mod principal;
pub mod quota;
pub mod rate;
pub mod secret;
pub mod startup;
pub mod tokens;

pub use principal::{Caller, Principal, Scopes};
pub use tokens::Tokens;

/// The tenant and owner of everything stored in the open mode (and of rows older than
/// authentication: the tenants migration gives them these).
pub const OPEN_TENANT: &str = "default";
pub const OPEN_OWNER: &str = "anonymous";
