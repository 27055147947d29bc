//! Karpel's minimum-state approximation Q(p) ≈ A0 + A1 p + A2 p² + D (pI − R)⁻¹ E p, one state
//! per lag (Karpel 1982, J. Aircraft 19(3); Tiffany & Adams 1988, NASA TP-2776).

use faer::{c64, Mat};

use crate::numerics::linalg::solve::least_squares;
use crate::numerics::models::pole_residue::{PoleResidue, RealTerm};
use crate::numerics::monitor::checkpoint;
use crate::numerics::realization::lag_optimization::{
    continue_optimization, optimize_lags, LagFit,
};
use crate::numerics::realization::lags::{
    check_degree, lag, polynomial_part, powers, resolve, Lags, Weighted,
};
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::realization::roger::{self, all_finite, RogerCoefficients};
use crate::numerics::{Error, Monitor};

#[derive(Debug, Clone, PartialEq)]
pub struct MinimumStateOptions {
    pub lags: Lags,
    /// 0, 1 or 2: the highest power of p in the polynomial part.
    pub polynomial_degree: usize,
    /// Move the lag roots to lower the weighted cost: variable projection on (ln bⱼ, E) from
    /// several starts (`lag_optimization`).
    pub optimize_lags: bool,
    /// With `optimize_lags`: the best start continued to convergence (at most
    /// POLISH_ITERATIONS steps). The `states` stages leave that to the joint pole refinement
    /// that follows their minimum-state start.
    pub polish_lags: bool,
}

/// Alternating least squares stops once a sweep lowers the weighted cost by less than this
/// fraction: each sweep is exact in its half of the unknowns, so the cost never rises, and
/// 1e-10 is where further sweeps change the fit only in digits the data do not carry.
const ALS_TOLERANCE: f64 = 1e-10;
/// ALS converges linearly and can crawl along a flat valley; past this many sweeps the fit is
/// returned as it stands (the best so far, since no sweep raises the cost).
const ALS_MAX_SWEEPS: usize = 200;
/// Roots are kept between the smallest positive frequency and this multiple of the largest:
/// outside the sampled band p/(p+b) is indistinguishable from 1 or p/b, already in the
/// polynomial part, and a state would be spent on nothing.
const LAG_CEILING: f64 = 10.0;
/// Steps of the lag optimization from each start: enough to tell the starts' basins apart,
/// few enough that every start stays cheap. Measured on the 12-frequency 4 × 4 strip wing,
/// each start run to 2 000 steps: at 16 lags the three starts keep their order (costs after
/// 150 steps 1.7e-5, 3.6e-5, 1.05e-4; after 2 000, 1.1e-5, 2.8e-5, 5.9e-5); at 8 lags all
/// three end within 0.2 % of each other (2.324e-4 to 2.328e-4).
const RACE_ITERATIONS: usize = 150;
/// Steps at most for the best start afterwards. Where roots coalesce (a residue of rank two
/// or three at one pole, which sparse wing data ask for) the reduced cost has curved valleys
/// that Levenberg–Marquardt follows slowly: measured on the 12-frequency 4 × 4 strip wing,
/// 16 lags converge in 600–2 000 steps, the cost falling from 1.7e-5 to 1.1e-5 after the race.
const POLISH_ITERATIONS: usize = 2_000;

/// Karpel's minimum-state approximation of the data, as a pole–residue model with one state
/// per lag.
pub fn minimum_state(
    fit: &FitSet<'_>,
    options: &MinimumStateOptions,
    monitor: &dyn Monitor,
) -> Result<PoleResidue, Error> {
    Ok(to_pole_residue(&minimum_state_fit(fit, options, monitor)?))
}

/// The minimum-state fit itself (roots, A0..A_degree, D, E): what `minimum_state` returns in
/// pole–residue form, and what the common-pole parametric model shares over Mach.
pub(crate) fn minimum_state_fit(
    fit: &FitSet<'_>,
    options: &MinimumStateOptions,
    monitor: &dyn Monitor,
) -> Result<LagFit, Error> {
    let degree = options.polynomial_degree;
    check_degree(degree)?;
    let data = Weighted::new(fit)?;
    let roots = resolve(&options.lags, fit.omegas)?;
    let model = if options.optimize_lags {
        let starts = match options.lags {
            Lags::Count(n) => lag_starts(roots, n, fit.omegas),
            Lags::Roots(_) => vec![roots],
        };
        let (best, bounds) = best_of_starts(&data, degree, starts, monitor)?;
        if options.polish_lags {
            continue_optimization(&data, best, bounds, POLISH_ITERATIONS, monitor)?
        } else {
            best
        }
    } else {
        let start = roger::fit_coefficients(&data, &roots, degree)?;
        let e = initial_e(&start)?;
        alternate(&data, roots, degree, e, monitor, (0.0, 1.0))?
    };
    Ok(model)
}

/// The starting lag sets of an optimization of `n` lags: Karpel & Strul's quadratic spacing
/// (`default_roots`, dense at low frequency), and two geometric spacings, which put as many
/// lags in each decade: from the lowest informative frequency (`lowest_root`) to the largest
/// sampled one, and to twice it (Karpel & Strul's highest root is near 1.7 times the largest
/// frequency: a lag above the band still shapes its upper end). Distinct starts reach distinct
/// minima of the reduced cost on sparse data; each costs RACE_ITERATIONS small solves at most.
fn lag_starts(default_roots: Vec<f64>, n: usize, omegas: &[f64]) -> Vec<Vec<f64>> {
    let top = omegas.iter().copied().fold(0.0, f64::max);
    let low = lowest_root(omegas, top);
    let geometric = |high: f64| -> Vec<f64> {
        if n == 1 {
            return vec![(low * high).sqrt()];
        }
        (0..n)
            .map(|j| low * (high / low).powf(j as f64 / (n - 1) as f64))
            .collect()
    };
    vec![default_roots, geometric(top), geometric(2.0 * top)]
}

/// The lowest root of a geometric start: the smallest positive sampled frequency, kept within
/// [top/100, top/10]. Below a hundredth of the band's top a root's lag function is within 1 %
/// of one at every sample but the lowest few (a quasi-static point such as k = 1e-4 would
/// otherwise put half the lags where the data have one sample); above a tenth the start
/// would leave the lower decade without a lag.
fn lowest_root(omegas: &[f64], top: f64) -> f64 {
    omegas
        .iter()
        .copied()
        .filter(|w| *w > 0.0)
        .fold(top, f64::min)
        .clamp(top / 100.0, top / 10.0)
}

/// The variable-projection optimum (`lag_optimization`, RACE_ITERATIONS steps) from each
/// start, E started at the dominant directions of Roger's fit at the same roots; the lowest
/// cost wins, returned with the root bounds it was optimized within. A start whose Roger fit
/// fails is skipped, unless it is the only one.
fn best_of_starts(
    data: &Weighted<'_>,
    degree: usize,
    starts: Vec<Vec<f64>>,
    monitor: &dyn Monitor,
) -> Result<(LagFit, (f64, f64)), Error> {
    let count = starts.len();
    let mut best: Option<(LagFit, (f64, f64))> = None;
    let mut failure = None;
    for (n, roots) in starts.into_iter().enumerate() {
        checkpoint(monitor, n as f64 / count as f64)?;
        let optimized = roger::fit_coefficients(data, &roots, degree)
            .and_then(|start| initial_e(&start))
            .and_then(|e| {
                let bounds = root_bounds(data, &roots);
                optimize_lags(data, degree, roots, e, bounds, RACE_ITERATIONS, monitor)
                    .map(|fit| (fit, bounds))
            });
        match optimized {
            Ok(fit) if best.as_ref().is_none_or(|b| fit.0.cost < b.0.cost) => best = Some(fit),
            Ok(_) => {}
            Err(Error::Cancelled) => return Err(Error::Cancelled),
            Err(e) => failure = Some(e),
        }
    }
    best.ok_or(failure.unwrap_or(Error::NoConvergence("minimum-state lag optimization")))
}

type Fit = LagFit;

/// E's row j: the dominant right singular vector of Roger's coefficient Aⱼ₊₂ for the same lag.
/// Minimum-state constrains each lag's coefficient to rank one, dⱼeⱼᵀ; Roger's unconstrained
/// coefficient is its best estimate, and its best rank-one factor starts ALS at the exact
/// answer whenever the data are a minimum-state model, and near it when they almost are. A
/// zero Aⱼ₊₂ still yields a unit vector, so no row of E starts at zero.
fn initial_e(start: &RogerCoefficients) -> Result<Mat<f64>, Error> {
    let n_u = start.poly[0].ncols();
    let mut e = Mat::<f64>::zeros(start.lags.len(), n_u);
    for (j, a) in start.lags.iter().enumerate() {
        let svd = a
            .svd()
            .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
        for l in 0..n_u {
            e[(j, l)] = svd.V()[(l, 0)];
        }
    }
    Ok(e)
}

/// Alternating least squares from E: (A, D) with E fixed, then (A, E) with D fixed, until the
/// cost stalls. Progress runs over `span`.
pub(crate) fn alternate(
    data: &Weighted<'_>,
    roots: Vec<f64>,
    degree: usize,
    mut e: Mat<f64>,
    monitor: &dyn Monitor,
    span: (f64, f64),
) -> Result<Fit, Error> {
    let mut best: Option<Fit> = None;
    for sweep in 0..ALS_MAX_SWEEPS {
        let fraction = sweep as f64 / ALS_MAX_SWEEPS as f64;
        checkpoint(monitor, span.0 + (span.1 - span.0) * fraction)?;
        let (_, mut d) = solve_with_e(data, &roots, degree, &e)?;
        let (poly, new_e) = solve_with_d(data, &roots, degree, &d)?;
        e = new_e;
        normalize(&mut d, &mut e);
        let cost = weighted_cost(data, &roots, &poly, &d, &e);
        let previous = best.as_ref().map_or(f64::INFINITY, |b| b.cost);
        let stalled =
            previous.is_finite() && previous - cost <= ALS_TOLERANCE * previous || cost == 0.0;
        best = Some(Fit {
            roots: roots.clone(),
            poly,
            d,
            e: e.clone(),
            cost,
        });
        if stalled {
            break;
        }
    }
    best.ok_or(Error::NoConvergence(
        "minimum-state alternating least squares",
    ))
}

/// D E is unchanged by D → D S, E → S⁻¹E for diagonal S: scale E's rows to unit norm so the
/// factors stay of comparable size over many sweeps.
fn normalize(d: &mut Mat<f64>, e: &mut Mat<f64>) {
    for j in 0..e.nrows() {
        let norm = e.row(j).norm_l2();
        if norm > 0.0 && norm.is_finite() {
            for l in 0..e.ncols() {
                e[(j, l)] /= norm;
            }
            for i in 0..d.nrows() {
                d[(i, j)] *= norm;
            }
        }
    }
}

/// With E fixed, output row i of Q is linear in row i of A0..A_degree and of D, and the
/// equations of every row share one design: rows (k, input l, re/im), columns the n_u·(degree+1)
/// polynomial coefficients then the lags; one right-hand side per output.
fn solve_with_e(
    data: &Weighted<'_>,
    roots: &[f64],
    degree: usize,
    e: &Mat<f64>,
) -> Result<(Vec<Mat<f64>>, Mat<f64>), Error> {
    let (n_y, n_u, n_lag) = (data.n_y, data.n_u, roots.len());
    let n_poly = n_u * (degree + 1);
    let rows = data.real_equations() * n_u;
    let mut a = Mat::<f64>::zeros(rows, n_poly + n_lag);
    let mut b = Mat::<f64>::zeros(rows, n_y);
    for (k, (&p, &w)) in data.p.iter().zip(&data.weights).enumerate() {
        for l in 0..n_u {
            let row = 2 * (k * n_u + l);
            for (c, x) in powers(p, degree).enumerate() {
                set(&mut a, row, c * n_u + l, w * x);
            }
            for (j, &r) in roots.iter().enumerate() {
                set(&mut a, row, n_poly + j, w * lag(p, r) * e[(j, l)]);
            }
            for i in 0..n_y {
                set(&mut b, row, i, w * data.values[k][(i, l)]);
            }
        }
    }
    let x = solve(a, b)?;
    let poly = (0..=degree)
        .map(|c| Mat::from_fn(n_y, n_u, |i, l| x[(c * n_u + l, i)]))
        .collect();
    let d = Mat::from_fn(n_y, n_lag, |i, j| x[(n_poly + j, i)]);
    Ok((poly, d))
}

/// With D fixed, input column l is linear in column l of A0..A_degree and of E: the transposed
/// counterpart of `solve_with_e`, rows (k, output i, re/im), one right-hand side per input.
fn solve_with_d(
    data: &Weighted<'_>,
    roots: &[f64],
    degree: usize,
    d: &Mat<f64>,
) -> Result<(Vec<Mat<f64>>, Mat<f64>), Error> {
    let (n_y, n_u, n_lag) = (data.n_y, data.n_u, roots.len());
    let n_poly = n_y * (degree + 1);
    let rows = data.real_equations() * n_y;
    let mut a = Mat::<f64>::zeros(rows, n_poly + n_lag);
    let mut b = Mat::<f64>::zeros(rows, n_u);
    for (k, (&p, &w)) in data.p.iter().zip(&data.weights).enumerate() {
        for i in 0..n_y {
            let row = 2 * (k * n_y + i);
            for (c, x) in powers(p, degree).enumerate() {
                set(&mut a, row, c * n_y + i, w * x);
            }
            for (j, &r) in roots.iter().enumerate() {
                set(&mut a, row, n_poly + j, w * lag(p, r) * d[(i, j)]);
            }
            for l in 0..n_u {
                set(&mut b, row, l, w * data.values[k][(i, l)]);
            }
        }
    }
    let x = solve(a, b)?;
    let poly = (0..=degree)
        .map(|c| Mat::from_fn(n_y, n_u, |i, l| x[(c * n_y + i, l)]))
        .collect();
    let e = Mat::from_fn(n_lag, n_u, |j, l| x[(n_poly + j, l)]);
    Ok((poly, e))
}

/// A complex equation as two real rows: row gets the real part, row + 1 the imaginary part.
fn set(m: &mut Mat<f64>, row: usize, col: usize, z: c64) {
    m[(row, col)] = z.re;
    m[(row + 1, col)] = z.im;
}

fn solve(a: Mat<f64>, b: Mat<f64>) -> Result<Mat<f64>, Error> {
    let x = least_squares(a.as_ref(), b.as_ref());
    if all_finite(x.as_ref()) {
        Ok(x)
    } else {
        Err(Error::InvalidData(
            "the data do not determine the minimum-state coefficients (singular design)".into(),
        ))
    }
}

/// Q̂(iωₖ) of the minimum-state form.
fn response(p: c64, roots: &[f64], poly: &[Mat<f64>], d: &Mat<f64>, e: &Mat<f64>) -> Mat<c64> {
    let (n_y, n_u) = (d.nrows(), e.ncols());
    let lags: Vec<c64> = roots.iter().map(|&b| lag(p, b)).collect();
    Mat::from_fn(n_y, n_u, |i, l| {
        let polynomial: c64 = powers(p, poly.len() - 1)
            .zip(poly)
            .map(|(x, a)| x * a[(i, l)])
            .sum();
        let lagged: c64 = lags
            .iter()
            .enumerate()
            .map(|(j, &g)| g * (d[(i, j)] * e[(j, l)]))
            .sum();
        polynomial + lagged
    })
}

fn weighted_cost(
    data: &Weighted<'_>,
    roots: &[f64],
    poly: &[Mat<f64>],
    d: &Mat<f64>,
    e: &Mat<f64>,
) -> f64 {
    data.p
        .iter()
        .zip(data.values)
        .zip(&data.weights)
        .map(|((&p, h), &w)| (w * (response(p, roots, poly, d, e) - h).norm_l2()).powi(2))
        .sum()
}

/// [smallest positive frequency, LAG_CEILING · largest], widened to hold the starting roots.
fn root_bounds(data: &Weighted<'_>, roots: &[f64]) -> (f64, f64) {
    let positive = data.p.iter().map(|p| p.im).filter(|&w| w > 0.0);
    let low = positive.clone().fold(f64::INFINITY, f64::min);
    let high = LAG_CEILING * positive.fold(0.0, f64::max);
    let (lo_root, hi_root) = roots
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    (low.min(lo_root), high.max(hi_root))
}

/// D(pI − R)⁻¹E p = D E − Σⱼ bⱼ dⱼ eⱼᵀ/(p + bⱼ): D0 gains D E, each lag a real pole −bⱼ with
/// the one-state factors c = −bⱼ dⱼ, b = eⱼᵀ.
pub(crate) fn to_pole_residue(fit: &Fit) -> PoleResidue {
    let (n_y, n_u) = (fit.d.nrows(), fit.e.ncols());
    let [mut d0, d1, d2] = polynomial_part(&fit.poly, n_y, n_u);
    d0 += &fit.d * &fit.e;
    let real_terms = fit
        .roots
        .iter()
        .enumerate()
        .map(|(j, &b)| RealTerm {
            pole: -b,
            c: Mat::from_fn(n_y, 1, |i, _| -b * fit.d[(i, j)]),
            b: Mat::from_fn(1, n_u, |_, l| fit.e[(j, l)]),
        })
        .collect();
    PoleResidue {
        real_terms,
        pair_terms: Vec::new(),
        d0,
        d1,
        d2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::models::evaluate::Evaluator;
    use crate::numerics::models::metrics::relative_errors;
    use crate::numerics::realization::roger::tests::{
        fit_and_leave_one_out, ha145a, random_matrix,
    };
    use crate::numerics::NoMonitor;

    /// Exact minimum-state data, 3 × 2, lags `roots`, from a fixed seed.
    fn exact_data(roots: &[f64], omegas: &[f64]) -> Vec<Mat<c64>> {
        let mut rng = Rng::new(11);
        let poly: Vec<Mat<f64>> = (0..3).map(|_| random_matrix(&mut rng, 3, 2)).collect();
        let d = random_matrix(&mut rng, 3, roots.len());
        let e = random_matrix(&mut rng, roots.len(), 2);
        omegas
            .iter()
            .map(|&w| {
                let p = c64::new(0.0, w);
                Mat::from_fn(3, 2, |i, l| {
                    let lagged: c64 = (0..roots.len())
                        .map(|j| p / (p + roots[j]) * (d[(i, j)] * e[(j, l)]))
                        .sum();
                    poly[0][(i, l)] + p * poly[1][(i, l)] + p * p * poly[2][(i, l)] + lagged
                })
            })
            .collect()
    }

    fn worst_error(model: &PoleResidue, omegas: &[f64], values: &[Mat<c64>]) -> f64 {
        let response = Evaluator::from_pole_residue(model)
            .eval_imaginary_axis(omegas)
            .unwrap();
        relative_errors(values, &response)
            .unwrap()
            .into_iter()
            .fold(0.0, f64::max)
    }

    #[test]
    fn reproduces_an_exact_minimum_state_model() {
        let roots = [0.15, 0.5, 1.2, 2.5];
        let omegas: Vec<f64> = (0..30).map(|k| 0.1 * k as f64).collect();
        let values = exact_data(&roots, &omegas);
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let options = MinimumStateOptions {
            lags: Lags::Roots(roots.to_vec()),
            polynomial_degree: 2,
            optimize_lags: false,
            polish_lags: true,
        };
        let model = minimum_state(&fit, &options, &NoMonitor).unwrap();
        assert_eq!(model.order(), 4);
        let worst = worst_error(&model, &omegas, &values);
        assert!(worst < 1e-8, "worst relative error {worst}");
    }

    /// From roots 30–50 % off, lag optimization finds the generating ones.
    #[test]
    fn lag_optimization_finds_the_generating_roots() {
        let roots = [0.2, 0.7, 1.8];
        let omegas: Vec<f64> = (0..30).map(|k| 0.1 * k as f64).collect();
        let values = exact_data(&roots, &omegas);
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let options = |optimize_lags| MinimumStateOptions {
            lags: Lags::Roots(vec![0.3, 0.45, 2.5]),
            polynomial_degree: 2,
            optimize_lags,
            polish_lags: true,
        };
        let fixed = minimum_state(&fit, &options(false), &NoMonitor).unwrap();
        let moved = minimum_state(&fit, &options(true), &NoMonitor).unwrap();
        let (before, after) = (
            worst_error(&fixed, &omegas, &values),
            worst_error(&moved, &omegas, &values),
        );
        println!("lag optimization on exact data: {before:.3e} -> {after:.3e}");
        let mut found: Vec<f64> = moved.real_terms.iter().map(|t| -t.pole).collect();
        found.sort_by(f64::total_cmp);
        println!("roots {found:?}");
        assert!(after < 1e-6 && after < before, "{before} -> {after}");
        for (f, r) in found.iter().zip(roots) {
            assert!((f - r).abs() < 1e-4 * r, "{found:?}");
        }
    }

    #[test]
    fn errors_name_the_lags_or_the_data() {
        let omegas: Vec<f64> = (0..4).map(|k| 0.5 * k as f64).collect();
        let values = exact_data(&[0.5], &omegas);
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let with = |lags| MinimumStateOptions {
            lags,
            polynomial_degree: 2,
            optimize_lags: false,
            polish_lags: true,
        };
        for lags in [
            Lags::Count(0),
            Lags::Roots(vec![-1.0]),
            Lags::Roots(vec![1.0, 1.0]),
        ] {
            match minimum_state(&fit, &with(lags), &NoMonitor) {
                Err(Error::InvalidOption { option, .. }) => assert_eq!(option, "lags"),
                other => panic!("{other:?}"),
            }
        }
        // 4 frequencies, 8 real equations per entry; degree 2 with 6 lags has 9 unknowns
        assert!(matches!(
            minimum_state(&fit, &with(Lags::Count(6)), &NoMonitor),
            Err(Error::InvalidData(_))
        ));
    }

    /// Issue 8's figures on real doublet-lattice data (printed with --nocapture), and the time
    /// of one fit on all 21 frequencies.
    #[test]
    fn ha145a_leave_one_out() {
        let (omegas, values) = ha145a();
        let mut figures = Vec::new();
        for optimize_lags in [false, true] {
            for n in [2, 4, 8] {
                let options = MinimumStateOptions {
                    lags: Lags::Count(n),
                    polynomial_degree: 2,
                    optimize_lags,
                    polish_lags: true,
                };
                let method = |f: &FitSet<'_>| minimum_state(f, &options, &NoMonitor);
                let clock = std::time::Instant::now();
                method(&FitSet {
                    omegas: &omegas,
                    values: &values,
                })
                .unwrap();
                let once = clock.elapsed();
                let (fit, loo, order) = fit_and_leave_one_out(&omegas, &values, &method);
                println!(
                    "minimum-state, {n} lags, optimized {optimize_lags}, {order} states: \
                     fit {fit:.3e}, leave-one-out {loo:.3e}, one fit {once:?}"
                );
                assert_eq!(order, n);
                figures.push((n, optimize_lags, loo));
            }
        }
        // With fixed default lags minimum-state equals Roger here (the 2-D circulatory lag is
        // of rank one), near 7e-2; with optimized lags the data README reports about 5e-3.
        for (n, optimized, loo) in figures {
            if n == 4 && optimized {
                assert!(
                    loo < 2e-2,
                    "minimum-state 4 optimized lags leave-one-out {loo}"
                );
            } else if n == 4 {
                assert!(loo < 0.2, "minimum-state 4 lags leave-one-out {loo}");
            }
        }
    }
}
