//! Condition numbers of the eigenvalues of a quasi-upper-triangular T (a real Schur form):
//! κ(λ) = ‖x‖‖y‖ / |yᴴx| with x, y the right and left eigenvectors (Wilkinson; Golub & Van
//! Loan 4th ed. §7.2.2; LAPACK dtrsna's S, by dtrevc's substitutions in complex arithmetic).
//!
//! A perturbation E of T moves a simple eigenvalue by κ(λ)‖E‖ to first order. With the block
//! of λ at rows k..k+s, x = [x₁; v; 0] and yᵀ = [0, wᵀ, y₂ᵀ], v and w the block's own
//! eigenvectors, (T₁₁ − λI)x₁ = −T₁₂v and y₂ᵀ(T₃₃ − λI) = −wᵀT₂₃ (back and forward
//! substitution), and yᵀx = wᵀv. A pivot below ε‖T‖ (a repeated eigenvalue) is replaced by
//! ε‖T‖, as dtrevc does, so that κ stays finite: it is then of order 1/ε unless the coupling
//! is zero too.

use faer::{c64, MatRef};

use crate::numerics::linalg::schur::{block_eigenvalue, quasi_blocks, Block};

/// κ(λ) for every diagonal block of T, in the order of `quasi_blocks` (one value per 2×2
/// block: a conjugate pair shares it).
pub fn eigenvalue_conditions(t: MatRef<'_, f64>) -> Vec<f64> {
    let blocks = quasi_blocks(t);
    blocks
        .iter()
        .map(|&block| eigenvalue_condition(t, &blocks, block))
        .collect()
}

/// κ(λ) of one diagonal block of T (`blocks` = quasi_blocks(T)): O(n²) operations.
pub fn eigenvalue_condition(t: MatRef<'_, f64>, blocks: &[Block], block: Block) -> f64 {
    let smallest_pivot = (f64::EPSILON * t.norm_l2()).max(f64::MIN_POSITIVE);
    let lambda = block_eigenvalue(t, block);
    let (v, w) = block_eigenvectors(t, block, lambda);
    let x1 = right_part(t, blocks, block, lambda, &v, smallest_pivot);
    let y2 = left_part(t, blocks, block, lambda, &w, smallest_pivot);
    let norm = |z: &[c64]| z.iter().map(|c| c.norm_sqr()).sum::<f64>();
    let x_norm = (norm(&x1) + norm(&v)).sqrt();
    let y_norm = (norm(&y2) + norm(&w)).sqrt();
    let product: c64 = w.iter().zip(&v).map(|(a, b)| a * b).sum();
    let kappa = x_norm * y_norm / product.norm();
    if kappa.is_nan() {
        f64::INFINITY
    } else {
        kappa
    }
}

/// The block's right and left eigenvectors v, w (wᵀB = λwᵀ): 1 for a 1×1 block; for a
/// standardized pair [[a, b], [c, a]], λ = a + iω, ω² = −bc: v = (b, iω), w = (c, iω), so
/// wᵀv = bc − ω² = −2ω² ≠ 0.
fn block_eigenvectors(t: MatRef<'_, f64>, block: Block, lambda: c64) -> (Vec<c64>, Vec<c64>) {
    if block.size == 1 {
        return (vec![c64::new(1.0, 0.0)], vec![c64::new(1.0, 0.0)]);
    }
    let k = block.start;
    let iw = c64::new(0.0, lambda.im);
    let (b, c) = (t[(k, k + 1)], t[(k + 1, k)]);
    (vec![c64::new(b, 0.0), iw], vec![c64::new(c, 0.0), iw])
}

/// x₁ solving (T₁₁ − λI)x₁ = −T₁₂v, T₁₁ the blocks above `block`, by back substitution.
fn right_part(
    t: MatRef<'_, f64>,
    blocks: &[Block],
    block: Block,
    lambda: c64,
    v: &[c64],
    smallest_pivot: f64,
) -> Vec<c64> {
    let k = block.start;
    let mut rhs: Vec<c64> = (0..k)
        .map(|i| -(0..block.size).map(|j| v[j] * t[(i, k + j)]).sum::<c64>())
        .collect();
    for &above in blocks.iter().filter(|b| b.start < k).rev() {
        let j = above.start;
        let solved = solve_shifted(t, above, lambda, &rhs[j..j + above.size], smallest_pivot);
        for (offset, value) in solved.iter().enumerate() {
            rhs[j + offset] = *value;
            for i in 0..j {
                rhs[i] -= *value * t[(i, j + offset)];
            }
        }
    }
    rhs
}

/// y₂ solving y₂ᵀ(T₃₃ − λI) = −wᵀT₂₃, T₃₃ the blocks below `block`, by forward substitution
/// on the transposed system (T₃₃ − λI)ᵀy₂ = −T₂₃ᵀw.
fn left_part(
    t: MatRef<'_, f64>,
    blocks: &[Block],
    block: Block,
    lambda: c64,
    w: &[c64],
    smallest_pivot: f64,
) -> Vec<c64> {
    let n = t.nrows();
    let start = block.start + block.size;
    let mut rhs: Vec<c64> = (start..n)
        .map(|j| {
            -(0..block.size)
                .map(|i| w[i] * t[(block.start + i, j)])
                .sum::<c64>()
        })
        .collect();
    let transposed = t.transpose();
    for &below in blocks.iter().filter(|b| b.start >= start) {
        let j = below.start;
        let local = j - start;
        let transposed_block = Block {
            start: j,
            size: below.size,
        };
        let solved = solve_shifted(
            transposed,
            transposed_block,
            lambda,
            &rhs[local..local + below.size],
            smallest_pivot,
        );
        for (offset, value) in solved.iter().enumerate() {
            rhs[local + offset] = *value;
            for i in j + below.size..n {
                rhs[i - start] -= *value * t[(j + offset, i)];
            }
        }
    }
    rhs
}

/// (B − λI)z = r for the 1×1 or 2×2 diagonal block B of `m`, by Gaussian elimination with
/// complete pivoting; pivots below `smallest_pivot` are raised to it.
fn solve_shifted(
    m: MatRef<'_, f64>,
    block: Block,
    lambda: c64,
    r: &[c64],
    smallest_pivot: f64,
) -> Vec<c64> {
    let k = block.start;
    let raise = |p: c64| {
        if p.norm() < smallest_pivot {
            c64::new(smallest_pivot, 0.0)
        } else {
            p
        }
    };
    if block.size == 1 {
        return vec![r[0] / raise(c64::new(m[(k, k)], 0.0) - lambda)];
    }
    let entry = |i: usize, j: usize| {
        let value = c64::new(m[(k + i, k + j)], 0.0);
        if i == j {
            value - lambda
        } else {
            value
        }
    };
    let (pi, pj) = [(0, 0), (0, 1), (1, 0), (1, 1)]
        .into_iter()
        .max_by(|a, b| entry(a.0, a.1).norm().total_cmp(&entry(b.0, b.1).norm()))
        .unwrap_or((0, 0));
    let (qi, qj) = (1 - pi, 1 - pj);
    let pivot = raise(entry(pi, pj));
    let factor = entry(qi, pj) / pivot;
    let second = raise(entry(qi, qj) - factor * entry(pi, qj));
    let z_q = (r[qi] - factor * r[pi]) / second;
    let z_p = (r[pi] - entry(pi, qj) * z_q) / pivot;
    let mut z = vec![c64::new(0.0, 0.0); 2];
    z[pj] = z_p;
    z[qj] = z_q;
    z
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::linalg::schur::real_schur;
    use faer::Mat;

    /// κ from faer's eigenvectors of the full matrix (independent of the substitutions): the
    /// eigenvalue's sensitivity is similarity-invariant only for orthogonal similarities, so
    /// it is compared with A's own eigenvectors, A = QTQᵀ.
    fn reference_conditions(a: &Mat<f64>) -> Vec<(c64, f64)> {
        let n = a.nrows();
        let right = a.eigen().unwrap();
        let left = a.transpose().to_owned().eigen().unwrap();
        let (lr, xr) = (right.S().column_vector(), right.U());
        let (ll, yl) = (left.S().column_vector(), left.U());
        (0..n)
            .map(|i| {
                let lambda = lr[i];
                let j = (0..n)
                    .min_by(|&p, &q| (ll[p] - lambda).norm().total_cmp(&(ll[q] - lambda).norm()))
                    .unwrap();
                let x = xr.col(i);
                let y = yl.col(j);
                let dot: c64 = (0..n).map(|k| x[k] * y[k]).sum();
                (lambda, x.norm_l2() * y.norm_l2() / dot.norm())
            })
            .collect()
    }

    #[test]
    fn conditions_match_those_from_full_eigenvectors() {
        let mut rng = Rng::new(11);
        let n = 12;
        // a non-normal matrix with real and complex eigenvalues
        let a = Mat::from_fn(n, n, |i, j| {
            if j >= i {
                3.0 * rng.normal()
            } else {
                0.3 * rng.normal()
            }
        });
        let schur = real_schur(a.as_ref()).unwrap();
        let conditions = eigenvalue_conditions(schur.t.as_ref());
        let reference = reference_conditions(&a);
        let blocks = quasi_blocks(schur.t.as_ref());
        assert_eq!(blocks.len(), conditions.len());
        for (block, kappa) in blocks.iter().zip(&conditions) {
            let lambda = block_eigenvalue(schur.t.as_ref(), *block);
            let (_, expected) = reference
                .iter()
                .min_by(|p, q| (p.0 - lambda).norm().total_cmp(&(q.0 - lambda).norm()))
                .unwrap();
            assert!(
                (kappa - expected).abs() < 1e-8 * expected,
                "λ = {lambda}: {kappa} vs {expected}"
            );
        }
    }

    /// A normal matrix has κ = 1 for every eigenvalue; [[1, t], [0, 1 + δ]] has
    /// κ = √(1 + (t/δ)²) for both.
    #[test]
    fn known_conditions() {
        let mut t = Mat::<f64>::zeros(4, 4);
        t[(0, 0)] = -1.0;
        t[(1, 1)] = 2.0;
        t[(1, 2)] = 3.0;
        t[(2, 1)] = -3.0;
        t[(2, 2)] = 2.0;
        t[(3, 3)] = 0.5;
        for kappa in eigenvalue_conditions(t.as_ref()) {
            assert!((kappa - 1.0).abs() < 1e-14, "{kappa}");
        }
        let (tt, delta) = (10.0f64, 1e-3f64);
        let pair = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) => 1.0,
            (0, 1) => tt,
            (1, 1) => 1.0 + delta,
            _ => 0.0,
        });
        let expected = (1.0 + (tt / delta).powi(2)).sqrt();
        for kappa in eigenvalue_conditions(pair.as_ref()) {
            assert!((kappa - expected).abs() < 1e-9 * expected, "{kappa}");
        }
    }
}
