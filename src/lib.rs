//! aerorom: reduced-order state-space models from sampled frequency-response data.
//!
//! `numerics` is the pure engine (Loewner realization, ODE form, evaluation);
//! `contract` turns the public JSON contract (`../shared/API.md`) into engine types and back;
//! `service` is the HTTP shell (jobs, store, cache); `formats` reads and writes the files of
//! other tools (NASTRAN OP4, MATLAB MAT, NumPy npz), knowing neither the engine nor HTTP.

pub mod config;
pub mod contract;
pub mod formats;
pub mod numerics;
pub mod plots;
pub mod service;
