//! The `realize` options of API.md: strict parsing (an unknown name is an error, so a typo never
//! falls back to a default), defaults resolved, and the resolved form recorded on jobs.

use serde_json::{json, Map, Value};

use crate::contract::matrix::finite_number;
use crate::contract::problem::Errors;
use crate::contract::Problem;
use crate::numerics::jobs::RealizeJob;
use crate::numerics::parametric::Method;
use crate::numerics::{self, Form, Partition, Stabilize, Tangential};

const NAMES: [&str; 10] = [
    "method",
    "order",
    "tolerance",
    "tangential",
    "partition",
    "form",
    "polynomial_degree",
    "pole_cutoff",
    "stabilize",
    "parametric",
];

/// Resolved `realize` options: the engine's, plus the parametric choice.
pub type RealizeOptions = RealizeJob;

const PARAMETRIC: [(&str, Method); 2] = [
    ("global_basis", Method::GlobalBasis),
    ("tm_interpolation", Method::TmInterpolation),
];

/// Parses `options` (absent or null: all defaults). Field paths are `options.<name>`.
pub fn parse_realize_options(v: Option<&Value>) -> Result<RealizeOptions, Problem> {
    let empty = Map::new();
    let body = match v {
        None | Some(Value::Null) => &empty,
        Some(Value::Object(map)) => map,
        Some(_) => return Err(Problem::invalid_field("options", "must be a JSON object")),
    };
    let mut errors = Errors::default();
    for key in body.keys().filter(|k| !NAMES.contains(&k.as_str())) {
        errors.push(
            format!("options.{key}"),
            format!("unknown option; the options are: {}", NAMES.join(", ")),
        );
    }
    let mut engine = numerics::RealizeOptions::default();
    if let Some(v) = body.get("method") {
        if v.as_str() != Some("loewner") {
            errors.push("options.method", "must be \"loewner\"");
        }
    }
    engine.order = order(body.get("order"), &mut errors);
    engine.tolerance = tolerance(body.get("tolerance"), &mut errors);
    engine.tangential = choice(
        body,
        "tangential",
        engine.tangential,
        &TANGENTIAL,
        &mut errors,
    );
    engine.partition = choice(body, "partition", engine.partition, &PARTITION, &mut errors);
    engine.form = choice(body, "form", engine.form, &FORM, &mut errors);
    engine.stabilize = choice(body, "stabilize", engine.stabilize, &STABILIZE, &mut errors);
    engine.polynomial_degree = degree(body.get("polynomial_degree"), &mut errors);
    engine.pole_cutoff = cutoff(body.get("pole_cutoff"), &mut errors);
    if engine.stabilize == Stabilize::Hinf {
        errors.push(
            "options.stabilize",
            "\"hinf\" (optimal RH∞ projection, paper 002 §2.2) needs the Lyapunov solvers, which \
             this version does not have yet; use \"mirror\", \"drop\" or \"none\"",
        );
    }
    let parametric = parametric(body.get("parametric"), &mut errors);
    errors.into_result("the options")?;
    Ok(RealizeJob {
        options: engine,
        parametric,
    })
}

const TANGENTIAL: [(&str, Tangential); 4] = [
    ("auto", Tangential::Auto),
    ("block", Tangential::Block),
    ("random", Tangential::Random),
    ("svd", Tangential::Svd),
];
const PARTITION: [(&str, Partition); 2] = [
    ("alternate", Partition::Alternate),
    ("halves", Partition::Halves),
];
const FORM: [(&str, Form); 2] = [("ode", Form::Ode), ("descriptor", Form::Descriptor)];
const STABILIZE: [(&str, Stabilize); 4] = [
    ("mirror", Stabilize::Mirror),
    ("drop", Stabilize::Drop),
    ("hinf", Stabilize::Hinf),
    ("none", Stabilize::None),
];

fn choice<T: Copy>(
    body: &Map<String, Value>,
    key: &str,
    default: T,
    table: &[(&str, T)],
    errors: &mut Errors,
) -> T {
    let Some(v) = body.get(key) else {
        return default;
    };
    match table.iter().find(|(name, _)| Some(*name) == v.as_str()) {
        Some((_, value)) => *value,
        None => {
            let names: Vec<String> = table.iter().map(|(n, _)| format!("\"{n}\"")).collect();
            errors.push(
                format!("options.{key}"),
                format!("must be one of {}", names.join(", ")),
            );
            default
        }
    }
}

fn order(v: Option<&Value>, errors: &mut Errors) -> Option<usize> {
    match v {
        None | Some(Value::Null) => None,
        Some(v) => match v.as_u64() {
            Some(n) if n >= 1 => Some(n as usize),
            _ => {
                errors.push("options.order", "must be an integer ≥ 1 or null");
                None
            }
        },
    }
}

fn tolerance(v: Option<&Value>, errors: &mut Errors) -> f64 {
    let default = numerics::RealizeOptions::default().tolerance;
    match v.map(finite_number) {
        None => default,
        Some(Ok(t)) if t > 0.0 && t < 1.0 => t,
        Some(_) => {
            errors.push("options.tolerance", "must be a number in (0, 1)");
            default
        }
    }
}

fn degree(v: Option<&Value>, errors: &mut Errors) -> usize {
    match v {
        None => 2,
        Some(v) => match v.as_u64() {
            Some(d) if d <= 2 => d as usize,
            _ => {
                errors.push("options.polynomial_degree", "must be 0, 1 or 2");
                2
            }
        },
    }
}

fn cutoff(v: Option<&Value>, errors: &mut Errors) -> Option<f64> {
    match v {
        None | Some(Value::Null) => None,
        Some(v) => match finite_number(v) {
            Ok(c) if c > 0.0 => Some(c),
            _ => {
                errors.push("options.pole_cutoff", "must be a positive number");
                None
            }
        },
    }
}

fn parametric(v: Option<&Value>, errors: &mut Errors) -> Option<Method> {
    let v = match v {
        None | Some(Value::Null) => return None,
        Some(v) => v,
    };
    let Some(map) = v.as_object() else {
        errors.push(
            "options.parametric",
            "must be an object {\"method\", \"interpolation\"}",
        );
        return None;
    };
    for key in map
        .keys()
        .filter(|k| !["method", "interpolation"].contains(&k.as_str()))
    {
        errors.push(format!("options.parametric.{key}"), "unknown option");
    }
    if let Some(i) = map.get("interpolation") {
        if i.as_str() != Some("lagrange") {
            errors.push("options.parametric.interpolation", "must be \"lagrange\"");
        }
    }
    let method = map.get("method").and_then(Value::as_str);
    match PARAMETRIC.iter().find(|(name, _)| Some(*name) == method) {
        Some((_, m)) => Some(*m),
        None => {
            errors.push(
                "options.parametric.method",
                "must be \"global_basis\" or \"tm_interpolation\"",
            );
            None
        }
    }
}

/// The options as recorded on a job: every default filled in.
pub fn resolved_options_json(options: &RealizeOptions) -> Value {
    let e = &options.options;
    json!({
        "method": "loewner",
        "order": e.order,
        "tolerance": e.tolerance,
        "tangential": name_of(&TANGENTIAL, e.tangential),
        "partition": name_of(&PARTITION, e.partition),
        "form": e.form.as_str(),
        "polynomial_degree": e.polynomial_degree,
        "pole_cutoff": e.pole_cutoff,
        "stabilize": e.stabilize.as_str(),
        "parametric": options.parametric.map(|m| json!({"method": name_of(&PARAMETRIC, m), "interpolation": "lagrange"})),
    })
}

fn name_of<T: PartialEq + Copy>(table: &[(&'static str, T)], value: T) -> &'static str {
    table
        .iter()
        .find(|(_, v)| *v == value)
        .map_or("", |(n, _)| *n)
}

/// The options must fit the dataset: `parametric` exactly for parametric data.
pub fn check_against_dataset(
    options: &RealizeOptions,
    parametric_data: bool,
) -> Result<(), Problem> {
    match (options.parametric.is_some(), parametric_data) {
        (true, false) => Err(Problem::invalid_field(
            "options.parametric",
            "only for a parametric dataset",
        )),
        (false, true) => Err(Problem::invalid_field(
            "options.parametric",
            "is required for a parametric dataset: {\"method\": \"global_basis\"} or {\"method\": \"tm_interpolation\"}",
        )),
        _ => Ok(()),
    }
}
