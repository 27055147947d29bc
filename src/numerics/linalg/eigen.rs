//! Eigenvalues of real matrices and pencils (faer's real QZ and Schur iterations).

use faer::{c64, MatRef};

use crate::numerics::Error;

/// Generalized eigenvalues of the real pencil (A, E) as (α, β) pairs, λ = α/β; β = 0 is an
/// infinite eigenvalue. The real QZ iteration returns complex eigenvalues in exact conjugate
/// pairs and real ones with zero imaginary part, which the pole bookkeeping relies on.
pub fn generalized_eigenvalues(
    a: MatRef<'_, f64>,
    e: MatRef<'_, f64>,
) -> Result<Vec<(c64, c64)>, Error> {
    let decomposition = a
        .generalized_eigen(e)
        .map_err(|_| Error::NoConvergence("QZ iteration"))?;
    let (alpha, beta) = (decomposition.S_a(), decomposition.S_b());
    Ok((0..a.nrows()).map(|i| (alpha[i], beta[i])).collect())
}
