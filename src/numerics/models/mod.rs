//! Model types and what every method family shares: frequency data, state-space, descriptor
//! and pole–residue forms, their poles, evaluation, error metrics, quality and stability rules,
//! and the Loewner building blocks (tangential data, pencil, projection) that the realization
//! and parametric families both build on.

pub mod data;
pub mod evaluate;
pub mod instance;
pub mod loewner;
pub mod metrics;
pub mod modal_form;
pub mod pchip;
pub mod pole_residue;
pub mod poles;
pub mod quality;
pub mod rank_one;
pub mod response;
pub mod scaling;
pub mod simulate;
pub mod spectral_split;
pub mod stability;
pub mod state_space;
pub mod tangential;
