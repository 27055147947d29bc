//! Token secrets and their digests.
//!
//! A secret is 256 bits from the operating system's random source, so SHA-256 is the right
//! hash: nobody can guess or brute-force a 2^256 space, and a slow password hash (argon2,
//! bcrypt) would only add milliseconds of CPU to every request without making a random
//! secret any harder to find. Slow hashes exist for low-entropy, human-chosen passwords,
//! which these are not. The configuration holds only `sha256:<hex>`, so a leaked
//! configuration file does not leak a usable token.

use base64::Engine as _;
use sha2::{Digest, Sha256};

/// Marks aerorom secrets, so secret scanners and people can recognize one.
pub const SECRET_PREFIX: &str = "aerorom_";
const HASH_PREFIX: &str = "sha256:";

/// 32 random bytes from the OS, base64url without padding, after the prefix.
pub fn generate() -> Result<String, String> {
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes).map_err(|e| format!("no randomness from the OS: {e}"))?;
    let text = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(bytes);
    Ok(format!("{SECRET_PREFIX}{text}"))
}

pub fn digest(secret: &str) -> [u8; 32] {
    Sha256::digest(secret.as_bytes()).into()
}

/// The configuration's spelling of a digest: `sha256:` and 64 lower-case hex digits.
pub fn hash_text(secret: &str) -> String {
    format!("{HASH_PREFIX}{}", hex::encode(digest(secret)))
}

/// Reads a configured `hash` back into the digest.
pub fn parse_hash(text: &str) -> Result<[u8; 32], String> {
    let hex_part = text
        .strip_prefix(HASH_PREFIX)
        .ok_or_else(|| format!("must start with {HASH_PREFIX:?} (the SHA-256 of the secret)"))?;
    let mut out = [0u8; 32];
    hex::decode_to_slice(hex_part, &mut out)
        .map_err(|_| "must be sha256: and 64 hexadecimal digits".to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digest_is_sha256_of_the_text() {
        // FIPS 180-2 test vector: SHA-256("abc")
        assert_eq!(
            hash_text("abc"),
            "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(parse_hash(&hash_text("abc")).unwrap(), digest("abc"));
    }

    #[test]
    fn secrets_are_long_and_distinct() {
        let a = generate().unwrap();
        let b = generate().unwrap();
        assert_ne!(a, b);
        // 32 bytes in base64 without padding are 43 characters
        assert_eq!(a.len(), SECRET_PREFIX.len() + 43);
    }

    #[test]
    fn malformed_hashes_are_refused() {
        assert!(parse_hash("abc").is_err());
        assert!(parse_hash("sha256:00").is_err());
        assert!(parse_hash(&format!("sha256:{}", "g".repeat(64))).is_err());
    }
}
