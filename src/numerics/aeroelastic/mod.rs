//! Aeroelastic analysis (paper 000 §2, paper 001 §II): a structure and an aerodynamic model in
//! reduced frequency assembled into a state space in seconds, and flutter and divergence by the
//! eigenvalues of that state space over velocities or by NASTRAN's p-k iteration on data, with
//! roots tracked by eigenvector correlation.

pub mod analysis;
pub mod assembly;
pub mod crossings;
pub mod flutter_state_space;
pub mod k_interpolation;
pub mod pk;
pub mod root_tracking;
pub mod roots_at;
pub mod structure;

pub use assembly::aeroelastic_state_space;
pub use structure::{Structure, StructureInput};

/// A flight condition: k = ωb/V with b the reference length (NASTRAN's REFC/2), q = ρV²/2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flight {
    pub reference_length: f64,
    pub density: f64,
    pub velocity: f64,
}

impl Flight {
    pub fn dynamic_pressure(&self) -> f64 {
        0.5 * self.density * self.velocity * self.velocity
    }

    /// b/V: seconds per unit of reduced time.
    pub fn time_scale(&self) -> f64 {
        self.reference_length / self.velocity
    }
}
