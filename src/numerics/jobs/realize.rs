//! The `realize` job: a non-parametric dataset through the Loewner pipeline
//! (`realization::realize`), or a parametric one through the chosen method over Mach.

use crate::numerics::model::{LinearModel, Model, Parametric};
use crate::numerics::models::data::Response;
use crate::numerics::models::quality::{MachError, Quality};
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::parametric::{self, Method, ParametricModel};
use crate::numerics::realization::compare;
use crate::numerics::realization::FitMethod;
use crate::numerics::realization::{self, Plan, RealizeOptions, PENCIL_COPIES};
use crate::numerics::{Error, Form, FrequencyData, Monitor};

/// The resolved options of a realize job.
#[derive(Debug, Clone, PartialEq)]
pub struct RealizeJob {
    pub options: RealizeOptions,
    /// required for, and only for, a parametric dataset
    pub parametric: Option<Method>,
    /// other methods and sizes to fit beside the model, reported in its quality
    pub compare: Option<Comparison>,
}

/// Every method at every number of states: `quality.comparison`.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub methods: Vec<FitMethod>,
    pub states: Vec<usize>,
}

/// `aerorom compare`: every method of the comparison at every number of states on one response,
/// each with its held-out error, without a model to keep.
pub fn compare_methods(
    response: &Response,
    options: &RealizeOptions,
    comparison: &Comparison,
    monitor: &dyn Monitor,
) -> Result<Vec<crate::numerics::models::quality::ComparisonRow>, Error> {
    crate::numerics::threads::sequential_kernels();
    compare(
        response,
        options,
        &comparison.methods,
        &comparison.states,
        monitor,
    )
}

pub fn realize(
    data: &FrequencyData,
    job: &RealizeJob,
    monitor: &dyn Monitor,
) -> Result<Model, Error> {
    crate::numerics::threads::sequential_kernels();
    match (job.parametric, data.is_parametric()) {
        (Some(_), false) => Err(Error::option("parametric", "only for a parametric dataset")),
        (None, true) => Err(Error::option(
            "parametric",
            "is required for a parametric dataset: {\"method\": \"global_basis\"} or \
             {\"method\": \"tm_interpolation\"}, {\"method\": \"common_poles\"} with `states` or \
             {\"method\": \"lpv\", \"degree\": d} with `states`",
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
            let mut realized = realization::realize(data, &job.options, monitor)?;
            if let Some(c) = &job.compare {
                let response = Response::from_data(data, 0);
                realized.quality.comparison =
                    compare(&response, &job.options, &c.methods, &c.states, monitor)?;
            }
            Ok(Model::Linear(LinearModel {
                time: TimeDomain::Continuous,
                unit: data.unit,
                form: realized.form,
                ode: Some(realized.state_space(Form::Ode)),
                descriptor: realized.descriptor,
                quality: Some(realized.quality),
            }))
        }
    }
}

/// The shape of a dataset, all a memory estimate needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataShape {
    /// per Mach value
    pub n_frequencies: usize,
    pub n_outputs: usize,
    pub n_inputs: usize,
    /// 1 for a non-parametric dataset
    pub n_mach: usize,
}

impl DataShape {
    pub fn of(data: &FrequencyData) -> DataShape {
        DataShape {
            n_frequencies: data.frequencies.len(),
            n_outputs: data.n_outputs(),
            n_inputs: data.n_inputs(),
            n_mach: data.samples.len().max(1),
        }
    }
}

/// Refuses, before anything is allocated, a realize job whose pencils would need more than
/// `limit` bytes. The global basis holds every Mach value's pencil and their concatenations
/// at once (about eight copies per Mach value); the other methods one realization at a time.
pub fn check_memory(shape: DataShape, job: &RealizeJob, limit: u64) -> Result<Plan, Error> {
    let plan = Plan::of_shape(
        shape.n_frequencies,
        shape.n_outputs,
        shape.n_inputs,
        &job.options,
    );
    let copies = match job.parametric {
        Some(Method::GlobalBasis) => 8 * shape.n_mach as u64 + 2,
        _ => PENCIL_COPIES,
    };
    plan.check_memory(copies, limit)?;
    Ok(plan)
}

/// An LPV model's polynomials can leave the left half plane between the training Mach
/// numbers although every local model is stable: said in words, with where and how far.
fn unstable_between(lpv: &crate::numerics::parametric::lpv::Lpv) -> Option<String> {
    let (real_part, mach) = lpv.spectral_abscissa();
    (real_part >= 0.0).then(|| {
        format!(
            "the LPV model is unstable between the training Mach numbers: at Mach {mach:.4} a \
             pole has real part {real_part:.3e} (the largest over the training range); a lower \
             `parametric.degree` smooths the polynomials, and `\"method\": \"minimum_state\"` \
             local fits have the same stable poles at every Mach"
        )
    })
}

/// The worst training-Mach figures, with the error at each.
/// A common-pole or LPV model adds its number of states and its leave-one-Mach-out error; an
/// LPV model unstable between the training Mach numbers is not `stable`, with a warning.
fn parametric_quality(model: &ParametricModel) -> Quality {
    let worst =
        |f: fn(&parametric::TrainingFit) -> f64| model.per_mach.iter().map(f).fold(0.0, f64::max);
    let common = matches!(model.method, Method::CommonPoles | Method::Lpv { .. });
    let between = model.lpv.as_ref().and_then(unstable_between);
    Quality {
        states: if common {
            model.pole_count.unwrap_or(0)
        } else {
            0
        },
        fit_error: if common {
            worst(|t| t.worst_relative_error)
        } else {
            0.0
        },
        validation: model.validation.clone(),
        normalized_error: worst(|t| t.normalized_error),
        max_abs_error: worst(|t| t.max_abs_error),
        singular_values: model.singular_values.clone(),
        stable: model.per_mach.iter().all(|t| t.stable) && between.is_none(),
        warnings: between.into_iter().collect(),
        per_mach: model
            .per_mach
            .iter()
            .map(|t| MachError {
                mach: t.mach,
                normalized_error: t.normalized_error,
            })
            .collect(),
        ..Quality::default()
    }
}
