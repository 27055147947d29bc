//! `POST /v1/structures`: MHH, BHH and KHH of a NASTRAN OUTPUT4 file as the `structure` of
//! aeroelastic and flutter job options (issue 22 item 1). A conversion: nothing is stored.

use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;

use crate::contract::op4_structure::{op4_structure, Op4Structure, Op4StructureRequest};
use crate::service::app::AppState;
use crate::service::auth::Caller;
use crate::service::error::{ApiError, ApiResult};
use crate::service::extract::{DatasetBody, QueryPairs};
use crate::service::schema::Problem;

#[utoipa::path(
    post, path = "/v1/structures", operation_id = "structure_from_op4", tag = "jobs",
    summary = "Read a structure (M, C, K) from an OUTPUT4 file",
    description = "An ASCII NASTRAN OUTPUT4 file (application/x-nastran-op4) holding the \
        generalized mass, damping and stiffness matrices as SOL 145 writes them beside QHH \
        (MHH, BHH, KHH): the answer is the `structure` that aeroelastic and flutter jobs take \
        (`mass`, `stiffness`, and `damping` when the file has it). Nothing is stored.",
    params(
        ("mass" = Option<String>, Query, description = "the mass matrix's name (default MHH)"),
        ("stiffness" = Option<String>, Query, description = "the stiffness matrix's name (default KHH)"),
        ("damping" = Option<String>, Query, description = "the damping matrix's name (default BHH, when the file has it; when given, required in the file)"),
    ),
    request_body(content(
        (String = "application/x-nastran-op4", example = crate::contract::op4_structure::example_op4),
    )),
    responses(
        (status = 200, description = "the structure", body = Op4Structure),
        (status = 413, description = "body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "not application/x-nastran-op4", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "a matrix missing, complex, not square or of another size than the mass matrix, a mass matrix that is not symmetric positive definite (the field: mass, stiffness, damping), or a broken file (`body`, with the OP4 line)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn from_op4(
    State(state): State<AppState>,
    Caller(_caller): Caller,
    query: QueryPairs,
    body: DatasetBody,
) -> ApiResult<Json<Op4Structure>> {
    query.only(&["mass", "stiffness", "damping"])?;
    let DatasetBody::Op4(bytes) = body else {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!(
                "expected Content-Type {}: the OUTPUT4 file with MHH, BHH and KHH",
                crate::contract::op4_dataset::OP4_CONTENT_TYPE
            ),
        ));
    };
    let request = Op4StructureRequest::from_query(|name| query.get(name));
    let structure = state
        .compute
        .run(move || Ok(op4_structure(&bytes, &request)?))
        .await?;
    Ok(Json(structure))
}
