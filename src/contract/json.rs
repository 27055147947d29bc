//! JSON text as the contract reads it. Non-standard tokens (NaN, Infinity, -Infinity, which
//! Python's json.dumps writes) and numbers beyond the double range (1e400) become strings, so
//! that validation answers 422 "not finite" naming the field instead of a bare 400 for the
//! whole body. Large bodies are read straight into typed values (see `contract::stream`): no
//! `serde_json::Value` tree, whose nodes cost ten times the numbers they hold.

use std::borrow::Cow;

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::contract::Problem;

pub fn parse_json_lenient(body: &[u8]) -> Result<Value, Problem> {
    parse_lenient(body)
}

/// Parses `body` into `T`, with the tokens above read as strings.
pub fn parse_lenient<T: DeserializeOwned>(body: &[u8]) -> Result<T, Problem> {
    let text = std::str::from_utf8(body)
        .map_err(|e| Problem::bad_request(format!("the body is not UTF-8: {e}")))?;
    parse_lenient_with(text, |d| T::deserialize(d))
}

/// Runs `read` (a typed reader: a `Deserialize` impl or a seed) over `text`, with the tokens
/// above read as strings; the whole text must be consumed.
pub fn parse_lenient_with<T>(
    text: &str,
    read: impl for<'a, 'b> Fn(
        &'b mut serde_json::Deserializer<serde_json::de::StrRead<'a>>,
    ) -> Result<T, serde_json::Error>,
) -> Result<T, Problem> {
    let run = |text: &str| -> Result<T, serde_json::Error> {
        let mut d = serde_json::Deserializer::from_str(text);
        let value = read(&mut d)?;
        d.end()?;
        Ok(value)
    };
    let quoted = quote_non_finite_tokens(text);
    match run(&quoted) {
        Ok(value) => Ok(value),
        Err(e) if e.to_string().starts_with("number out of range") => {
            run(&quote_out_of_range_numbers(&quoted)).map_err(malformed)
        }
        Err(e) => Err(malformed(e)),
    }
}

fn malformed(e: serde_json::Error) -> Problem {
    Problem::bad_request(format!("the body is not valid JSON: {e}"))
}

/// Calls `f` for every byte offset outside JSON strings where a token may start, letting it
/// replace a token by returning its length and the replacement.
fn rewrite_outside_strings<'t>(
    text: &'t str,
    mut f: impl FnMut(&str) -> Option<(usize, String)>,
) -> Cow<'t, str> {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len() + 16);
    let (mut in_string, mut escaped) = (false, false);
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if in_string {
            if escaped {
                escaped = false;
            } else if c == b'\\' {
                escaped = true;
            } else if c == b'"' {
                in_string = false;
            }
        } else if c == b'"' {
            in_string = true;
        } else if let Some((length, replacement)) = f(&text[i..]) {
            out.push_str(&replacement);
            i += length;
            continue;
        }
        let width = utf8_width(c);
        out.push_str(&text[i..i + width]);
        i += width;
    }
    Cow::Owned(out)
}

/// Rewrites bare NaN / Infinity / -Infinity outside strings as JSON strings.
fn quote_non_finite_tokens(text: &str) -> Cow<'_, str> {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return Cow::Borrowed(text);
    }
    rewrite_outside_strings(text, |rest| {
        ["-Infinity", "Infinity", "NaN"]
            .iter()
            .find(|t| rest.starts_with(**t))
            .map(|t| (t.len(), format!("\"{t}\"")))
    })
}

/// Rewrites numbers whose value overflows a double (1e400) as JSON strings.
fn quote_out_of_range_numbers(text: &str) -> String {
    rewrite_outside_strings(text, |rest| {
        let first = rest.as_bytes()[0];
        if !(first == b'-' || first.is_ascii_digit()) {
            return None;
        }
        // the whole token is consumed here, so a digit inside it never starts another
        let length = rest
            .bytes()
            .take_while(|b| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E'))
            .count();
        let token = &rest[..length];
        match token.parse::<f64>() {
            Ok(x) if !x.is_finite() => Some((length, format!("\"{token}\""))),
            _ => Some((length, token.to_string())),
        }
    })
    .into_owned()
}

fn utf8_width(first: u8) -> usize {
    match first {
        0x00..=0x7F => 1,
        0xC0..=0xDF => 2,
        0xE0..=0xEF => 3,
        _ => 4,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_tokens_become_strings_outside_strings_only() {
        let v = parse_json_lenient(
            br#"{"a": [1, NaN, -Infinity], "b": "NaN Infinity", "c": Infinity}"#,
        )
        .unwrap();
        assert_eq!(v["a"][1], "NaN");
        assert_eq!(v["a"][2], "-Infinity");
        assert_eq!(v["b"], "NaN Infinity");
        assert_eq!(v["c"], "Infinity");
    }

    #[test]
    fn numbers_beyond_the_double_range_become_strings() {
        let v =
            parse_json_lenient(br#"{"a": [1e400, -2E+999, 1e-400, 3.5], "s": "1e400"}"#).unwrap();
        assert_eq!(v["a"][0], "1e400");
        assert_eq!(v["a"][1], "-2E+999");
        assert_eq!(v["a"][2], 0.0);
        assert_eq!(v["a"][3], 3.5);
        assert_eq!(v["s"], "1e400");
    }

    #[test]
    fn malformed_json_is_a_400() {
        assert_eq!(parse_json_lenient(b"{\"a\": ").unwrap_err().status, 400);
        assert_eq!(parse_json_lenient(&[0xff, 0xfe]).unwrap_err().status, 400);
    }
}
