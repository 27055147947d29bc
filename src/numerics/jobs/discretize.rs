//! The `discretize` job: a stored continuous-time model (the instance at `mach` for a
//! parametric one), in physical time, through `discretization::discretize`, returned as a new
//! discrete-time ODE-form model.

use faer::Mat;

use crate::numerics::discretization::{self, DiscretizeOptions};
use crate::numerics::model::{LinearModel, Model};
use crate::numerics::models::quality::Quality;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::{Error, Form, FrequencyUnit, Monitor, StateSpace};

/// The resolved options of a discretize job.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscretizeJob {
    pub options: DiscretizeOptions,
    /// a model in reduced frequency k = ωb/V: V (length per second) and b (length, same unit)
    pub velocity: Option<f64>,
    pub reference_length: Option<f64>,
    /// required for, and only for, a parametric model
    pub mach: Option<f64>,
}

/// A model in reduced time (s̄ = s·b/V) in seconds: H(s̄) = C(s̄E − A)⁻¹B + D + D1 s̄ + D2 s̄²
/// becomes E ← (b/V)E (or A, B ← (V/b)A, (V/b)B when E = I), D1 ← (b/V)D1, D2 ← (b/V)²D2.
pub fn in_seconds(
    model: StateSpace,
    unit: FrequencyUnit,
    velocity: Option<f64>,
    reference_length: Option<f64>,
) -> Result<StateSpace, Error> {
    match (unit, velocity, reference_length) {
        (FrequencyUnit::Reduced, Some(v), Some(b)) if v > 0.0 && b > 0.0 => {
            let t = b / v;
            let scale = |m: &Mat<f64>, f: f64| m * faer::Scale(f);
            let mut out = model.clone();
            match &model.e {
                Some(e) => out.e = Some(scale(e, t)),
                None => {
                    out.a = scale(&model.a, 1.0 / t);
                    out.b = scale(&model.b, 1.0 / t);
                }
            }
            out.d1 = model.d1.as_ref().map(|m| scale(m, t));
            out.d2 = model.d2.as_ref().map(|m| scale(m, t * t));
            Ok(out)
        }
        (FrequencyUnit::Reduced, _, _) => Err(Error::option(
            if velocity.is_none() {
                "velocity"
            } else {
                "reference_length"
            },
            "the model is in reduced frequency k = ωb/V, in reduced time: sampling it at h \
             seconds needs the velocity V and the reference length b (positive, b/V in \
             seconds) to turn it into physical time",
        )),
        (_, None, None) => Ok(model),
        _ => Err(Error::option(
            if velocity.is_some() {
                "velocity"
            } else {
                "reference_length"
            },
            "only for a model in reduced frequency: this model is in physical time already",
        )),
    }
}

/// Enough `points` for the size asked for, checked when the job is posted (the model's shape
/// is known, its matrices are not read).
pub fn check_points(
    method: &discretization::LoewnerDriven,
    size: discretization::LoewnerSize,
    n_outputs: usize,
    n_inputs: usize,
) -> Result<(), Error> {
    discretization::loewner_driven::check_points(method, size, n_outputs, n_inputs)
}

/// What the model's matrices say the job cannot do, found before it is queued: an exact
/// method (zoh, foh, tustin) needs a proper state space, which a model with a polynomial part
/// D1·s + D2·s² or a singular E does not have. The Loewner-driven method reads only the
/// response, so anything passes.
pub fn check_model(model: &Model, job: &DiscretizeJob) -> Result<(), Error> {
    if matches!(
        job.options.method,
        discretization::DiscretizeMethod::Loewner(_)
    ) {
        return Ok(());
    }
    if matches!(model.time(), TimeDomain::Discrete { .. }) {
        return Ok(());
    }
    let instance = model.instance(job.mach, None)?;
    discretization::proper_model(&instance.state_space, job.options.method.as_str()).map(|_| ())
}

pub fn discretize(
    model: &Model,
    job: &DiscretizeJob,
    monitor: &dyn Monitor,
) -> Result<Model, Error> {
    crate::numerics::threads::sequential_kernels();
    if let TimeDomain::Discrete { sampling_time } = model.time() {
        return Err(Error::InvalidModel(format!(
            "is already a discrete-time model (sampling time {sampling_time} s): discretize \
             jobs read continuous-time models"
        )));
    }
    let instance = model.instance(job.mach, None)?;
    let unit = model.unit();
    let continuous = in_seconds(
        instance.state_space,
        unit,
        job.velocity,
        job.reference_length,
    )?;
    let sampled = discretization::discretize(&continuous, &job.options, monitor)?;
    let stable = sampled.quality.largest_pole_modulus < 1.0;
    let quality = Quality {
        states: sampled.model.order(),
        stable,
        warnings: sampled.warnings,
        discretization: Some(sampled.quality),
        ..Quality::default()
    };
    Ok(Model::Linear(LinearModel {
        time: TimeDomain::Discrete {
            sampling_time: job.options.sampling_time,
        },
        // a model in reduced frequency is in seconds now
        unit: match unit {
            FrequencyUnit::Reduced => FrequencyUnit::RadPerS,
            other => other,
        },
        form: Form::Ode,
        ode: Some(sampled.model),
        descriptor: None,
        quality: Some(quality),
    }))
}
