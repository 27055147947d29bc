//! The OpenAPI 3.1 document, derived from the handlers' annotations and the schema types.

use utoipa::openapi::link::{Link, LinkBuilder};
use utoipa::openapi::RefOr;
use utoipa::OpenApi;

use crate::service::auth::openapi::Security;
use crate::service::guards::openapi::Guards;
use crate::service::handlers::{datasets, health, job_result, jobs, models, plots, structures};
use crate::service::schema;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "aerorom",
        description = "Reduced-order state-space models from sampled frequency-response data \
            (Loewner framework). Every error is application/problem+json (RFC 9457).",
        license(name = "MIT OR Apache-2.0")
    ),
    paths(
        health::healthz, health::readyz, health::metrics, health::openapi, health::docs,
        datasets::create, datasets::list, datasets::get, datasets::data, datasets::delete,
        models::import, models::list, models::get, models::delete, models::state_space,
        models::state_space_mat, models::state_space_npz,
        models::evaluate, models::simulate, models::lpv, models::lfr,
        plots::plot,
        jobs::create, jobs::list, jobs::get, jobs::cancel,
        job_result::result, job_result::delete_result, job_result::plot, structures::from_op4,
    ),
    components(schemas(
        schema::Problem, schema::FieldError, schema::Health,
        crate::contract::dataset::DatasetInput, crate::contract::dataset::ResponseDataset,
        crate::contract::dataset::ParametricDataset, crate::contract::dataset::SampleInput,
        crate::contract::dataset::MachSampleInput, schema::DatasetSummary, schema::DatasetPage,
        crate::contract::import::ModelImport, crate::contract::import::ContinuousModelImport,
        crate::contract::import::DiscreteModelImport, crate::contract::import::ContinuousTime,
        crate::contract::import::DiscreteTime, schema::ModelSummary, schema::ModelPage, schema::ModelSource,
        crate::contract::quality::Quality, crate::contract::quality::PerMach, crate::contract::quality::ValidationError, crate::contract::quality::RefinementError, crate::contract::options::RefinementChoice, crate::contract::quality::SelectionCandidate,
        crate::contract::quality::ComparisonRow, crate::contract::options::Weighting, crate::contract::options::CompareOptions, crate::contract::options::LagsInput, crate::contract::options::LagsSpec, crate::contract::instance::StateSpace, crate::contract::instance::ComplexVector,
        crate::contract::instance::EvaluateRequest, crate::contract::instance::EvaluateResponse,
        crate::contract::aeroelastic_options::SimulateRequest, crate::contract::aeroelastic_options::SimulateResponse,
        crate::contract::job_request::JobRequest, crate::contract::job_request::RealizeJobRequest, crate::contract::job_request::ReduceJobRequest,
        crate::contract::job_request::DiscretizeJobRequest, crate::contract::job_request::RealizeKind, crate::contract::job_request::ReduceKind, crate::contract::job_request::DiscretizeKind,
        crate::contract::job_request::AeroelasticJobRequest, crate::contract::job_request::AeroelasticKind, crate::contract::aeroelastic_options::AeroelasticOptionsBody, crate::contract::aeroelastic_options::StructureBody,
        crate::contract::job_request::FlutterModelJobRequest, crate::contract::job_request::FlutterDatasetJobRequest, crate::contract::job_request::FlutterKind,
        crate::contract::aeroelastic_options::FlutterOptionsBody, crate::contract::aeroelastic_options::FlutterMethod, crate::contract::aeroelastic_options::Velocities, crate::contract::aeroelastic_options::VelocityRange,
        crate::contract::aeroelastic_options::NumberOrList,
        crate::contract::flutter_result::FlutterResult, crate::contract::flutter_result::FlutterCases,
        crate::contract::flutter_result::FlutterSingleCase, crate::contract::flutter_result::FlutterCaseView,
        crate::contract::flutter_result::FlutterModeView, crate::contract::flutter_result::CrossingView,
        crate::contract::flutter_result::CrossingKindView, crate::contract::flutter_result::FlutterMethodView,
        crate::plots::flutter::FlutterPlotKind, crate::contract::op4_structure::Op4Structure,
        schema::Job, schema::JobErrorView, schema::JobPage,
        crate::contract::options::RealizeOptionsBody, crate::contract::options::OrderOption, crate::contract::options::AutoOrder, crate::contract::options::ParametricOptions,
        crate::contract::reduce::ReduceOptionsBody, crate::contract::names::ReduceMethod, crate::contract::quality::ReductionQuality,
        crate::contract::discretize::DiscretizeOptionsBody, crate::contract::names::DiscretizeMethod, crate::contract::quality::DiscretizationQuality,
        crate::contract::quality::DiscretizationGrid, crate::contract::quality::LoewnerDiscretization, crate::contract::quality::DiscretizationStageSeconds,
        models::BinaryFile, crate::plots::PlotKind,
        crate::contract::lpv::LpvModel, crate::contract::lpv::LpvTerm,
        crate::contract::lfr::LfrModel, crate::contract::lfr::LfrChain,
        crate::contract::lpv::LpvVariable, crate::contract::lpv::PolynomialBasis,
    )),
    modifiers(&Security, &Guards, &QuotaMembers),
    tags(
        (name = "service", description = "health, readiness, metrics, this document"),
        (name = "datasets", description = "sampled frequency responses"),
        (name = "models", description = "state-space models, their realizations and responses"),
        (name = "jobs", description = "work queued for the worker pool"),
    )
)]
struct ApiDoc;

/// The members of `QuotaUsage` as optional properties of `Problem`, where serde flattens them.
struct QuotaMembers;

impl utoipa::Modify for QuotaMembers {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::{schema::Schema, RefOr};
        use utoipa::PartialSchema;
        let RefOr::T(Schema::Object(quota)) = crate::contract::problem::QuotaUsage::schema() else {
            return;
        };
        let problem = doc
            .components
            .as_mut()
            .and_then(|c| c.schemas.get_mut("Problem"));
        if let Some(RefOr::T(Schema::Object(problem))) = problem {
            problem.properties.extend(quota.properties);
        }
    }
}

/// The document as pretty-printed JSON (what `/openapi.json` serves and
/// `openapi/openapi.json` commits).
pub fn document() -> String {
    let mut doc = ApiDoc::openapi();
    // The version is the contract's, not the crate's build, so the committed file only
    // changes when the API does.
    doc.info.version = "1".into();
    add_links(&mut doc);
    let text = doc
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    link_keys_in_camel_case(&text)
}

/// utoipa 5 writes a Link's `operationId` and `requestBody` in snake case (its serde
/// attributes lack the rename), which no OpenAPI tool reads; no other object of this document
/// has keys of those names, which the test below checks on the document before the rename.
fn link_keys_in_camel_case(text: &str) -> String {
    text.replace("\"operation_id\": ", "\"operationId\": ")
        .replace("\"request_body\": ", "\"requestBody\": ")
}

/// An operation id, a status of it, and the named links of that response.
type OperationLinks<'a> = (&'a str, &'a str, Vec<(&'a str, Link)>);

/// OpenAPI links from what creates a resource to what reads it (dataset → job → model), so
/// that clients and stateful test tools follow real ids instead of guessing them.
fn add_links(doc: &mut utoipa::openapi::OpenApi) {
    let id = "$response.body#/id";
    let by_id = |operation: &str, expression: &str| {
        LinkBuilder::new()
            .operation_id(operation)
            .parameter("id", expression)
            .build()
    };
    let job_on = |kind: &str, field: &str| {
        LinkBuilder::new()
            .operation_id("create_job")
            .request_body(Some(serde_json::json!({ "kind": kind, field: id })))
            .build()
    };
    let links: [OperationLinks; 4] = [
        (
            "create_dataset",
            "201",
            vec![
                ("GetDataset", by_id("get_dataset", id)),
                ("GetDatasetData", by_id("get_dataset_data", id)),
                ("DeleteDataset", by_id("delete_dataset", id)),
                ("RealizeDataset", job_on("realize", "dataset_id")),
                ("FlutterOfDataset", job_on("flutter", "dataset_id")),
            ],
        ),
        (
            "import_model",
            "201",
            vec![
                ("GetModel", by_id("get_model", id)),
                ("GetStateSpace", by_id("get_state_space", id)),
                ("EvaluateModel", by_id("evaluate_model", id)),
                ("SimulateModel", by_id("simulate_model", id)),
                ("GetModelPlot", by_id("get_model_plot", id)),
                ("DeleteModel", by_id("delete_model", id)),
                ("ReduceModel", job_on("reduce", "model_id")),
                ("DiscretizeModel", job_on("discretize", "model_id")),
                ("AeroelasticModel", job_on("aeroelastic", "model_id")),
                ("FlutterOfModel", job_on("flutter", "model_id")),
            ],
        ),
        (
            "create_job",
            "202",
            vec![
                ("GetJob", by_id("get_job", id)),
                ("CancelJob", by_id("cancel_job", id)),
                ("GetJobResult", by_id("get_job_result", id)),
            ],
        ),
        (
            "get_job",
            "200",
            vec![
                (
                    "GetJobModel",
                    by_id("get_model", "$response.body#/model_id"),
                ),
                (
                    "GetJobStateSpace",
                    by_id("get_state_space", "$response.body#/model_id"),
                ),
            ],
        ),
    ];
    for (operation_id, status, named) in links {
        let Some(response) = response_mut(doc, operation_id, status) else {
            continue;
        };
        for (name, link) in named {
            response.links.insert(name.to_string(), RefOr::T(link));
        }
    }
}

/// The response object of an operation's status, when it is written out inline.
fn response_mut<'a>(
    doc: &'a mut utoipa::openapi::OpenApi,
    operation_id: &str,
    status: &str,
) -> Option<&'a mut utoipa::openapi::Response> {
    doc.paths
        .paths
        .values_mut()
        .flat_map(|item| {
            [
                item.get.as_mut(),
                item.post.as_mut(),
                item.delete.as_mut(),
                item.put.as_mut(),
                item.patch.as_mut(),
            ]
        })
        .flatten()
        .find(|op| op.operation_id.as_deref() == Some(operation_id))
        .and_then(|op| op.responses.responses.get_mut(status))
        .and_then(|r| match r {
            RefOr::T(response) => Some(response),
            RefOr::Ref(_) => None,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link_count(value: &serde_json::Value) -> usize {
        match value {
            serde_json::Value::Object(map) => {
                let here = map
                    .get("links")
                    .and_then(|l| l.as_object())
                    .map_or(0, |l| l.len());
                here + map
                    .iter()
                    .filter(|(k, _)| k.as_str() != "links")
                    .map(|(_, v)| link_count(v))
                    .sum::<usize>()
            }
            serde_json::Value::Array(items) => items.iter().map(link_count).sum(),
            _ => 0,
        }
    }

    #[test]
    fn links_name_existing_operations_in_camel_case() {
        // before the rename: the two snake-case keys occur only inside links
        let mut doc = ApiDoc::openapi();
        let plain = doc.to_pretty_json().unwrap();
        assert!(!plain.contains("\"operation_id\"") && !plain.contains("\"request_body\""));
        add_links(&mut doc);
        let value: serde_json::Value = serde_json::from_str(&document()).unwrap();
        let operations: Vec<String> = value["paths"]
            .as_object()
            .unwrap()
            .values()
            .flat_map(|item| item.as_object().unwrap().values())
            .filter_map(|op| op["operationId"].as_str().map(str::to_string))
            .collect();
        let text = document();
        assert!(!text.contains("\"operation_id\"") && !text.contains("\"request_body\""));
        assert_eq!(link_count(&value), 20);
        for (_, item) in value["paths"].as_object().unwrap() {
            for (_, op) in item.as_object().unwrap() {
                for (_, response) in op["responses"].as_object().unwrap() {
                    for (_, link) in response["links"].as_object().into_iter().flatten() {
                        let target = link["operationId"].as_str().unwrap();
                        assert!(operations.iter().any(|o| o == target), "{target}");
                    }
                }
            }
        }
    }
}
