//! Shape-preserving piecewise cubic Hermite interpolation (Fritsch & Carlson 1980, SIAM J.
//! Numer. Anal. 17(2)): between two samples it never overshoots them, unlike a rational fit.

use faer::{c64, Mat};

/// Every entry of the sampled matrices, real and imaginary parts apart, interpolated at `at`
/// in the variable ln ω (ω ascending, > 0) — or ω itself where the grid starts at zero.
pub fn interpolate(omegas: &[f64], values: &[Mat<c64>], at: &[f64]) -> Vec<Mat<c64>> {
    let (n_y, n_u) = values.first().map_or((0, 0), |h| (h.nrows(), h.ncols()));
    let logarithmic = omegas.first().is_some_and(|w| *w > 0.0);
    let x: Vec<f64> = omegas
        .iter()
        .map(|&w| if logarithmic { w.ln() } else { w })
        .collect();
    let t: Vec<f64> = at
        .iter()
        .map(|&w| if logarithmic { w.ln() } else { w })
        .collect();
    let mut out = vec![Mat::<c64>::zeros(n_y, n_u); at.len()];
    for i in 0..n_y {
        for j in 0..n_u {
            let re: Vec<f64> = values.iter().map(|h| h[(i, j)].re).collect();
            let im: Vec<f64> = values.iter().map(|h| h[(i, j)].im).collect();
            let (re_at, im_at) = (pchip(&x, &re, &t), pchip(&x, &im, &t));
            for (k, m) in out.iter_mut().enumerate() {
                m[(i, j)] = c64::new(re_at[k], im_at[k]);
            }
        }
    }
    out
}

/// Fritsch–Carlson slopes: the harmonic mean of the neighbouring secants where they agree in
/// sign, zero at a local extremum (which is what keeps the interpolant within the data).
fn slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let secant: Vec<f64> = (0..n - 1)
        .map(|k| (y[k + 1] - y[k]) / (x[k + 1] - x[k]))
        .collect();
    let mut d = vec![0.0; n];
    if n == 2 {
        return vec![secant[0]; 2];
    }
    for k in 1..n - 1 {
        let (a, b) = (secant[k - 1], secant[k]);
        if a * b > 0.0 {
            let (h0, h1) = (x[k] - x[k - 1], x[k + 1] - x[k]);
            let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
            d[k] = (w1 + w2) / (w1 / a + w2 / b);
        }
    }
    d[0] = end_slope(x[1] - x[0], x[2] - x[1], secant[0], secant[1]);
    d[n - 1] = end_slope(
        x[n - 1] - x[n - 2],
        x[n - 2] - x[n - 3],
        secant[n - 2],
        secant[n - 3],
    );
    d
}

/// The three-point end formula, limited so that it keeps the secant's sign and size.
fn end_slope(h0: f64, h1: f64, s0: f64, s1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
    if d * s0 <= 0.0 {
        0.0
    } else if s0 * s1 <= 0.0 && d.abs() > 3.0 * s0.abs() {
        3.0 * s0
    } else {
        d
    }
}

fn pchip(x: &[f64], y: &[f64], at: &[f64]) -> Vec<f64> {
    if x.len() < 2 {
        return vec![y.first().copied().unwrap_or(0.0); at.len()];
    }
    let d = slopes(x, y);
    at.iter()
        .map(|&t| {
            let k = match x.partition_point(|&v| v <= t) {
                0 => 0,
                p => (p - 1).min(x.len() - 2),
            };
            let h = x[k + 1] - x[k];
            let s = (t - x[k]) / h;
            let (h00, h10) = (
                2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                s.powi(3) - 2.0 * s * s + s,
            );
            let (h01, h11) = (-2.0 * s.powi(3) + 3.0 * s * s, s.powi(3) - s * s);
            h00 * y[k] + h10 * h * d[k] + h01 * y[k + 1] + h11 * h * d[k + 1]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cubic is reproduced where the Fritsch–Carlson slopes equal its derivative (at the
    /// nodes of a monotone cubic with equal spacing the harmonic mean is not exact, so the
    /// check is on the properties instead): it interpolates the data, it is monotone between
    /// monotone data, and it stays within the data's range.
    #[test]
    fn interpolates_without_overshoot() {
        let x: Vec<f64> = (0..8).map(|k| k as f64).collect();
        let y = [0.0, 0.0, 1.0, 1.0, 1.0, 3.0, 3.5, 3.5];
        let fine: Vec<f64> = (0..=700).map(|k| k as f64 * 0.01).collect();
        let v = pchip(&x, &y, &fine);
        for w in v.windows(2) {
            assert!(w[1] >= w[0] - 1e-14, "not monotone");
        }
        assert!(v.iter().all(|&a| (-1e-14..=3.5 + 1e-14).contains(&a)));
        let at_nodes = pchip(&x, &y, &x);
        for (a, b) in at_nodes.iter().zip(&y) {
            assert!((a - b).abs() < 1e-14);
        }
        // a straight line is reproduced exactly
        let line: Vec<f64> = x.iter().map(|t| 2.0 * t - 1.0).collect();
        for (t, a) in fine.iter().zip(pchip(&x, &line, &fine)) {
            assert!((a - (2.0 * t - 1.0)).abs() < 1e-12);
        }
    }
}
