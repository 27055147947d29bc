//! The `realize` job: a non-parametric dataset through the Loewner pipeline
//! (`realization::realize`), or a parametric one through the chosen method over Mach.

use crate::numerics::model::{LinearModel, Model, Parametric};
use crate::numerics::models::quality::{MachError, Quality};
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::parametric::{self, Method, ParametricModel};
use crate::numerics::realization::{self, RealizeOptions};
use crate::numerics::{Error, Form, FrequencyData, Monitor};

/// The resolved options of a realize job.
#[derive(Debug, Clone, PartialEq)]
pub struct RealizeJob {
    pub options: RealizeOptions,
    /// required for, and only for, a parametric dataset
    pub parametric: Option<Method>,
}

pub fn realize(
    data: &FrequencyData,
    job: &RealizeJob,
    monitor: &dyn Monitor,
) -> Result<Model, Error> {
    match (job.parametric, data.is_parametric()) {
        (Some(_), false) => Err(Error::option("parametric", "only for a parametric dataset")),
        (None, true) => Err(Error::option(
            "parametric",
            "is required for a parametric dataset: {\"method\": \"global_basis\"} or \
             {\"method\": \"tm_interpolation\"}",
        )),
        (Some(method), true) => {
            let model = parametric::build(data, method, &job.options, monitor)?;
            Ok(Model::Parametric(Box::new(Parametric {
                unit: data.unit,
                quality: Some(parametric_quality(&model)),
                model,
            })))
        }
        (None, false) => {
            let realized = realization::realize(data, &job.options, monitor)?;
            Ok(Model::Linear(LinearModel {
                time: TimeDomain::Continuous,
                unit: data.unit,
                form: realized.form,
                ode: Some(realized.state_space(Form::Ode)),
                descriptor: Some(realized.descriptor),
                quality: Some(realized.quality),
            }))
        }
    }
}

/// The worst training-Mach figures, with the error at each.
fn parametric_quality(model: &ParametricModel) -> Quality {
    let worst =
        |f: fn(&parametric::TrainingFit) -> f64| model.per_mach.iter().map(f).fold(0.0, f64::max);
    Quality {
        normalized_error: worst(|t| t.normalized_error),
        max_abs_error: worst(|t| t.max_abs_error),
        singular_values: model.singular_values.clone(),
        stable: model.per_mach.iter().all(|t| t.stable),
        per_mach: model
            .per_mach
            .iter()
            .map(|t| MachError {
                mach: t.mach,
                normalized_error: t.normalized_error,
            })
            .collect(),
        warnings: Vec::new(),
    }
}
