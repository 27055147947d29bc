//! Spectral splitting of a model by an ordered real Schur form and one Sylvester equation
//! (Golub & Van Loan, Matrix Computations 4th ed., §7.6.3): block-diagonalization, and the
//! shift-and-invert split of a descriptor model sE − A = (A − σE)((s − σ)M − I) into the part
//! with a chosen set of eigenvalues and the rest. Shared by reduction and stabilization. A
//! model is balanced (a diagonal similarity, linalg/balance.rs) before its Schur form.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::balance::{balance, Balanced};
use crate::numerics::linalg::eigen::{infinite_eigenvalue_level, well_conditioned_shift};
use crate::numerics::linalg::schur::{real_schur, reorder, RealSchur};
use crate::numerics::linalg::sylvester::solve_quasi_triangular_sylvester;
use crate::numerics::Error;

/// A strictly proper part C (sI − A)⁻¹ B.
#[derive(Debug, Clone)]
pub struct StrictlyProper {
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub c: Mat<f64>,
}

impl StrictlyProper {
    /// (D⁻¹PAPᵀD, D⁻¹PB, CPᵀD) with P and D from balancing A (linalg/balance.rs): a
    /// permutation and powers of two, so the similarity is exact and the transfer function
    /// the same; a model and any diagonal similarity of it become the same matrix up to a
    /// factor of about 2 per state, and ‖A‖ comes near max |λ|. With the range low..high of
    /// the states not isolated by the permutation.
    pub fn balanced(&self) -> (StrictlyProper, std::ops::Range<usize>) {
        let Balanced {
            a,
            scale,
            perm,
            low,
            high,
        } = balance(self.a.as_ref());
        let b = Mat::from_fn(self.b.nrows(), self.b.ncols(), |i, j| {
            self.b[(perm[i], j)] / scale[i]
        });
        let c = Mat::from_fn(self.c.nrows(), self.c.ncols(), |i, j| {
            self.c[(i, perm[j])] * scale[j]
        });
        (StrictlyProper { a, b, c }, low..high)
    }
}

/// T = [T11 T12; 0 T22] block-diagonalized: with T11 X − X T22 + T12 = 0,
/// [I −X; 0 I] T [I X; 0 I] = diag(T11, T22), so the full transformation is V = Q [I X; 0 I].
pub struct Decoupled {
    pub t: Mat<f64>,
    pub q: Mat<f64>,
    pub x: Mat<f64>,
    pub split: usize,
}

pub fn decouple(schur: &RealSchur, split: usize) -> Result<Decoupled, Error> {
    let n = schur.t.nrows();
    let t = schur.t.as_ref();
    let t11 = t.submatrix(0, 0, split, split);
    let t22 = t.submatrix(split, split, n - split, n - split);
    let minus_t22 = t22 * faer::Scale(-1.0);
    let x = solve_quasi_triangular_sylvester(
        t11,
        minus_t22.as_ref(),
        t.submatrix(0, split, split, n - split),
    )?;
    let mut block_diagonal = schur.t.clone();
    block_diagonal
        .as_mut()
        .submatrix_mut(0, split, split, n - split)
        .fill(0.0);
    Ok(Decoupled {
        t: block_diagonal,
        q: schur.q.clone(),
        x,
        split,
    })
}

impl Decoupled {
    /// V⁻¹ B = [I −X; 0 I] Qᵀ B.
    pub fn input_in_blocks(&self, b: &Mat<f64>) -> Mat<f64> {
        let (n, k) = (self.q.nrows(), self.split);
        let mut qb = self.q.transpose() * b;
        let correction = &self.x * qb.as_ref().subrows(k, n - k);
        let mut top = qb.as_mut().subrows_mut(0, k);
        top -= &correction;
        qb
    }

    /// C V = C Q [I X; 0 I].
    pub fn output_in_blocks(&self, c: &Mat<f64>) -> Mat<f64> {
        let (n, k) = (self.q.nrows(), self.split);
        let mut cq = c * &self.q;
        let correction = cq.as_ref().subcols(0, k) * &self.x;
        let mut right = cq.as_mut().subcols_mut(k, n - k);
        right += &correction;
        cq
    }
}

/// The computed eigenvalues of a nilpotent Jordan block of size k whose entries carry
/// rounding of size `level` spread over a circle of radius level^{1/k}·‖M‖^{1 − 1/k}. Size 3
/// is the largest the ODE form's D + D1 s + D2 s² represents, so that radius separates the
/// infinite eigenvalues (eigen.rs's level, n·ε·‖M‖, only those of index 1). The price: a
/// finite eigenvalue λ with |λ − σ| beyond (n·ε)^{-1/3}/‖M‖ (about 1e5 times the spectrum's
/// smallest distance to σ) counts as infinite, and its non-nilpotent block is refused below.
pub fn nilpotent_radius(level: f64, norm_m: f64) -> f64 {
    level.cbrt() * norm_m.powf(2.0 / 3.0)
}

/// The split of C (sE − A)⁻¹ B at a shift σ: `selected` holds the eigenvalues μ of
/// M = (A − σE)⁻¹E that the caller chose (λ = σ + 1/μ), in ODE form; `rest` is the other block
/// as (M₂, B̂₂, Ĉ₂), whose part of H is Ĉ₂ ((s − σ)M₂ − I)⁻¹ B̂₂.
pub struct ShiftedSplit {
    pub sigma: f64,
    /// the rounding level of M's eigenvalues (n·ε·‖M‖) and ‖M‖
    pub level: f64,
    pub norm_m: f64,
    pub selected: StrictlyProper,
    pub rest: StrictlyProper,
}

/// With M = V diag(M₁, M₂) V⁻¹ (ordered Schur form, Sylvester decoupling), B̂ = V⁻¹(A − σE)⁻¹B
/// and Ĉ = C V, the selected part is Ĉ₁ (sI − (σI + M₁⁻¹))⁻¹ M₁⁻¹ B̂₁. `select(μ, level, ‖M‖)`
/// must not select μ = 0 (an infinite eigenvalue).
pub fn shifted_split(
    e: MatRef<'_, f64>,
    m: &StrictlyProper,
    select: impl Fn(c64, f64, f64) -> bool,
) -> Result<ShiftedSplit, Error> {
    let (sigma, inverse) = well_conditioned_shift(m.a.as_ref(), e).ok_or_else(|| {
        Error::InvalidData(
            "the descriptor pencil (A, E) is singular or nearly so: det(sE − A) vanishes \
             (or almost) for every s"
                .into(),
        )
    })?;
    let shifted = &inverse * e;
    let level = infinite_eigenvalue_level(shifted.as_ref());
    let norm_m = shifted.norm_l2();
    let mut schur = real_schur(shifted.as_ref())?;
    let count = reorder(&mut schur, |mu| select(mu, level, norm_m))?;
    let decoupled = decouple(&schur, count)?;
    let b_hat = decoupled.input_in_blocks(&(&inverse * &m.b));
    let c_hat = decoupled.output_in_blocks(&m.c);
    let n = shifted.nrows();
    let f = count;
    let m1 = decoupled.t.as_ref().submatrix(0, 0, f, f);
    let m1_inv = m1.partial_piv_lu().solve(Mat::<f64>::identity(f, f));
    let mut a_f = m1_inv.clone();
    for i in 0..f {
        a_f[(i, i)] += sigma;
    }
    let selected = StrictlyProper {
        a: a_f,
        b: &m1_inv * b_hat.subrows(0, f),
        c: c_hat.subcols(0, f).to_owned(),
    };
    if !(selected.a.is_all_finite() && selected.b.is_all_finite()) {
        return Err(Error::NonFinite("the finite part of the descriptor model"));
    }
    let rest = StrictlyProper {
        a: decoupled
            .t
            .as_ref()
            .submatrix(f, f, n - f, n - f)
            .to_owned(),
        b: b_hat.subrows(f, n - f).to_owned(),
        c: c_hat.subcols(f, n - f).to_owned(),
    };
    Ok(ShiftedSplit {
        sigma,
        level,
        norm_m,
        selected,
        rest,
    })
}
