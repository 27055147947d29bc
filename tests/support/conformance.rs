//! Every response the HTTP tests receive, checked against the committed OpenAPI document
//! (issue 23): its status must be one the document gives for the operation, its media type one
//! of that status's, and a JSON body must validate against that schema (jsonschema, draft
//! 2020-12, which OpenAPI 3.1's schemas are). Paths and methods the document does not have
//! (probes of unknown routes, 405s) are not checked: no document describes them.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use serde_json::Value;

fn document() -> &'static Value {
    static DOCUMENT: OnceLock<Value> = OnceLock::new();
    DOCUMENT.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
        let text = std::fs::read_to_string(path).expect("openapi/openapi.json");
        serde_json::from_str(&text).expect("the committed document is JSON")
    })
}

/// One compiled validator per schema location: the whole document with a root `$ref` to the
/// response's schema, so that its `#/components/schemas/…` references resolve.
fn validator(pointer: &str) -> Arc<jsonschema::Validator> {
    static VALIDATORS: OnceLock<Mutex<HashMap<String, Arc<jsonschema::Validator>>>> =
        OnceLock::new();
    let cache = VALIDATORS.get_or_init(Default::default);
    if let Some(v) = cache.lock().expect("validators").get(pointer) {
        return v.clone();
    }
    let mut schema = document().clone();
    // a URI fragment may not hold the braces of path templates
    let fragment = pointer.replace('{', "%7B").replace('}', "%7D");
    schema["$ref"] = Value::String(format!("#{fragment}"));
    let compiled = Arc::new(
        jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .build(&schema)
            .unwrap_or_else(|e| panic!("the document's schema at {pointer} compiles: {e}")),
    );
    cache
        .lock()
        .expect("validators")
        .insert(pointer.to_string(), compiled.clone());
    compiled
}

/// A template segment (`{id}`, `{kind}.svg`, `datasets`) matches a path segment.
fn segment_matches(template: &str, segment: &str) -> bool {
    match (template.find('{'), template.find('}')) {
        (Some(open), Some(close)) if open < close => {
            let (prefix, suffix) = (&template[..open], &template[close + 1..]);
            segment.len() > prefix.len() + suffix.len()
                && segment.starts_with(prefix)
                && segment.ends_with(suffix)
        }
        _ => template == segment,
    }
}

/// The document's path template for a request path: of those that match, the one with the
/// most literal segments (`/v1/models/import` before `/v1/models/{id}`).
fn template_of(path: &str) -> Option<&'static str> {
    let segments: Vec<&str> = path.split('/').collect();
    let paths = document()["paths"].as_object()?;
    paths
        .keys()
        .filter(|t| {
            let parts: Vec<&str> = t.split('/').collect();
            parts.len() == segments.len()
                && parts
                    .iter()
                    .zip(&segments)
                    .all(|(t, s)| segment_matches(t, s))
        })
        .max_by_key(|t| t.split('/').filter(|p| !p.contains('{')).count())
        .map(|t| t.as_str())
}

/// JSON Pointer escaping of one reference token.
fn escape(token: &str) -> String {
    token.replace('~', "~0").replace('/', "~1")
}

/// Ok when the document describes this response; otherwise what it does not describe.
pub fn check(
    method: &str,
    path: &str,
    status: u16,
    content_type: Option<&str>,
    body: &[u8],
) -> Result<(), String> {
    let path = path.split('?').next().unwrap_or(path);
    let Some(template) = template_of(path) else {
        return Ok(());
    };
    let method = method.to_ascii_lowercase();
    let Some(operation) = document()["paths"][template].get(&method) else {
        return Ok(());
    };
    let code = status.to_string();
    let (key, response) = match operation["responses"].get(&code) {
        Some(r) => (code, r),
        None => match operation["responses"].get("default") {
            Some(r) => ("default".to_string(), r),
            None => {
                return Err(format!(
                    "status {status} is not among the document's responses of {method} {template}"
                ))
            }
        },
    };
    let Some(content) = response.get("content").and_then(Value::as_object) else {
        return Ok(());
    };
    if body.is_empty() && content.is_empty() {
        return Ok(());
    }
    let media = content_type
        .and_then(|c| c.split(';').next())
        .map(|c| c.trim().to_ascii_lowercase())
        .unwrap_or_default();
    let Some(described) = content.get(&media) else {
        return Err(format!(
            "{method} {template} {status}: content type {media:?} is not among the document's \
             {:?}",
            content.keys().collect::<Vec<_>>()
        ));
    };
    let is_json = media == "application/json" || media.ends_with("+json");
    if !is_json || described.get("schema").is_none() {
        return Ok(());
    }
    let instance: Value = serde_json::from_slice(body)
        .map_err(|e| format!("{method} {template} {status}: the body is not JSON: {e}"))?;
    let pointer = format!(
        "/paths/{}/{method}/responses/{key}/content/{}/schema",
        escape(template),
        escape(&media)
    );
    let errors: Vec<String> = validator(&pointer)
        .iter_errors(&instance)
        .take(5)
        .map(|e| format!("at {}: {e}", e.instance_path()))
        .collect();
    if errors.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{method} {template} {status}: the body does not match the document's schema: {}",
            errors.join("; ")
        ))
    }
}

/// The response, read whole and checked (a test fails on what the document does not
/// describe), handed back as a response the test reads as usual.
pub async fn checked(method: &str, path: &str, response: reqwest::Response) -> reqwest::Response {
    let status = response.status();
    let version = response.version();
    let headers = response.headers().clone();
    let body = response.bytes().await.expect("response body");
    let content_type = headers
        .get(reqwest::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    if let Err(problem) = check(method, path, status.as_u16(), content_type, &body) {
        panic!("{method} {path} answered what the OpenAPI document does not describe: {problem}");
    }
    let mut rebuilt = http::Response::builder().status(status).version(version);
    if let Some(h) = rebuilt.headers_mut() {
        *h = headers;
    }
    reqwest::Response::from(rebuilt.body(body).expect("a response from its own parts"))
}

#[test]
fn the_checker_refuses_what_the_document_does_not_describe() {
    // a documented error body passes; the same status with a body of the wrong shape does not
    let problem = br#"{"type":"about:blank","title":"Not Found","status":404,"detail":"x"}"#;
    let ct = Some("application/problem+json");
    assert_eq!(check("GET", "/v1/datasets/abc", 404, ct, problem), Ok(()));
    assert!(check("GET", "/v1/datasets/abc", 404, ct, br#"{"status":"404"}"#).is_err());
    // a status the operation does not have, and a media type it does not give
    assert!(check("GET", "/v1/datasets/abc", 418, ct, problem).is_err());
    assert!(check("GET", "/v1/datasets/abc", 404, Some("text/plain"), b"x").is_err());
    // routes the document does not have are not its to describe
    assert_eq!(check("GET", "/nowhere", 404, None, b""), Ok(()));
}

/// A response as a raw HTTP/1.1 client read it (tests that speak over a socket what a client
/// library would not send): status, Content-Type and the body, de-chunked.
#[derive(Debug, Clone, PartialEq)]
pub struct RawResponse {
    pub status: u16,
    pub content_type: Option<String>,
    pub body: Vec<u8>,
}

/// The first response in `bytes`; None when they do not hold a whole status line and head
/// (the server closed the connection without an answer).
pub fn parse_raw(bytes: &[u8]) -> Option<RawResponse> {
    let end = bytes.windows(4).position(|w| w == b"\r\n\r\n")?;
    let head = std::str::from_utf8(&bytes[..end]).ok()?;
    let mut lines = head.split("\r\n");
    let status = lines.next()?.split_whitespace().nth(1)?.parse().ok()?;
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let header = |name: &str| {
        headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
    };
    let rest = &bytes[end + 4..];
    let chunked = header("transfer-encoding").is_some_and(|t| t.contains("chunked"));
    let body = match header("content-length").and_then(|n| n.parse::<usize>().ok()) {
        _ if chunked => dechunked(rest)?,
        Some(n) => rest.get(..n)?.to_vec(),
        None => rest.to_vec(),
    };
    Some(RawResponse {
        status,
        content_type: header("content-type"),
        body,
    })
}

/// A chunked body's data; None when it is cut short.
fn dechunked(mut rest: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    loop {
        let line_end = rest.windows(2).position(|w| w == b"\r\n")?;
        let size_text = std::str::from_utf8(&rest[..line_end]).ok()?;
        let size = usize::from_str_radix(size_text.split(';').next()?.trim(), 16).ok()?;
        rest = &rest[line_end + 2..];
        if size == 0 {
            return Some(out);
        }
        out.extend_from_slice(rest.get(..size)?);
        rest = rest.get(size + 2..)?;
    }
}

/// A raw response to `method path`, checked against the document as `checked` checks the
/// test client's: a test fails on what the document does not describe, and on bytes that
/// hold no whole response (a test that expects none does not call this).
pub fn check_raw(method: &str, path: &str, bytes: &[u8]) -> RawResponse {
    let Some(response) = parse_raw(bytes) else {
        panic!(
            "{method} {path}: no whole HTTP response in {:?}",
            String::from_utf8_lossy(bytes)
        );
    };
    let content_type = response.content_type.as_deref();
    if let Err(problem) = check(method, path, response.status, content_type, &response.body) {
        panic!("{method} {path} answered what the OpenAPI document does not describe: {problem}");
    }
    response
}

#[test]
fn raw_responses_are_parsed_and_checked_as_the_client_s() {
    let problem = r#"{"type":"about:blank","title":"Not Found","status":404,"detail":"x"}"#;
    let plain = format!(
        "HTTP/1.1 404 Not Found\r\ncontent-type: application/problem+json\r\n\
         content-length: {}\r\n\r\n{problem}",
        problem.len()
    );
    let r = check_raw("GET", "/v1/datasets/abc", plain.as_bytes());
    assert_eq!(r.status, 404);
    assert_eq!(r.body, problem.as_bytes());
    let (a, b) = problem.split_at(10);
    let chunked = format!(
        "HTTP/1.1 404 Not Found\r\nContent-Type: application/problem+json\r\n\
         Transfer-Encoding: chunked\r\n\r\n{:x}\r\n{a}\r\n{:x}\r\n{b}\r\n0\r\n\r\n",
        a.len(),
        b.len()
    );
    assert_eq!(parse_raw(chunked.as_bytes()), Some(r));
    assert_eq!(parse_raw(b"HTTP/1.1 200 OK\r\ncontent-le"), None);
}
