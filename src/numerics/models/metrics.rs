//! Accuracy measures of a model against data: the normalized response error of paper 001
//! eq. (53) and the largest entrywise absolute error.

use faer::{c64, Mat};

/// sqrt(Σₖ‖H(sₖ) − Ĥ(sₖ)‖²_F / Σₖ‖H(sₖ)‖²_F).
pub fn normalized_error(reference: &[Mat<c64>], model: &[Mat<c64>]) -> f64 {
    let mut error = 0.0;
    let mut norm = 0.0;
    for (h, m) in reference.iter().zip(model) {
        for j in 0..h.ncols() {
            for i in 0..h.nrows() {
                error += (h[(i, j)] - m[(i, j)]).norm_sqr();
                norm += h[(i, j)].norm_sqr();
            }
        }
    }
    if norm == 0.0 {
        return error.sqrt();
    }
    (error / norm).sqrt()
}

/// maxₖ maxᵢⱼ |H(sₖ)ᵢⱼ − Ĥ(sₖ)ᵢⱼ|.
pub fn max_abs_error(reference: &[Mat<c64>], model: &[Mat<c64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (h, m) in reference.iter().zip(model) {
        for j in 0..h.ncols() {
            for i in 0..h.nrows() {
                worst = worst.max((h[(i, j)] - m[(i, j)]).norm());
            }
        }
    }
    worst
}
