//! The engine: pure, synchronous, no I/O. One file per method of the papers in `../shared/papers/`.

pub mod data;
pub mod error;
pub mod evaluate;
pub mod global_basis;
pub mod linalg;
pub mod loewner;
pub mod metrics;
pub mod monitor;
pub mod ode_form;
pub mod parametric;
pub mod realize;
pub mod rng;
pub mod stability;
pub mod state_space;
pub mod tangential;
pub mod tm_interpolation;

pub use data::{FrequencyData, FrequencyUnit, Sample};
pub use error::Error;
pub use monitor::{Monitor, NoMonitor};
pub use realize::{realize, Form, Partition, RealizeOptions, RealizedModel, Stabilize, Tangential};
pub use state_space::StateSpace;
