//! The ODE form of a descriptor model that was not realized here (an imported one), as paper
//! 002 §2.3 and §3.1 (eqs. 15–16) make it of a realized one, with the model's own response in
//! place of the data: E invertible gives (E⁻¹A, E⁻¹B, C, D) exactly; a singular E gives the
//! finite poles of (A, E), their residues and a polynomial part D0 + D1 s + D2 s² fitted to
//! the model's response, checked against it between the fitted points.

use faer::{c64, Mat};

use crate::numerics::linalg::solve::well_conditioned_inverse;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::poles::finite_poles;
use crate::numerics::models::stability::Stabilize;
use crate::numerics::models::state_space::{Descriptor, StateSpace};
use crate::numerics::realization::ode_form::{ode_form, OdeSettings};
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::Error;

/// Fitted points per unknown of the residue fit: as the realization's ODE step, several real
/// equations per unknown, so that the fit cannot bend between the points.
const POINTS_PER_UNKNOWN: usize = 4;

/// Decades beyond the smallest and the largest finite pole that the fit covers: the residues
/// are set by the response near the poles, the polynomial part by the response far above.
const DECADES_BEYOND_POLES: f64 = 3.0;

pub fn descriptor_to_ode(model: &StateSpace) -> Result<StateSpace, Error> {
    let Some(e) = &model.e else {
        return Ok(model.clone());
    };
    if let Ok(inverse) = well_conditioned_inverse(e) {
        return Ok(StateSpace {
            e: None,
            a: &inverse * &model.a,
            b: &inverse * &model.b,
            ..model.clone()
        });
    }
    with_polynomial_part(model, e)
}

fn with_polynomial_part(model: &StateSpace, e: &Mat<f64>) -> Result<StateSpace, Error> {
    let descriptor = Descriptor {
        e: e.clone(),
        a: model.a.clone(),
        b: model.b.clone(),
        c: model.c.clone(),
    };
    // An infinite eigenvalue of the pencil comes out of QZ as α/β with β at rounding level
    // of ‖E‖: beyond ‖A‖/(√ε‖E‖) no finite pole of a model stored in double precision lies.
    let cutoff = model.a.norm_max().max(f64::MIN_POSITIVE)
        / (e.norm_max().max(f64::MIN_POSITIVE) * f64::EPSILON.sqrt());
    let poles = finite_poles(&descriptor, cutoff)?;
    let (n_y, n_u) = (model.c.nrows(), model.b.ncols());
    let unknowns = (2 * poles.len() + 3) * n_y * n_u;
    let grid = fit_grid(&poles, cutoff, (POINTS_PER_UNKNOWN * unknowns).max(16));
    let exact = Evaluator::from_state_space(model);
    let values = exact.eval_imaginary_axis(&grid)?;
    let settings = OdeSettings {
        cutoff,
        stabilize: Stabilize::None,
        polynomial_degree: 2,
        pole_count: None,
        truncate_residues: true,
        hinf_refit: false,
    };
    let fit = FitSet {
        omegas: &grid,
        values: &values,
    };
    let ode = ode_form(&descriptor, &fit, &settings)?.to_state_space();
    check_between_points(&exact, &ode, &grid)?;
    Ok(ode)
}

/// Log-spaced frequencies from DECADES_BEYOND_POLES below the smallest finite pole to as far
/// above the largest (a model without finite poles: around 1 in its variable), and s = 0.
fn fit_grid(poles: &[c64], cutoff: f64, count: usize) -> Vec<f64> {
    let moduli = poles.iter().map(|p| p.norm()).filter(|m| *m > 0.0);
    let (lo, hi) = moduli.fold((f64::INFINITY, 0.0f64), |(lo, hi), m| {
        (lo.min(m), hi.max(m))
    });
    let (lo, hi) = if hi > 0.0 { (lo, hi) } else { (1.0, 1.0) };
    let spread = 10f64.powf(DECADES_BEYOND_POLES);
    let (lo, hi) = (
        (lo / spread).log10(),
        (hi * spread).min(cutoff / spread).max(lo * spread).log10(),
    );
    let mut grid = vec![0.0];
    grid.extend((0..count).map(|k| 10f64.powf(lo + (hi - lo) * k as f64 / (count - 1) as f64)));
    grid
}

/// The ODE form must answer as the descriptor model does, also between the fitted points; it
/// does not when the polynomial part has a degree above 2 (a pencil of index above 3).
fn check_between_points(exact: &Evaluator, ode: &StateSpace, grid: &[f64]) -> Result<(), Error> {
    let between: Vec<f64> = grid
        .windows(2)
        .filter(|w| w[0] > 0.0)
        .map(|w| (w[0] * w[1]).sqrt())
        .collect();
    let want = exact.eval_imaginary_axis(&between)?;
    let got = Evaluator::from_state_space(ode).eval_imaginary_axis(&between)?;
    let scale = want.iter().map(|h| h.norm_l2()).fold(0.0, f64::max);
    let worst = want
        .iter()
        .zip(&got)
        .map(|(w, g)| (w - g).norm_l2())
        .fold(0.0, f64::max);
    // √ε: far above the rounding of an exact fit (the model is in the fitted class), far
    // below the misfit of a polynomial part the fit cannot hold (s³ against degree 2)
    let tolerance = f64::EPSILON.sqrt();
    if worst <= tolerance * scale.max(f64::MIN_POSITIVE) {
        return Ok(());
    }
    Err(Error::option(
        "form",
        format!(
            "the descriptor model has no ODE form with a polynomial part of degree 2 or less \
             (the best one differs from it by {:.1e} relative to its largest gain): its pencil \
             has an index above 3; ask for form=descriptor",
            worst / scale.max(f64::MIN_POSITIVE)
        ),
    ))
}
