//! Consistent state bases across Mach (paper 003, "State coordinate transformation for state
//! vector consistency"): every local model in its modal basis P_mod = P_modc T_Δ P_cr, the free
//! diagonal scalings T_Δ fixed by one rule, and the modes put in the same order at every Mach.
//!
//! The paper goes on from the modal basis to a regularized companion basis, whose entries are
//! the characteristic polynomial's coefficients; it calls that basis badly conditioned and
//! balances it with powers of two. Here the modal basis itself is the consistent basis: its
//! entries are the poles and the residue factors, which vary as smoothly with Mach as the
//! modes do, and its conditioning is that of the eigenvectors. What the paper's T_Δ leaves free
//! is fixed so that the matrices are functions of Mach, not of the eigensolver:
//!
//! - order: at the first training Mach real poles first, by increasing value, then complex
//!   pairs by increasing imaginary part; at each next Mach the modes are assigned to the
//!   previous ones by a minimum-cost assignment on the distance between the new poles and the
//!   ones predicted by linear extrapolation of the two previous Mach numbers (`matched`);
//! - scale: each mode's input factor of unit norm, ‖bⱼ‖ = 1, so that its output factor cⱼ is
//!   linear in its residue cⱼbⱼ. Balancing the two (‖cⱼ‖ = ‖bⱼ‖) is not smooth where a
//!   residue's output factor passes through zero, and a product of two separately fitted
//!   factors loses the digits of residues that cancel between neighbouring poles: measured on
//!   possio_train.json, whose minimum-state fits have such pairs, the balanced form's instances
//!   between the training Mach numbers were off by factors of 10 to 100;
//! - sign or phase: the entry of bⱼ that is largest in magnitude, summed over the Mach
//!   numbers, is real and positive at every Mach.

use faer::{c64, Mat};

use crate::numerics::linalg::assignment::assign;
use crate::numerics::models::modal_form::modal_form;
use crate::numerics::models::pole_residue::{PairTerm, PoleResidue, RealTerm};
use crate::numerics::models::state_space::StateSpace;
use crate::numerics::Error;

/// The local models (one per Mach, `mach` increasing) in one consistent modal basis: in each,
/// the real terms and then the pair terms, every term of rank one, term j the same mode at
/// every Mach. An error names `states` when the models do not have the same numbers of real
/// poles and complex pairs at every Mach.
pub fn consistent_basis(local: &[StateSpace], mach: &[f64]) -> Result<Vec<PoleResidue>, Error> {
    let modal: Vec<PoleResidue> = local.iter().map(modal_of).collect::<Result<_, _>>()?;
    check_counts(&modal, mach)?;
    let mut ordered: Vec<PoleResidue> = Vec::with_capacity(modal.len());
    for (m, model) in modal.into_iter().enumerate() {
        let next = if m == 0 {
            sorted(model)
        } else {
            let predicted = predicted_poles(&ordered, mach, m);
            matched(&predicted, model)
        };
        ordered.push(next);
    }
    normalize(&mut ordered);
    Ok(ordered)
}

/// The modal (pole–residue) form of one local realization, its polynomial part kept.
fn modal_of(ss: &StateSpace) -> Result<PoleResidue, Error> {
    if ss.e.is_some() {
        return Err(Error::InvalidData(
            "a consistent modal basis needs local models in ODE form (E = I)".into(),
        ));
    }
    let mut model = modal_form(ss.a.as_ref(), ss.b.as_ref(), ss.c.as_ref(), ss.d.as_ref())?;
    if let Some(d1) = &ss.d1 {
        model.d1 = d1.clone();
    }
    if let Some(d2) = &ss.d2 {
        model.d2 = d2.clone();
    }
    Ok(model)
}

/// The same numbers of real poles and complex pairs at every Mach, else no basis joins them.
fn check_counts(modal: &[PoleResidue], mach: &[f64]) -> Result<(), Error> {
    let counts = |m: &PoleResidue| (m.real_terms.len(), m.pair_terms.len());
    for k in 1..modal.len() {
        let ((r0, q0), (r1, q1)) = (counts(&modal[k - 1]), counts(&modal[k]));
        if (r0, q0) != (r1, q1) {
            return Err(Error::option(
                "states",
                format!(
                    "the local model at Mach {} has {r0} real poles and {q0} complex pairs, the \
                     one at Mach {} {r1} and {q1}: a complex pair becomes two real poles between \
                     them, and no consistent modal basis joins the two; ask for fewer `states`, \
                     or \"method\": \"minimum_state\" (real lag poles only)",
                    mach[k - 1],
                    mach[k]
                ),
            ));
        }
    }
    Ok(())
}

/// Real terms by increasing pole, pair terms by increasing imaginary part.
fn sorted(mut model: PoleResidue) -> PoleResidue {
    model.real_terms.sort_by(|a, b| a.pole.total_cmp(&b.pole));
    model.pair_terms.sort_by(|a, b| {
        (a.pole.im, a.pole.re)
            .partial_cmp(&(b.pole.im, b.pole.re))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    model
}

/// The poles expected at Mach index m: the previous Mach's, moved along the line through the
/// two previous ones (the previous ones alone at m = 1).
fn predicted_poles(ordered: &[PoleResidue], mach: &[f64], m: usize) -> (Vec<c64>, Vec<c64>) {
    let last = &ordered[m - 1];
    let poles = |model: &PoleResidue| -> (Vec<c64>, Vec<c64>) {
        (
            model
                .real_terms
                .iter()
                .map(|t| c64::new(t.pole, 0.0))
                .collect(),
            model.pair_terms.iter().map(|t| t.pole).collect(),
        )
    };
    let (real, pairs) = poles(last);
    if m < 2 {
        return (real, pairs);
    }
    let (real0, pairs0) = poles(&ordered[m - 2]);
    let ratio = (mach[m] - mach[m - 1]) / (mach[m - 1] - mach[m - 2]);
    let extrapolate = |now: Vec<c64>, before: Vec<c64>| -> Vec<c64> {
        now.iter()
            .zip(&before)
            .map(|(p, q)| *p + (*p - *q) * ratio)
            .collect()
    };
    (extrapolate(real, real0), extrapolate(pairs, pairs0))
}

/// The terms of `model` reordered so that term j is the one a minimum-cost assignment gives
/// to predicted pole j; the cost |p − q|/(|p| + |q|) is relative, since the poles of one model
/// span decades and an absolute distance would pair the small ones at random.
fn matched(predicted: &(Vec<c64>, Vec<c64>), mut model: PoleResidue) -> PoleResidue {
    let real: Vec<c64> = model
        .real_terms
        .iter()
        .map(|t| c64::new(t.pole, 0.0))
        .collect();
    let pairs: Vec<c64> = model.pair_terms.iter().map(|t| t.pole).collect();
    let real_order = assign(&costs(&predicted.0, &real));
    let pair_order = assign(&costs(&predicted.1, &pairs));
    model.real_terms = real_order
        .iter()
        .map(|&j| model.real_terms[j].clone())
        .collect();
    model.pair_terms = pair_order
        .iter()
        .map(|&j| model.pair_terms[j].clone())
        .collect();
    model
}

fn costs(from: &[c64], to: &[c64]) -> Vec<Vec<f64>> {
    from.iter()
        .map(|p| {
            to.iter()
                .map(|q| {
                    let scale = p.norm() + q.norm();
                    if scale > 0.0 {
                        (*p - *q).norm() / scale
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

/// Every mode's scale (‖b‖ = 1) and sign or phase (its reference entry of b real positive)
/// fixed the same way at every Mach.
fn normalize(models: &mut [PoleResidue]) {
    let Some(first) = models.first() else {
        return;
    };
    let (n_real, n_pairs) = (first.real_terms.len(), first.pair_terms.len());
    for j in 0..n_real {
        let terms: Vec<(Mat<c64>, Mat<c64>)> = models
            .iter()
            .map(|m| {
                let t = &m.real_terms[j];
                (to_complex(&t.c), to_complex(&t.b))
            })
            .collect();
        for (m, (c, b)) in models.iter_mut().zip(normalized(terms)) {
            let term: &mut RealTerm = &mut m.real_terms[j];
            term.c = Mat::from_fn(c.nrows(), 1, |i, _| c[(i, 0)].re);
            term.b = Mat::from_fn(1, b.ncols(), |_, l| b[(0, l)].re);
        }
    }
    for j in 0..n_pairs {
        let terms: Vec<(Mat<c64>, Mat<c64>)> = models
            .iter()
            .map(|m| (m.pair_terms[j].c.clone(), m.pair_terms[j].b.clone()))
            .collect();
        for (m, (c, b)) in models.iter_mut().zip(normalized(terms)) {
            let term: &mut PairTerm = &mut m.pair_terms[j];
            term.c = c;
            term.b = b;
        }
    }
}

fn to_complex(m: &Mat<f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

/// One mode's factors (c column, b row) at every Mach, scaled by a complex α per Mach (c α,
/// b/α: the residue c b unchanged) so that ‖b‖ = 1 and b[r] > 0 for the reference entry r.
/// For a real mode α is real (its factors are real and b[r] real already), so α = ±‖b‖.
fn normalized(terms: Vec<(Mat<c64>, Mat<c64>)>) -> Vec<(Mat<c64>, Mat<c64>)> {
    let reference = reference_entry(&terms);
    terms
        .into_iter()
        .map(|(c, b)| {
            let nb = b.norm_l2();
            if nb.is_nan() || nb == 0.0 {
                // an uncontrollable mode: nothing in the response fixes its scale
                return (c, b);
            }
            let pivot = b[(0, reference)];
            let phase = if pivot.norm() > 0.0 {
                pivot / pivot.norm()
            } else {
                c64::new(1.0, 0.0)
            };
            // b/α with α = phase·‖b‖: of unit norm, and b[r]/α = |b[r]|/‖b‖ > 0
            let alpha = phase * nb;
            let inverse = alpha.inv();
            (&c * faer::Scale(alpha), &b * faer::Scale(inverse))
        })
        .collect()
}

/// The entry k of b largest in magnitude relative to ‖b‖, summed over the Mach numbers.
fn reference_entry(terms: &[(Mat<c64>, Mat<c64>)]) -> usize {
    let n_u = terms.first().map_or(0, |(_, b)| b.ncols());
    let weight = |k: usize| -> f64 {
        terms
            .iter()
            .map(|(_, b)| {
                let norm = b.norm_l2();
                if norm > 0.0 {
                    b[(0, k)].norm() / norm
                } else {
                    0.0
                }
            })
            .sum()
    };
    (0..n_u)
        .max_by(|&x, &y| weight(x).total_cmp(&weight(y)))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::linalg::solve::solve_complex;

    /// A smooth family already in the consistent form: two real poles, −2 + M and −1 − 2M, in
    /// their order at Mach 0.2 (−1.8 < −1.4), which they swap at M = 1/3; two complex pairs
    /// by increasing imaginary part; every b of unit norm with a dominant real positive first
    /// entry.
    fn family(mach: f64) -> PoleResidue {
        let (n_y, n_u) = (2, 3);
        let unit = |b: Mat<c64>| {
            let norm = b.norm_l2();
            &b * faer::Scale(c64::new(1.0 / norm, 0.0))
        };
        let b_of = |k: f64, complex: bool| {
            let im = if complex { 0.2 * k * mach } else { 0.0 };
            unit(Mat::from_fn(1, n_u, |_, l| match l {
                0 => c64::new(2.0 + mach, 0.0),
                _ => c64::new(0.3 * (k + l as f64 * mach).sin(), im),
            }))
        };
        let c_of = |k: f64, complex: bool| {
            let im = if complex { 0.5 } else { 0.0 };
            Mat::from_fn(n_y, 1, |i, _| {
                c64::new(1.0 + k * mach + i as f64, im * (k + i as f64) * mach)
            })
        };
        let real = |pole: f64, k: f64| {
            let (b, c) = (b_of(k, false), c_of(k, false));
            RealTerm {
                pole,
                c: Mat::from_fn(n_y, 1, |i, _| c[(i, 0)].re),
                b: Mat::from_fn(1, n_u, |_, l| b[(0, l)].re),
            }
        };
        let pair = |pole: c64, k: f64| PairTerm {
            pole,
            c: c_of(k, true),
            b: b_of(k, true),
        };
        PoleResidue {
            real_terms: vec![real(-2.0 + mach, 2.0), real(-1.0 - 2.0 * mach, 1.0)],
            pair_terms: vec![
                pair(c64::new(-0.2 - 0.1 * mach, 1.0 + mach), 3.0),
                pair(c64::new(-0.3, 4.0 - 2.0 * mach), 4.0),
            ],
            d0: Mat::from_fn(n_y, n_u, |i, l| mach * (i + l) as f64),
            d1: Mat::from_fn(n_y, n_u, |i, l| 0.1 * mach * (i * l) as f64),
            d2: Mat::zeros(n_y, n_u),
        }
    }

    /// (T⁻¹AT, T⁻¹B, CT) for a random T: a different basis, and a different mode order.
    fn transformed(ss: &StateSpace, rng: &mut Rng) -> StateSpace {
        let n = ss.order();
        let t = Mat::from_fn(n, n, |_, _| c64::new(rng.normal(), 0.0));
        let identity = Mat::<c64>::from_fn(n, n, |i, j| c64::new((i == j) as u8 as f64, 0.0));
        let t_inv = solve_complex(t.as_ref(), identity.as_ref()).unwrap();
        let real = |m: Mat<c64>| Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].re);
        let t_re = real(t.clone());
        let t_inv = real(t_inv);
        StateSpace {
            e: None,
            a: &t_inv * &ss.a * &t_re,
            b: &t_inv * &ss.b,
            c: &ss.c * &t_re,
            ..ss.clone()
        }
    }

    /// The family's realizations at six Mach numbers, each in a random basis: after the
    /// consistent-basis step the matrices are the family's own, to rounding — the crossing
    /// real poles kept on their own curves by the extrapolated assignment.
    #[test]
    fn random_bases_and_orders_are_undone() {
        let mach = [0.2, 0.25, 0.3, 0.4, 0.5, 0.6];
        let reference: Vec<PoleResidue> = mach.iter().map(|&m| family(m)).collect();
        let mut rng = Rng::new(7);
        let local: Vec<StateSpace> = reference
            .iter()
            .map(|m| transformed(&m.to_state_space(), &mut rng))
            .collect();
        let consistent = consistent_basis(&local, &mach).unwrap();
        for ((got, want), m) in consistent.iter().zip(&reference).zip(mach) {
            let (got, want) = (got.to_state_space(), want.to_state_space());
            for (g, w, name) in [
                (&got.a, &want.a, "A"),
                (&got.b, &want.b, "B"),
                (&got.c, &want.c, "C"),
                (&got.d, &want.d, "D"),
            ] {
                let difference = (g - w).norm_max();
                assert!(
                    difference <= 1e-10 * w.norm_max().max(1.0),
                    "Mach {m}: {name} off by {difference}"
                );
            }
        }
        let first = &consistent[0].real_terms;
        let last = &consistent[5].real_terms;
        assert!(first[0].pole < first[1].pole && last[0].pole > last[1].pole);
    }

    /// A complex pair at one Mach and two real poles at the next: an error naming `states`.
    #[test]
    fn a_pair_that_turns_into_two_real_poles_is_refused_naming_states() {
        let pair = family(0.2).to_state_space();
        let mut split = pair.clone();
        // the first pair's block [[σ, −ω], [ω, σ]] made [[σ, 0], [0, 2σ]]: two real poles
        let first_pair = 2;
        split.a[(first_pair, first_pair + 1)] = 0.0;
        split.a[(first_pair + 1, first_pair)] = 0.0;
        split.a[(first_pair + 1, first_pair + 1)] *= 2.0;
        let error = consistent_basis(&[pair, split], &[0.2, 0.3]).unwrap_err();
        assert!(
            matches!(&error, Error::InvalidOption { option, .. } if option == "states"),
            "{error}"
        );
    }
}
