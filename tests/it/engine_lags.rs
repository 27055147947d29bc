//! Issue 21 item 5: the lag roots of Karpel's minimum-state fit, and `states`, against a plain
//! Nelder–Mead on log b computed here (its own alternating least squares), on a sparse 4 × 4
//! wing (12 reduced frequencies, examples/common/wing.rs).

use crate::engine_minimal_states::wing;

use crate::support::*;
use faer::linalg::solvers::SolveLstsq;
use faer::{c64, Mat};
use serde_json::{json, Value};

use aerorom::contract::dataset::{parse_dataset, DatasetLimits};
use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::models::scaling::Scaling;
use aerorom::numerics::NoMonitor;

// ---------------------------------------------------------------------------------------------
// the data

/// The 4 × 4 strip wing at the DLM frequencies, from the section matrix of the second Mach
/// value of possio_check.json: (reduced frequencies, complex matrices), in the units every
/// realization fits in (`models::scaling`: row and column factors that bring the entries'
/// sizes to one, which leave such data unchanged), so that the baseline here and the service
/// minimize the same cost.
fn wing_4x4() -> (Vec<f64>, Vec<Mat<c64>>) {
    let (freqs, values) = wing_4x4_raw();
    let units = Scaling::of(&values);
    (freqs, values.iter().map(|h| units.normalize(h)).collect())
}

fn wing_4x4_raw() -> (Vec<f64>, Vec<Mat<c64>>) {
    let check = read_data("possio_check.json");
    let all = frequencies(&check);
    let section = samples(&check, 1);
    let picked = wing::nearest_indices(&all, &wing::DLM_REDUCED_FREQUENCIES);
    let matrices: Vec<Mat<c64>> = picked
        .iter()
        .map(|&k| {
            let h = &section[k];
            Mat::from_fn(h.len(), h[0].len(), |i, j| c64::new(h[i][j].re, h[i][j].im))
        })
        .collect();
    let freqs = picked.iter().map(|&k| all[k]).collect();
    (freqs, wing::strip_wing(&matrices, 4))
}

fn dataset_of(freqs: &[f64], values: &[Mat<c64>]) -> Value {
    let values: Vec<Vec<Vec<C>>> = values
        .iter()
        .map(|q| {
            (0..q.nrows())
                .map(|i| {
                    (0..q.ncols())
                        .map(|j| C::new(q[(i, j)].re, q[(i, j)].im))
                        .collect()
                })
                .collect()
        })
        .collect();
    let mut body = dataset_body("reduced", freqs, &values);
    body["name"] = json!("strip wing 4×4");
    body
}

/// The ODE state space of `dataset` realized with `options`.
fn realize(dataset: &Value, options: &Value) -> Value {
    let text = serde_json::to_vec(dataset).expect("JSON");
    let dataset = parse_dataset(&text, DatasetLimits::default()).expect("dataset");
    let options = parse_realize_options(Some(options)).expect("valid options");
    run_realize(&dataset, &options, &NoMonitor)
        .expect("realization succeeds")
        .instantiate(None, Some("ode"))
        .expect("instance")
        .state_space_with_quality_json(None)
}

// ---------------------------------------------------------------------------------------------
// the baseline: Karpel's minimum-state fit Q(p) ≈ A0 + A1 p + A2 p² + Σⱼ dⱼ eⱼᵀ p/(p + bⱼ) by
// alternating least squares at fixed lags, and a plain Nelder–Mead on θ = ln b around it

/// Alternating least-squares rounds per lag set, as in the baseline.
const ALS_ROUNDS: usize = 20;
/// Nelder–Mead iterations, as in the baseline.
const NM_ITERATIONS: usize = 150;

struct MinimumState {
    poly: [Mat<f64>; 3],
    d: Mat<f64>,
    e: Mat<f64>,
}

impl MinimumState {
    fn at(&self, k: f64, lags: &[f64]) -> Mat<c64> {
        let p = c64::new(0.0, k);
        let (n_y, n_u) = (self.d.nrows(), self.e.ncols());
        Mat::from_fn(n_y, n_u, |i, l| {
            let mut v = c64::new(self.poly[0][(i, l)], 0.0)
                + p * self.poly[1][(i, l)]
                + p * p * self.poly[2][(i, l)];
            for (j, &b) in lags.iter().enumerate() {
                v += p / (p + b) * (self.d[(i, j)] * self.e[(j, l)]);
            }
            v
        })
    }
}

/// min ‖A x − B‖ column by column, A's columns scaled to unit norm first (the lag columns of
/// close roots differ by little).
fn lstsq(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let scale: Vec<f64> = (0..a.ncols())
        .map(|j| 1.0 / a.col(j).norm_l2().max(f64::MIN_POSITIVE))
        .collect();
    let scaled = Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] * scale[j]);
    let x = scaled.col_piv_qr().solve_lstsq(b);
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] * scale[i])
}

fn put(m: &mut Mat<f64>, row: usize, col: usize, z: c64) {
    m[(row, col)] = z.re;
    m[(row + 1, col)] = z.im;
}

/// Karpel's fit at the lags `lags`: E from the dominant right singular vectors of Roger's
/// coefficients at the same lags, then ALS_ROUNDS rounds of (A, D | E) and (A, E | D). Weights
/// 1/‖Hₖ‖_F, so that least squares minimizes the relative errors.
fn karpel(freqs: &[f64], values: &[Mat<c64>], lags: &[f64]) -> MinimumState {
    let (n_y, n_u, n) = (values[0].nrows(), values[0].ncols(), lags.len());
    let weights: Vec<f64> = values.iter().map(|h| 1.0 / h.norm_l2()).collect();
    let basis = |k: usize| -> Vec<c64> {
        let p = c64::new(0.0, freqs[k]);
        let mut f = vec![c64::new(1.0, 0.0), p, p * p];
        f.extend(lags.iter().map(|&b| p / (p + b)));
        f.into_iter().map(|z| z * weights[k]).collect()
    };
    // Roger: every entry on the same 3 + n functions
    let rows = 2 * freqs.len();
    let mut a = Mat::<f64>::zeros(rows, 3 + n);
    let mut b = Mat::<f64>::zeros(rows, n_y * n_u);
    for k in 0..freqs.len() {
        for (c, z) in basis(k).into_iter().enumerate() {
            put(&mut a, 2 * k, c, z);
        }
        for i in 0..n_y {
            for l in 0..n_u {
                put(&mut b, 2 * k, i * n_u + l, values[k][(i, l)] * weights[k]);
            }
        }
    }
    let roger = lstsq(&a, &b);
    let mut e = Mat::<f64>::zeros(n, n_u);
    for j in 0..n {
        let aj = Mat::from_fn(n_y, n_u, |i, l| roger[(3 + j, i * n_u + l)]);
        let svd = aj.svd().expect("svd");
        for l in 0..n_u {
            e[(j, l)] = svd.V()[(l, 0)];
        }
    }
    let mut fit = MinimumState {
        poly: [
            Mat::zeros(n_y, n_u),
            Mat::zeros(n_y, n_u),
            Mat::zeros(n_y, n_u),
        ],
        d: Mat::zeros(n_y, n),
        e,
    };
    for _ in 0..ALS_ROUNDS {
        // (A, D) given E: rows (k, l), one right-hand side per output
        let mut a = Mat::<f64>::zeros(2 * freqs.len() * n_u, 3 * n_u + n);
        let mut b = Mat::<f64>::zeros(2 * freqs.len() * n_u, n_y);
        for k in 0..freqs.len() {
            let f = basis(k);
            for l in 0..n_u {
                let row = 2 * (k * n_u + l);
                for (c, &fc) in f.iter().enumerate().take(3) {
                    put(&mut a, row, c * n_u + l, fc);
                }
                for j in 0..n {
                    put(&mut a, row, 3 * n_u + j, f[3 + j] * fit.e[(j, l)]);
                }
                for i in 0..n_y {
                    put(&mut b, row, i, values[k][(i, l)] * weights[k]);
                }
            }
        }
        let x = lstsq(&a, &b);
        fit.d = Mat::from_fn(n_y, n, |i, j| x[(3 * n_u + j, i)]);
        // (A, E) given D: rows (k, i), one right-hand side per input
        let mut a = Mat::<f64>::zeros(2 * freqs.len() * n_y, 3 * n_y + n);
        let mut b = Mat::<f64>::zeros(2 * freqs.len() * n_y, n_u);
        for k in 0..freqs.len() {
            let f = basis(k);
            for i in 0..n_y {
                let row = 2 * (k * n_y + i);
                for (c, &fc) in f.iter().enumerate().take(3) {
                    put(&mut a, row, c * n_y + i, fc);
                }
                for j in 0..n {
                    put(&mut a, row, 3 * n_y + j, f[3 + j] * fit.d[(i, j)]);
                }
                for l in 0..n_u {
                    put(&mut b, row, l, values[k][(i, l)] * weights[k]);
                }
            }
        }
        let x = lstsq(&a, &b);
        fit.e = Mat::from_fn(n, n_u, |j, l| x[(3 * n_y + j, l)]);
        for c in 0..3 {
            fit.poly[c] = Mat::from_fn(n_y, n_u, |i, l| x[(c * n_y + i, l)]);
        }
    }
    fit
}

fn relative_error(model: &Mat<c64>, data: &Mat<c64>) -> f64 {
    (model - data).norm_l2() / data.norm_l2()
}

/// Σₖ ‖Q̂(ikₖ) − Hₖ‖²_F / ‖Hₖ‖²_F of Karpel's fit at the lags e^θ: the Nelder–Mead objective.
fn cost(freqs: &[f64], values: &[Mat<c64>], theta: &[f64]) -> f64 {
    let lags: Vec<f64> = theta.iter().map(|t| t.exp()).collect();
    let fit = karpel(freqs, values, &lags);
    let total: f64 = freqs
        .iter()
        .zip(values)
        .map(|(&k, h)| relative_error(&fit.at(k, &lags), h).powi(2))
        .sum();
    if total.is_finite() {
        total
    } else {
        f64::INFINITY
    }
}

/// Plain Nelder–Mead (reflection 1, expansion 2, contraction ½, shrink ½) from x0 with a
/// simplex of steps `step` along each axis, for `iterations` iterations.
fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, x0: &[f64], step: f64, iterations: usize) -> Vec<f64> {
    let n = x0.len();
    let mut simplex: Vec<(f64, Vec<f64>)> = (0..=n)
        .map(|i| {
            let mut x = x0.to_vec();
            if i > 0 {
                x[i - 1] += step;
            }
            (f(&x), x)
        })
        .collect();
    let along = |c: &[f64], w: &[f64], t: f64| -> Vec<f64> {
        c.iter().zip(w).map(|(c, w)| c + t * (w - c)).collect()
    };
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.0.total_cmp(&b.0));
        let worst = simplex[n].clone();
        let centroid: Vec<f64> = (0..n)
            .map(|d| simplex[..n].iter().map(|(_, x)| x[d]).sum::<f64>() / n as f64)
            .collect();
        let reflected = along(&centroid, &worst.1, -1.0);
        let fr = f(&reflected);
        if fr < simplex[0].0 {
            let expanded = along(&centroid, &worst.1, -2.0);
            let fe = f(&expanded);
            simplex[n] = if fe < fr {
                (fe, expanded)
            } else {
                (fr, reflected)
            };
        } else if fr < simplex[n - 1].0 {
            simplex[n] = (fr, reflected);
        } else {
            let (target, ft) = if fr < worst.0 {
                (reflected, fr)
            } else {
                (worst.1.clone(), worst.0)
            };
            let contracted = along(&centroid, &target, 0.5);
            let fc = f(&contracted);
            if fc < ft {
                simplex[n] = (fc, contracted);
            } else {
                let best = simplex[0].1.clone();
                for v in simplex.iter_mut().skip(1) {
                    let x = along(&best, &v.1, 0.5);
                    *v = (f(&x), x);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.0.total_cmp(&b.0));
    simplex.swap_remove(0).1
}

/// Karpel & Strul's starting roots bⱼ = 1.7 k_max (j/(n+1))²: the ones the baseline starts from.
fn karpel_strul(n: usize, k_max: f64) -> Vec<f64> {
    (1..=n)
        .map(|j| 1.7 * k_max * (j as f64 / (n + 1) as f64).powi(2))
        .collect()
}

/// The figures of a lag set, computed here: the worst relative error at the data of
/// Karpel's fit at those lags, and the worst at each interior frequency of the fit without it
/// (the lags kept, D, E and A refitted).
fn fit_and_held_out_with_lags(freqs: &[f64], values: &[Mat<c64>], lags: &[f64]) -> (f64, f64) {
    let full = karpel(freqs, values, lags);
    let fit = freqs
        .iter()
        .zip(values)
        .map(|(&k, h)| relative_error(&full.at(k, lags), h))
        .fold(0.0, f64::max);
    let held = (1..freqs.len() - 1)
        .map(|out| {
            let kept: Vec<usize> = (0..freqs.len()).filter(|&k| k != out).collect();
            let f: Vec<f64> = kept.iter().map(|&k| freqs[k]).collect();
            let v: Vec<Mat<c64>> = kept.iter().map(|&k| values[k].clone()).collect();
            let model = karpel(&f, &v, lags);
            relative_error(&model.at(freqs[out], lags), &values[out])
        })
        .fold(0.0, f64::max);
    (fit, held)
}

/// The baseline's lags: Nelder–Mead on ln b from Karpel & Strul's roots, a 10 % first simplex.
fn nelder_mead_lags(freqs: &[f64], values: &[Mat<c64>], n: usize) -> Vec<f64> {
    let k_max = freqs.iter().copied().fold(0.0, f64::max);
    let theta0: Vec<f64> = karpel_strul(n, k_max).iter().map(|b| b.ln()).collect();
    let objective = |t: &[f64]| cost(freqs, values, t);
    let theta = nelder_mead(&objective, &theta0, 0.1f64.ln_1p(), NM_ITERATIONS);
    theta.iter().map(|t| t.exp()).collect()
}

/// The lag roots of a returned minimum-state model: minus its poles, computed here from A.
fn lags_of(ss: &Value) -> Vec<f64> {
    let mut lags: Vec<f64> = poles_of(ss)
        .iter()
        .map(|p| {
            assert!(p.im.abs() <= 1e-9 * p.re.abs(), "a lag pole is real: {p:?}");
            -p.re
        })
        .collect();
    lags.sort_by(f64::total_cmp);
    lags
}

/// Σₖ ‖Q̂(ikₖ) − Hₖ‖²_F / ‖Hₖ‖²_F and the worst relative error at the data of a returned
/// model, by dense elimination on its matrices.
fn model_fit(ss: &Value, freqs: &[f64], values: &[Mat<c64>]) -> (f64, f64) {
    let errors: Vec<f64> = freqs
        .iter()
        .zip(values)
        .map(|(&k, h)| {
            let m = dense_response(ss, C::new(0.0, k));
            let m = Mat::from_fn(h.nrows(), h.ncols(), |i, j| {
                c64::new(m[i][j].re, m[i][j].im)
            });
            relative_error(&m, h)
        })
        .collect();
    (
        errors.iter().map(|e| e * e).sum(),
        errors.iter().copied().fold(0.0, f64::max),
    )
}

/// `"method": "minimum_state"` with `"lags": {"count": n, "optimize": true}` on the sparse
/// wing against the Nelder–Mead baseline: the cost both minimize (Σ relative² at the data) of
/// the returned model at most the baseline's, and the held-out error of its lags (kept, the
/// rest refitted here by the baseline's own alternating least squares) at most the
/// baseline's. Prints the figures for the report.
fn optimized_lags_against_nelder_mead(n: usize) {
    let (freqs, values) = wing_4x4();
    let data = dataset_of(&freqs, &values);
    let k_max = freqs.iter().copied().fold(0.0, f64::max);
    let baseline = nelder_mead_lags(&freqs, &values, n);
    let theta: Vec<f64> = baseline.iter().map(|b| b.ln()).collect();
    let nm_cost = cost(&freqs, &values, &theta);
    let (nm_fit, nm_held) = fit_and_held_out_with_lags(&freqs, &values, &baseline);
    let ks = karpel_strul(n, k_max);
    let ks_theta: Vec<f64> = ks.iter().map(|b| b.ln()).collect();
    let ks_cost = cost(&freqs, &values, &ks_theta);
    let (ks_fit, ks_held) = fit_and_held_out_with_lags(&freqs, &values, &ks);
    let ss = realize(
        &data,
        &json!({"method": "minimum_state", "lags": {"count": n, "optimize": true},
                "validation": false}),
    );
    let lags = lags_of(&ss);
    assert_eq!(lags.len(), n);
    let (model_cost, model_worst) = model_fit(&ss, &freqs, &values);
    let (_, held) = fit_and_held_out_with_lags(&freqs, &values, &lags);
    println!(
        "{n} lags: Karpel–Strul cost {ks_cost:.3e} fit {ks_fit:.3e} held-out {ks_held:.3e}; \
         Nelder–Mead cost {nm_cost:.3e} fit {nm_fit:.3e} held-out {nm_held:.3e}; optimized \
         cost {model_cost:.3e} fit {model_worst:.3e} held-out {held:.3e}"
    );
    assert!(
        model_cost <= nm_cost,
        "{n} lags: cost {model_cost:e} against Nelder–Mead's {nm_cost:e}"
    );
    assert!(
        held <= nm_held,
        "{n} lags: held-out {held:e} against Nelder–Mead's {nm_held:e}"
    );
}

#[test]
fn optimized_minimum_state_lags_match_or_beat_nelder_mead_at_8_lags() {
    optimized_lags_against_nelder_mead(8);
}

#[test]
fn optimized_minimum_state_lags_match_or_beat_nelder_mead_at_16_lags() {
    optimized_lags_against_nelder_mead(16);
}

/// `{"states": 16}` on the sparse wing predicts the left-out frequencies (leave one interior
/// frequency out, refit the settled procedure, computed here) at least as well as the
/// Nelder–Mead minimum-state baseline with 16 lags, whose held-out error keeps its lags.
#[test]
fn sixteen_states_predict_at_least_as_well_as_the_nelder_mead_baseline() {
    let (freqs, values) = wing_4x4();
    let data = dataset_of(&freqs, &values);
    let baseline = nelder_mead_lags(&freqs, &values, 16);
    let (nm_fit, nm_held) = fit_and_held_out_with_lags(&freqs, &values, &baseline);
    let model = realize(&data, &json!({"states": 16}));
    let validation = &model["quality"]["validation_error"];
    let mut procedure = json!({"states": 16, "validation": false});
    if let Some(stage) = validation["refinement"].as_str() {
        procedure["refinement"] = json!(stage);
    }
    if let Some(n) = validation["refinement_iterations"].as_u64() {
        procedure["refinement_iterations"] = json!(n);
    }
    let (fit, held) = fit_and_held_out(&data, &|d| realize(d, &procedure));
    println!(
        "16 states: {procedure}: fit {fit:.3e}, held-out {held:.3e}; Nelder–Mead minimum-state \
         16 lags: fit {nm_fit:.3e}, held-out {nm_held:.3e}"
    );
    assert!(held <= nm_held, "held-out {held:e} against {nm_held:e}");
}
