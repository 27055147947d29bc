//! Generalized aerodynamic forces between sampled reduced frequencies for the p-k method: a
//! natural cubic spline in k (not ln k, so that k = 0 is an ordinary point) of every entry's
//! real and imaginary part, extended linearly beyond the first and last samples with the
//! spline's end slopes (NASTRAN interpolates QHH in k the same way, by splines over the
//! MKAERO reduced frequencies).

use faer::{c64, Mat};

use crate::numerics::Error;

/// One cubic spline per real series: knots, values and second derivatives.
#[derive(Debug, Clone)]
struct Spline {
    y: Vec<f64>,
    second: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct SampledForces {
    k: Vec<f64>,
    rows: usize,
    cols: usize,
    /// per entry (i, j) row-major: the real part's then the imaginary part's spline
    splines: Vec<(Spline, Spline)>,
}

impl SampledForces {
    /// `values[m]` at `k[m]` (strictly increasing, ≥ 0, at least 2): the first `rows` × `cols`
    /// block of each, rows multiplied by `row_scale`.
    pub fn new(
        k: &[f64],
        values: &[Mat<c64>],
        rows: usize,
        cols: usize,
        row_scale: &[f64],
    ) -> Result<SampledForces, Error> {
        if k.len() < 2 || values.len() != k.len() {
            return Err(Error::InvalidData(
                "the p-k method needs the forces at two reduced frequencies at least".into(),
            ));
        }
        let mut splines = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                let re: Vec<f64> = values.iter().map(|h| row_scale[i] * h[(i, j)].re).collect();
                let im: Vec<f64> = values.iter().map(|h| row_scale[i] * h[(i, j)].im).collect();
                splines.push((natural_spline(k, re), natural_spline(k, im)));
            }
        }
        Ok(SampledForces {
            k: k.to_vec(),
            rows,
            cols,
            splines,
        })
    }

    pub fn range(&self) -> (f64, f64) {
        (self.k[0], self.k[self.k.len() - 1])
    }

    /// The smallest positive sampled k.
    pub fn smallest_positive(&self) -> f64 {
        self.k.iter().copied().find(|&k| k > 0.0).unwrap_or(1e-6)
    }

    pub fn at(&self, k: f64) -> Mat<c64> {
        let (interval, t) = self.locate(k);
        Mat::from_fn(self.rows, self.cols, |i, j| {
            let (re, im) = &self.splines[i * self.cols + j];
            c64::new(
                self.evaluate(re, interval, t),
                self.evaluate(im, interval, t),
            )
        })
    }

    /// The interval [k_m, k_{m+1}] holding k (the end ones beyond the samples) and k itself.
    fn locate(&self, k: f64) -> (usize, f64) {
        let n = self.k.len();
        let m = self.k.partition_point(|&x| x <= k);
        (m.clamp(1, n - 1) - 1, k)
    }

    fn evaluate(&self, s: &Spline, m: usize, x: f64) -> f64 {
        let n = self.k.len();
        let (x0, x1) = (self.k[m], self.k[m + 1]);
        let h = x1 - x0;
        let slope = |at_end: bool| {
            // derivative of the spline at the first or last knot
            if at_end {
                (s.y[n - 1] - s.y[n - 2]) / h + h * (2.0 * s.second[n - 1] + s.second[n - 2]) / 6.0
            } else {
                (s.y[1] - s.y[0]) / h - h * (2.0 * s.second[0] + s.second[1]) / 6.0
            }
        };
        if x < self.k[0] {
            return s.y[0] + slope(false) * (x - self.k[0]);
        }
        if x > self.k[n - 1] {
            return s.y[n - 1] + slope(true) * (x - self.k[n - 1]);
        }
        let a = (x1 - x) / h;
        let b = (x - x0) / h;
        a * s.y[m]
            + b * s.y[m + 1]
            + ((a * a * a - a) * s.second[m] + (b * b * b - b) * s.second[m + 1]) * h * h / 6.0
    }
}

/// Second derivatives of the natural cubic spline through (x, y) (zero at both ends), by the
/// tridiagonal (Thomas) elimination of the continuity of first derivatives.
fn natural_spline(x: &[f64], y: Vec<f64>) -> Spline {
    let n = x.len();
    let mut second = vec![0.0; n];
    if n > 2 {
        let mut diag = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        let mut upper = vec![0.0; n];
        for i in 1..n - 1 {
            let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
            let lower = h0 / 6.0;
            diag[i] = (h0 + h1) / 3.0;
            upper[i] = h1 / 6.0;
            rhs[i] = (y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0;
            if i > 1 {
                let w = lower / diag[i - 1];
                diag[i] -= w * upper[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
        }
        for i in (1..n - 1).rev() {
            let next = if i + 1 < n - 1 { second[i + 1] } else { 0.0 };
            second[i] = (rhs[i] - upper[i] * next) / diag[i];
        }
    }
    Spline { y, second }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cubic spline reproduces a quadratic closely and a straight line exactly; the end
    /// extension is linear.
    #[test]
    fn spline_interpolates_smooth_functions() {
        let k: Vec<f64> = (0..41).map(|i| 0.05 * i as f64).collect();
        let values: Vec<Mat<c64>> = k
            .iter()
            .map(|&x| Mat::from_fn(1, 1, |_, _| c64::new(2.0 * x + 1.0, (3.0 * x).sin())))
            .collect();
        let f = SampledForces::new(&k, &values, 1, 1, &[1.0]).unwrap();
        // Away from the ends the O(h⁴) accuracy of a cubic spline; within a few knots of an end
        // the natural condition S'' = 0 (where sin'' is not 0) costs O(h²·|f''|), h = 0.05.
        let h = 0.05;
        for &(x, near_end) in &[(0.013, true), (0.5, false), (1.234, false), (1.99, true)] {
            let q = f.at(x)[(0, 0)];
            assert!((q.re - (2.0 * x + 1.0)).abs() < 1e-12, "{x}: {}", q.re);
            let bound = if near_end { h * h * 9.0 } else { 1e-4 };
            assert!((q.im - (3.0 * x).sin()).abs() < bound, "{x}: {}", q.im);
        }
        let beyond = f.at(2.5)[(0, 0)];
        assert!((beyond.re - 6.0).abs() < 1e-9);
    }
}
