//! What a job produces and the service stores: a state-space model in one or both forms, or a
//! parametric model over Mach; and the one way to get a servable instance of either.

use crate::numerics::models::data::FrequencyUnit;
use crate::numerics::models::instance::Instance;
use crate::numerics::models::quality::Quality;
use crate::numerics::models::state_space::{Form, StateSpace, TimeDomain};
use crate::numerics::parametric::ParametricModel;
use crate::numerics::realization::descriptor_to_ode;
use crate::numerics::Error;

/// A model that is not parametric: the realization in the form it was built in, and in the
/// other form where one exists.
#[derive(Debug, Clone)]
pub struct LinearModel {
    pub time: TimeDomain,
    pub unit: FrequencyUnit,
    /// the form the model was built (or imported) in
    pub form: Form,
    pub ode: Option<StateSpace>,
    pub descriptor: Option<StateSpace>,
    pub quality: Option<Quality>,
}

#[derive(Debug, Clone)]
pub struct Parametric {
    pub unit: FrequencyUnit,
    pub model: ParametricModel,
    pub quality: Option<Quality>,
}

// one value per stored or served model: boxing the common variant would buy nothing
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Model {
    Linear(LinearModel),
    Parametric(Box<Parametric>),
}

impl Model {
    pub fn form(&self) -> Form {
        match self {
            Model::Linear(m) => m.form,
            Model::Parametric(p) => p.model.options.form,
        }
    }

    pub fn unit(&self) -> FrequencyUnit {
        match self {
            Model::Linear(m) => m.unit,
            Model::Parametric(p) => p.unit,
        }
    }

    pub fn time(&self) -> TimeDomain {
        match self {
            Model::Linear(m) => m.time,
            Model::Parametric(_) => TimeDomain::Continuous,
        }
    }

    pub fn quality(&self) -> Option<&Quality> {
        match self {
            Model::Linear(m) => m.quality.as_ref(),
            Model::Parametric(p) => p.quality.as_ref(),
        }
    }

    /// States of the built form (of the instance at the middle training Mach for a parametric
    /// model, whose order is the same at every Mach).
    pub fn order(&self) -> Result<usize, Error> {
        match self {
            Model::Linear(m) => Ok(m.built()?.order()),
            Model::Parametric(p) => {
                let middle = p.model.mach[p.model.mach.len() / 2];
                Ok(p.model
                    .instantiate(middle)?
                    .state_space(self.form())
                    .order())
            }
        }
    }

    pub fn n_inputs(&self) -> usize {
        match self {
            Model::Linear(m) => m
                .ode
                .as_ref()
                .or(m.descriptor.as_ref())
                .map_or(0, |s| s.n_inputs()),
            Model::Parametric(p) => p.model.n_inputs(),
        }
    }

    pub fn n_outputs(&self) -> usize {
        match self {
            Model::Linear(m) => m
                .ode
                .as_ref()
                .or(m.descriptor.as_ref())
                .map_or(0, |s| s.n_outputs()),
            Model::Parametric(p) => p.model.n_outputs(),
        }
    }

    pub fn mach_range(&self) -> Option<(f64, f64)> {
        match self {
            Model::Linear(_) => None,
            Model::Parametric(p) => Some(p.model.mach_range()),
        }
    }

    /// The realization at `mach` (required for, and only for, a parametric model) in `form`
    /// (default: the form the model was built in).
    pub fn instance(&self, mach: Option<f64>, form: Option<Form>) -> Result<Instance, Error> {
        let form = form.unwrap_or(self.form());
        match self {
            Model::Parametric(p) => {
                let mach = mach
                    .ok_or_else(|| Error::option("mach", "is required for a parametric model"))?;
                let at = p.model.instantiate(mach)?;
                Instance::new(
                    at.state_space(form),
                    form,
                    TimeDomain::Continuous,
                    p.unit,
                    Some(mach),
                )
            }
            Model::Linear(m) => {
                if mach.is_some() {
                    return Err(Error::option(
                        "mach",
                        "this model is not parametric: omit `mach`",
                    ));
                }
                Instance::new(m.state_space(form)?, form, m.time, m.unit, None)
            }
        }
    }
}

impl LinearModel {
    /// The realization in `form`: stored, an ODE-form model without polynomial part seen as a
    /// descriptor model with E = I, or a descriptor model (an imported one) in its ODE form.
    pub fn state_space(&self, form: Form) -> Result<StateSpace, Error> {
        match (form, &self.ode, &self.descriptor) {
            (Form::Ode, Some(ss), _) | (Form::Descriptor, _, Some(ss)) => Ok(ss.clone()),
            (Form::Descriptor, Some(ss), None) => ss.as_descriptor(),
            (Form::Ode, None, Some(ss)) => descriptor_to_ode(ss),
            (Form::Ode, None, None) => {
                Err(Error::InvalidData("the model holds no realization".into()))
            }
            (Form::Descriptor, None, None) => {
                Err(Error::InvalidData("the model holds no realization".into()))
            }
        }
    }

    pub fn built(&self) -> Result<StateSpace, Error> {
        self.state_space(self.form)
    }
}
