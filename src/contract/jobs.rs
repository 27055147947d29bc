//! Jobs as the contract sees them: the kinds, which input each reads, the strict parsing of
//! each kind's options, and running a job on its stored input through the engine's entry point
//! for that kind.

use serde_json::{json, Value};

use crate::contract::aeroelastic::{
    check_aeroelastic_against_model, check_flutter_against_dataset, check_flutter_against_model,
    parse_aeroelastic_options, parse_flutter_options, resolved_aeroelastic_options_json,
    resolved_flutter_options_json, run_aeroelastic, run_flutter_dataset, run_flutter_model,
    DatasetFacts,
};
use crate::contract::dataset::{parse_dataset, DatasetLimits};
use crate::contract::discretize::{
    check_discretize_against_model, parse_discretize_options, resolved_discretize_options_json,
    run_discretize,
};
use crate::contract::flutter_result::FlutterResult;
use crate::contract::model::{run_realize, StoredModel};
use crate::contract::options::{
    check_against_dataset, check_degree_against_dataset, parse_realize_options,
    resolved_options_json,
};
use crate::contract::reduce::{
    check_against_model, parse_reduce_options, resolved_reduce_options_json, run_reduce, ModelFacts,
};
use crate::contract::Problem;
use crate::numerics::jobs::realize::{check_memory, DataShape};
use crate::numerics::Monitor;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    Realize,
    Reduce,
    Discretize,
    Aeroelastic,
    Flutter,
}

impl JobKind {
    pub const ALL: [JobKind; 5] = [
        JobKind::Realize,
        JobKind::Reduce,
        JobKind::Discretize,
        JobKind::Aeroelastic,
        JobKind::Flutter,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobKind::Realize => "realize",
            JobKind::Reduce => "reduce",
            JobKind::Discretize => "discretize",
            JobKind::Aeroelastic => "aeroelastic",
            JobKind::Flutter => "flutter",
        }
    }

    pub fn parse(text: &str) -> Option<JobKind> {
        JobKind::ALL.into_iter().find(|k| k.as_str() == text)
    }

    /// The request fields that may name the job's input (exactly one is given): a dataset
    /// for realize, a model or a dataset for flutter, a model otherwise.
    pub fn input_fields(self) -> &'static [&'static str] {
        match self {
            JobKind::Realize => &["dataset_id"],
            JobKind::Flutter => &["model_id", "dataset_id"],
            JobKind::Reduce | JobKind::Discretize | JobKind::Aeroelastic => &["model_id"],
        }
    }

    /// Whether the job's product is an analysis document kept with the job (flutter) rather
    /// than a stored model.
    pub fn makes_analysis(self) -> bool {
        self == JobKind::Flutter
    }
}

/// What a job's options are checked against before the job is queued.
#[derive(Debug, Clone)]
pub enum InputFacts {
    Dataset {
        shape: DataShape,
        facts: DatasetFacts,
    },
    Model(ModelFacts),
}

/// The options as sent (what the worker parses again) and resolved (what the job shows).
/// A job that would need more than `memory_limit` bytes is refused here, before it is queued.
pub fn job_options(
    kind: JobKind,
    options: Option<&Value>,
    input: &InputFacts,
    memory_limit: u64,
) -> Result<(Value, Value), Problem> {
    let resolved = match (kind, input) {
        (JobKind::Realize, InputFacts::Dataset { shape, .. }) => {
            let parsed = parse_realize_options(options)?;
            check_against_dataset(&parsed, shape.n_mach > 1)?;
            check_degree_against_dataset(&parsed, shape.n_mach)?;
            check_memory(*shape, &parsed, memory_limit).map_err(engine_problem)?;
            resolved_options_json(&parsed)
        }
        (JobKind::Reduce, InputFacts::Model(model)) => {
            let parsed = parse_reduce_options(options)?;
            check_against_model(&parsed, model, "model_id")?;
            resolved_reduce_options_json(&parsed)
        }
        (JobKind::Discretize, InputFacts::Model(model)) => {
            let parsed = parse_discretize_options(options)?;
            check_discretize_against_model(&parsed, model, "model_id")?;
            resolved_discretize_options_json(&parsed)
        }
        (JobKind::Aeroelastic, InputFacts::Model(model)) => {
            let parsed = parse_aeroelastic_options(options)?;
            check_aeroelastic_against_model(&parsed, model, "model_id")?;
            resolved_aeroelastic_options_json(&parsed)
        }
        (JobKind::Flutter, InputFacts::Model(model)) => {
            let parsed = parse_flutter_options(options, true)?;
            check_flutter_against_model(&parsed, model, "model_id")?;
            resolved_flutter_options_json(&parsed)
        }
        (JobKind::Flutter, InputFacts::Dataset { facts, .. }) => {
            let parsed = parse_flutter_options(options, false)?;
            check_flutter_against_dataset(&parsed, facts, "dataset_id")?;
            resolved_flutter_options_json(&parsed)
        }
        _ => {
            let field = kind.input_fields()[0];
            return Err(Problem::invalid_field(
                field,
                format!("a {} job reads a {field}", kind.as_str()),
            ));
        }
    };
    let sent = options.cloned().unwrap_or_else(|| json!({}));
    Ok((sent, resolved))
}

/// A job's input as stored: the dataset as posted, or the serialized model.
pub enum JobData<'a> {
    Dataset(&'a str),
    Model(&'a str),
}

/// What a job makes: a model to store, or (flutter) an analysis kept with the job.
// One value per job: boxing the model would buy nothing.
#[allow(clippy::large_enum_variant)]
pub enum JobProduct {
    Model(StoredModel),
    Analysis(FlutterResult),
}

/// Validates the stored input again (the contract may have grown stricter since it was
/// posted), parses the options and runs the engine's entry point for the kind.
pub fn run_job(
    kind: JobKind,
    data: JobData<'_>,
    request_options: &Value,
    memory_limit: u64,
    monitor: &dyn Monitor,
) -> Result<JobProduct, Problem> {
    let options = Some(request_options).filter(|v| !v.is_null());
    match (kind, data) {
        (JobKind::Flutter, JobData::Model(body)) => {
            let options = parse_flutter_options(options, true)?;
            run_flutter_model(&stored_model(body)?, &options, "model_id", monitor)
                .map(JobProduct::Analysis)
        }
        (JobKind::Flutter, JobData::Dataset(body)) => {
            let options = parse_flutter_options(options, false)?;
            // checked against the point limit when it was posted
            let dataset = parse_dataset(body.as_bytes(), DatasetLimits::default())?;
            run_flutter_dataset(&dataset, &options, "dataset_id", monitor).map(JobProduct::Analysis)
        }
        (kind, data) => {
            run_model_job(kind, data, options, memory_limit, monitor).map(JobProduct::Model)
        }
    }
}

fn run_model_job(
    kind: JobKind,
    data: JobData<'_>,
    options: Option<&Value>,
    memory_limit: u64,
    monitor: &dyn Monitor,
) -> Result<StoredModel, Problem> {
    match (kind, data) {
        (JobKind::Realize, JobData::Dataset(body)) => {
            let options = parse_realize_options(options)?;
            // checked against the point limit when it was posted
            let dataset = parse_dataset(body.as_bytes(), DatasetLimits::default())?;
            check_memory(DataShape::of(&dataset.data), &options, memory_limit)
                .map_err(engine_problem)?;
            run_realize(&dataset, &options, monitor).map_err(engine_problem)
        }
        (JobKind::Reduce, JobData::Model(body)) => {
            let options = parse_reduce_options(options)?;
            let model: StoredModel = serde_json::from_str(body).map_err(|e| {
                Problem::new(
                    500,
                    "corrupt model",
                    format!("the stored model cannot be read: {e}"),
                )
            })?;
            run_reduce(&model, &options, "model_id", monitor)
        }
        (JobKind::Discretize, JobData::Model(body)) => {
            let options = parse_discretize_options(options)?;
            run_discretize(&stored_model(body)?, &options, "model_id", monitor)
        }
        (JobKind::Aeroelastic, JobData::Model(body)) => {
            let options = parse_aeroelastic_options(options)?;
            run_aeroelastic(&stored_model(body)?, &options, "model_id", monitor)
        }
        (kind, _) => Err(Problem::new(
            500,
            "wrong input",
            format!(
                "a {} job's stored input is of the wrong kind",
                kind.as_str()
            ),
        )),
    }
}

/// At POST, what only the stored model's matrices tell (the options are valid and fit the
/// model's facts by now): an exact hold of a model with a polynomial part or a singular E is
/// a 422 naming `model_id` with the way out, not a job that fails.
pub fn check_job_against_matrices(
    kind: JobKind,
    options: Option<&Value>,
    model_body: &str,
) -> Result<(), Problem> {
    if kind != JobKind::Discretize {
        return Ok(());
    }
    let job = parse_discretize_options(options)?;
    let model = stored_model(model_body)?.to_model()?;
    crate::numerics::jobs::discretize::check_model(&model, &job).map_err(|e| match e {
        crate::numerics::Error::InvalidModel(message) => {
            Problem::invalid_field("model_id", message)
        }
        other => engine_problem(other),
    })
}

/// Whether `check_job_against_matrices` needs the model's body for these options.
pub fn needs_matrices(kind: JobKind, options: Option<&Value>) -> bool {
    kind == JobKind::Discretize
        && parse_discretize_options(options).is_ok_and(|job| {
            !matches!(
                job.options.method,
                crate::numerics::discretization::DiscretizeMethod::Loewner(_)
            )
        })
}

fn stored_model(body: &str) -> Result<StoredModel, Problem> {
    serde_json::from_str(body).map_err(|e| {
        Problem::new(
            500,
            "corrupt model",
            format!("the stored model cannot be read: {e}"),
        )
    })
}

/// Engine errors caused by the request are client errors (422), the others failures (500).
/// Every variant is named, so that a new one is classified where it is added instead of
/// becoming a 500 by default.
pub fn engine_problem(error: crate::numerics::Error) -> Problem {
    use crate::numerics::Error;
    match &error {
        Error::InvalidOption { option, message } => {
            Problem::invalid_field(format!("options.{option}"), message.clone())
        }
        Error::InvalidData(message) => Problem::invalid_field("samples", message.clone()),
        Error::InvalidModel(message) => Problem::invalid_field("model_id", message.clone()),
        Error::TooLarge { field, .. } => {
            let mut problem = Problem::invalid_field(*field, error.to_string());
            problem.title = error.title().to_string();
            problem
        }
        // the data, not the engine: samples without dynamics to realize
        Error::ZeroRank => Problem::invalid_field("samples", error.to_string()),
        // what was asked is outside what the method does
        Error::Unsupported(_) => Problem::new(422, error.title(), error.to_string()),
        // the engine's own failures on an input it accepted
        Error::SingularAt { .. }
        | Error::NoConvergence(_)
        | Error::NonFinite(_)
        | Error::Cancelled => Problem::new(500, error.title(), error.to_string()),
    }
}
