//! Lag roots and the weighted data shared by the rational function approximations of
//! Roger (1977, AGARD CP-228) and Karpel's minimum-state method (1982, J. Aircraft 19(3)).

use faer::{c64, Mat};

use crate::numerics::models::metrics::relative_weights;
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::Error;

/// The aerodynamic lag roots bⱼ > 0 of the terms p/(p + bⱼ), in the data's variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Lags {
    /// This many roots, placed by `default_lag_roots`.
    Count(usize),
    /// These roots.
    Roots(Vec<f64>),
}

/// bⱼ = 1.7·ω_max·(j/(n+1))², j = 1..n: the quadratic spacing Karpel & Strul recommend for
/// minimum-state (denser at low frequency, where the lag behaviour is), which ZAERO practice
/// uses for Roger's method too.
pub fn default_lag_roots(n: usize, omega_max: f64) -> Vec<f64> {
    let spacing = (n + 1) as f64;
    (1..=n)
        .map(|j| 1.7 * omega_max * (j as f64 / spacing).powi(2))
        .collect()
}

/// The lag roots `lags` asks for: at least one, all finite, positive and distinct.
pub fn resolve(lags: &Lags, omegas: &[f64]) -> Result<Vec<f64>, Error> {
    let roots = match lags {
        Lags::Count(0) => return Err(Error::option("lags", "at least one lag is needed")),
        Lags::Count(n) => {
            let omega_max = omegas.iter().copied().fold(0.0, f64::max);
            if !(omega_max > 0.0 && omega_max.is_finite()) {
                return Err(Error::option(
                    "lags",
                    "lag roots scale with the largest frequency, and no frequency is positive: \
                     give the roots explicitly",
                ));
            }
            default_lag_roots(*n, omega_max)
        }
        Lags::Roots(roots) => roots.clone(),
    };
    check_roots(&roots)?;
    Ok(roots)
}

fn check_roots(roots: &[f64]) -> Result<(), Error> {
    if roots.is_empty() {
        return Err(Error::option("lags", "at least one lag root is needed"));
    }
    if let Some(bad) = roots.iter().find(|b| !(b.is_finite() && **b > 0.0)) {
        return Err(Error::option(
            "lags",
            format!("lag roots must be finite and positive, got {bad}"),
        ));
    }
    let mut sorted = roots.to_vec();
    sorted.sort_by(f64::total_cmp);
    if sorted.windows(2).any(|w| w[0] == w[1]) {
        // two equal roots give two identical basis functions: the fit cannot tell them apart
        return Err(Error::option("lags", "lag roots must be distinct"));
    }
    Ok(())
}

/// The fit data in the form both methods use: p = iωₖ, Hₖ and the relative weight wₖ.
pub(crate) struct Weighted<'a> {
    pub p: Vec<c64>,
    pub values: &'a [Mat<c64>],
    pub weights: Vec<f64>,
    pub n_y: usize,
    pub n_u: usize,
}

impl<'a> Weighted<'a> {
    pub fn new(fit: &FitSet<'a>) -> Result<Self, Error> {
        let Some(first) = fit.values.first() else {
            return Err(Error::InvalidData("no frequencies to fit".into()));
        };
        if fit.omegas.len() != fit.values.len() {
            return Err(Error::InvalidData(format!(
                "{} frequencies but {} response matrices",
                fit.omegas.len(),
                fit.values.len()
            )));
        }
        let (n_y, n_u) = (first.nrows(), first.ncols());
        if n_y == 0 || n_u == 0 {
            return Err(Error::InvalidData("the response matrices are empty".into()));
        }
        if fit.omegas.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(Error::InvalidData(
                "frequencies must be finite and non-negative".into(),
            ));
        }
        for h in fit.values {
            if h.nrows() != n_y || h.ncols() != n_u {
                return Err(Error::InvalidData(
                    "the response matrices differ in size".into(),
                ));
            }
            let finite = (0..n_u).all(|j| (0..n_y).all(|i| is_finite(h[(i, j)])));
            if !finite {
                return Err(Error::InvalidData("the response is not finite".into()));
            }
        }
        Ok(Weighted {
            p: fit.omegas.iter().map(|&w| c64::new(0.0, w)).collect(),
            values: fit.values,
            weights: relative_weights(fit.values),
            n_y,
            n_u,
        })
    }

    /// Real equations available per unknown set: a real and an imaginary part per frequency.
    pub fn real_equations(&self) -> usize {
        2 * self.p.len()
    }
}

fn is_finite(z: c64) -> bool {
    z.re.is_finite() && z.im.is_finite()
}

/// The lag term p/(p + b).
pub(crate) fn lag(p: c64, b: f64) -> c64 {
    p / (p + b)
}

/// 1, p, p² up to `degree`.
pub(crate) fn powers(p: c64, degree: usize) -> impl Iterator<Item = c64> {
    std::iter::successors(Some(c64::new(1.0, 0.0)), move |x| Some(x * p)).take(degree + 1)
}

pub(crate) fn check_degree(degree: usize) -> Result<(), Error> {
    if degree > 2 {
        return Err(Error::option(
            "polynomial_degree",
            format!("the polynomial part has degree 0, 1 or 2 (A0 + A1 p + A2 p²), got {degree}"),
        ));
    }
    Ok(())
}

/// The polynomial coefficient matrices as d0, d1, d2, zero above `poly.len() − 1`.
pub(crate) fn polynomial_part(poly: &[Mat<f64>], n_y: usize, n_u: usize) -> [Mat<f64>; 3] {
    let get = |c: usize| poly.get(c).cloned().unwrap_or(Mat::zeros(n_y, n_u));
    [get(0), get(1), get(2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_roots_follow_the_quadratic_placement() {
        // n = 3: (j/4)² = 1/16, 4/16, 9/16 of 1.7·ω_max
        let roots = default_lag_roots(3, 2.0);
        let expected = [3.4 / 16.0, 3.4 * 4.0 / 16.0, 3.4 * 9.0 / 16.0];
        for (r, e) in roots.iter().zip(expected) {
            assert!((r - e).abs() < 1e-15);
        }
    }

    #[test]
    fn bad_lags_name_the_option() {
        let omegas = [0.0, 1.0, 2.0];
        for lags in [
            Lags::Count(0),
            Lags::Roots(vec![]),
            Lags::Roots(vec![1.0, -0.5]),
            Lags::Roots(vec![1.0, f64::NAN]),
            Lags::Roots(vec![1.0, 1.0]),
        ] {
            match resolve(&lags, &omegas) {
                Err(Error::InvalidOption { option, .. }) => assert_eq!(option, "lags"),
                other => panic!("{lags:?}: {other:?}"),
            }
        }
        assert!(resolve(&Lags::Count(2), &[0.0]).is_err());
    }
}
