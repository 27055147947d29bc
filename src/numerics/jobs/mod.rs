//! The engine's entry points, one per job kind: each takes validated inputs and a
//! progress/cancellation monitor and returns a model. The command line and the service's
//! workers call these and nothing else sequences engine steps.

pub mod discretize;
pub mod realize;
pub mod reduce;

pub use discretize::{discretize, DiscretizeJob};
pub use realize::{realize, Comparison, RealizeJob};
pub use reduce::{reduce, ReduceJob};
