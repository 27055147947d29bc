//! Parametric models over Mach (paper 000 §3.3, eqs. 9–10): the model object built once from
//! the training data, barycentric Lagrange interpolation on the training nodes, and instances —
//! a realization at one Mach — that reuse everything that does not depend on Mach.

use faer::{c64, Mat};

use crate::numerics::models::data::Response;
use crate::numerics::models::metrics::{max_abs_error, normalized_error, relative_errors};
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::quality::HeldOut;
use crate::numerics::models::response::{descriptor_response, fit_grid, frequency_scale};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::{Descriptor, StateSpace};
use crate::numerics::monitor::{checkpoint, CancelOnly};
use crate::numerics::parametric::lagrange::{barycentric_weights, lagrange_coefficients};
use crate::numerics::parametric::lpv::Lpv;
use crate::numerics::parametric::{common_poles, global_basis, lpv, tm_interpolation};
use crate::numerics::realization::Selection;
use crate::numerics::realization::{choose_count, fit_pole_residue};
use crate::numerics::realization::{ode_form, FitSet};
use crate::numerics::realization::{ode_settings, realize_response, Form};
use crate::numerics::{Error, FrequencyData, Monitor, NoMonitor, RealizeOptions};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    GlobalBasis,
    TmInterpolation,
    /// one set of minimum-state lags for every Mach (`common_poles`)
    CommonPoles,
    /// consistent modal bases and matrices polynomial in Mach of this degree (`lpv`)
    Lpv {
        degree: usize,
    },
}

#[derive(Debug, Clone)]
pub struct ParametricModel {
    pub method: Method,
    pub options: RealizeOptions,
    /// training Mach values, increasing, and their barycentric weights
    pub mach: Vec<f64>,
    pub weights: Vec<f64>,
    /// training frequencies as ω (model variable) and the s-scale of the pencils
    pub omegas: Vec<f64>,
    pub scale: f64,
    /// training data, one response per Mach (TM interpolation realizes from it; both methods
    /// measure their quality on it)
    pub samples: Vec<Vec<Mat<c64>>>,
    /// global basis: the projected local realizations (in s/scale), one per Mach
    pub local: Vec<Descriptor>,
    /// σᵢ/σ₁ of the global horizontal pencil (global basis) or of the pencil at the middle Mach
    pub singular_values: Vec<f64>,
    pub per_mach: Vec<TrainingFit>,
    /// global basis: poles kept at every Mach (the most any training Mach has below the
    /// cut-off), so that the order is the same at every Mach
    pub pole_count: Option<usize>,
    /// global basis: the common scaling the local realizations are built in (None: the data's
    /// own units), undone in every instance
    pub units: Option<Scaling>,
    /// common poles: every training Mach's minimum-state model (in the data's variable), with
    /// the same poles and input factors
    pub local_ode: Vec<PoleResidue>,
    /// common poles: the leave-one-Mach-out error (None: not asked for, or too few Mach values)
    pub validation: Option<HeldOut>,
    /// LPV: the coefficient matrices
    pub lpv: Option<Lpv>,
}

/// How an instance at a training Mach reproduces that Mach's data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingFit {
    pub mach: f64,
    pub normalized_error: f64,
    pub max_abs_error: f64,
    /// maxₖ ‖Ĥ − H‖_F/‖H‖_F at this Mach
    pub worst_relative_error: f64,
    pub stable: bool,
}

/// One realization of a parametric model at one Mach.
#[derive(Debug, Clone)]
pub struct MachInstance {
    pub mach: f64,
    pub descriptor: StateSpace,
    pub ode: PoleResidue,
}

impl MachInstance {
    pub fn state_space(&self, form: Form) -> StateSpace {
        match form {
            Form::Descriptor => self.descriptor.clone(),
            Form::Ode => self.ode.to_state_space(),
        }
    }
}

/// Builds a parametric model from two or more samples sharing one frequency grid.
pub fn build(
    data: &FrequencyData,
    method: Method,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<ParametricModel, Error> {
    options.check()?;
    let mut order: Vec<usize> = (0..data.samples.len()).collect();
    let mach_of = |k: usize| data.samples[k].mach.unwrap_or(f64::NAN);
    order.sort_by(|&a, &b| mach_of(a).total_cmp(&mach_of(b)));
    let mach: Vec<f64> = order.iter().map(|&k| mach_of(k)).collect();
    if mach.len() < 2 || mach.iter().any(|m| !m.is_finite()) {
        return Err(Error::InvalidData(
            "a parametric model needs two or more samples, each with a Mach value".into(),
        ));
    }
    let omegas = data.angular_frequencies();
    let mut model = ParametricModel {
        method,
        options: options.clone(),
        weights: barycentric_weights(&mach),
        mach,
        scale: frequency_scale(&omegas),
        omegas,
        samples: order
            .iter()
            .map(|&k| data.samples[k].values.clone())
            .collect(),
        local: Vec::new(),
        singular_values: Vec::new(),
        per_mach: Vec::new(),
        pole_count: None,
        units: None,
        local_ode: Vec::new(),
        validation: None,
        lpv: None,
    };
    match method {
        Method::GlobalBasis => global_basis::build(&mut model, monitor)?,
        Method::TmInterpolation => tm_interpolation::build(&mut model, monitor)?,
        Method::CommonPoles => common_poles::build(&mut model, monitor)?,
        Method::Lpv { degree } => lpv::build(&mut model, degree, monitor)?,
    }
    checkpoint(monitor, 0.6)?;
    choose_states(&mut model, monitor)?;
    checkpoint(monitor, 0.8)?;
    model.per_mach = training_errors(&model)?;
    checkpoint(monitor, 1.0)?;
    Ok(model)
}

impl ParametricModel {
    pub fn mach_range(&self) -> (f64, f64) {
        (self.mach[0], self.mach[self.mach.len() - 1])
    }

    pub fn n_outputs(&self) -> usize {
        self.samples[0][0].nrows()
    }

    pub fn n_inputs(&self) -> usize {
        self.samples[0][0].ncols()
    }

    /// The realization at `mach`, which must lie in the training range.
    pub fn instantiate(&self, mach: f64) -> Result<MachInstance, Error> {
        let (lo, hi) = self.mach_range();
        if !(mach >= lo && mach <= hi) {
            return Err(Error::option(
                "mach",
                format!("{mach} is outside the training range [{lo}, {hi}]"),
            ));
        }
        let phi = lagrange_coefficients(&self.mach, &self.weights, mach);
        let mut instance = match self.method {
            Method::GlobalBasis => self.instantiate_global_basis(mach, &phi)?,
            Method::TmInterpolation => tm_interpolation::instantiate(self, mach, &phi)?,
            Method::CommonPoles => {
                let ode = common_poles::interpolate(&self.local_ode, &phi);
                return Ok(MachInstance {
                    mach,
                    descriptor: ode.to_state_space(),
                    ode,
                });
            }
            Method::Lpv { .. } => {
                return match &self.lpv {
                    Some(lpv) => Ok(lpv.instance(mach)),
                    None => Err(Error::InvalidData(
                        "an LPV model without its coefficient matrices".into(),
                    )),
                }
            }
        };
        if let Selection::States(states) = self.options.selection {
            instance.ode = self.states_at(&instance, states)?;
        }
        Ok(instance)
    }

    /// The ODE form with exactly `states` states at one Mach, so that every instance has the
    /// same order: fitted to the instance's descriptor realization (interpolated local
    /// realizations for the global basis, the realization of the interpolated data for
    /// transfer-matrix interpolation) on the fit grid, the training frequencies with points
    /// between them, where the descriptor interpolates the data smoothly.
    fn states_at(&self, instance: &MachInstance, states: usize) -> Result<PoleResidue, Error> {
        let grid = fit_grid(&self.omegas, 1.0);
        let response = Response {
            values: crate::numerics::models::evaluate::Evaluator::from_state_space(
                &instance.descriptor,
            )
            .eval_imaginary_axis(&grid)?,
            omegas: grid,
        };
        fit_pole_residue(&response, &self.options, states, &NoMonitor)
    }

    fn instantiate_global_basis(&self, mach: f64, phi: &[f64]) -> Result<MachInstance, Error> {
        let descriptor = global_basis::interpolate(&self.local, phi);
        let grid = fit_grid(&self.omegas, self.scale);
        let values = descriptor_response(&descriptor, &grid)?;
        let fit = FitSet {
            omegas: &grid,
            values: &values,
        };
        let mut settings = ode_settings(&self.options, self.scale);
        settings.pole_count = self.pole_count;
        settings.truncate_residues = false;
        let ode = ode_form(&descriptor, &fit, &settings)?.rescaled(self.scale);
        let descriptor = descriptor.into_physical(self.scale);
        Ok(match &self.units {
            Some(units) => MachInstance {
                mach,
                descriptor: units.restore_state_space(descriptor),
                ode: units.restore_pole_residue(ode),
            },
            None => MachInstance {
                mach,
                descriptor,
                ode,
            },
        })
    }

    /// Interpolated training data at `mach` (transfer-matrix interpolation).
    pub fn interpolated_response(&self, phi: &[f64]) -> Response {
        let values = (0..self.omegas.len())
            .map(|k| {
                let (n_y, n_u) = (self.n_outputs(), self.n_inputs());
                Mat::from_fn(n_y, n_u, |i, j| {
                    self.samples
                        .iter()
                        .zip(phi)
                        .map(|(s, &w)| s[k][(i, j)] * w)
                        .sum::<c64>()
                })
            })
            .collect();
        Response {
            omegas: self.omegas.clone(),
            values,
        }
    }
}

/// `max_states` is decided once, at the middle training Mach (by held-out error on its data),
/// and then holds at every Mach; `"auto"` keeps the tolerance rule for parametric models.
fn choose_states(model: &mut ParametricModel, monitor: &dyn Monitor) -> Result<(), Error> {
    if matches!(model.method, Method::CommonPoles | Method::Lpv { .. }) {
        // one state per lag, fixed by `states` or `lags`; the LPV form's by `states`
        return Ok(());
    }
    match model.options.selection {
        Selection::MaxStates { .. } => {
            let middle = model.mach.len() / 2;
            let response = Response {
                omegas: model.omegas.clone(),
                values: model.samples[middle].clone(),
            };
            let states = choose_count(&response, &model.options, monitor)?;
            model.options.selection = Selection::States(states);
        }
        Selection::Auto => model.options.selection = Selection::Loewner,
        _ => {}
    }
    Ok(())
}

/// Errors and stability of the instance at each training Mach against that Mach's data.
fn training_errors(model: &ParametricModel) -> Result<Vec<TrainingFit>, Error> {
    let form = model.options.form;
    let training: Vec<(f64, &Vec<Mat<c64>>)> =
        model.mach.iter().copied().zip(&model.samples).collect();
    // each instance of a `states` model is a fit of its own: the Mach numbers share the cores
    crate::numerics::threads::map_parallel(
        &training,
        |&(mach, data)| {
            let instance = model.instantiate(mach)?;
            let values = instance_response(&instance, form, &model.omegas)?;
            let poles = match form {
                Form::Ode => instance.ode.poles(),
                Form::Descriptor => descriptor_poles(&instance.descriptor)?,
            };
            Ok(TrainingFit {
                mach,
                normalized_error: normalized_error(data, &values)?,
                max_abs_error: max_abs_error(data, &values)?,
                worst_relative_error: relative_errors(data, &values)?
                    .into_iter()
                    .fold(0.0, f64::max),
                stable: is_stable(&poles),
            })
        },
        || {
            Err(Error::NoConvergence(
                "an instance at a training Mach (it panicked)",
            ))
        },
    )
    .into_iter()
    .collect()
}

pub fn instance_response(
    instance: &MachInstance,
    form: Form,
    omegas: &[f64],
) -> Result<Vec<Mat<c64>>, Error> {
    use crate::numerics::models::evaluate::Evaluator;
    let evaluator = match form {
        Form::Ode => Evaluator::from_pole_residue(&instance.ode),
        Form::Descriptor => Evaluator::from_state_space(&instance.descriptor),
    };
    evaluator.eval_imaginary_axis(omegas)
}

/// Non-parametric realization of one response with the model's options (used by TM).
pub fn realize_at(
    model: &ParametricModel,
    response: &Response,
) -> Result<crate::numerics::RealizedModel, Error> {
    realize_response(response, &model.options, &crate::numerics::NoMonitor)
}

/// Each interior training Mach left out in turn, `held_out_at(m, monitor)` the normalized error
/// (paper 001 eq. 53) at training Mach m of the model built without it, in parallel. The end
/// Mach numbers are not left out: their instance would be extrapolated, which a model over
/// [M_min, M_max] never is. None with fewer than three training Mach numbers.
pub(crate) fn leave_one_mach_out(
    model: &ParametricModel,
    monitor: &dyn Monitor,
    held_out_at: impl Fn(usize, &dyn Monitor) -> Result<f64, Error> + Sync,
) -> Result<Option<HeldOut>, Error> {
    let count = model.mach.len();
    if count < 3 {
        return Ok(None);
    }
    let interior: Vec<usize> = (1..count - 1).collect();
    let cancel = CancelOnly(monitor);
    let errors: Vec<Result<f64, Error>> = crate::numerics::threads::map_parallel(
        &interior,
        |&m| held_out_at(m, &cancel),
        || {
            Err(Error::NoConvergence(
                "a leave-one-Mach-out fit (it panicked)",
            ))
        },
    );
    let errors: Vec<f64> = errors.into_iter().collect::<Result<_, _>>()?;
    Ok(Some(HeldOut::over_mach(&errors, model.omegas.len())))
}
