//! Typed configuration: `config/default.toml`, then an optional file, then `AEROROM_*`
//! environment variables (API.md, Configuration).
//!
//! The defaults are the committed `config/default.toml` itself, embedded at compile time, so
//! the documented file and the behaviour with no configuration cannot drift apart.

use std::path::Path;

use serde::Deserialize;
use toml::{Table, Value};

const DEFAULTS: &str = include_str!("../config/default.toml");
const PREFIX: &str = "AEROROM_";

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub server: ServerConfig,
    pub store: StoreConfig,
    pub jobs: JobsConfig,
    pub cache: CacheConfig,
    pub limits: LimitsConfig,
    pub log: LogConfig,
    pub auth: AuthConfig,
    pub compute: ComputeConfig,
}

/// `[compute]`: the bounded pool on which requests' own computations run (issue 12).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComputeConfig {
    /// 0: half the cores, at least one
    pub threads: usize,
}

impl ComputeConfig {
    /// The pool's size: `threads`, or half the cores (at least one) when it is 0.
    pub fn pool_threads(&self) -> usize {
        if self.threads > 0 {
            return self.threads;
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        (cores / 2).max(1)
    }
}

/// `[auth]`: bearer tokens, what stays open without one, and the per-token and per-tenant
/// limits (issue 12; README, "Authentication and tenants").
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthConfig {
    pub required: bool,
    pub allow_open_beyond_loopback: bool,
    pub open_metrics: bool,
    pub open_docs: bool,
    pub requests_per_second: f64,
    pub burst: u32,
    pub max_active_jobs: u64,
    pub storage_quota_bytes: u64,
    #[serde(default)]
    pub tokens: Vec<TokenConfig>,
}

/// One `[[auth.tokens]]` table: the SHA-256 of the secret (never the secret), and whose it
/// is; the limits may be set per token.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct TokenConfig {
    pub name: String,
    pub tenant: String,
    pub scopes: Vec<String>,
    pub hash: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub requests_per_second: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub burst: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_active_jobs: Option<u64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    pub max_points_per_dataset: usize,
    pub large_body_bytes: usize,
    pub large_bodies_at_once: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServerConfig {
    pub listen: String,
    pub body_limit_bytes: usize,
    pub evaluate_max_points: usize,
    pub simulate_max_steps: usize,
    pub shutdown_grace_seconds: f64,
    pub drain_seconds: f64,
    pub request_timeout_seconds: f64,
    pub header_timeout_seconds: f64,
    pub body_timeout_seconds: f64,
    pub max_connections: usize,
    pub allowed_hosts: Vec<String>,
    pub max_uri_bytes: usize,
    pub max_header_bytes: usize,
    pub inline_json_bytes: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoreConfig {
    pub database_url: String,
    pub max_connections: u32,
    pub acquire_timeout_seconds: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobsConfig {
    pub workers: usize,
    pub queue_length: u64,
    pub time_limit_seconds: f64,
    pub max_attempts: u32,
    pub lease_seconds: f64,
    pub poll_interval_seconds: f64,
    pub retry_after_seconds: u64,
    pub memory_limit_bytes: u64,
    pub retry_backoff_seconds: f64,
    pub retry_backoff_max_seconds: f64,
    pub threads_per_job: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CacheConfig {
    pub capacity: usize,
    pub capacity_bytes: u64,
    pub check_store_on_hit: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    Text,
    Json,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    pub format: LogFormat,
    pub filter: String,
}

impl Config {
    /// Defaults, then `file` if given, then the process environment.
    pub fn load(file: Option<&Path>) -> Result<Config, String> {
        let file_text = match file {
            Some(path) => Some(
                std::fs::read_to_string(path)
                    .map_err(|e| format!("cannot read {}: {e}", path.display()))?,
            ),
            None => None,
        };
        Self::from_sources(file_text.as_deref(), std::env::vars())
    }

    /// The same merge with explicit sources, so it can be tested without touching the process.
    pub fn from_sources(
        file_text: Option<&str>,
        env: impl IntoIterator<Item = (String, String)>,
    ) -> Result<Config, String> {
        let mut table: Table = toml::from_str(DEFAULTS)
            .map_err(|e| format!("built-in config/default.toml is invalid: {e}"))?;
        if let Some(text) = file_text {
            let overlay: Table =
                toml::from_str(text).map_err(|e| format!("invalid configuration file: {e}"))?;
            merge(&mut table, overlay);
        }
        for (name, raw) in env {
            if let Some((section, key)) = env_target(&name) {
                set(&mut table, &section, &key, parse_env_value(&raw));
            }
        }
        let config: Config = Value::Table(table)
            .try_into()
            .map_err(|e| format!("invalid configuration: {e}"))?;
        config.check()?;
        Ok(config)
    }

    fn check(&self) -> Result<(), String> {
        let positive = [
            ("jobs.workers", self.jobs.workers as f64),
            ("jobs.max_attempts", f64::from(self.jobs.max_attempts)),
            ("jobs.lease_seconds", self.jobs.lease_seconds),
            ("jobs.time_limit_seconds", self.jobs.time_limit_seconds),
            (
                "jobs.poll_interval_seconds",
                self.jobs.poll_interval_seconds,
            ),
            (
                "store.max_connections",
                f64::from(self.store.max_connections),
            ),
            (
                "store.acquire_timeout_seconds",
                self.store.acquire_timeout_seconds,
            ),
            (
                "server.body_limit_bytes",
                self.server.body_limit_bytes as f64,
            ),
            (
                "jobs.memory_limit_bytes",
                self.jobs.memory_limit_bytes as f64,
            ),
            (
                "limits.max_points_per_dataset",
                self.limits.max_points_per_dataset as f64,
            ),
            (
                "limits.large_bodies_at_once",
                self.limits.large_bodies_at_once as f64,
            ),
            ("auth.requests_per_second", self.auth.requests_per_second),
            ("auth.burst", f64::from(self.auth.burst)),
            ("auth.max_active_jobs", self.auth.max_active_jobs as f64),
            (
                "server.request_timeout_seconds",
                self.server.request_timeout_seconds,
            ),
            (
                "server.header_timeout_seconds",
                self.server.header_timeout_seconds,
            ),
            (
                "server.body_timeout_seconds",
                self.server.body_timeout_seconds,
            ),
            ("server.max_connections", self.server.max_connections as f64),
            ("server.max_uri_bytes", self.server.max_uri_bytes as f64),
            (
                "server.max_header_bytes",
                self.server.max_header_bytes as f64,
            ),
            ("jobs.threads_per_job", self.jobs.threads_per_job as f64),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("invalid configuration: {name} must be positive"));
            }
        }
        if !(self.server.shutdown_grace_seconds.is_finite()
            && self.server.shutdown_grace_seconds >= 0.0)
        {
            return Err("invalid configuration: server.shutdown_grace_seconds must be >= 0".into());
        }
        if !(self.server.drain_seconds.is_finite() && self.server.drain_seconds >= 0.0) {
            return Err("invalid configuration: server.drain_seconds must be >= 0".into());
        }
        let backoff = [
            (
                "jobs.retry_backoff_seconds",
                self.jobs.retry_backoff_seconds,
            ),
            (
                "jobs.retry_backoff_max_seconds",
                self.jobs.retry_backoff_max_seconds,
            ),
        ];
        for (name, value) in backoff {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!("invalid configuration: {name} must be >= 0"));
            }
        }
        if self.server.simulate_max_steps == 0
            || self.server.simulate_max_steps > crate::contract::aeroelastic::MAX_STEPS
        {
            return Err(format!(
                "invalid configuration: server.simulate_max_steps must be in [1, {}]",
                crate::contract::aeroelastic::MAX_STEPS
            ));
        }
        if self.server.evaluate_max_points < 100_000 {
            return Err(
                "invalid configuration: server.evaluate_max_points must be at least 100000".into(),
            );
        }
        Ok(())
    }
}

/// Which (section, key) an environment variable sets, if it is one of ours.
fn env_target(name: &str) -> Option<(String, String)> {
    match name {
        "AEROROM_LISTEN" => return Some(("server".into(), "listen".into())),
        "AEROROM_DATABASE_URL" => return Some(("store".into(), "database_url".into())),
        _ => {}
    }
    // Single-underscore names (AEROROM_TEST_*, AEROROM_LOG) are not settings.
    let rest = name.strip_prefix(PREFIX)?;
    let (section, key) = rest.split_once("__")?;
    if section.is_empty() || key.is_empty() {
        return None;
    }
    Some((section.to_ascii_lowercase(), key.to_ascii_lowercase()))
}

/// `4` is a number and `true` a boolean, anything that is not a TOML value is a string, so
/// `AEROROM_LOG__FORMAT=json` needs no quotes.
fn parse_env_value(raw: &str) -> Value {
    let probe = format!("v = {raw}");
    match toml::from_str::<Table>(&probe) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    }
}

fn set(table: &mut Table, section: &str, key: &str, value: Value) {
    let entry = table
        .entry(section.to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    if let Value::Table(inner) = entry {
        inner.insert(key.to_string(), value);
    } else {
        *entry = Value::Table(Table::from_iter([(key.to_string(), value)]));
    }
}

fn merge(base: &mut Table, overlay: Table) {
    for (key, value) in overlay {
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn defaults_match_the_contract() {
        let c = Config::from_sources(None, env(&[])).unwrap();
        assert_eq!(c.server.listen, "127.0.0.1:8080");
        assert_eq!(c.store.database_url, "sqlite://./data/aerorom.db?mode=rwc");
        assert!(c.server.evaluate_max_points >= 100_000);
        assert_eq!(c.log.format, LogFormat::Text);
        assert!(c.cache.check_store_on_hit);
    }

    #[test]
    fn environment_wins_over_file() {
        let file = "[jobs]\nworkers = 3\nqueue_length = 7\n[log]\nformat = \"json\"\n";
        let vars = env(&[
            ("AEROROM_JOBS__WORKERS", "5"),
            ("AEROROM_LISTEN", "0.0.0.0:9000"),
            ("AEROROM_DATABASE_URL", "sqlite://x.db"),
            ("AEROROM_TEST_CHECKPOINT_DELAY_MS", "10"),
            ("HOME", "/root"),
        ]);
        let c = Config::from_sources(Some(file), vars).unwrap();
        assert_eq!(c.jobs.workers, 5);
        assert_eq!(c.jobs.queue_length, 7);
        assert_eq!(c.server.listen, "0.0.0.0:9000");
        assert_eq!(c.store.database_url, "sqlite://x.db");
        assert_eq!(c.log.format, LogFormat::Json);
    }

    #[test]
    fn unknown_or_bad_settings_are_errors() {
        assert!(Config::from_sources(Some("[jobs]\nworkerz = 1\n"), env(&[])).is_err());
        assert!(Config::from_sources(None, env(&[("AEROROM_JOBS__WORKERS", "0")])).is_err());
        assert!(Config::from_sources(None, env(&[("AEROROM_LOG__FORMAT", "xml")])).is_err());
        let c = Config::from_sources(None, env(&[("AEROROM_JOBS__LEASE_SECONDS", "2")])).unwrap();
        assert_eq!(c.jobs.lease_seconds, 2.0);
    }
}
