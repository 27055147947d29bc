//! LPV models over Mach (paper 003, "Models interpolation and LFT modeling", Interpolation):
//! local models of one order in a consistent state basis (`consistent_basis`), their
//! state-space matrices fitted entry by entry by polynomials in the scheduling parameter by
//! least squares, so that A(M) = Σᵢ Aᵢ Tᵢ(x) and likewise B, C, D, D1, D2.
//!
//! The variable is x = (M − centre)/half_width, the training range mapped onto [−1, 1], and
//! the polynomials are Chebyshev's, T₀ = 1, T₁ = x, Tᵢ₊₁ = 2x Tᵢ − Tᵢ₋₁: on the training
//! nodes (Chebyshev–Lobatto in the reference data) their Vandermonde matrix is nearly
//! orthogonal, where the monomials in M of degree 18 on [0.1, 0.7] have a condition number
//! near 10¹⁶ and would lose every digit of the interpolation property. With degree + 1 equal
//! to the number of training Mach numbers the fit interpolates: each instance at a training
//! Mach is that Mach's local model, to rounding.

use faer::Mat;

use crate::numerics::linalg::solve::least_squares;
use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::normalized_error;
use crate::numerics::models::pole_residue::{PairTerm, PoleResidue, RealTerm};
use crate::numerics::models::state_space::StateSpace;
use crate::numerics::monitor::{checkpoint, CancelOnly};
use crate::numerics::parametric::common_poles;
use crate::numerics::parametric::consistent_basis::consistent_basis;
use crate::numerics::parametric::model::leave_one_mach_out;
use crate::numerics::parametric::{MachInstance, ParametricModel};
use crate::numerics::realization::fit_pole_residue;
use crate::numerics::realization::{FitMethod, Selection};
use crate::numerics::{Error, Monitor};

/// The coefficient matrices of an LPV model and the variable they are polynomials in.
#[derive(Debug, Clone)]
pub struct Lpv {
    pub degree: usize,
    /// x = (M − centre)/half_width
    pub centre: f64,
    pub half_width: f64,
    /// the states: `real_modes` real poles (one state each), then complex pairs, two adjacent
    /// states each with the block [[σ, −ω], [ω, σ]] (`PoleResidue::to_state_space`)
    pub real_modes: usize,
    /// the coefficients of T₀(x), …, T_degree(x)
    pub terms: Vec<StateSpace>,
    /// every training Mach's local model, in the basis the fit found it in
    pub local: Vec<StateSpace>,
}

/// Fits a local model of `states` states at every training Mach, brings them to a consistent
/// basis and fits the polynomials of `degree`.
pub fn build(
    model: &mut ParametricModel,
    degree: usize,
    monitor: &dyn Monitor,
) -> Result<(), Error> {
    let Selection::States(states) = model.options.selection else {
        return Err(Error::option(
            "states",
            "an LPV model has one order at every Mach: give `states`",
        ));
    };
    let count = model.mach.len();
    if degree >= count {
        return Err(Error::option(
            "parametric.degree",
            format!("must be less than the number of training Mach numbers ({count})"),
        ));
    }
    let local = local_fits(model, states, monitor)?;
    checkpoint(monitor, 0.4)?;
    model.lpv = Some(from_local(&model.mach, local.models.clone(), degree)?);
    model.pole_count = Some(states);
    model.validation = if model.options.validate {
        let degree = degree.min(model.mach.len().saturating_sub(2));
        leave_one_mach_out(model, monitor, |m, monitor| {
            held_out_at(model, m, degree, &local, monitor)
        })?
    } else {
        None
    };
    Ok(())
}

/// The LPV model of `degree` through local models at `mach` (increasing): their consistent
/// basis and the polynomials of every entry. The local models do not depend on the degree, so
/// one set serves every degree.
pub fn from_local(mach: &[f64], local: Vec<StateSpace>, degree: usize) -> Result<Lpv, Error> {
    if degree >= mach.len() || local.len() != mach.len() {
        return Err(Error::option(
            "parametric.degree",
            format!(
                "must be less than the number of Mach numbers ({}), each with a local model",
                mach.len()
            ),
        ));
    }
    let family = consistent_basis(&local, mach)?;
    fit(mach, &family, degree, local)
}

/// The training Mach numbers' local models, and what refitting them without one Mach needs.
struct LocalFits {
    models: Vec<StateSpace>,
    /// common-pole fits: the Mach factors of the joint fit (None: independent fits, which a
    /// left-out Mach does not change)
    joint_factors: Option<Vec<f64>>,
}

/// Every training Mach's local model: for `minimum_state`, the common-pole fits (one set of
/// lags and input factors E for every Mach, each Mach's output factors and polynomial part by
/// linear least squares); for `loewner`, independent fits at each Mach.
///
/// Minimum-state fits with lags optimized at each Mach do not make an LPV model of the
/// reference data: measured on possio_train.json (4 to 12 states), fits started afresh land in
/// different minima of the reduced cost, and fits continued from the previous Mach's lags and
/// E follow minima that bifurcate — two lags coalesce into a near-double pole with large,
/// nearly cancelling factors, or a lag leaves for the upper bound of the band — so that the
/// matrices jump between training Mach numbers (instances between them off by factors of 10²
/// to 10⁹). With the lags and E fitted jointly, each Mach's remaining coefficients are the
/// solution of one fixed, full-rank linear least-squares problem, a smooth function of the
/// data; their poles are then the same at every Mach (a trivial matching).
fn local_fits(
    model: &ParametricModel,
    states: usize,
    monitor: &dyn Monitor,
) -> Result<LocalFits, Error> {
    match model.options.method {
        FitMethod::MinimumState { .. } => {
            let (local, factors) = common_poles::local_models(model, monitor)?;
            Ok(LocalFits {
                models: local.iter().map(PoleResidue::to_state_space).collect(),
                joint_factors: Some(factors),
            })
        }
        _ => Ok(LocalFits {
            models: independent_fits(model, states, monitor)?,
            joint_factors: None,
        }),
    }
}

/// The normalized error at training Mach `m` of the LPV model built without it: the local
/// models of the others (common-pole fits refitted to them; independent fits as they are),
/// their consistent basis and polynomials of `degree` — min(d, P − 2): with one Mach fewer,
/// d = P − 1 cannot interpolate — and the instance at M_m compared with its data.
fn held_out_at(
    model: &ParametricModel,
    m: usize,
    degree: usize,
    local: &LocalFits,
    monitor: &dyn Monitor,
) -> Result<f64, Error> {
    let others: Vec<usize> = (0..model.mach.len()).filter(|&k| k != m).collect();
    let mach: Vec<f64> = others.iter().map(|&k| model.mach[k]).collect();
    let models: Vec<StateSpace> = match &local.joint_factors {
        Some(factors) => common_poles::local_models_without(model, m, factors, monitor)?
            .iter()
            .map(PoleResidue::to_state_space)
            .collect(),
        None => others.iter().map(|&k| local.models[k].clone()).collect(),
    };
    let lpv = from_local(&mach, models, degree)?;
    let values = Evaluator::from_pole_residue(&lpv.instance(model.mach[m]).ode)
        .eval_imaginary_axis(&model.omegas)?;
    normalized_error(&model.samples[m], &values)
}

/// Every training Mach's fit with `states` states by the method of the options (the
/// non-parametric fit, one Mach per core).
fn independent_fits(
    model: &ParametricModel,
    states: usize,
    monitor: &dyn Monitor,
) -> Result<Vec<StateSpace>, Error> {
    let cancel = CancelOnly(monitor);
    let fits: Vec<Result<StateSpace, Error>> = crate::numerics::threads::map_parallel(
        &model.samples,
        |values| {
            let response = Response {
                omegas: model.omegas.clone(),
                values: values.clone(),
            };
            let fitted = fit_pole_residue(&response, &model.options, states, &cancel)?;
            if fitted.order() != states {
                return Err(Error::option(
                    "states",
                    format!(
                        "a local fit has {} states, not {states}: the data at one Mach carry \
                         fewer; ask for fewer `states`",
                        fitted.order()
                    ),
                ));
            }
            Ok(fitted.to_state_space())
        },
        || {
            Err(Error::NoConvergence(
                "a local fit at a training Mach (it panicked)",
            ))
        },
    );
    fits.into_iter().collect()
}

/// T₀(x), …, T_degree(x).
pub fn chebyshev(x: f64, degree: usize) -> Vec<f64> {
    let mut t = Vec::with_capacity(degree + 1);
    t.push(1.0);
    if degree >= 1 {
        t.push(x);
    }
    for i in 2..=degree {
        t.push(2.0 * x * t[i - 1] - t[i - 2]);
    }
    t
}

/// The least-squares polynomial of every matrix entry over the training Mach numbers.
fn fit(
    mach: &[f64],
    family: &[PoleResidue],
    degree: usize,
    local: Vec<StateSpace>,
) -> Result<Lpv, Error> {
    let (lo, hi) = (mach[0], mach[mach.len() - 1]);
    let (centre, half_width) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let vandermonde = Mat::from_fn(mach.len(), degree + 1, |m, i| {
        chebyshev((mach[m] - centre) / half_width, degree)[i]
    });
    let matrices: Vec<Vec<Mat<f64>>> = family.iter().map(|m| parts(&m.to_state_space())).collect();
    let shapes: Vec<(usize, usize)> = matrices[0].iter().map(|p| (p.nrows(), p.ncols())).collect();
    let width: usize = shapes.iter().map(|(r, c)| r * c).sum();
    let values = Mat::from_fn(mach.len(), width, |m, k| entry(&matrices[m], &shapes, k));
    let coefficients = least_squares(vandermonde.as_ref(), values.as_ref());
    if !coefficients.is_all_finite() {
        return Err(Error::NonFinite(
            "the polynomial coefficients of the LPV model",
        ));
    }
    let terms = (0..=degree)
        .map(|i| {
            let row: Vec<f64> = (0..width).map(|k| coefficients[(i, k)]).collect();
            assemble(&row, &shapes)
        })
        .collect();
    Ok(Lpv {
        degree,
        centre,
        half_width,
        real_modes: family[0].real_terms.len(),
        terms,
        local,
    })
}

/// A, B, C, D, D1, D2 of an ODE-form state space (absent D1, D2 as zero).
fn parts(ss: &StateSpace) -> Vec<Mat<f64>> {
    let zero = || Mat::zeros(ss.d.nrows(), ss.d.ncols());
    vec![
        ss.a.clone(),
        ss.b.clone(),
        ss.c.clone(),
        ss.d.clone(),
        ss.d1.clone().unwrap_or_else(zero),
        ss.d2.clone().unwrap_or_else(zero),
    ]
}

/// Entry k of the matrices laid end to end, each row by row.
fn entry(matrices: &[Mat<f64>], shapes: &[(usize, usize)], mut k: usize) -> f64 {
    for (m, &(rows, cols)) in matrices.iter().zip(shapes) {
        if k < rows * cols {
            return m[(k / cols, k % cols)];
        }
        k -= rows * cols;
    }
    0.0
}

/// The state space whose matrices, laid end to end, are `row`.
fn assemble(row: &[f64], shapes: &[(usize, usize)]) -> StateSpace {
    let mut start = 0;
    let mut next = |&(rows, cols): &(usize, usize)| {
        let m = Mat::from_fn(rows, cols, |i, j| row[start + i * cols + j]);
        start += rows * cols;
        m
    };
    let mut parts: Vec<Mat<f64>> = shapes.iter().map(&mut next).collect();
    let d2 = parts.pop();
    let d1 = parts.pop();
    let mut parts = parts.into_iter();
    let mut take = || parts.next().unwrap_or_else(|| Mat::zeros(0, 0));
    StateSpace {
        e: None,
        a: take(),
        b: take(),
        c: take(),
        d: take(),
        d1,
        d2,
    }
}

impl Lpv {
    /// x of a Mach number.
    pub fn variable(&self, mach: f64) -> f64 {
        (mach - self.centre) / self.half_width
    }

    /// Σᵢ Tᵢ(x) (Aᵢ, Bᵢ, Cᵢ, Dᵢ, D1ᵢ, D2ᵢ).
    pub fn at(&self, mach: f64) -> StateSpace {
        let t = chebyshev(self.variable(mach), self.degree);
        let combine = |pick: &dyn Fn(&StateSpace) -> Option<&Mat<f64>>| -> Option<Mat<f64>> {
            let first = pick(&self.terms[0])?;
            let mut sum = Mat::<f64>::zeros(first.nrows(), first.ncols());
            for (term, &w) in self.terms.iter().zip(&t) {
                if let Some(m) = pick(term) {
                    sum += m * faer::Scale(w);
                }
            }
            Some(sum)
        };
        let zero = || Mat::zeros(0, 0);
        StateSpace {
            e: None,
            a: combine(&|s| Some(&s.a)).unwrap_or_else(zero),
            b: combine(&|s| Some(&s.b)).unwrap_or_else(zero),
            c: combine(&|s| Some(&s.c)).unwrap_or_else(zero),
            d: combine(&|s| Some(&s.d)).unwrap_or_else(zero),
            d1: combine(&|s| s.d1.as_ref()),
            d2: combine(&|s| s.d2.as_ref()),
        }
    }

    /// The largest real part of any instance's poles over the training range, and the Mach
    /// number where it is reached. The basis is modal at every Mach (A(M) block diagonal, the
    /// real poles and each pair's σ on its diagonal), so the real parts are the diagonal
    /// entries of A(M), each a Chebyshev series in x: each is sampled at 64(d + 1) + 1
    /// Chebyshev–Lobatto points of [−1, 1] — a polynomial of degree d cannot peak between
    /// points that dense without being caught near its peak — and the best sample refined by
    /// golden-section search between its neighbours.
    pub fn spectral_abscissa(&self) -> (f64, f64) {
        let n = self.terms.first().map_or(0, StateSpace::order);
        let mut worst = (f64::NEG_INFINITY, self.centre);
        for j in 0..n {
            let coefficients: Vec<f64> = self.terms.iter().map(|t| t.a[(j, j)]).collect();
            let (value, x) = series_maximum(&coefficients);
            if value > worst.0 {
                worst = (value, self.centre + self.half_width * x);
            }
        }
        worst
    }

    /// The instance at `mach`: the evaluated matrices, and their pole–residue form read off
    /// the block structure (no eigendecomposition: the basis is modal at every Mach).
    pub fn instance(&self, mach: f64) -> MachInstance {
        let ss = self.at(mach);
        let ode = self.modal(&ss);
        MachInstance {
            mach,
            descriptor: ss,
            ode,
        }
    }

    fn modal(&self, ss: &StateSpace) -> PoleResidue {
        let (n, n_y, n_u) = (ss.order(), ss.n_outputs(), ss.n_inputs());
        let real_terms = (0..self.real_modes.min(n))
            .map(|j| RealTerm {
                pole: ss.a[(j, j)],
                c: Mat::from_fn(n_y, 1, |i, _| ss.c[(i, j)]),
                b: Mat::from_fn(1, n_u, |_, l| ss.b[(j, l)]),
            })
            .collect();
        let half = std::f64::consts::FRAC_1_SQRT_2;
        let pair_terms = (self.real_modes..n)
            .step_by(2)
            .filter(|&x1| x1 + 1 < n)
            .map(|x1| {
                let x2 = x1 + 1;
                PairTerm {
                    pole: faer::c64::new(ss.a[(x1, x1)], ss.a[(x2, x1)]),
                    c: Mat::from_fn(n_y, 1, |i, _| {
                        faer::c64::new(ss.c[(i, x1)], -ss.c[(i, x2)]) * half
                    }),
                    b: Mat::from_fn(1, n_u, |_, l| {
                        faer::c64::new(ss.b[(x1, l)], ss.b[(x2, l)]) * half
                    }),
                }
            })
            .collect();
        let zero = || Mat::zeros(n_y, n_u);
        PoleResidue {
            real_terms,
            pair_terms,
            d0: ss.d.clone(),
            d1: ss.d1.clone().unwrap_or_else(zero),
            d2: ss.d2.clone().unwrap_or_else(zero),
        }
    }
}

/// Σᵢ cᵢ Tᵢ(x).
fn series(coefficients: &[f64], x: f64) -> f64 {
    let t = chebyshev(x, coefficients.len().saturating_sub(1));
    coefficients.iter().zip(&t).map(|(c, t)| c * t).sum()
}

/// The largest value of a Chebyshev series on [−1, 1] and its x.
fn series_maximum(coefficients: &[f64]) -> (f64, f64) {
    let points = 64 * coefficients.len().max(1);
    let at = |k: usize| (std::f64::consts::PI * k as f64 / points as f64).cos();
    let best = (0..=points)
        .map(|k| (series(coefficients, at(k)), k))
        .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
    let (mut lo, mut hi) = (at((best.1 + 1).min(points)), at(best.1.saturating_sub(1)));
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let mut peak = (best.0, at(best.1));
    // 60 golden sections shrink the bracket by 0.618⁶⁰ ≈ 3·10⁻¹³
    for _ in 0..60 {
        let x1 = hi - ratio * (hi - lo);
        let x2 = lo + ratio * (hi - lo);
        let (f1, f2) = (series(coefficients, x1), series(coefficients, x2));
        for (f, x) in [(f1, x1), (f2, x2)] {
            if f > peak.0 {
                peak = (f, x);
            }
        }
        if f1 > f2 {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    peak
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The maximum of 1 − 2x² + 0.3x, i.e. −T₂(x) + 0.3 T₁(x) (coefficients 0, 0.3, −1), is
    /// at x = 0.075 with value 1.01125·… : 1 − 2x² + 0.3x at its vertex x = 0.3/4.
    #[test]
    fn the_series_maximum_is_found_between_samples() {
        let (value, x) = series_maximum(&[0.0, 0.3, -1.0]);
        assert!((x - 0.075).abs() < 1e-7, "{x}");
        assert!((value - (1.0 - 2.0 * 0.075f64.powi(2) + 0.3 * 0.075)).abs() < 1e-13);
        // a maximum at the end of the range: T₁ = x peaks at x = 1
        let (value, x) = series_maximum(&[0.0, 1.0]);
        assert_eq!((value, x), (1.0, 1.0));
    }

    /// T₅(cos θ) = cos 5θ.
    #[test]
    fn the_recurrence_gives_chebyshev_polynomials() {
        for theta in [0.0, 0.3, 1.1, 2.9] {
            let t = chebyshev(f64::cos(theta), 5);
            assert!((t[5] - (5.0 * theta).cos()).abs() < 1e-14);
        }
    }

    /// A pair whose σ(x) = 0.15 − 0.25·T₄(x) is −0.1 at the training ends and the centre but
    /// 0.4 at x = ±cos(π/4), where T₄ = −1: an LPV model stable at three training Mach numbers
    /// (x = −1, 0, 1) and unstable between them. The peak is checked against dense eigenvalues of A(M).
    #[test]
    fn the_spectral_abscissa_finds_instability_between_the_training_mach() {
        let (centre, half_width) = (0.6, 0.3);
        // inputs and outputs only in T₀: they do not move the poles
        let term = |real: f64, sigma: f64, omega: f64, io: f64| {
            let a = Mat::from_fn(3, 3, |i, j| match (i, j) {
                (0, 0) => real,
                (1, 1) | (2, 2) => sigma,
                (1, 2) => -omega,
                (2, 1) => omega,
                _ => 0.0,
            });
            StateSpace {
                e: None,
                a,
                b: Mat::from_fn(3, 1, |i, _| io * (i + 1) as f64),
                c: Mat::from_fn(1, 3, |_, j| io * (1.0 + j as f64)),
                d: Mat::zeros(1, 1),
                d1: None,
                d2: None,
            }
        };
        // σ and the real pole in T₀ and T₄; ω = 2 + 0.5·T₁ moves too
        let terms = vec![
            term(-0.5, 0.15, 2.0, 1.0),
            term(0.0, 0.0, 0.5, 0.0),
            term(0.0, 0.0, 0.0, 0.0),
            term(0.0, 0.0, 0.0, 0.0),
            term(0.0, -0.25, 0.0, 0.0),
        ];
        let lpv = Lpv {
            degree: 4,
            centre,
            half_width,
            real_modes: 1,
            terms,
            local: Vec::new(),
        };
        let (value, mach) = lpv.spectral_abscissa();
        // the two peaks are equal: either is the answer
        let offset = half_width * std::f64::consts::FRAC_1_SQRT_2;
        assert!((value - 0.4).abs() < 1e-12, "{value}");
        assert!(
            ((mach - centre).abs() - offset).abs() < 1e-7,
            "{mach} against {centre} ± {offset}"
        );
        let dense_abscissa = |m: f64| {
            crate::numerics::linalg::eigen::eigenvalues(lpv.at(m).a.as_ref())
                .map(|poles| poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max))
        };
        let dense = dense_abscissa(mach).unwrap_or(f64::NAN);
        assert!((dense - value).abs() < 1e-12, "{dense} against {value}");
        // no Mach of a fine grid has a pole further right, and the training nodes are stable
        for k in 0..=600 {
            let m = centre - half_width + 2.0 * half_width * k as f64 / 600.0;
            assert!(
                dense_abscissa(m).unwrap_or(f64::NAN) <= value + 1e-12,
                "Mach {m}"
            );
        }
        for x in [-1.0, 0.0, 1.0] {
            let abscissa = dense_abscissa(centre + half_width * x).unwrap_or(f64::NAN);
            assert!((abscissa - -0.1).abs() < 1e-12, "x = {x}: {abscissa}");
        }
    }
}
