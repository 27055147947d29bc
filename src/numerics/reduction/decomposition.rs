//! What a reduction keeps exactly and what it reduces (paper 003 §2, additive decomposition
//! G = G_s + G_u + P): the polynomial part P = D + D1 s + D2 s² (given, or from the infinite
//! eigenvalues of a descriptor pencil, by the shift-and-invert split of models/poles.rs), the
//! part with poles on or right of the imaginary axis (ordered real Schur form + Sylvester
//! decoupling, Golub & Van Loan §7.6.3), and the stable strictly proper part G_s to reduce.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::eigen::eigenvalues;
use crate::numerics::linalg::eigenvalue_condition::eigenvalue_condition;
use crate::numerics::linalg::schur::{
    block_eigenvalue, quasi_blocks, real_schur, reorder, RealSchur,
};
pub use crate::numerics::models::spectral_split::StrictlyProper;
use crate::numerics::models::spectral_split::{decouple, nilpotent_radius, shifted_split};
use crate::numerics::{Error, StateSpace};

/// G(s) = γβ·(G_s(s/τ) + G_u(s/τ)) + D + D1 s + D2 s², with G_s and G_u in scaled variables.
#[derive(Debug, Clone)]
pub struct Decomposition {
    /// the stable part, A quasi-upper-triangular (its real Schur form with Q = I)
    pub stable: StrictlyProper,
    /// poles on or right of the imaginary axis (Re λ ≥ −their own uncertainty, see
    /// AxisTest), kept exactly
    pub kept: StrictlyProper,
    pub d: Mat<f64>,
    pub d1: Option<Mat<f64>>,
    pub d2: Option<Mat<f64>>,
    pub scaling: Scaling,
    /// the smallest uncertainty of an eigenvalue (in the scaled variable): Re λ < −margin is
    /// necessary for a pole to count as stable (a badly conditioned one needs more)
    pub margin: f64,
}

impl Decomposition {
    /// The stable part's Schur form: A itself, Q = I.
    pub fn stable_schur(&self) -> RealSchur {
        let n = self.stable.a.nrows();
        RealSchur {
            t: self.stable.a.clone(),
            q: Mat::identity(n, n),
        }
    }

    /// The model with the stable part replaced by `reduced` (same scaled variables): the kept
    /// part and the polynomial part as they were.
    pub fn reassemble(&self, reduced: &StrictlyProper) -> StateSpace {
        let parts = [reduced, &self.kept];
        let n: usize = parts.iter().map(|p| p.a.nrows()).sum();
        let (n_y, n_u) = (self.d.nrows(), self.d.ncols());
        let mut a = Mat::zeros(n, n);
        let mut b = Mat::zeros(n, n_u);
        let mut c = Mat::zeros(n_y, n);
        let mut offset = 0;
        for part in parts {
            let k = part.a.nrows();
            a.as_mut()
                .submatrix_mut(offset, offset, k, k)
                .copy_from(&part.a);
            b.as_mut()
                .submatrix_mut(offset, 0, k, n_u)
                .copy_from(&part.b);
            c.as_mut()
                .submatrix_mut(0, offset, n_y, k)
                .copy_from(&part.c);
            offset += k;
        }
        let unscaled = self.scaling.undo(&StrictlyProper { a, b, c });
        StateSpace {
            e: None,
            a: unscaled.a,
            b: unscaled.b,
            c: unscaled.c,
            d: self.d.clone(),
            d1: self.d1.clone(),
            d2: self.d2.clone(),
        }
    }
}

/// Exact power-of-two scalings: A' = A/τ, B' = B/(τβ), C' = C/γ, so that G(s) = γβ·G'(s/τ)
/// with ‖A'‖, ‖B'‖, ‖C'‖ near one (models at 1e±150 neither overflow nor underflow in the
/// Gramian factors, whose products square the entries). Hankel singular values scale by γβ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    pub time: f64,
    pub input: f64,
    pub output: f64,
}

impl Scaling {
    fn of(m: &StrictlyProper) -> Scaling {
        let power = |x: MatRef<'_, f64>| {
            let size = x.norm_max();
            if size > 0.0 && size.is_finite() {
                2f64.powi(size.log2().round() as i32)
            } else {
                1.0
            }
        };
        Scaling {
            time: power(m.a.as_ref()),
            input: power(m.b.as_ref()),
            output: power(m.c.as_ref()),
        }
    }

    fn apply(&self, m: &StrictlyProper) -> StrictlyProper {
        StrictlyProper {
            a: &m.a * faer::Scale(1.0 / self.time),
            b: &m.b * faer::Scale(1.0 / (self.time * self.input)),
            c: &m.c * faer::Scale(1.0 / self.output),
        }
    }

    pub fn undo(&self, m: &StrictlyProper) -> StrictlyProper {
        StrictlyProper {
            a: &m.a * faer::Scale(self.time),
            b: &m.b * faer::Scale(self.time * self.input),
            c: &m.c * faer::Scale(self.output),
        }
    }

    /// The factor γβ of the transfer function (and of Hankel singular values, H∞ bounds).
    pub fn gain(&self) -> f64 {
        self.input * self.output
    }
}

/// E is inverted directly when its condition number is below 1/√ε: E⁻¹A then carries at
/// least half the digits. Worse-conditioned (or singular) E goes through the shift-and-invert
/// split, which separates the infinite eigenvalues instead of amplifying them.
fn direct_inverse_limit() -> f64 {
    1.0 / f64::EPSILON.sqrt()
}

/// Splits a model into its polynomial part, its part on or right of the imaginary axis and
/// its stable strictly proper part. The states are balanced (linalg/balance.rs) before the
/// Schur form, so a model and a diagonal similarity of it split alike.
pub fn decompose(model: &StateSpace) -> Result<Decomposition, Error> {
    check_finite(model)?;
    let (proper, d, d1, d2) = ode_form(model)?;
    let (proper, coupled) = proper.balanced();
    let scaling = Scaling::of(&proper);
    let scaled = scaling.apply(&proper);
    let (stable, kept, margin) = split_stable(&scaled, coupled)?;
    Ok(Decomposition {
        stable,
        kept,
        d,
        d1,
        d2,
        scaling,
        margin,
    })
}

/// A model whose poles are all safely stable, in its balanced and scaled coordinates with a
/// dense A (no Schur form): what balanced truncation of a large model works on.
pub struct DenseStable {
    /// the whole strictly proper part, A dense
    pub stable: StrictlyProper,
    /// the eigenvalues of stable.a (faer's QR iteration), for the error measurement's grid
    pub poles: Vec<c64>,
    /// the same split with an empty kept part; its `stable` is dense, so it is never handed
    /// to code that expects a Schur form (stable_schur), only reassembled
    parts: Decomposition,
}

impl DenseStable {
    pub fn reassemble(&self, reduced: &StrictlyProper) -> StateSpace {
        self.parts.reassemble(reduced)
    }

    pub fn scaling(&self) -> Scaling {
        self.parts.scaling
    }
}

/// The a-priori backward error of the eigenvalues from the Hessenberg QR iteration, as a
/// multiple of ε‖A‖_F: LAPACK's bound is p(n)·ε‖A‖ with a modest p (Golub & Van Loan §7.5.6);
/// p(n) = n is the usual pessimistic choice, since here nothing (no Schur form) measures it.
fn a_priori_backward_error(a: MatRef<'_, f64>) -> f64 {
    (a.nrows().max(1) as f64) * f64::EPSILON * a.norm_l2()
}

/// decompose for a model whose poles all satisfy Re λ < −√(‖E‖‖A‖) (AxisTest's cap, with the
/// a-priori ‖E‖ and the Frobenius norm for ‖A‖₂, both upper bounds): stable whatever their
/// condition numbers, so nothing is kept and no Schur form is needed. None when a pole is
/// closer to the axis or right of it: then `decompose` decides, with the measured backward
/// error and the condition numbers, and keeps the unstable part exactly.
pub fn decompose_dense(model: &StateSpace) -> Result<Option<DenseStable>, Error> {
    check_finite(model)?;
    let (proper, d, d1, d2) = ode_form(model)?;
    let (proper, _) = proper.balanced();
    let scaling = Scaling::of(&proper);
    let scaled = scaling.apply(&proper);
    let a = scaled.a.as_ref();
    let poles = eigenvalues(a)?;
    let perturbation = a_priori_backward_error(a);
    let cap = (perturbation * a.norm_l2()).sqrt();
    if poles.iter().any(|p| p.re >= -cap) {
        return Ok(None);
    }
    let n_y = scaled.c.nrows();
    let n_u = scaled.b.ncols();
    let kept = StrictlyProper {
        a: Mat::zeros(0, 0),
        b: Mat::zeros(0, n_u),
        c: Mat::zeros(n_y, 0),
    };
    let parts = Decomposition {
        stable: scaled.clone(),
        kept,
        d,
        d1,
        d2,
        scaling,
        margin: (JORDAN_PAIR_FACTOR * perturbation).min(cap),
    };
    Ok(Some(DenseStable {
        stable: scaled,
        poles,
        parts,
    }))
}

fn check_finite(model: &StateSpace) -> Result<(), Error> {
    let finite = model.a.is_all_finite()
        && model.b.is_all_finite()
        && model.c.is_all_finite()
        && model.d.is_all_finite()
        && model.e.as_ref().is_none_or(|e| e.is_all_finite())
        && model.d1.as_ref().is_none_or(|m| m.is_all_finite())
        && model.d2.as_ref().is_none_or(|m| m.is_all_finite());
    if !finite {
        return Err(Error::InvalidData(
            "the model has non-finite entries".into(),
        ));
    }
    Ok(())
}

type OdeParts = (StrictlyProper, Mat<f64>, Option<Mat<f64>>, Option<Mat<f64>>);

/// (A, B, C) of the strictly proper part with E = I, and the polynomial part.
fn ode_form(model: &StateSpace) -> Result<OdeParts, Error> {
    let proper = StrictlyProper {
        a: model.a.clone(),
        b: model.b.clone(),
        c: model.c.clone(),
    };
    let Some(e) = &model.e else {
        return Ok((proper, model.d.clone(), model.d1.clone(), model.d2.clone()));
    };
    if let Some(inverted) = invert_e(e.as_ref(), &proper) {
        return Ok((
            inverted,
            model.d.clone(),
            model.d1.clone(),
            model.d2.clone(),
        ));
    }
    let (finite, polynomial) = split_infinite(e.as_ref(), &proper)?;
    let add = |given: &Option<Mat<f64>>, extra: &Mat<f64>| -> Option<Mat<f64>> {
        match given {
            Some(g) => Some(g + extra),
            None if extra.norm_max() == 0.0 => None,
            None => Some(extra.clone()),
        }
    };
    Ok((
        finite,
        &model.d + &polynomial[0],
        add(&model.d1, &polynomial[1]),
        add(&model.d2, &polynomial[2]),
    ))
}

/// (E⁻¹A, E⁻¹B, C) when E is well conditioned.
fn invert_e(e: MatRef<'_, f64>, m: &StrictlyProper) -> Option<StrictlyProper> {
    let n = e.nrows();
    if n == 0 {
        return Some(m.clone());
    }
    let lu = e.partial_piv_lu();
    let inverse = lu.solve(Mat::<f64>::identity(n, n));
    let condition = e.norm_l2() * inverse.norm_l2();
    if !(condition.is_finite() && condition <= direct_inverse_limit()) {
        return None;
    }
    Some(StrictlyProper {
        a: &inverse * &m.a,
        b: &inverse * &m.b,
        c: m.c.clone(),
    })
}

/// The finite and the polynomial part of C (sE − A)⁻¹ B for singular E. With a shift σ at
/// which A − σE is well conditioned and M = (A − σE)⁻¹E (eigen.rs), sE − A = (A − σE)((s−σ)M − I);
/// the eigenvalues μ of M are 1/(λ − σ), and μ = 0 (to the rounding level of eigen.rs) is
/// λ = ∞. An ordered Schur form of M and a Sylvester decoupling give M = V diag(M₁, M₂) V⁻¹:
///   finite part      Ĉ₁ (sI − (σI + M₁⁻¹))⁻¹ M₁⁻¹ B̂₁
///   polynomial part  −Ĉ₂ Σₖ (s − σ)ᵏ M₂ᵏ B̂₂   (M₂ nilpotent; degree ≤ 2 is supported)
/// with B̂ = V⁻¹ (A − σE)⁻¹ B and Ĉ = C V.
fn split_infinite(
    e: MatRef<'_, f64>,
    m: &StrictlyProper,
) -> Result<(StrictlyProper, [Mat<f64>; 3]), Error> {
    let split = shifted_split(e, m, |mu, level, norm_m| {
        mu.norm() > nilpotent_radius(level, norm_m)
    })?;
    let polynomial = polynomial_part(
        split.rest.a.as_ref(),
        split.rest.b.as_ref(),
        split.rest.c.as_ref(),
        split.sigma,
        split.level,
        split.norm_m,
    )?;
    Ok((split.selected, polynomial))
}

/// D0, D1, D2 of −Ĉ₂ Σₖ (s − σ)ᵏ M₂ᵏ B̂₂. M₂'s entries carry rounding of size `level`, so its
/// cube is zero to 3·level·‖M‖²; a larger cube is a polynomial part of degree above 2.
fn polynomial_part(
    m2: MatRef<'_, f64>,
    b2: MatRef<'_, f64>,
    c2: MatRef<'_, f64>,
    sigma: f64,
    level: f64,
    norm_m: f64,
) -> Result<[Mat<f64>; 3], Error> {
    let m2_sq = m2 * m2;
    let m2_cube = &m2_sq * m2;
    if m2_cube.norm_l2() > 3.0 * level * norm_m * norm_m {
        return Err(Error::Unsupported(
            "a descriptor model whose polynomial part has degree above 2 (index above 3)".into(),
        ));
    }
    let p0 = -(c2 * b2);
    let p1 = -(c2 * m2 * b2);
    let p2 = -(c2 * &m2_sq * b2);
    // Σ Pₖ (s − σ)ᵏ in powers of s
    let d0 = &p0 - &p1 * faer::Scale(sigma) + &p2 * faer::Scale(sigma * sigma);
    let d1 = &p1 - &p2 * faer::Scale(2.0 * sigma);
    Ok([d0, d1, p2])
}

/// Which eigenvalues of the balanced, scaled A count as on or right of the imaginary axis.
///
/// The rule: λ is stable when Re λ < −u(λ), u(λ) = min(2κ(λ)‖E‖, √(‖E‖‖A‖)) its own
/// uncertainty; otherwise it is on the axis (or right of it) and kept exactly. Derivation:
/// - The computed Schur form QTQᵀ is exact for A + E with Q̃ the orthogonal matrix nearest to
///   Q: Q = Q̃(I + Δ), 2‖Δ‖ ≈ ‖QᵀQ − I‖, so ‖E‖ ≤ ‖A − QTQᵀ‖ + ‖QᵀQ − I‖‖A‖, measured on the
///   factorization itself (at least ε‖A‖, the rounding of A). A simple eigenvalue then moves
///   by at most κ(λ)‖E‖₂ to first order (κ = ‖x‖‖y‖/|yᴴx| its condition number in the
///   2-norm, linalg/eigenvalue_condition.rs) — LAPACK's approximate error bound ε‖A‖/s of
///   dgeevx (Users' Guide §4.8.1), with the measured backward error for ε‖A‖. An eigenvalue
///   with |Re λ| within that cannot be told from one on the axis.
/// - The norms are 2-norms, computed (singular values): the Frobenius norm or √(‖·‖₁‖·‖∞) are
///   upper bounds too, but larger by up to √n on a rounding residual — on the finite-element
///   beam in physical coordinates of tests/it/engine_physical_beam.rs (ζ = 1% at the lowest
///   mode) either puts that mode at its own uncertainty.
/// - A 2×2 Jordan block — the double pole s = 0 of a rigid-body mode, coupling ν — is split by
///   a perturbation e ≤ ‖E‖ across it into λ = ±√(eν), whose κ ≈ ½√(ν/e): the first-order
///   estimate κ‖E‖ ≥ ½|λ| falls short of the move by the factor 2 (JORDAN_PAIR_FACTOR), so
///   u = 2κ‖E‖ ≥ |λ| covers it, and an undamped oscillator or a rigid-body pair computed
///   slightly left of the axis stays kept.
/// - No eigenvalue of a block of size ≤ 2 moves by more than about √(‖E‖‖A‖) (the coupling ν
///   is at most ‖A‖): u is capped there, which matters where first-order theory breaks down
///   (κ of order 1/ε at an exactly repeated defective eigenvalue).
///
/// Scale: every quantity is that of the balanced matrix (linalg/balance.rs), so a diagonal
/// similarity of the model does not change it beyond a factor of about 2 per state of the
/// balancing's stopping rule; a time scaling multiplies Re λ and u alike. No quantity is
/// measured against ‖A‖ of the unbalanced model: on a finite-element model in physical
/// coordinates ‖A‖ ≈ ω_max² drops to about max |λ| = ω_max, κ of the lowest mode is about
/// ω_max/ω₁, and that mode is kept only if its damping ζ₁ω₁ is below about ε·ω_max²/ω₁, the
/// accuracy at which any backward-stable eigensolver finds it.
struct AxisTest {
    /// the bound on ‖E‖₂, the backward error of the Schur form
    perturbation: f64,
    /// √(‖E‖₂‖A‖₂), the largest move of an eigenvalue in a block of size ≤ 2
    cap: f64,
    /// (λ, κ(λ)) per diagonal block of the Schur form, in order; κ is computed (O(n²) each)
    /// only where it decides: for −cap < Re λ < 0 (elsewhere it is left at 1)
    blocks: Vec<(c64, f64)>,
}

/// The first-order estimate's shortfall at a 2×2 Jordan block (see AxisTest).
const JORDAN_PAIR_FACTOR: f64 = 2.0;

impl AxisTest {
    fn of(a: MatRef<'_, f64>, schur: &RealSchur) -> AxisTest {
        let size = two_norm(a);
        let perturbation = backward_error_bound(a, schur, size);
        let cap = (perturbation * size).sqrt();
        let t = schur.t.as_ref();
        let all = quasi_blocks(t);
        let blocks = all
            .iter()
            .map(|&block| {
                let lambda = block_eigenvalue(t, block);
                let decided = lambda.re <= -cap || lambda.re >= 0.0;
                let kappa = if decided {
                    1.0
                } else {
                    eigenvalue_condition(t, &all, block)
                };
                (lambda, kappa)
            })
            .collect();
        AxisTest {
            perturbation,
            cap,
            blocks,
        }
    }

    /// The smallest uncertainty of any eigenvalue (κ ≥ 1): Re λ < −margin is the weakest
    /// possible claim of stability, the one the iterative methods apply to their iterates.
    fn margin(&self) -> f64 {
        self.uncertainty(1.0)
    }

    fn uncertainty(&self, kappa: f64) -> f64 {
        (JORDAN_PAIR_FACTOR * kappa * self.perturbation).min(self.cap)
    }

    /// Stable: Re λ < −uncertainty(λ). `reorder` asks about each block before it moves any
    /// block below it, so λ is bit-identical to a value of `blocks`; equal eigenvalues are
    /// stable only if every copy is. An unknown value (none is expected) gets the cap.
    fn is_stable(&self, lambda: c64) -> bool {
        let mut copies = self
            .blocks
            .iter()
            .filter(|(mu, _)| *mu == lambda)
            .peekable();
        if copies.peek().is_none() {
            return lambda.re < -self.cap;
        }
        copies.all(|&(_, kappa)| lambda.re < -self.uncertainty(kappa))
    }
}

/// ‖M‖₂, the largest singular value (O(n³), as the Schur form itself); the Frobenius norm,
/// an upper bound, if the singular values fail to converge.
fn two_norm(m: MatRef<'_, f64>) -> f64 {
    m.singular_values()
        .ok()
        .and_then(|values| values.first().copied())
        .unwrap_or_else(|| m.norm_l2())
}

/// ‖E‖₂ ≤ ‖A − QTQᵀ‖₂ + ‖QᵀQ − I‖₂‖A‖₂ (see AxisTest), at least ε‖A‖₂; `size` = ‖A‖₂.
fn backward_error_bound(a: MatRef<'_, f64>, schur: &RealSchur, size: f64) -> f64 {
    let n = a.nrows();
    let residual = a - &schur.q * &schur.t * schur.q.transpose();
    let departure = schur.q.transpose() * &schur.q - Mat::<f64>::identity(n, n);
    let bound = two_norm(residual.as_ref()) + two_norm(departure.as_ref()) * size;
    bound.max(f64::EPSILON * size)
}

/// The real Schur form of A = [[T₁, X, Y], [0, B, Z], [0, 0, T₂]] (balancing's permuted form,
/// T₁ and T₂ upper triangular, B = A[coupled, coupled]) from that of B alone, B = Q_B T_B Q_Bᵀ:
/// Q = diag(I, Q_B, I), T = [[T₁, X Q_B, Y], [0, T_B, Q_BᵀZ], [0, 0, T₂]] (dgebal + dhseqr with
/// ilo, ihi). The isolated eigenvalues stay exact, and exactly decoupled from B's where A's
/// X, Y, Z are zero (a rigid-body or divergent state not coupled to the rest).
fn permuted_schur(a: MatRef<'_, f64>, coupled: std::ops::Range<usize>) -> Result<RealSchur, Error> {
    let n = a.nrows();
    let (low, size) = (coupled.start, coupled.len());
    let inner = real_schur(a.submatrix(low, low, size, size))?;
    let mut t = a.to_owned();
    let mut q = Mat::<f64>::identity(n, n);
    q.as_mut()
        .submatrix_mut(low, low, size, size)
        .copy_from(&inner.q);
    t.as_mut()
        .submatrix_mut(low, low, size, size)
        .copy_from(&inner.t);
    let above = a.submatrix(0, low, low, size) * &inner.q;
    t.as_mut()
        .submatrix_mut(0, low, low, size)
        .copy_from(&above);
    let right = n - low - size;
    let beside = inner.q.transpose() * a.submatrix(low, low + size, size, right);
    t.as_mut()
        .submatrix_mut(low, low + size, size, right)
        .copy_from(&beside);
    Ok(RealSchur { t, q })
}

/// (stable part in Schur coordinates, kept part, margin).
fn split_stable(
    m: &StrictlyProper,
    coupled: std::ops::Range<usize>,
) -> Result<(StrictlyProper, StrictlyProper, f64), Error> {
    let n = m.a.nrows();
    let mut schur = permuted_schur(m.a.as_ref(), coupled)?;
    let axis = AxisTest::of(m.a.as_ref(), &schur);
    let stable_count = reorder(&mut schur, |lambda| axis.is_stable(lambda))?;
    let decoupled = decouple(&schur, stable_count)?;
    let b = decoupled.input_in_blocks(&m.b);
    let c = decoupled.output_in_blocks(&m.c);
    let k = stable_count;
    let t = decoupled.t.as_ref();
    let part = |start: usize, size: usize| StrictlyProper {
        a: t.submatrix(start, start, size, size).to_owned(),
        b: b.subrows(start, size).to_owned(),
        c: c.subcols(start, size).to_owned(),
    };
    Ok((part(0, k), part(k, n - k), axis.margin()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::models::evaluate::direct_eval;

    fn response_error(a: &StateSpace, b: &StateSpace, omegas: &[f64]) -> f64 {
        omegas
            .iter()
            .map(|&w| {
                let s = c64::new(0.0, w);
                let (x, y) = (direct_eval(a, s).unwrap(), direct_eval(b, s).unwrap());
                (&x - &y).norm_l2() / x.norm_l2()
            })
            .fold(0.0, f64::max)
    }

    fn random_model(rng: &mut Rng, n: usize, shift: f64) -> StateSpace {
        let mut a = Mat::from_fn(n, n, |_, _| rng.normal());
        for i in 0..n {
            a[(i, i)] -= shift;
        }
        StateSpace {
            e: None,
            a,
            b: Mat::from_fn(n, 2, |_, _| rng.normal()),
            c: Mat::from_fn(3, n, |_, _| rng.normal()),
            d: Mat::from_fn(3, 2, |_, _| rng.normal()),
            d1: None,
            d2: None,
        }
    }

    /// A random model with poles on both sides: the split keeps the response, the stable part
    /// has only Re λ < 0, the kept part only Re λ ≥ 0.
    #[test]
    fn stable_antistable_split_keeps_the_response() {
        let mut rng = Rng::new(17);
        let model = random_model(&mut rng, 14, 0.5);
        let parts = decompose(&model).unwrap();
        let stable = parts.stable_schur();
        assert!(stable.eigenvalues().iter().all(|z| z.re < -parts.margin));
        let kept = real_schur(parts.kept.a.as_ref()).unwrap();
        assert!(kept.eigenvalues().iter().all(|z| z.re > 0.0));
        assert!(parts.kept.a.nrows() > 0 && parts.stable.a.nrows() > 0);
        let rebuilt = parts.reassemble(&parts.stable.clone());
        let omegas = [0.0, 0.1, 0.7, 2.0, 9.0, 50.0];
        assert!(response_error(&model, &rebuilt, &omegas) < 1e-10);
    }

    /// A descriptor model with singular E and a polynomial part of degree 2: the impulsive
    /// chain of a 3×3 nilpotent block (E = shift, A = I) gives −(s N² + ...) terms; the split
    /// recovers the response with E = I and D, D1, D2.
    #[test]
    fn singular_e_polynomial_part_is_separated() {
        let mut rng = Rng::new(4);
        let nf = 5;
        let n = nf + 3;
        let finite = random_model(&mut rng, nf, 3.0);
        // block diag(I, N) for E and diag(A_f, I) for A, with N the 3×3 shift: C (sN − I)⁻¹ B
        // = −(I + sN + s²N²) on the infinite block
        let mut e = Mat::<f64>::zeros(n, n);
        let mut a = Mat::<f64>::zeros(n, n);
        for i in 0..nf {
            e[(i, i)] = 1.0;
            for j in 0..nf {
                a[(i, j)] = finite.a[(i, j)];
            }
        }
        for k in 0..3 {
            a[(nf + k, nf + k)] = 1.0;
            if k < 2 {
                e[(nf + k, nf + k + 1)] = 1.0;
            }
        }
        // mix the coordinates so that nothing is block structured
        let q = crate::numerics::linalg::svd::orthonormal_columns(
            Mat::from_fn(n, n, |_, _| rng.normal()).as_ref(),
        );
        let b = Mat::from_fn(n, 2, |_, _| rng.normal());
        let c = Mat::from_fn(3, n, |_, _| rng.normal());
        let model = StateSpace {
            e: Some(q.transpose() * &e * &q),
            a: q.transpose() * &a * &q,
            b: q.transpose() * &b,
            c: &c * &q,
            d: Mat::zeros(3, 2),
            d1: None,
            d2: None,
        };
        let parts = decompose(&model).unwrap();
        assert_eq!(parts.stable.a.nrows() + parts.kept.a.nrows(), nf);
        assert!(parts.d2.as_ref().is_some_and(|d2| d2.norm_max() > 1e-3));
        let rebuilt = parts.reassemble(&parts.stable.clone());
        let omegas = [0.0, 0.1, 0.7, 2.0, 9.0, 50.0];
        assert!(response_error(&model, &rebuilt, &omegas) < 1e-9);
    }
}
