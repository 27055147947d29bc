//! The caller a request acts as: a configured token, or the open mode's anonymous caller.

use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::StatusCode;

use crate::service::auth::rate::Limiter;
use crate::service::engine::Owner;
use crate::service::error::ApiError;

/// `read`: GET and evaluate; `write`: POST and DELETE of datasets, models and jobs;
/// `admin`: delete or cancel any object of the tenant and list all its jobs (it widens
/// write and read, it does not replace them).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Scopes {
    pub read: bool,
    pub write: bool,
    pub admin: bool,
}

impl Scopes {
    pub const ALL: Scopes = Scopes {
        read: true,
        write: true,
        admin: true,
    };

    /// Parses the configured list; every name must be known and given once.
    pub fn parse(names: &[String]) -> Result<Scopes, String> {
        let mut s = Scopes::default();
        if names.is_empty() {
            return Err("needs at least one of read, write, admin".into());
        }
        for name in names {
            let flag = match name.as_str() {
                "read" => &mut s.read,
                "write" => &mut s.write,
                "admin" => &mut s.admin,
                other => return Err(format!("unknown scope {other:?} (read, write, admin)")),
            };
            if *flag {
                return Err(format!("scope {name:?} given twice"));
            }
            *flag = true;
        }
        Ok(s)
    }
}

pub struct Principal {
    /// the token's name: the owner of what it creates
    pub name: String,
    pub tenant: String,
    pub scopes: Scopes,
    /// None in the open mode
    pub limiter: Option<Limiter>,
    /// queued plus running jobs this caller may have; None: only the queue's limit
    pub max_active_jobs: Option<u64>,
}

impl Principal {
    /// The open mode's caller: tenant "default", every scope, no per-caller limits.
    pub fn open() -> Principal {
        Principal {
            name: super::OPEN_OWNER.into(),
            tenant: super::OPEN_TENANT.into(),
            scopes: Scopes::ALL,
            limiter: None,
            max_active_jobs: None,
        }
    }

    pub fn owner(&self) -> Owner {
        Owner {
            tenant: self.tenant.clone(),
            name: self.name.clone(),
        }
    }

    /// What a delete, cancel or job list is narrowed to: the caller's own objects, unless
    /// it is an admin of the tenant.
    pub fn only_owner(&self) -> Option<&str> {
        if self.scopes.admin {
            None
        } else {
            Some(&self.name)
        }
    }
}

/// The request's principal, left in the extensions by the authentication layer.
pub struct Caller(pub Arc<Principal>);

impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, ApiError> {
        // Absent only if a route escaped the layer: refuse rather than guess a tenant.
        parts
            .extensions
            .get::<Arc<Principal>>()
            .cloned()
            .map(Caller)
            .ok_or_else(|| {
                ApiError::new(
                    StatusCode::UNAUTHORIZED,
                    "this request carries no authenticated caller",
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn scopes_parse_strictly() {
        let s = Scopes::parse(&names(&["read", "admin"])).unwrap();
        assert_eq!(
            s,
            Scopes {
                read: true,
                write: false,
                admin: true
            }
        );
        assert!(Scopes::parse(&names(&[])).is_err());
        assert!(Scopes::parse(&names(&["read", "read"])).is_err());
        assert!(Scopes::parse(&names(&["root"])).is_err());
    }
}
