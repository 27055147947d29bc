//! Discretize jobs in-process (issue 10), on the contract's path (import → run → state-space
//! body): every figure computed here from the returned matrices by dense Gaussian elimination
//! (`support::dense_response`), against closed forms for the holds and Tustin, and eq. (36)
//! of paper 004 on a dense grid for every method; scipy's `cont2discrete` figures on
//! `controller8.json` (tests/data/README.md).

use faer::{c64, Mat};
use serde_json::{json, Value};

use crate::support::norms::sigma_max;
use crate::support::*;
use aerorom::contract::discretize::parse_discretize_options;
use aerorom::contract::discretize::run_discretize;
use aerorom::contract::model::StoredModel;
use aerorom::numerics::NoMonitor;

const PI: f64 = std::f64::consts::PI;

fn cexp(z: C) -> C {
    C::new(z.im.cos(), z.im.sin()).scale(z.re.exp())
}

fn c(x: f64) -> C {
    C::new(x, 0.0)
}

/// The discrete state-space body (with its quality) of a model body under options.
fn discretized(model: &Value, options: Value) -> Value {
    let stored = StoredModel::import(model).expect("valid model");
    let job = parse_discretize_options(Some(&options)).expect("valid options");
    let out = run_discretize(&stored, &job, "model_id", &NoMonitor).expect("discretized");
    out.instantiate(None, None)
        .expect("instance")
        .state_space_with_quality_json(None)
}

fn refused(model: &Value, options: Value) -> Vec<String> {
    let stored = StoredModel::import(model).expect("valid model");
    let problem = match parse_discretize_options(Some(&options)) {
        Err(p) => p,
        Ok(job) => match run_discretize(&stored, &job, "model_id", &NoMonitor) {
            Err(p) => p,
            Ok(_) => panic!("accepted {options}"),
        },
    };
    assert_eq!(problem.status, 422, "{problem:?}");
    problem.errors.into_iter().map(|e| e.field).collect()
}

fn to_mat(h: &[Vec<C>]) -> Mat<c64> {
    Mat::from_fn(h.len(), h[0].len(), |i, j| c64::new(h[i][j].re, h[i][j].im))
}

fn relative_gap(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Matrices equal to `tol` relative to the larger entry of `expected`.
fn assert_matrix(got: &Value, expected: &[Vec<f64>], tol: f64, what: &str) {
    let got = matrix(got);
    let scale = expected
        .iter()
        .flatten()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(1e-300);
    for (i, row) in expected.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            assert!(
                (got[i][j] - e).abs() <= tol * scale,
                "{what}[{i}][{j}]: {} vs {e}",
                got[i][j]
            );
        }
    }
}

/// Paper 004 eq. (36) computed here: max over 8 000 midpoints of (0, ω_N) of
/// σ_max(K(iω) − R(iω)K_d(e^{iωh})) / max σ_max(K(iω)).
fn eq36(continuous: &Value, discrete: &Value, h: f64) -> f64 {
    let points = 8000;
    let nyquist = PI / h;
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for k in 0..points {
        let w = (k as f64 + 0.5) * nyquist / points as f64;
        let k_c = dense_response(continuous, C::new(0.0, w));
        let z = C::new((w * h).cos(), (w * h).sin());
        let k_d = dense_response(discrete, z);
        let r = (c(1.0) - cexp(C::new(0.0, -w * h))) / C::new(0.0, w * h);
        let diff: Vec<Vec<C>> = k_c
            .iter()
            .zip(&k_d)
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| *x - r * *y).collect())
            .collect();
        worst = worst.max(sigma_max(&to_mat(&diff)));
        peak = peak.max(sigma_max(&to_mat(&k_c)));
    }
    worst / peak
}

fn largest_modulus(ss: &Value) -> f64 {
    poles_of(ss).iter().map(|z| z.abs()).fold(0.0, f64::max)
}

/// K(s) = b/(s + a) + d, a first-order system.
fn first_order(a: f64, b: f64, d: f64) -> Value {
    json!({"name": "first order", "time": "continuous", "frequency_unit": "rad/s",
           "A": [[-a]], "B": [[b]], "C": [[1.0]], "D": [[d]]})
}

/// An oscillator block A = [[σ, ω], [−ω, σ]] with B = [b1, b2]ᵀ, C = [c1, c2]: poles
/// λ = σ ± iω, eigenvectors [1, ±i], so K(s) = r/(s − λ) + r̄/(s − λ̄) with
/// r = (c1 + i c2)(b1 − i b2)/2.
struct Oscillator {
    sigma: f64,
    omega: f64,
    b: [f64; 2],
    c: [f64; 2],
    d: f64,
}

impl Oscillator {
    fn body(&self) -> Value {
        let (s, w) = (self.sigma, self.omega);
        json!({"name": "oscillator", "time": "continuous", "frequency_unit": "rad/s",
               "A": [[s, w], [-w, s]], "B": [[self.b[0]], [self.b[1]]],
               "C": [[self.c[0], self.c[1]]], "D": [[self.d]]})
    }

    fn modes(&self) -> [(C, C); 2] {
        let lambda = C::new(self.sigma, self.omega);
        let r = (C::new(self.c[0], self.c[1]) * C::new(self.b[0], -self.b[1])).scale(0.5);
        [(lambda, r), (lambda.conj(), r.conj())]
    }
}

/// ZOH of r/(s − λ): r(e^{λh} − 1)/(λ(z − e^{λh})) (Franklin, Powell & Workman Table 6.?:
/// Z{(1 − e^{−sh})/s · 1/(s − λ)}).
fn zoh_term(lambda: C, r: C, h: f64, z: C) -> C {
    let p = cexp(lambda.scale(h));
    r * (p - c(1.0)) / (lambda * (z - p))
}

/// Triangle hold of r/(s − λ), from H_d(z) = (z − 1)²/(hz)·Z{H(s)/s²} with
/// 1/(s²(s + a)) = 1/(a s²) − 1/(a² s) + 1/(a²(s + a)), a = −λ:
/// r[1/a − (z − 1)/(a²h) + (z − 1)²/(a²h(z − e^{−ah}))].
fn foh_term(lambda: C, r: C, h: f64, z: C) -> C {
    let a = c(0.0) - lambda;
    let p = cexp(lambda.scale(h));
    let a2h = a * a * c(h);
    let zm = z - c(1.0);
    r * (c(1.0) / a - zm / a2h + zm * zm / (a2h * (z - p)))
}

fn unit_circle_points() -> Vec<C> {
    [0.1, 0.7, 1.3, 2.2, 3.0]
        .iter()
        .map(|&t: &f64| C::new(t.cos(), t.sin()))
        .chain([C::new(0.3, -0.2), C::new(-0.5, 0.9)])
        .collect()
}

#[test]
fn zero_order_hold_equals_the_closed_forms() {
    // first order: A_d = e^{−ah}, B_d = b(1 − e^{−ah})/a, C, D unchanged
    for (a, b, d, h) in [
        (2.0, 3.0, 0.5, 0.05),
        (1e-3, 1.0, 0.0, 0.1),
        (40.0, -2.0, 1.0, 0.2),
    ] {
        let ss = discretized(
            &first_order(a, b, d),
            json!({"sampling_time": h, "method": "zoh"}),
        );
        assert_eq!(ss["time"], "discrete");
        assert_eq!(ss["sampling_time"], h);
        let p = (-a * h).exp();
        assert_matrix(&ss["A"], &[vec![p]], 1e-12, "A");
        assert_matrix(&ss["B"], &[vec![b * (1.0 - p) / a]], 1e-12, "B");
        assert_matrix(&ss["C"], &[vec![1.0]], 1e-15, "C");
        assert_matrix(&ss["D"], &[vec![d]], 1e-15, "D");
    }
    // oscillator: Φ = e^{σh}[[cos ωh, sin ωh], [−sin ωh, cos ωh]], Γ = A⁻¹(Φ − I)B
    let osc = Oscillator {
        sigma: -0.9,
        omega: 45.0,
        b: [1.3, -0.4],
        c: [0.7, 2.0],
        d: 0.0,
    };
    let h = 0.05;
    let ss = discretized(&osc.body(), json!({"sampling_time": h, "method": "zoh"}));
    let g = (osc.sigma * h).exp();
    let (co, si) = ((osc.omega * h).cos(), (osc.omega * h).sin());
    let phi = [[g * co, g * si], [-g * si, g * co]];
    assert_matrix(&ss["A"], &[phi[0].to_vec(), phi[1].to_vec()], 1e-12, "A");
    let det = osc.sigma * osc.sigma + osc.omega * osc.omega;
    let inv = [
        [osc.sigma / det, -osc.omega / det],
        [osc.omega / det, osc.sigma / det],
    ];
    let m = [
        (phi[0][0] - 1.0) * osc.b[0] + phi[0][1] * osc.b[1],
        phi[1][0] * osc.b[0] + (phi[1][1] - 1.0) * osc.b[1],
    ];
    let gamma = [
        inv[0][0] * m[0] + inv[0][1] * m[1],
        inv[1][0] * m[0] + inv[1][1] * m[1],
    ];
    assert_matrix(&ss["B"], &[vec![gamma[0]], vec![gamma[1]]], 1e-12, "B");
    // and the transfer function, mode by mode
    for z in unit_circle_points() {
        let got = dense_response(&ss, z)[0][0];
        let expected = osc
            .modes()
            .iter()
            .fold(c(0.0), |acc, &(l, r)| acc + zoh_term(l, r, h, z));
        assert!(
            (got - expected).abs() <= 1e-12 * expected.abs(),
            "z = {z:?}"
        );
    }
}

#[test]
fn first_order_hold_equals_the_closed_form() {
    let h = 0.05;
    for (a, b, d) in [(2.0, 3.0, 0.5), (30.0, -1.0, 0.0), (0.5, 1.0, 0.2)] {
        let ss = discretized(
            &first_order(a, b, d),
            json!({"sampling_time": h, "method": "foh"}),
        );
        for z in unit_circle_points() {
            let got = dense_response(&ss, z)[0][0];
            let expected = foh_term(c(-a), c(b), h, z) + c(d);
            assert!(
                (got - expected).abs() <= 1e-12 * expected.abs(),
                "a = {a}, z = {z:?}: {got:?} vs {expected:?}"
            );
        }
    }
    let osc = Oscillator {
        sigma: -2.4,
        omega: 8.0,
        b: [0.5, 1.0],
        c: [1.0, -0.3],
        d: 0.1,
    };
    let ss = discretized(&osc.body(), json!({"sampling_time": h, "method": "foh"}));
    for z in unit_circle_points() {
        let got = dense_response(&ss, z)[0][0];
        let expected = osc
            .modes()
            .iter()
            .fold(c(osc.d), |acc, &(l, r)| acc + foh_term(l, r, h, z));
        assert!(
            (got - expected).abs() <= 1e-12 * expected.abs(),
            "z = {z:?}"
        );
    }
}

#[test]
fn tustin_equals_the_bilinear_map() {
    // first order, matrices: M = 1 + ah/2, A_d = (1 − ah/2)/M, B_d = bh/M, C_d = 1/M,
    // D_d = d + bh/(2M)
    let (a, b, d, h) = (2.0, 3.0, 0.5, 0.05);
    let ss = discretized(
        &first_order(a, b, d),
        json!({"sampling_time": h, "method": "tustin"}),
    );
    let m = 1.0 + a * h / 2.0;
    assert_matrix(&ss["A"], &[vec![(1.0 - a * h / 2.0) / m]], 1e-12, "A");
    assert_matrix(&ss["B"], &[vec![b * h / m]], 1e-12, "B");
    assert_matrix(&ss["C"], &[vec![1.0 / m]], 1e-12, "C");
    assert_matrix(&ss["D"], &[vec![d + b * h / (2.0 * m)]], 1e-12, "D");
    // controller8: K_d(z) = K((2/h)(z − 1)/(z + 1)), and with prewarp ω_p:
    // K_d(z) = K(ω_p/tan(ω_p h/2)·(z − 1)/(z + 1)), equal to K(iω_p) at z = e^{iω_p h}
    let k = read_data("controller8.json");
    let h = 0.05;
    for prewarp in [None, Some(45.0)] {
        let mut options = json!({"sampling_time": h, "method": "tustin"});
        if let Some(w) = prewarp {
            options["prewarp"] = json!(w);
        }
        let ss = discretized(&k, options);
        let constant = prewarp.map_or(2.0 / h, |w: f64| w / (w * h / 2.0).tan());
        for z in unit_circle_points() {
            let s = c(constant) * (z - c(1.0)) / (z + c(1.0));
            let got = dense_response(&ss, z);
            let expected = dense_response(&k, s);
            let scale = sigma_max(&to_mat(&expected));
            let gap: Vec<Vec<C>> = got
                .iter()
                .zip(&expected)
                .map(|(x, y)| x.iter().zip(y).map(|(p, q)| *p - *q).collect())
                .collect();
            assert!(sigma_max(&to_mat(&gap)) <= 1e-12 * scale, "z = {z:?}");
        }
        if let Some(w) = prewarp {
            let z = C::new((w * h).cos(), (w * h).sin());
            let got = to_mat(&dense_response(&ss, z));
            let expected = to_mat(&dense_response(&k, C::new(0.0, w)));
            assert!(sigma_max(&(&got - &expected)) <= 1e-12 * sigma_max(&expected));
        }
    }
}

/// scipy's cont2discrete on controller8 at h = 0.05 s gives eq. (36) errors of 0.1833 (zoh),
/// 0.1071 (bilinear) and 0.0919 (foh) (tests/data/README.md: 0.183, 0.107; the issue: 0.092).
/// The same here, from the returned matrices, and the quality block reports what is measured.
#[test]
fn controller8_figures_of_the_exact_methods() {
    let k = read_data("controller8.json");
    let h = 0.05;
    for (method, figure) in [("zoh", 0.183), ("tustin", 0.107), ("foh", 0.092)] {
        let ss = discretized(&k, json!({"sampling_time": h, "method": method}));
        let e = eq36(&k, &ss, h);
        assert!(
            (e - figure).abs() < 1.5e-3,
            "{method}: eq. 36 = {e}, expected {figure}"
        );
        let q = &ss["quality"]["discretization"];
        assert_eq!(q["method"], method);
        let reported = q["error"].as_f64().unwrap();
        assert!(
            relative_gap(reported, e) < 2e-3,
            "{method}: quality {reported}, measured {e}"
        );
        assert_eq!(q["states"], 8);
        assert_eq!(ss["order"], 8);
        assert!(largest_modulus(&ss) < 1.0);
        assert!(
            relative_gap(
                q["largest_pole_modulus"].as_f64().unwrap(),
                largest_modulus(&ss)
            ) < 1e-9
        );
        assert_eq!(ss["stable"], true);
        assert_eq!(ss["quality"]["stable"], true);
        assert!((q["nyquist_frequency"].as_f64().unwrap() - PI / h).abs() < 1e-12);
        assert!(q["grid"]["points"].as_u64().unwrap() >= 4096);
        // the fastest pole, |−13.5 + 45i| = 47 rad/s, is below ω_N = 62.8 rad/s: no warning
        assert!(
            ss["quality"].get("warnings").is_none_or(Value::is_null),
            "{}",
            ss["quality"]
        );
    }
}

/// Algorithm 1 on controller8 at h = 0.05 s: at most 8 states, every pole strictly inside
/// the unit circle, eq. (36) ≤ 0.015 (the target; a straightforward prototype reaches
/// 0.02, the best exact hold 0.092).
#[test]
fn loewner_driven_on_controller8() {
    let k = read_data("controller8.json");
    let h = 0.05;
    let ss = discretized(&k, json!({"sampling_time": h}));
    let n = matrix(&ss["A"]).len();
    assert!(n <= 8, "{n} states");
    let modulus = largest_modulus(&ss);
    assert!(modulus < 1.0, "largest pole modulus {modulus}");
    let e = eq36(&k, &ss, h);
    assert!(e <= 0.015, "eq. 36 = {e}");
    let q = &ss["quality"]["discretization"];
    assert_eq!(q["method"], "loewner");
    assert!(
        relative_gap(q["error"].as_f64().unwrap(), e) < 2e-2,
        "{q} vs {e}"
    );
    assert_eq!(q["loewner"]["states"], 8);
    assert_eq!(q["loewner"]["points"], 200);
}

/// A second controller, made here: a random stable 6-state 2 × 2 system with lightly damped
/// modes (damping 0.05 at 4, 15 and 33 rad/s) and a D term, sampled at h = 0.04 s (ω_N =
/// 78.5 rad/s). The Loewner-driven model must do better than every exact hold and Tustin and
/// keep its poles inside the unit circle.
#[test]
fn loewner_driven_on_a_second_controller() {
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let n = 6;
    let mut a = vec![vec![0.0; n]; n];
    for (k, w) in [4.0, 15.0, 33.0].iter().enumerate() {
        let (i, j) = (2 * k, 2 * k + 1);
        let zeta = 0.05;
        a[i][i] = -zeta * w;
        a[j][j] = -zeta * w;
        a[i][j] = w * (1.0f64 - zeta * zeta).sqrt();
        a[j][i] = -a[i][j];
    }
    let b: Vec<Vec<f64>> = (0..n).map(|_| vec![next(), next()]).collect();
    let cm: Vec<Vec<f64>> = (0..2).map(|_| (0..n).map(|_| next()).collect()).collect();
    let d = vec![
        vec![0.1 * next(), 0.1 * next()],
        vec![0.1 * next(), 0.1 * next()],
    ];
    let model = json!({"name": "second", "time": "continuous", "frequency_unit": "rad/s",
                       "A": a, "B": b, "C": cm, "D": d});
    let h = 0.04;
    let ss = discretized(&model, json!({"sampling_time": h}));
    assert!(matrix(&ss["A"]).len() <= 6);
    assert!(largest_modulus(&ss) < 1.0);
    let loewner = eq36(&model, &ss, h);
    for method in ["zoh", "foh", "tustin"] {
        let exact = discretized(&model, json!({"sampling_time": h, "method": method}));
        let e = eq36(&model, &exact, h);
        assert!(loewner < e, "loewner {loewner} vs {method} {e}");
    }
}

/// An unstable continuous model: zero-order hold keeps it unstable and says so (|z| = e^{ah}
/// for the pole a > 0); the Loewner-driven model is stable and says the input was not.
#[test]
fn an_unstable_model() {
    let model = json!({"name": "unstable", "time": "continuous", "frequency_unit": "rad/s",
                       "A": [[0.5, 0.0], [0.0, -3.0]], "B": [[1.0], [1.0]], "C": [[1.0, 1.0]],
                       "D": [[0.0]]});
    let h = 0.1;
    let ss = discretized(&model, json!({"sampling_time": h, "method": "zoh"}));
    assert!((largest_modulus(&ss) - (0.5f64 * h).exp()).abs() < 1e-12);
    assert_eq!(ss["stable"], false);
    assert_eq!(ss["quality"]["stable"], false);
    assert_eq!(ss["quality"]["discretization"]["input_stable"], false);
    let warnings = ss["quality"]["warnings"].to_string();
    assert!(warnings.contains("unstable"), "{warnings}");
    let ss = discretized(&model, json!({"sampling_time": h, "states": 2}));
    assert!(largest_modulus(&ss) < 1.0, "{ss}");
    assert_eq!(ss["stable"], true);
    assert!(ss["quality"]["warnings"].to_string().contains("unstable"));
}

/// h so large that the fastest pole (45 rad/s) is beyond Nyquist (π/0.1 = 31.4 rad/s): the
/// model is discretized, with a warning.
#[test]
fn a_pole_beyond_nyquist_is_a_warning() {
    let k = read_data("controller8.json");
    let ss = discretized(&k, json!({"sampling_time": 0.1, "method": "tustin"}));
    let warnings = ss["quality"]["warnings"].to_string();
    assert!(warnings.contains("Nyquist"), "{warnings}");
}

/// A model in reduced frequency k = ωb/V: with b/V = 0.5 s, A in reduced time is A·0.5 of the
/// same system in seconds, and both give the same discrete model.
#[test]
fn reduced_frequency_models_need_velocity_and_length() {
    let seconds = first_order(2.0, 3.0, 0.5);
    let mut reduced = first_order(1.0, 1.5, 0.5);
    reduced["frequency_unit"] = json!("reduced");
    let options = json!({"sampling_time": 0.05, "method": "zoh"});
    let a = discretized(&seconds, options.clone());
    let mut with = options.clone();
    with["velocity"] = json!(20.0);
    with["reference_length"] = json!(10.0);
    let b = discretized(&reduced, with);
    assert_eq!(b["frequency_unit"], "rad/s");
    for key in ["A", "B", "C", "D"] {
        assert_matrix(&b[key], &matrix(&a[key]), 1e-14, key);
    }
    assert!(refused(&reduced, options.clone()).contains(&"options.velocity".to_string()));
    let mut only_v = options.clone();
    only_v["velocity"] = json!(20.0);
    assert!(refused(&reduced, only_v.clone()).contains(&"options.reference_length".to_string()));
    assert!(refused(&seconds, only_v).contains(&"options.velocity".to_string()));
}

#[test]
fn bad_inputs_name_their_field() {
    let k = read_data("controller8.json");
    for bad in [json!(0.0), json!(-0.05)] {
        assert!(
            refused(&k, json!({"sampling_time": bad})).contains(&"options.sampling_time".into())
        );
    }
    assert!(refused(&k, json!({})).contains(&"options.sampling_time".into()));
    // an already discrete model
    let mut discrete = k.clone();
    discrete["time"] = json!("discrete");
    discrete["sampling_time"] = json!(0.05);
    assert!(refused(&discrete, json!({"sampling_time": 0.05})).contains(&"model_id".into()));
    // too few points: 8 states of a 2 × 2 model have 36 unknowns, 8 points 64 equations
    assert!(
        refused(&k, json!({"sampling_time": 0.05, "points": 8})).contains(&"options.points".into())
    );
    // a polynomial part or a singular E for an exact method
    let mut improper = first_order(1.0, 1.0, 0.0);
    improper["D1"] = json!([[0.2]]);
    for method in ["zoh", "foh", "tustin"] {
        assert!(
            refused(&improper, json!({"sampling_time": 0.1, "method": method}))
                .contains(&"model_id".into())
        );
    }
    let mut singular = json!({"name": "singular E", "time": "continuous",
                              "E": [[1.0, 0.0], [0.0, 0.0]], "A": [[-1.0, 0.0], [0.0, 1.0]],
                              "B": [[1.0], [1.0]], "C": [[1.0, 1.0]], "D": [[0.0]]});
    assert!(
        refused(&singular, json!({"sampling_time": 0.1, "method": "zoh"}))
            .contains(&"model_id".into())
    );
    // an invertible E is solved for: the same discrete model as E⁻¹A, E⁻¹B
    singular["E"] = json!([[2.0, 0.0], [0.0, 4.0]]);
    let ss = discretized(&singular, json!({"sampling_time": 0.1, "method": "zoh"}));
    let ode = json!({"name": "ode", "time": "continuous", "A": [[-0.5, 0.0], [0.0, 0.25]],
                     "B": [[0.5], [0.25]], "C": [[1.0, 1.0]], "D": [[0.0]]});
    let reference = discretized(&ode, json!({"sampling_time": 0.1, "method": "zoh"}));
    for key in ["A", "B", "C", "D"] {
        assert_matrix(&ss[key], &matrix(&reference[key]), 1e-14, key);
    }
}

/// A SISO controller with a large feedthrough D and a pole beyond Nyquist (−60, −1 and modes
/// at 5 and 25 rad/s), at h = 0.05 s: R(iω)⁻¹K(iω) then jumps strongly at ω_N (from
/// K(iω_N)·iπ/2 to its conjugate), which a minimax fit on the samples alone answers with a
/// pole next to z = −1 and an error in the thousands between the samples. The result must be
/// stable and within a quarter of the best exact method (here the first-order hold, 0.41).
#[test]
fn a_controller_with_a_large_feedthrough() {
    let n = 6;
    let mut a = vec![vec![0.0; n]; n];
    for (k, (w, zeta)) in [(5.0f64, 0.1f64), (25.0, 0.05)].iter().enumerate() {
        let (i, j) = (2 * k, 2 * k + 1);
        a[i][i] = -zeta * w;
        a[j][j] = -zeta * w;
        a[i][j] = w * (1.0 - zeta * zeta).sqrt();
        a[j][i] = -a[i][j];
    }
    a[4][4] = -1.0;
    a[5][5] = -60.0;
    let model = json!({"name": "feedthrough", "time": "continuous", "frequency_unit": "rad/s",
                       "A": a, "B": [[1.0], [0.5], [-0.7], [1.2], [0.8], [-1.0]],
                       "C": [[0.9, -0.4, 1.1, 0.3, -0.6, 30.0]], "D": [[0.5]]});
    let h = 0.05;
    let ss = discretized(&model, json!({"sampling_time": h}));
    assert!(largest_modulus(&ss) < 1.0);
    let loewner = eq36(&model, &ss, h);
    let best = ["zoh", "foh", "tustin"]
        .iter()
        .map(|m| {
            eq36(
                &model,
                &discretized(&model, json!({"sampling_time": h, "method": m})),
                h,
            )
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        loewner <= 1.25 * best,
        "loewner {loewner}, best exact method {best}"
    );
}

/// A parametric model: `mach` picks the instance that is discretized. The zero-order hold
/// keeps the steady state exactly (R(0) = 1, K_d(1) = K(0)), so K_d(1) of the discrete model
/// at each Mach must equal the continuous instance's K(0) there, computed here; and the
/// quasi-steady lift slope ∂c_l/∂θ of the flat plate follows Prandtl–Glauert,
/// ∝ 1/√(1 − M²), from Mach 0.3 to 0.6 (ratio 1.1926) to the few percent of a thin-plate
/// solver. Without `mach` the job is refused, naming it.
#[test]
fn a_parametric_model_is_discretized_at_the_mach_asked() {
    let dataset = load_dataset("possio_train.json");
    let options = aerorom::contract::options::parse_realize_options(Some(&json!({
        "parametric": {"method": "global_basis"}, "tolerance": 1e-6, "polynomial_degree": 0,
        "order": null
    })))
    .expect("valid options");
    let model = aerorom::contract::model::run_realize(&dataset, &options, &NoMonitor)
        .expect("parametric model");
    let lift_slope = |mach: f64| -> f64 {
        let job = parse_discretize_options(Some(&json!({
            "method": "zoh", "sampling_time": 1e-3, "velocity": 100.0,
            "reference_length": 0.5, "mach": mach
        })))
        .expect("valid options");
        let discrete = run_discretize(&model, &job, "model_id", &NoMonitor)
            .expect("discretized")
            .instantiate(None, None)
            .expect("instance")
            .state_space_with_quality_json(None);
        assert_eq!(discrete["time"], "discrete");
        let continuous = model
            .instantiate(Some(mach), None)
            .expect("instance")
            .state_space_json("m");
        let k_d = dense_response(&discrete, c(1.0));
        let k_0 = dense_response(&continuous, c(0.0));
        // I − A_d ≈ −A·h is as ill-conditioned as the slowest aerodynamic lag is slow (data
        // down to k = 1e-6): agreement to 1e-6 of the largest entry is what double precision
        // leaves, while another Mach's instance differs by percents
        let largest = k_0.iter().flatten().map(|s| s.abs()).fold(0.0, f64::max);
        for (row_d, row_0) in k_d.iter().zip(&k_0) {
            for (d, s) in row_d.iter().zip(row_0) {
                assert!(
                    (*d - *s).abs() <= 1e-6 * largest,
                    "{d:?} against {s:?} (largest {largest:e})"
                );
            }
        }
        // output c_l, input θ
        k_d[0][1].re
    };
    let ratio = lift_slope(0.3) / lift_slope(0.6);
    let prandtl_glauert = (1.0f64 - 0.6 * 0.6).sqrt().recip() / (1.0f64 - 0.3 * 0.3).sqrt().recip();
    assert!(
        (ratio * prandtl_glauert - 1.0).abs() < 0.05,
        "lift slopes 0.3/0.6: {ratio}, Prandtl–Glauert {}",
        1.0 / prandtl_glauert
    );
    let without_mach = parse_discretize_options(Some(&json!({
        "method": "zoh", "sampling_time": 1e-3, "velocity": 100.0, "reference_length": 0.5
    })))
    .expect("valid options");
    let refused = run_discretize(&model, &without_mach, "model_id", &NoMonitor)
        .expect_err("no mach for a parametric model");
    assert!(format!("{refused:?}").contains("mach"), "{refused:?}");
}

/// The lower bound of eq. (36) that every discrete model meets (paper 004 §5): at ω_N,
/// K_d(−1) is real and R(iω_N) = −2i/π, so K(iω_N) − R·K_d(−1) keeps Re K(iω_N) whatever
/// K_d is, and σ_max of a complex matrix is at least that of its real part.
fn nyquist_bound(continuous: &Value, h: f64) -> f64 {
    let points = 8000;
    let nyquist = PI / h;
    let peak = (0..points)
        .map(|k| {
            let w = (k as f64 + 0.5) * nyquist / points as f64;
            sigma_max(&to_mat(&dense_response(continuous, C::new(0.0, w))))
        })
        .fold(0.0f64, f64::max);
    let at_nyquist = dense_response(continuous, C::new(0.0, nyquist));
    let real: Vec<Vec<C>> = at_nyquist
        .iter()
        .map(|row| row.iter().map(|x| c(x.re)).collect())
        .collect();
    sigma_max(&to_mat(&real)) / peak
}

/// A lightly damped 2 × 2 controller of `modes` modes (ζ = 0.02–0.05) with random B, C and a
/// small D, from a fixed seed.
fn lightly_damped_controller(seed: u64, frequencies: &[f64]) -> Value {
    let mut rng = seed;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let n = 2 * frequencies.len();
    let mut a = vec![vec![0.0; n]; n];
    for (k, w) in frequencies.iter().enumerate() {
        let (i, j) = (2 * k, 2 * k + 1);
        let zeta = 0.035 + 0.015 * next();
        a[i][i] = -zeta * w;
        a[j][j] = -zeta * w;
        a[i][j] = w * (1.0f64 - zeta * zeta).sqrt();
        a[j][i] = -a[i][j];
    }
    let b: Vec<Vec<f64>> = (0..n).map(|_| vec![next(), next()]).collect();
    let cm: Vec<Vec<f64>> = (0..2).map(|_| (0..n).map(|_| next()).collect()).collect();
    let d = vec![
        vec![0.1 * next(), 0.1 * next()],
        vec![0.1 * next(), 0.1 * next()],
    ];
    json!({"name": "controller10", "time": "continuous", "frequency_unit": "rad/s",
           "A": a, "B": b, "C": cm, "D": d})
}

/// Issue 21 item 3: 10-state lightly damped 2 × 2 controllers (modes at 2.5, 7, 13, 24 and
/// 41 rad/s) at h = 0.04 s (ω_N = 78.5 rad/s). The Loewner-driven model with 10 states must
/// come within 20 % of the Nyquist bound, as on controller8 (measured: 1.68e-2 against a bound
/// of 1.63e-2 and 1.52e-2 against 1.32e-2; before the fit was seeded with the holds' poles the
/// first was 0.144, worse than the first-order hold's 0.105).
#[test]
fn loewner_driven_reaches_the_nyquist_bound_on_a_10_state_controller() {
    let h = 0.04;
    for seed in [0x9E37_79B9_7F4A_7C15u64, 0xD1B5_4A32_D192_ED03] {
        let model = lightly_damped_controller(seed, &[2.5, 7.0, 13.0, 24.0, 41.0]);
        let bound = nyquist_bound(&model, h);
        let ss = discretized(&model, json!({"sampling_time": h}));
        let n = matrix(&ss["A"]).len();
        let e = eq36(&model, &ss, h);
        let exact: Vec<f64> = ["zoh", "foh", "tustin"]
            .iter()
            .map(|m| {
                eq36(
                    &model,
                    &discretized(&model, json!({"sampling_time": h, "method": m})),
                    h,
                )
            })
            .collect();
        println!("seed {seed:x}: {n} states, eq. 36 = {e:.3e}, bound {bound:.3e}, exact {exact:?}");
        assert!(n <= 10, "{n} states");
        assert!(largest_modulus(&ss) < 1.0);
        assert!(e <= 1.2 * bound, "eq. 36 = {e:.3e}, bound {bound:.3e}");
        assert!(exact.iter().all(|&x| e < x), "{e} against {exact:?}");
    }
}
