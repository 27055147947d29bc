//! Loewner-driven discretization (paper 004 §5.4, Algorithm 1, eqs. 37–40): fit a stable
//! discrete model K_d to the data R(iω_k)⁻¹K(iω_k) on (0, ω_N) at z_k = e^{iω_k h}.
//!
//! The fit is done through the bilinear map w = (2/h)(z + 1)/(z − 1), which sends the unit
//! circle onto the imaginary axis (z = e^{iωh} ↦ w = −iν, ν = (2/h)cot(ωh/2)), the open unit
//! disc onto the open left half plane, DC to w = ∞ and the Nyquist point to w = 0 (see
//! `bilinear_data` for why this way round). Rational interpolation commutes with this Möbius
//! map (a degree-n rational function of z is a degree-n rational function of w and back), so
//! the continuous realization engine — Loewner pencil, ODE form, `states` fit with stable pole
//! refinement and minimax (Lawson) weights, stabilization — builds G(w) from the samples, and
//! K_d(z) = G((2/h)(z + 1)/(z − 1)) exactly (`tustin::bilinear` of G at −z). A G with poles
//! in the open left half plane gives a K_d with poles strictly inside the unit circle, and the
//! stabilization rules carry over: mirroring w ↦ −w̄ is z ↦ 1/z̄, and the L∞ norm on the axis
//! is the L∞ norm on the circle, so the optimal RH∞ projection of G (paper 002 eq. 8) is the
//! discrete Nehari projection P_∞ of eq. (40). The fit is checked on a dense grid and refitted
//! with the worst frequencies between its samples added (`loewner_driven`).

use faer::{c64, Mat};

use crate::numerics::discretization::sampled_error::{hold_response, MIN_GRID_POINTS};
use crate::numerics::discretization::tustin::bilinear;
use crate::numerics::discretization::ProperModel;
use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::pole_residue::PoleResidue;
pub use crate::numerics::models::quality::{LoewnerDriven, LoewnerSize};
use crate::numerics::monitor::begin_stage;
use crate::numerics::realization::realize_selected;
use crate::numerics::realization::{fit_states_seeded, unknowns, Search};
use crate::numerics::realization::{Plan, Selection, Weighting};
use crate::numerics::{Error, Form, Monitor, RealizeOptions};

/// The sample frequencies: midpoints ω_k = (k − ½)ω_N/points of (0, ω_N), so that every part
/// of the band eq. (36) is taken over counts alike.
pub fn sample_frequencies(h: f64, points: usize) -> Vec<f64> {
    let nyquist = std::f64::consts::PI / h;
    (0..points)
        .map(|k| (k as f64 + 0.5) * nyquist / points as f64)
        .collect()
}

/// Which point of the circle the bilinear variable sends to w = ∞ (see `bilinear_data`): the
/// `states` fit puts ω_N at w = 0; the Loewner `order` route keeps the plain Tustin variable
/// (ω_N at w = ∞), on which its pencil and ODE form measured better (controller8, order 8:
/// eq. 36 of 0.013 against 0.57–0.88).
pub fn nyquist_at_zero(size: LoewnerSize) -> bool {
    matches!(size, LoewnerSize::States(_))
}

/// The data of eq. (39), R(iω_k)⁻¹K(iω_k), on the w axis, with the weights |R(iω_k)|, in
/// increasing order of ν.
///
/// The map is w = (2/h)(z + 1)/(z − 1) (the Tustin variable of −z): e^{iωh} ↦ −iν with
/// ν = (2/h)cot(ωh/2), the unit disc onto the left half plane, z = 1 (ω = 0) to w = ∞ and
/// z = −1 (ω_N) to w = 0; a sample at −iν is the conjugate of one at iν. The data are
/// continuous at z = 1 (K(0)/R(0) = K(0) is real) but not at z = −1: R(iω)⁻¹ carries the
/// half-sample advance e^{iωh/2}, so the data reach K(iω_N)·iπ/2 from above and its conjugate
/// from below. With ω_N at w = 0 that jump lies between the densest samples; the plain Tustin
/// variable would put it at w = ∞, beyond every sample, where the fit extrapolates freely
/// (measured: eq. 36 of 18 instead of 0.4 on a SISO controller with a D term).
pub fn bilinear_data(
    continuous: &Evaluator,
    h: f64,
    omegas: &[f64],
    flipped: bool,
) -> Result<(Response, Vec<f64>), Error> {
    let mut points = Vec::with_capacity(omegas.len());
    for &w in omegas {
        let k = continuous.eval(c64::new(0.0, w))?;
        let r = hold_response(w, h);
        let value = Mat::from_fn(k.nrows(), k.ncols(), |i, j| {
            let v = k[(i, j)] / r;
            if flipped {
                v.conj()
            } else {
                v
            }
        });
        let nu = if flipped {
            2.0 / h / (w * h / 2.0).tan()
        } else {
            2.0 / h * (w * h / 2.0).tan()
        };
        points.push((nu, value, r.norm()));
    }
    if flipped {
        // ω_N itself, at w = 0: a real model is real there, and Re(c) is the value nearest to
        // both limits c and c̄ of the jump (K_d(−1) cannot do better than |Im c|·|R(iω_N)|,
        // the floor of eq. 36 at ω_N); the sample keeps the fit finite at the jump
        let nyquist = std::f64::consts::PI / h;
        let k = continuous.eval(c64::new(0.0, nyquist))?;
        let r = hold_response(nyquist, h);
        let value = Mat::from_fn(k.nrows(), k.ncols(), |i, j| {
            c64::new((k[(i, j)] / r).re, 0.0)
        });
        points.push((0.0, value, r.norm()));
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let weights = points.iter().map(|p| p.2).collect();
    let (nus, values) = points.into_iter().map(|p| (p.0, p.1)).unzip();
    Ok((
        Response {
            omegas: nus,
            values,
        },
        weights,
    ))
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

/// A pole p of G beyond (2/h)/√ε maps to within about √ε of the circle at z = ±1 (rounding
/// can put it on the circle): its term c·b/(w − p) is the constant −c·b/p on the data but in
/// a √ε-wide neighbourhood of that point, and is replaced by that constant in D, so that every
/// pole of K_d stays strictly inside the unit circle.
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

/// Algorithm 1 through the bilinear map: the discrete model and the continuous G it maps, for
/// a continuous model of `(n_outputs, n_inputs)` with the finite poles `continuous_poles`.
pub fn loewner_driven(
    continuous: &Evaluator,
    continuous_poles: &[c64],
    (n_outputs, n_inputs): (usize, usize),
    h: f64,
    method: &LoewnerDriven,
    size: LoewnerSize,
    monitor: &dyn Monitor,
) -> Result<ProperModel, Error> {
    check_points(method, size, n_outputs, n_inputs)?;
    begin_stage(monitor, "samples", 0.0)?;
    let nyquist = std::f64::consts::PI / h;
    let mut omegas = sample_frequencies(h, method.points);
    let check = sample_frequencies(h, MIN_GRID_POINTS);
    // the first fit searches from the holds' poles and the data's own starts; each round after
    // it adds a few samples between the old ones and continues from the fit before (a full
    // search per round cost as much again each time, and on the reduced flexible300 and
    // random40 models the continued start was the one that won the full search)
    let mut seed = discrete_poles_in_w(continuous_poles, h);
    let mut search = Search::Thorough;
    let mut best: Option<(f64, ProperModel)> = None;
    for _ in 0..=REFINEMENT_ROUNDS {
        let (model, poles) = fit_once(
            continuous,
            h,
            &omegas,
            method,
            size,
            (search, &seed),
            monitor,
        )?;
        if !poles.is_empty() {
            (seed, search) = (poles, Search::Continued);
        }
        let discrete = Evaluator::from_state_space(&model.clone().into_state_space());
        let curve = error_curve(continuous, &discrete, h, &check)?;
        let between = curve.iter().copied().fold(0.0, f64::max);
        let at_samples = error_curve(continuous, &discrete, h, &omegas)?
            .into_iter()
            .fold(0.0, f64::max);
        if best.as_ref().is_none_or(|b| between < b.0) {
            best = Some((between, model));
        }
        if between <= REFINEMENT_TOLERANCE * at_samples {
            break;
        }
        // the local maxima of the error between the samples, worst first, become samples
        let mut peaks: Vec<usize> = (0..curve.len())
            .filter(|&k| {
                curve[k] > REFINEMENT_TOLERANCE * at_samples
                    && (k == 0 || curve[k] >= curve[k - 1])
                    && (k + 1 == curve.len() || curve[k] >= curve[k + 1])
            })
            .collect();
        peaks.sort_by(|&a, &b| curve[b].total_cmp(&curve[a]));
        for &k in peaks.iter().take(ADDED_PER_ROUND) {
            let w = check[k];
            if w > 0.0 && w < nyquist && !omegas.contains(&w) {
                omegas.push(w);
            }
        }
        omegas.sort_by(f64::total_cmp);
    }
    best.map(|b| b.1)
        .ok_or(Error::NoConvergence("the Loewner-driven fit"))
}

/// Rounds of sample refinement at most: a minimax fit only sees its samples, and a pole it
/// puts near the unit circle between them (the data have a jump at z = −1, where the poles of
/// the best rational approximants of a half-sample advance gather) shows only on a dense grid.
pub const REFINEMENT_ROUNDS: usize = 4;
/// A fit is accepted when its error between the samples is within 10 % of its error at them.
pub const REFINEMENT_TOLERANCE: f64 = 1.1;
/// Frequencies added per round: the worst local maxima of the error between the samples.
pub const ADDED_PER_ROUND: usize = 8;

/// ‖K(iω) − R(iω)K_d(e^{iωh})‖₂ at each ω.
fn error_curve(
    continuous: &Evaluator,
    discrete: &Evaluator,
    h: f64,
    omegas: &[f64],
) -> Result<Vec<f64>, Error> {
    omegas
        .iter()
        .map(|&w| {
            let k = continuous.eval(c64::new(0.0, w))?;
            let kd = discrete.eval(c64::new((w * h).cos(), (w * h).sin()))?;
            let r = hold_response(w, h);
            let d = Mat::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] - r * kd[(i, j)]);
            Ok(d.singular_values()
                .map_err(|_| Error::NoConvergence("singular values of a response"))?
                .into_iter()
                .fold(0.0, f64::max))
        })
        .collect()
}

/// The poles e^{λh} of the exact holds, in the `states` fit's variable w = (2/h)(z + 1)/(z − 1)
/// = (2/h)·coth(λh/2): the fit's seed. On lightly damped controllers the data-driven starts
/// can settle in a minimum that places a pole between two resonances (eq. 36 of 0.14 where the
/// bound is 0.016, issue 21 item 3); from the holds' poles the refinement only has to move
/// them by the warping of the band.
fn discrete_poles_in_w(continuous_poles: &[c64], h: f64) -> Vec<c64> {
    continuous_poles
        .iter()
        .filter(|p| p.re.is_finite() && p.im.is_finite())
        .map(|&p| {
            let z = (p * h).exp();
            let w = (z + 1.0) / (z - 1.0) * (2.0 / h);
            // a real pole stays real (rounding gives it a tiny imaginary part otherwise)
            if p.im == 0.0 {
                c64::new(w.re, 0.0)
            } else {
                w
            }
        })
        .collect()
}

/// One fit on the samples `omegas`, from the `states` fit's search and seed: the model, and
/// the poles in w of a `states` fit (the next round's seed; none for an `order`).
fn fit_once(
    continuous: &Evaluator,
    h: f64,
    omegas: &[f64],
    method: &LoewnerDriven,
    size: LoewnerSize,
    (search, seed): (Search, &[c64]),
    monitor: &dyn Monitor,
) -> Result<(ProperModel, Vec<c64>), Error> {
    let flipped = nyquist_at_zero(size);
    let (data, weights) = bilinear_data(continuous, h, omegas, flipped)?;
    let options = realize_options(method, size);
    let (g, poles) = match size {
        LoewnerSize::States(n) => {
            // |R(iω_k)|·‖K_d − R⁻¹K‖ = ‖R·K_d − K‖: the minimax fit of these weighted
            // residuals is the minimum of eq. (36) over the samples
            let fit = fit_states_seeded(&data, Some(&weights), n, &options, search, seed, monitor)?;
            let poles = fit.model.poles();
            (without_infinite_poles(fit.model, h).to_state_space(), poles)
        }
        LoewnerSize::Order(_) => (
            without_infinite_poles(realize_selected(&data, &options, monitor)?.ode, h)
                .to_state_space(),
            Vec::new(),
        ),
    };
    let polynomial = [&g.d1, &g.d2]
        .iter()
        .any(|m| m.as_ref().is_some_and(|m| m.norm_max() != 0.0));
    if polynomial {
        return Err(Error::InvalidData(
            "the fit in the bilinear variable kept a polynomial part".into(),
        ));
    }
    let tustin = bilinear(
        &ProperModel {
            a: g.a,
            b: g.b,
            c: g.c,
            d: g.d,
        },
        2.0 / h,
    )?;
    if !flipped {
        return Ok((tustin, poles));
    }
    // K_d(z) = T(−z) for the Tustin image T = (A, B, C, D): (−A, B, −C, D)
    let model = ProperModel {
        a: -&tustin.a,
        b: tustin.b,
        c: -&tustin.c,
        d: tustin.d,
    };
    Ok((model, poles))
}
