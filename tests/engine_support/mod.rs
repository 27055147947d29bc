//! Shared by the engine and command-line tests: reference data, and an evaluation of returned
//! matrices that is independent of the engine (a plain complex Gaussian elimination).
#![allow(dead_code, clippy::needless_range_loop)]

use serde_json::Value;

use aerorom::contract::dataset::{validate_dataset, Dataset};
use aerorom::contract::parse_json_lenient;

pub fn data_path(name: &str) -> String {
    format!("{}/../shared/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

pub fn load_json(name: &str) -> Value {
    let bytes = std::fs::read(data_path(name)).expect("reference data in ../shared/data");
    parse_json_lenient(&bytes).expect("reference data is JSON")
}

pub fn load_dataset(name: &str) -> Dataset {
    validate_dataset(&load_json(name)).expect("reference data is a valid dataset")
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct C {
    pub re: f64,
    pub im: f64,
}

impl C {
    pub fn new(re: f64, im: f64) -> C {
        C { re, im }
    }
    pub fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    pub fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
    pub fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    pub fn div(self, o: C) -> C {
        let d = o.re * o.re + o.im * o.im;
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    pub fn scale(self, x: f64) -> C {
        C::new(self.re * x, self.im * x)
    }
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
}

pub fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .map(|rows| {
            rows.iter()
                .map(|r| {
                    r.as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect()
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The matrices of a state-space JSON object (API.md shape).
pub struct Matrices {
    pub e: Option<Vec<Vec<f64>>>,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    pub c: Vec<Vec<f64>>,
    pub d: Vec<Vec<f64>>,
    pub d1: Option<Vec<Vec<f64>>>,
    pub d2: Option<Vec<Vec<f64>>>,
}

impl Matrices {
    pub fn from_json(v: &Value) -> Matrices {
        let optional = |key: &str| (!v[key].is_null()).then(|| matrix(&v[key]));
        Matrices {
            e: optional("E"),
            a: matrix(&v["A"]),
            b: matrix(&v["B"]),
            c: matrix(&v["C"]),
            d: matrix(&v["D"]),
            d1: optional("D1"),
            d2: optional("D2"),
        }
    }

    /// C (sE − A)⁻¹ B + D + D1 s + D2 s² by Gaussian elimination with partial pivoting.
    pub fn eval(&self, s: C) -> Vec<Vec<C>> {
        let n = self.a.len();
        let n_u = self.d[0].len();
        let n_y = self.d.len();
        // augmented system [sE − A | B]
        let mut m: Vec<Vec<C>> = (0..n)
            .map(|i| {
                let mut row: Vec<C> = (0..n)
                    .map(|j| {
                        let e = self.e.as_ref().map_or((i == j) as u8 as f64, |e| e[i][j]);
                        s.scale(e).sub(C::new(self.a[i][j], 0.0))
                    })
                    .collect();
                row.extend((0..n_u).map(|j| C::new(self.b[i][j], 0.0)));
                row
            })
            .collect();
        for k in 0..n {
            let pivot = (k..n)
                .max_by(|&x, &y| m[x][k].abs().total_cmp(&m[y][k].abs()))
                .unwrap();
            m.swap(k, pivot);
            for i in k + 1..n {
                let f = m[i][k].div(m[k][k]);
                for j in k..n + n_u {
                    m[i][j] = m[i][j].sub(f.mul(m[k][j]));
                }
            }
        }
        let mut x = vec![vec![C::new(0.0, 0.0); n_u]; n];
        for i in (0..n).rev() {
            for j in 0..n_u {
                let mut acc = m[i][n + j];
                for k in i + 1..n {
                    acc = acc.sub(m[i][k].mul(x[k][j]));
                }
                x[i][j] = acc.div(m[i][i]);
            }
        }
        (0..n_y)
            .map(|i| {
                (0..n_u)
                    .map(|j| {
                        let mut h = C::new(self.d[i][j], 0.0);
                        for k in 0..n {
                            h = h.add(x[k][j].scale(self.c[i][k]));
                        }
                        if let Some(d1) = &self.d1 {
                            h = h.add(s.scale(d1[i][j]));
                        }
                        if let Some(d2) = &self.d2 {
                            h = h.add(s.mul(s).scale(d2[i][j]));
                        }
                        h
                    })
                    .collect()
            })
            .collect()
    }
}

/// The sample point of a frequency in a unit.
pub fn point(unit: &str, f: f64) -> C {
    match unit {
        "hz" => C::new(0.0, std::f64::consts::TAU * f),
        _ => C::new(0.0, f),
    }
}

/// Sampled data of a dataset JSON as [k][i][j] complex numbers, for one sample.
pub fn samples(v: &Value, sample: usize) -> Vec<Vec<Vec<C>>> {
    let s = &v["samples"][sample];
    let re = s["re"].as_array().unwrap();
    let im = s["im"].as_array().unwrap();
    re.iter()
        .zip(im)
        .map(|(r, i)| {
            let (r, i) = (matrix(r), matrix(i));
            r.iter()
                .zip(&i)
                .map(|(rr, ii)| rr.iter().zip(ii).map(|(&a, &b)| C::new(a, b)).collect())
                .collect()
        })
        .collect()
}

/// Paper 001 eq. (53) between two response sets.
pub fn normalized_error(reference: &[Vec<Vec<C>>], model: &[Vec<Vec<C>>]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (h, m) in reference.iter().zip(model) {
        for (hr, mr) in h.iter().zip(m) {
            for (a, b) in hr.iter().zip(mr) {
                num += a.sub(*b).abs().powi(2);
                den += a.abs().powi(2);
            }
        }
    }
    (num / den).sqrt()
}

pub fn max_abs_error(reference: &[Vec<Vec<C>>], model: &[Vec<Vec<C>>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (h, m) in reference.iter().zip(model) {
        for (hr, mr) in h.iter().zip(m) {
            for (a, b) in hr.iter().zip(mr) {
                worst = worst.max(a.sub(*b).abs());
            }
        }
    }
    worst
}
