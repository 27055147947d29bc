//! Tangential Loewner realization: paper 000 §3.2 (eqs. 6–7), paper 001 §III.B (eqs. 21–32),
//! paper 002 §2.1 (eqs. 3–7), with conjugate augmentation and the unitary realness transform
//! (Ionita 2013) so that the pencil and the descriptor realization (E, A, B, C) are real.

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::svd::{dominant_left_subspace, RankRule};
use crate::numerics::models::state_space::Descriptor;
use crate::numerics::monitor::check_cancelled;
use crate::numerics::{Error, Monitor};

/// The real Loewner quadruple: 𝕃, 𝕃σ (m × n), V (m × n_u), W (n_y × n).
pub struct LoewnerPencil {
    pub l: Mat<f64>,
    pub ls: Mat<f64>,
    pub v: Mat<f64>,
    pub w: Mat<f64>,
}

/// One side of the data: the nodes' frequencies ω (sample points ±iω), their sampled matrices
/// and their tangential directions.
pub struct Side<'a> {
    pub omegas: Vec<f64>,
    pub values: Vec<&'a Mat<c64>>,
    pub directions: &'a [Mat<c64>],
}

/// Builds the real Loewner pencil of the left nodes (μ) against the right nodes (λ).
///
/// For a left pair (iμ, −iμ) with directions (ℓ, ℓ̄) and a right pair (iλ, −iλ) with (r, r̄),
/// the complex 2 × 2 block [[a, b], [b̄, ā]] with a = 𝕃(iμ, iλ), b = 𝕃(iμ, −iλ) becomes, after
/// the transform J = [[1, −i], [1, i]]/√2 on both sides, [[Re(a+b), Im(a−b)], [−Im(a+b), Re(a−b)]].
pub fn build_pencil(
    left: &Side<'_>,
    right: &Side<'_>,
    monitor: &dyn Monitor,
) -> Result<LoewnerPencil, Error> {
    let left_data = tangential_rows(left);
    let right_data = tangential_columns(right);
    let n_y = right.values[0].nrows();
    let n_u = left.values[0].ncols();

    // the four products of the Loewner numerators, computed as single GEMMs
    let p1 = &left_data.v * &right_data.r;
    let p2 = &left_data.l * &right_data.w;
    let p3 = &left_data.v * right_data.r.conjugate();
    let p4 = &left_data.l * right_data.w.conjugate();

    let row_layout = layout(&left.omegas, &left_data.offsets);
    let col_layout = layout(&right.omegas, &right_data.offsets);
    let m = row_layout.real_size;
    let n = col_layout.real_size;
    let mut l = Mat::<f64>::zeros(m, n);
    let mut ls = Mat::<f64>::zeros(m, n);

    for (i, &mu) in left.omegas.iter().enumerate() {
        check_cancelled(monitor)?;
        for (j, &lambda) in right.omegas.iter().enumerate() {
            let block = BlockIndex {
                rows: left_data.offsets[i]..left_data.offsets[i + 1],
                cols: right_data.offsets[j]..right_data.offsets[j + 1],
                real_row: row_layout.starts[i],
                real_col: col_layout.starts[j],
                left_pair: mu != 0.0,
                right_pair: lambda != 0.0,
            };
            let s_mu = c64::new(0.0, mu);
            let s_la = c64::new(0.0, lambda);
            fill_block(&mut l, &block, |r, c| {
                let a = (p1[(r, c)] - p2[(r, c)]) / (s_mu - s_la);
                let b = (p3[(r, c)] - p4[(r, c)]) / (s_mu + s_la);
                (a, b)
            });
            fill_block(&mut ls, &block, |r, c| {
                let a = (s_mu * p1[(r, c)] - s_la * p2[(r, c)]) / (s_mu - s_la);
                let b = (s_mu * p3[(r, c)] + s_la * p4[(r, c)]) / (s_mu + s_la);
                (a, b)
            });
        }
    }

    let v = real_rows(
        &left_data.v,
        &left.omegas,
        &left_data.offsets,
        &row_layout,
        n_u,
    );
    let w = real_columns(
        &right_data.w,
        &right.omegas,
        &right_data.offsets,
        &col_layout,
        n_y,
    );
    Ok(LoewnerPencil { l, ls, v, w })
}

/// Left tangential data stacked by node: ℓᵢ (Q × n_y) and vᵢ = ℓᵢ H(iμᵢ) (Q × n_u).
struct LeftData {
    l: Mat<c64>,
    v: Mat<c64>,
    offsets: Vec<usize>,
}

/// Right tangential data stacked by node: rⱼ (n_u × Q) and wⱼ = H(iλⱼ) rⱼ (n_y × Q).
struct RightData {
    r: Mat<c64>,
    w: Mat<c64>,
    offsets: Vec<usize>,
}

fn offsets_of(directions: &[Mat<c64>], size: impl Fn(&Mat<c64>) -> usize) -> Vec<usize> {
    let mut offsets = vec![0];
    for d in directions {
        offsets.push(offsets.last().copied().unwrap_or(0) + size(d));
    }
    offsets
}

fn tangential_rows(side: &Side<'_>) -> LeftData {
    let offsets = offsets_of(side.directions, |d| d.nrows());
    let total = offsets.last().copied().unwrap_or(0);
    let n_y = side.values[0].nrows();
    let n_u = side.values[0].ncols();
    let mut l = Mat::<c64>::zeros(total, n_y);
    let mut v = Mat::<c64>::zeros(total, n_u);
    for (k, dir) in side.directions.iter().enumerate() {
        let data = dir * side.values[k];
        let start = offsets[k];
        l.submatrix_mut(start, 0, dir.nrows(), n_y).copy_from(dir);
        v.submatrix_mut(start, 0, dir.nrows(), n_u).copy_from(&data);
    }
    LeftData { l, v, offsets }
}

fn tangential_columns(side: &Side<'_>) -> RightData {
    let offsets = offsets_of(side.directions, |d| d.ncols());
    let total = offsets.last().copied().unwrap_or(0);
    let n_y = side.values[0].nrows();
    let n_u = side.values[0].ncols();
    let mut r = Mat::<c64>::zeros(n_u, total);
    let mut w = Mat::<c64>::zeros(n_y, total);
    for (k, dir) in side.directions.iter().enumerate() {
        let data = side.values[k] * dir;
        let start = offsets[k];
        r.submatrix_mut(0, start, n_u, dir.ncols()).copy_from(dir);
        w.submatrix_mut(0, start, n_y, dir.ncols()).copy_from(&data);
    }
    RightData { r, w, offsets }
}

/// Where each node's real rows (or columns) start: a pair takes twice its directions.
struct Layout {
    starts: Vec<usize>,
    real_size: usize,
}

fn layout(omegas: &[f64], offsets: &[usize]) -> Layout {
    let mut starts = Vec::with_capacity(omegas.len());
    let mut next = 0;
    for (k, &omega) in omegas.iter().enumerate() {
        starts.push(next);
        let width = offsets[k + 1] - offsets[k];
        next += if omega == 0.0 { width } else { 2 * width };
    }
    Layout {
        starts,
        real_size: next,
    }
}

struct BlockIndex {
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    real_row: usize,
    real_col: usize,
    left_pair: bool,
    right_pair: bool,
}

/// Writes the real form of one node-by-node block, given (a, b) for each complex entry.
fn fill_block(
    target: &mut Mat<f64>,
    block: &BlockIndex,
    entry: impl Fn(usize, usize) -> (c64, c64),
) {
    let q_l = block.rows.len();
    let q_r = block.cols.len();
    let sqrt2 = std::f64::consts::SQRT_2;
    for (ri, r) in block.rows.clone().enumerate() {
        for (ci, c) in block.cols.clone().enumerate() {
            let (a, b) = entry(r, c);
            let (row, col) = (block.real_row + ri, block.real_col + ci);
            match (block.left_pair, block.right_pair) {
                (true, true) => {
                    let (sum, diff) = (a + b, a - b);
                    target[(row, col)] = sum.re;
                    target[(row, col + q_r)] = diff.im;
                    target[(row + q_l, col)] = -sum.im;
                    target[(row + q_l, col + q_r)] = diff.re;
                }
                (false, true) => {
                    target[(row, col)] = sqrt2 * a.re;
                    target[(row, col + q_r)] = sqrt2 * a.im;
                }
                (true, false) => {
                    target[(row, col)] = sqrt2 * a.re;
                    target[(row + q_l, col)] = -sqrt2 * a.im;
                }
                (false, false) => target[(row, col)] = a.re,
            }
        }
    }
}

/// Real left data: a pair's rows v become √2·[Re v; −Im v].
fn real_rows(
    v: &Mat<c64>,
    omegas: &[f64],
    offsets: &[usize],
    layout: &Layout,
    n_u: usize,
) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(layout.real_size, n_u);
    let sqrt2 = std::f64::consts::SQRT_2;
    for (k, &omega) in omegas.iter().enumerate() {
        let q = offsets[k + 1] - offsets[k];
        for r in 0..q {
            for j in 0..n_u {
                let z = v[(offsets[k] + r, j)];
                let row = layout.starts[k] + r;
                if omega == 0.0 {
                    out[(row, j)] = z.re;
                } else {
                    out[(row, j)] = sqrt2 * z.re;
                    out[(row + q, j)] = -sqrt2 * z.im;
                }
            }
        }
    }
    out
}

/// Real right data: a pair's columns w become √2·[Re w, Im w].
fn real_columns(
    w: &Mat<c64>,
    omegas: &[f64],
    offsets: &[usize],
    layout: &Layout,
    n_y: usize,
) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(n_y, layout.real_size);
    let sqrt2 = std::f64::consts::SQRT_2;
    for (k, &omega) in omegas.iter().enumerate() {
        let q = offsets[k + 1] - offsets[k];
        for c in 0..q {
            for i in 0..n_y {
                let z = w[(i, offsets[k] + c)];
                let col = layout.starts[k] + c;
                if omega == 0.0 {
                    out[(i, col)] = z.re;
                } else {
                    out[(i, col)] = sqrt2 * z.re;
                    out[(i, col + q)] = sqrt2 * z.im;
                }
            }
        }
    }
    out
}

/// Projection bases of paper 001 eqs. (26)–(27): Y from [𝕃 𝕃σ], X from [𝕃; 𝕃σ].
pub struct Bases {
    pub y: Mat<f64>,
    pub x: Mat<f64>,
    /// normalized singular values σᵢ/σ₁ of [𝕃 𝕃σ]
    pub singular_values: Vec<f64>,
}

/// Y and X of one rank r for both sides, so that the projected pencil is square: r is chosen
/// by the rule on [𝕃 𝕃σ] (paper 001 eq. 26) and capped by both sides' dimensions, and X takes
/// the r leading right directions.
pub fn projection_bases(
    horizontal: MatRef<'_, f64>,
    vertical_transposed: MatRef<'_, f64>,
    rule: RankRule,
    seed: u64,
    monitor: &dyn Monitor,
) -> Result<Bases, Error> {
    let cap = horizontal.nrows().min(vertical_transposed.nrows());
    if let Some(order) = rule.order {
        if order > cap {
            return Err(order_too_large(cap));
        }
    }
    let left = dominant_left_subspace(horizontal, rule, seed, monitor)?;
    let rank = left.basis.ncols().min(cap);
    let first = left.sigmas.first().copied().unwrap_or(0.0);
    if rank == 0 || first.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::ZeroRank);
    }
    if let Some(order) = rule.order {
        let supported = numerical_rank(&left.sigmas, horizontal.nrows().max(horizontal.ncols()));
        if supported < order {
            return Err(order_above_rank(supported, order));
        }
    }
    let fixed = RankRule {
        order: Some(rank),
        tolerance: rule.tolerance,
    };
    let right = dominant_left_subspace(vertical_transposed, fixed, seed ^ 0x5151, monitor)?;
    if right.basis.ncols() < rank {
        return Err(Error::NoConvergence("right projection basis"));
    }
    Ok(Bases {
        y: left.basis.subcols(0, rank).to_owned(),
        x: right.basis.subcols(0, rank).to_owned(),
        singular_values: left.sigmas.iter().map(|s| s / first).collect(),
    })
}

/// Singular values above the rounding level of a pencil with `size` rows or columns (its
/// entries are computed to about ε relative to its norm, so smaller values are not data).
fn numerical_rank(sigmas: &[f64], size: usize) -> usize {
    let first = sigmas.first().copied().unwrap_or(0.0);
    let level = size as f64 * f64::EPSILON;
    sigmas.iter().take_while(|&&s| s > level * first).count()
}

/// Directions past the numerical rank are rounding: the projected pencil would be singular
/// (det(sE − A) ≡ 0) and its "model" noise.
fn order_above_rank(supported: usize, order: usize) -> Error {
    Error::option(
        "order",
        format!(
            "the data determine an order of at most {supported}: the Loewner pencil has \
             numerical rank {supported}, so {order} states would be rounding noise"
        ),
    )
}

/// The error for an order above the largest one the pencil supports.
pub fn order_too_large(largest: usize) -> Error {
    Error::option(
        "order",
        format!(
            "the data support an order of at most {largest} with these tangential directions \
             and partition (the size of the smaller side of the Loewner pencil)"
        ),
    )
}

impl LoewnerPencil {
    pub fn horizontal(&self) -> Mat<f64> {
        concat_columns(&[self.l.as_ref(), self.ls.as_ref()])
    }

    /// [𝕃; 𝕃σ]ᵀ = [𝕃ᵀ 𝕃σᵀ], whose left singular vectors are the right ones of [𝕃; 𝕃σ].
    pub fn vertical_transposed(&self) -> Mat<f64> {
        concat_columns(&[self.l.transpose(), self.ls.transpose()])
    }

    /// Eq. (7): E = −Yᵀ𝕃X, A = −Yᵀ𝕃σX, B = YᵀV, C = WX.
    pub fn project(&self, y: MatRef<'_, f64>, x: MatRef<'_, f64>) -> Descriptor {
        let yt = y.transpose();
        Descriptor {
            e: -(yt * &self.l * x),
            a: -(yt * &self.ls * x),
            b: yt * &self.v,
            c: &self.w * x,
        }
    }
}

pub fn concat_columns(parts: &[MatRef<'_, f64>]) -> Mat<f64> {
    let rows = parts[0].nrows();
    let cols = parts.iter().map(|p| p.ncols()).sum();
    let mut out = Mat::<f64>::zeros(rows, cols);
    let mut start = 0;
    for p in parts {
        out.subcols_mut(start, p.ncols()).copy_from(p);
        start += p.ncols();
    }
    out
}
