//! Loewner-driven discretization (paper 004 §5.4, Algorithm 1, eqs. 37–40): fit a stable
//! discrete model K_d to the data R(iω_k)⁻¹K(iω_k) on (0, ω_N) at z_k = e^{iω_k h}.
//!
//! The fit is done through the bilinear map w = (2/h)(z − 1)/(z + 1), which sends the unit
//! circle onto the imaginary axis (z = e^{iωh} ↦ w = iν, ν = (2/h)tan(ωh/2)) and the open unit
//! disc onto the open left half plane. Rational interpolation commutes with this Möbius map
//! (a degree-n rational function of z is a degree-n rational function of w and back), so the
//! continuous realization engine — Loewner pencil, ODE form, `states` fit with stable pole
//! refinement and minimax (Lawson) weights, stabilization — builds G(w) from the data at iν_k,
//! and K_d(z) = G((2/h)(z − 1)/(z + 1)) exactly (`tustin::bilinear`). A G with poles in the
//! open left half plane gives a K_d with poles strictly inside the unit circle, and the
//! stabilization rules carry over: mirroring w ↦ −w̄ is z ↦ 1/z̄, and the L∞ norm on the axis
//! is the L∞ norm on the circle, so the optimal RH∞ projection of G (paper 002 eq. 8) is the
//! discrete Nehari projection P_∞ of eq. (40).

use faer::{c64, Mat};

use crate::numerics::discretization::sampled_error::hold_response;
use crate::numerics::discretization::tustin::bilinear;
use crate::numerics::discretization::ProperModel;
use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::stability::Stabilize;
use crate::numerics::monitor::begin_stage;
use crate::numerics::realization::minimal_state::{fit_states_weighted, unknowns, Search};
use crate::numerics::realization::model_selection::realize_selected;
use crate::numerics::realization::realize::{Plan, Selection, Weighting};
use crate::numerics::{Error, Form, Monitor, RealizeOptions};

/// How large the discrete model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoewnerSize {
    /// exactly this many states: the minimal-state fit (stable by construction)
    States(usize),
    /// the Loewner step's order, then the ODE form with the stabilization rule (Algorithm 1
    /// steps 3–6 as written)
    Order(usize),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoewnerDriven {
    /// frequencies sampled on (0, ω_N)
    pub points: usize,
    /// None: as many states as the continuous model has finite poles
    pub size: Option<LoewnerSize>,
    pub stabilize: Stabilize,
}

/// The sample frequencies: midpoints ω_k = (k − ½)ω_N/points of (0, ω_N), so that every part
/// of the band eq. (36) is taken over counts alike.
pub fn sample_frequencies(h: f64, points: usize) -> Vec<f64> {
    let nyquist = std::f64::consts::PI / h;
    (0..points)
        .map(|k| (k as f64 + 0.5) * nyquist / points as f64)
        .collect()
}

/// The data of eq. (39), R(iω_k)⁻¹K(iω_k), at ν_k = (2/h)tan(ω_k h/2) on the w axis.
pub fn bilinear_data(continuous: &Evaluator, h: f64, omegas: &[f64]) -> Result<Response, Error> {
    let mut nus = Vec::with_capacity(omegas.len());
    let mut values = Vec::with_capacity(omegas.len());
    for &w in omegas {
        let k = continuous.eval(c64::new(0.0, w))?;
        let r = hold_response(w, h);
        values.push(Mat::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] / r));
        nus.push(2.0 / h * (w * h / 2.0).tan());
    }
    Ok(Response {
        omegas: nus,
        values,
    })
}

/// The realize options the fit of G uses: a proper model (no D1, D2: they would put poles at
/// z = −1), absolute weights (eq. 36 is an absolute error relative to one peak; the `states`
/// fit weighs each sample by |R(iω_k)| besides), no held-out refits.
fn realize_options(method: &LoewnerDriven, size: LoewnerSize) -> RealizeOptions {
    let (order, selection) = match size {
        LoewnerSize::States(n) => (None, Selection::States(n)),
        LoewnerSize::Order(r) => (Some(r), Selection::Loewner),
    };
    RealizeOptions {
        order,
        selection,
        polynomial_degree: 0,
        stabilize: method.stabilize,
        weighting: Weighting::Absolute,
        validate: false,
        form: Form::Ode,
        ..RealizeOptions::default()
    }
}

/// Refuses a size the samples cannot determine, naming `points`: a `states` model needs two
/// real equations per unknown, an `order` at most the smaller side of the Loewner pencil.
pub fn check_points(
    method: &LoewnerDriven,
    size: LoewnerSize,
    n_outputs: usize,
    n_inputs: usize,
) -> Result<(), Error> {
    let p = method.points;
    if p < 2 {
        return Err(Error::option("points", "must be at least 2"));
    }
    match size {
        LoewnerSize::States(n) => {
            let needed = unknowns(n, n_outputs, n_inputs, 0);
            let equations = 2 * p * n_outputs * n_inputs;
            if 2 * needed > equations {
                let least = needed.div_ceil(n_outputs * n_inputs);
                return Err(Error::option(
                    "points",
                    format!(
                        "{p} points give {equations} real equations, fewer than two for each of \
                         the {needed} real unknowns of {n} states of a {n_outputs} × {n_inputs} \
                         model: use at least {least} points or fewer states"
                    ),
                ));
            }
        }
        LoewnerSize::Order(r) => {
            let omegas: Vec<f64> = (1..=p).map(|k| k as f64).collect();
            let plan = Plan::new(&omegas, n_outputs, n_inputs, &realize_options(method, size));
            if r > plan.largest_order() {
                return Err(Error::option(
                    "points",
                    format!(
                        "{p} points give a Loewner pencil of {} × {}, which supports an order of \
                         at most {}: use more points or a lower order",
                        plan.rows,
                        plan.cols,
                        plan.largest_order()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A pole p of G beyond (2/h)/√ε maps to within about √ε of z = −1 (rounding puts it on the
/// circle): its term c·b/(w − p) is the constant −c·b/p but in a √ε-wide neighbourhood of
/// ω_N, and is replaced by that constant in D, so that every pole of K_d stays strictly
/// inside the unit circle.
fn without_infinite_poles(mut g: PoleResidue, h: f64) -> PoleResidue {
    let limit = 2.0 / h / f64::EPSILON.sqrt();
    let mut d = g.d0.clone();
    g.real_terms.retain(|t| {
        if t.pole.abs() <= limit {
            return true;
        }
        d -= &t.c * &t.b * (1.0 / t.pole);
        false
    });
    g.pair_terms.retain(|t| {
        if t.pole.norm() <= limit {
            return true;
        }
        let cb = &t.c * &t.b;
        let inv = c64::new(1.0, 0.0) / t.pole;
        for i in 0..d.nrows() {
            for j in 0..d.ncols() {
                d[(i, j)] -= 2.0 * (cb[(i, j)] * inv).re;
            }
        }
        false
    });
    g.d0 = d;
    g
}

/// Algorithm 1 through the bilinear map: the discrete model and the continuous G it maps.
pub fn loewner_driven(
    continuous: &Evaluator,
    n_outputs: usize,
    n_inputs: usize,
    h: f64,
    method: &LoewnerDriven,
    size: LoewnerSize,
    monitor: &dyn Monitor,
) -> Result<ProperModel, Error> {
    check_points(method, size, n_outputs, n_inputs)?;
    begin_stage(monitor, "samples", 0.0)?;
    let omegas = sample_frequencies(h, method.points);
    let data = bilinear_data(continuous, h, &omegas)?;
    let options = realize_options(method, size);
    let g = match size {
        LoewnerSize::States(n) => {
            // |R(iω_k)|·‖K_d − R⁻¹K‖ = ‖R·K_d − K‖: the minimax fit of these weighted
            // residuals is the minimum of eq. (36) over the samples
            let weights: Vec<f64> = omegas.iter().map(|&w| hold_response(w, h).norm()).collect();
            let fit = fit_states_weighted(
                &data,
                Some(&weights),
                n,
                &options,
                Search::Thorough,
                monitor,
            )?;
            without_infinite_poles(fit.model, h).to_state_space()
        }
        LoewnerSize::Order(_) => {
            without_infinite_poles(realize_selected(&data, &options, monitor)?.ode, h)
                .to_state_space()
        }
    };
    let polynomial = [&g.d1, &g.d2]
        .iter()
        .any(|m| m.as_ref().is_some_and(|m| m.norm_max() != 0.0));
    if polynomial {
        return Err(Error::InvalidData(
            "the fit in the bilinear variable kept a polynomial part".into(),
        ));
    }
    bilinear(
        &ProperModel {
            a: g.a,
            b: g.b,
            c: g.c,
            d: g.d,
        },
        2.0 / h,
    )
}
