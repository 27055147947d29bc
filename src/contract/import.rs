//! `POST /v1/models`: validation of an imported state-space model, every problem reported with
//! its field path.

use faer::Mat;
use serde_json::Value;

use crate::contract::matrix::{finite_number, read_matrix};
use crate::contract::model::{Names, StoredModel};
use crate::contract::problem::Errors;
use crate::contract::Problem;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::{Form, FrequencyUnit, LinearModel, Model, StateSpace};

const IMPORT_FIELDS: [&str; 13] = [
    "name",
    "time",
    "sampling_time",
    "frequency_unit",
    "inputs",
    "outputs",
    "E",
    "A",
    "B",
    "C",
    "D",
    "D1",
    "D2",
];

/// Validates the body of `POST /v1/models` into the model and its names.
pub fn import_model(v: &Value) -> Result<StoredModel, Problem> {
    let Some(body) = v.as_object() else {
        return Err(Problem::invalid_field(
            "",
            "the model must be a JSON object",
        ));
    };
    let mut errors = Errors::default();
    for key in body.keys().filter(|k| !IMPORT_FIELDS.contains(&k.as_str())) {
        errors.push(key.clone(), "unknown field");
    }
    let name = match body.get("name") {
        Some(Value::String(s)) if !s.trim().is_empty() => s.clone(),
        _ => {
            errors.push("name", "is required: a non-empty string");
            String::new()
        }
    };
    let time = match body.get("time").map(|t| t.as_str()) {
        None | Some(Some("continuous")) => "continuous",
        Some(Some("discrete")) => "discrete",
        _ => {
            errors.push("time", "must be \"continuous\" or \"discrete\"");
            "continuous"
        }
    };
    let sampling_time = match body.get("sampling_time") {
        None | Some(Value::Null) => None,
        Some(v) => match finite_number(v) {
            Ok(h) if h > 0.0 => Some(h),
            _ => {
                errors.push("sampling_time", "must be a positive number");
                None
            }
        },
    };
    if time == "discrete" && sampling_time.is_none() {
        errors.push("sampling_time", "is required for a discrete-time model");
    }
    if time == "continuous" && sampling_time.is_some() {
        errors.push(
            "sampling_time",
            "only for a discrete-time model (\"time\": \"discrete\"); null or absent here",
        );
    }
    if time == "discrete" {
        // D1 s + D2 s² are terms of a continuous-time model's polynomial part
        for key in ["D1", "D2"] {
            if body.get(key).is_some_and(|v| !v.is_null()) {
                errors.push(key, "only for a continuous-time model");
            }
        }
    }
    let unit = match body.get("frequency_unit") {
        None | Some(Value::Null) => FrequencyUnit::RadPerS,
        Some(v) => v
            .as_str()
            .and_then(FrequencyUnit::parse)
            .unwrap_or_else(|| {
                errors.push("frequency_unit", "must be \"hz\", \"rad/s\" or \"reduced\"");
                FrequencyUnit::RadPerS
            }),
    };
    let ss = import_matrices(body, &mut errors);
    let inputs = import_names(
        body,
        "inputs",
        ss.as_ref().map(StateSpace::n_inputs),
        &mut errors,
    );
    let outputs = import_names(
        body,
        "outputs",
        ss.as_ref().map(StateSpace::n_outputs),
        &mut errors,
    );
    errors.into_result("the model")?;
    let ss = ss.ok_or_else(|| Problem::invalid_field("A", "the matrices are incomplete"))?;
    let time = match sampling_time {
        Some(h) if time == "discrete" => TimeDomain::Discrete { sampling_time: h },
        _ => TimeDomain::Continuous,
    };
    let (form, ode, descriptor) = if ss.e.is_some() {
        (Form::Descriptor, None, Some(ss))
    } else {
        (Form::Ode, Some(ss), None)
    };
    let model = Model::Linear(LinearModel {
        time,
        unit,
        form,
        ode,
        descriptor,
        quality: None,
    });
    StoredModel::from_model(
        &model,
        Names {
            name,
            inputs,
            outputs,
        },
    )
    .map_err(|e| Problem::invalid_field("", e.to_string()))
}

fn import_matrices(
    body: &serde_json::Map<String, Value>,
    errors: &mut Errors,
) -> Option<StateSpace> {
    let required = |key: &str, errors: &mut Errors| {
        let v = body.get(key);
        if v.is_none_or(Value::is_null) {
            errors.push(key, "is required");
        }
        v.filter(|v| !v.is_null())
    };
    let a = required("A", errors).and_then(|v| read_matrix(v, "A", None, None, errors))?;
    let n = a.nrows();
    if a.ncols() != n && n > 0 {
        errors.push("A", "must be square");
        return None;
    }
    if n == 0 {
        // B and C of a model without states have no rows and columns to give it inputs and
        // outputs: a 0 × 0 model describes nothing
        errors.push(
            "A",
            "must have at least one state (a 0 × 0 model has no inputs or outputs)",
        );
        return None;
    }
    let b = required("B", errors).and_then(|v| read_matrix(v, "B", Some(n), None, errors));
    let c = required("C", errors).and_then(|v| read_matrix(v, "C", None, Some(n), errors));
    let (b, c) = (b?, c?);
    let (p, m) = (c.nrows(), b.ncols());
    if m == 0 {
        errors.push("B", "must have at least one column (one per input)");
    }
    if p == 0 {
        errors.push("C", "must have at least one row (one per output)");
    }
    if m == 0 || p == 0 {
        return None;
    }
    let d = match body.get("D").filter(|v| !v.is_null()) {
        Some(v) => read_matrix(v, "D", Some(p), Some(m), errors)?,
        None => Mat::zeros(p, m),
    };
    let optional =
        |key: &str, rows, cols, errors: &mut Errors| match body.get(key).filter(|v| !v.is_null()) {
            Some(v) => read_matrix(v, key, Some(rows), Some(cols), errors).map(Some),
            None => Some(None),
        };
    let e = optional("E", n, n, errors)?;
    let d1 = optional("D1", p, m, errors)?;
    let d2 = optional("D2", p, m, errors)?;
    Some(StateSpace {
        e,
        a,
        b,
        c,
        d,
        d1,
        d2,
    })
}

fn import_names(
    body: &serde_json::Map<String, Value>,
    key: &str,
    expected: Option<usize>,
    errors: &mut Errors,
) -> Option<Vec<String>> {
    let v = body.get(key).filter(|v| !v.is_null())?;
    let names: Option<Vec<String>> = v
        .as_array()
        .and_then(|l| l.iter().map(|n| n.as_str().map(str::to_string)).collect());
    match (names, expected) {
        (None, _) => {
            errors.push(key, "must be an array of strings");
            None
        }
        (Some(n), Some(e)) if n.len() != e => {
            errors.push(key, format!("has {} names but the model has {e}", n.len()));
            None
        }
        (Some(n), _) => Some(n),
    }
}
