//! The flutter result document (issue 22 item 3, API.md "Flutter result"): one type per JSON
//! shape, what `GET /v1/jobs/{id}/result` serves and `aerorom flutter` prints.
//!
//! A number the analysis could not give (a root that did not converge to a finite value) is
//! written as null; reading the document back turns null into NaN, so that the plots drawn
//! from a stored result leave such points out instead of failing.

use serde::{Deserialize, Deserializer, Serialize};
use utoipa::ToSchema;

use crate::numerics::aeroelastic::analysis::{FlutterCase, ModeCurve};
use crate::numerics::aeroelastic::crossings::{Crossing, CrossingKind};
use crate::numerics::jobs::{FlutterAnalysis, FlutterMethod};

/// One structural mode's roots over the velocities, index by index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FlutterModeView {
    /// 0-based index of the structural mode: the structure's modes in vacuo by ascending
    /// frequency; each curve follows its root by eigenvector correlation.
    pub mode: usize,
    /// Im p / 2π per velocity.
    #[serde(deserialize_with = "numbers_or_nan")]
    pub frequency_hz: Vec<f64>,
    /// NASTRAN's g = 2·Re p/|Im p| per velocity (positive: unstable); null for a real root.
    pub damping: Vec<Option<f64>>,
    /// ζ = −Re p/|p| per velocity (positive: damped).
    #[serde(deserialize_with = "numbers_or_nan")]
    pub damping_ratio: Vec<f64>,
    /// k = ω b / V per velocity.
    #[serde(deserialize_with = "numbers_or_nan")]
    pub reduced_frequency: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CrossingKindView {
    /// g of an oscillating root crosses 0 upwards
    Flutter,
    /// a real root crosses 0 to the right half-plane
    Divergence,
}

/// A flutter or divergence point, interpolated between the velocities and refined.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CrossingView {
    pub kind: CrossingKindView,
    /// the index of the mode in `modes`
    pub mode: usize,
    #[serde(deserialize_with = "number_or_nan")]
    pub velocity: f64,
    #[serde(deserialize_with = "number_or_nan")]
    pub frequency_hz: f64,
    #[serde(deserialize_with = "number_or_nan")]
    pub reduced_frequency: f64,
    #[serde(deserialize_with = "number_or_nan")]
    pub density: f64,
    pub mach: Option<f64>,
    /// q = ρV²/2 at the crossing
    #[serde(deserialize_with = "number_or_nan")]
    pub dynamic_pressure: f64,
}

/// The analysis at one (Mach, density).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FlutterCaseView {
    /// null for a non-parametric input
    pub mach: Option<f64>,
    pub density: f64,
    pub velocities: Vec<f64>,
    pub modes: Vec<FlutterModeView>,
    pub crossings: Vec<CrossingView>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FlutterMethodView {
    StateSpace,
    Pk,
}

/// The result of a flutter job with several (Mach, density) cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FlutterCases {
    /// Mach-major, then density, in the order of the options
    pub cases: Vec<FlutterCaseView>,
    pub method: FlutterMethodView,
    pub warnings: Vec<String>,
}

/// The result of a flutter job with one (Mach, density) case: the case's fields at the top.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FlutterSingleCase {
    #[serde(flatten)]
    pub case: FlutterCaseView,
    pub method: FlutterMethodView,
    pub warnings: Vec<String>,
}

/// A flutter job's result document: the case's fields at the top for one (Mach, density),
/// `cases` for several.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum FlutterResult {
    Several(FlutterCases),
    One(FlutterSingleCase),
}

impl FlutterResult {
    pub fn of(analysis: &FlutterAnalysis) -> FlutterResult {
        let method = match analysis.method {
            FlutterMethod::StateSpace => FlutterMethodView::StateSpace,
            FlutterMethod::Pk => FlutterMethodView::Pk,
        };
        let warnings = analysis.warnings.clone();
        match analysis.cases.as_slice() {
            [one] => FlutterResult::One(FlutterSingleCase {
                case: case_view(one),
                method,
                warnings,
            }),
            many => FlutterResult::Several(FlutterCases {
                cases: many.iter().map(case_view).collect(),
                method,
                warnings,
            }),
        }
    }

    pub fn cases(&self) -> Vec<&FlutterCaseView> {
        match self {
            FlutterResult::Several(c) => c.cases.iter().collect(),
            FlutterResult::One(c) => vec![&c.case],
        }
    }

    pub fn method(&self) -> FlutterMethodView {
        match self {
            FlutterResult::Several(c) => c.method,
            FlutterResult::One(c) => c.method,
        }
    }
}

fn case_view(case: &FlutterCase) -> FlutterCaseView {
    FlutterCaseView {
        mach: case.mach,
        density: case.density,
        velocities: case.velocities.clone(),
        modes: case.modes.iter().map(mode_view).collect(),
        crossings: case.crossings.iter().map(crossing_view).collect(),
    }
}

fn mode_view(m: &ModeCurve) -> FlutterModeView {
    FlutterModeView {
        mode: m.mode,
        frequency_hz: m.frequency_hz.clone(),
        damping: m.damping.clone(),
        damping_ratio: m.damping_ratio.clone(),
        reduced_frequency: m.reduced_frequency.clone(),
    }
}

fn crossing_view(c: &Crossing) -> CrossingView {
    CrossingView {
        kind: match c.kind {
            CrossingKind::Flutter => CrossingKindView::Flutter,
            CrossingKind::Divergence => CrossingKindView::Divergence,
        },
        mode: c.mode,
        velocity: c.velocity,
        frequency_hz: c.frequency_hz,
        reduced_frequency: c.reduced_frequency,
        density: c.density,
        mach: c.mach,
        dynamic_pressure: c.dynamic_pressure,
    }
}

fn number_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn numbers_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let list = Vec::<Option<f64>>::deserialize(d)?;
    Ok(list.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(mach: Option<f64>) -> FlutterCaseView {
        FlutterCaseView {
            mach,
            density: 1.225,
            velocities: vec![10.0, 20.0],
            modes: vec![FlutterModeView {
                mode: 0,
                frequency_hz: vec![1.5, f64::NAN],
                damping: vec![Some(-0.1), None],
                damping_ratio: vec![0.05, 1.0],
                reduced_frequency: vec![0.3, 0.0],
            }],
            crossings: vec![CrossingView {
                kind: CrossingKindView::Divergence,
                mode: 0,
                velocity: 15.0,
                frequency_hz: 0.0,
                reduced_frequency: 0.0,
                density: 1.225,
                mach,
                dynamic_pressure: 0.5 * 1.225 * 225.0,
            }],
        }
    }

    #[test]
    fn one_case_is_flat_several_are_listed_and_both_read_back() {
        let one = FlutterResult::One(FlutterSingleCase {
            case: case(None),
            method: FlutterMethodView::Pk,
            warnings: vec![],
        });
        let text = serde_json::to_value(&one).unwrap();
        assert_eq!(text["velocities"], serde_json::json!([10.0, 20.0]));
        assert_eq!(text["method"], "pk");
        assert_eq!(text["crossings"][0]["kind"], "divergence");
        // NaN is written as null and read back as NaN
        assert!(text["modes"][0]["frequency_hz"][1].is_null());
        let back: FlutterResult = serde_json::from_value(text).unwrap();
        assert!(back.cases()[0].modes[0].frequency_hz[1].is_nan());
        assert_eq!(back.method(), FlutterMethodView::Pk);

        let several = FlutterResult::Several(FlutterCases {
            cases: vec![case(Some(0.5)), case(Some(0.8))],
            method: FlutterMethodView::StateSpace,
            warnings: vec!["w".into()],
        });
        let text = serde_json::to_value(&several).unwrap();
        assert!(text.get("velocities").is_none());
        let back: FlutterResult = serde_json::from_value(text).unwrap();
        assert_eq!(back.cases().len(), 2);
        assert_eq!(back.cases()[1].mach, Some(0.8));
    }
}
