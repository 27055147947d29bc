//! Subspace identification with every pole stable (paper 001 §IV, eqs. 33–38): the convex
//! problem min ‖O̲Q − ŌP‖_F over P = Pᵀ, Q with the LMI [[P, Q], [Qᵀ, P]] ⪰ δI, A = QP⁻¹.
//!
//! The region is the unit disk of the discrete variable (eq. 33 with α = I₂, β = [[0, 1],
//! [0, 0]], Chilali and Gahinet's disk LMI): the bilinear map of `subspace` takes it to the
//! open left half plane, so every continuous pole is stable. The LMI ⪰ δI (δ = 1) fixes the
//! scale the homogeneous problem lacks (P = Q = 0 is otherwise optimal) and makes it strict:
//! P − AP Aᵀ ≻ 0, so A = QP⁻¹ has spectral radius below one.
//!
//! The problem is solved by ADMM (Boyd, Parikh, Chu, Peleato and Eckstein 2011, §3 and §4.4)
//! on the splitting L(P, Q) − δI = Z, Z ⪰ 0, its fixed-point map accelerated by Anderson's
//! extrapolation (safeguarded; below). The (P, Q) step is a quadratic problem solved in
//! closed form: Q from (G + 2ρI)Q = KP + 2ρM₁₂, then P from the Lyapunov equation
//! (S/2 + ρI)P + P(S/2 + ρI) = RHS with S the Schur complement of the data's Gram matrix,
//! diagonal in S's eigenbasis; the Z step is the projection on the positive semidefinite cone
//! (one symmetric eigendecomposition of 2n × 2n). A conic solver crate was not used: clarabel's
//! semidefinite cones need system BLAS/LAPACK (its build downloads OpenBLAS), and its KKT
//! system at order 60 is 7260²; this iteration costs a few n³ products per step.
//!
//! When the unconstrained estimate O̲†Ō is already stable the constraint is inactive in the
//! sense that matters here (that estimate fits Ô best) and it is returned unchanged: the result
//! is then `subspace`'s.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Side};

use crate::numerics::linalg::eigen::eigenvalues;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::realization::subspace::{to_continuous, Observability};
use crate::numerics::Error;

/// The LMI's margin δ, which sets the scale of P (P ⪰ δI): Ô has orthonormal columns, so the
/// data term's Gram matrices have norm at most one and δ = 1 keeps P and Q of the same size.
const DELTA: f64 = 1.0;
/// Relative accuracy of the constrained optimum at which ADMM stops (Boyd et al. §3.3.1's
/// ε_rel, for which they suggest 10⁻³–10⁻⁴). 10⁻² here: only A's placement within the stable
/// set depends on it, B and D are refitted to the data afterwards, and on the half-unstable
/// twin of random40 the dual residual needs thousands of iterations per decade below it;
/// feasibility, hence stability, is certified separately (primal residual < δ/2).
const RELATIVE_TOLERANCE: f64 = 1e-2;
/// Over-relaxation (Boyd et al. §3.4.3, who report 1.5–1.8 as effective).
const RELAXATION: f64 = 1.6;
/// Iterations at most; the residual balancing below (Boyd et al. §3.4.1, μ = 10, τ = 2) keeps
/// the count in the hundreds on the reference data.
const MAX_ITERATIONS: usize = 20_000;
const BALANCE_RATIO: f64 = 10.0;
const BALANCE_FACTOR: f64 = 2.0;

/// (A_c, C_c) with every pole stable.
pub fn state_and_output(
    observed: &Observability,
    monitor: &dyn Monitor,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let unconstrained = observed.shift_matrix();
    let spectral_radius = eigenvalues(unconstrained.as_ref())?
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if spectral_radius < 1.0 {
        return to_continuous(unconstrained.as_ref(), observed.c().as_ref(), observed.map);
    }
    let a = constrained_shift(observed.lower(), observed.upper(), monitor)?;
    to_continuous(a.as_ref(), observed.c().as_ref(), observed.map)
}

/// The data's Gram blocks: G = O̲ᵀO̲, K = O̲ᵀŌ, F = ŌᵀŌ.
struct Gram {
    g: Mat<f64>,
    k: Mat<f64>,
    f: Mat<f64>,
}

/// The (P, Q) step for one ρ: the eigenbases of G and of the Schur complement S.
struct Step {
    rho: f64,
    g_vectors: Mat<f64>,
    g_values: Vec<f64>,
    s_vectors: Mat<f64>,
    s_values: Vec<f64>,
}

fn symmetric_eigen(m: MatRef<'_, f64>) -> Result<(Mat<f64>, Vec<f64>), Error> {
    let sym = Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let evd = sym
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| Error::NoConvergence("symmetric eigendecomposition"))?;
    let values = evd.S().column_vector().iter().copied().collect();
    Ok((evd.U().to_owned(), values))
}

impl Step {
    fn new(gram: &Gram, rho: f64) -> Result<Step, Error> {
        let (g_vectors, g_values) = symmetric_eigen(gram.g.as_ref())?;
        let step = Step {
            rho,
            g_vectors,
            g_values,
            s_vectors: Mat::zeros(0, 0),
            s_values: Vec::new(),
        };
        // S = F − Kᵀ(G + 2ρI)⁻¹K
        let rk = step.solve_g(gram.k.as_ref());
        let s = &gram.f - gram.k.transpose() * &rk;
        let (s_vectors, s_values) = symmetric_eigen(s.as_ref())?;
        Ok(Step {
            s_vectors,
            s_values,
            ..step
        })
    }

    /// (G + 2ρI)⁻¹ X.
    fn solve_g(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let mut y = self.g_vectors.transpose() * x;
        for (i, &g) in self.g_values.iter().enumerate() {
            let scale = 1.0 / (g + 2.0 * self.rho);
            for j in 0..y.ncols() {
                y[(i, j)] *= scale;
            }
        }
        &self.g_vectors * y
    }

    /// The minimizer of f(P, Q) + ρ/2‖L(P, Q) − M‖²_F.
    fn minimize(&self, gram: &Gram, m: MatRef<'_, f64>) -> (Mat<f64>, Mat<f64>) {
        let n = gram.g.nrows();
        let m11 = m.submatrix(0, 0, n, n);
        let m12 = m.submatrix(0, n, n, n);
        let m22 = m.submatrix(n, n, n, n);
        let rho = self.rho;
        let rm12 = self.solve_g(m12);
        let cross = gram.k.transpose() * &rm12;
        let rhs = Mat::from_fn(n, n, |i, j| {
            rho * (m11[(i, j)] + m22[(i, j)]) + rho * (cross[(i, j)] + cross[(j, i)])
        });
        let v = &self.s_vectors;
        let mut p = v.transpose() * &rhs * v;
        for i in 0..n {
            for j in 0..n {
                p[(i, j)] /= 0.5 * (self.s_values[i] + self.s_values[j]) + 2.0 * rho;
            }
        }
        let p = v * p * v.transpose();
        let p = Mat::from_fn(n, n, |i, j| 0.5 * (p[(i, j)] + p[(j, i)]));
        let kp = &gram.k * &p;
        let q = self.solve_g((kp + m12 * faer::Scale(2.0 * rho)).as_ref());
        (p, q)
    }
}

/// L(P, Q) = [[P, Q], [Qᵀ, P]].
fn lmi(p: &Mat<f64>, q: &Mat<f64>) -> Mat<f64> {
    let n = p.nrows();
    Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => p[(i, j)],
        (true, false) => q[(i, j - n)],
        (false, true) => q[(j, i - n)],
        (false, false) => p[(i - n, j - n)],
    })
}

/// The projection on the positive semidefinite cone.
fn psd_part(m: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    let (v, values) = symmetric_eigen(m)?;
    let mut scaled = v.clone();
    for (j, &lambda) in values.iter().enumerate() {
        let keep = lambda.max(0.0);
        for i in 0..scaled.nrows() {
            scaled[(i, j)] *= keep;
        }
    }
    Ok(scaled * v.transpose())
}

/// One ADMM iteration from (Z, U): the (P, Q) step, the relaxed projection, the dual update
/// and the residuals of the (P, Q) step.
struct Iterate {
    p: Mat<f64>,
    q: Mat<f64>,
    z: Mat<f64>,
    u: Mat<f64>,
    /// ‖L(P, Q) − δI‖_F
    l_norm: f64,
    primal: f64,
    dual: f64,
}

impl Iterate {
    /// Boyd et al. §3.3.1's test, and the feasibility that certifies stability: the Frobenius
    /// norm bounds the spectral one, so L ⪰ (δ − primal)I ⪰ δ/2·I.
    fn converged(&self, rho: f64) -> bool {
        let scale = self.l_norm.max(self.z.norm_l2()).max(DELTA);
        let dual_scale = (rho * self.u.norm_l2()).max(DELTA);
        self.primal < 0.5 * DELTA
            && self.primal <= RELATIVE_TOLERANCE * scale
            && self.dual <= RELATIVE_TOLERANCE * dual_scale
    }
}

fn admm_iteration(
    step: &Step,
    gram: &Gram,
    shift: &Mat<f64>,
    z: &Mat<f64>,
    u: &Mat<f64>,
) -> Result<Iterate, Error> {
    let target = z - u + shift;
    let (p, q) = step.minimize(gram, target.as_ref());
    let l = lmi(&p, &q) - shift;
    let relaxed = &l * faer::Scale(RELAXATION) + z * faer::Scale(1.0 - RELAXATION);
    let z_next = psd_part((&relaxed + u).as_ref())?;
    let u_next = u + &relaxed - &z_next;
    let primal = (&l - &z_next).norm_l2();
    let dual = step.rho * (&z_next - z).norm_l2();
    Ok(Iterate {
        p,
        q,
        z: z_next,
        u: u_next,
        l_norm: l.norm_l2(),
        primal,
        dual,
    })
}

/// A = QP⁻¹ of the constrained problem, by ADMM with Anderson acceleration.
fn constrained_shift(
    lower: MatRef<'_, f64>,
    upper: MatRef<'_, f64>,
    monitor: &dyn Monitor,
) -> Result<Mat<f64>, Error> {
    let gram = Gram {
        g: lower.transpose() * lower,
        k: lower.transpose() * upper,
        f: upper.transpose() * upper,
    };
    let n = gram.g.nrows();
    let shift = Mat::<f64>::identity(2 * n, 2 * n) * faer::Scale(DELTA);
    let mut step = Step::new(&gram, 1.0)?;
    let mut x = (
        Mat::<f64>::zeros(2 * n, 2 * n),
        Mat::<f64>::zeros(2 * n, 2 * n),
    );
    let mut anderson = Anderson::new(ANDERSON_MEMORY);
    for iteration in 0..MAX_ITERATIONS {
        if iteration % 64 == 0 {
            check_cancelled(monitor)?;
        }
        let it = admm_iteration(&step, &gram, &shift, &x.0, &x.1)?;
        if it.converged(step.rho) {
            return shift_from(&it.p, &it.q);
        }
        if let Some(rho) = balanced_rho(step.rho, it.primal, it.dual) {
            // the map changed: its history says nothing about the new one
            x = (it.z, it.u * faer::Scale(step.rho / rho));
            step = Step::new(&gram, rho)?;
            anderson = Anderson::new(ANDERSON_MEMORY);
            continue;
        }
        x = anderson.next(&x, (it.z, it.u));
    }
    Err(Error::NoConvergence("stable_subspace (ADMM)"))
}

/// Type-II Anderson acceleration of the fixed-point map T(Z, U) of the ADMM iteration (Walker
/// and Ni 2011; its safeguarded use on ADMM, Zhang, O'Donoghue and Boyd 2020, is SCS 3's).
/// The plain iteration's fixed-point residual ‖T(x) − x‖ never grows (T is averaged for a
/// relaxation below 2), so an extrapolated point whose residual did grow is dropped: the
/// iteration goes on from the plain step of the last accepted point, memory cleared. The
/// answer is the plain iteration's fixed point, and the stopping test is the same.
struct Anderson {
    memory: usize,
    /// the last accepted point, T of it, and its residual norm
    last: Option<(Vec<f64>, Vec<f64>, f64)>,
    /// differences of successive points and of their residuals
    dx: Vec<Vec<f64>>,
    df: Vec<Vec<f64>>,
    /// dfᵢ·dfⱼ, kept as the columns come and go (m dot products per step instead of m²)
    gram: Vec<Vec<f64>>,
}

/// Zhang, O'Donoghue and Boyd's (and SCS's) default memory.
const ANDERSON_MEMORY: usize = 10;

type Pair = (Mat<f64>, Mat<f64>);

fn flatten(x: &Pair) -> Vec<f64> {
    let (a, b) = x;
    let col = |m: &Mat<f64>| -> Vec<f64> {
        (0..m.ncols())
            .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
            .map(|(i, j)| m[(i, j)])
            .collect()
    };
    let mut v = col(a);
    v.extend(col(b));
    v
}

fn unflatten(v: &[f64], n: usize) -> Pair {
    let block = n * n;
    let a = Mat::from_fn(n, n, |i, j| v[j * n + i]);
    let b = Mat::from_fn(n, n, |i, j| v[block + j * n + i]);
    (a, b)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl Anderson {
    fn new(memory: usize) -> Anderson {
        Anderson {
            memory,
            last: None,
            dx: Vec::new(),
            df: Vec::new(),
            gram: Vec::new(),
        }
    }

    /// The next point from x and T(x).
    fn next(&mut self, x: &Pair, tx: Pair) -> Pair {
        let n = tx.0.nrows();
        let xv = flatten(x);
        let txv = flatten(&tx);
        let f: Vec<f64> = txv.iter().zip(&xv).map(|(t, x)| t - x).collect();
        let f_norm = norm(&f);
        if let Some((last_x, last_tx, last_norm)) = self.last.take() {
            if f_norm > last_norm {
                // the extrapolation did worse than the plain step would have: take that one
                self.dx.clear();
                self.df.clear();
                self.gram.clear();
                return unflatten(&last_tx, n);
            }
            let last_f: Vec<f64> = last_tx.iter().zip(&last_x).map(|(t, x)| t - x).collect();
            self.dx
                .push(xv.iter().zip(&last_x).map(|(a, b)| a - b).collect());
            self.push_df(f.iter().zip(&last_f).map(|(a, b)| a - b).collect());
        }
        let gamma = least_squares(&self.gram, &self.df, &f);
        let mut next = txv.clone();
        for ((g, dx), df) in gamma.iter().zip(&self.dx).zip(&self.df) {
            for ((y, a), b) in next.iter_mut().zip(dx).zip(df) {
                *y -= g * (a + b);
            }
        }
        self.last = Some((xv, txv, f_norm));
        if next.iter().all(|y| y.is_finite()) {
            unflatten(&next, n)
        } else {
            tx
        }
    }

    /// A new residual difference (its point difference is pushed already), the oldest pair
    /// dropped beyond the memory.
    fn push_df(&mut self, df: Vec<f64>) {
        let row: Vec<f64> = self.df.iter().map(|d| dot(d, &df)).collect();
        for (g, x) in self.gram.iter_mut().zip(&row) {
            g.push(*x);
        }
        let mut last = row;
        last.push(dot(&df, &df));
        self.gram.push(last);
        self.df.push(df);
        if self.df.len() > self.memory {
            self.dx.remove(0);
            self.df.remove(0);
            self.gram.remove(0);
            for g in &mut self.gram {
                g.remove(0);
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// γ minimizing ‖f − Σ γᵢ dfᵢ‖ by the regularized normal equations (m ≤ 10 columns; the
/// regularization, relative to the largest diagonal entry, keeps nearly dependent differences
/// from producing huge coefficients); `gram` holds dfᵢ·dfⱼ.
fn least_squares(gram: &[Vec<f64>], df: &[Vec<f64>], f: &[f64]) -> Vec<f64> {
    let m = df.len();
    if m == 0 {
        return Vec::new();
    }
    let mut gram = Mat::from_fn(m, m, |i, j| gram[i][j]);
    let largest = (0..m).map(|i| gram[(i, i)]).fold(0.0, f64::max);
    for i in 0..m {
        gram[(i, i)] += ANDERSON_REGULARIZATION * largest;
    }
    let rhs = Mat::from_fn(m, 1, |i, _| dot(&df[i], f));
    let gamma = gram.partial_piv_lu().solve(&rhs);
    let gamma: Vec<f64> = (0..m).map(|i| gamma[(i, 0)]).collect();
    if gamma.iter().all(|g| g.is_finite()) {
        gamma
    } else {
        vec![0.0; m]
    }
}

/// Relative Tikhonov term of the least-squares step (of the order of √ε: differences closer to
/// dependent than that carry no usable direction).
const ANDERSON_REGULARIZATION: f64 = 1e-8;

/// Residual balancing: a new ρ when one residual outgrows the other tenfold.
fn balanced_rho(rho: f64, primal: f64, dual: f64) -> Option<f64> {
    if primal > BALANCE_RATIO * dual {
        Some(rho * BALANCE_FACTOR)
    } else if dual > BALANCE_RATIO * primal {
        Some(rho / BALANCE_FACTOR)
    } else {
        None
    }
}

/// A = QP⁻¹ (P ⪰ δ/2·I: well conditioned by construction).
fn shift_from(p: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>, Error> {
    let x = p
        .partial_piv_lu()
        .solve(q.transpose())
        .transpose()
        .to_owned();
    if x.is_all_finite() {
        Ok(x)
    } else {
        Err(Error::NoConvergence("stable_subspace (ADMM)"))
    }
}
