//! The documentation a newcomer reads (issue 23 item 10): the option pages are the ones the
//! committed OpenAPI document gives, and every relative link of the README and docs/ lands on
//! a file and, with #anchor, on a heading of it (GitHub's anchor rule).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use aerorom::service::option_docs::pages;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_option_pages_are_written_from_the_committed_document() {
    let text = std::fs::read_to_string(root().join("openapi/openapi.json")).unwrap();
    let document: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pages = pages(&document).unwrap();
    assert_eq!(pages.len(), 5);
    for (file, expected) in pages {
        let path = root().join("docs").join(&file);
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == expected,
            "docs/{file} is not what the document gives: run `cargo run -- docs docs/`"
        );
    }
}

/// GitHub's anchor of a heading: lower case, letters, digits, spaces, '-' and '_' kept, spaces
/// to '-'; code marks and link targets dropped.
fn slug(heading: &str) -> String {
    let mut text = String::new();
    let mut rest = heading;
    // [text](target) → text
    while let Some(open) = rest.find("](") {
        let close = rest[open..].find(')').map_or(rest.len(), |c| open + c + 1);
        text.push_str(&rest[..open]);
        rest = &rest[close..];
    }
    text.push_str(rest);
    text.trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The text of a Markdown file without fenced code blocks.
fn prose(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut in_code = false;
    let mut lines = Vec::new();
    for line in text.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
        } else if !in_code {
            lines.push(line.to_string());
        }
    }
    lines
}

fn anchors(path: &Path) -> HashSet<String> {
    let mut seen = std::collections::HashMap::<String, usize>::new();
    let mut result = HashSet::new();
    for line in prose(path) {
        let hashes = line.chars().take_while(|c| *c == '#').count();
        if (1..=6).contains(&hashes) && line[hashes..].starts_with(' ') {
            let s = slug(line[hashes..].trim_end_matches('#'));
            let n = seen.entry(s.clone()).or_insert(0);
            result.insert(if *n == 0 { s } else { format!("{s}-{n}") });
            *n += 1;
        }
    }
    result
}

/// Relative link targets `](target)` outside code spans.
fn links(path: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for line in prose(path) {
        let outside_code: String = line.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        let mut rest = outside_code.as_str();
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let end = rest.find([')', ' ']).unwrap_or(rest.len());
            let target = &rest[..end];
            if !target.contains(':') && !target.is_empty() {
                found.push(target.to_string());
            }
        }
    }
    found
}

fn markdown_files(dir: &Path, into: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            markdown_files(&path, into);
        } else if path.extension().is_some_and(|e| e == "md") {
            into.push(path);
        }
    }
}

#[test]
fn every_relative_link_of_the_readme_and_docs_resolves() {
    let mut files = vec![root().join("README.md")];
    markdown_files(&root().join("docs"), &mut files);
    let mut broken = Vec::new();
    let mut checked = 0;
    for file in &files {
        for target in links(file) {
            checked += 1;
            let (path, anchor) = target.split_once('#').unwrap_or((&target, ""));
            let dest = if path.is_empty() {
                file.clone()
            } else {
                file.parent().unwrap().join(path)
            };
            if !dest.exists() {
                broken.push(format!("{}: {target}: no such file", file.display()));
            } else if !anchor.is_empty() && !anchors(&dest).contains(anchor) {
                broken.push(format!("{}: {target}: no such heading", file.display()));
            }
        }
    }
    assert!(
        checked > 50,
        "only {checked} links found: the scan is broken"
    );
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

#[test]
fn the_anchor_rule_is_githubs() {
    assert_eq!(
        slug("`max_states` and `target_error`"),
        "max_states-and-target_error"
    );
    assert_eq!(
        slug("The convention: `reference_length`, `density`, `velocity`"),
        "the-convention-reference_length-density-velocity"
    );
    assert_eq!(slug("See [the API](x.md) now"), "see-the-api-now");
}
