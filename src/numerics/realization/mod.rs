//! From data to a model: the Loewner realization and its stable ODE form, the `realize`
//! pipeline and the selection of a model's size by held-out error; the lag-based rational
//! function approximations of Roger and of Karpel (minimum-state); frequency-domain subspace
//! identification with stable and imposed poles (paper 001).
//!
//! The files are private to the family: other families, the contract and the command line use
//! the entry points re-exported here, so that the family's inner steps can change without them.
//! Layering inside (no file calls a file that calls it back): `options`, `residue_fit` ← the
//! ODE form ← the fits (`loewner_realization`, `minimal_state`, `minimum_state`, `roger`, the
//! subspace members under `subspace_family`) ← `model_selection`, which chooses among them ←
//! `realize`, the job's entry.

mod descriptor_ode;
mod hinf_projection;
mod lag_optimization;
mod lags;
mod loewner_realization;
mod minimal_state;
mod minimum_state;
mod model_selection;
mod ode_form;
mod options;
mod pole_refinement;
mod realize;
mod residue_fit;
mod roger;
mod sidort;
mod sidpev;
mod stable_subspace;
mod subspace;
mod subspace_family;
mod validation;
mod vector_fitting;

pub use crate::numerics::models::stability::Stabilize;
pub use crate::numerics::models::state_space::Form;
pub use crate::numerics::models::tangential::{Partition, Tangential};
pub use descriptor_ode::descriptor_to_ode;
pub(crate) use lag_optimization::{project, LagFit};
pub use lags::Lags;
pub(crate) use lags::Weighted;
pub use loewner_realization::{loewner_pencil, ode_settings, realize_response};
pub use minimal_state::{fit_states, fit_states_seeded, unknowns, Search, START_ITERATIONS};
#[cfg(test)]
pub(crate) use minimum_state::alternate;
pub use minimum_state::{minimum_state, MinimumStateOptions};
pub(crate) use minimum_state::{minimum_state_fit, to_pole_residue};
pub use model_selection::{choose_count, compare, fit_pole_residue, realize_selected};
pub use ode_form::ode_form;
pub use options::{
    FitMethod, Plan, RealizeOptions, RealizedModel, Selection, Weighting, DEFAULT_CUTOFF_FACTOR,
    PENCIL_COPIES,
};
pub use realize::realize;
pub use residue_fit::FitSet;
pub use subspace::{
    real_states, unpaired, upper_half, Complement, SubspaceMethod, SubspaceOptions,
};
pub use subspace_family::identify;
