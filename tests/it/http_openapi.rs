//! The OpenAPI document: the committed file is the generated one, the served one too, and
//! every path and field API.md names is in it.

use std::collections::BTreeSet;

use crate::support::server::Server;
use serde_json::Value;

fn committed() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    std::fs::read_to_string(path).unwrap_or_else(|e| {
        panic!("{path}: {e}; run `cargo run -- openapi > openapi/openapi.json`")
    })
}

fn generated() -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .arg("openapi")
        .output()
        .expect("run aerorom openapi");
    assert!(out.status.success());
    String::from_utf8(out.stdout).expect("UTF-8")
}

#[test]
fn committed_document_is_the_generated_one() {
    let generated: Value = serde_json::from_str(&generated()).expect("generated JSON");
    let committed: Value = serde_json::from_str(&committed()).expect("committed JSON");
    assert!(
        generated == committed,
        "openapi/openapi.json is stale: run `cargo run -- openapi > openapi/openapi.json`"
    );
    assert_eq!(generated["openapi"], "3.1.0");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn served_document_is_the_generated_one() {
    let server = Server::start(&[]);
    let served = server.get_json("/openapi.json").await;
    let generated: Value = serde_json::from_str(&generated()).unwrap();
    assert_eq!(served, generated);
}

/// Every property name, enum value and parameter name anywhere in the document.
fn names(v: &Value, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(map) => {
            if let Some(Value::Object(props)) = map.get("properties") {
                out.extend(props.keys().cloned());
            }
            if let Some(Value::Array(values)) = map.get("enum") {
                out.extend(values.iter().filter_map(Value::as_str).map(String::from));
            }
            if let (Some(Value::String(name)), Some(_)) = (map.get("name"), map.get("in")) {
                out.insert(name.clone());
            }
            map.values().for_each(|x| names(x, out));
        }
        Value::Array(items) => items.iter().for_each(|x| names(x, out)),
        _ => {}
    }
}

fn is_identifier(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

/// Quoted identifiers of API.md: field names and enum values of the contract. The example
/// names of inputs and outputs are data, not fields.
fn api_md_names(text: &str) -> BTreeSet<String> {
    const EXAMPLE_DATA: [&str; 8] = [
        "theta",
        "beta",
        "c_l",
        "c_m_theta",
        "c_m_beta",
        "y1",
        "y2",
        "u1",
    ];
    let mut out = BTreeSet::new();
    for (i, piece) in text.split('"').enumerate() {
        if i % 2 == 1
            && is_identifier(piece)
            && !EXAMPLE_DATA.contains(&piece)
            && piece != "u2"
            && piece != "controller"
        {
            out.insert(piece.to_string());
        }
    }
    // The option names of the realize table and the query parameters, written in backticks.
    for line in text.lines().filter(|l| l.starts_with("| `")) {
        let name = line
            .trim_start_matches("| `")
            .split('`')
            .next()
            .unwrap_or("");
        if is_identifier(name) {
            out.insert(name.to_string());
        }
    }
    for q in ["limit", "cursor", "status", "mach", "form"] {
        assert!(
            text.contains(&format!("{q}=")),
            "API.md no longer names ?{q}="
        );
        out.insert(q.to_string());
    }
    out
}

/// `METHOD /path` pairs of API.md.
fn api_md_paths(text: &str) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for piece in text.split('`') {
        let mut words = piece.split_whitespace();
        if let (Some(method), Some(path), None) = (words.next(), words.next(), words.next()) {
            if ["GET", "POST", "DELETE", "PUT", "PATCH"].contains(&method) && path.starts_with('/')
            {
                let path = path.split('?').next().unwrap_or(path);
                out.insert((method.to_lowercase(), path.to_string()));
            }
        }
    }
    out
}

#[test]
fn every_path_and_field_of_api_md_is_documented() {
    let api = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/API.md"))
        .expect("tests/data/API.md (a copy of ../shared/API.md)");
    let doc: Value = serde_json::from_str(&generated()).unwrap();

    let paths = api_md_paths(&api);
    assert!(paths.len() >= 19, "API.md paths parsed: {paths:?}");
    let awaited_paths: BTreeSet<&str> = PATHS_AWAITING_AN_OPEN_ISSUE
        .iter()
        .map(|(path, _)| *path)
        .collect();
    for (method, path) in &paths {
        let (path, alternatives) = path_parameter_of_alternatives(path);
        let operation = &doc["paths"][&path][method];
        if awaited_paths.contains(path.as_str()) {
            assert!(
                !operation.is_object(),
                "{path} is documented now: remove it from PATHS_AWAITING_AN_OPEN_ISSUE"
            );
            continue;
        }
        assert!(
            operation.is_object(),
            "{} {path} of API.md is not in the document",
            method.to_uppercase()
        );
        // `{a,b,c}` in API.md: each of a, b, c is a value of the path parameter
        let values = operation["parameters"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|p| p["in"] == "path" && p["name"] == "kind")
            .map(|p| resolve(&doc, &p["schema"])["enum"].clone())
            .next()
            .unwrap_or(Value::Null);
        for a in &alternatives {
            assert!(
                values.as_array().is_some_and(|v| v.iter().any(|x| x == a)),
                "{path}: {a} of API.md is not a value of its kind parameter ({values})"
            );
        }
    }

    let mut documented = BTreeSet::new();
    names(&doc, &mut documented);
    let wanted = api_md_names(&api);
    assert!(wanted.len() > 60, "API.md names parsed: {wanted:?}");
    let missing: BTreeSet<&str> = wanted.difference(&documented).map(String::as_str).collect();
    let awaited: BTreeSet<&str> = AWAITING_AN_OPEN_ISSUE
        .iter()
        .map(|(name, _)| *name)
        .collect();
    let unexplained: Vec<_> = missing.difference(&awaited).collect();
    assert!(
        unexplained.is_empty(),
        "named in API.md but not in the document: {unexplained:?}"
    );
    let landed: Vec<_> = awaited.difference(&missing).collect();
    assert!(
        landed.is_empty(),
        "now documented, remove from AWAITING_AN_OPEN_ISSUE: {landed:?}"
    );
}

/// A path segment `{a,b,c}.svg` of API.md is the document's `{kind}.svg` with values a, b, c.
fn path_parameter_of_alternatives(path: &str) -> (String, Vec<String>) {
    let mut alternatives = Vec::new();
    let segments: Vec<String> = path
        .split('/')
        .map(
            |segment| match segment.split_once('{').zip(segment.split_once('}')) {
                Some(((before, inner), (_, after))) if inner.contains(',') => {
                    let inner = inner.split('}').next().unwrap_or("");
                    alternatives.extend(inner.split(',').map(str::to_string));
                    format!("{before}{{kind}}{after}")
                }
                _ => segment.to_string(),
            },
        )
        .collect();
    (segments.join("/"), alternatives)
}

/// A schema, with a `$ref` to the document's components followed.
fn resolve<'a>(doc: &'a Value, schema: &'a Value) -> &'a Value {
    match schema["$ref"].as_str() {
        Some(r) => {
            let name = r.rsplit('/').next().unwrap_or("");
            &doc["components"]["schemas"][name]
        }
        None => schema,
    }
}

/// Paths API.md already gives for work that has not landed, with the issue that builds it;
/// like the names below, each goes when its issue lands.
const PATHS_AWAITING_AN_OPEN_ISSUE: &[(&str, u32)] = &[];

/// Names API.md already gives for work that has not landed, with the issue that builds it.
/// The service must not advertise what it does not do; each entry goes when its issue lands
/// (the test fails until it is removed).
const AWAITING_AN_OPEN_ISSUE: &[(&str, u32)] = &[];
