//! Dominant singular subspaces: dense SVD, or randomized subspace iteration
//! (Halko, Martinsson and Tropp 2011, Algorithm 4.4) for large matrices.

use faer::{Mat, MatRef};

use crate::numerics::linalg::rng::Rng;
use crate::numerics::Error;

/// How many singular directions to keep.
#[derive(Debug, Clone, Copy)]
pub struct RankRule {
    /// fixed order, or None to choose by tolerance
    pub order: Option<usize>,
    /// keep σ_i with σ_i / σ_1 > tolerance
    pub tolerance: f64,
}

impl RankRule {
    /// The rank this rule selects from (normalized-or-not) singular values in decreasing order.
    pub fn select(&self, sigmas: &[f64]) -> usize {
        let first = sigmas.first().copied().unwrap_or(0.0);
        if first <= 0.0 {
            return 0;
        }
        match self.order {
            Some(order) => order.min(sigmas.len()),
            None => sigmas
                .iter()
                .take_while(|&&s| s / first > self.tolerance)
                .count(),
        }
    }
}

/// Leading left singular vectors and the singular values that decided their number.
pub struct DominantSubspace {
    pub basis: Mat<f64>,
    /// singular values in decreasing order, as many as were computed reliably
    pub sigmas: Vec<f64>,
}

/// Matrices whose smaller side is at most this are decomposed densely; above it a randomized
/// subspace iteration finds the dominant subspace at a fraction of the cost.
const DENSE_LIMIT: usize = 600;
const POWER_ITERATIONS: usize = 2;

/// Dominant left singular subspace of `m`, with its rank chosen by `rule`.
pub fn dominant_left_subspace(
    m: MatRef<'_, f64>,
    rule: RankRule,
    seed: u64,
) -> Result<DominantSubspace, Error> {
    let small = m.nrows().min(m.ncols());
    if small <= DENSE_LIMIT {
        return dense_left_subspace(m, rule);
    }
    let mut rng = Rng::new(seed);
    // 64 directions resolve the orders typical here (up to ~50) in one pass
    let mut sketch = rule.order.map_or(64, |r| r + 16).min(small);
    loop {
        let oversampling = (sketch / 4).max(10);
        if 2 * sketch >= small {
            return dense_left_subspace(m, rule);
        }
        let (basis, sigmas) = randomized_svd(m, sketch, &mut rng)?;
        let rank = rule.select(&sigmas);
        let resolved = rank + oversampling <= sketch || rule.order.is_some_and(|r| r <= rank);
        if resolved {
            return Ok(DominantSubspace {
                basis: basis.subcols(0, rank).to_owned(),
                sigmas,
            });
        }
        sketch *= 2;
    }
}

fn dense_left_subspace(m: MatRef<'_, f64>, rule: RankRule) -> Result<DominantSubspace, Error> {
    let svd = m
        .thin_svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let sigmas: Vec<f64> = svd.S().column_vector().iter().copied().collect();
    let rank = rule.select(&sigmas);
    Ok(DominantSubspace {
        basis: svd.U().subcols(0, rank).to_owned(),
        sigmas,
    })
}

/// Left singular vectors and values of `m` restricted to a `sketch`-dimensional dominant
/// subspace found by subspace iteration; re-orthonormalized at every step so that singular
/// values far below sqrt(eps)·σ_1 are not lost to squaring.
fn randomized_svd(
    m: MatRef<'_, f64>,
    sketch: usize,
    rng: &mut Rng,
) -> Result<(Mat<f64>, Vec<f64>), Error> {
    let omega = Mat::from_fn(m.ncols(), sketch, |_, _| rng.normal());
    let mut q = orthonormal_columns((m * &omega).as_ref());
    for _ in 0..POWER_ITERATIONS {
        let z = orthonormal_columns((m.transpose() * &q).as_ref());
        q = orthonormal_columns((m * &z).as_ref());
    }
    let projected = q.transpose() * m;
    let svd = projected
        .thin_svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let sigmas = svd.S().column_vector().iter().copied().collect();
    Ok((&q * svd.U(), sigmas))
}

/// An orthonormal basis of the column space of `y` (thin QR).
pub fn orthonormal_columns(y: MatRef<'_, f64>) -> Mat<f64> {
    y.qr().compute_thin_Q()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// M = U diag(σ) Vᵀ with σ_k = 2^-k and orthonormal U, V: the randomized subspace must find
    /// the same singular values and subspace as the definition.
    #[test]
    fn randomized_subspace_matches_a_matrix_of_known_singular_values() {
        let (m, n, r) = (900, 1300, 60);
        let mut rng = Rng::new(7);
        let u = orthonormal_columns(Mat::from_fn(m, r, |_, _| rng.normal()).as_ref());
        let v = orthonormal_columns(Mat::from_fn(n, r, |_, _| rng.normal()).as_ref());
        let sigma: Vec<f64> = (0..r).map(|k| 0.5f64.powi(k as i32)).collect();
        let us = Mat::from_fn(m, r, |i, k| u[(i, k)] * sigma[k]);
        let a = &us * v.transpose();
        let rule = RankRule {
            order: None,
            tolerance: 1e-9,
        };
        let found = dominant_left_subspace(a.as_ref(), rule, 3).unwrap();
        // σ_k/σ_1 > 1e-9 ⇔ k < 29.9
        assert_eq!(found.basis.ncols(), 30);
        for (k, (found, exact)) in found.sigmas.iter().zip(&sigma).take(30).enumerate() {
            assert!((found - exact).abs() <= 1e-12, "σ_{k}");
        }
        // the basis spans the leading columns of U: ‖Uₖᵀ Q‖ = 1 for each direction
        let overlap = u.subcols(0, 30).transpose() * &found.basis;
        let svd = overlap.thin_svd().unwrap();
        for k in 0..30 {
            assert!((svd.S()[k] - 1.0).abs() < 1e-10);
        }
    }
}
