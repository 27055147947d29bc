//! Shared by every integration test: the reference data in `tests/data/`, a few analytic
//! datasets, and an evaluation of returned matrices that is independent of the engine (plain
//! complex Gaussian elimination), with the error measures of the papers.

#![allow(dead_code, clippy::needless_range_loop)]

pub mod conformance;
pub mod norms;
pub mod python;
pub mod server;

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use aerorom::contract::dataset::{validate_dataset, Dataset};
use aerorom::contract::parse_json_lenient;

/// A file of `tests/data/` (copies of `../shared/data/`, see its README).
pub fn data_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

pub fn read_data(name: &str) -> Value {
    let bytes = std::fs::read(data_path(name)).expect("reference data in tests/data");
    parse_json_lenient(&bytes).expect("reference data is JSON")
}

pub fn load_dataset(name: &str) -> Dataset {
    validate_dataset(&read_data(name)).expect("reference data is a valid dataset")
}

/// A small SISO dataset of H(s) = 0.5 + 1/(s + 1) + 2/(s² + 0.4 s + 4) (3 states), rad/s.
pub fn siso_dataset(name: &str) -> Value {
    let freqs: Vec<f64> = (0..40).map(|k| 0.05 * f64::from(k) * 2.0).collect();
    let (mut re, mut im) = (Vec::new(), Vec::new());
    for &w in &freqs {
        let s = C::new(0.0, w);
        let h = C::new(0.5, 0.0)
            + C::new(1.0, 0.0) / (s + C::new(1.0, 0.0))
            + C::new(2.0, 0.0) / (s * s + s * C::new(0.4, 0.0) + C::new(4.0, 0.0));
        re.push(json!([[h.re]]));
        im.push(json!([[h.im]]));
    }
    json!({
        "name": name, "frequency_unit": "rad/s", "frequencies": freqs,
        "samples": [{"re": re, "im": im}]
    })
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct C {
    pub re: f64,
    pub im: f64,
}

impl C {
    pub const ZERO: C = C { re: 0.0, im: 0.0 };
    pub fn new(re: f64, im: f64) -> C {
        C { re, im }
    }
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    pub fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
    pub fn scale(self, x: f64) -> C {
        C::new(self.re * x, self.im * x)
    }
    pub fn conj(self) -> C {
        C::new(self.re, -self.im)
    }
}

impl std::ops::Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
}
impl std::ops::Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
}
impl std::ops::Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl std::ops::Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        let d = o.norm_sqr();
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
}

pub fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .map(|rows| {
            rows.iter()
                .map(|r| {
                    r.as_array()
                        .expect("row")
                        .iter()
                        .map(|x| x.as_f64().expect("number"))
                        .collect()
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The sample point of a frequency in a unit: s = i·ω (rad/s, reduced) or 2πi·f (hz).
pub fn sample_point(unit: &str, f: f64) -> C {
    match unit {
        "hz" => C::new(0.0, std::f64::consts::TAU * f),
        _ => C::new(0.0, f),
    }
}

/// H(s) = C (sE − A)⁻¹ B + D + D1 s + D2 s² of a state-space body, by dense Gaussian
/// elimination with partial pivoting: independent of the service's modal evaluation.
#[allow(clippy::needless_range_loop)] // index loops read like the textbook elimination
pub fn dense_response(ss: &Value, s: C) -> Vec<Vec<C>> {
    let a = matrix(&ss["A"]);
    let b = matrix(&ss["B"]);
    let c = matrix(&ss["C"]);
    let d = matrix(&ss["D"]);
    let n = a.len();
    let (ny, nu) = (d.len(), d.first().map_or(0, Vec::len));
    let e = if ss["E"].is_null() {
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
            .collect()
    } else {
        matrix(&ss["E"])
    };
    // M = sE − A, right-hand sides B.
    let mut m: Vec<Vec<C>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| s * C::new(e[i][j], 0.0) - C::new(a[i][j], 0.0))
                .collect()
        })
        .collect();
    let mut x: Vec<Vec<C>> = (0..n)
        .map(|i| (0..nu).map(|j| C::new(b[i][j], 0.0)).collect())
        .collect();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .expect("pivot");
        m.swap(k, p);
        x.swap(k, p);
        for i in k + 1..n {
            let f = m[i][k] / m[k][k];
            for j in k..n {
                let t = m[k][j];
                m[i][j] = m[i][j] - f * t;
            }
            for j in 0..nu {
                let t = x[k][j];
                x[i][j] = x[i][j] - f * t;
            }
        }
    }
    for k in (0..n).rev() {
        for j in 0..nu {
            let mut acc = x[k][j];
            for l in k + 1..n {
                acc = acc - m[k][l] * x[l][j];
            }
            x[k][j] = acc / m[k][k];
        }
    }
    let poly = |key: &str, power: C| -> Vec<Vec<C>> {
        let p = matrix(&ss[key]);
        (0..ny)
            .map(|i| {
                (0..nu)
                    .map(|j| p.get(i).map_or(C::ZERO, |row| C::new(row[j], 0.0) * power))
                    .collect()
            })
            .collect()
    };
    let (d1, d2) = (poly("D1", s), poly("D2", s * s));
    (0..ny)
        .map(|i| {
            (0..nu)
                .map(|j| {
                    let mut h = C::new(d[i][j], 0.0) + d1[i][j] + d2[i][j];
                    for k in 0..n {
                        h = h + C::new(c[i][k], 0.0) * x[k][j];
                    }
                    h
                })
                .collect()
        })
        .collect()
}

/// A flexible 3 × 2 model with an input delay (paper 004 §2), sampled at `n` frequencies in
/// rad/s: irrational, so that block directions give a large pencil (3n × 2n) of full rank.
pub fn delayed_dataset(n: usize) -> Value {
    let frequencies: Vec<f64> = (0..n).map(|k| 0.01 + 40.0 * k as f64 / n as f64).collect();
    let (mut re, mut im) = (Vec::new(), Vec::new());
    for &w in &frequencies {
        let s = C::new(0.0, w);
        let delay = C::new((0.2 * w).cos(), -(0.2 * w).sin());
        let mut h_re = vec![vec![0.0; 2]; 3];
        let mut h_im = vec![vec![0.0; 2]; 3];
        for i in 0..3 {
            for j in 0..2 {
                let mut h = C::ZERO;
                for mode in 0..12 {
                    let wn = 1.0 + 3.0 * mode as f64;
                    let gain = ((i + 1) as f64 * (mode + j + 1) as f64).sin();
                    h = h + C::new(gain, 0.0)
                        / (s * s + s * C::new(0.04 * wn, 0.0) + C::new(wn * wn, 0.0));
                }
                let h = h * delay;
                h_re[i][j] = h.re;
                h_im[i][j] = h.im;
            }
        }
        re.push(h_re);
        im.push(h_im);
    }
    json!({"name": "busy", "frequency_unit": "rad/s", "frequencies": frequencies,
           "samples": [{"re": re, "im": im}]})
}

/// Hᵢⱼ · factor(i, j): data in other units.
pub fn scale_entries(h: &[Vec<C>], factor: impl Fn(usize, usize) -> f64) -> Vec<Vec<C>> {
    h.iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, c)| c.scale(factor(i, j)))
                .collect()
        })
        .collect()
}

/// `re`/`im` arrays `[n_f][n_y][n_u]` as complex matrices.
pub fn response(re: &Value, im: &Value) -> Vec<Vec<Vec<C>>> {
    let (re, im) = (re.as_array().expect("re"), im.as_array().expect("im"));
    re.iter()
        .zip(im)
        .map(|(r, i)| {
            matrix(r)
                .into_iter()
                .zip(matrix(i))
                .map(|(rr, ii)| rr.into_iter().zip(ii).map(|(a, b)| C::new(a, b)).collect())
                .collect()
        })
        .collect()
}

/// Paper 001 eq. (53): sqrt(Σ‖H − Ĥ‖²_F / Σ‖H‖²_F).
pub fn normalized_error(reference: &[Vec<Vec<C>>], model: &[Vec<Vec<C>>]) -> f64 {
    let (mut err, mut norm) = (0.0, 0.0);
    for (h, m) in reference.iter().zip(model) {
        for (hr, mr) in h.iter().zip(m) {
            for (a, b) in hr.iter().zip(mr) {
                err += (*a - *b).norm_sqr();
                norm += a.norm_sqr();
            }
        }
    }
    (err / norm).sqrt()
}

/// Largest per-frequency relative difference ‖a(s) − b(s)‖_F / ‖b(s)‖_F of two responses.
pub fn max_relative_difference(a: &[Vec<Vec<C>>], b: &[Vec<Vec<C>>]) -> f64 {
    assert_eq!(a.len(), b.len(), "number of frequencies");
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        let (mut diff, mut norm) = (0.0, 0.0);
        for (xr, yr) in x.iter().zip(y) {
            for (p, q) in xr.iter().zip(yr) {
                diff += (*p - *q).norm_sqr();
                norm += q.norm_sqr();
            }
        }
        worst = worst.max((diff / norm.max(f64::MIN_POSITIVE)).sqrt());
    }
    worst
}

/// The sampled data of sample `k` of a dataset body, as complex matrices.
pub fn samples(dataset: &Value, k: usize) -> Vec<Vec<Vec<C>>> {
    let s = &dataset["samples"][k];
    response(&s["re"], &s["im"])
}

/// The response of a state-space body at every frequency of a list, in `unit`.
pub fn responses(ss: &Value, unit: &str, frequencies: &[f64]) -> Vec<Vec<Vec<C>>> {
    frequencies
        .iter()
        .map(|&f| dense_response(ss, sample_point(unit, f)))
        .collect()
}

/// The frequencies of a dataset body.
pub fn frequencies(dataset: &Value) -> Vec<f64> {
    dataset["frequencies"]
        .as_array()
        .expect("frequencies")
        .iter()
        .map(|f| f.as_f64().expect("number"))
        .collect()
}

/// maxₖ maxᵢⱼ |H(sₖ)ᵢⱼ − Ĥ(sₖ)ᵢⱼ|.
pub fn max_abs_error(reference: &[Vec<Vec<C>>], model: &[Vec<Vec<C>>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (h, m) in reference.iter().zip(model) {
        for (hr, mr) in h.iter().zip(m) {
            for (a, b) in hr.iter().zip(mr) {
                worst = worst.max((*a - *b).abs());
            }
        }
    }
    worst
}

/// The poles of a state-space body computed here from its A (and E): the eigenvalues of A, or
/// of E⁻¹A for a descriptor model with an invertible E. Not the list the service reports.
pub fn poles_of(ss: &Value) -> Vec<C> {
    let a = matrix(&ss["A"]);
    let n = a.len();
    let mut m = faer::Mat::<f64>::from_fn(n, n, |i, j| a[i][j]);
    if !ss["E"].is_null() {
        let e = matrix(&ss["E"]);
        let e = faer::Mat::<f64>::from_fn(n, n, |i, j| e[i][j]);
        use faer::linalg::solvers::Solve;
        m = e.partial_piv_lu().solve(&m);
    }
    m.eigenvalues()
        .expect("eigenvalues")
        .into_iter()
        .map(|z| C::new(z.re, z.im))
        .collect()
}

/// Stable in continuous time: every pole computed here in the open left half plane.
pub fn is_stable(ss: &Value) -> bool {
    poles_of(ss).iter().all(|p| p.re < 0.0)
}

/// ‖A − B‖_F / ‖A‖_F of two complex matrices.
pub fn relative_frobenius(reference: &[Vec<C>], model: &[Vec<C>]) -> f64 {
    let mut error = 0.0;
    let mut norm = 0.0;
    for (hr, mr) in reference.iter().zip(model) {
        for (h, m) in hr.iter().zip(mr) {
            error += (*h - *m).norm_sqr();
            norm += h.norm_sqr();
        }
    }
    (error / norm).sqrt()
}

/// The dataset body without the frequency at index `k`.
pub fn without_frequency(dataset: &Value, k: usize) -> Value {
    let mut out = dataset.clone();
    let drop = |v: &Value| -> Value {
        let mut a = v.as_array().expect("array").clone();
        a.remove(k);
        Value::Array(a)
    };
    out["frequencies"] = drop(&dataset["frequencies"]);
    let samples: Vec<Value> = dataset["samples"]
        .as_array()
        .expect("samples")
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s["re"] = drop(&s["re"]);
            s["im"] = drop(&s["im"]);
            s
        })
        .collect();
    out["samples"] = Value::Array(samples);
    out
}

/// Issue 8's figures, computed here: the worst relative error at the data, and the worst at
/// each interior frequency of a model refitted by `realize` without it (leave one out), both
/// evaluated by dense elimination on the returned matrices.
pub fn fit_and_held_out(dataset: &Value, realize: &dyn Fn(&Value) -> Value) -> (f64, f64) {
    let unit = dataset["frequency_unit"]
        .as_str()
        .unwrap_or("rad/s")
        .to_string();
    let freqs = frequencies(dataset);
    let data = samples(dataset, 0);
    let full = realize(dataset);
    let fit = freqs
        .iter()
        .zip(&data)
        .map(|(&f, h)| relative_frobenius(h, &dense_response(&full, sample_point(&unit, f))))
        .fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..freqs.len()).collect();
    order.sort_by(|&a, &b| freqs[a].total_cmp(&freqs[b]));
    let held = order[1..order.len() - 1]
        .iter()
        .map(|&k| {
            let model = realize(&without_frequency(dataset, k));
            relative_frobenius(
                &data[k],
                &dense_response(&model, sample_point(&unit, freqs[k])),
            )
        })
        .fold(0.0, f64::max);
    (fit, held)
}

/// A dataset body from frequencies and complex samples.
pub fn dataset_body(unit: &str, frequencies: &[f64], values: &[Vec<Vec<C>>]) -> Value {
    let part = |f: fn(&C) -> f64| -> Vec<Vec<Vec<f64>>> {
        values
            .iter()
            .map(|h| h.iter().map(|r| r.iter().map(f).collect()).collect())
            .collect()
    };
    json!({"frequency_unit": unit, "frequencies": frequencies,
           "samples": [{"re": part(|z| z.re), "im": part(|z| z.im)}]})
}

/// `options` are refused by the realize options parser with a 422 that names `field`.
pub fn assert_options_refused_at(options: &Value, field: &str) {
    let problem =
        aerorom::contract::options::parse_realize_options(Some(options)).expect_err("refused");
    assert_eq!(problem.status, 422, "{options}");
    assert!(
        problem.errors.iter().any(|e| e.field == field),
        "{options}: {:?}",
        problem.errors
    );
}

/// H(s, M) = r(M)/(s + 1), r(M) = 1/(1.3 − M), at 7 Chebyshev–Lobatto Mach numbers of
/// [0.1, 0.7] and 13 frequencies (rad/s) from 0.1 to 10: a model over Mach whose one pole is
/// exact at every Mach and whose residue is interpolated in Mach has, left out at interior node
/// m, the normalized error (paper 001 eq. 53) |L_m(M_m) − r(M_m)|/|r(M_m)| at every frequency,
/// L_m the Lagrange interpolant of r at the other six nodes. `expected_held_out` is the worst
/// over the five interior nodes (the ends would be extrapolated): 4.18·10⁻⁴, well above the
/// fits' rounding.
pub struct OnePoleOverMach {
    pub dataset: Value,
    pub expected_held_out: f64,
}

pub fn one_pole_over_mach() -> OnePoleOverMach {
    let nodes = 7;
    let mach: Vec<f64> = (0..nodes)
        .map(|k| 0.4 - 0.3 * (std::f64::consts::PI * k as f64 / (nodes - 1) as f64).cos())
        .collect();
    let r = |m: f64| 1.0 / (1.3 - m);
    let omegas: Vec<f64> = (0..13).map(|k| 10f64.powf(-1.0 + k as f64 / 6.0)).collect();
    let samples: Vec<Value> = mach
        .iter()
        .map(|&m| {
            let part = |f: &dyn Fn(f64) -> f64| -> Value {
                json!(omegas.iter().map(|&w| vec![vec![f(w)]]).collect::<Vec<_>>())
            };
            let re = part(&|w| r(m) / (1.0 + w * w));
            let im = part(&|w| -r(m) * w / (1.0 + w * w));
            json!({"mach": m, "re": re, "im": im})
        })
        .collect();
    let dataset = json!({"name": "r(M)/(s + 1)", "frequency_unit": "rad/s",
                         "frequencies": omegas, "parameter": "mach", "samples": samples});
    let lagrange_without = |left_out: usize| {
        let x = mach[left_out];
        (0..nodes)
            .filter(|&j| j != left_out)
            .map(|j| {
                let basis: f64 = (0..nodes)
                    .filter(|&i| i != j && i != left_out)
                    .map(|i| (x - mach[i]) / (mach[j] - mach[i]))
                    .product();
                r(mach[j]) * basis
            })
            .sum::<f64>()
    };
    let expected_held_out = (1..nodes - 1)
        .map(|m| (lagrange_without(m) - r(mach[m])).abs() / r(mach[m]))
        .fold(0.0, f64::max);
    OnePoleOverMach {
        dataset,
        expected_held_out,
    }
}

impl OnePoleOverMach {
    /// The model's `quality` reports the expected leave-one-Mach-out error (to 10⁻⁶ relative)
    /// and a stable model.
    pub fn check_held_out(&self, quality: &Value) {
        let expected = self.expected_held_out;
        let held_out = &quality["validation_error"];
        assert_eq!(held_out["method"], "leave_one_mach_out", "{quality}");
        let value = held_out["value"]
            .as_f64()
            .expect("a leave-one-Mach-out error");
        println!("leave-one-Mach-out {value:.6e}, interpolation error {expected:.6e}");
        assert!(
            expected > 1e-6,
            "the check needs an error above rounding: {expected}"
        );
        assert!(
            (value - expected).abs() <= 1e-6 * expected,
            "{value} against {expected}"
        );
        assert_eq!(quality["stable"], true, "{quality}");
    }
}
