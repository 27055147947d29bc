//! Partition of the sample points and tangential directions (paper 000 §3.2 eq. 6, paper 002
//! §2.1, paper 001 §III.B for block directions). Conjugate pairs always stay together.

use faer::{c64, Mat, MatRef};

use crate::numerics::linalg::rng::Rng;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partition {
    /// frequencies alternate between the left and the right set
    Alternate,
    /// the lower half of the frequencies is left, the upper half right
    Halves,
}

/// Which tangential directions each sample point contributes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tangential {
    /// block while the block pencil has at most `AUTO_BLOCK_LIMIT` rows and columns, else svd
    Auto,
    /// every row and column of every sample (identity directions)
    Block,
    /// one random complex direction per point
    Random,
    /// one direction per point: the dominant singular vectors of the sampled matrix
    Svd,
}

/// `auto` uses block directions while the real block pencil stays this small.
pub const AUTO_BLOCK_LIMIT: usize = 2000;

/// Indices (into the frequency list) of the left and right sample nodes. A node is a conjugate
/// pair (iω, −iω), or the single real point s = 0 when ω = 0.
pub fn split(n_frequencies: usize, partition: Partition) -> (Vec<usize>, Vec<usize>) {
    match partition {
        Partition::Alternate => (0..n_frequencies).partition(|k| k % 2 == 0),
        Partition::Halves => {
            let half = n_frequencies.div_ceil(2);
            ((0..half).collect(), (half..n_frequencies).collect())
        }
    }
}

/// Real rows (or columns) a set of nodes contributes with `width` directions per point.
pub fn real_size(omegas: &[f64], nodes: &[usize], width: usize) -> usize {
    nodes
        .iter()
        .map(|&k| if omegas[k] == 0.0 { width } else { 2 * width })
        .sum()
}

/// Rows and columns of the real Loewner pencil these directions give (paper 001 §III.B for
/// block directions: n_y rows per left point and n_u columns per right point; one otherwise),
/// known before anything is allocated.
pub fn pencil_size(
    tangential: Tangential,
    omegas: &[f64],
    left: &[usize],
    right: &[usize],
    n_outputs: usize,
    n_inputs: usize,
) -> (usize, usize) {
    let (rows_per_point, cols_per_point) = match tangential {
        Tangential::Block | Tangential::Auto => (n_outputs, n_inputs),
        Tangential::Random | Tangential::Svd => (1, 1),
    };
    (
        real_size(omegas, left, rows_per_point),
        real_size(omegas, right, cols_per_point),
    )
}

/// Resolve `auto` for a data set of this shape.
pub fn resolve(
    tangential: Tangential,
    omegas: &[f64],
    left: &[usize],
    right: &[usize],
    n_outputs: usize,
    n_inputs: usize,
) -> Tangential {
    if tangential != Tangential::Auto {
        return tangential;
    }
    let rows = real_size(omegas, left, n_outputs);
    let cols = real_size(omegas, right, n_inputs);
    if rows.max(cols) <= AUTO_BLOCK_LIMIT {
        Tangential::Block
    } else {
        Tangential::Svd
    }
}

/// Left directions (q × n_y) for the left nodes and right directions (n_u × q) for the right
/// nodes, in node order. `reference[k]` is the matrix the `svd` directions are taken from.
pub struct Directions {
    pub left: Vec<Mat<c64>>,
    pub right: Vec<Mat<c64>>,
}

pub fn directions(
    tangential: Tangential,
    reference: &[Mat<c64>],
    omegas: &[f64],
    left: &[usize],
    right: &[usize],
    seed: u64,
) -> Directions {
    let n_y = reference[0].nrows();
    let n_u = reference[0].ncols();
    let mut rng = Rng::new(seed);
    let pick_left = |position: usize, k: usize, rng: &mut Rng| -> Mat<c64> {
        let real = omegas[k] == 0.0;
        match tangential {
            Tangential::Block | Tangential::Auto => identity(n_y),
            Tangential::Random => random_direction(1, n_y, real, rng),
            Tangential::Svd => singular_directions(reference[k].as_ref(), real, position).0,
        }
    };
    let left_dirs = left
        .iter()
        .enumerate()
        .map(|(position, &k)| pick_left(position, k, &mut rng))
        .collect();
    let right_dirs = right
        .iter()
        .enumerate()
        .map(|(position, &k)| {
            let real = omegas[k] == 0.0;
            match tangential {
                Tangential::Block | Tangential::Auto => identity(n_u),
                Tangential::Random => random_direction(n_u, 1, real, &mut rng),
                Tangential::Svd => singular_directions(reference[k].as_ref(), real, position).1,
            }
        })
        .collect();
    Directions {
        left: left_dirs,
        right: right_dirs,
    }
}

fn identity(n: usize) -> Mat<c64> {
    Mat::from_fn(n, n, |i, j| {
        if i == j {
            c64::new(1.0, 0.0)
        } else {
            c64::new(0.0, 0.0)
        }
    })
}

/// A unit-norm Gaussian direction; real for the real point s = 0 so that its data stays real.
fn random_direction(rows: usize, cols: usize, real: bool, rng: &mut Rng) -> Mat<c64> {
    let mut m = Mat::from_fn(rows, cols, |_, _| {
        let im = if real { 0.0 } else { rng.normal() };
        c64::new(rng.normal(), im)
    });
    normalize(&mut m);
    m
}

/// (ℓ, r) with ℓ = u_j* (1 × n_y) and r = v_j (n_u × 1) for H = U Σ V*, j = position mod
/// min(n_y, n_u): the points of one side take the dominant pair first and the next ones in turn, so that every
/// input and output direction is sampled even where the dominant one barely changes with
/// frequency. Each vector has its largest entry made real and positive (deterministic, and
/// real when H is).
fn singular_directions(h: MatRef<'_, c64>, real: bool, k: usize) -> (Mat<c64>, Mat<c64>) {
    let j = k % h.nrows().min(h.ncols());
    let (u, v) = match h.thin_svd() {
        Ok(svd) => (svd.U().col(j).to_owned(), svd.V().col(j).to_owned()),
        // a failed SVD of one small sample still leaves a valid (if arbitrary) direction
        Err(_) => (
            faer::Col::from_fn(h.nrows(), |i| c64::new((i == 0) as u8 as f64, 0.0)),
            faer::Col::from_fn(h.ncols(), |i| c64::new((i == 0) as u8 as f64, 0.0)),
        ),
    };
    let mut left = Mat::from_fn(1, h.nrows(), |_, j| u[j].conj());
    let mut right = Mat::from_fn(h.ncols(), 1, |i, _| v[i]);
    fix_phase(&mut left, real);
    fix_phase(&mut right, real);
    (left, right)
}

fn fix_phase(m: &mut Mat<c64>, real: bool) {
    let mut best = c64::new(0.0, 0.0);
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if m[(i, j)].norm() > best.norm() {
                best = m[(i, j)];
            }
        }
    }
    if best.norm() == 0.0 {
        return;
    }
    let phase = best.conj() / best.norm();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let z = m[(i, j)] * phase;
            m[(i, j)] = if real { c64::new(z.re, 0.0) } else { z };
        }
    }
    normalize(m);
}

fn normalize(m: &mut Mat<c64>) {
    let norm = m.norm_l2();
    if norm > 0.0 {
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                m[(i, j)] /= norm;
            }
        }
    }
}
