//! From continuous to discrete time (paper 004 §5): the exact zero- and first-order holds
//! from the matrix exponential of an augmented matrix, the bilinear (Tustin) map with optional
//! prewarping, and Loewner-driven discretization (Algorithm 1); the discretization error of
//! eq. (36) measured on every result.

pub mod holds;
pub mod loewner_driven;
pub mod sampled_error;
pub mod tustin;

use std::time::Instant;

use faer::{c64, Mat};

use crate::numerics::linalg::eigen::eigenvalues;
use crate::numerics::linalg::solve::well_conditioned_inverse;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::quality::DiscretizationQuality;
use crate::numerics::monitor::{begin_stage, checkpoint};
use crate::numerics::{Error, Monitor, StateSpace};

pub use loewner_driven::{LoewnerDriven, LoewnerSize};
use sampled_error::{grid_points, sampled_error};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DiscretizeMethod {
    Zoh,
    Foh,
    /// optional prewarp frequency in rad/s, 0 < ω_p < π/h
    Tustin {
        prewarp: Option<f64>,
    },
    Loewner(LoewnerDriven),
}

impl DiscretizeMethod {
    pub fn as_str(&self) -> &'static str {
        match self {
            DiscretizeMethod::Zoh => "zoh",
            DiscretizeMethod::Foh => "foh",
            DiscretizeMethod::Tustin { .. } => "tustin",
            DiscretizeMethod::Loewner(_) => "loewner",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscretizeOptions {
    /// h in seconds
    pub sampling_time: f64,
    pub method: DiscretizeMethod,
}

/// A proper ODE-form state space (E = I, no D1, D2): what the exact methods work on and what
/// every method returns.
#[derive(Debug, Clone)]
pub struct ProperModel {
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub c: Mat<f64>,
    pub d: Mat<f64>,
}

impl ProperModel {
    pub fn into_state_space(self) -> StateSpace {
        StateSpace {
            e: None,
            a: self.a,
            b: self.b,
            c: self.c,
            d: self.d,
            d1: None,
            d2: None,
        }
    }
}

/// The model as (E⁻¹A, E⁻¹B, C, D) for the exact methods, which need a proper state space:
/// a polynomial part D1 s + D2 s² has no sampled equivalent behind a hold, and the bilinear
/// map would send it to a pole at z = −1; a singular E means such a part, or worse.
pub fn proper_model(model: &StateSpace, method: &str) -> Result<ProperModel, Error> {
    let nonzero = |m: &Option<Mat<f64>>| m.as_ref().is_some_and(|m| m.norm_max() != 0.0);
    if nonzero(&model.d1) || nonzero(&model.d2) {
        return Err(Error::InvalidModel(format!(
            "the model has a polynomial part D1·s + D2·s²: `{method}` needs a proper state \
             space (an improper K has no exact sampled equivalent behind a hold, and the \
             bilinear map would put a pole at z = −1); use \"method\": \"loewner\", which only \
             needs the response on (0, ω_N)"
        )));
    }
    let Some(e) = &model.e else {
        return Ok(ProperModel {
            a: model.a.clone(),
            b: model.b.clone(),
            c: model.c.clone(),
            d: model.d.clone(),
        });
    };
    let inverse = well_conditioned_inverse(e).map_err(|condition| {
        Error::InvalidModel(format!(
            "E is singular (condition number {condition:.3e} above 1/√ε): the descriptor model \
             has infinite poles (a polynomial part) and no proper state space for `{method}`; \
             use its ODE form or \"method\": \"loewner\""
        ))
    })?;
    Ok(ProperModel {
        a: &inverse * &model.a,
        b: &inverse * &model.b,
        c: model.c.clone(),
        d: model.d.clone(),
    })
}

/// The Loewner-driven size: as asked, or as many states as the continuous model has finite
/// poles (at least one): the accuracy of the exact fit with as few states as the model.
pub fn resolved_size(method: &LoewnerDriven, continuous_poles: &[c64]) -> LoewnerSize {
    method
        .size
        .unwrap_or(LoewnerSize::States(continuous_poles.len().max(1)))
}

/// The discrete model and its quality.
#[derive(Debug, Clone)]
pub struct Discretization {
    pub model: StateSpace,
    pub quality: DiscretizationQuality,
    pub warnings: Vec<String>,
}

/// The half-width of the narrowest resonance below ω_N (rad/s) among continuous poles p
/// (|Re p|) and discrete poles z (|ln|z||/h): what the error grid must resolve.
fn narrowest(continuous: &[c64], discrete: &[c64], h: f64, nyquist: f64) -> f64 {
    let c = continuous
        .iter()
        .filter(|p| p.im.abs() <= nyquist)
        .map(|p| p.re.abs());
    let d = discrete
        .iter()
        .filter(|z| z.norm() > 0.0)
        .map(|z| (z.norm().ln() / h).abs());
    c.chain(d).fold(f64::INFINITY, f64::min)
}

/// Discretizes a continuous model in physical time (rad/s): the method, then eq. (36) and the
/// warnings the issue asks for (a pole beyond Nyquist, an unstable result).
pub fn discretize(
    model: &StateSpace,
    options: &DiscretizeOptions,
    monitor: &dyn Monitor,
) -> Result<Discretization, Error> {
    let h = options.sampling_time;
    if !(h > 0.0 && h.is_finite()) {
        return Err(Error::option(
            "sampling_time",
            format!("must be a positive number of seconds, got {h}"),
        ));
    }
    let nyquist = std::f64::consts::PI / h;
    if let DiscretizeMethod::Tustin { prewarp: Some(w) } = options.method {
        if !(w > 0.0 && w < nyquist) {
            return Err(Error::option(
                "prewarp",
                format!(
                    "must lie in (0, π/h) = (0, {nyquist}) rad/s: the frequency at which the \
                     discrete response equals the continuous one; got {w}"
                ),
            ));
        }
    }
    let clock = Instant::now();
    let input_poles = descriptor_poles(model)?;
    let continuous = Evaluator::from_state_space(model);
    begin_stage(monitor, options.method.as_str(), 0.05)?;
    let discrete = match options.method {
        DiscretizeMethod::Zoh => holds::zero_order_hold(&proper_model(model, "zoh")?, h)?,
        DiscretizeMethod::Foh => holds::first_order_hold(&proper_model(model, "foh")?, h)?,
        DiscretizeMethod::Tustin { prewarp } => tustin::bilinear(
            &proper_model(model, "tustin")?,
            tustin::bilinear_constant(h, prewarp),
        )?,
        DiscretizeMethod::Loewner(method) => loewner_driven::loewner_driven(
            &continuous,
            &input_poles,
            (model.n_outputs(), model.n_inputs()),
            h,
            &method,
            resolved_size(&method, &input_poles),
            monitor,
        )?,
    };
    let method_seconds = clock.elapsed().as_secs_f64();
    begin_stage(monitor, "discretization error", 0.9)?;
    let discrete = discrete.into_state_space();
    let poles = eigenvalues(discrete.a.as_ref())?;
    let evaluator = Evaluator::from_state_space(&discrete);
    let points = grid_points(nyquist, narrowest(&input_poles, &poles, h, nyquist));
    let error = sampled_error(&continuous, &evaluator, h, points)?;
    let largest_modulus = poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let stable = poles.iter().all(|z| z.norm() < 1.0);
    let input_stable = input_poles.iter().all(|p| p.re < 0.0);
    let fastest = input_poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let mut warnings = Vec::new();
    if fastest > nyquist {
        warnings.push(format!(
            "the model's fastest pole (|p| = {fastest:.6} rad/s) is beyond the Nyquist frequency \
             π/h = {nyquist:.6} rad/s: the sampling time is too large to represent its dynamics"
        ));
    }
    if !input_stable {
        let worst = input_poles
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max);
        warnings.push(if stable {
            format!(
                "the continuous model is unstable (largest Re p = {worst:.6}); the discrete \
                 model is stable, so it cannot reproduce the unstable dynamics"
            )
        } else {
            format!(
                "the continuous model is unstable (largest Re p = {worst:.6}): the discrete \
                 model is unstable too (largest pole modulus {largest_modulus:.6})"
            )
        });
    } else if !stable {
        warnings.push(format!(
            "the discrete model is unstable (largest pole modulus {largest_modulus:.6})"
        ));
    }
    let quality = DiscretizationQuality {
        method: options.method.as_str(),
        sampling_time: h,
        nyquist_frequency: nyquist,
        error: error.relative,
        absolute_error: error.absolute,
        error_frequency: error.at,
        peak_gain: error.peak,
        grid_points: error.grid.points,
        grid_spacing: error.grid.spacing,
        grid_first: error.grid.first,
        grid_last: error.grid.last,
        refinement_points: error.grid.refinement_points,
        states: discrete.order(),
        input_states: model.order(),
        largest_pole_modulus: largest_modulus,
        input_stable,
        input_fastest_pole: fastest,
        loewner: match options.method {
            DiscretizeMethod::Loewner(l) => Some(LoewnerDriven {
                size: Some(resolved_size(&l, &input_poles)),
                ..l
            }),
            _ => None,
        },
        prewarp: match options.method {
            DiscretizeMethod::Tustin { prewarp } => prewarp,
            _ => None,
        },
        method_seconds,
        error_seconds: clock.elapsed().as_secs_f64() - method_seconds,
    };
    checkpoint(monitor, 1.0)?;
    Ok(Discretization {
        model: discrete,
        quality,
        warnings,
    })
}
