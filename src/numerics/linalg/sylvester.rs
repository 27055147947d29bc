//! Sylvester equations A X + X B + C = 0 by Bartels & Stewart (Comm. ACM 15, 1972): real Schur
//! forms of A and B, then block back-substitution over their 1×1/2×2 diagonal blocks (the
//! quasi-triangular step is LAPACK dtrsyl's; the ≤ 2×2 kernels are dlasy2's Kronecker solves).

// the ≤ 4 × 4 kernels index rows and columns as the formulas they transcribe do
#![allow(clippy::needless_range_loop)]

use faer::{Mat, MatRef};

use crate::numerics::linalg::schur::{quasi_blocks, real_schur, Block, RealSchur};
use crate::numerics::Error;

/// X with A X + X B + C = 0 for general square A (m × m) and B (n × n); unique when no
/// eigenvalue of A is the negative of one of B.
pub fn solve_sylvester(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Mat<f64>, Error> {
    check_shapes(a, b, c)?;
    let sa = real_schur(a)?;
    let sb = real_schur(b)?;
    solve_sylvester_with_schur(&sa, &sb, c)
}

/// The same with the Schur forms of A and B already at hand (A = Qa Ta Qaᵀ, B = Qb Tb Qbᵀ):
/// Ta Y + Y Tb + Qaᵀ C Qb = 0 and X = Qa Y Qbᵀ.
pub fn solve_sylvester_with_schur(
    a: &RealSchur,
    b: &RealSchur,
    c: MatRef<'_, f64>,
) -> Result<Mat<f64>, Error> {
    let rhs = a.q.transpose() * c * &b.q;
    let y = solve_quasi_triangular_sylvester(a.t.as_ref(), b.t.as_ref(), rhs.as_ref())?;
    Ok(&a.q * y * b.q.transpose())
}

fn check_shapes(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>) -> Result<(), Error> {
    let square = a.nrows() == a.ncols() && b.nrows() == b.ncols();
    if !square || c.nrows() != a.nrows() || c.ncols() != b.nrows() {
        return Err(Error::InvalidData(format!(
            "Sylvester equation with A {}×{}, B {}×{}, C {}×{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            c.nrows(),
            c.ncols()
        )));
    }
    Ok(())
}

/// X with Ta X + X Tb + C = 0 for quasi-upper-triangular Ta and Tb (as from `real_schur`; any
/// nonzero subdiagonal entry marks a 2×2 block). Columns of X are found left to right (Tb is
/// upper triangular), rows bottom to top (Ta is); each 1×1/2×2 block pair is a Kronecker solve.
pub fn solve_quasi_triangular_sylvester(
    ta: MatRef<'_, f64>,
    tb: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Mat<f64>, Error> {
    let (m, n) = (ta.nrows(), tb.nrows());
    // F holds −C minus what the solved columns contribute: F[:, J] = −C[:, J] − Σ X[:, K] Tb[K, J]
    let mut f = Mat::from_fn(m, n, |i, j| -c[(i, j)]);
    let mut x = Mat::<f64>::zeros(m, n);
    let row_blocks = quasi_blocks(ta);
    for col in quasi_blocks(tb) {
        let tbb = small_block(tb, col);
        solve_column_block(ta, &row_blocks, &tbb, col, &mut f, &mut x)?;
        // the solved columns enter every later column's right-hand side
        for j in col.start + col.size..n {
            for k in col.start..col.start + col.size {
                let coefficient = tb[(k, j)];
                if coefficient != 0.0 {
                    for i in 0..m {
                        f[(i, j)] -= x[(i, k)] * coefficient;
                    }
                }
            }
        }
    }
    if !x.is_all_finite() {
        return Err(Error::NoConvergence(
            "Sylvester solve (A and −B share an eigenvalue)",
        ));
    }
    Ok(x)
}

/// Ta X[:, J] + X[:, J] Tb[J, J] = F[:, J] by block back-substitution over Ta's rows.
fn solve_column_block(
    ta: MatRef<'_, f64>,
    row_blocks: &[Block],
    tbb: &[[f64; 2]; 2],
    col: Block,
    f: &mut Mat<f64>,
    x: &mut Mat<f64>,
) -> Result<(), Error> {
    for &row in row_blocks.iter().rev() {
        let taa = small_block(ta, row);
        let mut rhs = [[0.0; 2]; 2];
        for (i, line) in rhs.iter_mut().enumerate().take(row.size) {
            for (j, value) in line.iter_mut().enumerate().take(col.size) {
                *value = f[(row.start + i, col.start + j)];
            }
        }
        let (block, scale) = solve_small_sylvester(&taa, row.size, tbb, col.size, 1.0, &rhs);
        if scale != 1.0 {
            return Err(Error::NoConvergence("Sylvester solve (overflow)"));
        }
        for i in 0..row.size {
            for j in 0..col.size {
                x[(row.start + i, col.start + j)] = block[i][j];
            }
        }
        // this block row enters the rows above it: F[0..r, J] −= Ta[0..r, R] X[R, J]
        for k in 0..row.size {
            let column = row.start + k;
            for j in 0..col.size {
                let value = block[k][j];
                if value == 0.0 {
                    continue;
                }
                for i in 0..row.start {
                    f[(i, col.start + j)] -= ta[(i, column)] * value;
                }
            }
        }
    }
    Ok(())
}

fn small_block(t: MatRef<'_, f64>, block: Block) -> [[f64; 2]; 2] {
    let mut out = [[0.0; 2]; 2];
    for (i, row) in out.iter_mut().enumerate().take(block.size) {
        for (j, value) in row.iter_mut().enumerate().take(block.size) {
            *value = t[(block.start + i, block.start + j)];
        }
    }
    out
}

/// X (p × q, p, q ≤ 2) with L X + sign·X R = scale·F, by Gaussian elimination with complete
/// pivoting on the Kronecker form (I ⊗ L + sign·Rᵀ ⊗ I) vec X = vec F (LAPACK dlasy2). Pivots
/// below ε·max(|L|, |R|) are raised to that level, so near-singular systems give a large but
/// finite X; `scale` ≤ 1 is lowered only to keep X from overflowing.
pub fn solve_small_sylvester(
    l: &[[f64; 2]; 2],
    p: usize,
    r: &[[f64; 2]; 2],
    q: usize,
    sign: f64,
    f: &[[f64; 2]; 2],
) -> ([[f64; 2]; 2], f64) {
    let size = p * q;
    let mut k = [[0.0f64; 4]; 4];
    let mut rhs = [0.0f64; 4];
    for j in 0..q {
        for i in 0..p {
            let row = i + j * p;
            rhs[row] = f[i][j];
            for m in 0..p {
                k[row][m + j * p] += l[i][m];
            }
            for m in 0..q {
                k[row][i + m * p] += sign * r[m][j];
            }
        }
    }
    let largest = l
        .iter()
        .flatten()
        .chain(r.iter().flatten())
        .fold(0.0f64, |a, b| a.max(b.abs()));
    let floor = (f64::EPSILON * largest).max(f64::MIN_POSITIVE);
    let (solution, scale) = complete_pivoting_solve(&mut k, &mut rhs, size, floor);
    let mut x = [[0.0; 2]; 2];
    for j in 0..q {
        for i in 0..p {
            x[i][j] = solution[i + j * p];
        }
    }
    (x, scale)
}

/// Solves K y = scale·rhs (K of order ≤ 4) by Gaussian elimination with complete pivoting.
fn complete_pivoting_solve(
    k: &mut [[f64; 4]; 4],
    rhs: &mut [f64; 4],
    size: usize,
    floor: f64,
) -> ([f64; 4], f64) {
    let mut columns = [0usize, 1, 2, 3];
    for step in 0..size {
        let (mut pi, mut pj, mut best) = (step, step, -1.0);
        for i in step..size {
            for j in step..size {
                if k[i][j].abs() > best {
                    best = k[i][j].abs();
                    pi = i;
                    pj = j;
                }
            }
        }
        k.swap(step, pi);
        rhs.swap(step, pi);
        if pj != step {
            for row in k.iter_mut() {
                row.swap(step, pj);
            }
            columns.swap(step, pj);
        }
        if k[step][step].abs() < floor {
            k[step][step] = floor;
        }
        for i in step + 1..size {
            let factor = k[i][step] / k[step][step];
            for j in step..size {
                k[i][j] -= factor * k[step][j];
            }
            rhs[i] -= factor * rhs[step];
        }
    }
    // back substitution, scaled down if it would overflow
    let mut scale = 1.0;
    let mut y = [0.0f64; 4];
    for i in (0..size).rev() {
        let mut sum = rhs[i] * scale;
        for j in i + 1..size {
            sum -= k[i][j] * y[j];
        }
        let pivot = k[i][i];
        if sum.abs() > pivot.abs() * f64::MAX / 4.0 {
            let shrink = (pivot.abs() * f64::MAX / 4.0) / sum.abs();
            scale *= shrink;
            for v in y.iter_mut() {
                *v *= shrink;
            }
            sum *= shrink;
        }
        y[i] = sum / pivot;
    }
    let mut out = [0.0f64; 4];
    for (position, &column) in columns.iter().enumerate().take(size) {
        out[column] = y[position];
    }
    (out, scale)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    /// vec(AX + XB) = (I ⊗ A + Bᵀ ⊗ I) vec X: the dense Kronecker solve as the independent answer.
    pub(crate) fn kronecker_sylvester(a: &Mat<f64>, b: &Mat<f64>, c: &Mat<f64>) -> Mat<f64> {
        use faer::linalg::solvers::Solve;
        let (m, n) = (a.nrows(), b.nrows());
        let k = Mat::from_fn(m * n, m * n, |row, col| {
            let (i, j) = (row % m, row / m);
            let (p, q) = (col % m, col / m);
            let mut v = 0.0;
            if q == j {
                v += a[(i, p)];
            }
            if p == i {
                v += b[(q, j)];
            }
            v
        });
        let rhs = Mat::from_fn(m * n, 1, |row, _| -c[(row % m, row / m)]);
        let x = k.partial_piv_lu().solve(rhs);
        Mat::from_fn(m, n, |i, j| x[(i + j * m, 0)])
    }

    fn random(rng: &mut Rng, m: usize, n: usize) -> Mat<f64> {
        Mat::from_fn(m, n, |_, _| rng.normal())
    }

    /// Random A, B (complex eigenvalues, so 2×2 blocks on both sides) shifted apart so the
    /// equation is well posed; the Schur route agrees with the Kronecker solve.
    #[test]
    fn matches_the_kronecker_solve() {
        let mut rng = Rng::new(21);
        for (m, n) in [
            (1, 1),
            (2, 1),
            (1, 2),
            (2, 2),
            (3, 5),
            (7, 4),
            (9, 9),
            (12, 6),
        ] {
            let mut a = random(&mut rng, m, m);
            let mut b = random(&mut rng, n, n);
            for i in 0..m {
                a[(i, i)] += 4.0;
            }
            for i in 0..n {
                b[(i, i)] += 4.0;
            }
            let c = random(&mut rng, m, n);
            let x = solve_sylvester(a.as_ref(), b.as_ref(), c.as_ref()).unwrap();
            let reference = kronecker_sylvester(&a, &b, &c);
            let error = (&x - &reference).norm_max() / reference.norm_max();
            assert!(error < 1e-12, "{m}×{n}: {error:e}");
            let residual = (&a * &x + &x * &b + &c).norm_max();
            assert!(residual < 1e-12 * (a.norm_max() + b.norm_max()) * x.norm_max());
        }
    }

    /// Every p, q ∈ {1, 2} and both signs of the small kernel against the Kronecker solve.
    #[test]
    fn small_kernel_every_shape() {
        let mut rng = Rng::new(5);
        for p in 1..=2 {
            for q in 1..=2 {
                for sign in [1.0, -1.0] {
                    let mut l = [[0.0; 2]; 2];
                    let mut r = [[0.0; 2]; 2];
                    let mut f = [[0.0; 2]; 2];
                    for i in 0..2 {
                        for j in 0..2 {
                            l[i][j] = rng.normal() + if i == j { 3.0 } else { 0.0 };
                            r[i][j] = rng.normal() + if i == j { 3.0 * sign } else { 0.0 };
                            f[i][j] = rng.normal();
                        }
                    }
                    let (x, scale) = solve_small_sylvester(&l, p, &r, q, sign, &f);
                    assert_eq!(scale, 1.0);
                    for i in 0..p {
                        for j in 0..q {
                            let lx: f64 = (0..p).map(|k| l[i][k] * x[k][j]).sum();
                            let xr: f64 = (0..q).map(|k| x[i][k] * r[k][j]).sum();
                            assert!((lx + sign * xr - f[i][j]).abs() < 1e-13, "{p}×{q} {sign}");
                        }
                    }
                }
            }
        }
    }
}
