//! Frequency-limited H2 reduction by FL-ISTIA (paper 004 §3.4, problem (22) over Ω = [ω_lo, ω_hi];
//! Vuillemin, Poussot-Vassal & Alazard 2013): ISTIA (irka.rs) with W = Q_Ω V (VᵀQ_ΩV)⁻¹.
//!
//! Q_Ω = S_Ωᵀ Q + Q S_Ω is the band-limited observability Gramian of Gawronski & Juang, with
//! S_Ω = S(ω_hi) − S(ω_lo) the resolvent integral of linalg/matrix_log.rs. The right basis is
//! ISTIA's tangential one (a subset of the interpolation conditions (21), as paper 004 says),
//! so only the left projection weights the band. Unlike Q, Q_Ω is no Lyapunov certificate of
//! WᵀAV: iterates may be unstable, and irka.rs's loop returns only stable ones. Iterates are
//! ranked by the band H2 error ‖G_s − G_r‖_{H2,Ω}, from balanced truncation's model as the start.

use faer::Mat;

use crate::numerics::linalg::matrix_log::band_resolvent_integral;
use crate::numerics::linalg::schur::RealSchur;
use crate::numerics::monitor::Monitor;
use crate::numerics::reduction::balanced_truncation::Truncated;
use crate::numerics::reduction::decomposition::StrictlyProper;
use crate::numerics::reduction::error_norms::band_relative_error;
use crate::numerics::reduction::irka::{iterate, Iterated, Iteration};
use crate::numerics::Error;

/// The iteration's result and its band H2 error relative to G_s's over the band.
pub struct BandReduced {
    pub iterated: Iterated,
    pub band_h2_error: f64,
}

/// FL-ISTIA on the stable part over `band` (in the decomposition's scaled variable).
#[allow(clippy::too_many_arguments)]
pub fn frequency_limited(
    full: &StrictlyProper,
    schur: &RealSchur,
    truncated: &Truncated,
    band: (f64, f64),
    margin: f64,
    max_iterations: usize,
    tolerance: f64,
    monitor: &dyn Monitor,
) -> Result<BandReduced, Error> {
    let s = band_resolvent_integral(schur, band)?;
    let z = &truncated.controllability;
    let l = &truncated.observability;
    let q = l * l.transpose();
    let q_band: Mat<f64> = s.transpose() * &q + &q * &s;
    let iteration = Iteration {
        full,
        schur,
        controllability: &(z * z.transpose()),
        left_gramian: &q_band,
        band: Some((&s, band)),
        margin,
        max_iterations,
        tolerance,
    };
    let iterated = iterate(&iteration, &truncated.reduced, monitor)?;
    let band_h2_error = band_relative_error(full, schur, &s, &iterated.reduced, band)?;
    Ok(BandReduced {
        iterated,
        band_h2_error,
    })
}
