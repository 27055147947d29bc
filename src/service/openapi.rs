//! The OpenAPI 3.1 document, derived from the handlers' annotations and the schema types.

use utoipa::OpenApi;

use crate::service::auth::openapi::Security;
use crate::service::handlers::{datasets, health, jobs, models, plots};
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
        models::evaluate,
        plots::plot,
        jobs::create, jobs::list, jobs::get, jobs::cancel,
    ),
    components(schemas(
        schema::Problem, schema::FieldError, schema::Health,
        schema::DatasetInput, schema::SampleInput, schema::DatasetSummary, schema::DatasetPage,
        schema::ModelImport, schema::ModelSummary, schema::ModelPage, schema::ModelSource,
        schema::Quality, schema::PerMach, schema::ValidationError, schema::RefinementError, schema::RefinementChoice, schema::SelectionCandidate,
        schema::ComparisonRow, schema::Weighting, schema::CompareOptions, schema::StateSpace, schema::ComplexVector,
        schema::EvaluateRequest, schema::EvaluateResponse,
        schema::JobRequest, schema::Job, schema::JobErrorView, schema::JobPage,
        schema::JobOptions, schema::RealizeOptions, schema::ParametricOptions,
        schema::ReduceOptions, schema::ReduceMethod, schema::ReductionQuality,
        schema::DiscretizeOptions, schema::DiscretizeMethod, schema::DiscretizationQuality,
        schema::DiscretizationGrid, schema::LoewnerDiscretization, schema::DiscretizationStageSeconds,
    )),
    modifiers(&Security),
    tags(
        (name = "service", description = "health, readiness, metrics, this document"),
        (name = "datasets", description = "sampled frequency responses"),
        (name = "models", description = "state-space models, their realizations and responses"),
        (name = "jobs", description = "work queued for the worker pool"),
    )
)]
struct ApiDoc;

/// The document as pretty-printed JSON (what `/openapi.json` serves and
/// `openapi/openapi.json` commits).
pub fn document() -> String {
    let mut doc = ApiDoc::openapi();
    // The version is the contract's, not the crate's build, so the committed file only
    // changes when the API does.
    doc.info.version = "1".into();
    doc.to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}
