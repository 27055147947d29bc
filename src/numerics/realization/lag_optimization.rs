//! Variable projection (Golub & Pereyra 1973, Kaufman 1975) for Karpel's minimum-state fit
//! Q(p) ≈ Σ A_c p^c + D Λ(p) E, Λ = diag p/(p + bⱼ): (A, D) eliminated, Levenberg–Marquardt on (ln b, E).

use faer::{c64, Mat};

use crate::numerics::linalg::solve::{least_squares, spd_solve_in_place};
use crate::numerics::monitor::check_cancelled;
use crate::numerics::realization::lags::{lag, powers, Weighted};
use crate::numerics::realization::roger::all_finite;
use crate::numerics::{Error, Monitor};

/// Converged when two accepted steps running lower the cost by less than this fraction: the
/// fit then changes below the digits of a relative error that the figures report.
const RELATIVE_DECREASE: f64 = 1e-9;
/// Levenberg–Marquardt damping bounds (Moré 1978's scaling by the largest diagonal of JᵀJ
/// seen): below the lower one the step is Gauss–Newton's, above the upper one no step lowers
/// the cost and the point is a minimum to working precision.
const MIN_DAMPING: f64 = 1e-12;
const MAX_DAMPING: f64 = 1e12;
/// A minimum-state fit: the lag roots, A0..A_degree, D (n_y × lags), E (lags × n_u), and its
/// weighted cost Σₖ wₖ²‖Q̂(iωₖ) − Hₖ‖²_F.
#[derive(Debug, Clone)]
pub(crate) struct LagFit {
    pub roots: Vec<f64>,
    pub poly: Vec<Mat<f64>>,
    pub d: Mat<f64>,
    pub e: Mat<f64>,
    pub cost: f64,
}

/// ln b clamped to `bounds`. Roots may meet: two lags at one root are a residue of rank two
/// there (dⱼeⱼᵀ + dₖeₖᵀ), which the design resolves as long as eⱼ and eₖ differ, and the
/// sparse wing sets' best fits have such pairs (measured on the 12-frequency 4 × 4 strip
/// wing with 16 lags, 150 steps from Karpel & Strul's roots: a cost of 1.35e-4 with a 1 %
/// separation floor, 1.05e-4 without; 1.6e-5 with `minimum_state`'s starts and polish).
fn clamped(logs: Vec<f64>, (low, high): (f64, f64)) -> Vec<f64> {
    let (low, high) = (low.ln(), high.ln());
    logs.into_iter().map(|x| x.clamp(low, high)).collect()
}

/// The minimum-state fit with the lowest cost that Levenberg–Marquardt on the reduced problem
/// reaches from (`roots`, `e`) in at most `iterations` steps, roots kept within `bounds`. For
/// fixed θ = ln b and E the model is linear in (A, D): they are the least-squares solution,
/// and the cost is a function of (θ, E) alone. Its Jacobian is Kaufman's, −P⊥ (∂Φ/∂α) x
/// with Φ the design of (A, D) and P⊥ the projection onto the complement of its range. Only
/// steps that lower that cost are taken, so the result fits at least as well as the start.
pub(crate) fn optimize_lags(
    data: &Weighted<'_>,
    degree: usize,
    roots: Vec<f64>,
    e: Mat<f64>,
    bounds: (f64, f64),
    iterations: usize,
    monitor: &dyn Monitor,
) -> Result<LagFit, Error> {
    let start = project(data, degree, roots, e)?;
    continue_optimization(data, start, bounds, iterations, monitor)
}

/// `optimize_lags` from a fit it returned: at most `iterations` further steps.
pub(crate) fn continue_optimization(
    data: &Weighted<'_>,
    mut current: LagFit,
    bounds: (f64, f64),
    iterations: usize,
    monitor: &dyn Monitor,
) -> Result<LagFit, Error> {
    let n_lag = current.roots.len();
    let degree = current.poly.len() - 1;
    let mut damping = 1e-3;
    let mut scales = vec![0.0; n_lag * (1 + data.n_u)];
    let mut small_steps = 0;
    for _ in 0..iterations {
        check_cancelled(monitor)?;
        if current.cost == 0.0 {
            break;
        }
        let (normal, gradient) = reduced_normal_equations(data, &current)?;
        for (k, s) in scales.iter_mut().enumerate() {
            *s = f64::max(*s, normal[(k, k)]);
        }
        let floor = scales.iter().copied().fold(0.0, f64::max) * f64::EPSILON;
        let mut accepted = None;
        while damping <= MAX_DAMPING {
            if let Some(step) = damped_step(&normal, &gradient, &scales, floor, damping) {
                if let Some(trial) = trial_fit(data, degree, &current, &step, bounds) {
                    if trial.cost < current.cost {
                        accepted = Some(trial);
                        damping = (damping / 3.0).max(MIN_DAMPING);
                        break;
                    }
                }
            }
            damping *= 4.0;
        }
        let Some(trial) = accepted else {
            break;
        };
        let decrease = (current.cost - trial.cost) / current.cost;
        small_steps = if decrease < RELATIVE_DECREASE {
            small_steps + 1
        } else {
            0
        };
        current = trial;
        if small_steps >= 2 {
            break;
        }
    }
    Ok(current)
}

/// The fit at (θ + δ_θ, E + δ_E), E's rows rescaled to unit norm (D E is unchanged by D S,
/// S⁻¹ E: the reduced cost does not see the scale), the roots clamped to `bounds`; None when
/// the least squares break down.
fn trial_fit(
    data: &Weighted<'_>,
    degree: usize,
    current: &LagFit,
    step: &[f64],
    bounds: (f64, f64),
) -> Option<LagFit> {
    let n_lag = current.roots.len();
    let logs: Vec<f64> = current
        .roots
        .iter()
        .zip(step)
        .map(|(b, t)| b.ln() + t)
        .collect();
    let roots: Vec<f64> = clamped(logs, bounds).into_iter().map(f64::exp).collect();
    if !roots.iter().all(|b| b.is_finite() && *b > 0.0) {
        return None;
    }
    let mut e = Mat::from_fn(n_lag, data.n_u, |j, l| {
        current.e[(j, l)] + step[n_lag + j * data.n_u + l]
    });
    for j in 0..n_lag {
        let norm = e.row(j).norm_l2();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        for l in 0..data.n_u {
            e[(j, l)] /= norm;
        }
    }
    let fit = project(data, degree, roots, e).ok()?;
    fit.cost.is_finite().then_some(fit)
}

/// Φ(θ, E) of one output row of Q: rows (k, input l, re/im), columns the n_u·(degree + 1)
/// polynomial coefficients, then one per lag (wₖ pₖ/(pₖ + bⱼ) eⱼₗ). Every output row shares
/// it; the right-hand sides are the outputs.
fn design(data: &Weighted<'_>, degree: usize, roots: &[f64], e: &Mat<f64>) -> Mat<f64> {
    let n_u = data.n_u;
    let n_poly = n_u * (degree + 1);
    let mut a = Mat::<f64>::zeros(data.real_equations() * n_u, n_poly + roots.len());
    for (k, (&p, &w)) in data.p.iter().zip(&data.weights).enumerate() {
        for l in 0..n_u {
            let row = 2 * (k * n_u + l);
            for (c, x) in powers(p, degree).enumerate() {
                set(&mut a, row, c * n_u + l, w * x);
            }
            for (j, &b) in roots.iter().enumerate() {
                set(&mut a, row, n_poly + j, w * lag(p, b) * e[(j, l)]);
            }
        }
    }
    a
}

/// The weighted data in the rows of `design`, one column per output.
fn targets(data: &Weighted<'_>) -> Mat<f64> {
    let (n_y, n_u) = (data.n_y, data.n_u);
    let mut y = Mat::<f64>::zeros(data.real_equations() * n_u, n_y);
    for (k, &w) in data.weights.iter().enumerate() {
        for l in 0..n_u {
            for i in 0..n_y {
                set(&mut y, 2 * (k * n_u + l), i, w * data.values[k][(i, l)]);
            }
        }
    }
    y
}

/// (A, D) by least squares for fixed roots and E: the variable-projection step.
pub(crate) fn project(
    data: &Weighted<'_>,
    degree: usize,
    roots: Vec<f64>,
    e: Mat<f64>,
) -> Result<LagFit, Error> {
    let (n_y, n_u) = (data.n_y, data.n_u);
    let n_poly = n_u * (degree + 1);
    let phi = design(data, degree, &roots, &e);
    let y = targets(data);
    let x = least_squares(phi.as_ref(), y.as_ref());
    if !all_finite(x.as_ref()) {
        return Err(Error::InvalidData(
            "the data do not determine the minimum-state coefficients (singular design)".into(),
        ));
    }
    let residual = &phi * &x - &y;
    let cost = residual.squared_norm_l2();
    let poly = (0..=degree)
        .map(|c| Mat::from_fn(n_y, n_u, |i, l| x[(c * n_u + l, i)]))
        .collect();
    let d = Mat::from_fn(n_y, roots.len(), |i, j| x[(n_poly + j, i)]);
    Ok(LagFit {
        roots,
        poly,
        d,
        e,
        cost,
    })
}

/// JᵀJ and Jᵀr of the reduced residual with respect to α = (θ₁..θₙ, E row by row), with
/// Kaufman's Jacobian. ∂Φ/∂αₘ has a single non-zero column, that of the lag j(m) αₘ belongs
/// to: its product with output i's solution is D_{i j(m)} uₘ, with uₘ that column's
/// derivative, so P⊥ is applied once per parameter, not once per parameter and output.
/// ∂/∂θⱼ of p/(p + bⱼ) is −p bⱼ/(p + bⱼ)²; ∂/∂eⱼₗ of column j is p/(p + bⱼ) on input l's rows.
fn reduced_normal_equations(
    data: &Weighted<'_>,
    fit: &LagFit,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let (n_y, n_u, n_lag) = (data.n_y, data.n_u, fit.roots.len());
    let degree = fit.poly.len() - 1;
    let phi = design(data, degree, &fit.roots, &fit.e);
    let rows = phi.nrows();
    let n_alpha = n_lag * (1 + n_u);
    let mut u = Mat::<f64>::zeros(rows, n_alpha);
    for (k, (&p, &w)) in data.p.iter().zip(&data.weights).enumerate() {
        for l in 0..n_u {
            let row = 2 * (k * n_u + l);
            for (j, &b) in fit.roots.iter().enumerate() {
                let slope = -p * b / ((p + b) * (p + b));
                set(&mut u, row, j, w * slope * fit.e[(j, l)]);
                set(&mut u, row, n_lag + j * n_u + l, w * lag(p, b));
            }
        }
    }
    let projected = &u - &phi * least_squares(phi.as_ref(), u.as_ref());
    if !all_finite(projected.as_ref()) {
        return Err(Error::InvalidData(
            "the data do not determine the minimum-state coefficients (singular design)".into(),
        ));
    }
    let lag_of = |m: usize| if m < n_lag { m } else { (m - n_lag) / n_u };
    // r for output i: Φ xᵢ − yᵢ
    let x = Mat::from_fn(phi.ncols(), n_y, |c, i| coefficient(fit, c, i, n_u));
    let residual = &phi * &x - targets(data);
    // J = [D_{1 j(m)} P⊥uₘ; …; D_{n_y j(m)} P⊥uₘ]: JᵀJ = (P⊥U)ᵀ(P⊥U) ∘ (DᵀD)_{j(m) j(m')}
    let gram = projected.transpose() * &projected;
    let dtd = fit.d.transpose() * &fit.d;
    let normal = Mat::from_fn(n_alpha, n_alpha, |m, q| {
        gram[(m, q)] * dtd[(lag_of(m), lag_of(q))]
    });
    // Jᵀr: Σᵢ D_{i j(m)} (P⊥uₘ)ᵀ rᵢ
    let pr = projected.transpose() * &residual;
    let gradient = Mat::from_fn(n_alpha, 1, |m, _| {
        (0..n_y).map(|i| fit.d[(i, lag_of(m))] * pr[(m, i)]).sum()
    });
    Ok((normal, gradient))
}

/// The least-squares unknown of `design`'s column c for output i.
fn coefficient(fit: &LagFit, c: usize, i: usize, n_u: usize) -> f64 {
    let n_poly = n_u * fit.poly.len();
    if c < n_poly {
        fit.poly[c / n_u][(i, c % n_u)]
    } else {
        fit.d[(i, c - n_poly)]
    }
}

/// Solves (JᵀJ + μ diag(scales)) δ = −Jᵀr; None when the damped matrix is not positive
/// definite to working precision (more damping will make it so).
fn damped_step(
    normal: &Mat<f64>,
    gradient: &Mat<f64>,
    scales: &[f64],
    floor: f64,
    damping: f64,
) -> Option<Vec<f64>> {
    let n = normal.nrows();
    let mut damped = Mat::from_fn(n, n, |i, k| {
        if i == k {
            normal[(i, k)] + damping * scales[i].max(floor)
        } else {
            normal[(i, k)]
        }
    });
    let mut step = gradient.clone();
    spd_solve_in_place(damped.as_mut(), step.as_mut())?;
    let step: Vec<f64> = (0..n).map(|i| -step[(i, 0)]).collect();
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// A complex equation as two real rows: row gets the real part, row + 1 the imaginary part.
fn set(m: &mut Mat<f64>, row: usize, col: usize, z: c64) {
    m[(row, col)] = z.re;
    m[(row + 1, col)] = z.im;
}
