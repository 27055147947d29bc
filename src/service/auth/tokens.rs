//! The configured tokens, looked up by the SHA-256 of the presented secret.
//!
//! The lookup is a hash-map probe on the digest, never a comparison of secrets: what a
//! timing difference could reveal is how much of an attacker's own digest matches a stored
//! one, and finding an input whose SHA-256 starts with chosen bytes is a preimage search that
//! gets no easier with that knowledge. So the lookup needs no constant-time compare.

use std::collections::HashMap;
use std::sync::Arc;

use crate::config::{AuthConfig, TokenConfig};
use crate::service::auth::principal::{Principal, Scopes};
use crate::service::auth::rate::Limiter;
use crate::service::auth::secret;

pub struct Tokens {
    by_digest: HashMap<[u8; 32], Arc<Principal>>,
    open: Arc<Principal>,
}

/// Names and tenants go into logs, headers and SQL binds: short and of safe characters.
fn check_label(what: &str, text: &str) -> Result<(), String> {
    let ok = !text.is_empty()
        && text.len() <= 64
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{what} {text:?} must be 1 to 64 characters of letters, digits, '-', '_' and '.'"
        ))
    }
}

fn principal(auth: &AuthConfig, t: &TokenConfig) -> Result<Principal, String> {
    check_label("name", &t.name)?;
    check_label("tenant", &t.tenant)?;
    let scopes = Scopes::parse(&t.scopes).map_err(|e| format!("scopes: {e}"))?;
    let per_second = t.requests_per_second.unwrap_or(auth.requests_per_second);
    let burst = t.burst.unwrap_or(auth.burst);
    let limiter =
        Limiter::new(per_second, burst).ok_or("requests_per_second and burst must be positive")?;
    let max_active_jobs = t.max_active_jobs.unwrap_or(auth.max_active_jobs);
    if max_active_jobs == 0 {
        return Err("max_active_jobs must be positive".into());
    }
    Ok(Principal {
        name: t.name.clone(),
        tenant: t.tenant.clone(),
        scopes,
        limiter: Some(limiter),
        max_active_jobs: Some(max_active_jobs),
    })
}

impl Tokens {
    /// Checks every `[[auth.tokens]]` table; a bad one stops the start with its index and
    /// field.
    pub fn from_config(auth: &AuthConfig) -> Result<Tokens, String> {
        let mut by_digest = HashMap::new();
        let mut names = std::collections::HashSet::new();
        for (i, t) in auth.tokens.iter().enumerate() {
            let fail = |e: String| format!("invalid configuration: auth.tokens[{i}]: {e}");
            let digest = secret::parse_hash(&t.hash).map_err(|e| fail(format!("hash {e}")))?;
            let p = principal(auth, t).map_err(fail)?;
            if !names.insert(t.name.clone()) {
                return Err(fail(format!("name {:?} is used by another token", t.name)));
            }
            if by_digest.insert(digest, Arc::new(p)).is_some() {
                return Err(fail("hash is the same as another token's".into()));
            }
        }
        Ok(Tokens {
            by_digest,
            open: Arc::new(Principal::open()),
        })
    }

    /// No tokens configured: every request is the anonymous caller.
    pub fn is_open(&self) -> bool {
        self.by_digest.is_empty()
    }

    pub fn len(&self) -> usize {
        self.by_digest.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_digest.is_empty()
    }

    pub fn open_principal(&self) -> Arc<Principal> {
        self.open.clone()
    }

    pub fn find(&self, presented: &str) -> Option<Arc<Principal>> {
        self.by_digest.get(&secret::digest(presented)).cloned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    fn auth_with(tables: &str) -> Result<Tokens, String> {
        let config = Config::from_sources(Some(tables), Vec::new())?;
        Tokens::from_config(&config.auth)
    }

    #[test]
    fn finds_a_token_by_its_secret_only() {
        let hash = secret::hash_text("s3cret");
        let t = auth_with(&format!(
            "[[auth.tokens]]\nname = \"ci\"\ntenant = \"wing\"\nscopes = [\"read\"]\nhash = \"{hash}\"\n"
        ))
        .unwrap();
        assert!(!t.is_open());
        let p = t.find("s3cret").unwrap();
        assert_eq!((p.name.as_str(), p.tenant.as_str()), ("ci", "wing"));
        assert!(t.find("s3cre").is_none());
        assert!(t.find(&hash).is_none());
    }

    #[test]
    fn bad_tables_are_refused_naming_the_field() {
        let table = |name: &str, tenant: &str, scopes: &str, hash: &str| {
            format!(
                "[[auth.tokens]]\nname = \"{name}\"\ntenant = \"{tenant}\"\nscopes = {scopes}\nhash = \"{hash}\"\n"
            )
        };
        let h = secret::hash_text("x");
        let cases = [
            (table("a b", "t", "[\"read\"]", &h), "name"),
            (table("a", "", "[\"read\"]", &h), "tenant"),
            (table("a", "t", "[\"sudo\"]", &h), "scopes"),
            (table("a", "t", "[\"read\"]", "md5:00"), "hash"),
        ];
        for (text, field) in cases {
            let e = auth_with(&text).err().unwrap();
            assert!(e.contains("auth.tokens[0]") && e.contains(field), "{e}");
        }
        let twice = format!(
            "{}{}",
            table("a", "t", "[\"read\"]", &h),
            table("a", "u", "[\"read\"]", &secret::hash_text("y"))
        );
        assert!(auth_with(&twice).err().unwrap().contains("another token"));
    }
}
