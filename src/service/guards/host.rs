//! The Host allow-list against DNS rebinding: a page on an attacker's domain whose name is
//! re-pointed at 127.0.0.1 reaches a desk instance with its own name in `Host`; only the names
//! the instance is meant to be reached by are served (421 otherwise).

use axum::extract::Request;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::service::error::ApiError;

/// The names a request may address, decided once from the configuration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AllowedHosts {
    Any,
    Names(Vec<String>),
}

const LOOPBACK_NAMES: [&str; 4] = ["localhost", "127.0.0.1", "::1", "[::1]"];

impl AllowedHosts {
    /// `server.allowed_hosts`; empty means loopback names on a loopback listen address and
    /// any name otherwise.
    pub fn from_config(configured: &[String], listen_is_loopback: bool) -> AllowedHosts {
        if configured.iter().any(|h| h == "*") {
            return AllowedHosts::Any;
        }
        if configured.is_empty() {
            return if listen_is_loopback {
                AllowedHosts::Names(LOOPBACK_NAMES.iter().map(|s| s.to_string()).collect())
            } else {
                AllowedHosts::Any
            };
        }
        AllowedHosts::Names(
            configured
                .iter()
                .map(|h| h.trim_end_matches('.').to_ascii_lowercase())
                .collect(),
        )
    }

    pub fn allows(&self, authority: &str) -> bool {
        match self {
            AllowedHosts::Any => true,
            AllowedHosts::Names(names) => {
                let name = host_name(authority);
                names.iter().any(|n| n == &name)
            }
        }
    }
}

/// The name of a `Host` value without its port, lower case, without a trailing dot:
/// `Example.org.:80` → `example.org`, `[::1]:8080` → `[::1]`.
fn host_name(authority: &str) -> String {
    let authority = authority.trim();
    let name = if authority.starts_with('[') {
        match authority.find(']') {
            Some(end) => &authority[..=end],
            None => authority,
        }
    } else {
        match authority.rsplit_once(':') {
            Some((name, port)) if port.chars().all(|c| c.is_ascii_digit()) => name,
            _ => authority,
        }
    };
    name.trim_end_matches('.').to_ascii_lowercase()
}

/// The 421 (or 400 without any name) for a request whose Host is not served, or None.
pub fn refuse_host(allowed: &AllowedHosts, request: &Request) -> Option<Response> {
    // HTTP/2 carries the name in the URI's authority, HTTP/1.1 in the Host header
    let authority = request.uri().authority().map(|a| a.as_str()).or_else(|| {
        request
            .headers()
            .get(header::HOST)
            .and_then(|v| v.to_str().ok())
    });
    match authority {
        Some(name) if allowed.allows(name) => None,
        Some(_) => Some(
            ApiError::new(
                StatusCode::MISDIRECTED_REQUEST,
                "this service does not answer to the host name in the request (server.allowed_hosts)",
            )
            .into_response(),
        ),
        None if *allowed == AllowedHosts::Any => None,
        None => Some(
            ApiError::new(StatusCode::BAD_REQUEST, "the request has no Host header")
                .into_response(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_default_accepts_loopback_names_only() {
        let hosts = AllowedHosts::from_config(&[], true);
        for yes in [
            "localhost",
            "LOCALHOST:8080",
            "127.0.0.1:1",
            "[::1]:80",
            "localhost.",
        ] {
            assert!(hosts.allows(yes), "{yes}");
        }
        for no in [
            "evil.example",
            "127.0.0.1.evil.example",
            "localhost.evil",
            "10.0.0.1",
        ] {
            assert!(!hosts.allows(no), "{no}");
        }
        assert_eq!(AllowedHosts::from_config(&[], false), AllowedHosts::Any);
    }

    #[test]
    fn configured_names_and_the_wildcard() {
        let hosts = AllowedHosts::from_config(&["Aerorom.Corp".into()], false);
        assert!(hosts.allows("aerorom.corp:443"));
        assert!(!hosts.allows("localhost"));
        assert_eq!(
            AllowedHosts::from_config(&["x".into(), "*".into()], true),
            AllowedHosts::Any
        );
    }
}
