//! The body of `POST /v1/jobs`: one type per kind, read by serde (unknown and missing fields
//! named with their paths); each kind's options are then read by that kind's options type, so
//! that a 422 lists every wrong option at once.

use serde::Deserialize;
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::contract::aeroelastic_options::{
    AeroelasticOptionsBody as AeroelasticOptions, FlutterOptionsBody as FlutterOptions,
};
use crate::contract::discretize::DiscretizeOptionsBody as DiscretizeOptions;
use crate::contract::jobs::JobKind;
use crate::contract::options::RealizeOptionsBody as RealizeOptions;
use crate::contract::problem::Errors;
use crate::contract::reduce::ReduceOptionsBody as ReduceOptions;
use crate::contract::typed::parse_object;
use crate::contract::Problem;

/// Body of `POST /v1/jobs`: one shape per kind, chosen by `kind`.
#[derive(Deserialize, ToSchema)]
#[serde(untagged)]
pub enum JobRequest {
    Realize(RealizeJobRequest),
    Reduce(ReduceJobRequest),
    Discretize(DiscretizeJobRequest),
    Aeroelastic(AeroelasticJobRequest),
    FlutterOfModel(FlutterModelJobRequest),
    FlutterOfDataset(FlutterDatasetJobRequest),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RealizeKind {
    Realize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ReduceKind {
    Reduce,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiscretizeKind {
    Discretize,
}

/// A realize job: a model from a dataset.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "realize", "dataset_id": "…", "options": {"order": 8}}))]
pub struct RealizeJobRequest {
    pub kind: RealizeKind,
    #[schema(min_length = 1)]
    pub dataset_id: String,
    // read by parse_realize_options, which reports every wrong option at once
    #[schema(value_type = Option<RealizeOptions>)]
    pub options: Option<Value>,
}

/// A reduce job: a smaller model of a stored one.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "reduce", "model_id": "…", "options": {"method": "balanced_truncation", "order": 20}}))]
pub struct ReduceJobRequest {
    pub kind: ReduceKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    #[schema(value_type = Option<ReduceOptions>)]
    pub options: Option<Value>,
}

/// A discretize job: a discrete-time model of a stored continuous-time one.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "discretize", "model_id": "…", "options": {"sampling_time": 0.05}}))]
pub struct DiscretizeJobRequest {
    pub kind: DiscretizeKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    #[schema(value_type = Option<DiscretizeOptions>)]
    pub options: Option<Value>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AeroelasticKind {
    Aeroelastic,
}

/// An aeroelastic job: the aeroelastic model of a stored aerodynamic model in reduced
/// frequency with a structure, at one flight condition.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "aeroelastic", "model_id": "…", "options": {"structure": {"mass": [[1.0, 0.2], [0.2, 0.5]], "stiffness": [[3684.5, 0.0], [0.0, 5000.0]]}, "reference_length": 0.5, "density": 0.2114, "velocity": 60.0}}))]
pub struct AeroelasticJobRequest {
    pub kind: AeroelasticKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    #[schema(value_type = AeroelasticOptions, required = true)]
    pub options: Option<Value>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FlutterKind {
    Flutter,
}

/// A flutter job on a stored aerodynamic model in reduced frequency.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"kind": "flutter", "model_id": "…", "options": {"structure": {"mass": [[1.0, 0.2], [0.2, 0.5]], "stiffness": [[3684.5, 0.0], [0.0, 5000.0]]}, "reference_length": 0.5, "density": 1.225, "velocities": {"from": 10.0, "to": 200.0, "count": 100}}}))]
pub struct FlutterModelJobRequest {
    pub kind: FlutterKind,
    #[schema(min_length = 1)]
    pub model_id: String,
    #[schema(value_type = FlutterOptions, required = true)]
    pub options: Option<Value>,
}

/// A flutter job (p-k) on a stored dataset of generalized aerodynamic forces Q(ik).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FlutterDatasetJobRequest {
    pub kind: FlutterKind,
    #[schema(min_length = 1)]
    pub dataset_id: String,
    #[schema(value_type = FlutterOptions, required = true)]
    pub options: Option<Value>,
}

/// What a job request asks for: the kind, the id of the input, and the options as sent.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedJobRequest {
    pub kind: JobKind,
    pub input: JobInputId,
    pub options: Option<Value>,
}

/// The input a job reads, by id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobInputId {
    Dataset(String),
    Model(String),
}

/// The kind's own shape; a flutter job reads a model or a dataset (exactly one).
pub fn parse_job_request(body: &Map<String, Value>) -> Result<ParsedJobRequest, Problem> {
    let kind = job_kind(body)?;
    let mut errors = Errors::default();
    let parsed = match kind {
        JobKind::Realize => parse_object::<RealizeJobRequest>(body, "", &mut errors)
            .map(|r| (JobInputId::Dataset(r.dataset_id), r.options)),
        JobKind::Reduce => parse_object::<ReduceJobRequest>(body, "", &mut errors)
            .map(|r| (JobInputId::Model(r.model_id), r.options)),
        JobKind::Discretize => parse_object::<DiscretizeJobRequest>(body, "", &mut errors)
            .map(|r| (JobInputId::Model(r.model_id), r.options)),
        JobKind::Aeroelastic => parse_object::<AeroelasticJobRequest>(body, "", &mut errors)
            .map(|r| (JobInputId::Model(r.model_id), r.options)),
        JobKind::Flutter => flutter_request(body, &mut errors),
    };
    errors.into_result("the job request")?;
    let (input, options) =
        parsed.ok_or_else(|| Problem::invalid_field("", "the body must be a JSON object"))?;
    let options = options.filter(|v| !v.is_null());
    Ok(ParsedJobRequest {
        kind,
        input,
        options,
    })
}

fn job_kind(body: &Map<String, Value>) -> Result<JobKind, Problem> {
    let kinds = "\"realize\", \"reduce\", \"discretize\", \"aeroelastic\" or \"flutter\"";
    match body.get("kind") {
        None => Err(Problem::invalid_field("kind", format!("required: {kinds}"))),
        Some(v) => v
            .as_str()
            .and_then(JobKind::parse)
            .ok_or_else(|| Problem::invalid_field("kind", format!("must be {kinds}"))),
    }
}

fn flutter_request(
    body: &Map<String, Value>,
    errors: &mut Errors,
) -> Option<(JobInputId, Option<Value>)> {
    match (
        body.contains_key("model_id"),
        body.contains_key("dataset_id"),
    ) {
        (true, true) => {
            errors.push(
                "dataset_id",
                "a flutter job reads one input: `model_id` or `dataset_id`, not both",
            );
            None
        }
        (false, true) => parse_object::<FlutterDatasetJobRequest>(body, "", errors)
            .map(|r| (JobInputId::Dataset(r.dataset_id), r.options)),
        _ => parse_object::<FlutterModelJobRequest>(body, "", errors)
            .map(|r| (JobInputId::Model(r.model_id), r.options)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn fields_of(body: Value) -> Vec<String> {
        let object = body.as_object().cloned().unwrap_or_default();
        match parse_job_request(&object) {
            Ok(parsed) => panic!("accepted {body}: {parsed:?}"),
            Err(p) => p.errors.into_iter().map(|e| e.field).collect(),
        }
    }

    #[test]
    fn each_kind_reads_its_own_input_and_keeps_the_options_as_sent() {
        let realize = json!({"kind": "realize", "dataset_id": "d", "options": {"order": 8}});
        let parsed = parse_job_request(realize.as_object().unwrap()).unwrap();
        assert_eq!(parsed.kind, JobKind::Realize);
        assert_eq!(parsed.input, JobInputId::Dataset("d".into()));
        assert_eq!(parsed.options, Some(json!({"order": 8})));
        let flutter = json!({"kind": "flutter", "dataset_id": "d", "options": {}});
        let parsed = parse_job_request(flutter.as_object().unwrap()).unwrap();
        assert_eq!(parsed.input, JobInputId::Dataset("d".into()));
        let null = json!({"kind": "reduce", "model_id": "m", "options": null});
        assert_eq!(
            parse_job_request(null.as_object().unwrap())
                .unwrap()
                .options,
            None
        );
    }

    #[test]
    fn the_wrong_input_the_missing_one_and_unknown_fields_are_all_named() {
        let wrong = fields_of(json!({"kind": "reduce", "dataset_id": "d", "priority": 1}));
        for field in ["dataset_id", "model_id", "priority"] {
            assert!(wrong.iter().any(|f| f == field), "{field} in {wrong:?}");
        }
        assert!(!wrong.iter().any(|f| f.is_empty()), "{wrong:?}");
        let both = fields_of(json!({"kind": "flutter", "model_id": "m", "dataset_id": "d"}));
        assert_eq!(both, ["dataset_id"]);
        assert_eq!(fields_of(json!({"kind": "bake"})), ["kind"]);
        assert_eq!(fields_of(json!({"dataset_id": 3})), ["kind"]);
        let typed = fields_of(json!({"kind": "realize", "dataset_id": 3}));
        assert_eq!(typed, ["dataset_id"]);
    }
}
