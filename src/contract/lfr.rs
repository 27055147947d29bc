//! Body of `GET /v1/models/{id}/lfr`: an LPV model as a linear fractional representation
//! (`numerics::parametric::lfr`, paper 003's generalized Morton method), the form μ-analysis
//! and LFT-based gain scheduling take.

use serde::Serialize;
use utoipa::ToSchema;

use crate::contract::lpv::{LpvModel, LpvVariable};
use crate::contract::names;
use crate::contract::typed::rows;
use crate::numerics::parametric::lfr::Lfr;

/// A chain of Δ: `length` blocks x·I of `size` rows each, each block's input the previous
/// block's output (so the k-th block's output is xᵏ times the chain's input); it takes
/// length·size consecutive rows of Δ.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LfrChain {
    pub length: u64,
    pub size: u64,
}

/// S(x) = M11 + M12·Δ·(I − M22·Δ)⁻¹·M21 with Δ = x·I (`delta_size` rows), x = (mach −
/// centre)/half_width. S is the system matrix [[A, B, 0, 0], [C, D, D1, D2]] (order + outputs
/// rows, order + 3·inputs columns: it maps (state, u, s·u, s²·u) to (ds/dt of the state, y)),
/// the LPV model of `GET /v1/models/{id}/lpv` to rounding: its Chebyshev polynomials turned
/// into powers of x Σⱼ Pⱼxʲ, realized either with one chain per power j of the rank of Pⱼ
/// (paper 003's generalized Morton method, each Pⱼ factored by its SVD) or with one chain of
/// length d shared by every power on the smaller side of S, whichever Δ is smaller.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LfrModel {
    pub model_id: String,
    pub frequency_unit: names::FrequencyUnit,
    /// The model's input names; null when it has none.
    pub inputs: Option<Vec<String>>,
    /// The model's output names; null when it has none.
    pub outputs: Option<Vec<String>>,
    /// states, the same at every Mach
    pub order: u64,
    /// [lo, hi]: the training range, where the LPV model holds
    pub mach_range: [f64; 2],
    pub variable: LpvVariable,
    /// the size of Δ: Σ length·size over `chains`
    pub delta_size: u64,
    /// Δ's rows in order, chain by chain
    pub chains: Vec<LfrChain>,
    #[serde(rename = "M11")]
    pub m11: Vec<Vec<f64>>,
    #[serde(rename = "M12")]
    pub m12: Vec<Vec<f64>>,
    #[serde(rename = "M21")]
    pub m21: Vec<Vec<f64>>,
    #[serde(rename = "M22")]
    pub m22: Vec<Vec<f64>>,
}

impl LfrModel {
    /// The LFR with the description of the model it represents (the LPV body's header).
    pub fn new(lpv: LpvModel, lfr: &Lfr) -> LfrModel {
        LfrModel {
            model_id: lpv.model_id,
            frequency_unit: lpv.frequency_unit,
            inputs: lpv.inputs,
            outputs: lpv.outputs,
            order: lpv.order,
            mach_range: lpv.mach_range,
            variable: lpv.variable,
            delta_size: lfr.delta_size() as u64,
            chains: lfr
                .chains
                .iter()
                .map(|&(length, size)| LfrChain {
                    length: length as u64,
                    size: size as u64,
                })
                .collect(),
            m11: rows(&lfr.m11),
            m12: rows(&lfr.m12),
            m21: rows(&lfr.m21),
            m22: rows(&lfr.m22),
        }
    }
}
