//! Real Schur form A = Q T Qᵀ by Francis's double-shift QR on the Hessenberg form (Golub & Van
//! Loan, Matrix Computations 4th ed., Alg. 7.5.1–7.5.2; LAPACK dlahqr, dlanv2), and reordering by
//! swaps of adjacent 1×1/2×2 blocks (Bai & Demmel, Lin. Alg. Appl. 186, 1993; LAPACK dlaexc).
//!
//! faer 0.24 computes a real Schur form internally but does not expose it (its `real_schur`
//! module is crate-private), so the QR iteration is written here; faer's blocked Hessenberg
//! reduction is public and used. T is quasi-upper-triangular with *standardized* 2×2 blocks
//! [[a, b], [c, a]], b·c < 0, one per complex-conjugate pair.

// the ≤ 4 × 4 kernels index rows and columns as the formulas they transcribe do
#![allow(clippy::needless_range_loop)]

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::hessenberg;
use faer::linalg::householder;
use faer::{c64, Conj, Mat, MatRef, Par};

use crate::numerics::linalg::sylvester::solve_small_sylvester;
use crate::numerics::Error;

/// A = Q T Qᵀ, Q orthogonal, T quasi-upper-triangular with standardized 2×2 blocks.
#[derive(Debug, Clone)]
pub struct RealSchur {
    pub t: Mat<f64>,
    pub q: Mat<f64>,
}

/// A diagonal block of T: rows/columns start..start+size, size 1 (real eigenvalue) or 2 (pair).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block {
    pub start: usize,
    pub size: usize,
}

/// LAPACK dlahqr's iteration budget per eigenvalue.
const ITERATIONS_PER_EIGENVALUE: usize = 30;
/// Exceptional shifts every this many iterations without deflation (dlahqr's KEXSH).
const EXCEPTIONAL_SHIFT_PERIOD: usize = 10;

impl RealSchur {
    /// The diagonal blocks of T in order.
    pub fn blocks(&self) -> Vec<Block> {
        quasi_blocks(self.t.as_ref())
    }

    /// The eigenvalues in the order of T's diagonal; a pair as (re + i·im, re − i·im).
    pub fn eigenvalues(&self) -> Vec<c64> {
        let mut out = Vec::with_capacity(self.t.nrows());
        for block in self.blocks() {
            let lambda = block_eigenvalue(self.t.as_ref(), block);
            out.push(lambda);
            if block.size == 2 {
                out.push(lambda.conj());
            }
        }
        out
    }

    /// ‖A − Q T Qᵀ‖_F / ‖A‖_F: the backward error of this factorization of `a`.
    pub fn backward_error(&self, a: MatRef<'_, f64>) -> f64 {
        let norm = a.norm_l2();
        if norm == 0.0 {
            return 0.0;
        }
        let residual = a - &self.q * &self.t * self.q.transpose();
        residual.norm_l2() / norm
    }
}

/// The real Schur form of a square real matrix.
pub fn real_schur(a: MatRef<'_, f64>) -> Result<RealSchur, Error> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(Error::InvalidData(
            "a Schur form needs a square matrix".into(),
        ));
    }
    if !a.is_all_finite() {
        return Err(Error::InvalidData(
            "a matrix with non-finite entries has no Schur form".into(),
        ));
    }
    if n == 0 {
        return Ok(RealSchur {
            t: Mat::zeros(0, 0),
            q: Mat::zeros(0, 0),
        });
    }
    let (h, q) = hessenberg_form(a);
    let mut work = Work::from(&h, &q);
    francis_qr(&mut work)?;
    Ok(work.into_schur())
}

/// A = Q H Qᵀ with H upper Hessenberg, by faer's blocked Householder reduction.
fn hessenberg_form(a: MatRef<'_, f64>) -> (Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let mut h = a.to_owned();
    let mut q = Mat::<f64>::identity(n, n);
    if n < 3 {
        return (h, q);
    }
    let par = Par::Seq;
    let block = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
    let mut reflectors = Mat::<f64>::zeros(block, n - 1);
    let scratch = hessenberg::hessenberg_in_place_scratch::<f64>(n, block, par, Default::default())
        .or(
            householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(
                n - 1,
                block,
                n - 1,
            ),
        );
    let mut buffer = MemBuffer::new(scratch);
    let stack = MemStack::new(&mut buffer);
    hessenberg::hessenberg_in_place(
        h.as_mut(),
        reflectors.as_mut(),
        par,
        stack,
        Default::default(),
    );
    householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
        h.as_ref().submatrix(1, 0, n - 1, n - 1),
        reflectors.as_ref(),
        Conj::No,
        q.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
        par,
        stack,
    );
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
    (h, q)
}

/// Column-major copies of T and Q for the element-wise sweeps (cheaper than faer's checked
/// indexing in the innermost loops).
struct Work {
    n: usize,
    t: Vec<f64>,
    q: Vec<f64>,
}

impl Work {
    fn from(t: &Mat<f64>, q: &Mat<f64>) -> Work {
        let n = t.nrows();
        let copy = |m: &Mat<f64>| {
            let mut v = Vec::with_capacity(n * n);
            for j in 0..n {
                v.extend(m.col(j).iter().copied());
            }
            v
        };
        Work {
            n,
            t: copy(t),
            q: copy(q),
        }
    }

    fn into_schur(self) -> RealSchur {
        let n = self.n;
        RealSchur {
            t: Mat::from_fn(n, n, |i, j| self.t[i + j * n]),
            q: Mat::from_fn(n, n, |i, j| self.q[i + j * n]),
        }
    }

    #[inline]
    fn h(&self, i: usize, j: usize) -> f64 {
        self.t[i + j * self.n]
    }

    #[inline]
    fn set(&mut self, i: usize, j: usize, value: f64) {
        self.t[i + j * self.n] = value;
    }

    /// Rows (r, r+1) of T over columns `cols` and columns (r, r+1) of T over rows `rows` and of
    /// Q, by the rotation [[cs, sn], [−sn, cs]] (x' = cs·x + sn·y, y' = cs·y − sn·x).
    fn rotate(&mut self, r: usize, cs: f64, sn: f64, cols: std::ops::Range<usize>, rows: usize) {
        let n = self.n;
        for j in cols {
            let (x, y) = (self.t[r + j * n], self.t[r + 1 + j * n]);
            self.t[r + j * n] = cs * x + sn * y;
            self.t[r + 1 + j * n] = cs * y - sn * x;
        }
        rotate_columns(&mut self.t, n, r, r + 1, 0..rows, cs, sn);
        rotate_columns(&mut self.q, n, r, r + 1, 0..n, cs, sn);
    }

    /// (I − τ v vᵀ) applied from the left to rows r.. r+len of T over columns `cols`.
    fn reflect_rows(&mut self, v: &[f64], tau: f64, r: usize, cols: std::ops::Range<usize>) {
        let n = self.n;
        for j in cols {
            let col = &mut self.t[r + j * n..r + j * n + v.len()];
            let sum: f64 = col.iter().zip(v).map(|(a, b)| a * b).sum();
            for (a, b) in col.iter_mut().zip(v) {
                *a -= tau * sum * b;
            }
        }
    }

    /// (I − τ v vᵀ) applied from the right to columns c.. c+len of T over rows `rows`, and of Q.
    fn reflect_columns(&mut self, v: &[f64], tau: f64, c: usize, rows: std::ops::Range<usize>) {
        reflect_columns(&mut self.t, self.n, v, tau, c, rows);
        reflect_columns(&mut self.q, self.n, v, tau, c, 0..self.n);
    }
}

fn rotate_columns(
    m: &mut [f64],
    n: usize,
    a: usize,
    b: usize,
    rows: std::ops::Range<usize>,
    cs: f64,
    sn: f64,
) {
    for i in rows {
        let (x, y) = (m[i + a * n], m[i + b * n]);
        m[i + a * n] = cs * x + sn * y;
        m[i + b * n] = cs * y - sn * x;
    }
}

fn reflect_columns(
    m: &mut [f64],
    n: usize,
    v: &[f64],
    tau: f64,
    c: usize,
    rows: std::ops::Range<usize>,
) {
    for i in rows {
        let sum: f64 = v
            .iter()
            .enumerate()
            .map(|(k, b)| m[i + (c + k) * n] * b)
            .sum();
        for (k, b) in v.iter().enumerate() {
            m[i + (c + k) * n] -= tau * sum * b;
        }
    }
}

/// Householder reflector (LAPACK dlarfg): (I − τ v vᵀ)[α; x] = [β; 0] with v = [1; x/(α−β)].
/// Returns (β, τ) and overwrites x with v's tail.
fn householder_vector(alpha: f64, x: &mut [f64]) -> (f64, f64) {
    let xnorm = x.iter().fold(0.0f64, |s, v| s.hypot(*v));
    if xnorm == 0.0 {
        return (alpha, 0.0);
    }
    let beta = -alpha.hypot(xnorm).copysign(alpha);
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for v in x.iter_mut() {
        *v *= scale;
    }
    (beta, tau)
}

/// LAPACK dlahqr with full T and Q: implicit double-shift QR on the whole Hessenberg matrix,
/// deflating at negligible subdiagonals (Ahues–Tisseur criterion), each converged 2×2 block
/// standardized by `standardize_block`.
fn francis_qr(w: &mut Work) -> Result<(), Error> {
    let n = w.n;
    let ulp = f64::EPSILON;
    let small = f64::MIN_POSITIVE * (n as f64 / ulp);
    let budget = ITERATIONS_PER_EIGENVALUE * n.max(10);
    let mut stalled = 0usize;
    let mut i = n - 1;
    loop {
        let mut l = 0;
        let mut converged = false;
        for _ in 0..=budget {
            l = deflation_point(w, l, i, ulp, small);
            if l > 0 {
                w.set(l, l - 1, 0.0);
            }
            if l + 1 >= i {
                converged = true;
                break;
            }
            stalled += 1;
            let shifts = shifts(w, l, i, stalled);
            let (m, v) = sweep_start(w, l, i, shifts, ulp);
            double_shift_sweep(w, l, m, i, v);
        }
        if !converged {
            return Err(Error::NoConvergence("real Schur (QR) iteration"));
        }
        if l + 1 == i {
            standardize_block(w, l);
        }
        stalled = 0;
        if l == 0 {
            return Ok(());
        }
        i = l - 1;
    }
}

/// The largest k in (l, i] whose subdiagonal entry is negligible, or l.
fn deflation_point(w: &Work, l: usize, i: usize, ulp: f64, small: f64) -> usize {
    let mut k = i;
    while k > l {
        let sub = w.h(k, k - 1).abs();
        if sub <= small {
            return k;
        }
        let mut tst = w.h(k - 1, k - 1).abs() + w.h(k, k).abs();
        if tst == 0.0 {
            if k >= 2 {
                tst += w.h(k - 1, k - 2).abs();
            }
            if k + 1 < w.n {
                tst += w.h(k + 1, k).abs();
            }
        }
        if sub <= ulp * tst {
            let ab = sub.max(w.h(k - 1, k).abs());
            let ba = sub.min(w.h(k - 1, k).abs());
            let diff = (w.h(k - 1, k - 1) - w.h(k, k)).abs();
            let aa = w.h(k, k).abs().max(diff);
            let bb = w.h(k, k).abs().min(diff);
            let s = aa + ab;
            if ba * (ab / s) <= small.max(ulp * (bb * (aa / s))) {
                return k;
            }
        }
        k -= 1;
    }
    l
}

/// Two shifts (rt1, rt2) as (re, im) pairs: the eigenvalues of the trailing 2×2 (both set to the
/// real one nearer H(i,i) when they are real), or dlahqr's exceptional shifts after a stall.
fn shifts(w: &Work, l: usize, i: usize, stalled: usize) -> [(f64, f64); 2] {
    const DAT1: f64 = 0.75;
    const DAT2: f64 = -0.4375;
    let (h11, h12, h21, h22) = if stalled % (2 * EXCEPTIONAL_SHIFT_PERIOD) == 0 {
        let s = w.h(i, i - 1).abs() + w.h(i - 1, i - 2).abs();
        let d = DAT1 * s + w.h(i, i);
        (d, DAT2 * s, s, d)
    } else if stalled % EXCEPTIONAL_SHIFT_PERIOD == 0 {
        let s = w.h(l + 1, l).abs() + w.h(l + 2, l + 1).abs();
        let d = DAT1 * s + w.h(l, l);
        (d, DAT2 * s, s, d)
    } else {
        (w.h(i - 1, i - 1), w.h(i - 1, i), w.h(i, i - 1), w.h(i, i))
    };
    let s = h11.abs() + h12.abs() + h21.abs() + h22.abs();
    if s == 0.0 {
        return [(0.0, 0.0); 2];
    }
    let (h11, h12, h21, h22) = (h11 / s, h12 / s, h21 / s, h22 / s);
    let tr = 0.5 * (h11 + h22);
    let det = (h11 - tr) * (h22 - tr) - h12 * h21;
    let rtdisc = det.abs().sqrt();
    if det >= 0.0 {
        return [(tr * s, rtdisc * s), (tr * s, -rtdisc * s)];
    }
    let (r1, r2) = (tr + rtdisc, tr - rtdisc);
    let nearer = if (r1 - h22).abs() <= (r2 - h22).abs() {
        r1
    } else {
        r2
    };
    [(nearer * s, 0.0), (nearer * s, 0.0)]
}

/// Where the sweep starts (two consecutive small subdiagonals) and the first column of
/// (H − rt1)(H − rt2) there, scaled.
fn sweep_start(w: &Work, l: usize, i: usize, s: [(f64, f64); 2], ulp: f64) -> (usize, [f64; 3]) {
    let [(rt1r, rt1i), (rt2r, rt2i)] = s;
    let mut m = i - 2;
    loop {
        let h21 = w.h(m + 1, m);
        let scale = (w.h(m, m) - rt2r).abs() + rt2i.abs() + h21.abs();
        let h21s = h21 / scale;
        let mut v = [
            h21s * w.h(m, m + 1) + (w.h(m, m) - rt1r) * ((w.h(m, m) - rt2r) / scale)
                - rt1i * (rt2i / scale),
            h21s * (w.h(m, m) + w.h(m + 1, m + 1) - rt1r - rt2r),
            h21s * w.h(m + 2, m + 1),
        ];
        let size = v[0].abs() + v[1].abs() + v[2].abs();
        if size > 0.0 {
            v.iter_mut().for_each(|x| *x /= size);
        }
        if m == l {
            return (m, v);
        }
        let h00 = w.h(m, m - 1).abs() * (v[1].abs() + v[2].abs());
        let h01 =
            v[0].abs() * (w.h(m - 1, m - 1).abs() + w.h(m, m).abs() + w.h(m + 1, m + 1).abs());
        if h00 <= ulp * h01 {
            return (m, v);
        }
        m -= 1;
    }
}

/// One implicit double-shift sweep chasing the bulge from row m to row i.
fn double_shift_sweep(w: &mut Work, l: usize, m: usize, i: usize, start: [f64; 3]) {
    let n = w.n;
    let mut v = start;
    for k in m..i {
        let nr = 3.min(i - k + 1);
        if k > m {
            for (r, slot) in v.iter_mut().enumerate().take(nr) {
                *slot = w.h(k + r, k - 1);
            }
        }
        let (beta, tau) = householder_vector(v[0], &mut v[1..nr]);
        if k > m {
            w.set(k, k - 1, beta);
            w.set(k + 1, k - 1, 0.0);
            if k + 2 <= i {
                w.set(k + 2, k - 1, 0.0);
            }
        } else if m > l {
            // dlahqr: H(k,k−1)·(1 − τ) rather than −H(k,k−1), robust when v underflows
            let value = w.h(k, k - 1) * (1.0 - tau);
            w.set(k, k - 1, value);
        }
        let reflector = [1.0, v[1], v[2]];
        let reflector = &reflector[..nr];
        w.reflect_rows(reflector, tau, k, k..n);
        w.reflect_columns(reflector, tau, k, 0..(k + 3).min(i) + 1);
    }
}

/// Standardize the converged 2×2 block at rows/columns (r, r+1) and apply its rotation to the
/// rest of T and to Q.
fn standardize_block(w: &mut Work, r: usize) {
    let n = w.n;
    let (a, b, c, d) = (w.h(r, r), w.h(r, r + 1), w.h(r + 1, r), w.h(r + 1, r + 1));
    let std = standard_2x2(a, b, c, d);
    w.set(r, r, std.a);
    w.set(r, r + 1, std.b);
    w.set(r + 1, r, std.c);
    w.set(r + 1, r + 1, std.d);
    let (cs, sn) = (std.cs, std.sn);
    for j in r + 2..n {
        let (x, y) = (w.t[r + j * n], w.t[r + 1 + j * n]);
        w.t[r + j * n] = cs * x + sn * y;
        w.t[r + 1 + j * n] = cs * y - sn * x;
    }
    rotate_columns(&mut w.t, n, r, r + 1, 0..r, cs, sn);
    rotate_columns(&mut w.q, n, r, r + 1, 0..n, cs, sn);
}

/// [[a, b], [c, d]] = G [[A, B], [C, D]] Gᵀ with G = [[cs, −sn], [sn, cs]] and the new block
/// either upper triangular (real eigenvalues) or with A = D and B·C < 0 (LAPACK dlanv2).
struct Standard2x2 {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    cs: f64,
    sn: f64,
}

fn standard_2x2(mut a: f64, mut b: f64, mut c: f64, mut d: f64) -> Standard2x2 {
    const MULTPL: f64 = 4.0;
    let eps = f64::EPSILON;
    let (mut cs, mut sn) = (1.0, 0.0);
    if c == 0.0 {
    } else if b == 0.0 {
        // swap rows and columns
        cs = 0.0;
        sn = 1.0;
        std::mem::swap(&mut a, &mut d);
        b = -c;
        c = 0.0;
    } else if a - d == 0.0 && b.signum() != c.signum() {
    } else {
        let temp = a - d;
        let mut p = 0.5 * temp;
        let bcmax = b.abs().max(c.abs());
        let bcmis = b.abs().min(c.abs()) * b.signum() * c.signum();
        let scale = p.abs().max(bcmax);
        let mut z = p / scale * p + bcmax / scale * bcmis;
        if z >= MULTPL * eps {
            // real eigenvalues: make the block upper triangular
            z = p + (scale.sqrt() * z.sqrt()).copysign(p);
            a = d + z;
            d -= bcmax / z * bcmis;
            let tau = c.hypot(z);
            cs = z / tau;
            sn = c / tau;
            b -= c;
            c = 0.0;
        } else {
            // complex or nearly equal real eigenvalues: make the diagonal entries equal
            let sigma = b + c;
            let tau = sigma.hypot(temp);
            cs = (0.5 * (1.0 + sigma.abs() / tau)).sqrt();
            sn = -(p / (tau * cs)) * sigma.signum();
            let (aa, bb) = (a * cs + b * sn, -a * sn + b * cs);
            let (cc, dd) = (c * cs + d * sn, -c * sn + d * cs);
            a = aa * cs + cc * sn;
            b = bb * cs + dd * sn;
            c = -aa * sn + cc * cs;
            d = -bb * sn + dd * cs;
            let mean = 0.5 * (a + d);
            a = mean;
            d = mean;
            if c != 0.0 {
                if b != 0.0 {
                    if b.signum() == c.signum() {
                        // real eigenvalues after all: reduce to upper triangular
                        let sab = b.abs().sqrt();
                        let sac = c.abs().sqrt();
                        p = (sab * sac).copysign(c);
                        let tau = 1.0 / (b + c).abs().sqrt();
                        a = mean + p;
                        d = mean - p;
                        b -= c;
                        c = 0.0;
                        let (cs1, sn1) = (sab * tau, sac * tau);
                        let t = cs * cs1 - sn * sn1;
                        sn = cs * sn1 + sn * cs1;
                        cs = t;
                    }
                } else {
                    b = -c;
                    c = 0.0;
                    let t = cs;
                    cs = -sn;
                    sn = t;
                }
            }
        }
    }
    Standard2x2 { a, b, c, d, cs, sn }
}

/// The 1×1/2×2 diagonal blocks of a quasi-upper-triangular matrix.
pub fn quasi_blocks(t: MatRef<'_, f64>) -> Vec<Block> {
    let n = t.nrows();
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        let size = if k + 1 < n && t[(k + 1, k)] != 0.0 {
            2
        } else {
            1
        };
        out.push(Block { start: k, size });
        k += size;
    }
    out
}

/// The eigenvalue of a block (the one with Im > 0 for a pair).
pub fn block_eigenvalue(t: MatRef<'_, f64>, block: Block) -> c64 {
    let k = block.start;
    if block.size == 1 {
        return c64::new(t[(k, k)], 0.0);
    }
    let im = t[(k, k + 1)].abs().sqrt() * t[(k + 1, k)].abs().sqrt();
    c64::new(t[(k, k)], im)
}

/// Moves the blocks whose eigenvalue satisfies `select` to the top of T, in their order,
/// updating Q (LAPACK dtrsen's ordering loop over dtrexc/dlaexc swaps). Returns the size of
/// the selected leading part. A swap is refused when it would perturb T by more than
/// 10·ε·‖block‖ (the two eigenvalues are too close to separate): then an error.
pub fn reorder(schur: &mut RealSchur, select: impl Fn(c64) -> bool) -> Result<usize, Error> {
    let mut w = Work::from(&schur.t, &schur.q);
    let mut placed = 0;
    let mut k = 0;
    while k < w.n {
        let block = block_at(&w, k);
        let lambda = block_eigenvalue_work(&w, block);
        if select(lambda) {
            if k != placed {
                move_up(&mut w, k, placed)?;
            }
            placed += block.size;
        }
        k += block.size;
    }
    *schur = w.into_schur();
    Ok(placed)
}

fn block_at(w: &Work, k: usize) -> Block {
    let size = if k + 1 < w.n && w.h(k + 1, k) != 0.0 {
        2
    } else {
        1
    };
    Block { start: k, size }
}

fn block_eigenvalue_work(w: &Work, block: Block) -> c64 {
    let k = block.start;
    if block.size == 1 {
        return c64::new(w.h(k, k), 0.0);
    }
    c64::new(
        w.h(k, k),
        w.h(k, k + 1).abs().sqrt() * w.h(k + 1, k).abs().sqrt(),
    )
}

/// Moves the block starting at `from` up to start at `to` by adjacent swaps. A 2×2 block whose
/// eigenvalues turn out real after a swap splits into two 1×1 blocks, moved one by one.
fn move_up(w: &mut Work, from: usize, to: usize) -> Result<(), Error> {
    let mut here = from;
    let mut size = block_at(w, from).size;
    while here > to {
        let above = if here >= 2 && w.h(here - 1, here - 2) != 0.0 {
            2
        } else {
            1
        };
        swap_blocks(w, here - above, above, size)?;
        here -= above;
        if size == 2 && w.h(here + 1, here) == 0.0 {
            move_up(w, here, to)?;
            move_up(w, here + 1, to + 1)?;
            return Ok(());
        }
        size = block_at(w, here).size;
    }
    Ok(())
}

fn rejected_swap() -> Error {
    Error::NoConvergence("Schur reordering (eigenvalues too close to separate)")
}

/// Swaps the adjacent blocks T11 (n1 × n1 at j1) and T22 (n2 × n2 after it) by an orthogonal
/// similarity (LAPACK dlaexc), then standardizes the 2×2 blocks that moved.
fn swap_blocks(w: &mut Work, j1: usize, n1: usize, n2: usize) -> Result<(), Error> {
    if n1 == 1 && n2 == 1 {
        swap_scalars(w, j1);
        return Ok(());
    }
    swap_with_pair(w, j1, n1, n2)?;
    if n2 == 2 {
        standardize_block(w, j1);
    }
    if n1 == 2 {
        standardize_block(w, j1 + n2);
    }
    Ok(())
}

/// Two 1×1 blocks: one Givens rotation (dlaexc, n1 = n2 = 1).
fn swap_scalars(w: &mut Work, j1: usize) {
    let n = w.n;
    let (t11, t22) = (w.h(j1, j1), w.h(j1 + 1, j1 + 1));
    let (f, g) = (w.h(j1, j1 + 1), t22 - t11);
    let r = f.hypot(g);
    let (cs, sn) = if r == 0.0 { (1.0, 0.0) } else { (f / r, g / r) };
    w.rotate(j1, cs, sn, j1 + 2..n, j1);
    w.set(j1, j1, t22);
    w.set(j1 + 1, j1 + 1, t11);
}

/// A swap involving a 2×2 block: X solving T11 X − X T22 = T12 gives the invariant subspace
/// [−X; I] of T22's eigenvalues; its QR turns it into the leading columns (dlaexc).
fn swap_with_pair(w: &mut Work, j1: usize, n1: usize, n2: usize) -> Result<(), Error> {
    let n = w.n;
    let nd = n1 + n2;
    let mut d = [[0.0f64; 4]; 4];
    for (i, row) in d.iter_mut().enumerate().take(nd) {
        for (j, x) in row.iter_mut().enumerate().take(nd) {
            *x = w.h(j1 + i, j1 + j);
        }
    }
    let dnorm = d.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let thresh = (10.0 * f64::EPSILON * dnorm).max(f64::MIN_POSITIVE / f64::EPSILON);
    let t11 = sub(&d, 0, 0, n1);
    let t22 = sub(&d, n1, n1, n2);
    let mut t12 = [[0.0; 2]; 2];
    for i in 0..n1 {
        for j in 0..n2 {
            t12[i][j] = d[i][n1 + j];
        }
    }
    // T11 X − X T22 = scale·T12
    let (x, scale) = solve_small_sylvester(&t11, n1, &t22, n2, -1.0, &t12);
    let reflectors = swap_reflectors(&x, scale, n1, n2);
    // apply tentatively to the copy and test the part that must vanish
    let mut trial = d;
    for (v, tau, offset) in &reflectors {
        reflect_small(&mut trial, nd, v, *tau, *offset);
    }
    let leak = (0..n2)
        .flat_map(|j| (n2..nd).map(move |i| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(trial[i][j].abs()));
    if leak > thresh {
        return Err(rejected_swap());
    }
    for (v, tau, offset) in &reflectors {
        let start = j1 + offset;
        w.reflect_rows(v, *tau, start, j1..n);
        w.reflect_columns(v, *tau, start, 0..(j1 + nd).min(n));
    }
    for j in 0..n2 {
        for i in n2..nd {
            w.set(j1 + i, j1 + j, 0.0);
        }
    }
    Ok(())
}

fn sub(d: &[[f64; 4]; 4], r: usize, c: usize, size: usize) -> [[f64; 2]; 2] {
    let mut out = [[0.0; 2]; 2];
    for i in 0..size {
        for j in 0..size {
            out[i][j] = d[r + i][c + j];
        }
    }
    out
}

/// The reflectors (vector, τ, row offset inside the swapped window) that map the basis
/// [−X; scale·I] of T22's invariant subspace onto the leading coordinates (dlaexc).
fn swap_reflectors(
    x: &[[f64; 2]; 2],
    scale: f64,
    n1: usize,
    n2: usize,
) -> Vec<(Vec<f64>, f64, usize)> {
    match (n1, n2) {
        (1, 2) => {
            // the row [scale, X11, X12] is reflected onto e3 (a reflector of its reversal)
            let mut u = [scale, x[0][0], x[0][1]];
            let (beta, tau) = householder_vector(u[2], &mut u[..2]);
            let _ = beta;
            // dlarfg(3, u3, u(1:2)) gives v = [u1, u2, 1]
            vec![(vec![u[0], u[1], 1.0], tau, 0)]
        }
        (2, 1) => {
            let mut u = [-x[0][0], -x[1][0], scale];
            let (_, tau) = householder_vector(u[0], &mut u[1..]);
            vec![(vec![1.0, u[1], u[2]], tau, 0)]
        }
        _ => {
            let mut u1 = [-x[0][0], -x[1][0], scale];
            let (_, tau1) = householder_vector(u1[0], &mut u1[1..]);
            let temp = -tau1 * (x[0][1] + u1[1] * x[1][1]);
            let mut u2 = [-temp * u1[1] - x[1][1], -temp * u1[2], scale];
            let (_, tau2) = householder_vector(u2[0], &mut u2[1..]);
            vec![
                (vec![1.0, u1[1], u1[2]], tau1, 0),
                (vec![1.0, u2[1], u2[2]], tau2, 1),
            ]
        }
    }
}

/// H D H on the window copy, H = I − τ v vᵀ acting on rows/columns offset.. offset+3.
fn reflect_small(d: &mut [[f64; 4]; 4], nd: usize, v: &[f64], tau: f64, offset: usize) {
    for j in 0..nd {
        let sum: f64 = (0..v.len()).map(|k| v[k] * d[offset + k][j]).sum();
        for k in 0..v.len() {
            d[offset + k][j] -= tau * sum * v[k];
        }
    }
    for row in d.iter_mut().take(nd) {
        let sum: f64 = (0..v.len()).map(|k| row[offset + k] * v[k]).sum();
        for k in 0..v.len() {
            row[offset + k] -= tau * sum * v[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    fn check_factorization(a: &Mat<f64>, schur: &RealSchur) {
        let n = a.nrows();
        let orthogonality =
            (schur.q.transpose() * &schur.q - Mat::<f64>::identity(n, n)).norm_max();
        assert!(
            orthogonality < 1e-13 * (n as f64).max(1.0),
            "QᵀQ − I: {orthogonality:e}"
        );
        assert!(schur.backward_error(a.as_ref()) < 1e-14 * (n as f64).max(1.0));
        for j in 0..n {
            for i in j + 2..n {
                assert_eq!(schur.t[(i, j)], 0.0, "below the subdiagonal at ({i}, {j})");
            }
        }
        for block in schur.blocks() {
            if block.size == 2 {
                let k = block.start;
                let t = &schur.t;
                assert_eq!(t[(k, k)], t[(k + 1, k + 1)], "standardized diagonal");
                assert!(t[(k, k + 1)] * t[(k + 1, k)] < 0.0, "complex pair");
            }
        }
    }

    fn sorted(mut v: Vec<c64>) -> Vec<c64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// Random matrices of many sizes (complex pairs throughout): Q orthogonal, A = Q T Qᵀ, T
    /// quasi-triangular with standardized blocks, eigenvalues equal to faer's.
    #[test]
    fn schur_form_of_random_matrices() {
        let mut rng = Rng::new(1);
        for n in [1, 2, 3, 4, 5, 8, 13, 40, 90] {
            let a = Mat::from_fn(n, n, |_, _| rng.normal());
            let schur = real_schur(a.as_ref()).unwrap();
            check_factorization(&a, &schur);
            let ours = sorted(schur.eigenvalues());
            let reference =
                sorted(crate::numerics::linalg::eigen::eigenvalues(a.as_ref()).unwrap());
            for (x, y) in ours.iter().zip(&reference) {
                assert!((x - y).norm() < 1e-10 * a.norm_l2(), "n {n}: {x} vs {y}");
            }
        }
    }

    /// Special structure: zero, identity, Jordan blocks, an already triangular matrix, a
    /// rotation (exact ±i), and entries near 1e±150.
    #[test]
    fn schur_form_of_special_matrices() {
        let jordan = Mat::from_fn(5, 5, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
        let rotation = Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-1.0, 0.0]][i][j]);
        let triangular = Mat::from_fn(6, 6, |i, j| if j >= i { (i + 2 * j) as f64 } else { 0.0 });
        let mut rng = Rng::new(2);
        let big = Mat::from_fn(7, 7, |_, _| 1e150 * rng.normal());
        let tiny = Mat::from_fn(7, 7, |_, _| 1e-150 * rng.normal());
        for a in [
            Mat::zeros(4, 4),
            Mat::identity(3, 3),
            jordan,
            rotation,
            triangular,
            big,
            tiny,
        ] {
            let schur = real_schur(a.as_ref()).unwrap();
            check_factorization(&a, &schur);
        }
        let nan = Mat::from_fn(2, 2, |_, _| f64::NAN);
        assert!(real_schur(nan.as_ref()).is_err());
    }

    /// Reordering puts the selected eigenvalues first, keeps Q orthogonal, A = Q T Qᵀ and the
    /// spectrum; selected blocks of both sizes pass unselected blocks of both sizes.
    #[test]
    fn reordering_selects_and_preserves() {
        let mut rng = Rng::new(6);
        for n in [2, 3, 6, 11, 30, 60] {
            let a = Mat::from_fn(n, n, |_, _| rng.normal());
            let mut schur = real_schur(a.as_ref()).unwrap();
            let before = sorted(schur.eigenvalues());
            let count = reorder(&mut schur, |z| z.re < 0.0).unwrap();
            check_factorization(&a, &schur);
            let after = schur.eigenvalues();
            let expected = before.iter().filter(|z| z.re < 0.0).count();
            assert_eq!(count, expected, "n {n}");
            assert!(
                after[..count].iter().all(|z| z.re < 0.0),
                "n {n}: {after:?}"
            );
            assert!(
                after[count..].iter().all(|z| z.re >= 0.0),
                "n {n}: {after:?}"
            );
            for (x, y) in sorted(after).iter().zip(&before) {
                assert!((x - y).norm() < 1e-10 * a.norm_l2(), "n {n}: {x} vs {y}");
            }
            // and back: the other half first
            let count = reorder(&mut schur, |z| z.re >= 0.0).unwrap();
            check_factorization(&a, &schur);
            assert_eq!(count, n - expected);
        }
    }
}
