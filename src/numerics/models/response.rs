//! Responses of descriptor models on the imaginary axis and the frequency grids they are
//! sampled on between data points.

use faer::{c64, Mat};

use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::state_space::{Descriptor, StateSpace};
use crate::numerics::Error;

/// Between two training frequencies an ODE form is fitted at this many extra
/// points: fitting only at the training frequencies lets it oscillate in between.
pub const FIT_POINTS_PER_INTERVAL: usize = 7;

/// The largest sampled |s|: the pencil is built in s/scale so that 𝕃 and 𝕃σ are of one size.
pub fn frequency_scale(omegas: &[f64]) -> f64 {
    let top = omegas.iter().copied().fold(0.0, f64::max);
    if top > 0.0 {
        top
    } else {
        1.0
    }
}

/// The training frequencies (scaled) with FIT_POINTS_PER_INTERVAL geometric points between
/// each pair (arithmetic where an interval starts at 0).
pub fn fit_grid(omegas: &[f64], scale: f64) -> Vec<f64> {
    let mut grid = Vec::with_capacity(omegas.len() * (FIT_POINTS_PER_INTERVAL + 1));
    for pair in omegas.windows(2) {
        let (a, b) = (pair[0] / scale, pair[1] / scale);
        grid.push(a);
        for k in 1..=FIT_POINTS_PER_INTERVAL {
            let t = k as f64 / (FIT_POINTS_PER_INTERVAL + 1) as f64;
            grid.push(if a > 0.0 {
                a * (b / a).powf(t)
            } else {
                a + t * (b - a)
            });
        }
    }
    if let Some(&last) = omegas.last() {
        grid.push(last / scale);
    }
    grid
}

/// H(iω) = C (iωE − A)⁻¹ B of a descriptor realization at each ω.
pub fn descriptor_response(d: &Descriptor, omegas: &[f64]) -> Result<Vec<Mat<c64>>, Error> {
    let ss = StateSpace {
        e: Some(d.e.clone()),
        a: d.a.clone(),
        b: d.b.clone(),
        c: d.c.clone(),
        d: Mat::zeros(d.c.nrows(), d.b.ncols()),
        d1: None,
        d2: None,
    };
    Evaluator::from_state_space(&ss).eval_imaginary_axis(omegas)
}
