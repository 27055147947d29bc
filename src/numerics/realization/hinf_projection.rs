//! Köhler's optimal RH∞ stable approximation (paper 002 §2.2, eq. 8): the stable part kept, the
//! anti-stable part G₋ replaced by the stable X with ‖G₋ − X‖∞ = σ₁(G₋), its Hankel norm.
//!
//! X is Nehari's solution, built by Glover's all-pass construction (Glover, Int. J. Control 39,
//! 1984, Thm 6.3; Zhou, Doyle & Glover, Robust and Optimal Control, Thm 8.6 with k = 0) on the
//! mirror image F(s) = G₋(−s), which is stable: its optimal anti-stable approximant F̂ gives
//! X(s) = F̂(−s), and G₋ − X is σ₁ times an all-pass, which is eq. 8's error.
//!
//! The projection is the model returned, in both forms: in descriptor form the pencil with G₋
//! split off and X joined, in ODE form (paper 002 §3.1) G₊ and X in pole–residue form with
//! their own residues, never refitted (a refit of full-rank residues on X's poles would
//! multiply the states and lose the optimality).

use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::eigen::eigenvalues;
use crate::numerics::linalg::lyapunov::{controllability_factor, observability_factor};
use crate::numerics::linalg::schur::{real_schur, reorder};
use crate::numerics::linalg::solve::least_squares;
use crate::numerics::models::modal_form::modal_form;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::response::descriptor_response;
use crate::numerics::models::spectral_split::{
    decouple, nilpotent_radius, shifted_split, ShiftedSplit, StrictlyProper,
};
use crate::numerics::models::state_space::Descriptor;
use crate::numerics::realization::residue_fit::{polynomial_fit, FitSet};
use crate::numerics::Error;

/// Hankel singular values within this relative distance of σ₁ are σ₁ (a multiple value): √ε,
/// below which the Gramian factors do not separate two values, and Γ = Σ₁² − σ₁² I would be
/// inverted on rounding noise.
const MULTIPLE_VALUE_TOLERANCE: f64 = 1.49e-8;

/// The stable X = (A, B, C, D) closest in H∞ to an anti-stable G₋ (at the distance σ₁, its
/// largest Hankel singular value).
#[derive(Debug, Clone)]
pub struct StableApproximant {
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub c: Mat<f64>,
    pub d: Mat<f64>,
}

/// Nehari's approximant of the anti-stable G₋(s) = C (sI − A)⁻¹ B (every eigenvalue of A with
/// Re > 0). Its order is that of G₋'s minimal part less the multiplicity of σ₁.
pub fn stable_approximant(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<StableApproximant, Error> {
    let (n_y, n_u) = (c.nrows(), b.ncols());
    // F(s) = G₋(−s) = (−C)(sI − (−A))⁻¹ B
    let af = -a;
    let cf = -c;
    let balanced = balanced_minimal(af.as_ref(), b, cf.as_ref())?;
    let Some(balanced) = balanced else {
        return Ok(StableApproximant {
            a: Mat::zeros(0, 0),
            b: Mat::zeros(0, n_u),
            c: Mat::zeros(n_y, 0),
            d: Mat::zeros(n_y, n_u),
        });
    };
    let f_hat = glover_all_pass(&balanced)?;
    // X(s) = F̂(−s) = (−Ĉ)(sI − (−Â))⁻¹ B̂ + D̂
    Ok(StableApproximant {
        a: -&f_hat.a,
        b: f_hat.b,
        c: -&f_hat.c,
        d: f_hat.d,
    })
}

/// A stable system in balanced coordinates: both Gramians equal diag(sigmas), decreasing.
struct Balanced {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    sigmas: Vec<f64>,
}

/// The minimal part of the stable (A, B, C) in balanced coordinates by the square-root method
/// (Cholesky factors of the Gramians, the SVD of their product), or None if its Hankel
/// singular values are all at the rounding level (the system is zero).
fn balanced_minimal(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Option<Balanced>, Error> {
    let n = a.nrows();
    if n == 0 {
        return Ok(None);
    }
    let schur = real_schur(a)?;
    let z = controllability_factor(&schur, b)?;
    let l = observability_factor(&schur, c)?;
    let product = l.transpose() * &z;
    let svd = product
        .thin_svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let values: Vec<f64> = (0..n).map(|i| svd.S()[i]).collect();
    let largest = values.first().copied().unwrap_or(0.0);
    // values below n·ε·σ₁ are those of the non-minimal part, at the rounding level
    let floor = n as f64 * f64::EPSILON * largest;
    let kept = values.iter().take_while(|&&s| s > floor).count();
    if kept == 0 || !largest.is_finite() {
        return Ok(None);
    }
    let root: Vec<f64> = values[..kept].iter().map(|s| 1.0 / s.sqrt()).collect();
    let (u, v) = (svd.U(), svd.V());
    // T = Z V Σ^{-1/2}, T⁻¹ = Σ^{-1/2} Uᵀ Lᵀ
    let t = Mat::from_fn(n, kept, |i, j| {
        (0..n).map(|k| z[(i, k)] * v[(k, j)]).sum::<f64>() * root[j]
    });
    let t_inv = Mat::from_fn(kept, n, |i, j| {
        root[i] * (0..n).map(|k| u[(k, i)] * l[(j, k)]).sum::<f64>()
    });
    Ok(Some(Balanced {
        a: &t_inv * a * &t,
        b: &t_inv * b,
        c: c * &t,
        sigmas: values[..kept].to_vec(),
    }))
}

/// The minimum-norm least-squares X of M X = R by the pseudo-inverse (M has r ≤ p rows here,
/// the multiplicity of σ₁: an underdetermined system); singular values below size·ε·σ_max are
/// zero.
fn minimum_norm_solution(m: MatRef<'_, f64>, r: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    let svd = m
        .thin_svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let k = m.nrows().min(m.ncols());
    let values: Vec<f64> = (0..k).map(|i| svd.S()[i]).collect();
    let largest = values.iter().copied().fold(0.0, f64::max);
    let floor = m.nrows().max(m.ncols()) as f64 * f64::EPSILON * largest;
    let ut_r = svd.U().transpose() * r;
    let scaled = Mat::from_fn(k, r.ncols(), |i, j| {
        if values[i] > floor {
            ut_r[(i, j)] / values[i]
        } else {
            0.0
        }
    });
    Ok(svd.V() * scaled)
}

/// A system (A, B, C, D).
struct System {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
}

/// Glover's construction with σ = σ₁ (multiplicity r, the leading block of the balanced
/// coordinates): with Σ₁ the other values, Γ = Σ₁² − σ² I and U solving B₂ = −C₂ᵀ U,
///   Â = Γ⁻¹(σ² A₁₁ᵀ + Σ₁ A₁₁ Σ₁ − σ C₁ᵀ U B₁ᵀ),  B̂ = Γ⁻¹(Σ₁ B₁ + σ C₁ᵀ U),
///   Ĉ = C₁ Σ₁ + σ U B₁ᵀ,  D̂ = −σ U,
/// so that F − F̂ is σ times an all-pass and F̂ has no stable pole (k = 0).
fn glover_all_pass(f: &Balanced) -> Result<System, Error> {
    let n = f.a.nrows();
    let sigma = f.sigmas[0];
    let r = f
        .sigmas
        .iter()
        .take_while(|&&s| s >= sigma * (1.0 - MULTIPLE_VALUE_TOLERANCE))
        .count();
    let rest: Vec<usize> = (r..n).collect();
    let top: Vec<usize> = (0..r).collect();
    let pick = |m: &Mat<f64>, rows: &[usize], cols: &[usize]| {
        Mat::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
    };
    let all_u: Vec<usize> = (0..f.b.ncols()).collect();
    let all_y: Vec<usize> = (0..f.c.nrows()).collect();
    let a11 = pick(&f.a, &rest, &rest);
    let b1 = pick(&f.b, &rest, &all_u);
    let b2 = pick(&f.b, &top, &all_u);
    let c1 = pick(&f.c, &all_y, &rest);
    let c2 = pick(&f.c, &all_y, &top);
    let u = minimum_norm_solution(c2.transpose(), (-&b2).as_ref())?;
    if !u.is_all_finite() {
        return Err(Error::NoConvergence(
            "the all-pass dilation of the RH∞ projection",
        ));
    }
    let s1: Vec<f64> = f.sigmas[r..].to_vec();
    let m = s1.len();
    let gamma_inv: Vec<f64> = s1.iter().map(|s| 1.0 / (s * s - sigma * sigma)).collect();
    let cu = c1.transpose() * &u;
    let a_hat = Mat::from_fn(m, m, |i, j| {
        let cub = (0..b1.ncols())
            .map(|k| cu[(i, k)] * b1[(j, k)])
            .sum::<f64>();
        gamma_inv[i] * (sigma * sigma * a11[(j, i)] + s1[i] * a11[(i, j)] * s1[j] - sigma * cub)
    });
    let b_hat = Mat::from_fn(m, b1.ncols(), |i, k| {
        gamma_inv[i] * (s1[i] * b1[(i, k)] + sigma * cu[(i, k)])
    });
    let ub = &u * b1.transpose();
    let c_hat = Mat::from_fn(c1.nrows(), m, |i, j| {
        c1[(i, j)] * s1[j] + sigma * ub[(i, j)]
    });
    let d_hat = Mat::from_fn(u.nrows(), u.ncols(), |i, k| -sigma * u[(i, k)]);
    Ok(System {
        a: a_hat,
        b: b_hat,
        c: c_hat,
        d: d_hat,
    })
}

/// The finite part of a descriptor model below a cut-off, split by the sign of its poles' real
/// parts: G₊ (Re ≤ 0) and G₋ (Re > 0), both in ODE form.
pub struct FiniteParts {
    pub stable: StrictlyProper,
    pub anti_stable: StrictlyProper,
}

/// G₊ and G₋ of a descriptor model: its finite poles of modulus below `cutoff` (beyond it a
/// pole is infinite, as in the ODE form). The shift-and-invert split of
/// `models::spectral_split` gives the finite part in ODE form; ordered Schur forms and
/// Sylvester equations then separate the blocks.
pub fn finite_parts(descriptor: &Descriptor, cutoff: f64) -> Result<FiniteParts, Error> {
    let Some(split) = finite_split(descriptor)? else {
        return Ok(FiniteParts {
            stable: empty(descriptor),
            anti_stable: empty(descriptor),
        });
    };
    let (below, _) = split_by(&split.selected, |p| p.norm() < cutoff)?;
    let (anti_stable, stable) = split_by(&below, |p| p.re > 0.0)?;
    Ok(FiniteParts {
        stable,
        anti_stable,
    })
}

/// Köhler's projection (eq. 8) in ODE form (paper 002 §3.1): G₊ and X exactly, one state per
/// pole, as pole–residue terms; the polynomial part is the least-squares one of the data left
/// over by the finite part G₊ + G₋ of the model (§3.1's residualization), plus X's constant
/// term. No residue is refitted, so the model keeps the projection's distance σ₁ to the
/// unstabilized one and at most its number of finite poles.
pub fn projected_ode_form(
    descriptor: &Descriptor,
    fit: &FitSet<'_>,
    cutoff: f64,
    degree: usize,
) -> Result<PoleResidue, Error> {
    let parts = finite_parts(descriptor, cutoff)?;
    let g_minus = &parts.anti_stable;
    let x = stable_approximant(g_minus.a.as_ref(), g_minus.b.as_ref(), g_minus.c.as_ref())?;
    let finite_values = add(
        &strictly_proper_response(&parts.stable, fit.omegas)?,
        &strictly_proper_response(g_minus, fit.omegas)?,
    );
    let left_over: Vec<Mat<c64>> = fit
        .values
        .iter()
        .zip(&finite_values)
        .map(|(h, g)| h - g)
        .collect();
    let polynomial = polynomial_fit(fit.omegas, &left_over, degree)?;
    let stable = &parts.stable;
    let mut model = modal_form(
        stable.a.as_ref(),
        stable.b.as_ref(),
        stable.c.as_ref(),
        (&polynomial.d0 + &x.d).as_ref(),
    )?;
    let approximant = modal_form(
        x.a.as_ref(),
        x.b.as_ref(),
        x.c.as_ref(),
        Mat::<f64>::zeros(x.d.nrows(), x.d.ncols()).as_ref(),
    )?;
    model.real_terms.extend(approximant.real_terms);
    model.pair_terms.extend(approximant.pair_terms);
    model.d1 = polynomial.d1;
    model.d2 = polynomial.d2;
    Ok(model)
}

/// The projection's ODE form refitted to the data without a state more: the poles and every
/// term's output directions (the columns of its c) fixed, the input directions b and the
/// constant term D0 by linear least squares, one input column at a time. D1 and D2 stay the
/// projection's: refitted, they absorb what the stable poles cannot follow inside the band
/// and grow as s² outside it. The projection itself is one of the candidates, so the fit
/// error at `fit` cannot grow; the distance to the unstabilized model is no longer σ₁.
pub fn refit_input_directions(model: &PoleResidue, fit: &FitSet<'_>) -> Result<PoleResidue, Error> {
    let (n_y, n_u) = (model.d0.nrows(), model.d0.ncols());
    let degree = 0;
    // the data less the projection's D1 s + D2 s², which the refit keeps
    let values: Vec<Mat<c64>> = fit
        .omegas
        .iter()
        .zip(fit.values)
        .map(|(&w, h)| {
            let s = c64::new(0.0, w);
            Mat::from_fn(n_y, n_u, |i, j| {
                h[(i, j)] - s * model.d1[(i, j)] - s * s * model.d2[(i, j)]
            })
        })
        .collect();
    let columns = direction_columns(model);
    let n_unknowns = columns.len() + n_y * (degree + 1);
    let n_rows = 2 * fit.omegas.len() * n_y;
    if n_rows < n_unknowns {
        return Err(Error::InvalidData(format!(
            "{} frequencies cannot determine the {n_unknowns} coefficients of the refit",
            fit.omegas.len()
        )));
    }
    let mut design = Mat::<f64>::zeros(n_rows, n_unknowns);
    for (p, &w) in fit.omegas.iter().enumerate() {
        let s = c64::new(0.0, w);
        let mut put = |i: usize, col: usize, z: c64| {
            let row = 2 * (p * n_y + i);
            design[(row, col)] = z.re;
            design[(row + 1, col)] = z.im;
        };
        for (col, column) in columns.iter().enumerate() {
            for i in 0..n_y {
                put(i, col, column.at(i, s));
            }
        }
        let mut power = c64::new(1.0, 0.0);
        for q in 0..=degree {
            for i in 0..n_y {
                put(i, columns.len() + q * n_y + i, power);
            }
            power *= s;
        }
    }
    let rhs = Mat::from_fn(n_rows, n_u, |row, j| {
        let h = values[row / (2 * n_y)][((row / 2) % n_y, j)];
        if row % 2 == 0 {
            h.re
        } else {
            h.im
        }
    });
    let coefficients = least_squares(design.as_ref(), rhs.as_ref());
    if !coefficients.is_all_finite() {
        return Err(Error::NonFinite("the refit of the RH∞ projection"));
    }
    Ok(assemble_refit(model, &columns, &coefficients))
}

/// One output direction of one term, with its pole: the basis function c/(s − p) of a real
/// term, and for a pair the two real ones of Re b and Im b, c/(s − p) + c̄/(s − p̄) and
/// i (c/(s − p) − c̄/(s − p̄)).
struct DirectionColumn {
    pole: c64,
    c: Vec<c64>,
    /// None: a real term; Some(false): Re b of a pair; Some(true): Im b of a pair
    imaginary: Option<bool>,
}

impl DirectionColumn {
    fn at(&self, i: usize, s: c64) -> c64 {
        let f = self.c[i] / (s - self.pole);
        match self.imaginary {
            None => f,
            Some(im) => {
                let g = self.c[i].conj() / (s - self.pole.conj());
                if im {
                    c64::new(0.0, 1.0) * (f - g)
                } else {
                    f + g
                }
            }
        }
    }
}

fn direction_columns(model: &PoleResidue) -> Vec<DirectionColumn> {
    let mut columns = Vec::new();
    for t in &model.real_terms {
        for k in 0..t.c.ncols() {
            columns.push(DirectionColumn {
                pole: c64::new(t.pole, 0.0),
                c: (0..t.c.nrows())
                    .map(|i| c64::new(t.c[(i, k)], 0.0))
                    .collect(),
                imaginary: None,
            });
        }
    }
    for t in &model.pair_terms {
        for k in 0..t.c.ncols() {
            for imaginary in [false, true] {
                columns.push(DirectionColumn {
                    pole: t.pole,
                    c: (0..t.c.nrows()).map(|i| t.c[(i, k)]).collect(),
                    imaginary: Some(imaginary),
                });
            }
        }
    }
    columns
}

fn assemble_refit(
    model: &PoleResidue,
    columns: &[DirectionColumn],
    coefficients: &Mat<f64>,
) -> PoleResidue {
    let (n_y, n_u) = (model.d0.nrows(), model.d0.ncols());
    let mut refit = model.clone();
    let mut row = 0;
    for t in &mut refit.real_terms {
        t.b = Mat::from_fn(t.c.ncols(), n_u, |k, j| coefficients[(row + k, j)]);
        row += t.c.ncols();
    }
    for t in &mut refit.pair_terms {
        t.b = Mat::from_fn(t.c.ncols(), n_u, |k, j| {
            c64::new(
                coefficients[(row + 2 * k, j)],
                coefficients[(row + 2 * k + 1, j)],
            )
        });
        row += 2 * t.c.ncols();
    }
    debug_assert_eq!(row, columns.len());
    refit.d0 = Mat::from_fn(n_y, n_u, |i, j| coefficients[(row + i, j)]);
    refit
}

/// A descriptor model with a polynomial part: C (sE − A)⁻¹ B + D + D1 s + D2 s².
pub struct ProjectedDescriptor {
    pub descriptor: Descriptor,
    pub d: Mat<f64>,
    /// None is zero
    pub d1: Option<Mat<f64>>,
    pub d2: Option<Mat<f64>>,
}

/// Köhler's projection (eq. 8) in descriptor form: the pencil's stable finite part (all its
/// poles with Re ≤ 0, whatever their modulus: a descriptor model has no cut-off) and Nehari's
/// X, block-diagonally with E = I, plus the pencil's infinite part. G₋ is every pole with
/// Re > 0 the pencil has: the finite ones, and those of the infinite block above its rounding
/// level (eigenvalues μ of M between n·ε·‖M‖ and the nilpotent radius are finite poles of the
/// pencil as computed, however close to infinity; left in the infinite block, the anti-stable
/// ones would stay unstable poles of the model and be missing from G₋, so that G − Ĝ would
/// not be G₋ − X). The rest of the infinite part is the exact polynomial D + D1 s + D2 s² when
/// its block is nilpotent to rounding (`infinite_polynomial`), and stays a pencil block
/// otherwise. Its order is the number of poles less the multiplicity of σ₁ at most.
pub fn projected_descriptor(descriptor: &Descriptor) -> Result<ProjectedDescriptor, Error> {
    let (n_y, n_u) = (descriptor.c.nrows(), descriptor.b.ncols());
    let Some(split) = finite_split(descriptor)? else {
        return Ok(ProjectedDescriptor {
            descriptor: descriptor.clone(),
            d: Mat::zeros(n_y, n_u),
            d1: None,
            d2: None,
        });
    };
    let (finite_minus, stable) = split_by(&split.selected, |p| p.re > 0.0)?;
    let (sigma, level) = (split.sigma, split.level);
    let (near_infinite, infinite) = split_by(&split.rest, |mu| {
        mu.norm() > level && (c64::new(sigma, 0.0) + c64::new(1.0, 0.0) / mu).re > 0.0
    })?;
    let g_minus = join(&finite_minus, &shifted_to_ode(&near_infinite, sigma)?);
    let x = stable_approximant(g_minus.a.as_ref(), g_minus.b.as_ref(), g_minus.c.as_ref())?;
    let approximant = StrictlyProper {
        a: x.a,
        b: x.b,
        c: x.c,
    };
    let mut blocks = vec![with_identity(&stable), with_identity(&approximant)];
    let (mut d, mut d1, mut d2) = (x.d, None, None);
    match infinite_polynomial(&infinite, &split) {
        Some([p0, p1, p2]) => {
            d += p0;
            d1 = Some(p1);
            d2 = Some(p2);
        }
        None => blocks.push(infinite_block(&infinite, sigma)),
    }
    Ok(ProjectedDescriptor {
        descriptor: block_diagonal(&blocks),
        d,
        d1,
        d2,
    })
}

/// A block (M₁, B̂₁, Ĉ₁) of the shifted pencil, Ĉ₁((s − σ)M₁ − I)⁻¹B̂₁, in ODE form:
/// Ĉ₁(sI − (σI + M₁⁻¹))⁻¹M₁⁻¹B̂₁ (as `spectral_split::shifted_split` does for its selection).
fn shifted_to_ode(block: &StrictlyProper, sigma: f64) -> Result<StrictlyProper, Error> {
    let k = block.a.nrows();
    if k == 0 {
        return Ok(block.clone());
    }
    let inverse = block.a.partial_piv_lu().solve(Mat::<f64>::identity(k, k));
    let mut a = inverse.clone();
    for i in 0..k {
        a[(i, i)] += sigma;
    }
    let part = StrictlyProper {
        a,
        b: &inverse * &block.b,
        c: block.c.clone(),
    };
    if !(part.a.is_all_finite() && part.b.is_all_finite()) {
        return Err(Error::NonFinite(
            "the anti-stable poles near infinity of the descriptor model",
        ));
    }
    Ok(part)
}

/// Two strictly proper systems side by side: C₁(sI − A₁)⁻¹B₁ + C₂(sI − A₂)⁻¹B₂.
fn join(x: &StrictlyProper, y: &StrictlyProper) -> StrictlyProper {
    let joined = block_diagonal(&[with_identity(x), with_identity(y)]);
    StrictlyProper {
        a: joined.a,
        b: joined.b,
        c: joined.c,
    }
}

/// The infinite part Ĉ₂((s − σ)M₂ − I)⁻¹B̂₂ as the pencil (E, A) = (M₂, σM₂ + I).
fn infinite_block(rest: &StrictlyProper, sigma: f64) -> Descriptor {
    let m2 = &rest.a;
    let mut a = m2 * faer::Scale(sigma);
    for i in 0..m2.nrows() {
        a[(i, i)] += 1.0;
    }
    Descriptor {
        e: m2.clone(),
        a,
        b: rest.b.clone(),
        c: rest.c.clone(),
    }
}

/// The infinite part as [D, D1, D2] when M₂ is nilpotent of index ≤ 3 to rounding: then
/// ((s − σ)M₂ − I)⁻¹ is −(I + (s − σ)M₂ + (s − σ)²M₂²) exactly, and with Tₖ = Ĉ₂M₂ᵏB̂₂ the
/// part is −(T₀ − σT₁ + σ²T₂) − (T₁ − 2σT₂) s − T₂ s². M₂ is a nilpotent N plus rounding Δ
/// of the split's level (‖Δ‖ ≤ n·ε·‖M‖, ‖N‖ ≤ ‖M‖): to first order in Δ, ‖M₂³‖ ≤
/// 3·level·‖M‖². That alone would also pass a block of finite poles of modulus up to the
/// nilpotent radius, which the truncated series does not represent: every eigenvalue of M₂
/// must be at the rounding level besides (T₂ of an index-3 block, whose eigenvalues rounding
/// spreads to the cube root, keeps its pencil block). None: the pencil block is kept.
fn infinite_polynomial(rest: &StrictlyProper, split: &ShiftedSplit) -> Option<[Mat<f64>; 3]> {
    let (m2, b2, c2) = (&rest.a, &rest.b, &rest.c);
    if m2.nrows() > 0 {
        let eigenvalues = eigenvalues(m2.as_ref()).ok()?;
        if eigenvalues
            .iter()
            .any(|mu| mu.norm().is_nan() || mu.norm() > split.level)
        {
            return None;
        }
    }
    let m2_squared = m2 * m2;
    let cubed = (&m2_squared * m2).norm_l2();
    let bound = 3.0 * split.level * split.norm_m * split.norm_m;
    if cubed.is_nan() || bound.is_nan() || cubed > bound {
        return None;
    }
    let t0 = c2 * b2;
    let t1 = c2 * m2 * b2;
    let t2 = c2 * &m2_squared * b2;
    let sigma = split.sigma;
    let d = -(&t0 - &t1 * faer::Scale(sigma) + &t2 * faer::Scale(sigma * sigma));
    let d1 = -(&t1 - &t2 * faer::Scale(2.0 * sigma));
    let d2 = -t2;
    Some([d, d1, d2])
}

/// The split of a descriptor model into its finite part (ODE form) and its infinite
/// eigenvalues: μ = 1/(λ − σ) within rounding of a nilpotent block is an infinite eigenvalue.
/// None for an empty model.
fn finite_split(descriptor: &Descriptor) -> Result<Option<ShiftedSplit>, Error> {
    if descriptor.a.nrows() == 0 {
        return Ok(None);
    }
    let model = StrictlyProper {
        a: descriptor.a.clone(),
        b: descriptor.b.clone(),
        c: descriptor.c.clone(),
    };
    let split = shifted_split(descriptor.e.as_ref(), &model, |mu, level, norm_m| {
        mu.norm() > nilpotent_radius(level, norm_m)
    })?;
    Ok(Some(split))
}

/// C (sI − A)⁻¹ B as the part with the eigenvalues `select` picks plus the rest, by an ordered
/// real Schur form and one Sylvester equation.
fn split_by(
    m: &StrictlyProper,
    select: impl Fn(c64) -> bool,
) -> Result<(StrictlyProper, StrictlyProper), Error> {
    let n = m.a.nrows();
    if n == 0 {
        return Ok((m.clone(), m.clone()));
    }
    let mut schur = real_schur(m.a.as_ref())?;
    let count = reorder(&mut schur, select)?;
    let decoupled = decouple(&schur, count)?;
    let b = decoupled.input_in_blocks(&m.b);
    let c = decoupled.output_in_blocks(&m.c);
    let t = decoupled.t.as_ref();
    let part = |start: usize, size: usize| StrictlyProper {
        a: t.submatrix(start, start, size, size).to_owned(),
        b: b.subrows(start, size).to_owned(),
        c: c.subcols(start, size).to_owned(),
    };
    Ok((part(0, count), part(count, n - count)))
}

fn empty(descriptor: &Descriptor) -> StrictlyProper {
    StrictlyProper {
        a: Mat::zeros(0, 0),
        b: Mat::zeros(0, descriptor.b.ncols()),
        c: Mat::zeros(descriptor.c.nrows(), 0),
    }
}

fn with_identity(m: &StrictlyProper) -> Descriptor {
    let n = m.a.nrows();
    Descriptor {
        e: Mat::identity(n, n),
        a: m.a.clone(),
        b: m.b.clone(),
        c: m.c.clone(),
    }
}

fn block_diagonal(parts: &[Descriptor]) -> Descriptor {
    let n: usize = parts.iter().map(|p| p.a.nrows()).sum();
    let (n_y, n_u) = (parts[0].c.nrows(), parts[0].b.ncols());
    let mut joined = Descriptor {
        e: Mat::zeros(n, n),
        a: Mat::zeros(n, n),
        b: Mat::zeros(n, n_u),
        c: Mat::zeros(n_y, n),
    };
    let mut offset = 0;
    for part in parts {
        let k = part.a.nrows();
        joined
            .e
            .as_mut()
            .submatrix_mut(offset, offset, k, k)
            .copy_from(&part.e);
        joined
            .a
            .as_mut()
            .submatrix_mut(offset, offset, k, k)
            .copy_from(&part.a);
        joined
            .b
            .as_mut()
            .submatrix_mut(offset, 0, k, n_u)
            .copy_from(&part.b);
        joined
            .c
            .as_mut()
            .submatrix_mut(0, offset, n_y, k)
            .copy_from(&part.c);
        offset += k;
    }
    joined
}

fn strictly_proper_response(m: &StrictlyProper, omegas: &[f64]) -> Result<Vec<Mat<c64>>, Error> {
    let (n_y, n_u) = (m.c.nrows(), m.b.ncols());
    if m.a.nrows() == 0 {
        return Ok(vec![Mat::zeros(n_y, n_u); omegas.len()]);
    }
    descriptor_response(&with_identity(m), omegas)
}

fn add(x: &[Mat<c64>], y: &[Mat<c64>]) -> Vec<Mat<c64>> {
    x.iter().zip(y).map(|(a, b)| a + b).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::eigen::eigenvalues;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::linalg::solve::{solve_complex, to_complex};
    use faer::linalg::solvers::Solve;

    fn response(a: &Mat<f64>, b: &Mat<f64>, c: &Mat<f64>, d: &Mat<f64>, w: f64) -> Mat<c64> {
        let n = a.nrows();
        let s = c64::new(0.0, w);
        let resolvent = Mat::from_fn(n, n, |i, j| {
            (if i == j { s } else { c64::new(0.0, 0.0) }) - c64::new(a[(i, j)], 0.0)
        });
        let x = solve_complex(resolvent.as_ref(), to_complex(b.as_ref()).as_ref()).unwrap();
        to_complex(c.as_ref()) * x + to_complex(d.as_ref())
    }

    fn largest_sv(h: &Mat<c64>) -> f64 {
        h.singular_values().unwrap().into_iter().fold(0.0, f64::max)
    }

    fn random(rng: &mut Rng, rows: usize, cols: usize) -> Mat<f64> {
        Mat::from_fn(rows, cols, |_, _| rng.normal())
    }

    /// An anti-stable A: poles 0.3, 1.1, 2.5 and 0.4 ± 2i in a random basis.
    fn anti_stable(rng: &mut Rng) -> Mat<f64> {
        let mut d = Mat::<f64>::zeros(5, 5);
        d[(0, 0)] = 0.3;
        d[(1, 1)] = 1.1;
        d[(2, 2)] = 2.5;
        d[(3, 3)] = 0.4;
        d[(4, 4)] = 0.4;
        d[(3, 4)] = 2.0;
        d[(4, 3)] = -2.0;
        let s = random(rng, 5, 5);
        let s_inv = s.partial_piv_lu().solve(Mat::<f64>::identity(5, 5));
        &s * d * s_inv
    }

    /// Dense Kronecker solve of A X + X Aᵀ + Q = 0, independent of Hammarling's method.
    fn kronecker_lyapunov(a: &Mat<f64>, q: &Mat<f64>) -> Mat<f64> {
        let n = a.nrows();
        let k = Mat::from_fn(n * n, n * n, |r, c| {
            let (i, j) = (r % n, r / n);
            let (p, l) = (c % n, c / n);
            let left = if j == l { a[(i, p)] } else { 0.0 };
            let right = if i == p { a[(j, l)] } else { 0.0 };
            left + right
        });
        let rhs = Mat::from_fn(n * n, 1, |r, _| -q[(r % n, r / n)]);
        let x = k.partial_piv_lu().solve(rhs);
        Mat::from_fn(n, n, |i, j| x[(i + j * n, 0)])
    }

    #[test]
    fn the_error_is_the_hankel_norm_at_every_frequency() {
        let mut rng = Rng::new(7);
        let a = anti_stable(&mut rng);
        let (b, c) = (random(&mut rng, 5, 3), random(&mut rng, 2, 5));
        let x = stable_approximant(a.as_ref(), b.as_ref(), c.as_ref()).unwrap();
        // the Hankel norm of F(s) = G₋(−s) = (−A, B, −C), from Gramians solved densely
        let af = -&a;
        let p = kronecker_lyapunov(&af, &(&b * b.transpose()));
        let q = kronecker_lyapunov(&af.transpose().to_owned(), &(c.transpose() * &c));
        let hankel = eigenvalues((&p * &q).as_ref())
            .unwrap()
            .into_iter()
            .map(|z| z.re)
            .fold(0.0, f64::max)
            .sqrt();
        assert_eq!(x.a.nrows(), 4, "order 5 less the multiplicity of σ₁");
        assert!(eigenvalues(x.a.as_ref())
            .unwrap()
            .iter()
            .all(|p| p.re < 0.0));
        let zero = Mat::<f64>::zeros(2, 3);
        for k in 0..60 {
            let w = 10f64.powf(-3.0 + 6.0 * k as f64 / 59.0);
            for w in [w, -w] {
                let e = response(&a, &b, &c, &zero, w) - response(&x.a, &x.b, &x.c, &x.d, w);
                let sv = largest_sv(&e);
                assert!(
                    (sv - hankel).abs() <= 1e-7 * hankel,
                    "ω = {w}: {sv} vs {hankel}"
                );
            }
        }
    }

    #[test]
    fn one_unstable_pole_is_replaced_by_a_constant() {
        // g/(s − a) − (−g/(2a)) = g (s + a)/(2a (s − a)): all-pass of gain |g|/(2a)
        let (g, a) = (3.0, 0.5);
        let x = stable_approximant(
            Mat::from_fn(1, 1, |_, _| a).as_ref(),
            Mat::from_fn(1, 1, |_, _| 1.0).as_ref(),
            Mat::from_fn(1, 1, |_, _| g).as_ref(),
        )
        .unwrap();
        assert_eq!(x.a.nrows(), 0);
        assert!((x.d[(0, 0)] + g / (2.0 * a)).abs() < 1e-12);
        // the error is all-pass with the Hankel norm g/(2a) as its gain
        for w in [0.0, 0.3, 7.0] {
            let s = c64::new(0.0, w);
            let error = c64::new(g, 0.0) / (s - a) - x.d[(0, 0)];
            assert!((error.norm() - g / (2.0 * a)).abs() < 1e-12, "ω = {w}");
        }
    }

    #[test]
    fn the_anti_stable_part_of_a_descriptor_with_infinite_poles() {
        let mut rng = Rng::new(3);
        // poles −1, −3 (stable), 0.3, 1.1, 2.5, 0.4 ± 2i (anti-stable), two infinite ones
        let unstable = anti_stable(&mut rng);
        let n = 9;
        let mut a = Mat::<f64>::zeros(n, n);
        let mut e = Mat::<f64>::zeros(n, n);
        a[(0, 0)] = -1.0;
        a[(1, 1)] = -3.0;
        a.as_mut().submatrix_mut(2, 2, 5, 5).copy_from(&unstable);
        a[(7, 7)] = 1.0;
        a[(8, 8)] = 1.0;
        for i in 0..7 {
            e[(i, i)] = 1.0;
        }
        e[(7, 8)] = 1.0; // nilpotent: a polynomial part of degree 1
        let (b, c) = (random(&mut rng, n, 2), random(&mut rng, 3, n));
        let (u, v) = (random(&mut rng, n, n), random(&mut rng, n, n));
        // C (sE − A)⁻¹ B = (C V)(s UEV − UAV)⁻¹(U B)
        let descriptor = Descriptor {
            e: &u * &e * &v,
            a: &u * &a * &v,
            b: &u * &b,
            c: &c * &v,
        };
        let part = finite_parts(&descriptor, 1e6).unwrap().anti_stable;
        assert_eq!(part.a.nrows(), 5);
        let known_b = b.subrows(2, 5).to_owned();
        let known_c = c.subcols(2, 5).to_owned();
        let zero = Mat::<f64>::zeros(3, 2);
        for w in [0.01, 0.5, 2.0, 40.0] {
            let want = response(&unstable, &known_b, &known_c, &zero, w);
            let got = response(&part.a, &part.b, &part.c, &zero, w);
            let error = (&want - &got).norm_l2() / want.norm_l2();
            assert!(error < 1e-8, "ω = {w}: {error}");
        }
    }
}
