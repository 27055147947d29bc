//! The `reduce` job: a stored model (the instance at `mach` for a parametric one) through
//! `reduction::reduce`, returned as a new ODE-form model.

use crate::numerics::model::{LinearModel, Model};
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::quality::Quality;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::reduction::{self, ReduceOptions};
use crate::numerics::{Error, Form, Monitor};

/// The resolved options of a reduce job.
#[derive(Debug, Clone, PartialEq)]
pub struct ReduceJob {
    pub options: ReduceOptions,
    /// required for, and only for, a parametric model
    pub mach: Option<f64>,
}

pub fn reduce(model: &Model, job: &ReduceJob, monitor: &dyn Monitor) -> Result<Model, Error> {
    crate::numerics::threads::sequential_kernels();
    if let TimeDomain::Discrete { .. } = model.time() {
        return Err(Error::option(
            "model_id",
            "is a discrete-time model: reduce jobs read continuous-time models",
        ));
    }
    let instance = model.instance(job.mach, None)?;
    let reduced = reduction::reduce(&instance.state_space, &job.options, monitor)?;
    let poles = descriptor_poles(&reduced.model)?;
    let quality = Quality {
        states: reduced.model.order(),
        stable: is_stable(&poles),
        reduction: Some(reduced.quality),
        ..Quality::default()
    };
    Ok(Model::Linear(LinearModel {
        time: TimeDomain::Continuous,
        unit: model.unit(),
        form: Form::Ode,
        ode: Some(reduced.model),
        descriptor: None,
        quality: Some(quality),
    }))
}
