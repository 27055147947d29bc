//! JSON parsing that accepts the non-standard tokens NaN, Infinity and -Infinity (Python's
//! json.dumps writes them) so that validation can answer 422 "not finite" naming the field,
//! instead of a bare 400 for the whole body.

use serde_json::Value;

use crate::contract::Problem;

pub fn parse_json_lenient(body: &[u8]) -> Result<Value, Problem> {
    let text = std::str::from_utf8(body)
        .map_err(|e| Problem::bad_request(format!("the body is not UTF-8: {e}")))?;
    let quoted = quote_non_finite_tokens(text);
    serde_json::from_str(&quoted)
        .map_err(|e| Problem::bad_request(format!("the body is not valid JSON: {e}")))
}

/// Rewrites bare NaN / Infinity / -Infinity outside strings as JSON strings.
fn quote_non_finite_tokens(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return std::borrow::Cow::Borrowed(text);
    }
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len() + 16);
    let mut in_string = false;
    let mut escaped = false;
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
        } else if let Some(token) = ["-Infinity", "Infinity", "NaN"]
            .iter()
            .find(|t| text[i..].starts_with(**t))
        {
            out.push('"');
            out.push_str(token);
            out.push('"');
            i += token.len();
            continue;
        }
        // copy the whole UTF-8 sequence starting here
        let width = utf8_width(c);
        out.push_str(&text[i..i + width]);
        i += width;
    }
    std::borrow::Cow::Owned(out)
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
    fn malformed_json_is_a_400() {
        assert_eq!(parse_json_lenient(b"{\"a\": ").unwrap_err().status, 400);
        assert_eq!(parse_json_lenient(&[0xff, 0xfe]).unwrap_err().status, 400);
    }
}
