//! `stabilize: "hinf"` is Köhler's optimal RH∞ projection (paper 002 §2.2, eq. 8): on data of
//! a known unstable system, the model returned in either form is stable, has no more states
//! than the unstabilized realization, and lies at H∞ distance σ₁ from the system, σ₁ the
//! largest Hankel singular value of its anti-stable part — all computed here, on the known
//! system and the returned matrices, independently of the engine.

use crate::support::norms::{hankel_singular_values, sigma_max, Modal};
use crate::support::*;
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use serde_json::{json, Value};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::linalg::rng::Rng;
use aerorom::numerics::NoMonitor;

const N_Y: usize = 7;
const N_U: usize = 11;
const PAIRS: usize = 20;

/// Paper 001 §VII.A's random model (20 modes, damping 0.1, natural frequencies 0.1–5 Hz in equal
/// steps, random complex residue directions, a full-rank D) with every other mode mirrored into
/// the right half plane: 40 states, 20 of them unstable. Modal form, s in rad/s.
fn unstable_system(output_scale: &[f64], input_scale: &[f64]) -> Modal {
    random_system(|k| k % 2 == 1, output_scale, input_scale)
}

/// The same modes, those `mirrored` picks in the right half plane.
fn random_system(
    mirrored: impl Fn(usize) -> bool,
    output_scale: &[f64],
    input_scale: &[f64],
) -> Modal {
    let mut rng = Rng::new(2024);
    let zeta: f64 = 0.1;
    let mut poles = Vec::new();
    for k in 0..PAIRS {
        let w = std::f64::consts::TAU * (0.1 + (5.0 - 0.1) * k as f64 / (PAIRS - 1) as f64);
        let re = if mirrored(k) { zeta * w } else { -zeta * w };
        let im = w * (1.0 - zeta * zeta).sqrt();
        poles.push(c64::new(re, im));
        poles.push(c64::new(re, -im));
    }
    let n = poles.len();
    let mut b = Mat::<c64>::zeros(n, N_U);
    let mut c = Mat::<c64>::zeros(N_Y, n);
    for k in 0..PAIRS {
        for j in 0..N_U {
            let z = c64::new(rng.normal(), rng.normal()) * input_scale[j];
            b[(2 * k, j)] = z;
            b[(2 * k + 1, j)] = z.conj();
        }
        // a residue of the size of the pole's real part: each mode peaks near one
        let size = poles[2 * k].re.abs();
        for i in 0..N_Y {
            let z = c64::new(rng.normal(), rng.normal()) * (size * output_scale[i]);
            c[(i, 2 * k)] = z;
            c[(i, 2 * k + 1)] = z.conj();
        }
    }
    let d = Mat::from_fn(N_Y, N_U, |i, j| {
        rng.normal() * output_scale[i] * input_scale[j]
    });
    Modal { poles, b, c, d }
}

/// `g` with one more pole, real, at `pole`, and a random real rank-one residue.
fn with_real_pole(g: Modal, pole: f64) -> Modal {
    let mut rng = Rng::new(99);
    let n = g.poles.len();
    let (n_y, n_u) = (g.c.nrows(), g.b.ncols());
    let b_new: Vec<f64> = (0..n_u).map(|_| rng.normal()).collect();
    let c_new: Vec<f64> = (0..n_y).map(|_| rng.normal() * pole).collect();
    let mut poles = g.poles.clone();
    poles.push(c64::new(pole, 0.0));
    Modal {
        poles,
        b: Mat::from_fn(n + 1, n_u, |r, j| {
            if r < n {
                g.b[(r, j)]
            } else {
                c64::new(b_new[j], 0.0)
            }
        }),
        c: Mat::from_fn(n_y, n + 1, |i, r| {
            if r < n {
                g.c[(i, r)]
            } else {
                c64::new(c_new[i], 0.0)
            }
        }),
        d: g.d,
    }
}

fn modal_response(g: &Modal, s: c64) -> Mat<c64> {
    let mut h = Mat::from_fn(g.d.nrows(), g.d.ncols(), |i, j| c64::new(g.d[(i, j)], 0.0));
    for (k, &p) in g.poles.iter().enumerate() {
        let weight = 1.0 / (s - p);
        for i in 0..h.nrows() {
            for j in 0..h.ncols() {
                h[(i, j)] += g.c[(i, k)] * g.b[(k, j)] * weight;
            }
        }
    }
    h
}

/// The anti-stable part G₋ of a modal system (its D dropped).
fn anti_stable(g: &Modal) -> Modal {
    let keep: Vec<usize> = (0..g.poles.len())
        .filter(|&k| g.poles[k].re > 0.0)
        .collect();
    Modal {
        poles: keep.iter().map(|&k| g.poles[k]).collect(),
        b: Mat::from_fn(keep.len(), g.b.ncols(), |r, j| g.b[(keep[r], j)]),
        c: Mat::from_fn(g.c.nrows(), keep.len(), |i, r| g.c[(i, keep[r])]),
        d: Mat::zeros(g.d.nrows(), g.d.ncols()),
    }
}

/// 200 points on 0–10 Hz, f = 0 included (tests/data/README.md, random40.json).
fn dataset(g: &Modal) -> (Value, Vec<f64>, Vec<Vec<Vec<C>>>) {
    let frequencies: Vec<f64> = (0..200).map(|k| 10.0 * k as f64 / 199.0).collect();
    let values: Vec<Vec<Vec<C>>> = frequencies
        .iter()
        .map(|&f| to_rows(&modal_response(g, c64::new(0.0, std::f64::consts::TAU * f))))
        .collect();
    let mut body = dataset_body("hz", &frequencies, &values);
    body["name"] = json!("unstable random 40");
    (body, frequencies, values)
}

fn to_rows(h: &Mat<c64>) -> Vec<Vec<C>> {
    (0..h.nrows())
        .map(|i| {
            (0..h.ncols())
                .map(|j| C::new(h[(i, j)].re, h[(i, j)].im))
                .collect()
        })
        .collect()
}

/// The state-space body of a realization of `data` with `options` in the form they ask for.
fn realize(data: &Value, mut options: Value) -> Value {
    let dataset = validate_dataset(data).expect("valid dataset");
    // the held-out refits measure nothing this file checks, and cost ten realizations each
    options["validation"] = json!(false);
    let form = options["form"].as_str().unwrap_or("ode").to_string();
    let options = parse_realize_options(Some(&options)).expect("valid options");
    let model = run_realize(&dataset, &options, &NoMonitor).expect("realization succeeds");
    model
        .instantiate(None, Some(&form))
        .expect("instance")
        .state_space_with_quality_json(None)
}

fn real_matrix(v: &Value) -> Mat<f64> {
    let rows = matrix(v);
    let (n, m) = (rows.len(), rows.first().map_or(0, Vec::len));
    Mat::from_fn(n, m, |i, j| rows[i][j])
}

/// The returned matrices: (E or I, A, B, C, D); D1 and D2 must be zero here (the data have no
/// polynomial part beyond D, and the ODE form's fit of it must find none to speak of).
struct Returned {
    e: Mat<f64>,
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
    d1: Mat<f64>,
    d2: Mat<f64>,
}

fn returned(ss: &Value) -> Returned {
    let a = real_matrix(&ss["A"]);
    let n = a.nrows();
    let polynomial = |key: &str| {
        if ss[key].is_null() {
            Mat::zeros(N_Y, N_U)
        } else {
            real_matrix(&ss[key])
        }
    };
    Returned {
        e: if ss["E"].is_null() {
            Mat::identity(n, n)
        } else {
            real_matrix(&ss["E"])
        },
        a,
        b: real_matrix(&ss["B"]),
        c: real_matrix(&ss["C"]),
        d: real_matrix(&ss["D"]),
        d1: polynomial("D1"),
        d2: polynomial("D2"),
    }
}

fn complex(m: &Mat<f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

/// C (sE − A)⁻¹ B + D + D1 s + D2 s² by one dense LU solve.
fn response(m: &Returned, s: c64) -> Mat<c64> {
    let pencil = Mat::from_fn(m.a.nrows(), m.a.ncols(), |i, j| {
        s * m.e[(i, j)] - c64::new(m.a[(i, j)], 0.0)
    });
    let x = pencil.partial_piv_lu().solve(complex(&m.b));
    let mut h = complex(&m.c) * x;
    for i in 0..h.nrows() {
        for j in 0..h.ncols() {
            h[(i, j)] += m.d[(i, j)] + s * m.d1[(i, j)] + s * s * m.d2[(i, j)];
        }
    }
    h
}

/// The finite eigenvalues of (A, E), computed here by shift and invert: the eigenvalues μ of
/// (A − σE)⁻¹E are 1/(λ − σ), and μ = 0 (to rounding) is λ = ∞.
fn finite_poles(m: &Returned) -> Vec<c64> {
    let n = m.a.nrows();
    let sigma = 0.3711;
    let shifted = Mat::from_fn(n, n, |i, j| m.a[(i, j)] - sigma * m.e[(i, j)]);
    let inverse = shifted.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    let mu = &inverse * &m.e;
    let floor = 1e-9 * mu.norm_l2();
    mu.eigenvalues()
        .expect("eigenvalues")
        .into_iter()
        .filter(|z| z.norm() > floor)
        .map(|z| c64::new(sigma, 0.0) + 1.0 / z)
        .collect()
}

/// max over a log grid of 2000 points on [1e-3, 1e3] Hz of σ_max(G − Ĝ) and its minimum (the
/// error of eq. 8 is σ₁ times an all-pass: flat).
fn distance(g: &Modal, m: &Returned) -> (f64, f64) {
    let values: Vec<f64> = (0..2000)
        .map(|k| {
            let f = 10f64.powf(-3.0 + 6.0 * k as f64 / 1999.0);
            let s = c64::new(0.0, std::f64::consts::TAU * f);
            sigma_max(&(modal_response(g, s) - response(m, s)))
        })
        .collect();
    (
        values.iter().copied().fold(0.0, f64::max),
        values.iter().copied().fold(f64::INFINITY, f64::min),
    )
}

fn normalized_error_against(m: &Returned, frequencies: &[f64], data: &[Vec<Vec<C>>]) -> f64 {
    let model: Vec<Vec<Vec<C>>> = frequencies
        .iter()
        .map(|&f| to_rows(&response(m, c64::new(0.0, std::f64::consts::TAU * f))))
        .collect();
    normalized_error(data, &model)
}

/// What one realization shows: states, largest real part of a pole, the H∞ distance to the
/// system (max and min over the grid), the normalized error against the data.
fn figures(
    g: &Modal,
    data: &Value,
    options: Value,
    frequencies: &[f64],
    values: &[Vec<Vec<C>>],
) -> (usize, f64, (f64, f64), f64) {
    let ss = realize(data, options.clone());
    let m = returned(&ss);
    let states = m.a.nrows();
    let poles = finite_poles(&m);
    let rightmost = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    let dist = distance(g, &m);
    let error = normalized_error_against(&m, frequencies, values);
    eprintln!(
        "{options}: {states} states, {} finite poles, rightmost Re {rightmost:.3e}, \
         distance {:.4} (min {:.4}), normalized error {error:.4}",
        poles.len(),
        dist.0,
        dist.1
    );
    (states, rightmost, dist, error)
}

/// The projection in both forms on exact data of `g`: stable, no more states than `g`, at H∞
/// distance σ₁(G₋) from `g` with an all-pass error; the refit option no larger and no worse
/// against the data.
fn check_projection(g: &Modal) {
    let sigma1 = hankel_singular_values(&anti_stable(g))[0];
    eprintln!("σ₁ of the anti-stable part: {sigma1:.4}");
    let (data, frequencies, values) = dataset(g);

    // the unstabilized realization: the finite poles of g, and in descriptor form rank D more
    // states for the constant term
    let bare = returned(&realize(
        &data,
        json!({"stabilize": "none", "form": "descriptor"}),
    ));
    assert_eq!(bare.a.nrows(), g.poles.len() + N_Y.min(N_U));
    assert_eq!(finite_poles(&bare).len(), g.poles.len());

    let mut projection_error = f64::NAN;
    let mut projection_states = 0;
    for form in ["ode", "descriptor"] {
        let (states, rightmost, (largest, smallest), error) = figures(
            g,
            &data,
            json!({"stabilize": "hinf", "form": form}),
            &frequencies,
            &values,
        );
        let bound = g.poles.len();
        assert!(
            states <= bound,
            "{form}: {states} states, more than {bound}"
        );
        assert!(rightmost < 0.0, "{form}: a pole at Re {rightmost}");
        assert!(
            (largest - sigma1).abs() <= 0.05 * sigma1,
            "{form}: H∞ distance {largest} against σ₁ = {sigma1}"
        );
        assert!(
            smallest >= 0.95 * sigma1,
            "{form}: the error is not all-pass: {smallest} at its smallest, σ₁ = {sigma1}"
        );
        if form == "ode" {
            projection_error = error;
            projection_states = states;
        }
    }

    let (states, rightmost, _, error) = figures(
        g,
        &data,
        json!({"stabilize": "hinf", "hinf_refit": true}),
        &frequencies,
        &values,
    );
    assert!(states <= projection_states, "refit: {states} states");
    assert!(rightmost < 0.0, "refit: a pole at Re {rightmost}");
    assert!(
        error <= projection_error * (1.0 + 1e-9),
        "refit: error {error} above the projection's {projection_error}"
    );
}

#[test]
fn hinf_is_the_optimal_projection_in_both_forms() {
    check_projection(&unstable_system(&[1.0; N_Y], &[1.0; N_U]));
}

/// H∞ is not invariant under scaling of single channels: the projection must be optimal in
/// the data's units, whatever the normalization the realization works in.
#[test]
fn hinf_is_optimal_in_the_data_units() {
    let mut outputs = [1.0; N_Y];
    let mut inputs = [1.0; N_U];
    outputs[0] = 1e3;
    outputs[4] = 1e-2;
    inputs[3] = 30.0;
    check_projection(&unstable_system(&outputs, &inputs));
}

/// A single unstable real pole p with residue c bᵀ: G₋ has one Hankel singular value,
/// ‖c‖‖b‖/(2p), and X is a constant (no state).
#[test]
fn one_unstable_real_pole_is_replaced_by_a_constant() {
    let g = with_real_pole(random_system(|_| false, &[1.0; N_Y], &[1.0; N_U]), 1.5);
    let g_minus = anti_stable(&g);
    let by_hand = g_minus.c.norm_l2() * g_minus.b.norm_l2() / (2.0 * 1.5);
    let sigma1 = hankel_singular_values(&g_minus)[0];
    assert!(
        (sigma1 - by_hand).abs() <= 1e-9 * by_hand,
        "{sigma1} vs {by_hand}"
    );
    check_projection(&g);
}

/// A stable system: nothing to project, the model is the realization (distance at rounding).
#[test]
fn a_stable_system_is_left_as_it_is() {
    let g = random_system(|_| false, &[1.0; N_Y], &[1.0; N_U]);
    let (data, frequencies, values) = dataset(&g);
    let norm = (0..200)
        .map(|k| sigma_max(&modal_response(&g, c64::new(0.0, 0.1 * k as f64))))
        .fold(0.0, f64::max);
    for form in ["ode", "descriptor"] {
        let (states, rightmost, (largest, _), _) = figures(
            &g,
            &data,
            json!({"stabilize": "hinf", "form": form}),
            &frequencies,
            &values,
        );
        assert!(states <= g.poles.len(), "{form}: {states} states");
        assert!(rightmost < 0.0, "{form}: a pole at Re {rightmost}");
        assert!(
            largest <= 1e-6 * norm,
            "{form}: distance {largest}, ‖G‖∞ ≥ {norm}"
        );
    }
}

/// Noisy data: the unstabilized realization has spurious poles on both sides; the projection
/// is still stable, no larger, and (descriptor form, from the same pencil) at distance σ₁ of
/// that realization's own anti-stable part, found here by shift and invert.
#[test]
fn noisy_data_are_projected_onto_stable_models() {
    let g = unstable_system(&[1.0; N_Y], &[1.0; N_U]);
    let (_, frequencies, values) = dataset(&g);
    let mut rng = Rng::new(5);
    // the response at f = 0 stays real (a real system's is; the dataset refuses it otherwise)
    let noisy: Vec<Vec<Vec<C>>> = values
        .iter()
        .zip(&frequencies)
        .map(|(h, &f)| {
            h.iter()
                .map(|row| {
                    row.iter()
                        .map(|z| {
                            let im = if f == 0.0 { 0.0 } else { 1.0 };
                            *z + C::new(rng.normal(), im * rng.normal()).scale(1e-3 * z.abs())
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let mut data = dataset_body("hz", &frequencies, &noisy);
    data["name"] = json!("noisy unstable random 40");
    let bare = returned(&realize(
        &data,
        json!({"stabilize": "none", "form": "descriptor"}),
    ));
    let bare_modal = finite_modal(&bare);
    let g_minus = anti_stable(&bare_modal);
    assert!(!g_minus.poles.is_empty(), "the noise left no unstable pole");
    let sigma1 = hankel_singular_values(&g_minus)[0];
    for form in ["ode", "descriptor"] {
        let m = returned(&realize(&data, json!({"stabilize": "hinf", "form": form})));
        let poles = finite_poles(&m);
        assert!(poles.iter().all(|p| p.re < 0.0), "{form}: {poles:?}");
        assert!(
            poles.len() <= bare_modal.poles.len(),
            "{form}: {} poles, the realization {}",
            poles.len(),
            bare_modal.poles.len()
        );
        if form == "descriptor" {
            let values: Vec<f64> = (0..2000)
                .map(|k| {
                    let f = 10f64.powf(-3.0 + 6.0 * k as f64 / 1999.0);
                    let s = c64::new(0.0, std::f64::consts::TAU * f);
                    sigma_max(&(response(&bare, s) - response(&m, s)))
                })
                .collect();
            let largest = values.iter().copied().fold(0.0, f64::max);
            let smallest = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hsv = hankel_singular_values(&g_minus);
            let farthest = g_minus.poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
            eprintln!(
                "noisy: {} states, {} finite poles, {} unstable (largest |p| {farthest:.3e}), \
                 σ {:.3?}, distance {largest:.3e} (min {smallest:.3e})",
                bare.a.nrows(),
                bare_modal.poles.len(),
                g_minus.poles.len(),
                &hsv[..4]
            );
            assert!(
                (largest - sigma1).abs() <= 0.05 * sigma1,
                "H∞ distance {largest} against σ₁ = {sigma1}"
            );
        }
    }
}

/// The finite part of a descriptor model in modal form, by shift and invert: with
/// M = (A − σE)⁻¹E = VΛV⁻¹ and B̃ = V⁻¹(A − σE)⁻¹B, C̃ = CV, each μ ≠ 0 is the pole σ + 1/μ
/// with residue C̃ₖB̃ₖ/μ (C((s − σ)M − I)⁻¹(A − σE)⁻¹B term by term).
fn finite_modal(m: &Returned) -> Modal {
    let n = m.a.nrows();
    let sigma = 0.3711;
    let shifted = Mat::from_fn(n, n, |i, j| m.a[(i, j)] - sigma * m.e[(i, j)]);
    let lu = shifted.partial_piv_lu();
    let mu_matrix = lu.solve(&m.e);
    let b_shifted = lu.solve(&m.b);
    let evd = mu_matrix.eigen().expect("eigendecomposition");
    let v = evd.U().to_owned();
    let mu: Vec<c64> = (0..n).map(|k| evd.S().column_vector()[k]).collect();
    let b_modal = v.partial_piv_lu().solve(complex(&b_shifted));
    let c_modal = complex(&m.c) * &v;
    let floor = 1e-9 * mu_matrix.norm_l2();
    let keep: Vec<usize> = (0..n).filter(|&k| mu[k].norm() > floor).collect();
    Modal {
        poles: keep
            .iter()
            .map(|&k| c64::new(sigma, 0.0) + 1.0 / mu[k])
            .collect(),
        b: Mat::from_fn(keep.len(), m.b.ncols(), |r, j| {
            b_modal[(keep[r], j)] / mu[keep[r]]
        }),
        c: Mat::from_fn(m.c.nrows(), keep.len(), |i, r| c_modal[(i, keep[r])]),
        d: Mat::zeros(m.c.nrows(), m.b.ncols()),
    }
}
