//! The `aeroelastic` job: a stored aerodynamic model in reduced frequency (the instance at
//! `mach` for a parametric one) and a structure, assembled at one flight condition into the
//! aeroelastic state space of paper 000 eq. (2) in seconds.

use crate::numerics::aeroelastic::{aeroelastic_state_space, Flight, Structure, StructureInput};
use crate::numerics::model::{LinearModel, Model};
use crate::numerics::models::instance::Instance;
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::quality::Quality;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::{Error, Form, FrequencyUnit, Monitor};

/// The resolved options of an aeroelastic job.
#[derive(Debug, Clone)]
pub struct AeroelasticJob {
    pub structure: StructureInput,
    pub flight: Flight,
    /// required for, and only for, a parametric model
    pub mach: Option<f64>,
}

/// The aerodynamic model's realization an aeroelastic assembly reads: the form the model was
/// built in (realize's `form`: the ODE form with its polynomial part D0, D1, D2, or the
/// descriptor form, whose improper part is in its infinite eigenvalues); it must be a
/// continuous model in reduced frequency.
pub fn aerodynamic_instance(model: &Model, mach: Option<f64>) -> Result<Instance, Error> {
    if model.unit() != FrequencyUnit::Reduced {
        return Err(Error::option(
            "model_id",
            "is not in reduced frequency: an aerodynamic model for aeroelastic analysis maps \
             displacements to generalized forces as a function of k = ωb/V (frequency_unit \
             \"reduced\")",
        ));
    }
    if let TimeDomain::Discrete { .. } = model.time() {
        return Err(Error::option(
            "model_id",
            "is a discrete-time model: aeroelastic analysis reads continuous-time models",
        ));
    }
    model.instance(mach, None)
}

pub fn aeroelastic(
    model: &Model,
    job: &AeroelasticJob,
    monitor: &dyn Monitor,
) -> Result<Model, Error> {
    crate::numerics::threads::sequential_kernels();
    crate::numerics::monitor::begin_stage(monitor, "aeroelastic assembly", 0.0)?;
    let aero = aerodynamic_instance(model, job.mach)?;
    let ss = &aero.state_space;
    let structure = Structure::new(job.structure.clone(), ss.n_outputs(), ss.n_inputs())?;
    let system = aeroelastic_state_space(&structure, ss, job.flight)?;
    let poles = descriptor_poles(&system)?;
    let form = if system.e.is_some() {
        Form::Descriptor
    } else {
        Form::Ode
    };
    let quality = Quality {
        states: system.order(),
        stable: is_stable(&poles),
        ..Quality::default()
    };
    let (ode, descriptor) = match form {
        Form::Ode => (Some(system), None),
        Form::Descriptor => (None, Some(system)),
    };
    Ok(Model::Linear(LinearModel {
        time: TimeDomain::Continuous,
        unit: FrequencyUnit::RadPerS,
        form,
        ode,
        descriptor,
        quality: Some(quality),
    }))
}
