//! The `realize` options of API.md: strict parsing (an unknown name is an error, so a typo never
//! falls back to a default), defaults resolved, and the resolved form recorded on jobs.

use serde_json::{json, Map, Value};

use crate::contract::matrix::finite_number;
use crate::contract::problem::Errors;
use crate::contract::Problem;
use crate::numerics::jobs::{Comparison, RealizeJob};
use crate::numerics::models::quality::Refinement;
use crate::numerics::parametric::Method;
use crate::numerics::realization::lags::Lags;
use crate::numerics::realization::minimal_state::START_ITERATIONS;
use crate::numerics::realization::realize::{FitMethod, Selection, Weighting};
use crate::numerics::{self, Form, Partition, Stabilize, Tangential};

const NAMES: [&str; 23] = [
    "method",
    "refinement",
    "refinement_iterations",
    "smoothing",
    "max_validation_ratio",
    "order",
    "states",
    "max_states",
    "target_error",
    "lags",
    "optimize_lags",
    "weighting",
    "validation",
    "compare",
    "tolerance",
    "tangential",
    "partition",
    "form",
    "polynomial_degree",
    "pole_cutoff",
    "stabilize",
    "hinf_refit",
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
    let (order, selection) = size_rule(body, &mut errors);
    let mut engine = numerics::RealizeOptions {
        method: method(body, &mut errors),
        order,
        selection,
        ..Default::default()
    };
    engine.tolerance = tolerance(body.get("tolerance"), &mut errors);
    engine.weighting = choice(body, "weighting", engine.weighting, &WEIGHTING, &mut errors);
    engine.validate = flag(body, "validation", true, &mut errors);
    engine.smoothing = match body.get("smoothing").map(finite_number) {
        None => 0.0,
        Some(Ok(w)) if w >= 0.0 => w,
        Some(_) => {
            errors.push("options.smoothing", "must be a number ≥ 0");
            0.0
        }
    };
    engine.max_validation_ratio = match body.get("max_validation_ratio") {
        None => engine.max_validation_ratio,
        Some(Value::Null) => None,
        Some(v) => match finite_number(v) {
            Ok(r) if r >= 1.0 => Some(r),
            _ => {
                errors.push(
                    "options.max_validation_ratio",
                    "must be a number ≥ 1 (held-out error over fit error), or null for no bound",
                );
                engine.max_validation_ratio
            }
        },
    };
    engine.refinement = refinement(body, &engine, &mut errors);
    let compare = compare(body.get("compare"), &mut errors);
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
    engine.hinf_refit = flag(body, "hinf_refit", false, &mut errors);
    if engine.hinf_refit && engine.stabilize != Stabilize::Hinf {
        errors.push("options.hinf_refit", "goes with \"stabilize\": \"hinf\"");
    }
    if engine.hinf_refit && engine.form == Form::Descriptor {
        errors.push(
            "options.hinf_refit",
            "refits the ODE form; the descriptor form is the projection itself",
        );
    }
    engine.polynomial_degree = degree(body.get("polynomial_degree"), &mut errors);
    engine.pole_cutoff = cutoff(body.get("pole_cutoff"), &mut errors);
    let parametric = parametric(body.get("parametric"), &mut errors);
    if parametric.is_some() && engine.stabilize == Stabilize::Hinf {
        errors.push(
            "options.stabilize",
            "\"hinf\" is for non-parametric datasets: the optimal RH∞ projection changes the \
             number of poles from one Mach value to the next; use \"mirror\" or \"drop\"",
        );
    }
    if parametric.is_some() && engine.method != FitMethod::Loewner {
        errors.push(
            "options.method",
            "parametric models are built with the Loewner framework (\"loewner\")",
        );
    }
    if parametric.is_some() && compare.is_some() {
        errors.push("options.compare", "only for a non-parametric dataset");
    }
    errors.into_result("the options")?;
    Ok(RealizeJob {
        options: engine,
        parametric,
        compare,
    })
}

const REFINEMENTS: [&str; 5] = [
    "auto",
    "minimax",
    "least_squares",
    "minimum_state_start",
    "roger_start",
];

/// `refinement` and `refinement_iterations`: the stage of a minimal-state fit to return, for
/// a Loewner fit with a number of states (`states`, `max_states`, `order: "auto"`).
fn refinement(
    body: &Map<String, Value>,
    engine: &numerics::RealizeOptions,
    errors: &mut Errors,
) -> Option<Refinement> {
    let name = match body.get("refinement") {
        None => "auto",
        Some(v) => match v.as_str().filter(|n| REFINEMENTS.contains(n)) {
            Some(n) => n,
            None => {
                errors.push(
                    "options.refinement",
                    format!("must be one of {}", REFINEMENTS.join(", ")),
                );
                "auto"
            }
        },
    };
    let iterations = match body.get("refinement_iterations") {
        None => 0,
        Some(v) => match v.as_u64().filter(|n| *n as usize <= START_ITERATIONS) {
            Some(n) if name.ends_with("_start") => n as usize,
            Some(_) => {
                errors.push(
                    "options.refinement_iterations",
                    "only with \"refinement\": \"minimum_state_start\" or \"roger_start\"",
                );
                0
            }
            None => {
                errors.push(
                    "options.refinement_iterations",
                    format!("must be an integer from 0 to {START_ITERATIONS}"),
                );
                0
            }
        },
    };
    let explicit = name != "auto";
    if explicit && engine.method != FitMethod::Loewner {
        errors.push(
            "options.refinement",
            "only for \"method\": \"loewner\" (the incumbents have no stages)",
        );
    }
    if explicit && engine.selection == Selection::Loewner {
        errors.push(
            "options.refinement",
            "applies to fits with a number of states (`states`, `max_states`, `order`: \"auto\"), \
             not to the Loewner step's `order` or `tolerance`",
        );
    }
    match name {
        "minimax" => Some(Refinement::Minimax),
        "least_squares" => Some(Refinement::LeastSquares),
        "minimum_state_start" => Some(Refinement::MinimumStateStart { iterations }),
        "roger_start" => Some(Refinement::RogerStart { iterations }),
        _ => None,
    }
}

const WEIGHTING: [(&str, Weighting); 2] = [
    ("relative", Weighting::Relative),
    ("absolute", Weighting::Absolute),
];
const METHODS: [&str; 3] = ["loewner", "minimum_state", "roger"];

fn method(body: &Map<String, Value>, errors: &mut Errors) -> FitMethod {
    let spec = body
        .get("lags")
        .map_or_else(LagsOption::default, |v| lags(v, errors));
    let name = match body.get("method") {
        None => "loewner",
        Some(v) => match v.as_str().filter(|n| METHODS.contains(n)) {
            Some(n) => n,
            None => {
                errors.push(
                    "options.method",
                    "must be \"loewner\", \"minimum_state\" or \"roger\"",
                );
                "loewner"
            }
        },
    };
    if name != "minimum_state" {
        if body.contains_key("optimize_lags") {
            errors.push(
                "options.optimize_lags",
                "only for \"method\": \"minimum_state\"",
            );
        }
        if spec.optimize.is_some() {
            errors.push(
                "options.lags.optimize",
                "only for \"method\": \"minimum_state\"",
            );
        }
    }
    match name {
        "minimum_state" => FitMethod::MinimumState {
            optimize_lags: optimize_lags(body, spec.optimize, errors),
            lags: spec.lags,
        },
        "roger" => FitMethod::Roger { lags: spec.lags },
        _ => {
            if body.contains_key("lags") {
                errors.push(
                    "options.lags",
                    "only for \"method\": \"minimum_state\" or \"roger\"",
                );
            }
            FitMethod::Loewner
        }
    }
}

/// `lags` as given: the roots (None: as many as `states` asks, or chosen by held-out error)
/// and, in the object form, whether to optimize them.
#[derive(Default)]
struct LagsOption {
    lags: Option<Lags>,
    optimize: Option<bool>,
}

/// `lags`: a count ≥ 1, a list of distinct positive roots, or an object
/// `{"count": n | "roots": [...], "optimize": bool}` (either of count and roots, or neither).
fn lags(v: &Value, errors: &mut Errors) -> LagsOption {
    let Some(object) = v.as_object() else {
        return LagsOption {
            lags: lag_roots(v, "options.lags", errors),
            optimize: None,
        };
    };
    for key in object
        .keys()
        .filter(|k| !["count", "roots", "optimize"].contains(&k.as_str()))
    {
        errors.push(
            format!("options.lags.{key}"),
            "unknown: `lags` takes `count` or `roots`, and `optimize`",
        );
    }
    let count = object.get("count").and_then(|c| match c.as_u64() {
        Some(n) if n >= 1 => Some(Lags::Count(n as usize)),
        _ => {
            errors.push("options.lags.count", "must be an integer ≥ 1");
            None
        }
    });
    let roots = object.get("roots").and_then(|r| match r.as_array() {
        Some(_) => lag_roots(r, "options.lags.roots", errors),
        None => {
            errors.push("options.lags.roots", "must be a list of positive lag roots");
            None
        }
    });
    if object.contains_key("count") && object.contains_key("roots") {
        errors.push(
            "options.lags",
            "give `count` or `roots`, not both (the roots fix the count)",
        );
    }
    let optimize = object.get("optimize").and_then(|o| match o {
        Value::Bool(b) => Some(*b),
        _ => {
            errors.push("options.lags.optimize", "must be true or false");
            None
        }
    });
    LagsOption {
        lags: count.or(roots),
        optimize,
    }
}

/// A lag count ≥ 1 or a non-empty list of positive roots at `field`.
fn lag_roots(v: &Value, field: &str, errors: &mut Errors) -> Option<Lags> {
    if let Some(n) = v.as_u64().filter(|n| *n >= 1) {
        return Some(Lags::Count(n as usize));
    }
    let roots: Option<Vec<f64>> = v.as_array().and_then(|a| {
        a.iter()
            .map(|x| finite_number(x).ok().filter(|r| *r > 0.0))
            .collect()
    });
    match roots {
        Some(r) if !r.is_empty() => Some(Lags::Roots(r)),
        _ => {
            errors.push(
                field,
                "must be a number of lags (integer ≥ 1) or a list of positive lag roots",
            );
            None
        }
    }
}

/// `lags.optimize`, or its shorthand `optimize_lags`; both given must agree.
fn optimize_lags(body: &Map<String, Value>, in_lags: Option<bool>, errors: &mut Errors) -> bool {
    let shorthand = body
        .contains_key("optimize_lags")
        .then(|| flag(body, "optimize_lags", false, errors));
    match (in_lags, shorthand) {
        (Some(a), Some(b)) if a != b => {
            errors.push(
                "options.optimize_lags",
                "contradicts `lags.optimize`: give one of them",
            );
            a
        }
        (a, b) => a.or(b).unwrap_or(false),
    }
}

fn flag(body: &Map<String, Value>, key: &str, default: bool, errors: &mut Errors) -> bool {
    match body.get(key) {
        None => default,
        Some(Value::Bool(b)) => *b,
        Some(_) => {
            errors.push(format!("options.{key}"), "must be true or false");
            default
        }
    }
}

fn count(body: &Map<String, Value>, key: &str, errors: &mut Errors) -> Option<usize> {
    let v = body.get(key)?;
    match v.as_u64().filter(|n| *n >= 1) {
        Some(n) => Some(n as usize),
        None => {
            errors.push(format!("options.{key}"), "must be an integer ≥ 1");
            None
        }
    }
}

/// `order`, `states`, `max_states`, `target_error`, `tolerance`: at most one way to size the
/// model. Without any, "auto"; with only `tolerance`, the tolerance rule as before.
fn size_rule(body: &Map<String, Value>, errors: &mut Errors) -> (Option<usize>, Selection) {
    let states = count(body, "states", errors);
    let max_states = count(body, "max_states", errors);
    let target = body
        .get("target_error")
        .and_then(|v| match finite_number(v) {
            Ok(t) if t > 0.0 => Some(t),
            _ => {
                errors.push("options.target_error", "must be a positive number");
                None
            }
        });
    if target.is_some() && !body.contains_key("max_states") {
        errors.push("options.target_error", "goes with `max_states`");
    }
    if states.is_some() && body.contains_key("max_states") {
        errors.push(
            "options.max_states",
            "give `states` or `max_states`, not both",
        );
    }
    let sized = states.is_some() || max_states.is_some();
    let order = match body.get("order") {
        Some(Value::String(s)) if s == "auto" => return (None, auto(states, max_states, target)),
        Some(v @ Value::Number(_)) if sized => {
            let _ = order(Some(v), errors);
            errors.push(
                "options.order",
                "the Loewner order and a number of states exclude each other: give one",
            );
            return (None, auto(states, max_states, target));
        }
        // the descriptor form is the Loewner realization: without a size, its tolerance rule
        None if sized
            || !(body.contains_key("tolerance")
                || body.get("form").and_then(Value::as_str) == Some("descriptor")) =>
        {
            return (None, auto(states, max_states, target))
        }
        other => order(other, errors),
    };
    (order, Selection::Loewner)
}

fn auto(states: Option<usize>, max_states: Option<usize>, target: Option<f64>) -> Selection {
    match (states, max_states) {
        (Some(s), _) => Selection::States(s),
        (None, Some(max)) => Selection::MaxStates { max, target },
        (None, None) => Selection::Auto,
    }
}

/// `compare`: `{"methods": [...], "states": [...]}`, every method at every number of states.
fn compare(v: Option<&Value>, errors: &mut Errors) -> Option<Comparison> {
    let v = v?;
    let Some(map) = v.as_object() else {
        errors.push(
            "options.compare",
            "must be an object {\"methods\", \"states\"}",
        );
        return None;
    };
    for key in map
        .keys()
        .filter(|k| !["methods", "states"].contains(&k.as_str()))
    {
        errors.push(format!("options.compare.{key}"), "unknown option");
    }
    let methods: Option<Vec<FitMethod>> = map
        .get("methods")
        .and_then(Value::as_array)
        .filter(|a| !a.is_empty())
        .and_then(|a| {
            a.iter()
                .map(|m| m.as_str().and_then(method_named))
                .collect()
        });
    if methods.is_none() {
        errors.push(
            "options.compare.methods",
            "must be a non-empty list of \"loewner\", \"minimum_state\", \"roger\"",
        );
    }
    let states: Option<Vec<usize>> = map
        .get("states")
        .and_then(Value::as_array)
        .filter(|a| !a.is_empty() && a.len() <= MAX_COMPARED_SIZES)
        .and_then(|a| {
            a.iter()
                .map(|s| s.as_u64().filter(|n| *n >= 1).map(|n| n as usize))
                .collect()
        });
    if states.is_none() {
        errors.push(
            "options.compare.states",
            format!("must be a list of 1 to {MAX_COMPARED_SIZES} integers ≥ 1"),
        );
    }
    Some(Comparison {
        methods: methods?,
        states: states?,
    })
}

/// A comparison refits every cell once per held-out fold: a bound keeps a job finite.
pub const MAX_COMPARED_SIZES: usize = 16;

pub fn method_named(name: &str) -> Option<FitMethod> {
    match name {
        "loewner" => Some(FitMethod::Loewner),
        "minimum_state" => Some(FitMethod::MinimumState {
            lags: None,
            optimize_lags: false,
        }),
        "roger" => Some(FitMethod::Roger { lags: None }),
        _ => None,
    }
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
const STABILIZE: [(&str, Stabilize); 5] = [
    ("mirror", Stabilize::Mirror),
    ("relocate", Stabilize::Relocate),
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
                errors.push("options.order", "must be an integer ≥ 1, \"auto\" or null");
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
    let mut v = json!({
        "method": e.method.as_str(),
        "order": match e.selection {
            Selection::Loewner => json!(e.order),
            _ => json!("auto"),
        },
        "tolerance": e.tolerance,
        "tangential": name_of(&TANGENTIAL, e.tangential),
        "partition": name_of(&PARTITION, e.partition),
        "form": e.form.as_str(),
        "polynomial_degree": e.polynomial_degree,
        "pole_cutoff": e.pole_cutoff,
        "stabilize": e.stabilize.as_str(),
        "hinf_refit": e.hinf_refit,
        "parametric": options.parametric.map(|m| json!({"method": name_of(&PARAMETRIC, m), "interpolation": "lagrange"})),
        "weighting": e.weighting.as_str(),
        "validation": e.validate,
        "smoothing": e.smoothing,
        "max_validation_ratio": e.max_validation_ratio,
        "refinement": e.refinement.map_or("auto", Refinement::as_str),
    });
    if let Some(n) = e.refinement.and_then(Refinement::iterations) {
        v["refinement_iterations"] = json!(n);
    }
    match e.selection {
        Selection::States(s) => v["states"] = json!(s),
        Selection::MaxStates { max, target } => {
            v["max_states"] = json!(max);
            if let Some(t) = target {
                v["target_error"] = json!(t);
            }
        }
        _ => {}
    }
    match &e.method {
        FitMethod::MinimumState {
            lags: l,
            optimize_lags,
        } => {
            // the object form, which alone says both
            let mut spec = json!({"optimize": optimize_lags});
            match l {
                Some(Lags::Count(n)) => spec["count"] = json!(n),
                Some(Lags::Roots(r)) => spec["roots"] = json!(r),
                None => {}
            }
            v["lags"] = spec;
        }
        FitMethod::Roger { lags: Some(l) } => v["lags"] = lags_json(l),
        _ => {}
    }
    if let Some(c) = &options.compare {
        v["compare"] = json!({
            "methods": c.methods.iter().map(FitMethod::as_str).collect::<Vec<_>>(),
            "states": c.states,
        });
    }
    v
}

fn lags_json(lags: &Lags) -> Value {
    match lags {
        Lags::Count(n) => json!(n),
        Lags::Roots(r) => json!(r),
    }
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
