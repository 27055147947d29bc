//! The option reference pages `docs/<kind>.md`, written from the OpenAPI document: the options'
//! descriptions are the types' doc comments, so the pages, the document and the code agree.
//!
//! `aerorom docs DIR` writes them; a test checks that the committed pages are the ones the
//! committed document gives.

use serde_json::Value;

/// A job kind's options: its page, the schema that describes them, and where each option's
/// method is explained (`docs/methods/…`, by option name; `None`: the page of the kind).
struct Page {
    file: &'static str,
    title: &'static str,
    schema: &'static str,
    explained_in: &'static str,
    anchors: &'static [(&'static str, &'static str)],
}

const PAGES: [Page; 5] = [
    Page {
        file: "realize.md",
        title: "`realize` options",
        schema: "RealizeOptions",
        explained_in: "methods/model-selection.md",
        anchors: &[
            ("method", "methods/incumbents.md#method"),
            ("lags", "methods/incumbents.md#lags"),
            ("optimize_lags", "methods/incumbents.md#optimize_lags"),
            (
                "max_states",
                "methods/model-selection.md#max_states-and-target_error",
            ),
            (
                "target_error",
                "methods/model-selection.md#max_states-and-target_error",
            ),
            ("tolerance", "methods/loewner.md#tolerance"),
            ("tangential", "methods/loewner.md#tangential"),
            ("partition", "methods/loewner.md#partition"),
            ("form", "methods/loewner.md#form"),
            ("polynomial_degree", "methods/loewner.md#polynomial_degree"),
            ("pole_cutoff", "methods/loewner.md#pole_cutoff"),
            ("stabilize", "methods/stabilization.md#stabilize"),
            ("hinf_refit", "methods/stabilization.md#hinf_refit"),
            ("parametric", "methods/parametric.md#parametric"),
            ("imposed_poles", "methods/subspace.md#imposed_poles"),
            ("sidort_complement", "methods/subspace.md#sidort_complement"),
        ],
    },
    Page {
        file: "reduce.md",
        title: "`reduce` options",
        schema: "ReduceOptions",
        explained_in: "methods/reduction.md",
        anchors: &[],
    },
    Page {
        file: "discretize.md",
        title: "`discretize` options",
        schema: "DiscretizeOptions",
        explained_in: "methods/discretization.md",
        anchors: &[
            (
                "velocity",
                "methods/discretization.md#velocity-and-reference_length",
            ),
            (
                "reference_length",
                "methods/discretization.md#velocity-and-reference_length",
            ),
        ],
    },
    Page {
        file: "aeroelastic.md",
        title: "`aeroelastic` options",
        schema: "AeroelasticOptions",
        explained_in: "methods/aeroelastic.md",
        anchors: &[
            ("structure", "methods/aeroelastic.md#structure"),
            (
                "reference_length",
                "methods/aeroelastic.md#the-convention-reference_length-density-velocity",
            ),
            (
                "density",
                "methods/aeroelastic.md#the-convention-reference_length-density-velocity",
            ),
            (
                "velocity",
                "methods/aeroelastic.md#the-convention-reference_length-density-velocity",
            ),
            ("mach", "methods/aeroelastic.md#aeroelastic-jobs"),
        ],
    },
    Page {
        file: "flutter.md",
        title: "`flutter` options",
        schema: "FlutterOptions",
        explained_in: "methods/aeroelastic.md",
        anchors: &[
            ("structure", "methods/aeroelastic.md#structure"),
            (
                "reference_length",
                "methods/aeroelastic.md#the-convention-reference_length-density-velocity",
            ),
            (
                "density",
                "methods/aeroelastic.md#the-convention-reference_length-density-velocity",
            ),
            ("velocities", "methods/aeroelastic.md#flutter"),
            ("mach", "methods/aeroelastic.md#flutter"),
            ("method", "methods/aeroelastic.md#method-state_space-and-pk"),
            (
                "tolerance",
                "methods/aeroelastic.md#method-state_space-and-pk",
            ),
        ],
    },
];

/// Every page as (file name, Markdown), or the schema the document lacks.
pub fn pages(document: &Value) -> Result<Vec<(String, String)>, String> {
    PAGES
        .iter()
        .map(|page| Ok((page.file.to_string(), render(page, document)?)))
        .collect()
}

fn render(page: &Page, document: &Value) -> Result<String, String> {
    let schemas = &document["components"]["schemas"];
    let schema = &schemas[page.schema];
    let properties = schema["properties"]
        .as_object()
        .ok_or_else(|| format!("the document has no schema {} with properties", page.schema))?;
    let required: Vec<&str> = schema["required"]
        .as_array()
        .map(|r| r.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let mut out = format!(
        "# {}\n\n<!-- written by `aerorom docs docs/` from the OpenAPI document (the types' doc \
         comments); edit those, not this page -->\n\n{}\n\nIn the OpenAPI document: \
         `#/components/schemas/{}`. Unknown names are refused with a 422 naming the field.\n",
        page.title,
        one_paragraph(schema["description"].as_str().unwrap_or("")),
        page.schema,
    );
    for (name, property) in properties {
        let link = page
            .anchors
            .iter()
            .find(|(option, _)| option == name)
            .map_or_else(
                || format!("{}#{name}", page.explained_in),
                |(_, l)| l.to_string(),
            );
        let necessity = if required.contains(&name.as_str()) {
            "required"
        } else {
            "optional"
        };
        out.push_str(&format!(
            "\n## `{name}`\n\n{} — {necessity}. {} [How it works]({link}).\n",
            type_summary(property, schemas),
            one_paragraph(&description(property)),
        ));
    }
    Ok(out)
}

/// The description of a property, which utoipa puts beside a `$ref` or inside a nullable
/// `oneOf`.
fn description(property: &Value) -> String {
    if let Some(d) = property["description"].as_str() {
        return d.to_string();
    }
    property["oneOf"]
        .as_array()
        .into_iter()
        .flatten()
        .find_map(|variant| variant["description"].as_str())
        .unwrap_or("")
        .to_string()
}

/// Doc comments wrap at 100 columns; a page's paragraph is one line.
fn one_paragraph(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A short, readable type: `integer`, `number or null`, `one of "a", "b"`, `object (Name)`.
fn type_summary(property: &Value, schemas: &Value) -> String {
    if let Some(variants) = property["oneOf"].as_array() {
        let is_null = |v: &&Value| v["type"] == "null";
        let mut parts: Vec<String> = variants
            .iter()
            .filter(|v| !is_null(v))
            .map(|v| type_summary(v, schemas))
            .collect();
        if variants.iter().any(|v| is_null(&v)) {
            parts.push("null".to_string());
        }
        return parts.join(" or ");
    }
    if let Some(reference) = property["$ref"].as_str() {
        let name = reference.rsplit('/').next().unwrap_or(reference);
        let target = &schemas[name];
        return match target["enum"].as_array() {
            Some(values) => {
                let names: Vec<String> = values.iter().map(|v| format!("`{v}`")).collect();
                format!("one of {}", names.join(", "))
            }
            None if target["oneOf"].is_array() => type_summary(target, schemas),
            None => format!("object `{name}`"),
        };
    }
    match &property["type"] {
        Value::String(t) if t == "array" => {
            format!("array of {}", type_summary(&property["items"], schemas))
        }
        Value::String(t) => t.clone(),
        Value::Array(types) => {
            let names: Vec<&str> = types.iter().filter_map(Value::as_str).collect();
            match names.as_slice() {
                [t, "null"] if *t == "array" => format!(
                    "array of {} or null",
                    type_summary(&property["items"], schemas)
                ),
                _ => names.join(" or "),
            }
        }
        _ => "any".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_page_lists_every_option_with_its_type_meaning_and_link() {
        let document = json!({"components": {"schemas": {
            "Rule": {"type": "string", "enum": ["a", "b"]},
            "RealizeOptions": {
                "description": "Options of a\n`realize` job.",
                "required": ["order"],
                "properties": {
                    "order": {"type": "integer", "description": "How many\nstates."},
                    "stabilize": {"oneOf": [{"type": "null"},
                        {"$ref": "#/components/schemas/Rule", "description": "What to do."}]},
                    "band": {"type": ["array", "null"], "items": {"type": "number"}}
                }
            }
        }}});
        let page = render(&PAGES[0], &document).unwrap();
        assert!(page.contains("Options of a `realize` job."), "{page}");
        assert!(page.contains(
            "## `order`\n\ninteger — required. How many states. \
             [How it works](methods/model-selection.md#order)."
        ));
        assert!(page.contains(
            "## `stabilize`\n\none of `\"a\"`, `\"b\"` or null — optional. What to do. \
             [How it works](methods/stabilization.md#stabilize)."
        ));
        assert!(
            page.contains("array of number or null — optional."),
            "{page}"
        );
        assert!(render(&PAGES[1], &document).is_err());
    }
}
