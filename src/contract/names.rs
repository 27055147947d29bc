//! Closed sets of names the API uses in options and in quality blocks, serialized as they
//! are written (`snake_case`) and listed as enums in the OpenAPI document.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::numerics::models::data::FrequencyUnit as EngineUnit;
use crate::numerics::models::stability::Stabilize as EngineStabilize;
use crate::numerics::models::state_space::{Form as EngineForm, TimeDomain as EngineTime};

/// What the numbers in `frequencies` are: Hz, rad/s, or reduced frequency k = ωb/V.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
pub enum FrequencyUnit {
    #[serde(rename = "reduced")]
    Reduced,
    #[serde(rename = "rad/s")]
    RadPerS,
    #[serde(rename = "hz")]
    Hz,
}

impl From<EngineUnit> for FrequencyUnit {
    fn from(unit: EngineUnit) -> FrequencyUnit {
        match unit {
            EngineUnit::Reduced => FrequencyUnit::Reduced,
            EngineUnit::RadPerS => FrequencyUnit::RadPerS,
            EngineUnit::Hz => FrequencyUnit::Hz,
        }
    }
}

impl From<FrequencyUnit> for EngineUnit {
    fn from(unit: FrequencyUnit) -> EngineUnit {
        match unit {
            FrequencyUnit::Reduced => EngineUnit::Reduced,
            FrequencyUnit::RadPerS => EngineUnit::RadPerS,
            FrequencyUnit::Hz => EngineUnit::Hz,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum TimeDomain {
    Continuous,
    Discrete,
}

impl From<EngineTime> for TimeDomain {
    fn from(time: EngineTime) -> TimeDomain {
        match time {
            EngineTime::Continuous => TimeDomain::Continuous,
            EngineTime::Discrete { .. } => TimeDomain::Discrete,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Form {
    Descriptor,
    Ode,
}

impl From<EngineForm> for Form {
    fn from(form: EngineForm) -> Form {
        match form {
            EngineForm::Descriptor => Form::Descriptor,
            EngineForm::Ode => Form::Ode,
        }
    }
}

impl From<Form> for EngineForm {
    fn from(form: Form) -> EngineForm {
        match form {
            Form::Descriptor => EngineForm::Descriptor,
            Form::Ode => EngineForm::Ode,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Stabilize {
    Mirror,
    Relocate,
    Drop,
    Hinf,
    None,
}

impl From<EngineStabilize> for Stabilize {
    fn from(rule: EngineStabilize) -> Stabilize {
        match rule {
            EngineStabilize::Mirror => Stabilize::Mirror,
            EngineStabilize::Relocate => Stabilize::Relocate,
            EngineStabilize::Drop => Stabilize::Drop,
            EngineStabilize::Hinf => Stabilize::Hinf,
            EngineStabilize::None => Stabilize::None,
        }
    }
}

impl From<Stabilize> for EngineStabilize {
    fn from(rule: Stabilize) -> EngineStabilize {
        match rule {
            Stabilize::Mirror => EngineStabilize::Mirror,
            Stabilize::Relocate => EngineStabilize::Relocate,
            Stabilize::Drop => EngineStabilize::Drop,
            Stabilize::Hinf => EngineStabilize::Hinf,
            Stabilize::None => EngineStabilize::None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ReduceMethod {
    BalancedTruncation,
    Irka,
    FrequencyLimited,
}

impl ReduceMethod {
    /// The method of the engine's name for it (`reduction::ReduceMethod::as_str`).
    pub fn named(name: &str) -> ReduceMethod {
        match name {
            "irka" => ReduceMethod::Irka,
            "frequency_limited" => ReduceMethod::FrequencyLimited,
            _ => ReduceMethod::BalancedTruncation,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiscretizeMethod {
    Loewner,
    Zoh,
    Foh,
    Tustin,
}

impl DiscretizeMethod {
    /// The method of the engine's name for it (`discretization::DiscretizeMethod::as_str`).
    pub fn named(name: &str) -> DiscretizeMethod {
        match name {
            "zoh" => DiscretizeMethod::Zoh,
            "foh" => DiscretizeMethod::Foh,
            "tustin" => DiscretizeMethod::Tustin,
            _ => DiscretizeMethod::Loewner,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::discretization::{DiscretizeMethod as Discretize, LoewnerDriven};
    use crate::numerics::reduction::ReduceMethod as Reduce;

    /// Every engine method's name comes back as itself, so `named` misses none.
    #[test]
    fn every_engine_method_keeps_its_name() {
        let reduce = [
            Reduce::BalancedTruncation,
            Reduce::Irka,
            Reduce::FrequencyLimited { band: (1.0, 2.0) },
        ];
        for m in reduce {
            let json = serde_json::to_value(ReduceMethod::named(m.as_str())).unwrap();
            assert_eq!(json, m.as_str());
        }
        let discretize = [
            Discretize::Zoh,
            Discretize::Foh,
            Discretize::Tustin { prewarp: None },
            Discretize::Loewner(LoewnerDriven {
                points: 8,
                size: None,
                stabilize: EngineStabilize::Mirror,
            }),
        ];
        for m in discretize {
            let json = serde_json::to_value(DiscretizeMethod::named(m.as_str())).unwrap();
            assert_eq!(json, m.as_str());
        }
        for rule in [
            EngineStabilize::Mirror,
            EngineStabilize::Relocate,
            EngineStabilize::Drop,
            EngineStabilize::Hinf,
            EngineStabilize::None,
        ] {
            let json = serde_json::to_value(Stabilize::from(rule)).unwrap();
            assert_eq!(json, rule.as_str());
        }
    }
}
