//! From data to a model: tangential directions, the Loewner pencil and its projection, the
//! stable ODE form, and the `realize` pipeline that sequences them; the lag-based rational
//! function approximations of Roger and of Karpel (minimum-state); frequency-domain subspace
//! identification with stable and imposed poles (paper 001).

pub mod descriptor_ode;
pub mod hinf_projection;
pub mod lag_optimization;
pub mod lags;
pub mod loewner;
pub mod minimal_state;
pub mod minimum_state;
pub mod model_selection;
pub mod ode_form;
pub mod pole_refinement;
pub mod realize;
pub mod roger;
pub mod sidort;
pub mod sidpev;
pub mod stable_subspace;
pub mod subspace;
pub mod tangential;
pub mod validation;
pub mod vector_fitting;

pub use crate::numerics::models::stability::Stabilize;
pub use crate::numerics::models::state_space::Form;
pub use realize::{
    ode_settings, realize, realize_response, Plan, RealizeOptions, RealizedModel,
    DEFAULT_CUTOFF_FACTOR, PENCIL_COPIES,
};
pub use tangential::{Partition, Tangential};
