//! The pole–residue form of a real state space (A, B, C, D) by eigendecomposition: with
//! A = V Λ V⁻¹ the residue of pole λₖ is (C vₖ)(wₖᵀ B), wₖᵀ the k-th row of V⁻¹ (Gilbert 1963).

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::solve::{solve_complex, to_complex};
use crate::numerics::models::pole_residue::{PairTerm, PoleResidue, RealTerm};
use crate::numerics::Error;

/// Above this condition number of the eigenvector matrix V, V⁻¹ and with it the residues lose
/// more than half of the digits (as `evaluate::MODAL_CONDITION_LIMIT`): A is then too close
/// to a defective matrix for a pole–residue form.
const CONDITION_LIMIT: f64 = 1e8;

/// C (sI − A)⁻¹ B + D as one rank-one term per eigenvalue (a real term per real eigenvalue, a
/// pair term per conjugate pair): as many states as A, and the same response to rounding.
pub fn modal_form(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    d: MatRef<'_, f64>,
) -> Result<PoleResidue, Error> {
    let (n, n_y, n_u) = (a.nrows(), c.nrows(), b.ncols());
    let mut model = PoleResidue {
        real_terms: Vec::new(),
        pair_terms: Vec::new(),
        d0: d.to_owned(),
        d1: Mat::zeros(n_y, n_u),
        d2: Mat::zeros(n_y, n_u),
    };
    if n == 0 {
        return Ok(model);
    }
    if !(a.is_all_finite() && b.is_all_finite() && c.is_all_finite()) {
        return Err(Error::NonFinite("a model to bring to pole–residue form"));
    }
    let eigen = a
        .eigen()
        .map_err(|_| Error::NoConvergence("eigendecomposition"))?;
    let v = eigen.U().to_owned();
    let identity = Mat::<c64>::from_fn(n, n, |i, j| c64::new((i == j) as u8 as f64, 0.0));
    let v_inv = solve_complex(v.as_ref(), identity.as_ref())
        .ok_or(Error::NoConvergence("eigendecomposition"))?;
    let condition = v.norm_l2() * v_inv.norm_l2();
    if condition.is_nan() || condition >= CONDITION_LIMIT {
        return Err(nearly_defective());
    }
    let left = to_complex(c) * &v;
    let right = &v_inv * to_complex(b);
    let poles: Vec<c64> = (0..n).map(|k| eigen.S()[k]).collect();
    // the eigenvalues of a real matrix come in exact conjugate pairs (real Schur form): one
    // term per pair, from its member with Im > 0
    let above = poles.iter().filter(|p| p.im > 0.0).count();
    let below = poles.iter().filter(|p| p.im < 0.0).count();
    if above != below {
        return Err(Error::NoConvergence(
            "eigendecomposition (unpaired complex eigenvalues)",
        ));
    }
    for (k, &p) in poles.iter().enumerate() {
        let (l, r) = balanced_factors(
            Mat::from_fn(n_y, 1, |i, _| left[(i, k)]),
            Mat::from_fn(1, n_u, |_, j| right[(k, j)]),
        );
        if p.im == 0.0 {
            let (c, b) = real_rank_one(&l, &r);
            model.real_terms.push(RealTerm { pole: p.re, c, b });
        } else if p.im > 0.0 {
            model.pair_terms.push(PairTerm {
                pole: p,
                c: l,
                b: r,
            });
        }
    }
    Ok(model)
}

fn nearly_defective() -> Error {
    Error::Unsupported(
        "the stabilized model's state matrix is nearly defective (repeated poles with a single \
         eigenvector): its pole–residue (ODE) form would lose its digits; use \"form\": \
         \"descriptor\""
            .into(),
    )
}

/// l and r scaled to one norm (their product unchanged): eigenvectors have arbitrary size.
fn balanced_factors(l: Mat<c64>, r: Mat<c64>) -> (Mat<c64>, Mat<c64>) {
    let (nl, nr) = (l.norm_l2(), r.norm_l2());
    if !(nl > 0.0 && nr > 0.0) {
        return (l, r);
    }
    let t = (nr / nl).sqrt();
    (
        &l * faer::Scale(c64::new(t, 0.0)),
        &r * faer::Scale(c64::new(1.0 / t, 0.0)),
    )
}

/// The residue l r of a real eigenvalue is real; l and r are real vectors up to one phase
/// e^{iθ}, which the largest entry of l fixes.
fn real_rank_one(l: &Mat<c64>, r: &Mat<c64>) -> (Mat<f64>, Mat<f64>) {
    let pivot = (0..l.nrows())
        .map(|i| l[(i, 0)])
        .max_by(|x, y| x.norm().total_cmp(&y.norm()))
        .unwrap_or(c64::new(1.0, 0.0));
    let phase = if pivot.norm() > 0.0 {
        pivot / pivot.norm()
    } else {
        c64::new(1.0, 0.0)
    };
    let c = Mat::from_fn(l.nrows(), 1, |i, _| (l[(i, 0)] * phase.conj()).re);
    let b = Mat::from_fn(1, r.ncols(), |_, j| (r[(0, j)] * phase).re);
    (c, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::models::evaluate::{direct_eval, Evaluator};
    use crate::numerics::models::state_space::StateSpace;

    /// A random real model with real and complex poles: its pole–residue form has one state
    /// per pole and the response of (A, B, C, D) by one LU solve per point.
    #[test]
    fn the_modal_form_keeps_the_response_and_the_order() {
        let mut rng = Rng::new(23);
        let n = 9;
        let a = Mat::from_fn(n, n, |_, _| rng.normal());
        let b = Mat::from_fn(n, 3, |_, _| rng.normal());
        let c = Mat::from_fn(2, n, |_, _| rng.normal());
        let d = Mat::from_fn(2, 3, |_, _| rng.normal());
        let model = modal_form(a.as_ref(), b.as_ref(), c.as_ref(), d.as_ref()).unwrap();
        assert_eq!(model.order(), n);
        assert!(!model.pair_terms.is_empty() && !model.real_terms.is_empty());
        let ss = StateSpace {
            e: None,
            a,
            b,
            c,
            d,
            d1: None,
            d2: None,
        };
        let modal = Evaluator::from_pole_residue(&model);
        for w in [0.0, 0.3, 1.7, 12.0] {
            let s = c64::new(0.0, w);
            let want = direct_eval(&ss, s).unwrap();
            let got = modal.eval(s).unwrap();
            assert!((&want - &got).norm_l2() < 1e-10 * want.norm_l2(), "ω = {w}");
        }
    }

    /// A Jordan block has one eigenvector for two poles: refused, not returned inaccurate.
    #[test]
    fn a_defective_matrix_is_refused() {
        let mut a = Mat::<f64>::zeros(2, 2);
        a[(0, 0)] = -1.0;
        a[(1, 1)] = -1.0;
        a[(0, 1)] = 1.0;
        let b = Mat::from_fn(2, 1, |_, _| 1.0);
        let c = Mat::from_fn(1, 2, |_, _| 1.0);
        let d = Mat::zeros(1, 1);
        assert!(modal_form(a.as_ref(), b.as_ref(), c.as_ref(), d.as_ref()).is_err());
    }
}
