//! Householder QR that keeps every direction (Golub and Van Loan, Matrix Computations, 4th ed.,
//! Algorithms 5.1.1 and 5.2.2 with the compact WY form of §5.1.7). faer 0.24's QR skips a
//! column whose remainder falls below 16·m·ε of its norm, which cuts the tail of a decaying
//! spectrum near 1e-12 relative: exactly where Loewner ranks are decided at small tolerances.

use faer::{Mat, MatRef};

/// Columns factored one by one before their reflectors update the rest with one GEMM.
const PANEL: usize = 32;

/// A = QR of a matrix with at least as many rows as columns, as reflectors.
pub struct HouseholderQr {
    /// R on and above the diagonal; below it, the reflectors' vectors (unit first entry implied)
    factors: Mat<f64>,
    taus: Vec<f64>,
}

impl HouseholderQr {
    pub fn new(a: MatRef<'_, f64>) -> HouseholderQr {
        let (m, n) = (a.nrows(), a.ncols());
        let mut factors = a.to_owned();
        let mut taus = vec![0.0; n.min(m)];
        let mut start = 0;
        while start < n.min(m) {
            let width = PANEL.min(n.min(m) - start);
            factor_panel(&mut factors, &mut taus, start, width);
            if start + width < n {
                let block = Block::of(&factors, &taus, start, width);
                block.apply_transpose(&mut factors, start + width, n);
            }
            start += width;
        }
        HouseholderQr { factors, taus }
    }

    /// The n × n upper triangle R.
    pub fn r(&self) -> Mat<f64> {
        let n = self.factors.ncols().min(self.factors.nrows());
        Mat::from_fn(n, self.factors.ncols(), |i, j| {
            if i <= j {
                self.factors[(i, j)]
            } else {
                0.0
            }
        })
    }

    /// The m × n matrix Q with orthonormal columns: the reflectors applied to [I; 0].
    pub fn thin_q(&self) -> Mat<f64> {
        let (m, n) = (self.factors.nrows(), self.taus.len());
        let mut q = Mat::from_fn(m, n, |i, j| (i == j) as u8 as f64);
        let mut starts: Vec<usize> = (0..n).step_by(PANEL).collect();
        starts.reverse();
        for start in starts {
            let width = PANEL.min(n - start);
            Block::of(&self.factors, &self.taus, start, width).apply(&mut q, start, n);
        }
        q
    }
}

/// Columns start..start+width factored recursively (Elmroth and Gustavson 2000, LAPACK's
/// dgeqrt3): the left half, its reflectors applied to the right half as one block (a GEMM),
/// then the right half. The reflectors are those of the column-by-column loop, which is left
/// for LEAF columns or fewer: a tall sketch block is one panel, and column by column it was
/// all level-2 work.
fn factor_panel(factors: &mut Mat<f64>, taus: &mut [f64], start: usize, width: usize) {
    if width <= LEAF {
        for (j, tau) in taus.iter_mut().enumerate().skip(start).take(width) {
            *tau = reflect_column(factors, j);
            apply_reflector(factors, j, *tau, j + 1, start + width);
        }
        return;
    }
    let left = width / 2;
    factor_panel(factors, taus, start, left);
    Block::of(factors, taus, start, left).apply_transpose(factors, start + left, start + width);
    factor_panel(factors, taus, start + left, width - left);
}

/// Columns factored one by one at the bottom of the recursion.
const LEAF: usize = 8;

/// Turns column j (rows j..m) into β·e_j by the reflector I − τvvᵀ (v_j = 1, stored below the
/// diagonal, LAPACK dlarfg); τ = 0 only when the column below the diagonal is exactly zero.
fn reflect_column(a: &mut Mat<f64>, j: usize) -> f64 {
    let column = &mut a.col_as_slice_mut(j)[j..];
    let (head, tail) = column.split_at_mut(1);
    let head = &mut head[0];
    let tail_norm = scaled_norm(tail);
    if tail_norm == 0.0 {
        return 0.0;
    }
    let beta = -head.signum() * head.hypot(tail_norm);
    let beta = if beta == 0.0 { -tail_norm } else { beta };
    let tau = (beta - *head) / beta;
    let scale = 1.0 / (*head - beta);
    for x in tail.iter_mut() {
        *x *= scale;
    }
    *head = beta;
    tau
}

/// Applies I − τvvᵀ (the reflector stored in column j) to columns from..to, inside a panel.
/// The panel is level-2 work on contiguous columns: slices, so that it vectorizes.
fn apply_reflector(a: &mut Mat<f64>, j: usize, tau: f64, from: usize, to: usize) {
    if tau == 0.0 {
        return;
    }
    let v = a.col_as_slice(j)[j + 1..].to_vec();
    for c in from..to {
        let column = &mut a.col_as_slice_mut(c)[j..];
        let (head, tail) = column.split_at_mut(1);
        let k = tau * (head[0] + dot(&v, tail));
        head[0] -= k;
        for (x, &vi) in tail.iter_mut().zip(&v) {
            *x -= k * vi;
        }
    }
}

/// xᵀy with eight partial sums (as BLAS ddot does), so that the loop vectorizes.
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut partial = [0.0f64; 8];
    let chunks = x.len() / 8 * 8;
    for (cx, cy) in x[..chunks].chunks_exact(8).zip(y[..chunks].chunks_exact(8)) {
        for l in 0..8 {
            partial[l] += cx[l] * cy[l];
        }
    }
    let rest: f64 = x[chunks..]
        .iter()
        .zip(&y[chunks..])
        .map(|(a, b)| a * b)
        .sum();
    partial.iter().sum::<f64>() + rest
}

/// Reflectors start..start+width as I − V T Vᵀ (compact WY form).
struct Block {
    start: usize,
    v: Mat<f64>,
    t: Mat<f64>,
}

impl Block {
    fn of(factors: &Mat<f64>, taus: &[f64], start: usize, width: usize) -> Block {
        let m = factors.nrows();
        let rows = m - start;
        let v = Mat::from_fn(rows, width, |i, k| {
            let row = start + i;
            match row.cmp(&(start + k)) {
                std::cmp::Ordering::Less => 0.0,
                std::cmp::Ordering::Equal => 1.0,
                std::cmp::Ordering::Greater => factors[(row, start + k)],
            }
        });
        // T(0..k, k) = −τ_k · T(0..k, 0..k) · V(:, 0..k)ᵀ v_k (Schreiber and Van Loan)
        let mut t = Mat::<f64>::zeros(width, width);
        let gram = v.transpose() * &v;
        for k in 0..width {
            let tau = taus[start + k];
            t[(k, k)] = tau;
            for i in 0..k {
                let mut sum = 0.0;
                for l in i..k {
                    sum += t[(i, l)] * gram[(l, k)];
                }
                t[(i, k)] = -tau * sum;
            }
        }
        Block { start, v, t }
    }

    /// Columns from..to of A (rows start..) ← (I − V T Vᵀ)ᵀ A = A − V Tᵀ (Vᵀ A).
    fn apply_transpose(&self, a: &mut Mat<f64>, from: usize, to: usize) {
        let rows = a.nrows() - self.start;
        let mut part = a.submatrix_mut(self.start, from, rows, to - from);
        let w = self.t.transpose() * (self.v.transpose() * part.as_ref());
        part -= &self.v * w;
    }

    /// Columns from..to of A (rows start..) ← (I − V T Vᵀ) A.
    fn apply(&self, a: &mut Mat<f64>, from: usize, to: usize) {
        let rows = a.nrows() - self.start;
        let mut part = a.submatrix_mut(self.start, from, rows, to - from);
        let w = &self.t * (self.v.transpose() * part.as_ref());
        part -= &self.v * w;
    }
}

/// ‖x‖₂ without overflow or underflow of the squares.
fn scaled_norm(x: &[f64]) -> f64 {
    let largest = x.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    if largest == 0.0 || !largest.is_finite() {
        return largest;
    }
    // a division, not a multiplication by 1/largest, which overflows for a subnormal largest
    let scaled: Vec<f64> = x.iter().map(|a| a / largest).collect();
    largest * dot(&scaled, &scaled).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    /// QR reproduces A to rounding, Q is orthonormal and R triangular, across panel borders.
    #[test]
    fn factors_reproduce_the_matrix() {
        let mut rng = Rng::new(9);
        for (m, n) in [(1, 1), (5, 3), (70, 70), (300, 75), (120, 33)] {
            let a = Mat::from_fn(m, n, |_, _| rng.normal());
            let qr = HouseholderQr::new(a.as_ref());
            let (q, r) = (qr.thin_q(), qr.r());
            let back = &q * &r;
            assert!((&back - &a).norm_max() <= 1e-13 * a.norm_max(), "{m}×{n}");
            let gram = q.transpose() * &q - Mat::<f64>::identity(n, n);
            assert!(
                gram.norm_max() <= 1e-14,
                "{m}×{n}: orthogonality {}",
                gram.norm_max()
            );
            for j in 0..n {
                for i in j + 1..n {
                    assert_eq!(r[(i, j)], 0.0);
                }
            }
        }
    }

    /// The recursive panel gives the column-by-column loop's R (the same reflectors, other
    /// rounding), also on graded columns down to 1e-20 of the first, whose small directions
    /// it must keep.
    #[test]
    fn the_recursive_panel_is_the_column_loop() {
        let mut rng = Rng::new(17);
        for (m, n) in [(200, 40), (97, 31), (64, 9)] {
            let a = Mat::from_fn(m, n, |_, j| {
                rng.normal() * 10f64.powf(-20.0 * j as f64 / n as f64)
            });
            let mut looped = a.clone();
            for j in 0..n {
                let tau = reflect_column(&mut looped, j);
                apply_reflector(&mut looped, j, tau, j + 1, n);
            }
            let r = HouseholderQr::new(a.as_ref()).r();
            for j in 0..n {
                for i in 0..=j {
                    let scale = looped[(j, j)].abs().max(looped[(i, j)].abs());
                    assert!(
                        (r[(i, j)] - looped[(i, j)]).abs()
                            <= 1e-12 * scale + 1e-12 * a.col(j).norm_l2(),
                        "{m}×{n}: R[{i},{j}] = {:e} against {:e}",
                        r[(i, j)],
                        looped[(i, j)]
                    );
                }
            }
        }
    }

    /// A column whose independent part is 1e-14 of its norm keeps it: |R_jj| equals that part.
    #[test]
    fn tiny_independent_parts_are_kept() {
        let m = 50;
        let a = Mat::from_fn(m, 2, |i, j| {
            let base = (i as f64 + 1.0).recip();
            if (i, j) == (0, 1) {
                base + 1e-14
            } else {
                base
            }
        });
        // the second column is the first plus 1e-14·e₀: its distance to span(a₀) is
        // 1e-14·√(1 − 1/‖a₀‖²)
        let norm2: f64 = (0..m).map(|i| (i as f64 + 1.0).powi(-2)).sum();
        let expected = 1e-14 * (1.0 - 1.0 / norm2).sqrt();
        let r = HouseholderQr::new(a.as_ref()).r();
        assert!(
            (r[(1, 1)].abs() - expected).abs() <= 0.1 * expected,
            "R11 = {:e}, expected {expected:e}",
            r[(1, 1)]
        );
    }
}
