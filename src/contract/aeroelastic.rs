//! The `aeroelastic` and `flutter` options of issue 22 (tests/data/API.md, "Aeroelastic
//! options"), the flutter result document, and the `simulate` request ("Time responses"):
//! strict parsing with field paths, the checks against the input at POST time, and the runs
//! through the engine's entry points.

use faer::Mat;
use serde_json::{json, Map, Value};

use crate::contract::dataset::Dataset;
use crate::contract::flutter_result::FlutterResult;
use crate::contract::jobs::engine_problem;
use crate::contract::matrix::{finite_number, matrix_json, number, read_matrix};
use crate::contract::model::StoredModel;
use crate::contract::problem::Errors;
use crate::contract::reduce::ModelFacts;
use crate::contract::Problem;
use crate::numerics::aeroelastic::{Flight, Structure, StructureInput};
use crate::numerics::jobs::{self, AeroelasticJob, FlutterJob, FlutterMethod};
use crate::numerics::models::simulate::{simulate, Response};
use crate::numerics::{Error, Monitor};

const AEROELASTIC_NAMES: [&str; 5] = [
    "structure",
    "reference_length",
    "density",
    "velocity",
    "mach",
];
const FLUTTER_NAMES: [&str; 7] = [
    "structure",
    "reference_length",
    "density",
    "velocities",
    "mach",
    "method",
    "tolerance",
];
const STRUCTURE_NAMES: [&str; 5] = [
    "mass",
    "stiffness",
    "damping",
    "damping_ratios",
    "output_scale",
];

/// p-k convergence in k (relative) when `tolerance` is not given: NASTRAN's PK default EPS is
/// 1e-3 on k; 1e-8 costs a few more iterations of a 2n_s eigenvalue problem and leaves the
/// flutter speed limited by the data's interpolation, not by the iteration.
pub const DEFAULT_PK_TOLERANCE: f64 = 1e-8;
/// Most velocities of one flutter job (`{"from", "to", "count"}` or a list).
pub const MAX_VELOCITIES: usize = 10_000;
/// Most time steps of one simulate request (issue 22: "up to 10⁶ steps per request").
pub const MAX_STEPS: usize = 1_000_000;

fn object<'a>(v: Option<&'a Value>, field: &str) -> Result<&'a Map<String, Value>, Problem> {
    static EMPTY: std::sync::OnceLock<Map<String, Value>> = std::sync::OnceLock::new();
    match v {
        None | Some(Value::Null) => Ok(EMPTY.get_or_init(Map::new)),
        Some(Value::Object(map)) => Ok(map),
        Some(_) => Err(Problem::invalid_field(field, "must be a JSON object")),
    }
}

fn unknown(body: &Map<String, Value>, names: &[&str], prefix: &str, errors: &mut Errors) {
    for key in body.keys().filter(|k| !names.contains(&k.as_str())) {
        errors.push(
            format!("{prefix}.{key}"),
            format!("unknown option; the options are: {}", names.join(", ")),
        );
    }
}

fn given<'a>(body: &'a Map<String, Value>, key: &str) -> Option<&'a Value> {
    body.get(key).filter(|v| !v.is_null())
}

fn positive(v: &Value, field: &str, what: &str, errors: &mut Errors) -> Option<f64> {
    match finite_number(v) {
        Ok(x) if x > 0.0 => Some(x),
        _ => {
            errors.push(field, format!("must be {what}"));
            None
        }
    }
}

fn required_positive(body: &Map<String, Value>, key: &str, what: &str, errors: &mut Errors) -> f64 {
    let field = format!("options.{key}");
    match given(body, key) {
        None => {
            errors.push(field, format!("is required: {what}"));
            1.0
        }
        Some(v) => positive(v, &field, what, errors).unwrap_or(1.0),
    }
}

fn number_list(v: &Value, field: &str, errors: &mut Errors) -> Option<Vec<f64>> {
    let Some(list) = v.as_array() else {
        errors.push(field, "must be an array of numbers");
        return None;
    };
    let mut out = Vec::with_capacity(list.len());
    for (i, x) in list.iter().enumerate() {
        match finite_number(x) {
            Ok(x) => out.push(x),
            Err(message) => {
                errors.push(format!("{field}[{i}]"), message);
                return None;
            }
        }
    }
    Some(out)
}

/// `structure` (required): M and K required, C, ζ and the output scale optional. Sizes and
/// definiteness are checked against the input by the engine (`Structure::new`).
fn parse_structure(body: &Map<String, Value>, errors: &mut Errors) -> StructureInput {
    let empty = || StructureInput {
        mass: Mat::identity(1, 1),
        stiffness: Mat::identity(1, 1),
        damping: None,
        damping_ratios: None,
        output_scale: None,
    };
    let Some(v) = given(body, "structure") else {
        errors.push(
            "options.structure",
            "is required: {\"mass\": M, \"stiffness\": K} (n_s × n_s, the model's first n_s \
             inputs and outputs), optionally \"damping\", \"damping_ratios\", \"output_scale\"",
        );
        return empty();
    };
    let Some(s) = v.as_object() else {
        errors.push("options.structure", "must be a JSON object");
        return empty();
    };
    unknown(s, &STRUCTURE_NAMES, "options.structure", errors);
    let matrix = |key: &str, errors: &mut Errors| -> Option<Mat<f64>> {
        let field = format!("options.structure.{key}");
        let m = read_matrix(given(s, key)?, &field, None, None, errors)?;
        if m.nrows() != m.ncols() || m.nrows() == 0 {
            errors.push(
                field,
                format!(
                    "must be a non-empty square matrix, is {} × {}",
                    m.nrows(),
                    m.ncols()
                ),
            );
            return None;
        }
        Some(m)
    };
    for key in ["mass", "stiffness"] {
        if given(s, key).is_none() {
            errors.push(format!("options.structure.{key}"), "is required");
        }
    }
    let mass = matrix("mass", errors);
    let stiffness = matrix("stiffness", errors);
    let damping = matrix("damping", errors);
    let damping_ratios = given(s, "damping_ratios")
        .and_then(|v| number_list(v, "options.structure.damping_ratios", errors));
    let output_scale = given(s, "output_scale")
        .and_then(|v| number_list(v, "options.structure.output_scale", errors));
    match (mass, stiffness) {
        (Some(mass), Some(stiffness)) => StructureInput {
            mass,
            stiffness,
            damping,
            damping_ratios,
            output_scale,
        },
        _ => empty(),
    }
}

fn parse_mach(v: &Value, field: &str, errors: &mut Errors) -> Option<f64> {
    match finite_number(v) {
        Ok(m) if (0.0..1.0).contains(&m) => Some(m),
        _ => {
            errors.push(field, "must be a Mach number in [0, 1)");
            None
        }
    }
}

/// Options of an `aeroelastic` job.
pub fn parse_aeroelastic_options(v: Option<&Value>) -> Result<AeroelasticJob, Problem> {
    let body = object(v, "options")?;
    let mut errors = Errors::default();
    unknown(body, &AEROELASTIC_NAMES, "options", &mut errors);
    let structure = parse_structure(body, &mut errors);
    let reference_length = required_positive(
        body,
        "reference_length",
        "the reference length b of k = ωb/V (NASTRAN's REFC/2), > 0",
        &mut errors,
    );
    let density = required_positive(body, "density", "the air density ρ, > 0", &mut errors);
    let velocity = required_positive(
        body,
        "velocity",
        "the flight velocity V (reference lengths per second), > 0",
        &mut errors,
    );
    let mach = given(body, "mach").and_then(|v| parse_mach(v, "options.mach", &mut errors));
    errors.into_result("the options")?;
    Ok(AeroelasticJob {
        structure,
        flight: Flight {
            reference_length,
            density,
            velocity,
        },
        mach,
    })
}

/// Options of a `flutter` job; `model_input` picks the default method (`state_space` for a
/// model, `pk` for a dataset).
pub fn parse_flutter_options(v: Option<&Value>, model_input: bool) -> Result<FlutterJob, Problem> {
    let body = object(v, "options")?;
    let mut errors = Errors::default();
    unknown(body, &FLUTTER_NAMES, "options", &mut errors);
    let structure = parse_structure(body, &mut errors);
    let reference_length = required_positive(
        body,
        "reference_length",
        "the reference length b of k = ωb/V (NASTRAN's REFC/2), > 0",
        &mut errors,
    );
    let densities = match given(body, "density") {
        None => {
            errors.push("options.density", "is required: a density ρ > 0, or a list");
            Vec::new()
        }
        Some(Value::Array(_)) => {
            let list =
                number_list(&body["density"], "options.density", &mut errors).unwrap_or_default();
            if list.is_empty() {
                errors.push("options.density", "must not be empty");
            }
            if list.iter().any(|x| *x <= 0.0) {
                errors.push("options.density", "every density must be > 0");
            }
            list
        }
        Some(v) => positive(
            v,
            "options.density",
            "a density ρ > 0, or a list",
            &mut errors,
        )
        .into_iter()
        .collect(),
    };
    let velocities = parse_velocities(given(body, "velocities"), &mut errors);
    let machs = match given(body, "mach") {
        None => Vec::new(),
        Some(Value::Array(list)) => list
            .iter()
            .enumerate()
            .filter_map(|(i, m)| parse_mach(m, &format!("options.mach[{i}]"), &mut errors))
            .collect(),
        Some(v) => parse_mach(v, "options.mach", &mut errors)
            .into_iter()
            .collect(),
    };
    let method = match given(body, "method") {
        None if model_input => FlutterMethod::StateSpace,
        None => FlutterMethod::Pk,
        Some(v) => match v.as_str() {
            Some("state_space") => FlutterMethod::StateSpace,
            Some("pk") => FlutterMethod::Pk,
            _ => {
                errors.push("options.method", "must be \"state_space\" or \"pk\"");
                FlutterMethod::Pk
            }
        },
    };
    if method == FlutterMethod::StateSpace && !model_input {
        errors.push(
            "options.method",
            "\"state_space\" needs a model: give a model_id, or use \"pk\" on a dataset",
        );
    }
    let tolerance = match given(body, "tolerance") {
        None => DEFAULT_PK_TOLERANCE,
        Some(v) => match finite_number(v) {
            Ok(x) if x > 0.0 && x < 1.0 => x,
            _ => {
                errors.push("options.tolerance", "must be a number in (0, 1)");
                DEFAULT_PK_TOLERANCE
            }
        },
    };
    if given(body, "tolerance").is_some() && method != FlutterMethod::Pk {
        errors.push("options.tolerance", "only for \"method\": \"pk\"");
    }
    errors.into_result("the options")?;
    Ok(FlutterJob {
        structure,
        reference_length,
        densities,
        velocities,
        machs,
        method,
        tolerance,
    })
}

/// `velocities`: a list (positive, strictly increasing) or `{"from", "to", "count"}`.
fn parse_velocities(v: Option<&Value>, errors: &mut Errors) -> Vec<f64> {
    const FIELD: &str = "options.velocities";
    let list = match v {
        None => {
            errors.push(
                FIELD,
                "is required: a list of velocities, or {\"from\", \"to\", \"count\"}",
            );
            return Vec::new();
        }
        Some(Value::Array(_)) => match number_list(v.unwrap_or(&Value::Null), FIELD, errors) {
            Some(list) => list,
            None => return Vec::new(),
        },
        Some(Value::Object(range)) => {
            unknown(range, &["from", "to", "count"], FIELD, errors);
            let end = |key: &str, errors: &mut Errors| -> Option<f64> {
                let field = format!("{FIELD}.{key}");
                match range.get(key) {
                    None => {
                        errors.push(field, "is required");
                        None
                    }
                    Some(v) => positive(v, &field, "a velocity > 0", errors),
                }
            };
            let (from, to) = (end("from", errors), end("to", errors));
            let count = match range.get("count").and_then(Value::as_u64) {
                Some(n) if n >= 2 && n as usize <= MAX_VELOCITIES => Some(n as usize),
                _ => {
                    errors.push(
                        format!("{FIELD}.count"),
                        format!("must be an integer in [2, {MAX_VELOCITIES}]"),
                    );
                    None
                }
            };
            let (Some(from), Some(to), Some(count)) = (from, to, count) else {
                return Vec::new();
            };
            if to <= from {
                errors.push(format!("{FIELD}.to"), "must be greater than `from`");
                return Vec::new();
            }
            (0..count)
                .map(|i| from + (to - from) * i as f64 / (count - 1) as f64)
                .collect()
        }
        Some(_) => {
            errors.push(
                FIELD,
                "must be a list of velocities or {\"from\", \"to\", \"count\"}",
            );
            return Vec::new();
        }
    };
    if list.is_empty() || list.len() > MAX_VELOCITIES {
        errors.push(FIELD, format!("must hold 1 to {MAX_VELOCITIES} velocities"));
    } else if list.iter().any(|x| *x <= 0.0) {
        errors.push(FIELD, "every velocity must be > 0");
    } else if list.windows(2).any(|w| w[1] <= w[0]) {
        errors.push(FIELD, "must be strictly increasing");
    }
    list
}

fn structure_json(s: &StructureInput) -> Value {
    json!({
        "mass": matrix_json(&s.mass),
        "stiffness": matrix_json(&s.stiffness),
        "damping": s.damping.as_ref().map(matrix_json),
        "damping_ratios": s.damping_ratios,
        "output_scale": s.output_scale,
    })
}

pub fn resolved_aeroelastic_options_json(job: &AeroelasticJob) -> Value {
    json!({
        "structure": structure_json(&job.structure),
        "reference_length": job.flight.reference_length,
        "density": job.flight.density,
        "velocity": job.flight.velocity,
        "mach": job.mach,
    })
}

pub fn resolved_flutter_options_json(job: &FlutterJob) -> Value {
    let mut v = json!({
        "structure": structure_json(&job.structure),
        "reference_length": job.reference_length,
        "density": job.densities,
        "velocities": job.velocities,
        "mach": if job.machs.is_empty() { Value::Null } else { json!(job.machs) },
        "method": job.method.as_str(),
    });
    if job.method == FlutterMethod::Pk {
        v["tolerance"] = json!(job.tolerance);
    }
    v
}

/// The structure and `mach` must fit the input at POST time: its size within the inputs and
/// outputs, M symmetric positive definite, a model in reduced frequency and continuous time,
/// `mach` exactly for a parametric input. `input_field` names the input.
fn check_structure(
    structure: &StructureInput,
    n_outputs: usize,
    n_inputs: usize,
    errors: &mut Errors,
) {
    if let Err(e) = Structure::new(structure.clone(), n_outputs, n_inputs) {
        let p = problem(e, "model_id");
        for fe in p.errors {
            errors.push(fe.field, fe.message);
        }
    }
}

fn check_model_facts(
    model: &ModelFacts,
    structure: &StructureInput,
    mach_given: bool,
    input_field: &str,
    errors: &mut Errors,
) {
    if model.frequency_unit != "reduced" {
        errors.push(
            input_field,
            "is not in reduced frequency: an aerodynamic model for aeroelastic analysis maps \
             displacements to generalized forces as a function of k = ωb/V (frequency_unit \
             \"reduced\")",
        );
    }
    if model.time != "continuous" {
        errors.push(
            input_field,
            "is a discrete-time model: aeroelastic analysis reads continuous-time models",
        );
    }
    match (model.parametric, mach_given) {
        (true, false) => errors.push(
            "options.mach",
            format!(
                "is required for a parametric model{}",
                model.mach_range.map_or(String::new(), |[lo, hi]| format!(
                    ": a Mach number in [{lo}, {hi}]"
                ))
            ),
        ),
        (false, true) => errors.push("options.mach", "this model is not parametric: omit `mach`"),
        _ => {}
    }
    check_structure(structure, model.n_outputs, model.n_inputs, errors);
}

pub fn check_aeroelastic_against_model(
    job: &AeroelasticJob,
    model: &ModelFacts,
    input_field: &str,
) -> Result<(), Problem> {
    let mut errors = Errors::default();
    check_model_facts(
        model,
        &job.structure,
        job.mach.is_some(),
        input_field,
        &mut errors,
    );
    errors.into_result("the options")
}

pub fn check_flutter_against_model(
    job: &FlutterJob,
    model: &ModelFacts,
    input_field: &str,
) -> Result<(), Problem> {
    let mut errors = Errors::default();
    check_model_facts(
        model,
        &job.structure,
        !job.machs.is_empty(),
        input_field,
        &mut errors,
    );
    errors.into_result("the options")
}

/// The facts of a dataset a flutter job reads.
#[derive(Debug, Clone)]
pub struct DatasetFacts {
    pub frequency_unit: String,
    pub n_outputs: usize,
    pub n_inputs: usize,
    pub mach: Option<Vec<f64>>,
}

impl DatasetFacts {
    pub fn of(d: &Dataset) -> DatasetFacts {
        DatasetFacts {
            frequency_unit: d.frequency_unit.as_str().to_string(),
            n_outputs: d.n_outputs,
            n_inputs: d.n_inputs,
            mach: d.mach.clone(),
        }
    }
}

pub fn check_flutter_against_dataset(
    job: &FlutterJob,
    data: &DatasetFacts,
    input_field: &str,
) -> Result<(), Problem> {
    let mut errors = Errors::default();
    if data.frequency_unit != "reduced" {
        errors.push(
            input_field,
            "is not in reduced frequency: the p-k method reads generalized aerodynamic forces \
             Q(ik) sampled at reduced frequencies k = ωb/V (frequency_unit \"reduced\")",
        );
    }
    match (&data.mach, job.machs.is_empty()) {
        (Some(list), true) => errors.push(
            "options.mach",
            format!("is required for a parametric dataset: one or more of {list:?}"),
        ),
        (None, false) => errors.push(
            "options.mach",
            "this dataset is not parametric: omit `mach`",
        ),
        (Some(list), false) => {
            for (i, m) in job.machs.iter().enumerate() {
                if !list.iter().any(|x| (x - m).abs() <= 1e-9) {
                    errors.push(
                        format!("options.mach[{i}]"),
                        format!(
                            "{m} is not one of the dataset's Mach numbers {list:?}: the p-k \
                             method reads the samples themselves"
                        ),
                    );
                }
            }
        }
        (None, true) => {}
    }
    check_structure(&job.structure, data.n_outputs, data.n_inputs, &mut errors);
    errors.into_result("the options")
}

/// An engine error as a problem: option errors under `options.` (structure fields included),
/// `model_id` / `dataset_id` as the input field given.
fn problem(error: Error, input_field: &str) -> Problem {
    match error {
        Error::InvalidOption { option, message }
            if option == "model_id" || option == "dataset_id" =>
        {
            Problem::invalid_field(input_field, message)
        }
        Error::InvalidModel(message) => Problem::invalid_field(input_field, message),
        other => engine_problem(other),
    }
}

pub fn run_aeroelastic(
    model: &StoredModel,
    job: &AeroelasticJob,
    input_field: &str,
    monitor: &dyn Monitor,
) -> Result<StoredModel, Problem> {
    check_aeroelastic_against_model(job, &ModelFacts::of(model), input_field)?;
    let engine_model = model.to_model()?;
    let made =
        jobs::aeroelastic(&engine_model, job, monitor).map_err(|e| problem(e, input_field))?;
    let n_s = job.structure.mass.nrows();
    let names = |list: &Option<Vec<String>>, fallback: &str, i: usize| {
        list.as_ref()
            .and_then(|l| l.get(i).cloned())
            .unwrap_or_else(|| format!("{fallback}{}", i + 1))
    };
    // inputs: the external inputs, then the generalized forces; outputs: u, u̇, the loads
    let inputs: Vec<String> = (n_s..model.n_inputs())
        .map(|i| names(&model.inputs, "input ", i))
        .chain((0..n_s).map(|i| format!("force {}", names(&model.inputs, "q", i))))
        .collect();
    let outputs: Vec<String> = (0..n_s)
        .map(|i| names(&model.inputs, "q", i))
        .chain((0..n_s).map(|i| format!("d/dt {}", names(&model.inputs, "q", i))))
        .chain((n_s..model.n_outputs()).map(|i| names(&model.outputs, "output ", i)))
        .collect();
    StoredModel::from_model(
        &made,
        crate::contract::model::Names {
            name: format!(
                "{} (aeroelastic at V = {})",
                model.name(),
                job.flight.velocity
            ),
            inputs: Some(inputs),
            outputs: Some(outputs),
        },
    )
    .map_err(engine_problem)
}

pub fn run_flutter_model(
    model: &StoredModel,
    job: &FlutterJob,
    input_field: &str,
    monitor: &dyn Monitor,
) -> Result<FlutterResult, Problem> {
    check_flutter_against_model(job, &ModelFacts::of(model), input_field)?;
    let engine_model = model.to_model()?;
    let analysis =
        jobs::flutter_model(&engine_model, job, monitor).map_err(|e| problem(e, input_field))?;
    Ok(FlutterResult::of(&analysis))
}

pub fn run_flutter_dataset(
    dataset: &Dataset,
    job: &FlutterJob,
    input_field: &str,
    monitor: &dyn Monitor,
) -> Result<FlutterResult, Problem> {
    check_flutter_against_dataset(job, &DatasetFacts::of(dataset), input_field)?;
    let analysis =
        jobs::flutter_data(&dataset.data, job, monitor).map_err(|e| problem(e, input_field))?;
    Ok(FlutterResult::of(&analysis))
}

/// A parsed `simulate` request.
#[derive(Debug, Clone)]
pub struct SimulateRequest {
    pub time_step: f64,
    pub inputs: Vec<Vec<f64>>,
    pub initial_state: Option<Vec<f64>>,
    pub mach: Option<f64>,
}

/// `{"time_step", "inputs": [[u(t_0)…], …], "initial_state", "mach"}`; field paths are the
/// body's own (`inputs[3][1]`).
pub fn parse_simulate_request(v: &Value) -> Result<SimulateRequest, Problem> {
    let body = object(Some(v), "body")?;
    let mut errors = Errors::default();
    unknown(
        body,
        &["time_step", "inputs", "initial_state", "mach"],
        "body",
        &mut errors,
    );
    let time_step = match given(body, "time_step") {
        None => {
            errors.push("time_step", "is required: the time step h in seconds (> 0)");
            1.0
        }
        Some(v) => {
            positive(v, "time_step", "a positive number of seconds", &mut errors).unwrap_or(1.0)
        }
    };
    let inputs = match given(body, "inputs").and_then(Value::as_array) {
        None => {
            errors.push(
                "inputs",
                "is required: an array of n_steps rows of n_u input values",
            );
            Vec::new()
        }
        Some(rows) if rows.len() > MAX_STEPS => {
            errors.push(
                "inputs",
                format!(
                    "has {} steps, more than the limit of {MAX_STEPS}",
                    rows.len()
                ),
            );
            Vec::new()
        }
        Some(rows) => rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                number_list(row, &format!("inputs[{i}]"), &mut errors).unwrap_or_default()
            })
            .collect(),
    };
    let initial_state =
        given(body, "initial_state").and_then(|v| number_list(v, "initial_state", &mut errors));
    let mach = given(body, "mach").and_then(|v| parse_mach(v, "mach", &mut errors));
    errors.into_result("the request")?;
    Ok(SimulateRequest {
        time_step,
        inputs,
        initial_state,
        mach,
    })
}

fn numbers(values: &[f64]) -> Value {
    Value::Array(values.iter().map(|x| number(*x)).collect())
}

/// The response of a stored model (the instance at `mach` for a parametric one) in its ODE
/// form where it has one. Errors name the request's fields; `model_id` for a model that
/// cannot be simulated (D2, a singular descriptor E).
pub fn run_simulate(model: &StoredModel, request: &SimulateRequest) -> Result<Value, Problem> {
    let form = if model.form() == "descriptor" && model.kind() != "parametric" {
        None
    } else {
        Some("ode")
    };
    let instance = model
        .instantiate(request.mach, form)
        .or_else(|_| model.instantiate(request.mach, None))?;
    let engine = &instance.engine;
    let response = simulate(
        &engine.state_space,
        engine.time,
        request.time_step,
        &request.inputs,
        request.initial_state.as_deref(),
    )
    .map_err(|e| match e {
        Error::InvalidOption { option, message } => Problem::invalid_field(option, message),
        Error::NonFinite(what) => overflow_problem(what),
        other => problem(other, "model_id"),
    })?;
    Ok(response_json(&response))
}

/// An overflow is the request's: h·A (or e^{Ah}) beyond the largest double names
/// `time_step`; a response that grows past it over the record names `inputs`.
fn overflow_problem(what: &str) -> Problem {
    if what.starts_with("the matrix exponential") {
        Problem::invalid_field(
            "time_step",
            format!(
                "{what} is not finite: e^(A·time_step) overflows at this time step (a pole p \
                 gives e^(p·time_step)); use a shorter time step"
            ),
        )
    } else {
        Problem::invalid_field(
            "inputs",
            format!(
                "{what} is not finite: the response overflows over this record (an unstable \
                 pole p grows as e^(p·t)); use a shorter record or smaller inputs"
            ),
        )
    }
}

pub fn response_json(r: &Response) -> Value {
    json!({
        "time": numbers(&r.time),
        "outputs": r.outputs.iter().map(|y| numbers(y)).collect::<Vec<_>>(),
    })
}
