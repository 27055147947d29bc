//! Pole-based stability enforcement for the ODE form: mirror unstable poles through the
//! imaginary axis (paper 000 §4.1) or drop them; Köhler's RH∞ projection (paper 002 eq. 8) is
//! `realization::hinf_projection`.

use faer::c64;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stabilize {
    Mirror,
    /// mirror, then let the poles move (vector fitting), as many and all stable
    Relocate,
    Drop,
    Hinf,
    None,
}

impl Stabilize {
    pub fn as_str(self) -> &'static str {
        match self {
            Stabilize::Mirror => "mirror",
            Stabilize::Relocate => "relocate",
            Stabilize::Drop => "drop",
            Stabilize::Hinf => "hinf",
            Stabilize::None => "none",
        }
    }
}

/// Applies the pole rule; `poles` holds real poles and one representative (Im > 0) per pair.
pub fn stabilize_poles(poles: Vec<c64>, rule: Stabilize) -> Vec<c64> {
    match rule {
        Stabilize::Mirror | Stabilize::Relocate => poles
            .into_iter()
            .map(|p| if p.re > 0.0 { c64::new(-p.re, p.im) } else { p })
            .collect(),
        Stabilize::Drop => poles.into_iter().filter(|p| p.re < 0.0).collect(),
        Stabilize::None | Stabilize::Hinf => poles,
    }
}

pub fn is_stable(poles: &[c64]) -> bool {
    poles.iter().all(|p| p.re < 0.0)
}
