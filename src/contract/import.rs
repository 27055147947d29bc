//! `POST /v1/models`: the imported state-space model as its typed body (continuous or
//! discrete time), checked with every problem reported at its field path.

use faer::Mat;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::contract::matrix::{matrix_from_rows, Entry};
use crate::contract::model::{Names, StoredModel};
use crate::contract::names::FrequencyUnit;
use crate::contract::problem::Errors;
use crate::contract::typed::parse_object;
use crate::contract::Problem;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::{Form, LinearModel, Model, StateSpace};

/// Body of `POST /v1/models`: a state-space model to import, in continuous or discrete time.
/// Matrices are arrays of rows: A is n × n with n ≥ 1, B n × m, C p × n, D (and D1, D2) p × m,
/// E n × n, with m, p ≥ 1 (sizes JSON Schema cannot relate: other sizes are a 422 naming the
/// matrix).
#[derive(Debug, Serialize, ToSchema)]
#[serde(untagged)]
pub enum ModelImport {
    Continuous(ContinuousModelImport),
    Discrete(DiscreteModelImport),
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContinuousTime {
    Continuous,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiscreteTime {
    Discrete,
}

/// The JSON null (a field that must be null or absent).
fn null_schema() -> utoipa::openapi::Object {
    utoipa::openapi::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::Null)
        .build()
}

/// A continuous-time model: H(s) = C (sE − A)⁻¹ B + D + D1 s + D2 s².
#[derive(Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "controller", "time": "continuous", "sampling_time": null, "frequency_unit": "rad/s",
    "inputs": ["y1", "y2"], "outputs": ["u1", "u2"], "E": null,
    "A": [[-1.0, 0.0], [0.0, -2.0]], "B": [[1.0, 0.0], [0.0, 1.0]],
    "C": [[1.0, 0.0], [0.0, 1.0]], "D": [[0.0, 0.0], [0.0, 0.0]], "D1": null, "D2": null
}))]
pub struct ContinuousModelImport {
    #[schema(min_length = 1, pattern = "\\S")]
    pub name: String,
    /// Absent: continuous.
    pub time: Option<ContinuousTime>,
    /// Null or absent in continuous time.
    #[schema(schema_with = null_schema)]
    pub sampling_time: Option<f64>,
    pub frequency_unit: Option<FrequencyUnit>,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    /// Null or omitted: the identity.
    #[serde(rename = "E")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub e: Option<Vec<Vec<Entry>>>,
    #[serde(rename = "A")]
    #[schema(min_items = 1, value_type = Vec<Vec<f64>>)]
    pub a: Vec<Vec<Entry>>,
    #[serde(rename = "B")]
    #[schema(min_items = 1, value_type = Vec<Vec<f64>>)]
    pub b: Vec<Vec<Entry>>,
    #[serde(rename = "C")]
    #[schema(min_items = 1, value_type = Vec<Vec<f64>>)]
    pub c: Vec<Vec<Entry>>,
    /// Null or omitted: zero.
    #[serde(rename = "D")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub d: Option<Vec<Vec<Entry>>>,
    #[serde(rename = "D1")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub d1: Option<Vec<Vec<Entry>>>,
    #[serde(rename = "D2")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub d2: Option<Vec<Vec<Entry>>>,
}

/// A discrete-time model with sampling time h: H(z) = C (zE − A)⁻¹ B + D.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "name": "sampled lag", "time": "discrete", "sampling_time": 0.05, "frequency_unit": "rad/s",
    "A": [[0.95]], "B": [[1.0]], "C": [[0.05]], "D": [[0.0]]
}))]
pub struct DiscreteModelImport {
    #[schema(min_length = 1, pattern = "\\S")]
    pub name: String,
    pub time: DiscreteTime,
    /// h in seconds.
    #[schema(exclusive_minimum = 0.0)]
    pub sampling_time: f64,
    pub frequency_unit: Option<FrequencyUnit>,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    /// Null or omitted: the identity.
    #[serde(rename = "E")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub e: Option<Vec<Vec<Entry>>>,
    #[serde(rename = "A")]
    #[schema(min_items = 1, value_type = Vec<Vec<f64>>)]
    pub a: Vec<Vec<Entry>>,
    #[serde(rename = "B")]
    #[schema(min_items = 1, value_type = Vec<Vec<f64>>)]
    pub b: Vec<Vec<Entry>>,
    #[serde(rename = "C")]
    #[schema(min_items = 1, value_type = Vec<Vec<f64>>)]
    pub c: Vec<Vec<Entry>>,
    /// Null or omitted: zero.
    #[serde(rename = "D")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub d: Option<Vec<Vec<Entry>>>,
    /// Null or absent in discrete time.
    #[serde(rename = "D1")]
    #[schema(schema_with = null_schema)]
    pub d1: Option<Vec<Vec<Entry>>>,
    /// Null or absent in discrete time.
    #[serde(rename = "D2")]
    #[schema(schema_with = null_schema)]
    pub d2: Option<Vec<Vec<Entry>>>,
}

/// The fields both variants share, by reference, once the variant is known.
struct ImportParts<'a> {
    name: &'a str,
    sampling_time: Option<f64>,
    unit: Option<FrequencyUnit>,
    inputs: Option<&'a [String]>,
    outputs: Option<&'a [String]>,
    e: Option<&'a [Vec<Entry>]>,
    a: &'a [Vec<Entry>],
    b: &'a [Vec<Entry>],
    c: &'a [Vec<Entry>],
    d: Option<&'a [Vec<Entry>]>,
    d1: Option<&'a [Vec<Entry>]>,
    d2: Option<&'a [Vec<Entry>]>,
}

impl ModelImport {
    /// Reads a body: `time` picks the variant (absent: continuous), serde reads its fields.
    fn parse(body: &Map<String, Value>, errors: &mut Errors) -> Option<ModelImport> {
        match body.get("time") {
            Some(Value::String(t)) if t == "discrete" => {
                parse_object(body, "", errors).map(ModelImport::Discrete)
            }
            None | Some(Value::Null) => parse_object(body, "", errors).map(ModelImport::Continuous),
            Some(Value::String(t)) if t == "continuous" => {
                parse_object(body, "", errors).map(ModelImport::Continuous)
            }
            Some(_) => {
                errors.push("time", "must be \"continuous\" or \"discrete\"");
                // the other fields are still read, as a continuous-time model's
                let mut rest = body.clone();
                rest.remove("time");
                parse_object::<ContinuousModelImport>(&rest, "", errors);
                None
            }
        }
    }

    fn parts(&self) -> ImportParts<'_> {
        match self {
            ModelImport::Continuous(m) => ImportParts {
                name: &m.name,
                sampling_time: None,
                unit: m.frequency_unit,
                inputs: m.inputs.as_deref(),
                outputs: m.outputs.as_deref(),
                e: m.e.as_deref(),
                a: &m.a,
                b: &m.b,
                c: &m.c,
                d: m.d.as_deref(),
                d1: m.d1.as_deref(),
                d2: m.d2.as_deref(),
            },
            ModelImport::Discrete(m) => ImportParts {
                name: &m.name,
                sampling_time: Some(m.sampling_time),
                unit: m.frequency_unit,
                inputs: m.inputs.as_deref(),
                outputs: m.outputs.as_deref(),
                e: m.e.as_deref(),
                a: &m.a,
                b: &m.b,
                c: &m.c,
                d: m.d.as_deref(),
                d1: None,
                d2: None,
            },
        }
    }

    /// The rules between fields that the types cannot say.
    fn check_fields(&self, errors: &mut Errors) {
        match self {
            ModelImport::Continuous(m) => {
                if m.sampling_time.is_some() {
                    errors.push(
                        "sampling_time",
                        "only for a discrete-time model (\"time\": \"discrete\"); null or absent here",
                    );
                }
            }
            ModelImport::Discrete(m) => {
                if !(m.sampling_time.is_finite() && m.sampling_time > 0.0) {
                    errors.push("sampling_time", "must be a positive number");
                }
                // D1 s + D2 s² are terms of a continuous-time model's polynomial part
                for (key, given) in [("D1", m.d1.is_some()), ("D2", m.d2.is_some())] {
                    if given {
                        errors.push(key, "only for a continuous-time model");
                    }
                }
            }
        }
        if self.parts().name.trim().is_empty() {
            errors.push("name", "is required: a non-empty string");
        }
    }
}

/// Validates the body of `POST /v1/models` into the model and its names.
pub fn import_model(v: &Value) -> Result<StoredModel, Problem> {
    let Some(body) = v.as_object() else {
        return Err(Problem::invalid_field(
            "",
            "the model must be a JSON object",
        ));
    };
    let mut errors = Errors::default();
    let typed = ModelImport::parse(body, &mut errors);
    let checked = typed.as_ref().and_then(|typed| {
        typed.check_fields(&mut errors);
        let parts = typed.parts();
        let ss = import_matrices(&parts, &mut errors);
        let inputs = checked_names(
            parts.inputs,
            "inputs",
            ss.as_ref().map(StateSpace::n_inputs),
            &mut errors,
        );
        let outputs = checked_names(
            parts.outputs,
            "outputs",
            ss.as_ref().map(StateSpace::n_outputs),
            &mut errors,
        );
        Some((parts, ss?, inputs, outputs))
    });
    errors.into_result("the model")?;
    let Some((parts, ss, inputs, outputs)) = checked else {
        return Err(Problem::invalid_field("A", "the matrices are incomplete"));
    };
    let time = match parts.sampling_time {
        Some(h) => TimeDomain::Discrete { sampling_time: h },
        None => TimeDomain::Continuous,
    };
    let (form, ode, descriptor) = if ss.e.is_some() {
        (Form::Descriptor, None, Some(ss))
    } else {
        (Form::Ode, Some(ss), None)
    };
    let model = Model::Linear(LinearModel {
        time,
        unit: parts.unit.unwrap_or(FrequencyUnit::RadPerS).into(),
        form,
        ode,
        descriptor,
        quality: None,
    });
    let names = Names {
        name: parts.name.to_string(),
        inputs,
        outputs,
    };
    StoredModel::from_model(&model, names).map_err(|e| Problem::invalid_field("", e.to_string()))
}

fn import_matrices(parts: &ImportParts, errors: &mut Errors) -> Option<StateSpace> {
    let a = matrix_from_rows(parts.a, "A", None, None, errors)?;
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
    let b = matrix_from_rows(parts.b, "B", Some(n), None, errors);
    let c = matrix_from_rows(parts.c, "C", None, Some(n), errors);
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
    let d = match parts.d {
        Some(rows) => matrix_from_rows(rows, "D", Some(p), Some(m), errors)?,
        None => Mat::zeros(p, m),
    };
    let optional = |rows: Option<&[Vec<Entry>]>, key: &str, r, c, errors: &mut Errors| match rows {
        Some(rows) => matrix_from_rows(rows, key, Some(r), Some(c), errors).map(Some),
        None => Some(None),
    };
    let e = optional(parts.e, "E", n, n, errors)?;
    let d1 = optional(parts.d1, "D1", p, m, errors)?;
    let d2 = optional(parts.d2, "D2", p, m, errors)?;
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

fn checked_names(
    names: Option<&[String]>,
    key: &str,
    expected: Option<usize>,
    errors: &mut Errors,
) -> Option<Vec<String>> {
    let names = names?;
    match expected {
        Some(e) if names.len() != e => {
            errors.push(
                key,
                format!("has {} names but the model has {e}", names.len()),
            );
            None
        }
        _ => Some(names.to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn lag() -> Value {
        json!({"name": "lag", "A": [[-1.0]], "B": [[1.0]], "C": [[1.0]]})
    }

    fn refused(body: &Value) -> Vec<String> {
        match import_model(body) {
            Ok(_) => panic!("accepted: {body}"),
            Err(p) => p.errors.iter().map(|e| e.field.clone()).collect(),
        }
    }

    #[test]
    fn a_minimal_continuous_and_a_discrete_model_are_read() {
        let model = import_model(&lag()).unwrap();
        assert_eq!((model.time(), model.order()), ("continuous", 1));
        let mut discrete = lag();
        discrete["time"] = json!("discrete");
        discrete["sampling_time"] = json!(0.05);
        let model = import_model(&discrete).unwrap();
        assert_eq!(
            (model.time(), model.sampling_time()),
            ("discrete", Some(0.05))
        );
    }

    #[test]
    fn every_wrong_field_is_named() {
        let cases = [
            (json!({"A": [[-1.0, "NaN"]]}), "A[0][1]"),
            (json!({"A": [[-1.0, 0.0], [0.0]]}), "A[1]"),
            (json!({"B": [[1.0], [2.0]]}), "B"),
            (json!({"D1": [[1.0, 2.0]]}), "D1[0]"),
            (json!({"time": "sampled"}), "time"),
            (json!({"sampling_time": 0.1}), "sampling_time"),
            (json!({"name": " "}), "name"),
            (json!({"colour": "red"}), "colour"),
            (json!({"inputs": ["u", "v"]}), "inputs"),
            (json!({"A": []}), "A"),
        ];
        for (change, field) in cases {
            let mut body = lag();
            for (k, v) in change.as_object().unwrap() {
                body[k] = v.clone();
            }
            assert!(
                refused(&body).contains(&field.to_string()),
                "{body} → {field}"
            );
        }
        let mut discrete = lag();
        discrete["time"] = json!("discrete");
        assert_eq!(refused(&discrete), ["sampling_time"]);
        discrete["sampling_time"] = json!(-1.0);
        discrete["D2"] = json!([[0.0]]);
        assert_eq!(refused(&discrete), ["sampling_time", "D2"]);
    }
}
