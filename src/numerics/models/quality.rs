//! How well a model reproduces the data it was built from: the normalized response error of
//! paper 001 eq. (53), the largest absolute error, the singular values an order is chosen
//! from, stability, and what the data needed fixing before it could be used.

/// The error at one training Mach of a parametric model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachError {
    pub mach: f64,
    pub normalized_error: f64,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Quality {
    pub normalized_error: f64,
    pub max_abs_error: f64,
    /// σᵢ/σ₁ of the Loewner pencil, decreasing
    pub singular_values: Vec<f64>,
    pub stable: bool,
    /// parametric models: the error at every training Mach
    pub per_mach: Vec<MachError>,
    /// what was changed in the data or the options to build the model, in words
    pub warnings: Vec<String>,
}
