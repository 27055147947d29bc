//! The public JSON contract of API.md: parsing and validation of requests into engine types,
//! and the response shapes, shared by the command line and the service. It translates; the
//! engine computes.

pub mod aeroelastic;
pub mod aeroelastic_options;
pub mod dataset;
pub mod discretize;
pub mod flutter_result;
pub mod import;
pub mod imposed_flutter;
pub mod instance;
pub mod job_request;
pub mod jobs;
pub mod json;
pub mod lfr;
pub mod lpv;
pub mod matrix;
pub mod model;
pub mod names;
pub mod op4_dataset;
pub mod op4_structure;
pub mod options;
pub mod problem;
pub mod quality;
pub mod reduce;
pub mod state_space_export;
pub mod stream;
pub mod typed;

pub use json::parse_json_lenient;
pub use problem::{FieldError, Problem};
