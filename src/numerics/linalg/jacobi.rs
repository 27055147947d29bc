//! Singular values to the rounding level of ‖M‖ by one-sided (Hestenes) Jacobi (Demmel and
//! Veselić, SIAM J. Matrix Anal. Appl. 13, 1992; LAPACK's dgesvj): faer 0.24's SVD leaves
//! errors near 1e-12·σ₁ in the tail, where Loewner ranks are decided at small tolerances.
//! faer's SVD is the warm start, so the Jacobi sweeps only clean up and converge in two or three.

use faer::{Mat, MatRef};

use crate::numerics::linalg::qr::HouseholderQr;
use crate::numerics::linalg::svd::orthonormal_columns;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::Error;

/// Sweeps before giving up: warm-started Jacobi converges quadratically, in two or three.
const MAX_SWEEPS: usize = 30;
/// Relative accuracy of every singular value when the off-diagonal cosines c satisfy
/// p·c² below it (the norms err by the squares of the cosines).
const VALUE_ACCURACY: f64 = 1e-12;
/// After MAX_SWEEPS (a large cluster of nearly equal values converges linearly), values that
/// are good to this are still far better than any rank decision needs; worse is an error.
const ACCEPTABLE_ACCURACY: f64 = 1e-6;

/// Where a sweep left the iteration.
struct SweepState {
    converged: bool,
    /// p·(largest cosine)²: the relative accuracy of the column norms as singular values
    value_accuracy: f64,
}

/// Left singular vectors (rows × p, p = min(rows, cols)) and singular values (decreasing) of
/// `m`, accurate to the rounding level of ‖M‖ for every singular value above `floor`·σ₁; the
/// ones below it (rounding noise of the data, usually) are only approximate, which saves the
/// sweeps among them.
pub fn accurate_left_svd(
    m: MatRef<'_, f64>,
    floor: f64,
    monitor: &dyn Monitor,
) -> Result<(Mat<f64>, Vec<f64>), Error> {
    let (rows, cols) = (m.nrows(), m.ncols());
    if rows == 0 || cols == 0 {
        return Ok((Mat::zeros(rows, 0), Vec::new()));
    }
    if rows <= cols {
        // Mᵀ = QR, M = RᵀQᵀ: the left singular vectors of M are the right ones of R
        let r = triangle(m.transpose());
        let (sigmas, v) = right_singular(r.as_ref(), floor, monitor)?;
        Ok((v, sigmas))
    } else {
        // M = QR: the left singular vectors of M are Q times the right ones of Rᵀ
        let qr = HouseholderQr::new(m);
        let (sigmas, v) = right_singular(qr.r().transpose(), floor, monitor)?;
        Ok((&qr.thin_q() * &v, sigmas))
    }
}

/// The p × p triangle R of the thin QR of a tall (or square) matrix.
fn triangle(tall: MatRef<'_, f64>) -> Mat<f64> {
    HouseholderQr::new(tall).r()
}

/// σ (decreasing) and the right singular vectors V of a square X: the columns of W = X·V are
/// made orthogonal by plane rotations applied to W and V alike; then σⱼ = ‖wⱼ‖.
fn right_singular(
    x: MatRef<'_, f64>,
    floor: f64,
    monitor: &dyn Monitor,
) -> Result<(Vec<f64>, Mat<f64>), Error> {
    let p = x.ncols();
    let start = x
        .thin_svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    // faer's V can lose orthogonality inside clusters of tiny singular values: restore it, so
    // that the rotations below act on X times an orthogonal matrix
    let v0 = orthonormal_columns(start.V());
    let w0 = x * &v0;
    let mut w = Columns::from(&w0);
    let mut v = Columns::from(&v0);
    let tolerance = (x.nrows() as f64).sqrt() * f64::EPSILON;
    let sigma_1 = start
        .S()
        .column_vector()
        .iter()
        .fold(0.0f64, |m, s| m.max(*s));
    // below what the floor asks for, or below rounding (a column of norm √m·ε·σ₁ is noise that
    // no rotation can make more orthogonal than its own size): not rotated
    let unresolved = (floor * sigma_1).powi(2);
    let negligible = (tolerance * sigma_1).powi(2);
    let mut accuracy = f64::INFINITY;
    for _ in 0..MAX_SWEEPS {
        check_cancelled(monitor)?;
        let state = sweep(&mut w, &mut v, tolerance, unresolved, negligible);
        accuracy = state.value_accuracy;
        if state.converged {
            break;
        }
    }
    if accuracy > ACCEPTABLE_ACCURACY {
        return Err(Error::NoConvergence("one-sided Jacobi SVD"));
    }
    let norms: Vec<f64> = (0..p).map(|j| norm(w.col(j))).collect();
    if norms.iter().any(|s| !s.is_finite()) {
        return Err(Error::NoConvergence("one-sided Jacobi SVD"));
    }
    let mut order: Vec<usize> = (0..p).collect();
    order.sort_by(|&a, &b| norms[b].total_cmp(&norms[a]));
    let sigmas = order.iter().map(|&j| norms[j]).collect();
    let vectors = Mat::from_fn(p, p, |i, k| v.col(order[k])[i]);
    Ok((sigmas, vectors))
}

/// One cyclic sweep over the column pairs of which at least one has a squared norm above
/// `unresolved`. Converged (true) by LAPACK dgesvj's test — rounding keeps computed cosines near
/// `tolerance` = √m·ε forever, so the sweep is quiet when the largest cosine is below √p times
/// that and p·(largest cosine)·(largest rotation sine) below it — or once the column norms
/// equal the singular values to VALUE_ACCURACY: inside a cluster of nearly equal singular
/// values (the noise of data) the vectors converge only linearly, the values quadratically.
fn sweep(
    w: &mut Columns,
    v: &mut Columns,
    tolerance: f64,
    unresolved: f64,
    negligible: f64,
) -> SweepState {
    let p = w.count;
    let (mut largest_cosine, mut largest_sine) = (0.0f64, 0.0f64);

    for i in 0..p {
        for j in i + 1..p {
            let (a, b, c) = {
                let (x, y) = (w.col(i), w.col(j));
                (dot(x, x), dot(y, y), dot(x, y))
            };
            if (a <= unresolved && b <= unresolved) || a.min(b) <= negligible || c == 0.0 {
                continue;
            }
            // √a·√b, not √(a·b): the product of a tiny and a large squared norm under- or
            // overflows, and the cosine with it
            let cosine = c.abs() / (a.sqrt() * b.sqrt());
            if cosine <= tolerance {
                continue;
            }
            largest_cosine = largest_cosine.max(cosine);
            let zeta = (b - a) / (2.0 * c);
            let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
            let cos = 1.0 / (1.0 + t * t).sqrt();
            let sin = cos * t;
            largest_sine = largest_sine.max(sin.abs());
            w.rotate(i, j, cos, sin);
            v.rotate(i, j, cos, sin);
        }
    }
    let size = p as f64;
    let orthogonal = largest_cosine < size.sqrt() * tolerance
        && size * largest_cosine * largest_sine < tolerance;
    let value_accuracy = size * largest_cosine * largest_cosine;
    SweepState {
        converged: orthogonal || value_accuracy < VALUE_ACCURACY,
        value_accuracy,
    }
}

/// Column-major storage with two columns borrowable at once.
struct Columns {
    data: Vec<f64>,
    len: usize,
    count: usize,
}

impl Columns {
    fn from(m: &Mat<f64>) -> Columns {
        let (len, count) = (m.nrows(), m.ncols());
        let mut data = Vec::with_capacity(len * count);
        for j in 0..count {
            data.extend(m.col(j).iter().copied());
        }
        Columns { data, len, count }
    }

    fn col(&self, j: usize) -> &[f64] {
        &self.data[j * self.len..(j + 1) * self.len]
    }

    /// (xᵢ, xⱼ) ← (cos·xᵢ − sin·xⱼ, sin·xᵢ + cos·xⱼ), i < j.
    fn rotate(&mut self, i: usize, j: usize, cos: f64, sin: f64) {
        let (head, tail) = self.data.split_at_mut(j * self.len);
        let x = &mut head[i * self.len..(i + 1) * self.len];
        let y = &mut tail[..self.len];
        for (a, b) in x.iter_mut().zip(y.iter_mut()) {
            let (p, q) = (*a, *b);
            *a = cos * p - sin * q;
            *b = sin * p + cos * q;
        }
    }
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

fn norm(x: &[f64]) -> f64 {
    // scaled so that columns of 1e-200 or 1e200 neither underflow nor overflow when squared
    let largest = x.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    if largest == 0.0 {
        return 0.0;
    }
    largest * x.iter().map(|a| (a / largest).powi(2)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::NoMonitor;

    /// 100 values from 1 to 1e-12 above 100 more at 5e-15 (a rounding-level floor, as a
    /// Loewner pencil has): each known value comes back to a few ε·σ₁, which faer's SVD alone
    /// misses by two orders of magnitude in the tail.
    #[test]
    fn tail_singular_values_to_the_rounding_level() {
        for (rows, cols) in [(200, 350), (350, 200)] {
            let mut rng = Rng::new(4);
            let p = rows.min(cols);
            let u = orthonormal_columns(Mat::from_fn(rows, p, |_, _| rng.normal()).as_ref());
            let v = orthonormal_columns(Mat::from_fn(cols, p, |_, _| rng.normal()).as_ref());
            let sigma: Vec<f64> = (0..p)
                .map(|k| {
                    if k < 100 {
                        10f64.powf(-12.0 * k as f64 / 99.0)
                    } else {
                        5e-15
                    }
                })
                .collect();
            let us = Mat::from_fn(rows, p, |i, k| u[(i, k)] * sigma[k]);
            let m = &us * v.transpose();
            let (basis, found) = accurate_left_svd(m.as_ref(), 0.0, &NoMonitor).unwrap();
            for k in 0..p {
                assert!(
                    (found[k] - sigma[k]).abs() <= 1e-14,
                    "{rows}×{cols}: σ_{k} = {:e}, known {:e}",
                    found[k],
                    sigma[k]
                );
            }
            let overlap = u.subcols(0, 60).transpose() * basis.subcols(0, 60);
            let worst = overlap
                .singular_values()
                .unwrap()
                .into_iter()
                .fold(1.0, f64::min);
            assert!(worst > 1.0 - 1e-9, "{rows}×{cols}: {worst}");
        }
    }

    /// The 2 × 2 case by hand: [[3, 0], [4, 5]].
    #[test]
    fn two_by_two_by_hand() {
        let m = Mat::from_fn(2, 2, |i, j| [[3.0, 0.0], [4.0, 5.0]][i][j]);
        let (_, found) = accurate_left_svd(m.as_ref(), 0.0, &NoMonitor).unwrap();
        // MᵀM = [[25, 20], [20, 25]]: σ² = 25 ± 20
        let expected = [45f64.sqrt(), 5f64.sqrt()];
        for k in 0..2 {
            assert!((found[k] - expected[k]).abs() < 1e-14);
        }
    }
}
