//! The discretization error of paper 004 eq. (36) (§5.3.3), relative, in the 2-norm:
//! max over ω in (0, ω_N) of ‖K(iω) − R(iω)·K_d(e^{iωh})‖₂ / max ‖K(iω)‖₂, with the
//! zero-order-hold model R(s) = (1 − e^{−sh})/(sh) of eq. (31).

use faer::{c64, Mat};

use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::Error;

/// The uniform grid has at least this many points…
pub const MIN_GRID_POINTS: usize = 4096;
/// …and at most this many: past it the spacing is what the local refinement resolves.
pub const MAX_GRID_POINTS: usize = 65536;
/// Grid points per half-power half-width δ = |Re p| of the narrowest resonance in the band:
/// a peak 1/|iω − p| sampled Δ = δ/8 off its top reads (1 + Δ²/δ²)^{-1/2} ≈ 0.8 % low.
pub const POINTS_PER_HALF_WIDTH: f64 = 8.0;
/// Around the grid's worst point, this many more points on each side, spacing Δ/this, find
/// the maximum between grid points.
pub const REFINEMENT_POINTS: usize = 32;

/// The grid eq. (36) is taken on: midpoints ω_k = (k − ½)Δ, Δ = ω_N/points, of (0, ω_N),
/// plus the refinement around the largest error and around the largest ‖K‖₂.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorGrid {
    pub points: usize,
    pub spacing: f64,
    pub first: f64,
    pub last: f64,
    pub refinement_points: usize,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledError {
    /// eq. (36), relative to max ‖K(iω)‖₂ over the grid
    pub relative: f64,
    /// the absolute max ‖K − R·K_d‖₂
    pub absolute: f64,
    /// where the absolute error peaks (rad/s)
    pub at: f64,
    /// max ‖K(iω)‖₂ over the grid
    pub peak: f64,
    pub grid: ErrorGrid,
}

/// R(iω) = (1 − e^{−iωh})/(iωh).
pub fn hold_response(omega: f64, h: f64) -> c64 {
    let x = omega * h;
    if x == 0.0 {
        return c64::new(1.0, 0.0);
    }
    let numerator = c64::new(1.0 - x.cos(), x.sin());
    numerator / c64::new(0.0, x)
}

/// Uniform spacing for a band whose narrowest resonance has half-width `half_width` (rad/s).
pub fn grid_points(nyquist: f64, half_width: f64) -> usize {
    let wanted = if half_width > 0.0 && half_width.is_finite() {
        (POINTS_PER_HALF_WIDTH * nyquist / half_width).ceil()
    } else {
        MAX_GRID_POINTS as f64
    };
    (wanted.max(MIN_GRID_POINTS as f64) as usize).min(MAX_GRID_POINTS)
}

fn sigma_max(h: &Mat<c64>) -> Result<f64, Error> {
    if h.nrows() == 0 || h.ncols() == 0 {
        return Ok(0.0);
    }
    Ok(h.singular_values()
        .map_err(|_| Error::NoConvergence("singular values of a response"))?
        .into_iter()
        .fold(0.0, f64::max))
}

/// eq. (36) of `continuous` (in s, rad/s) against `discrete` (in z, sampling time h), on the
/// grid of `points` midpoints and the local refinement.
pub fn sampled_error(
    continuous: &Evaluator,
    discrete: &Evaluator,
    h: f64,
    points: usize,
) -> Result<SampledError, Error> {
    let nyquist = std::f64::consts::PI / h;
    let spacing = nyquist / points as f64;
    let at = |w: f64| -> Result<(f64, f64), Error> {
        let k = continuous.eval(c64::new(0.0, w))?;
        let z = c64::new((w * h).cos(), (w * h).sin());
        let kd = discrete.eval(z)?;
        let r = hold_response(w, h);
        let difference = Mat::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] - r * kd[(i, j)]);
        Ok((sigma_max(&difference)?, sigma_max(&k)?))
    };
    let mut worst = (0.0f64, spacing / 2.0);
    let mut peak = (0.0f64, spacing / 2.0);
    for k in 0..points {
        let w = (k as f64 + 0.5) * spacing;
        let (e, n) = at(w)?;
        if e > worst.0 {
            worst = (e, w);
        }
        if n > peak.0 {
            peak = (n, w);
        }
    }
    let mut refinement_points = 0;
    for centre in [worst.1, peak.1] {
        for j in 1..=REFINEMENT_POINTS {
            for sign in [-1.0, 1.0] {
                let w = centre + sign * spacing * j as f64 / REFINEMENT_POINTS as f64;
                if w <= 0.0 || w >= nyquist {
                    continue;
                }
                refinement_points += 1;
                let (e, n) = at(w)?;
                if e > worst.0 {
                    worst = (e, w);
                }
                if n > peak.0 {
                    peak = (n, w);
                }
            }
        }
    }
    Ok(SampledError {
        relative: if peak.0 > 0.0 { worst.0 / peak.0 } else { 0.0 },
        absolute: worst.0,
        at: worst.1,
        peak: peak.0,
        grid: ErrorGrid {
            points,
            spacing,
            first: spacing / 2.0,
            last: nyquist - spacing / 2.0,
            refinement_points,
        },
    })
}
