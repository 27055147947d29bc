//! SIDORT, subspace identification with imposed poles and the other eigenvectors in a
//! complement of the imposed ones (paper 001 §V, eqs. 39–45).
//!
//! In the basis T = [P̄, E] (P̄ the imposed eigenvectors of eq. 40 in real form, E a basis of
//! the complement) the state matrix is block diagonal: the imposed poles' real 2 × 2 (or
//! 1 × 1) blocks, written in continuous time from the poles themselves so that the model
//! contains them to rounding, and F = (O̲E)†ŌE (eq. 45) for the free part. The paper's E spans
//! the orthogonal complement of P̄ (eqs. 42–43): the free eigenvectors are then assumed
//! orthogonal to the imposed ones, which the true system's seldom are. The alternative E spans
//! the orthogonal complement of the imposed poles' *left* eigenvectors of O̲†Ō: that is where
//! the other right eigenvectors of any diagonalizable matrix lie (W̄*P = 0), so the free part
//! is exact when the data contain the imposed poles.

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::solve::least_squares;
use crate::numerics::realization::subspace::{
    imposed_discrete, imposed_eigenvector, real_states, smallest_right_singular_vector,
    to_continuous, upper_half, Complement, Observability, SubspaceOptions,
};
use crate::numerics::Error;

/// The smallest singular value, relative to the largest, accepted for the matrix of imposed
/// eigenvectors (unit columns): paper 001 §VII.A accepts 1e-7 in SIDPEV's rank constraint.
pub const MIN_RANK_GAP: f64 = 1e-7;

/// (A_c, C_c) with the imposed poles as exact blocks.
pub fn state_and_output(
    observed: &Observability,
    options: &SubspaceOptions,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let imposed = Imposed::of(observed, options)?;
    let e = match options.complement {
        Complement::Orthogonal => orthogonal_complement(imposed.vectors.as_ref()),
        Complement::LeftEigenvectors => {
            let left = left_eigenvectors(observed, options)?;
            orthogonal_complement(left.as_ref())
        }
    };
    let lower = observed.lower() * &e;
    let upper = observed.upper() * &e;
    let f = least_squares(lower.as_ref(), upper.as_ref());
    let (f_c, c_f) = to_continuous(f.as_ref(), (observed.c() * &e).as_ref(), observed.map)?;
    Ok(imposed.assemble(observed, f_c.as_ref(), c_f.as_ref()))
}

/// The imposed poles (continuous, one per pair) and their eigenvectors in real form.
pub struct Imposed {
    pub poles: Vec<c64>,
    /// n × n̄: a real column per real pole, (Re p̄, Im p̄) per pair
    pub vectors: Mat<f64>,
}

impl Imposed {
    pub fn of(observed: &Observability, options: &SubspaceOptions) -> Result<Imposed, Error> {
        let poles = upper_half(&options.imposed);
        let states = real_states(&poles);
        if states > observed.order() {
            return Err(Error::option(
                "imposed_poles",
                format!(
                    "{states} imposed states (a pair takes two) on a model of order {}",
                    observed.order()
                ),
            ));
        }
        let discrete = imposed_discrete(options, observed.map);
        let vectors: Vec<Mat<c64>> = discrete
            .iter()
            .map(|&z| imposed_eigenvector(observed, z))
            .collect::<Result<_, _>>()?;
        let real = real_columns(&poles, &vectors, observed.order());
        check_rank(real.as_ref())?;
        Ok(Imposed {
            poles,
            vectors: real,
        })
    }

    /// A = blockdiag(imposed blocks, free block), C = [C_d P̄, free columns].
    pub fn assemble(
        &self,
        observed: &Observability,
        free_a: MatRef<'_, f64>,
        free_c: MatRef<'_, f64>,
    ) -> (Mat<f64>, Mat<f64>) {
        let fixed = self.vectors.ncols();
        let n = fixed + free_a.nrows();
        let mut a = Mat::<f64>::zeros(n, n);
        a.submatrix_mut(0, 0, fixed, fixed)
            .copy_from(pole_blocks(&self.poles));
        a.submatrix_mut(fixed, fixed, free_a.nrows(), free_a.ncols())
            .copy_from(free_a);
        let n_y = observed.n_y;
        let mut c = Mat::<f64>::zeros(n_y, n);
        c.subcols_mut(0, fixed)
            .copy_from(observed.c() * &self.vectors);
        c.subcols_mut(fixed, free_c.ncols()).copy_from(free_c);
        (a, c)
    }
}

/// The real block-diagonal matrix of poles (one per pair, Im ≥ 0): [[σ, ω], [−ω, σ]] per pair
/// σ + iω, whose eigenvector (1, i) makes the columns (Re p, Im p) of an eigenvector p.
pub fn pole_blocks(poles: &[c64]) -> Mat<f64> {
    let n = real_states(poles);
    let mut a = Mat::<f64>::zeros(n, n);
    let mut at = 0;
    for p in poles {
        a[(at, at)] = p.re;
        if p.im != 0.0 {
            a[(at + 1, at + 1)] = p.re;
            a[(at, at + 1)] = p.im;
            a[(at + 1, at)] = -p.im;
            at += 2;
        } else {
            at += 1;
        }
    }
    a
}

/// Eigenvectors in real form: a real pole's vector rotated to real (its largest entry real),
/// a pair's (Re p, Im p).
pub fn real_columns(poles: &[c64], vectors: &[Mat<c64>], n: usize) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(n, real_states(poles));
    let mut at = 0;
    for (p, v) in poles.iter().zip(vectors) {
        if p.im == 0.0 {
            let phase = largest_phase(v.as_ref());
            for i in 0..n {
                out[(i, at)] = (v[(i, 0)] * phase.conj()).re;
            }
            at += 1;
        } else {
            for i in 0..n {
                out[(i, at)] = v[(i, 0)].re;
                out[(i, at + 1)] = v[(i, 0)].im;
            }
            at += 2;
        }
    }
    out
}

fn largest_phase(v: MatRef<'_, c64>) -> c64 {
    let pivot = (0..v.nrows())
        .map(|i| v[(i, 0)])
        .max_by(|x, y| x.norm().total_cmp(&y.norm()))
        .unwrap_or(c64::new(1.0, 0.0));
    if pivot.norm() > 0.0 {
        pivot / pivot.norm()
    } else {
        c64::new(1.0, 0.0)
    }
}

/// Imposed eigenvectors that are (nearly) dependent give no basis (paper 001 §V).
pub fn check_rank(vectors: MatRef<'_, f64>) -> Result<(), Error> {
    if vectors.ncols() == 0 {
        return Ok(());
    }
    let unit = Mat::from_fn(vectors.nrows(), vectors.ncols(), |i, j| {
        vectors[(i, j)] / vectors.col(j).norm_l2().max(f64::MIN_POSITIVE)
    });
    let sigmas = unit
        .singular_values()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let (first, last) = (
        sigmas.first().copied().unwrap_or(0.0),
        sigmas.last().copied().unwrap_or(0.0),
    );
    if last > MIN_RANK_GAP * first {
        return Ok(());
    }
    Err(Error::option(
        "imposed_poles",
        "the eigenvectors of the imposed poles are nearly dependent in the identified \
         subspace (two imposed poles too close, or a pole the data do not show): no basis \
         contains them all",
    ))
}

/// An orthonormal basis of the orthogonal complement of the columns of `v` (n × m, rank m).
pub fn orthogonal_complement(v: MatRef<'_, f64>) -> Mat<f64> {
    let (n, m) = (v.nrows(), v.ncols());
    if m == 0 {
        return Mat::identity(n, n);
    }
    // the last n − m left singular vectors of V
    match v.svd() {
        Ok(svd) => svd.U().subcols(m, n - m).to_owned(),
        Err(_) => Mat::zeros(n, n - m),
    }
}

/// The imposed poles' left eigenvectors of O̲†Ō in real form: for each discrete λ̄, the
/// singular vector w of the smallest singular value of (A − λ̄I)*, w*A ≈ λ̄w*.
fn left_eigenvectors(
    observed: &Observability,
    options: &SubspaceOptions,
) -> Result<Mat<f64>, Error> {
    let a = observed.shift_matrix();
    let n = a.nrows();
    let poles = upper_half(&options.imposed);
    let vectors: Vec<Mat<c64>> = imposed_discrete(options, observed.map)
        .iter()
        .map(|&z| {
            let adjoint = Mat::<c64>::from_fn(n, n, |i, j| {
                let diagonal = if i == j { z.conj() } else { c64::new(0.0, 0.0) };
                c64::new(a[(j, i)], 0.0) - diagonal
            });
            smallest_right_singular_vector(adjoint.as_ref())
        })
        .collect::<Result<_, _>>()?;
    let real = real_columns(&poles, &vectors, n);
    check_rank(real.as_ref())?;
    Ok(real)
}
