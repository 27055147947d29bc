//! `/docs`: a self-contained page that renders `/openapi.json` with a little vanilla
//! JavaScript. Nothing is loaded from elsewhere, so it works on a machine without internet.
//!
//! It is served with a Content-Security-Policy that allows exactly its own inline script and
//! style (by their SHA-256, CSP level 2) and requests to this origin: an injected script or
//! style, an inline handler or a request elsewhere is refused by the browser.

use std::sync::OnceLock;

use base64::Engine as _;
use sha2::{Digest, Sha256};

/// The page's Content-Security-Policy, computed once from the page itself.
pub fn content_security_policy() -> &'static str {
    static POLICY: OnceLock<String> = OnceLock::new();
    POLICY.get_or_init(|| {
        let script = inline_block(PAGE, "<script>", "</script>");
        let style = inline_block(PAGE, "<style>", "</style>");
        format!(
            "default-src 'none'; script-src '{}'; style-src '{}'; connect-src 'self'; \
             img-src 'self'; form-action 'none'; base-uri 'none'; frame-ancestors 'none'",
            source_hash(script),
            source_hash(style)
        )
    })
}

/// The text between the first `open` and the next `close` (empty if absent).
fn inline_block<'a>(page: &'a str, open: &str, close: &str) -> &'a str {
    page.split_once(open)
        .and_then(|(_, rest)| rest.split_once(close))
        .map_or("", |(inside, _)| inside)
}

fn source_hash(text: &str) -> String {
    let digest = Sha256::digest(text.as_bytes());
    format!(
        "sha256-{}",
        base64::engine::general_purpose::STANDARD.encode(digest)
    )
}

pub const PAGE: &str = r##"<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>aerorom API</title>
<style>
 body { font: 15px/1.45 system-ui, sans-serif; margin: 0; color: #1d2330; background: #f6f7f9; }
 header { background: #1d2b45; color: #fff; padding: 14px 24px; }
 header h1 { margin: 0; font-size: 20px; } header p { margin: 4px 0 0; opacity: .8; }
 main { max-width: 1100px; margin: 0 auto; padding: 16px 24px 48px; }
 h2 { margin: 28px 0 8px; text-transform: capitalize; }
 details.op { background: #fff; border: 1px solid #d8dce3; border-radius: 6px; margin: 6px 0; }
 details.op > summary { cursor: pointer; padding: 8px 12px; list-style: none; display: flex; gap: 12px; align-items: baseline; }
 .m { font: bold 12px monospace; color: #fff; border-radius: 4px; padding: 2px 8px; min-width: 52px; text-align: center; }
 .get { background: #2f6fd6; } .post { background: #1f9d55; } .delete { background: #c53030; } .put, .patch { background: #b7791f; }
 .path { font-family: monospace; font-weight: 600; } .sum { color: #555; }
 .body { padding: 4px 16px 14px; border-top: 1px solid #eef0f3; }
 table { border-collapse: collapse; margin: 6px 0; } td, th { border: 1px solid #e2e5ea; padding: 3px 8px; text-align: left; vertical-align: top; font-size: 13px; }
 pre { background: #0f1626; color: #dfe6f3; padding: 10px; border-radius: 5px; overflow: auto; max-height: 420px; font-size: 12.5px; }
 textarea { width: 100%; min-height: 110px; font: 12.5px monospace; }
 input { font: 13px monospace; } button { margin-top: 6px; padding: 4px 14px; cursor: pointer; }
 .schema { font: 12.5px monospace; } .schema ul { margin: 0; padding-left: 18px; } .t { color: #7a4fc2; } .d { color: #666; font-family: system-ui; }
 #err { color: #c53030; }
 #plot-image { max-width: 100%; background: #fff; border: 1px solid #d8dce3; }
</style>
</head>
<body>
<header><h1 id="title">aerorom API</h1><p id="desc">Loading /openapi.json …</p></header>
<main><p id="err"></p>
<section id="plots">
<h2>Plots</h2>
<p>Every model has SVG pictures at <code>/v1/models/{id}/plots/{kind}.svg</code>, with
<code>kind</code> one of <code>bode</code>, <code>sigma</code>, <code>poles</code>,
<code>singular-values</code>, <code>error</code> and, for a parametric model, <code>mach-sweep</code>.
Options: <code>mach</code> (parametric models), <code>frequencies=lo,hi</code> (in the model's unit),
<code>channels=1-2,3-1</code> (bode), <code>entry=2-1</code> (mach-sweep); see
<a href="#get_model_plot">get_model_plot</a>.</p>
<form id="plot-form">
 <input id="plot-model" placeholder="model id" size="38">
 <select id="plot-kind"><option>bode</option><option>sigma</option><option>poles</option>
  <option>singular-values</option><option>error</option><option>mach-sweep</option></select>
 <input id="plot-query" placeholder="options, e.g. mach=0.5&amp;channels=1-1" size="36">
 <button type="submit">Show</button> <a id="plot-link" href="#" hidden>open the SVG</a>
</form>
<p id="plot-error"></p>
<img id="plot-image" alt="" hidden>
</section>
<div id="ops"></div></main>
<script>
"use strict";
let DOC = null;
const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) { if (k === "class") e.className = v; else e.setAttribute(k, v); }
  for (const k of kids) e.append(k instanceof Node ? k : document.createTextNode(String(k)));
  return e;
};
const deref = (s) => {
  for (let i = 0; s && s.$ref && i < 32; i++) s = DOC.components.schemas[s.$ref.split("/").pop()];
  return s || {};
};
const typeName = (s) => {
  if (!s) return "";
  if (s.$ref) {
    const target = deref(s);
    return target.enum ? typeName(target) : s.$ref.split("/").pop();
  }
  if (s.oneOf || s.anyOf) return (s.oneOf || s.anyOf).map(typeName).join(" | ");
  if (s.enum) return s.enum.map((v) => JSON.stringify(v)).join(" | ");
  let t = Array.isArray(s.type) ? s.type.join(" | ") : (s.type || "any");
  if (s.items) t = t.replace("array", "array of " + typeName(s.items));
  return t;
};
function schemaTree(s, depth = 0, seen = new Set()) {
  const ref = s && s.$ref; s = deref(s);
  if (ref) { if (seen.has(ref) || depth > 6) return el("span", { class: "t" }, ref.split("/").pop()); seen = new Set(seen).add(ref); }
  if (s.oneOf || s.anyOf) {
    const alts = (s.oneOf || s.anyOf).filter((a) => a.type !== "null");
    if (alts.length === 1) return schemaTree(alts[0], depth, seen);
  }
  if (s.items && (s.type === "array" || (Array.isArray(s.type) && s.type.includes("array")))) {
    const inner = deref(s.items);
    if (inner.properties) return el("div", {}, el("span", { class: "t" }, "array of"), schemaTree(s.items, depth + 1, seen));
  }
  if (!s.properties) return el("span", { class: "t" }, typeName(s));
  const ul = el("ul");
  const req = new Set(s.required || []);
  for (const [name, p] of Object.entries(s.properties)) {
    const li = el("li", {}, el("b", {}, name), req.has(name) ? "" : "?", ": ");
    const dp = deref(p), nested = dp.properties || (dp.items && deref(dp.items).properties) ||
      ((p.oneOf || p.anyOf || []).some((a) => a.$ref && deref(a).properties));
    li.append(nested ? schemaTree(p, depth + 1, seen) : el("span", { class: "t" }, typeName(p)));
    if (p.description) li.append(" ", el("span", { class: "d" }, p.description));
    ul.append(li);
  }
  return ul;
}
function tryIt(path, method, op) {
  const box = el("div");
  const params = op.parameters || [];
  const inputs = {};
  for (const p of params) {
    inputs[p.name] = el("input", { placeholder: p.in + (p.required ? ", required" : "") });
    box.append(el("div", {}, el("code", {}, p.name + " "), inputs[p.name]));
  }
  let body = null;
  const content = op.requestBody && op.requestBody.content && op.requestBody.content["application/json"];
  if (content) {
    body = el("textarea");
    const ex = content.example || deref(content.schema).example;
    body.value = ex ? JSON.stringify(ex, null, 2) : "{}";
    box.append(body);
  }
  const out = el("pre", { hidden: "" });
  const send = el("button", {}, "Send");
  send.onclick = async () => {
    let url = path;
    const query = new URLSearchParams();
    for (const p of params) {
      const v = inputs[p.name].value;
      if (p.in === "path") url = url.replace("{" + p.name + "}", encodeURIComponent(v));
      else if (v !== "") query.append(p.name, v);
    }
    if ([...query].length) url += "?" + query;
    const init = { method: method.toUpperCase(), headers: {} };
    if (body) { init.body = body.value; init.headers["Content-Type"] = "application/json"; }
    out.hidden = false; out.textContent = "…";
    try {
      const r = await fetch(url, init);
      const text = await r.text();
      let shown = text;
      try { shown = JSON.stringify(JSON.parse(text), null, 2); } catch (_) {}
      const loc = r.headers.get("Location");
      out.textContent = r.status + " " + r.statusText + (loc ? "\nLocation: " + loc : "") + "\n\n" + shown;
    } catch (e) { out.textContent = String(e); }
  };
  box.append(send, out);
  return box;
}
function operation(path, method, op) {
  const body = el("div", { class: "body" });
  if (op.description) body.append(el("p", {}, op.description));
  if (op.parameters && op.parameters.length) {
    const t = el("table", {}, el("tr", {}, el("th", {}, "parameter"), el("th", {}, "in"), el("th", {}, "type"), el("th", {}, "description")));
    for (const p of op.parameters) t.append(el("tr", {}, el("td", {}, el("code", {}, p.name)), el("td", {}, p.in), el("td", {}, typeName(p.schema)), el("td", {}, p.description || "")));
    body.append(el("h4", {}, "Parameters"), t);
  }
  const content = op.requestBody && op.requestBody.content;
  if (content) for (const [type, c] of Object.entries(content)) body.append(el("h4", {}, "Request body (" + type + ")"), el("div", { class: "schema" }, schemaTree(c.schema)));
  const rt = el("table", {}, el("tr", {}, el("th", {}, "status"), el("th", {}, "description"), el("th", {}, "body")));
  for (const [code, r] of Object.entries(op.responses || {})) {
    const cell = el("td", { class: "schema" });
    for (const [type, c] of Object.entries(r.content || {})) cell.append(el("div", {}, el("i", {}, type)), schemaTree(c.schema));
    rt.append(el("tr", {}, el("td", {}, code), el("td", {}, r.description || ""), cell));
  }
  body.append(el("h4", {}, "Responses"), rt, el("h4", {}, "Try it"), tryIt(path, method, op));
  return el("details", { class: "op", id: op.operationId || (method + path) },
    el("summary", {}, el("span", { class: "m " + method }, method.toUpperCase()), el("span", { class: "path" }, path), el("span", { class: "sum" }, op.summary || "")),
    body);
}
async function main() {
  try {
    DOC = await (await fetch("/openapi.json")).json();
  } catch (e) { document.getElementById("err").textContent = "cannot load /openapi.json: " + e; return; }
  document.getElementById("title").textContent = DOC.info.title + " — API version " + DOC.info.version + " (OpenAPI " + DOC.openapi + ")";
  document.getElementById("desc").textContent = DOC.info.description || "";
  const byTag = new Map((DOC.tags || []).map((t) => [t.name, []]));
  for (const [path, item] of Object.entries(DOC.paths))
    for (const [method, op] of Object.entries(item)) {
      const tag = (op.tags && op.tags[0]) || "other";
      if (!byTag.has(tag)) byTag.set(tag, []);
      byTag.get(tag).push(operation(path, method, op));
    }
  const root = document.getElementById("ops");
  for (const [tag, ops] of byTag) if (ops.length) root.append(el("h2", {}, tag), ...ops);
  // /docs#create_dataset links to one operation, opened.
  const linked = location.hash && document.getElementById(decodeURIComponent(location.hash.slice(1)));
  if (linked) { linked.open = true; linked.scrollIntoView(); }
}
main();
// The plots form: the picture itself, or the problem document the service answered.
document.getElementById("plot-form").onsubmit = async (event) => {
  event.preventDefault();
  const id = document.getElementById("plot-model").value.trim();
  const kind = document.getElementById("plot-kind").value;
  const query = document.getElementById("plot-query").value.trim();
  const url = "/v1/models/" + encodeURIComponent(id) + "/plots/" + kind + ".svg" + (query ? "?" + query : "");
  const image = document.getElementById("plot-image"), error = document.getElementById("plot-error");
  const link = document.getElementById("plot-link");
  const r = await fetch(url);
  if (!r.ok) { image.hidden = true; link.hidden = true; error.textContent = r.status + ": " + await r.text(); return; }
  error.textContent = ""; image.src = url; image.hidden = false; link.href = url; link.hidden = false;
};
</script>
</body>
</html>
"##;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_policy_allows_exactly_the_one_script_and_style_of_the_page() {
        assert_eq!(PAGE.matches("<script").count(), 1);
        assert_eq!(PAGE.matches("<style").count(), 1);
        assert!(
            !PAGE.contains(" style=\""),
            "inline style attributes need 'unsafe-inline'"
        );
        assert!(!PAGE.contains(" onclick=") && !PAGE.contains(" onsubmit="));
        let policy = content_security_policy();
        assert!(!policy.contains("unsafe"));
        // SHA-256 of "" is a known constant: the blocks found are not empty
        assert!(!policy.contains("47DEQpj8HBSa+/TImW+5JCeuQeRkm5NMpJWZG3hSuFU="));
        assert_eq!(policy.matches("'sha256-").count(), 2);
    }
}
