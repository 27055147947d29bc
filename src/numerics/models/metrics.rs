//! Accuracy measures of a model against data: the normalized response error of paper 001
//! eq. (53) and the largest entrywise absolute error. Sums are scaled by the largest magnitude
//! so that data of 1e-300 or 1e300 neither underflow nor overflow when squared.

use faer::{c64, Mat};

use crate::numerics::Error;

/// sqrt(Σₖ‖H(sₖ) − Ĥ(sₖ)‖²_F / Σₖ‖H(sₖ)‖²_F); with zero data, the model's size.
pub fn normalized_error(reference: &[Mat<c64>], model: &[Mat<c64>]) -> Result<f64, Error> {
    let top = largest(reference).max(largest(model));
    if top == 0.0 {
        return Ok(0.0);
    }
    let mut error = 0.0;
    let mut norm = 0.0;
    for (h, m) in reference.iter().zip(model) {
        for j in 0..h.ncols() {
            for i in 0..h.nrows() {
                error += ((h[(i, j)] - m[(i, j)]) / top).norm_sqr();
                norm += (h[(i, j)] / top).norm_sqr();
            }
        }
    }
    let value = if norm == 0.0 {
        error.sqrt()
    } else {
        (error / norm).sqrt()
    };
    finite(value, "normalized error")
}

/// maxₖ maxᵢⱼ |H(sₖ)ᵢⱼ − Ĥ(sₖ)ᵢⱼ|.
pub fn max_abs_error(reference: &[Mat<c64>], model: &[Mat<c64>]) -> Result<f64, Error> {
    let mut worst: f64 = 0.0;
    for (h, m) in reference.iter().zip(model) {
        for j in 0..h.ncols() {
            for i in 0..h.nrows() {
                let e = (h[(i, j)] - m[(i, j)]).norm();
                if !e.is_finite() {
                    return finite(e, "maximum absolute error");
                }
                worst = worst.max(e);
            }
        }
    }
    Ok(worst)
}

fn largest(values: &[Mat<c64>]) -> f64 {
    values
        .iter()
        .flat_map(|h| (0..h.ncols()).flat_map(move |j| (0..h.nrows()).map(move |i| h[(i, j)])))
        .map(|z| z.re.abs().max(z.im.abs()))
        .fold(0.0, f64::max)
}

/// A NaN or an infinity in an error measure means the model's response was not finite: that
/// is an error to report, never a number to fold away.
fn finite(value: f64, what: &'static str) -> Result<f64, Error> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite(what))
    }
}

/// ‖Ĥ(sₖ) − H(sₖ)‖_F / ‖H(sₖ)‖_F at every point: the relative error of issue 8's figures (fit
/// error: the worst at the data; held-out error: the worst at left-out points). A point where
/// H vanishes is measured against the largest ‖H‖_F instead, like any point below the floor of
/// `relative_weights`.
pub fn relative_errors(reference: &[Mat<c64>], model: &[Mat<c64>]) -> Result<Vec<f64>, Error> {
    let weights = relative_weights(reference);
    reference
        .iter()
        .zip(model)
        .zip(&weights)
        .map(|((h, m), w)| finite((h - m).norm_l2() * w, "relative error"))
        .collect()
}

/// Below this fraction of the largest ‖H‖_F, a point's own norm no longer sets its weight:
/// √ε, where a relative error measured against the point's norm is mostly rounding of the data.
const RELATIVE_FLOOR: f64 = 1.490_116_119_384_765_6e-8;

/// 1/‖H(sₖ)‖_F, floored at √ε·maxₖ‖H(sₖ)‖_F: the weights that make a least-squares fit
/// minimize the relative errors of `relative_errors` (all ones for all-zero data).
pub fn relative_weights(values: &[Mat<c64>]) -> Vec<f64> {
    let top = values.iter().map(|h| h.norm_l2()).fold(0.0, f64::max);
    if !(top > 0.0 && top.is_finite()) {
        return vec![1.0; values.len()];
    }
    values
        .iter()
        .map(|h| 1.0 / h.norm_l2().max(RELATIVE_FLOOR * top))
        .collect()
}
