//! McKelvey, Akçay and Ljung's frequency-domain subspace identification (paper 001 §III.A,
//! eqs. 4–20), on data at arbitrary frequencies through the bilinear map s → z.
//!
//! The continuous-time data H(iωₖ) are those of a discrete-time system at z = (α + s)/(α − s),
//! which maps the imaginary axis onto the unit circle and the left half plane onto the unit
//! disk. The scaling α is the median of the positive sampled frequencies: half of the samples
//! fall on each quarter of the upper half circle, so the Vandermonde rows zᵏ of eq. (12) are
//! spread over the whole circle (with the conjugates the real form adds) and stay well
//! conditioned; a pole at |s| = α maps to |z| = 1 at angle ±π/2, poles much slower or faster
//! than the band crowd z = 1 or z = −1 alike.
//!
//! The data matrices 𝓗 and 𝓤 (eqs. 11, 12) are real (real and imaginary parts side by side).
//! The rows of 𝓤 that belong to input j touch only the columns of input j, with the same
//! q × N Vandermonde block W for every input, so the projection 𝓤^⊥ of eq. (13) is one
//! projection onto the complement of W's row space applied to each input's columns. The left
//! singular vectors of 𝓗𝓤^⊥ give the extended observability matrix Ô (eq. 15), the order
//! comes from its singular values, A and C from its shift structure (eq. 16). A and C are
//! carried back to continuous time, A_c = α(A − I)(A + I)⁻¹, C_c = C(A + I)⁻¹ (the output
//! directions of each mode only; B absorbs the rest), and B, D solve the linear least-squares
//! problem of eq. (17) on the data themselves in s, in real arithmetic (eq. 18).

use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::qr::HouseholderQr;
use crate::numerics::linalg::solve::least_squares;
use crate::numerics::linalg::svd::{dense_left_subspace, RankRule};
use crate::numerics::models::data::Response;
use crate::numerics::models::modal_form::modal_form;
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::state_space::StateSpace;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::Error;

/// Which member of the subspace family builds the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SubspaceMethod {
    /// §III.A
    Subspace,
    /// §IV: every pole stable
    Stable,
    /// §V: imposed poles, the other eigenvectors in a complement of theirs
    Sidort,
    /// §VI.A: imposed poles, the other poles stable pseudo-eigenvalues
    Sidpev,
}

impl SubspaceMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            SubspaceMethod::Subspace => "subspace",
            SubspaceMethod::Stable => "stable_subspace",
            SubspaceMethod::Sidort => "sidort",
            SubspaceMethod::Sidpev => "sidpev",
        }
    }

    pub fn imposes_poles(self) -> bool {
        matches!(self, SubspaceMethod::Sidort | SubspaceMethod::Sidpev)
    }
}

/// How SIDORT completes the imposed eigenvectors to a basis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Complement {
    /// paper 001 eqs. (42)–(43): the free eigenvectors orthogonal to the imposed ones
    Orthogonal,
    /// the free eigenvectors orthogonal to the imposed poles' left eigenvectors of Ô's shift
    /// matrix: the complement an eigendecomposition itself has (biorthogonality), exact when
    /// the data contain the imposed poles
    LeftEigenvectors,
}

impl Complement {
    pub fn as_str(self) -> &'static str {
        match self {
            Complement::Orthogonal => "orthogonal",
            Complement::LeftEigenvectors => "left_eigenvectors",
        }
    }
}

/// The options of the subspace family, in the data's (normalized) units.
#[derive(Debug, Clone, PartialEq)]
pub struct SubspaceOptions {
    pub method: SubspaceMethod,
    /// a fixed order, or None for `tolerance` on the singular values of 𝓗𝓤^⊥
    pub order: Option<usize>,
    pub tolerance: f64,
    /// continuous-time poles in the model's variable, closed under conjugation
    pub imposed: Vec<c64>,
    pub complement: Complement,
}

/// A model of the subspace family: the real state space, its pole–residue form and the
/// singular values the order was read from.
#[derive(Debug, Clone)]
pub struct SubspaceFit {
    pub state_space: StateSpace,
    pub ode: PoleResidue,
    pub singular_values: Vec<f64>,
}

/// The bilinear map between s and z, scaled by α (see the module comment).
#[derive(Debug, Clone, Copy)]
pub struct Bilinear {
    pub alpha: f64,
}

impl Bilinear {
    /// α: the median positive sampled frequency.
    pub fn of_band(omegas: &[f64]) -> Result<Bilinear, Error> {
        let mut positive: Vec<f64> = omegas.iter().copied().filter(|w| *w > 0.0).collect();
        positive.sort_by(f64::total_cmp);
        let alpha = positive
            .get(positive.len() / 2)
            .copied()
            .ok_or_else(|| Error::InvalidData("no positive frequency to identify from".into()))?;
        Ok(Bilinear { alpha })
    }

    pub fn z(&self, s: c64) -> c64 {
        let a = c64::new(self.alpha, 0.0);
        (a + s) / (a - s)
    }

    pub fn s(&self, z: c64) -> c64 {
        let one = c64::new(1.0, 0.0);
        (z - one) / (z + one) * self.alpha
    }
}

/// The extended observability matrix Ô (qN_y × n, orthonormal columns) of eq. (15).
pub struct Observability {
    pub o: Mat<f64>,
    pub n_y: usize,
    pub singular_values: Vec<f64>,
    pub map: Bilinear,
}

impl Observability {
    pub fn order(&self) -> usize {
        self.o.ncols()
    }

    /// C: the first N_y rows.
    pub fn c(&self) -> Mat<f64> {
        self.o.subrows(0, self.n_y).to_owned()
    }

    /// O̲: Ô without its last N_y rows.
    pub fn lower(&self) -> MatRef<'_, f64> {
        self.o.subrows(0, self.o.nrows() - self.n_y)
    }

    /// Ō: Ô without its first N_y rows.
    pub fn upper(&self) -> MatRef<'_, f64> {
        self.o.subrows(self.n_y, self.o.nrows() - self.n_y)
    }

    /// A = O̲†Ō (eq. 16), discrete time.
    pub fn shift_matrix(&self) -> Mat<f64> {
        least_squares(self.lower(), self.upper())
    }

    /// (A_c, C_c) of the unconstrained method.
    pub fn unconstrained(&self) -> Result<(Mat<f64>, Mat<f64>), Error> {
        to_continuous(self.shift_matrix().as_ref(), self.c().as_ref(), self.map)
    }
}

/// Block rows q of eq. (11): enough for Ô to reveal as many states as there are sampled
/// frequencies ((q − 1)N_y ≥ N; a model with more states than samples is not identified from
/// them), and at least enough for the order asked. The same q for every order: a reduced
/// model is then the truncation of one observability estimate over one horizon, as in
/// paper 001 Fig. 3, rather than of a shorter horizon that sees less of the slow modes.
pub fn block_rows(order: Option<usize>, n_frequencies: usize, n_y: usize) -> usize {
    let states = order.unwrap_or(0).max(n_frequencies).max(1);
    states.div_ceil(n_y.max(1)) + 1
}

/// Ô of eq. (15) with the order of `options`.
pub fn observability(
    response: &Response,
    options: &SubspaceOptions,
    monitor: &dyn Monitor,
) -> Result<Observability, Error> {
    let (n_y, n_u) = (response.n_outputs(), response.n_inputs());
    let map = Bilinear::of_band(&response.omegas)?;
    let q = block_rows(options.order, response.omegas.len(), n_y);
    let zs: Vec<c64> = response
        .omegas
        .iter()
        .map(|&w| map.z(c64::new(0.0, w)))
        .collect();
    // eq. (12)'s rows per input: W in real form, [Re W, Im W], q × 2N
    let columns = 2 * zs.len();
    if columns <= q {
        return Err(order_too_large(q, zs.len()));
    }
    let w = Mat::from_fn(columns, q, |k, i| {
        let z = zs[k % zs.len()].powi(i as i32);
        if k < zs.len() {
            z.re
        } else {
            z.im
        }
    });
    let basis = HouseholderQr::new(w.as_ref()).thin_q();
    let projected = projected_data(response, &zs, q, basis.as_ref(), n_u);
    check_cancelled(monitor)?;
    let rule = RankRule {
        order: options.order,
        tolerance: options.tolerance,
    };
    let found = dense_left_subspace(projected.as_ref(), rule, monitor)?;
    let n = found.basis.ncols();
    if n == 0 {
        return Err(Error::ZeroRank);
    }
    if n > (q - 1) * n_y || options.order.is_some_and(|o| o > n) {
        return Err(order_too_large(q, zs.len()));
    }
    Ok(Observability {
        o: found.basis,
        n_y,
        singular_values: found.sigmas,
        map,
    })
}

fn order_too_large(q: usize, n: usize) -> Error {
    Error::option(
        "order",
        format!(
            "the data ({n} frequencies) support no subspace model of this order \
             ({q} block rows would be needed)"
        ),
    )
}

/// 𝓗𝓤^⊥ in real form: for each input j, the q N_y × 2N block [Re 𝓗ⱼ, Im 𝓗ⱼ] minus its
/// projection on the row space of W (orthonormal `basis`, 2N × q).
fn projected_data(
    response: &Response,
    zs: &[c64],
    q: usize,
    basis: MatRef<'_, f64>,
    n_u: usize,
) -> Mat<f64> {
    let (n, n_y) = (zs.len(), response.n_outputs());
    let mut out = Mat::<f64>::zeros(q * n_y, 2 * n * n_u);
    for j in 0..n_u {
        let block = Mat::from_fn(q * n_y, 2 * n, |r, k| {
            let (power, i) = (r / n_y, r % n_y);
            let v = zs[k % n].powi(power as i32) * response.values[k % n][(i, j)];
            if k < n {
                v.re
            } else {
                v.im
            }
        });
        // twice: one pass of classical Gram–Schmidt may leave rounding in W's row space
        let once = &block - (&block * basis) * basis.transpose();
        let twice = &once - (&once * basis) * basis.transpose();
        out.subcols_mut(2 * n * j, 2 * n).copy_from(&twice);
    }
    out
}

/// Discrete (A, C) in continuous time: A_c = α(A − I)(A + I)⁻¹, C_c = C(A + I)⁻¹.
pub fn to_continuous(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    map: Bilinear,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let n = a.nrows();
    let identity = Mat::<f64>::identity(n, n);
    let plus = a + &identity;
    let minus = (a - &identity) * faer::Scale(map.alpha);
    // X (A + I) = Y ⇔ (A + I)ᵀ Xᵀ = Yᵀ
    let lu = plus.transpose().to_owned().full_piv_lu();
    let a_c = lu.solve(minus.transpose()).transpose().to_owned();
    let c_c = lu.solve(c.transpose()).transpose().to_owned();
    if !(a_c.is_all_finite() && c_c.is_all_finite()) {
        return Err(Error::Unsupported(
            "the identified model has a pole at infinity (z = −1)".into(),
        ));
    }
    Ok((a_c, c_c))
}

/// B and D of eq. (17) by real least squares on the data, and the model's pole–residue form.
pub fn finish(
    response: &Response,
    a: Mat<f64>,
    c: Mat<f64>,
    singular_values: Vec<f64>,
) -> Result<SubspaceFit, Error> {
    let (b, d) = input_and_feedthrough(response, a.as_ref(), c.as_ref())?;
    let ode = modal_form(a.as_ref(), b.as_ref(), c.as_ref(), d.as_ref())?;
    let state_space = StateSpace {
        e: None,
        a,
        b,
        c,
        d,
        d1: None,
        d2: None,
    };
    Ok(SubspaceFit {
        state_space,
        ode,
        singular_values,
    })
}

/// [B; D] minimizing Σₖ ‖C(sₖI − A)⁻¹B + D − Hₖ‖²_F, real and imaginary parts stacked.
pub fn input_and_feedthrough(
    response: &Response,
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let (n, n_y, n_u) = (a.nrows(), c.nrows(), response.n_inputs());
    let points = response.omegas.len();
    let mut m = Mat::<f64>::zeros(2 * points * n_y, n + n_y);
    let mut z = Mat::<f64>::zeros(2 * points * n_y, n_u);
    for (k, &w) in response.omegas.iter().enumerate() {
        let r = output_resolvent(a, c, c64::new(0.0, w))?;
        let (re_row, im_row) = (2 * k * n_y, (2 * k + 1) * n_y);
        for i in 0..n_y {
            for l in 0..n {
                m[(re_row + i, l)] = r[(i, l)].re;
                m[(im_row + i, l)] = r[(i, l)].im;
            }
            m[(re_row + i, n + i)] = 1.0;
            for j in 0..n_u {
                z[(re_row + i, j)] = response.values[k][(i, j)].re;
                z[(im_row + i, j)] = response.values[k][(i, j)].im;
            }
        }
    }
    let x = least_squares(m.as_ref(), z.as_ref());
    if !x.is_all_finite() {
        return Err(Error::NonFinite("the least-squares input matrix"));
    }
    Ok((x.subrows(0, n).to_owned(), x.subrows(n, n_y).to_owned()))
}

/// C(sI − A)⁻¹, by one complex LU of (sI − A)ᵀ.
fn output_resolvent(a: MatRef<'_, f64>, c: MatRef<'_, f64>, s: c64) -> Result<Mat<c64>, Error> {
    let n = a.nrows();
    let shifted = Mat::<c64>::from_fn(n, n, |i, j| {
        let diagonal = if i == j { s } else { c64::new(0.0, 0.0) };
        diagonal - c64::new(a[(j, i)], 0.0)
    });
    let rhs = Mat::<c64>::from_fn(n, c.nrows(), |l, i| c64::new(c[(i, l)], 0.0));
    let x = shifted.partial_piv_lu().solve(rhs);
    if !x.is_all_finite() {
        return Err(Error::SingularAt { re: s.re, im: s.im });
    }
    Ok(x.transpose().to_owned())
}

/// The discrete image of the imposed poles, one per conjugate pair (Im ≥ 0).
pub fn imposed_discrete(options: &SubspaceOptions, map: Bilinear) -> Vec<c64> {
    upper_half(&options.imposed)
        .into_iter()
        .map(|p| map.z(p))
        .collect()
}

/// Two given poles are one when they agree to this relative distance: the accuracy to which
/// the model contains an imposed pole (issue 25), so a pair typed both ways with a rounded
/// conjugate is still one pair.
pub const SAME_POLE: f64 = 1e-9;

fn same_pole(p: c64, q: c64) -> bool {
    (p - q).norm() <= SAME_POLE * p.norm().max(q.norm())
}

/// One representative per conjugate pair (Im > 0) and the real poles, given one way or both.
pub fn upper_half(poles: &[c64]) -> Vec<c64> {
    let mut out: Vec<c64> = Vec::new();
    for &p in poles {
        let p = if p.im < 0.0 { p.conj() } else { p };
        if !out.iter().any(|&q| same_pole(p, q)) {
            out.push(p);
        }
    }
    out
}

/// A set that gives some pair both ways (a pole with Im < 0) must give every pair both ways:
/// the first complex pole whose conjugate is missing, if any.
pub fn unpaired(poles: &[c64]) -> Option<c64> {
    if poles.iter().all(|p| p.im >= 0.0) {
        return None;
    }
    poles
        .iter()
        .copied()
        .find(|p| p.im != 0.0 && !poles.iter().any(|&q| same_pole(q, p.conj())))
}

/// States a set of poles takes in a real model: one per real pole, two per pair.
pub fn real_states(upper: &[c64]) -> usize {
    upper.iter().map(|p| if p.im == 0.0 { 1 } else { 2 }).sum()
}

/// The imposed eigenvectors p̄ of eqs. (39)–(40): for each imposed discrete pole λ̄, the right
/// singular vector of Ô − [C; λ̄C; …; λ̄^{q−1}C] of its smallest singular value (complex, n).
pub fn imposed_eigenvector(observed: &Observability, lambda: c64) -> Result<Mat<c64>, Error> {
    let (rows, n, n_y) = (observed.o.nrows(), observed.order(), observed.n_y);
    let tilde = Mat::<c64>::from_fn(rows, n, |r, l| {
        let power = lambda.powi((r / n_y) as i32);
        c64::new(observed.o[(r, l)], 0.0) - power * observed.o[(r % n_y, l)]
    });
    smallest_right_singular_vector(tilde.as_ref())
}

/// The right singular vector of the smallest singular value of a complex matrix.
pub fn smallest_right_singular_vector(m: MatRef<'_, c64>) -> Result<Mat<c64>, Error> {
    let svd = m
        .svd()
        .map_err(|_| Error::NoConvergence("singular value decomposition"))?;
    let v = svd.V();
    let last = v.ncols().checked_sub(1).ok_or(Error::ZeroRank)?;
    Ok(v.subcols(last, 1).to_owned())
}
