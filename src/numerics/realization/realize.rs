//! The `realize` job for one sample set: Loewner pencil → SVD projection → descriptor model
//! (paper 000 eq. 7) → stable ODE form (paper 000 §4.1), with the quality block of API.md.

use faer::{c64, Mat};

use crate::numerics::linalg::svd::RankRule;
use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::{max_abs_error, normalized_error};
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::poles::{descriptor_poles, finite_poles};
use crate::numerics::models::quality::Quality;
use crate::numerics::models::response::{descriptor_response, fit_grid, frequency_scale};
use crate::numerics::models::stability::{is_stable, Stabilize};
use crate::numerics::models::state_space::{Descriptor, Form, StateSpace};
use crate::numerics::monitor::checkpoint;
use crate::numerics::realization::loewner::{build_pencil, projection_bases, Side};
use crate::numerics::realization::ode_form::{ode_form, FitSet, OdeSettings};
use crate::numerics::realization::tangential::{directions, resolve, split, Partition, Tangential};
use crate::numerics::{Error, FrequencyData, Monitor};

/// The default pole cut-off is this multiple of the largest sampled |s|: about ten keeps the
/// accuracy on the reference data, while paper 000's ρ∞ = 2 belongs to its own scaling.
pub const DEFAULT_CUTOFF_FACTOR: f64 = 10.0;
/// Directions and sketches are pseudo-random but fixed: the same request gives the same model.
const SEED: u64 = 0x0AE9_0F0A_11CE_5EED;

/// The `realize` options of API.md, defaults resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct RealizeOptions {
    pub order: Option<usize>,
    pub tolerance: f64,
    pub tangential: Tangential,
    pub partition: Partition,
    pub form: Form,
    pub polynomial_degree: usize,
    /// in the model's variable (rad/s for physical units); None: DEFAULT_CUTOFF_FACTOR·max|s|
    pub pole_cutoff: Option<f64>,
    pub stabilize: Stabilize,
}

impl Default for RealizeOptions {
    fn default() -> Self {
        RealizeOptions {
            order: None,
            tolerance: 1e-8,
            tangential: Tangential::Auto,
            partition: Partition::Alternate,
            form: Form::Ode,
            polynomial_degree: 2,
            pole_cutoff: None,
            stabilize: Stabilize::Mirror,
        }
    }
}

impl RealizeOptions {
    pub fn check(&self) -> Result<(), Error> {
        if self.order == Some(0) {
            return Err(Error::option("order", "must be at least 1"));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::option("tolerance", "must lie in (0, 1)"));
        }
        if self.polynomial_degree > 2 {
            return Err(Error::option("polynomial_degree", "must be 0, 1 or 2"));
        }
        if self
            .pole_cutoff
            .is_some_and(|c| !(c > 0.0 && c.is_finite()))
        {
            return Err(Error::option("pole_cutoff", "must be a positive number"));
        }
        if self.stabilize == Stabilize::Hinf {
            return Err(Error::option(
                "stabilize",
                "\"hinf\" (optimal RH∞ projection) needs the Lyapunov solvers, which this \
                 version does not have yet; use \"mirror\", \"drop\" or \"none\"",
            ));
        }
        Ok(())
    }
}

/// A model realized from one sample set: both forms are kept, `form` says which was asked for.
#[derive(Debug, Clone)]
pub struct RealizedModel {
    pub form: Form,
    /// (E, A, B, C) with D = 0, in the model's variable
    pub descriptor: StateSpace,
    pub ode: PoleResidue,
    pub quality: Quality,
    /// the directions actually used (`auto` resolved)
    pub tangential: Tangential,
}

impl RealizedModel {
    /// The realization in the asked-for form.
    pub fn state_space(&self, form: Form) -> StateSpace {
        match form {
            Form::Descriptor => self.descriptor.clone(),
            Form::Ode => self.ode.to_state_space(),
        }
    }

    pub fn evaluator(&self, form: Form) -> Evaluator {
        match form {
            Form::Descriptor => Evaluator::from_state_space(&self.descriptor),
            Form::Ode => Evaluator::from_pole_residue(&self.ode),
        }
    }

    pub fn poles(&self, form: Form) -> Vec<c64> {
        match form {
            Form::Ode => self.ode.poles(),
            Form::Descriptor => descriptor_poles(&self.descriptor).unwrap_or_default(),
        }
    }
}

/// Realizes a non-parametric data set.
pub fn realize(
    data: &FrequencyData,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    options.check()?;
    if data.is_parametric() {
        return Err(Error::option(
            "parametric",
            "a parametric data set needs the `parametric` option",
        ));
    }
    realize_response(&Response::from_data(data, 0), options, monitor)
}

/// Everything of `realize` after the data checks; the parametric methods reuse it.
pub fn realize_response(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    checkpoint(monitor, 0.0)?;
    let scale = frequency_scale(&response.omegas);
    let scaled: Vec<f64> = response.omegas.iter().map(|w| w / scale).collect();
    let (left, right) = split(scaled.len(), options.partition);
    let tangential = resolve(
        options.tangential,
        &scaled,
        &left,
        &right,
        response.n_outputs(),
        response.n_inputs(),
    );
    let (descriptor, singular_values) = descriptor_realization(
        response, &scaled, &left, &right, tangential, options, monitor,
    )?;
    checkpoint(monitor, 0.7)?;

    let settings = ode_settings(options, scale);
    let (fit_omegas, fit_values) = fit_points(&descriptor, &scaled, &response.values, &settings)?;
    let fit = FitSet {
        omegas: &fit_omegas,
        values: &fit_values,
    };
    let ode = ode_form(&descriptor, &fit, &settings)?.rescaled(scale);
    checkpoint(monitor, 0.9)?;

    let descriptor = descriptor.into_physical(scale);
    let mut model = RealizedModel {
        form: options.form,
        descriptor,
        ode,
        quality: Quality {
            normalized_error: f64::NAN,
            max_abs_error: f64::NAN,
            singular_values,
            ..Quality::default()
        },
        tangential,
    };
    model.quality = quality(&model, response, model.quality.singular_values.clone())?;
    checkpoint(monitor, 1.0)?;
    Ok(model)
}

/// The least-squares step of the ODE form needs several times more equations than unknowns,
/// or it oscillates between the samples: with fewer, the descriptor model's own response (which
/// interpolates the data) is added between consecutive samples.
const EQUATIONS_PER_UNKNOWN: usize = 4;

fn fit_points(
    descriptor: &Descriptor,
    scaled: &[f64],
    values: &[Mat<c64>],
    settings: &OdeSettings,
) -> Result<(Vec<f64>, Vec<Mat<c64>>), Error> {
    let poles = finite_poles(descriptor, settings.cutoff)?;
    let unknowns: usize = poles
        .iter()
        .map(|p| if p.im == 0.0 { 1 } else { 2 })
        .sum::<usize>()
        + settings.polynomial_degree
        + 1;
    if 2 * scaled.len() >= EQUATIONS_PER_UNKNOWN * unknowns {
        return Ok((scaled.to_vec(), values.to_vec()));
    }
    let between: Vec<f64> = fit_grid(scaled, 1.0)
        .into_iter()
        .filter(|w| scaled.binary_search_by(|x| x.total_cmp(w)).is_err())
        .collect();
    let mut omegas = scaled.to_vec();
    let mut fit_values = values.to_vec();
    omegas.extend_from_slice(&between);
    fit_values.extend(descriptor_response(descriptor, &between)?);
    Ok((omegas, fit_values))
}

pub fn ode_settings(options: &RealizeOptions, scale: f64) -> OdeSettings {
    OdeSettings {
        cutoff: options
            .pole_cutoff
            .map_or(DEFAULT_CUTOFF_FACTOR, |c| c / scale),
        stabilize: options.stabilize,
        polynomial_degree: options.polynomial_degree,
        pole_count: None,
        truncate_residues: true,
    }
}

fn descriptor_realization(
    response: &Response,
    scaled: &[f64],
    left: &[usize],
    right: &[usize],
    tangential: Tangential,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<(Descriptor, Vec<f64>), Error> {
    let dirs = directions(tangential, &response.values, scaled, left, right, SEED);
    let side = |nodes: &[usize], directions| Side {
        omegas: nodes.iter().map(|&k| scaled[k]).collect(),
        values: nodes.iter().map(|&k| &response.values[k]).collect(),
        directions,
    };
    let pencil = build_pencil(&side(left, &dirs.left), &side(right, &dirs.right));
    checkpoint(monitor, 0.15)?;
    let rule = RankRule {
        order: options.order,
        tolerance: options.tolerance,
    };
    let bases = projection_bases(
        pencil.horizontal().as_ref(),
        pencil.vertical_transposed().as_ref(),
        rule,
        SEED,
        monitor,
    )?;
    checkpoint(monitor, 0.6)?;
    Ok((
        pencil.project(bases.y.as_ref(), bases.x.as_ref()),
        bases.singular_values,
    ))
}

fn quality(
    model: &RealizedModel,
    response: &Response,
    singular_values: Vec<f64>,
) -> Result<Quality, Error> {
    let values = model
        .evaluator(model.form)
        .eval_imaginary_axis(&response.omegas)?;
    Ok(Quality {
        normalized_error: normalized_error(&response.values, &values),
        max_abs_error: max_abs_error(&response.values, &values),
        singular_values,
        stable: is_stable(&model.poles(model.form)),
        ..Quality::default()
    })
}
