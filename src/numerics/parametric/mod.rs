//! Models over Mach (paper 000 §3.3): the parametric model and its instances, barycentric
//! Lagrange interpolation, the global-basis, transfer-matrix-interpolation and common-pole
//! methods, consistent bases, the LPV form and its LFR (paper 003).

pub mod common_poles;
pub mod consistent_basis;
pub mod global_basis;
pub mod lagrange;
pub mod lfr;
pub mod lpv;
pub mod model;
pub mod tm_interpolation;

pub use model::{build, instance_response, MachInstance, Method, ParametricModel, TrainingFit};
