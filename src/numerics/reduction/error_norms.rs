//! How far a reduced model is from the stable part it replaces (paper 003 §2, the H2 and H∞
//! norms of the error system G_s − G_r): ‖G‖²_H2 = ‖C Z‖²_F with X = Z Zᵀ the controllability
//! Gramian of the error system (Hammarling), and the H∞ norm as the largest σ_max(G(iω)) over
//! a frequency grid dense around every pole of G_s and of G_r. Over a band Ω (paper 004 §3.4,
//! Gawronski & Juang 1990): ‖G‖²_{H2,Ω} = tr(C P_Ω Cᵀ) with P_Ω = S P + P Sᵀ, S = S_Ω(A) the
//! resolvent integral of linalg/matrix_log.rs, so ‖G‖²_{H2,Ω} = 2 tr(C S P Cᵀ).

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::lyapunov::controllability_factor;
use crate::numerics::linalg::matrix_log::band_resolvent_integral;
use crate::numerics::linalg::schur::quasi_blocks;
use crate::numerics::linalg::schur::{real_schur, RealSchur};
use crate::numerics::linalg::sign_function::block_diagonal_controllability_factor;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::reduction::decomposition::StrictlyProper;
use crate::numerics::{Error, Monitor, StateSpace};

/// Relative errors of a reduced stable part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorNorms {
    /// ‖G_s − G_r‖_H2 / ‖G_s‖_H2
    pub h2_error: f64,
    /// max_grid σ_max(G_s − G_r) / max_grid σ_max(G_s)
    pub hinf_error: f64,
    pub grid_points: usize,
    /// ‖G_s‖_H2 (in the variables the parts are given in)
    pub full_h2: f64,
}

/// Offsets from a pole's frequency Im p, in units of its damping |Re p|. Near a pole the
/// response is R/(iω − p), whose magnitude is a Lorentzian of half-width |Re p|: samples a
/// quarter half-width apart at the peak miss at most 1 − (1 + 1/64)^{-1/2} ≈ 0.8% of it, and
/// the wider ones follow its flanks.
const POLE_OFFSETS: [f64; 11] = [0.0, -0.25, 0.25, -0.5, 0.5, -1.0, 1.0, -2.0, 2.0, -4.0, 4.0];
/// Log-spaced points per decade between the band edges.
const POINTS_PER_DECADE: f64 = 40.0;
/// The log grid reaches this factor beyond the smallest and the largest pole modulus.
const BAND_MARGIN: f64 = 10.0;

/// The relative H2 and H∞ errors of `reduced` against `full`; `full_schur` is the real Schur
/// form of full.a, `full_controllability` (if at hand) the factor Z with X = Z Zᵀ of `full`.
pub fn relative_errors(
    full: &StrictlyProper,
    full_schur: &RealSchur,
    reduced: &StrictlyProper,
    full_controllability: Option<&Mat<f64>>,
) -> Result<ErrorNorms, Error> {
    if full.a.nrows() == 0 {
        return Ok(ErrorNorms {
            h2_error: 0.0,
            hinf_error: 0.0,
            grid_points: 0,
            full_h2: 0.0,
        });
    }
    let reduced_schur = real_schur(reduced.a.as_ref())?;
    let full_h2 = match full_controllability {
        Some(z) => (&full.c * z).norm_l2(),
        None => h2_norm(full, full_schur)?,
    };
    let error = error_system(full, full_schur, reduced, &reduced_schur);
    let error_h2 = h2_norm(&error.0, &error.1)?;
    let mut poles = full_schur.eigenvalues();
    poles.extend(reduced_schur.eigenvalues());
    let omegas = frequency_grid(&poles);
    let full_eval = StableEvaluator::new(full, full_schur);
    let (peak_error, peak_full) = hinf_on_grid(&full_eval, reduced, &omegas)?;
    Ok(ErrorNorms {
        h2_error: ratio(error_h2, full_h2),
        hinf_error: ratio(peak_error, peak_full),
        grid_points: omegas.len(),
        full_h2,
    })
}

/// relative_errors for a full part with a dense A (no Schur form; `poles` its eigenvalues,
/// `full_controllability` its factor Z): the error system's factor by the sign function on
/// diag(A, A_r), whose Newton steps invert A and A_r separately, and the H∞ grid on the modal
/// form (a Schur form only when A's eigenvectors are too ill-conditioned for it).
pub fn relative_errors_dense(
    full: &StrictlyProper,
    poles: &[c64],
    reduced: &StrictlyProper,
    full_controllability: &Mat<f64>,
    monitor: &dyn Monitor,
) -> Result<ErrorNorms, Error> {
    let reduced_schur = real_schur(reduced.a.as_ref())?;
    let full_h2 = (&full.c * full_controllability).norm_l2();
    let commensurate = commensurate(full, reduced);
    let (error, _) = error_system(full, &identity_schur(full), &commensurate, &reduced_schur);
    let blocks = [full.a.as_ref(), reduced.a.as_ref()];
    let z_e = block_diagonal_controllability_factor(&blocks, error.b.as_ref(), monitor)?;
    let error_h2 = (&error.c * &z_e).norm_l2();
    let mut all_poles = poles.to_vec();
    all_poles.extend(reduced_schur.eigenvalues());
    let omegas = frequency_grid(&all_poles);
    let full_eval = match Evaluator::from_state_space(&as_state_space(full)) {
        modal @ Evaluator::Modal(_) => StableEvaluator::Modal(modal),
        Evaluator::Direct(_) => {
            let schur = real_schur(full.a.as_ref())?;
            StableEvaluator::Schur {
                qb: schur.q.transpose() * &full.b,
                cq: &full.c * &schur.q,
                t: schur.t,
            }
        }
    };
    let (peak_error, peak_full) = hinf_on_grid(&full_eval, reduced, &omegas)?;
    Ok(ErrorNorms {
        h2_error: ratio(error_h2, full_h2),
        hinf_error: ratio(peak_error, peak_full),
        grid_points: omegas.len(),
        full_h2,
    })
}

/// G_r in states scaled by a power of two d so that d⁻¹B_r is as large as B: the same transfer
/// function. The sign function compresses the error system's factor relative to its largest
/// singular value, so both blocks of [B; B_r] must share one scale; a balanced G_r's B_r is
/// about √σ₁ instead, which for a model of B ≈ 1e-76 and C ≈ 1 (a 1e150 gain after scaling) is
/// 1e-38, and the full block's part of the factor would drop below ε of the whole.
fn commensurate(full: &StrictlyProper, reduced: &StrictlyProper) -> StrictlyProper {
    let (b, b_r) = (full.b.norm_max(), reduced.b.norm_max());
    let ratio = b_r / b;
    if !(ratio.is_finite() && ratio > 0.0) {
        return reduced.clone();
    }
    let d = 2f64.powi(ratio.log2().round() as i32);
    StrictlyProper {
        a: reduced.a.clone(),
        b: &reduced.b * faer::Scale(1.0 / d),
        c: &reduced.c * faer::Scale(d),
    }
}

/// A placeholder Schur form (T = A, Q = I) for error_system's A and B, C blocks, whose Schur
/// half is then not used.
fn identity_schur(m: &StrictlyProper) -> RealSchur {
    let n = m.a.nrows();
    RealSchur {
        t: m.a.clone(),
        q: Mat::identity(n, n),
    }
}

/// x / y, with 0/0 = 0 (nothing to reduce, nothing lost).
fn ratio(x: f64, y: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x / y
    }
}

/// ‖C (sI − A)⁻¹ B‖_H2 = ‖C Z‖_F for a stable A with the given Schur form.
pub fn h2_norm(m: &StrictlyProper, schur: &RealSchur) -> Result<f64, Error> {
    let z = controllability_factor(schur, m.b.as_ref())?;
    Ok((&m.c * z).norm_l2())
}

/// ‖G_s − G_r‖² over the whole axis (`band` None) or a band, from the blocks of the error
/// system's controllability Gramian [P X; Xᵀ P_r]: P of G_s, the cross Gramian X with
/// A X + X A_rᵀ + B B_rᵀ = 0 and P_r of G_r. With S, S_r the band's resolvent integrals of A
/// and A_r (S = I/2 for the whole axis), the error system's S_e = diag(S, S_r) and
///   ‖G_s − G_r‖²_{H2,Ω} = 2 tr(C S P Cᵀ − C S X C_rᵀ − C_r S_r Xᵀ Cᵀ + C_r S_r P_r C_rᵀ).
/// The terms cancel to the error: its relative accuracy is about ε·‖G_s‖²/‖G_s − G_r‖², ample
/// for comparing iterates (the reported errors come from the error system's own factor).
pub fn squared_error_from_gramians(
    full: &StrictlyProper,
    p: &Mat<f64>,
    reduced: &StrictlyProper,
    cross: &Mat<f64>,
    reduced_p: &Mat<f64>,
    band: Option<(&Mat<f64>, &Mat<f64>)>,
) -> f64 {
    let (cs, crs) = match band {
        Some((s, s_r)) => (&full.c * s, &reduced.c * s_r),
        None => (&full.c * faer::Scale(0.5), &reduced.c * faer::Scale(0.5)),
    };
    let trace = |x: Mat<f64>| (0..x.nrows()).map(|i| x[(i, i)]).sum::<f64>();
    let full_term = trace(&cs * p * full.c.transpose());
    let cross_term = trace(&cs * cross * reduced.c.transpose())
        + trace(&crs * cross.transpose() * full.c.transpose());
    let reduced_term = trace(&crs * reduced_p * reduced.c.transpose());
    (2.0 * (full_term - cross_term + reduced_term)).max(0.0)
}

/// ‖G_s − G_r‖_{H2,Ω} / ‖G_s‖_{H2,Ω} from the error system's controllability factor Z_e:
/// 2 tr(C_e S_e Z_e Z_eᵀ C_eᵀ), with `full_band` = S_Ω(A) at hand and S_Ω(A_r) computed here.
pub fn band_relative_error(
    full: &StrictlyProper,
    full_schur: &RealSchur,
    full_band: &Mat<f64>,
    reduced: &StrictlyProper,
    band: (f64, f64),
) -> Result<f64, Error> {
    if full.a.nrows() == 0 {
        return Ok(0.0);
    }
    let reduced_schur = real_schur(reduced.a.as_ref())?;
    let reduced_band = band_resolvent_integral(&reduced_schur, band)?;
    let (error, error_schur) = error_system(full, full_schur, reduced, &reduced_schur);
    let (n, r) = (full.a.nrows(), reduced.a.nrows());
    let mut s_e = Mat::<f64>::zeros(n + r, n + r);
    s_e.as_mut().submatrix_mut(0, 0, n, n).copy_from(full_band);
    s_e.as_mut()
        .submatrix_mut(n, n, r, r)
        .copy_from(&reduced_band);
    let band_norm = |m: &StrictlyProper, s: &Mat<f64>, schur: &RealSchur| -> Result<f64, Error> {
        let z = controllability_factor(schur, m.b.as_ref())?;
        let (weighted, plain) = (&m.c * s * &z, &m.c * &z);
        let sum: f64 = (0..plain.nrows())
            .flat_map(|i| (0..plain.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| weighted[(i, j)] * plain[(i, j)])
            .sum();
        Ok((2.0 * sum).max(0.0).sqrt())
    };
    let error_norm = band_norm(&error, &s_e, &error_schur)?;
    let full_norm = band_norm(full, full_band, full_schur)?;
    Ok(ratio(error_norm, full_norm))
}

/// G − G_r = (diag(A, A_r), [B; B_r], [C, −C_r]) with its block-diagonal Schur form.
fn error_system(
    full: &StrictlyProper,
    full_schur: &RealSchur,
    reduced: &StrictlyProper,
    reduced_schur: &RealSchur,
) -> (StrictlyProper, RealSchur) {
    let (n, r) = (full.a.nrows(), reduced.a.nrows());
    let diag = |x: &Mat<f64>, y: &Mat<f64>| {
        let mut m = Mat::zeros(n + r, n + r);
        m.as_mut().submatrix_mut(0, 0, n, n).copy_from(x);
        m.as_mut().submatrix_mut(n, n, r, r).copy_from(y);
        m
    };
    let n_u = full.b.ncols();
    let n_y = full.c.nrows();
    let b = Mat::from_fn(n + r, n_u, |i, j| {
        if i < n {
            full.b[(i, j)]
        } else {
            reduced.b[(i - n, j)]
        }
    });
    let c = Mat::from_fn(n_y, n + r, |i, j| {
        if j < n {
            full.c[(i, j)]
        } else {
            -reduced.c[(i, j - n)]
        }
    });
    let system = StrictlyProper {
        a: diag(&full.a, &reduced.a),
        b,
        c,
    };
    let schur = RealSchur {
        t: diag(&full_schur.t, &reduced_schur.t),
        q: diag(&full_schur.q, &reduced_schur.q),
    };
    (system, schur)
}

/// ω ≥ 0: zero, a log grid over the band of the poles' moduli, and for every pole the points
/// Im p + k·|Re p| of POLE_OFFSETS.
pub fn frequency_grid(poles: &[c64]) -> Vec<f64> {
    let moduli: Vec<f64> = poles
        .iter()
        .map(|p| p.norm())
        .filter(|m| *m > 0.0)
        .collect();
    let mut omegas = vec![0.0];
    if let (Some(lo), Some(hi)) = (
        moduli.iter().copied().reduce(f64::min),
        moduli.iter().copied().reduce(f64::max),
    ) {
        let (lo, hi) = ((lo / BAND_MARGIN).log10(), (hi * BAND_MARGIN).log10());
        let count = ((hi - lo) * POINTS_PER_DECADE).ceil().max(1.0) as usize;
        omegas.extend((0..=count).map(|k| 10f64.powf(lo + (hi - lo) * k as f64 / count as f64)));
    }
    for p in poles.iter().filter(|p| p.im >= 0.0) {
        for k in POLE_OFFSETS {
            let omega = p.im + k * p.re.abs();
            if omega >= 0.0 && omega.is_finite() {
                omegas.push(omega);
            }
        }
    }
    omegas.sort_by(f64::total_cmp);
    omegas.dedup();
    omegas
}

/// (max σ_max(G − G_r), max σ_max(G)) over the grid.
fn hinf_on_grid(
    full_eval: &StableEvaluator,
    reduced: &StrictlyProper,
    omegas: &[f64],
) -> Result<(f64, f64), Error> {
    // a reduced part without states is G_r = 0
    let reduced_eval =
        (reduced.a.nrows() > 0).then(|| Evaluator::from_state_space(&as_state_space(reduced)));
    let (mut peak_error, mut peak_full) = (0.0f64, 0.0f64);
    for &omega in omegas {
        let s = c64::new(0.0, omega);
        let g = full_eval.eval(s)?;
        let g_r = match &reduced_eval {
            Some(e) => e.eval(s)?,
            None => Mat::zeros(g.nrows(), g.ncols()),
        };
        peak_error = peak_error.max(largest_singular_value(&(&g - &g_r))?);
        peak_full = peak_full.max(largest_singular_value(&g)?);
    }
    Ok((peak_error, peak_full))
}

fn largest_singular_value(h: &Mat<c64>) -> Result<f64, Error> {
    if h.nrows() == 0 || h.ncols() == 0 {
        return Ok(0.0);
    }
    let values = h
        .singular_values()
        .map_err(|_| Error::NoConvergence("singular values of a response"))?;
    Ok(values.into_iter().fold(0.0, f64::max))
}

fn as_state_space(m: &StrictlyProper) -> StateSpace {
    StateSpace {
        e: None,
        a: m.a.clone(),
        b: m.b.clone(),
        c: m.c.clone(),
        d: Mat::zeros(m.c.nrows(), m.b.ncols()),
        d1: None,
        d2: None,
    }
}

/// G(iω) of a stable part: the modal form when A is safely diagonalizable (O(n·n_y·n_u) per
/// point), else a quasi-triangular solve on its Schur form (O(n²·n_u) per point, never an LU).
enum StableEvaluator {
    Modal(Evaluator),
    Schur {
        t: Mat<f64>,
        qb: Mat<f64>,
        cq: Mat<f64>,
    },
}

impl StableEvaluator {
    fn new(m: &StrictlyProper, schur: &RealSchur) -> StableEvaluator {
        let modal = Evaluator::from_state_space(&as_state_space(m));
        if let Evaluator::Modal(_) = modal {
            return StableEvaluator::Modal(modal);
        }
        StableEvaluator::Schur {
            t: schur.t.clone(),
            qb: schur.q.transpose() * &m.b,
            cq: &m.c * &schur.q,
        }
    }

    fn eval(&self, s: c64) -> Result<Mat<c64>, Error> {
        match self {
            StableEvaluator::Modal(e) => e.eval(s),
            StableEvaluator::Schur { t, qb, cq } => {
                let x = quasi_triangular_resolvent(t.as_ref(), qb.as_ref(), s);
                let cx = Mat::from_fn(cq.nrows(), x.ncols(), |i, j| {
                    (0..cq.ncols()).map(|k| x[(k, j)] * cq[(i, k)]).sum()
                });
                Ok(cx)
            }
        }
    }
}

/// (sI − T)⁻¹ B for quasi-upper-triangular T by block back-substitution.
fn quasi_triangular_resolvent(t: MatRef<'_, f64>, b: MatRef<'_, f64>, s: c64) -> Mat<c64> {
    let (n, m) = (t.nrows(), b.ncols());
    let mut x = Mat::from_fn(n, m, |i, j| c64::new(b[(i, j)], 0.0));
    for block in quasi_blocks(t).into_iter().rev() {
        let k = block.start;
        for j in 0..m {
            if block.size == 1 {
                x[(k, j)] /= s - t[(k, k)];
            } else {
                // [s − a, −b; −c, s − d] y = r
                let (a11, a12) = (s - t[(k, k)], c64::new(-t[(k, k + 1)], 0.0));
                let (a21, a22) = (c64::new(-t[(k + 1, k)], 0.0), s - t[(k + 1, k + 1)]);
                let det = a11 * a22 - a12 * a21;
                let (r1, r2) = (x[(k, j)], x[(k + 1, j)]);
                x[(k, j)] = (a22 * r1 - a12 * r2) / det;
                x[(k + 1, j)] = (a11 * r2 - a21 * r1) / det;
            }
        }
        // rows above: r_i += T[i, block] x_block
        for j in 0..m {
            for kk in k..k + block.size {
                let value = x[(kk, j)];
                for i in 0..k {
                    let coefficient = t[(i, kk)];
                    x[(i, j)] += value * coefficient;
                }
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::models::evaluate::direct_eval;

    /// The quasi-triangular resolvent against an LU solve of the original model.
    #[test]
    fn schur_resolvent_matches_direct_evaluation() {
        let mut rng = Rng::new(9);
        let n = 10;
        let mut a = Mat::from_fn(n, n, |_, _| rng.normal());
        for i in 0..n {
            a[(i, i)] -= 4.0;
        }
        let m = StrictlyProper {
            a,
            b: Mat::from_fn(n, 2, |_, _| rng.normal()),
            c: Mat::from_fn(3, n, |_, _| rng.normal()),
        };
        let schur = real_schur(m.a.as_ref()).unwrap();
        let eval = StableEvaluator::Schur {
            t: schur.t.clone(),
            qb: schur.q.transpose() * &m.b,
            cq: &m.c * &schur.q,
        };
        for w in [0.0, 0.5, 3.0, 40.0] {
            let s = c64::new(0.0, w);
            let h = eval.eval(s).unwrap();
            let reference = direct_eval(&as_state_space(&m), s).unwrap();
            assert!((&h - &reference).norm_max() < 1e-12 * reference.norm_max());
        }
    }

    /// First-order G = 1/(s + 1): ‖G‖²_H2 = 1/2; against G_r = 0 the relative errors are one.
    #[test]
    fn first_order_norms() {
        let one = |x: f64| Mat::from_fn(1, 1, |_, _| x);
        let full = StrictlyProper {
            a: one(-1.0),
            b: one(1.0),
            c: one(1.0),
        };
        let schur = real_schur(full.a.as_ref()).unwrap();
        assert!((h2_norm(&full, &schur).unwrap() - 0.5f64.sqrt()).abs() < 1e-15);
        let empty = StrictlyProper {
            a: Mat::zeros(0, 0),
            b: Mat::zeros(0, 1),
            c: Mat::zeros(1, 0),
        };
        let norms = relative_errors(&full, &schur, &empty, None).unwrap();
        assert!((norms.h2_error - 1.0).abs() < 1e-14);
        assert!((norms.hinf_error - 1.0).abs() < 1e-14);
    }

    /// The Gramian-block formulas against the error system's own factor: whole axis (against
    /// h2_norm) and over a band (against band_relative_error).
    #[test]
    fn gramian_blocks_match_the_error_system() {
        use crate::numerics::linalg::lyapunov::solve_lyapunov;
        use crate::numerics::linalg::sylvester::solve_sylvester;
        let mut rng = Rng::new(21);
        let random = |rng: &mut Rng, n: usize, shift: f64| {
            let mut a = Mat::from_fn(n, n, |_, _| rng.normal());
            for i in 0..n {
                a[(i, i)] -= shift;
            }
            StrictlyProper {
                a,
                b: Mat::from_fn(n, 2, |_, _| rng.normal()),
                c: Mat::from_fn(3, n, |_, _| rng.normal()),
            }
        };
        let full = random(&mut rng, 9, 4.0);
        let reduced = random(&mut rng, 3, 3.0);
        let schur = real_schur(full.a.as_ref()).unwrap();
        let p = solve_lyapunov(full.a.as_ref(), (&full.b * full.b.transpose()).as_ref()).unwrap();
        let p_r = solve_lyapunov(
            reduced.a.as_ref(),
            (&reduced.b * reduced.b.transpose()).as_ref(),
        )
        .unwrap();
        let x = solve_sylvester(
            full.a.as_ref(),
            reduced.a.transpose(),
            (&full.b * reduced.b.transpose()).as_ref(),
        )
        .unwrap();
        let whole = squared_error_from_gramians(&full, &p, &reduced, &x, &p_r, None);
        let reduced_schur = real_schur(reduced.a.as_ref()).unwrap();
        let (error, error_schur) = error_system(&full, &schur, &reduced, &reduced_schur);
        let direct = h2_norm(&error, &error_schur).unwrap();
        assert!((whole.sqrt() - direct).abs() < 1e-12 * direct);
        let band = (0.5, 3.0);
        let s = band_resolvent_integral(&schur, band).unwrap();
        let s_r = band_resolvent_integral(&reduced_schur, band).unwrap();
        let in_band = squared_error_from_gramians(&full, &p, &reduced, &x, &p_r, Some((&s, &s_r)));
        let full_band = (2.0
            * (&full.c * &s * &p * full.c.transpose())
                .diagonal()
                .column_vector()
                .sum())
        .sqrt();
        let relative = band_relative_error(&full, &schur, &s, &reduced, band).unwrap();
        assert!((in_band.sqrt() / full_band - relative).abs() < 1e-12 * relative);
    }
}
