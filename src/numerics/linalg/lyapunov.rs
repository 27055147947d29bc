//! Continuous Lyapunov equations for stable A by Hammarling's method (IMA J. Numer. Anal. 2,
//! 1982, §§4–6; the real 2×2-block step as in SLICOT SB03OT): the Cholesky factor of the
//! solution straight from the real Schur form, never the (ill-conditioned) Gramian itself.
//!
//! Observability: Aᵀ Y + Y A + Cᵀ C = 0, Y = L Lᵀ. Controllability: A X + X Aᵀ + B Bᵀ = 0,
//! X = Z Zᵀ, the observability problem of Aᵀ = (Q P)(P Tᵀ P)(Q P)ᵀ with P the reversal
//! permutation (P Tᵀ P is again quasi-upper-triangular). Descriptor models with invertible E
//! are reduced to these with E⁻¹A (paper 003 §2: A X Eᵀ + E X Aᵀ + B Bᵀ = 0).

// the ≤ 4 × 4 kernels index rows and columns as the formulas they transcribe do
#![allow(clippy::needless_range_loop)]

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

use crate::numerics::linalg::qr::HouseholderQr;
use crate::numerics::linalg::schur::{block_eigenvalue, quasi_blocks, real_schur, RealSchur};
use crate::numerics::linalg::sylvester::{solve_small_sylvester, solve_sylvester};
use crate::numerics::Error;

/// Z (n × n) with A X + X Aᵀ + B Bᵀ = 0 and X = Z Zᵀ, from the Schur form of a stable A.
pub fn controllability_factor(schur: &RealSchur, b: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    let n = schur.t.nrows();
    // Ŝ = P Tᵀ P, Ĉ = Bᵀ Q P
    let flipped = Mat::from_fn(n, n, |i, j| schur.t[(n - 1 - j, n - 1 - i)]);
    let bq = b.transpose() * &schur.q;
    let c_hat = Mat::from_fn(bq.nrows(), n, |i, j| bq[(i, n - 1 - j)]);
    let r_hat = hammarling(flipped.as_ref(), c_hat.as_ref())?;
    // Z = Q P R̂ᵀ
    let p_r = Mat::from_fn(n, n, |i, j| r_hat[(j, n - 1 - i)]);
    Ok(&schur.q * p_r)
}

/// L (n × n) with Aᵀ Y + Y A + Cᵀ C = 0 and Y = L Lᵀ, from the Schur form of a stable A.
pub fn observability_factor(schur: &RealSchur, c: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    let cq = c * &schur.q;
    let r = hammarling(schur.t.as_ref(), cq.as_ref())?;
    Ok(&schur.q * r.transpose())
}

/// Both factors for the descriptor model (E, A, B, C) with invertible E: X = Z Zᵀ solves
/// A X Eᵀ + E X Aᵀ + B Bᵀ = 0 and Y = L Lᵀ solves Aᵀ Y E + Eᵀ Y A + Cᵀ C = 0.
pub fn generalized_factors(
    e: MatRef<'_, f64>,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<(Mat<f64>, Mat<f64>), Error> {
    let lu = e.partial_piv_lu();
    let e_inv_a = lu.solve(a);
    let e_inv_b = lu.solve(b);
    if !(e_inv_a.is_all_finite() && e_inv_b.is_all_finite()) {
        return Err(Error::InvalidData(
            "E is singular: no generalized Gramians".into(),
        ));
    }
    let schur = real_schur(e_inv_a.as_ref())?;
    let z = controllability_factor(&schur, e_inv_b.as_ref())?;
    // Eᵀ Y E = L̂ L̂ᵀ from the standard problem with E⁻¹A and C, so L = E⁻ᵀ L̂
    let l_hat = observability_factor(&schur, c)?;
    let l = e.transpose().partial_piv_lu().solve(l_hat);
    Ok((z, l))
}

/// X with A X + X Aᵀ + Q = 0 (dense Bartels–Stewart; for symmetric Q of any sign).
pub fn solve_lyapunov(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    solve_sylvester(a, a.transpose(), q)
}

/// R upper triangular with Sᵀ RᵀR + RᵀR S + Cᵀ C = 0 for quasi-upper-triangular stable S.
///
/// Block step (k = 1 or 2 rows): with S = [S11 S12; 0 S22], C's triangular factor
/// [C11 C12; 0 C22] and R = [R11 R12; 0 R22],
///   S11ᵀ R11ᵀR11 + R11ᵀR11 S11 + C11ᵀC11 = 0              (k × k)
///   S22ᵀ Z + Z M = −S12ᵀ R11ᵀ − C12ᵀ Ā, R12 = Zᵀ,          M = R11 S11 R11⁻¹, Ā = C11 R11⁻¹
/// and what remains is the same problem for S22 with C22ᵀC22 + YᵀY, Y = C12 − Ā Zᵀ (since
/// M + Mᵀ = −ĀᵀĀ), whose triangular factor is updated by Givens rotations.
fn hammarling(s: MatRef<'_, f64>, c: MatRef<'_, f64>) -> Result<Mat<f64>, Error> {
    let n = s.nrows();
    let blocks = quasi_blocks(s);
    for &block in &blocks {
        if block_eigenvalue(s, block).re >= 0.0 {
            return Err(Error::InvalidData(
                "Lyapunov equation: the matrix is not stable (an eigenvalue has Re ≥ 0)".into(),
            ));
        }
    }
    let mut work = Hammarling {
        n,
        s: row_major(s),
        g: initial_factor(c, n),
        r: vec![0.0; n * n],
    };
    for &block in &blocks {
        work.step(block.start, block.size);
    }
    let r = Mat::from_fn(n, n, |i, j| work.r[i * n + j]);
    if !r.is_all_finite() {
        return Err(Error::NonFinite("the Cholesky factor of a Gramian"));
    }
    Ok(r)
}

fn row_major(m: MatRef<'_, f64>) -> Vec<f64> {
    let (rows, cols) = (m.nrows(), m.ncols());
    let mut out = vec![0.0; rows * cols];
    for j in 0..cols {
        for i in 0..rows {
            out[i * cols + j] = m[(i, j)];
        }
    }
    out
}

/// The n × n upper triangle G with GᵀG = CᵀC (QR of C, padded with zero rows when C is wide).
fn initial_factor(c: MatRef<'_, f64>, n: usize) -> Vec<f64> {
    let p = c.nrows();
    let tall = Mat::from_fn(p.max(n), n, |i, j| if i < p { c[(i, j)] } else { 0.0 });
    let r = HouseholderQr::new(tall.as_ref()).r();
    row_major(r.as_ref())
}

/// Row-major working copies: S, the current triangular factor G of the right-hand side, and R.
struct Hammarling {
    n: usize,
    s: Vec<f64>,
    g: Vec<f64>,
    r: Vec<f64>,
}

type Small = [[f64; 2]; 2];

impl Hammarling {
    fn step(&mut self, p: usize, k: usize) {
        let n = self.n;
        let rest = p + k;
        let s11 = self.small(&self.s, p, k);
        let c11 = self.small(&self.g, p, k);
        let r11 = small_factor(&s11, &c11, k);
        for i in 0..k {
            for j in 0..k {
                self.r[(p + i) * n + p + j] = r11[i][j];
            }
        }
        if rest == n {
            return;
        }
        if negligible(&r11) {
            // nothing observable in these states (or only at the underflow level, where R11
            // is singular in floating point): R12 = 0 and C12 passes on unchanged
            let y: Vec<Vec<f64>> = (0..k)
                .map(|i| (rest..n).map(|j| self.g[(p + i) * n + j]).collect())
                .collect();
            self.update_factor(rest, &y);
            return;
        }
        let (r11_scaled, r11_scaled_inv, factor) = normalized(&r11, k);
        let a_bar = product(&scaled(&c11, factor), &r11_scaled_inv, k);
        let m = product(&product(&r11_scaled, &s11, k), &r11_scaled_inv, k);
        let z = self.coupling(p, k, &r11, &a_bar, &m);
        let m_len = n - rest;
        for i in 0..k {
            for (jj, zj) in z.iter().enumerate() {
                self.r[(p + i) * n + rest + jj] = zj[i];
            }
        }
        // Y = C12 − Ā Zᵀ
        let y: Vec<Vec<f64>> = (0..k)
            .map(|i| {
                (0..m_len)
                    .map(|jj| {
                        let az: f64 = (0..k).map(|l| a_bar[i][l] * z[jj][l]).sum();
                        self.g[(p + i) * n + rest + jj] - az
                    })
                    .collect()
            })
            .collect();
        self.update_factor(rest, &y);
    }

    fn small(&self, m: &[f64], p: usize, k: usize) -> Small {
        let mut out = [[0.0; 2]; 2];
        for (i, row) in out.iter_mut().enumerate().take(k) {
            for (j, x) in row.iter_mut().enumerate().take(k) {
                *x = m[(p + i) * self.n + p + j];
            }
        }
        out
    }

    /// Z ((n − p − k) × k) with S22ᵀ Z + Z M = −S12ᵀ R11ᵀ − C12ᵀ Ā, forward over S22's blocks
    /// (S22ᵀ is lower quasi-triangular).
    fn coupling(&self, p: usize, k: usize, r11: &Small, a_bar: &Small, m: &Small) -> Vec<[f64; 2]> {
        let n = self.n;
        let rest = p + k;
        let len = n - rest;
        // right-hand side F, row jj ↔ state rest + jj
        let mut f: Vec<[f64; 2]> = (0..len)
            .map(|jj| {
                let col = rest + jj;
                let mut row = [0.0; 2];
                for (j, value) in row.iter_mut().enumerate().take(k) {
                    let sr: f64 = (0..k).map(|l| self.s[(p + l) * n + col] * r11[j][l]).sum();
                    let ca: f64 = (0..k)
                        .map(|l| self.g[(p + l) * n + col] * a_bar[l][j])
                        .sum();
                    *value = -sr - ca;
                }
                row
            })
            .collect();
        let mut z = vec![[0.0; 2]; len];
        let mut i = 0;
        while i < len {
            let state = rest + i;
            let size = if state + 1 < n && self.s[(state + 1) * n + state] != 0.0 {
                2
            } else {
                1
            };
            // (S22ᵀ)_II = (S_II)ᵀ
            let mut l = [[0.0; 2]; 2];
            let mut rhs = [[0.0; 2]; 2];
            for a in 0..size {
                for b in 0..size {
                    l[a][b] = self.s[(state + b) * n + state + a];
                }
                rhs[a][..k].copy_from_slice(&f[i + a][..k]);
            }
            let (x, _) = solve_small_sylvester(&l, size, m, k, 1.0, &rhs);
            for a in 0..size {
                z[i + a][..k].copy_from_slice(&x[a][..k]);
            }
            // later rows: F_r −= Σ_a S[state + a, r] Z_a (row-major S: contiguous in r)
            for a in 0..size {
                let row = &self.s[(state + a) * n..(state + a + 1) * n];
                let za = x[a];
                for (offset, fr) in f.iter_mut().enumerate().skip(i + size) {
                    let coefficient = row[rest + offset];
                    if coefficient != 0.0 {
                        for j in 0..k {
                            fr[j] -= coefficient * za[j];
                        }
                    }
                }
            }
            i += size;
        }
        z
    }

    /// G22 ← triangular factor of [G22; Y] (rows and columns rest..n), by Givens rotations.
    fn update_factor(&mut self, rest: usize, y: &[Vec<f64>]) {
        let n = self.n;
        for row in y {
            let mut row = row.clone();
            for jj in 0..row.len() {
                let j = rest + jj;
                let (g, v) = (self.g[j * n + j], row[jj]);
                if v == 0.0 {
                    continue;
                }
                let r = g.hypot(v);
                let (cs, sn) = (g / r, v / r);
                let line = &mut self.g[j * n + j..(j + 1) * n];
                for (gl, yl) in line.iter_mut().zip(row[jj..].iter_mut()) {
                    let (a, b) = (*gl, *yl);
                    *gl = cs * a + sn * b;
                    *yl = cs * b - sn * a;
                }
            }
        }
    }
}

/// R11 (k × k upper triangular) with S11ᵀ R11ᵀR11 + R11ᵀR11 S11 + C11ᵀC11 = 0.
fn small_factor(s11: &Small, c11: &Small, k: usize) -> Small {
    if k == 1 {
        // 2 s r² + c² = 0
        return [[c11[0][0].abs() / (-2.0 * s11[0][0]).sqrt(), 0.0], [0.0; 2]];
    }
    // scaled by ‖C11‖ so that C11ᵀC11 neither overflows nor underflows
    let size = c11.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    if size == 0.0 {
        return [[0.0; 2]; 2];
    }
    let c = c11.map(|row| row.map(|x| x / size));
    let q = |i: usize, j: usize| c[0][i] * c[0][j] + c[1][i] * c[1][j];
    let (a, b, cc, d) = (s11[0][0], s11[0][1], s11[1][0], s11[1][1]);
    // S = [a b; c d], X = [x y; y z]:  2a x + 2c y = −q11,  b x + (a+d) y + c z = −q12,
    // 2b y + 2d z = −q22
    let mut system = [[0.0f64; 4]; 4];
    system[0][..3].copy_from_slice(&[2.0 * a, 2.0 * cc, 0.0]);
    system[1][..3].copy_from_slice(&[b, a + d, cc]);
    system[2][..3].copy_from_slice(&[0.0, 2.0 * b, 2.0 * d]);
    let rhs = [-q(0, 0), -q(0, 1), -q(1, 1)];
    let xyz = solve3(system, rhs);
    let r00 = xyz[0].max(0.0).sqrt();
    if r00 == 0.0 {
        return [[0.0; 2]; 2];
    }
    let r01 = xyz[1] / r00;
    // X11 is definite for a complex pair with C11 ≠ 0; the floor only guards rounding
    let r11 = (xyz[2] - r01 * r01).max(0.0).sqrt().max(f64::EPSILON * r00);
    [[r00 * size, r01 * size], [0.0, r11 * size]]
}

fn solve3(mut m: [[f64; 4]; 4], mut rhs: [f64; 3]) -> [f64; 3] {
    for step in 0..3 {
        let pivot = (step..3)
            .max_by(|&i, &j| m[i][step].abs().total_cmp(&m[j][step].abs()))
            .unwrap_or(step);
        m.swap(step, pivot);
        rhs.swap(step, pivot);
        for i in step + 1..3 {
            let factor = m[i][step] / m[step][step];
            for j in step..3 {
                m[i][j] -= factor * m[step][j];
            }
            rhs[i] -= factor * rhs[step];
        }
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        let sum: f64 = (i + 1..3).map(|j| m[i][j] * x[j]).sum();
        x[i] = (rhs[i] - sum) / m[i][i];
    }
    x
}

/// R11 = 0, or so small that ε·r₀₀ (the floor small_factor gives r₁₁) underflows: its
/// largest entry at most MIN_POSITIVE/ε ≈ 1e-292. Such a block is singular in floating point;
/// its states' share of the Gramian, (1e-292)², is nothing double precision holds beside the
/// entries of order one that decompose's scaling gives the model.
fn negligible(r11: &Small) -> bool {
    let largest = r11.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    largest <= f64::MIN_POSITIVE / f64::EPSILON
}

/// (R̃, R̃⁻¹, f) with R̃ = f·R11 and f = 2^-e, 2^e about R11's largest entry. R11⁻¹ itself
/// does not fit in floating point once R11's entries fall below about 1e-154: the 2×2
/// inverse's r00·r11 underflows to zero (−r01/0 = ∞, then NaN). The Cholesky factor of a
/// Gramian with fast-decaying values gets there legitimately (entries near 1e-162 by state 819
/// of issue 24's n = 1000 model). M = R11 S11 R11⁻¹ = R̃ S11 R̃⁻¹ and Ā = C11 R11⁻¹ = (f C11) R̃⁻¹
/// are unchanged by the scaling, and a power of two scales exactly: wherever the unscaled
/// inverse fits, both come out bit for bit as before.
fn normalized(r11: &Small, k: usize) -> (Small, Small, f64) {
    let largest = r11.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    // 2^e within the normal range, so that f itself neither overflows nor underflows
    let e = largest.log2().floor().clamp(-1022.0, 1023.0) as i32;
    let factor = 2f64.powi(-e);
    let r = scaled(r11, factor);
    (r, inverse_upper(&r, k), factor)
}

fn scaled(x: &Small, factor: f64) -> Small {
    x.map(|row| row.map(|v| v * factor))
}

fn inverse_upper(r: &Small, k: usize) -> Small {
    if k == 1 {
        return [[1.0 / r[0][0], 0.0], [0.0; 2]];
    }
    let (a, b, d) = (r[0][0], r[0][1], r[1][1]);
    [[1.0 / a, -b / (a * d)], [0.0, 1.0 / d]]
}

fn product(x: &Small, y: &Small, k: usize) -> Small {
    let mut out = [[0.0; 2]; 2];
    for i in 0..k {
        for j in 0..k {
            out[i][j] = (0..k).map(|l| x[i][l] * y[l][j]).sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::linalg::sylvester::tests::kronecker_sylvester;

    /// A stable random matrix with complex eigenvalues: a random matrix shifted left of its
    /// spectral abscissa.
    fn stable(rng: &mut Rng, n: usize) -> Mat<f64> {
        let mut a = Mat::from_fn(n, n, |_, _| rng.normal());
        let shift = 1.0 + a.norm_l2();
        for i in 0..n {
            a[(i, i)] -= shift * 0.5;
        }
        let abscissa = crate::numerics::linalg::eigen::eigenvalues(a.as_ref())
            .unwrap()
            .iter()
            .fold(f64::NEG_INFINITY, |m, z| m.max(z.re));
        if abscissa >= -0.1 {
            for i in 0..n {
                a[(i, i)] -= abscissa + 0.5;
            }
        }
        a
    }

    /// Hammarling's factors against the dense Kronecker solve of both equations, with one,
    /// several and more inputs than states, on matrices with 2×2 blocks.
    #[test]
    fn factors_match_the_kronecker_solve() {
        let mut rng = Rng::new(8);
        for (n, m) in [(1, 1), (2, 1), (3, 2), (6, 1), (9, 3), (12, 15), (16, 2)] {
            let a = stable(&mut rng, n);
            let b = Mat::from_fn(n, m, |_, _| rng.normal());
            let c = Mat::from_fn(m, n, |_, _| rng.normal());
            let schur = real_schur(a.as_ref()).unwrap();
            let z = controllability_factor(&schur, b.as_ref()).unwrap();
            let l = observability_factor(&schur, c.as_ref()).unwrap();
            let x = kronecker_sylvester(&a, &a.transpose().to_owned(), &(&b * b.transpose()));
            let y = kronecker_sylvester(&a.transpose().to_owned(), &a, &(c.transpose() * &c));
            let ex = (&z * z.transpose() - &x).norm_max() / x.norm_max();
            let ey = (&l * l.transpose() - &y).norm_max() / y.norm_max();
            assert!(ex < 1e-11 && ey < 1e-11, "n {n}, m {m}: {ex:e} {ey:e}");
        }
    }

    /// The triangular factor in Schur coordinates really is triangular, and a zero right-hand
    /// side gives a zero factor.
    #[test]
    fn zero_input_gives_zero_factor() {
        let mut rng = Rng::new(3);
        let a = stable(&mut rng, 7);
        let schur = real_schur(a.as_ref()).unwrap();
        let z = controllability_factor(&schur, Mat::<f64>::zeros(7, 2).as_ref()).unwrap();
        assert_eq!(z.norm_max(), 0.0);
    }

    /// A Gramian factor with entries near 1e-170 (the tail of one with fast-decaying values):
    /// R scales with C exactly, where 1/(r₀₀r₁₁) of a 2×2 block used to underflow to ∞ and the
    /// factor came back NaN (issue 24's n = 1000 model, from state 819 on).
    #[test]
    fn tiny_factor_entries_do_not_underflow() {
        let mut rng = Rng::new(23);
        let a = stable(&mut rng, 8);
        let schur = real_schur(a.as_ref()).unwrap();
        assert!(schur.blocks().iter().any(|b| b.size == 2), "a complex pair");
        let c = Mat::from_fn(2, 8, |_, _| rng.normal());
        let l = observability_factor(&schur, c.as_ref()).unwrap();
        let b = c.transpose().to_owned();
        let z = controllability_factor(&schur, b.as_ref()).unwrap();
        for tiny in [1e-170, 1e-280] {
            let l_tiny = observability_factor(&schur, (&c * faer::Scale(tiny)).as_ref()).unwrap();
            let z_tiny = controllability_factor(&schur, (&b * faer::Scale(tiny)).as_ref()).unwrap();
            for (small, reference) in [(&l_tiny, &l), (&z_tiny, &z)] {
                let gap = (small * faer::Scale(1.0 / tiny) - reference).norm_max();
                assert!(gap < 1e-13 * reference.norm_max(), "{tiny:e}: {gap:e}");
            }
        }
    }

    /// A factor whose tail is at the underflow level (states seen only through 1e-300 entries of
    /// C, beside a decoupled block seen normally): finite, that tail zero or negligible, the
    /// leading block the one of the first block alone.
    #[test]
    fn underflowing_tail_is_negligible_not_nan() {
        let pair = |re: f64, im: f64| [[re, im], [-im, re]];
        let (first, second) = (pair(-1.0, 2.0), pair(-0.5, 3.0));
        let t = Mat::from_fn(4, 4, |i, j| match (i < 2, j < 2) {
            (true, true) => first[i][j],
            (false, false) => second[i - 2][j - 2],
            _ => 0.0,
        });
        let schur = RealSchur {
            t,
            q: Mat::identity(4, 4),
        };
        let c = Mat::from_fn(2, 4, |i, j| {
            let x = [[1.0, 0.3, 0.7, -0.2], [0.4, -1.1, 0.5, 0.9]][i][j];
            if j < 2 {
                x
            } else {
                1e-300 * x
            }
        });
        let l = observability_factor(&schur, c.as_ref()).unwrap();
        assert!(l.is_all_finite());
        assert!(l.submatrix(2, 0, 2, 4).norm_max() <= 1e-290, "{l:?}");
        let alone = RealSchur {
            t: schur.t.submatrix(0, 0, 2, 2).to_owned(),
            q: Mat::identity(2, 2),
        };
        let l1 = observability_factor(&alone, c.subcols(0, 2)).unwrap();
        let gap = (l.submatrix(0, 0, 2, 2) - &l1).norm_max();
        assert!(gap < 1e-14 * l1.norm_max(), "{gap:e}");
    }

    /// An unstable matrix is refused.
    #[test]
    fn unstable_is_refused() {
        let a = Mat::from_fn(2, 2, |i, j| [[0.1, 1.0], [-1.0, 0.1]][i][j]);
        let schur = real_schur(a.as_ref()).unwrap();
        assert!(controllability_factor(&schur, Mat::<f64>::identity(2, 2).as_ref()).is_err());
    }

    /// The descriptor form with an invertible E against the dense solve of
    /// A X Eᵀ + E X Aᵀ + BBᵀ = 0, i.e. (E⁻¹A) X + X (E⁻¹A)ᵀ + E⁻¹BBᵀE⁻ᵀ = 0, and of the
    /// observability equation checked by its residual.
    #[test]
    fn generalized_factors_solve_the_descriptor_equations() {
        let mut rng = Rng::new(13);
        let n = 8;
        let a = stable(&mut rng, n);
        let mut e = Mat::from_fn(n, n, |_, _| 0.2 * rng.normal());
        for i in 0..n {
            e[(i, i)] += 1.5;
        }
        // (A, E) stable: use A' = E A so that E⁻¹A' = A
        let a = &e * &a;
        let b = Mat::from_fn(n, 2, |_, _| rng.normal());
        let c = Mat::from_fn(3, n, |_, _| rng.normal());
        let (z, l) = generalized_factors(e.as_ref(), a.as_ref(), b.as_ref(), c.as_ref()).unwrap();
        let x = &z * z.transpose();
        let y = &l * l.transpose();
        let rx = &a * &x * e.transpose() + &e * &x * a.transpose() + &b * b.transpose();
        let ry = a.transpose() * &y * &e + e.transpose() * &y * &a + c.transpose() * &c;
        assert!(
            rx.norm_max() < 1e-11 * (&b * b.transpose()).norm_max(),
            "{}",
            rx.norm_max()
        );
        assert!(
            ry.norm_max() < 1e-11 * (c.transpose() * &c).norm_max(),
            "{}",
            ry.norm_max()
        );
    }
}
