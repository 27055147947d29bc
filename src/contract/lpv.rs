//! Body of `GET /v1/models/{id}/lpv`: the coefficient matrices of an LPV model
//! (`numerics::parametric::lpv`, paper 003), the variable they are polynomials in and its range.

use serde::Serialize;
use utoipa::ToSchema;

use crate::contract::model::{LpvSet, MatrixSet};
use crate::contract::names;
use crate::contract::typed::rows;
use crate::contract::Problem;
use crate::numerics::FrequencyUnit;

/// The polynomials of the coefficients: Chebyshev's, T₀ = 1, T₁ = x, Tᵢ₊₁ = 2x·Tᵢ − Tᵢ₋₁.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PolynomialBasis {
    Chebyshev,
}

/// x = (mach − centre) / half_width: the training Mach range mapped onto [−1, 1].
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LpvVariable {
    pub centre: f64,
    pub half_width: f64,
}

/// The coefficient matrices of Tᵢ(x): A(M) = Σᵢ Aᵢ·Tᵢ(x), and likewise B, C, D, D1, D2.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LpvTerm {
    /// i, the degree of Tᵢ
    pub index: u64,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    #[serde(rename = "D1")]
    pub d1: Vec<Vec<f64>>,
    #[serde(rename = "D2")]
    pub d2: Vec<Vec<f64>>,
}

/// An LPV model's coefficients. Its state space at Mach M (within `mach_range`) is
/// Σᵢ Tᵢ(x)·(Aᵢ, Bᵢ, Cᵢ, Dᵢ, D1ᵢ, D2ᵢ), x = (M − centre)/half_width, in the ODE form
/// (E = I): what `GET /v1/models/{id}/state-space?mach=M` returns, to rounding. The states are
/// in one modal basis at every Mach: `real_modes` real poles first (one state each, A
/// diagonal there), then complex pairs, two adjacent states each with A's block
/// [[σ, −ω], [ω, σ]].
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LpvModel {
    pub model_id: String,
    pub frequency_unit: names::FrequencyUnit,
    /// The model's input names; null when it has none.
    pub inputs: Option<Vec<String>>,
    /// The model's output names; null when it has none.
    pub outputs: Option<Vec<String>>,
    /// states, the same at every Mach
    pub order: u64,
    /// d: the terms are T₀ … T_d
    pub degree: u64,
    /// [lo, hi]: the training range, where instances exist
    pub mach_range: [f64; 2],
    pub basis: PolynomialBasis,
    pub variable: LpvVariable,
    pub real_modes: u64,
    pub terms: Vec<LpvTerm>,
}

/// What the body needs besides the stored coefficients.
pub struct LpvContext<'a> {
    pub model_id: &'a str,
    pub frequency_unit: &'a str,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    pub mach_range: [f64; 2],
}

impl LpvModel {
    pub fn new(set: &LpvSet, context: LpvContext<'_>) -> Result<LpvModel, Problem> {
        let corrupt = |what: &str| Problem::new(500, "corrupt model", what.to_string());
        let unit = FrequencyUnit::parse(context.frequency_unit)
            .ok_or_else(|| corrupt("unknown frequency unit"))?;
        let terms = set
            .terms
            .iter()
            .enumerate()
            .map(|(i, m)| term(i, m))
            .collect::<Result<Vec<_>, Problem>>()?;
        Ok(LpvModel {
            model_id: context.model_id.to_string(),
            frequency_unit: unit.into(),
            inputs: context.inputs,
            outputs: context.outputs,
            order: set.terms.first().map_or(0, |m| m.n_states) as u64,
            degree: set.degree as u64,
            mach_range: context.mach_range,
            basis: PolynomialBasis::Chebyshev,
            variable: LpvVariable {
                centre: set.centre,
                half_width: set.half_width,
            },
            real_modes: set.real_modes as u64,
            terms,
        })
    }
}

fn term(index: usize, set: &MatrixSet) -> Result<LpvTerm, Problem> {
    let ss = set.to_state_space()?;
    let zero = faer::Mat::<f64>::zeros(ss.d.nrows(), ss.d.ncols());
    Ok(LpvTerm {
        index: index as u64,
        a: rows(&ss.a),
        b: rows(&ss.b),
        c: rows(&ss.c),
        d: rows(&ss.d),
        d1: rows(ss.d1.as_ref().unwrap_or(&zero)),
        d2: rows(ss.d2.as_ref().unwrap_or(&zero)),
    })
}
