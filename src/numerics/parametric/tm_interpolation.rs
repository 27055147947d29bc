//! Transfer-matrix interpolation (paper 000 §3.3): the samples are interpolated in Mach with
//! barycentric Lagrange weights, and the interpolated set is realized by the non-parametric
//! engine (Loewner, then the stable ODE form fitted to the interpolated data).

use crate::numerics::monitor::checkpoint;
use crate::numerics::parametric::model::{realize_at, MachInstance, ParametricModel};
use crate::numerics::{Error, Monitor};

/// Nothing to precompute but the data itself; the singular values reported are those of the
/// realization at the middle training Mach, to show the decay users choose an order from.
pub fn build(model: &mut ParametricModel, monitor: &dyn Monitor) -> Result<(), Error> {
    let middle = model.mach[model.mach.len() / 2];
    let phi: Vec<f64> = model
        .mach
        .iter()
        .map(|&m| (m == middle) as u8 as f64)
        .collect();
    let realized = realize_at(model, &model.interpolated_response(&phi))?;
    model.singular_values = realized.quality.singular_values;
    checkpoint(monitor, 0.5)
}

pub fn instantiate(model: &ParametricModel, mach: f64, phi: &[f64]) -> Result<MachInstance, Error> {
    let realized = realize_at(model, &model.interpolated_response(phi))?;
    Ok(MachInstance {
        mach,
        descriptor: realized.descriptor.ok_or(Error::Unsupported(
            "an instance without its Loewner descriptor".into(),
        ))?,
        ode: realized.ode,
    })
}
