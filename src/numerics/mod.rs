//! The engine: pure, synchronous, no I/O. Laid out by family (`../shared/DESIGN.md`): `linalg`
//! and `models` are shared building blocks, `realization` and `parametric` are method
//! families, one file per method of the papers in `../shared/papers/`.

pub mod aeroelastic;
pub mod discretization;
pub mod error;
pub mod jobs;
pub mod linalg;
pub mod model;
pub mod models;
pub mod monitor;
pub mod parametric;
pub mod realization;
pub mod reduction;
pub mod threads;

pub use error::Error;
pub use model::{LinearModel, Model};
pub use models::data::{FrequencyData, FrequencyUnit, Sample};
pub use models::state_space::StateSpace;
pub use monitor::{Monitor, NoMonitor};
pub use realization::{
    realize, Form, Partition, RealizeOptions, RealizedModel, Stabilize, Tangential,
};
