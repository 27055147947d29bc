//! The `aeroelastic` and `flutter` options of issue 22 (tests/data/API.md, "Aeroelastic
//! options"), the flutter result document, and the `simulate` request ("Time responses"):
//! strict parsing with field paths, the checks against the input at POST time, and the runs
//! through the engine's entry points.

use serde_json::Value;

pub use crate::contract::aeroelastic_options::{
    parse_aeroelastic_options, parse_flutter_options, parse_simulate_request,
    resolved_aeroelastic_options_json, resolved_flutter_options_json, SimulateResponse, Simulation,
    DEFAULT_PK_TOLERANCE, MAX_STEPS, MAX_VELOCITIES,
};
use crate::contract::dataset::Dataset;
use crate::contract::flutter_result::FlutterResult;
use crate::contract::jobs::engine_problem;
use crate::contract::model::StoredModel;
use crate::contract::problem::Errors;
use crate::contract::reduce::ModelFacts;
use crate::contract::Problem;
use crate::numerics::aeroelastic::{Structure, StructureInput};
use crate::numerics::jobs::{self, AeroelasticJob, FlutterJob};
use crate::numerics::models::simulate::{simulate, Response};
use crate::numerics::{Error, Monitor};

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

/// The response of a stored model (the instance at `mach` for a parametric one) in its ODE
/// form where it has one. Errors name the request's fields; `model_id` for a model that
/// cannot be simulated (D2, a singular descriptor E).
pub fn run_simulate(model: &StoredModel, request: &Simulation) -> Result<Value, Problem> {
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
    let response = SimulateResponse {
        time: r.time.clone(),
        outputs: r.outputs.clone(),
    };
    serde_json::to_value(response).unwrap_or(Value::Null)
}
