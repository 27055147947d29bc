//! The engine's entry points, one per job kind: each takes validated inputs and a
//! progress/cancellation monitor and returns a model. The command line and the service's
//! workers call these and nothing else sequences engine steps.

pub mod aeroelastic;
pub mod discretize;
pub mod flutter;
pub mod realize;
pub mod reduce;

pub use aeroelastic::{aeroelastic, AeroelasticJob};
pub use discretize::{discretize, DiscretizeJob};
pub use flutter::{flutter_data, flutter_model, FlutterAnalysis, FlutterJob, FlutterMethod};
pub use realize::{realize, Comparison, RealizeJob};
pub use reduce::{reduce, ReduceJob};
