//! The start-up rules of authentication: `auth.required` needs tokens, and an open service
//! (no tokens) stays on loopback unless `auth.allow_open_beyond_loopback` says otherwise, so
//! that a container or a mistyped `listen` does not put an open service on a network.

use std::net::{IpAddr, SocketAddr};

use crate::config::Config;
use crate::service::auth::Tokens;

/// Whether `listen` names only this machine: a loopback IP, or `localhost`.
pub fn is_loopback(listen: &str) -> bool {
    if let Ok(addr) = listen.parse::<SocketAddr>() {
        return addr.ip().is_loopback();
    }
    let host = listen.rsplit_once(':').map_or(listen, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host.eq_ignore_ascii_case("localhost")
        || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

pub fn check(config: &Config, tokens: &Tokens) -> Result<(), String> {
    if !tokens.is_open() {
        return Ok(());
    }
    if config.auth.required {
        return Err(
            "auth.required is true but no [[auth.tokens]] are configured: add one \
             (`aerorom token create`) or set auth.required = false"
                .into(),
        );
    }
    if !is_loopback(&config.server.listen) && !config.auth.allow_open_beyond_loopback {
        return Err(format!(
            "refusing to serve without authentication on {} (not a loopback address): \
             configure [[auth.tokens]] (`aerorom token create`), listen on 127.0.0.1, or set \
             auth.allow_open_beyond_loopback = true",
            config.server.listen
        ));
    }
    Ok(())
}

/// The first log lines say which mode the service is in.
pub fn announce(config: &Config, tokens: &Tokens) {
    if tokens.is_open() {
        tracing::warn!(
            listen = %config.server.listen,
            "authentication OFF (open mode): no [[auth.tokens]] configured; every request is \
             served as tenant \"default\" with every scope"
        );
    } else {
        tracing::info!(
            tokens = tokens.len(),
            open_metrics = config.auth.open_metrics,
            open_docs = config.auth.open_docs,
            "authentication on: bearer tokens required outside /healthz and /readyz"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(listen: &str, extra: &[(&str, &str)]) -> Config {
        let mut env = vec![("AEROROM_LISTEN".to_string(), listen.to_string())];
        env.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
        Config::from_sources(None, env).unwrap()
    }

    #[test]
    fn loopback_names() {
        for yes in [
            "127.0.0.1:8080",
            "[::1]:80",
            "localhost:9000",
            "127.1.2.3:0",
        ] {
            assert!(is_loopback(yes), "{yes}");
        }
        for no in ["0.0.0.0:8080", "[::]:80", "10.0.0.5:8080", "example.com:80"] {
            assert!(!is_loopback(no), "{no}");
        }
    }

    #[test]
    fn open_beyond_loopback_needs_the_override() {
        let open = Tokens::from_config(&config("127.0.0.1:0", &[]).auth).unwrap();
        assert!(check(&config("127.0.0.1:0", &[]), &open).is_ok());
        let e = check(&config("0.0.0.0:8080", &[]), &open).unwrap_err();
        assert!(e.contains("allow_open_beyond_loopback"), "{e}");
        let allowed = config(
            "0.0.0.0:8080",
            &[("AEROROM_AUTH__ALLOW_OPEN_BEYOND_LOOPBACK", "true")],
        );
        assert!(check(&allowed, &open).is_ok());
        let required = config("127.0.0.1:0", &[("AEROROM_AUTH__REQUIRED", "true")]);
        assert!(check(&required, &open)
            .unwrap_err()
            .contains("auth.required"));
    }
}
