//! `aerorom token create`: a new secret and the `[[auth.tokens]]` table that admits it.
//!
//! The secret is printed once and stored nowhere; the table holds only its SHA-256, so the
//! operator appends the table to the configuration file and hands the secret to the client.

use serde::Serialize;
use serde_json::json;

use crate::config::{AuthConfig, Config, TokenConfig};
use crate::service::auth::{secret, Tokens};

#[derive(Serialize)]
struct Section<'a> {
    auth: AuthTokens<'a>,
}

#[derive(Serialize)]
struct AuthTokens<'a> {
    tokens: [&'a TokenConfig; 1],
}

/// The JSON object `{"secret", "config"}`; the table is checked as the service would check
/// it, so a bad name, tenant or scope is refused here rather than at the next start.
pub fn create(name: &str, tenant: &str, scopes: &str) -> Result<String, String> {
    let secret = secret::generate()?;
    let table = TokenConfig {
        name: name.to_string(),
        tenant: tenant.to_string(),
        scopes: scopes
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect(),
        hash: secret::hash_text(&secret),
        requests_per_second: None,
        burst: None,
        max_active_jobs: None,
    };
    let defaults = Config::from_sources(None, Vec::new())?;
    let auth = AuthConfig {
        tokens: vec![table.clone()],
        ..defaults.auth
    };
    Tokens::from_config(&auth)?;
    let config = toml::to_string(&Section {
        auth: AuthTokens { tokens: [&table] },
    })
    .map_err(|e| format!("cannot write the table: {e}"))?;
    Ok(json!({"secret": secret, "config": config}).to_string())
}
