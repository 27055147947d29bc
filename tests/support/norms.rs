//! System norms of returned state-space bodies, computed here and independently of the
//! engine's Gramians and grids: the modal form from faer's eigendecomposition, H2 (over all
//! frequencies or a band) in closed form for a diagonal system, Hankel singular values from
//! the modal Gramians, σ_max of a response by faer's SVD.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use serde_json::Value;

use super::matrix;

/// H(s) = Σᵢ cᵢ bᵢᵀ / (s − λᵢ) + D: poles, the rows bᵢᵀ of V⁻¹B and the columns cᵢ of CV.
pub struct Modal {
    pub poles: Vec<c64>,
    pub b: Mat<c64>,
    pub c: Mat<c64>,
    pub d: Mat<f64>,
}

/// The modal form of a state-space body without polynomial part (E⁻¹A diagonalizable).
pub fn modal(ss: &Value) -> Modal {
    let (a, b, c, d) = (
        matrix(&ss["A"]),
        matrix(&ss["B"]),
        matrix(&ss["C"]),
        matrix(&ss["D"]),
    );
    let n = a.len();
    let (p, m) = (c.len(), b.first().map_or(0, Vec::len));
    let mut am = Mat::<f64>::from_fn(n, n, |i, j| a[i][j]);
    let mut bm = Mat::<f64>::from_fn(n, m, |i, j| b[i][j]);
    if !ss["E"].is_null() {
        let e = matrix(&ss["E"]);
        let lu = Mat::<f64>::from_fn(n, n, |i, j| e[i][j]).partial_piv_lu();
        am = lu.solve(&am);
        bm = lu.solve(&bm);
    }
    let evd = am.eigen().expect("eigendecomposition");
    let v = evd.U().to_owned();
    let poles: Vec<c64> = (0..n).map(|i| evd.S().column_vector()[i]).collect();
    let bc = Mat::<c64>::from_fn(n, m, |i, j| c64::new(bm[(i, j)], 0.0));
    let cc = Mat::<c64>::from_fn(p, n, |i, j| c64::new(c[i][j], 0.0));
    Modal {
        poles,
        b: v.partial_piv_lu().solve(&bc),
        c: &cc * &v,
        d: Mat::<f64>::from_fn(p, m, |i, j| d.get(i).map_or(0.0, |r| r[j])),
    }
}

/// The error system G − G_r in modal form (D of both dropped: they cancel or are D's part).
pub fn difference(g: &Modal, r: &Modal) -> Modal {
    let (n, k) = (g.poles.len(), r.poles.len());
    let (p, m) = (g.c.nrows(), g.b.ncols());
    Modal {
        poles: g.poles.iter().chain(&r.poles).copied().collect(),
        b: Mat::from_fn(
            n + k,
            m,
            |i, j| {
                if i < n {
                    g.b[(i, j)]
                } else {
                    r.b[(i - n, j)]
                }
            },
        ),
        c: Mat::from_fn(
            p,
            n + k,
            |i, j| {
                if j < n {
                    g.c[(i, j)]
                } else {
                    -r.c[(i, j - n)]
                }
            },
        ),
        d: Mat::zeros(p, m),
    }
}

/// The strictly proper part's response Σᵢ cᵢ bᵢᵀ / (iω − λᵢ).
pub fn strictly_proper_response(g: &Modal, omega: f64) -> Mat<c64> {
    let (p, m) = (g.c.nrows(), g.b.ncols());
    let s = c64::new(0.0, omega);
    let mut h = Mat::<c64>::zeros(p, m);
    for (k, &l) in g.poles.iter().enumerate() {
        let w = c64::new(1.0, 0.0) / (s - l);
        for i in 0..p {
            let ci = g.c[(i, k)] * w;
            for j in 0..m {
                h[(i, j)] += ci * g.b[(k, j)];
            }
        }
    }
    h
}

pub fn sigma_max(h: &Mat<c64>) -> f64 {
    h.singular_values()
        .expect("singular values")
        .into_iter()
        .fold(0.0, f64::max)
}

/// ‖G_sp‖²_H2 of the strictly proper part, over all frequencies or over ω ∈ ±[lo, hi]:
/// (1/2π)∫‖G(iω)‖²_F dω = Σᵢⱼ (bᵢᵀ b̄ⱼ)(cⱼᴴ cᵢ) Kᵢⱼ with Kᵢⱼ = (1/2π)∫ dω / ((iω − λᵢ)(−iω − λ̄ⱼ)),
/// which is −1/(λᵢ + λ̄ⱼ) over the whole axis (the Lyapunov solution of a diagonal system) and
/// (i/(λᵢ + λ̄ⱼ))·[F]/(2π) with F(ω) = ln(iω − λᵢ) − ln(−iω − λ̄ⱼ) over a band (both
/// logarithms stay off their branch cut for stable poles).
pub fn h2_squared(g: &Modal, band: Option<(f64, f64)>) -> f64 {
    let n = g.poles.len();
    let bb = &g.b * g.b.adjoint(); // (bᵢᵀ b̄ⱼ)
    let cc = g.c.adjoint() * &g.c; // (cᵢᴴ cⱼ)
    let i_unit = c64::new(0.0, 1.0);
    let mut total = c64::new(0.0, 0.0);
    for i in 0..n {
        for j in 0..n {
            let (li, lj) = (g.poles[i], g.poles[j].conj());
            let kernel = match band {
                None => -c64::new(1.0, 0.0) / (li + lj),
                Some((lo, hi)) => {
                    let f = |w: f64| (i_unit * w - li).ln() - (-(i_unit * w) - lj).ln();
                    let span = (f(hi) - f(lo)) + (f(-lo) - f(-hi));
                    i_unit / (li + lj) * span / (2.0 * std::f64::consts::PI)
                }
            };
            total += bb[(i, j)] * cc[(j, i)] * kernel;
        }
    }
    total.re
}

/// Hankel singular values from the modal Gramians: P̃ᵢⱼ = −(B̃B̃ᴴ)ᵢⱼ/(λᵢ + λ̄ⱼ),
/// Q̃ᵢⱼ = −(C̃ᴴC̃)ᵢⱼ/(λ̄ᵢ + λⱼ), σ = √eig(P̃Q̃), decreasing.
pub fn hankel_singular_values(g: &Modal) -> Vec<f64> {
    let n = g.poles.len();
    let bb = &g.b * g.b.adjoint();
    let cc = g.c.adjoint() * &g.c;
    let p = Mat::<c64>::from_fn(n, n, |i, j| -bb[(i, j)] / (g.poles[i] + g.poles[j].conj()));
    let q = Mat::<c64>::from_fn(n, n, |i, j| -cc[(i, j)] / (g.poles[i].conj() + g.poles[j]));
    let mut s: Vec<f64> = (&p * &q)
        .eigenvalues()
        .expect("eigenvalues")
        .into_iter()
        .map(|z| z.re.max(0.0).sqrt())
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// A frequency grid for H∞ estimates: 0, the imaginary part of every pole of every model
/// (where a lightly damped mode peaks), and 200 log-spaced points over [1e-3, 1e4] · `scale`.
pub fn peak_grid(models: &[&Modal], scale: f64) -> Vec<f64> {
    let mut grid = vec![0.0];
    for m in models {
        grid.extend(m.poles.iter().map(|p| p.im.abs()).filter(|w| *w > 0.0));
    }
    grid.extend((0..200).map(|k| scale * 10f64.powf(-3.0 + 7.0 * f64::from(k) / 199.0)));
    grid
}
