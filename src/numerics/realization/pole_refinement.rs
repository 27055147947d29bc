//! Poles, rank-one residues and polynomial part refined together by Levenberg–Marquardt (Moré
//! 1978; Nielsen's damping, Madsen et al. 2004 §3.1) on wₖ(Ĥ(iωₖ) − Hₖ), poles stable as −e^θ.

use faer::{c64, Mat};

use crate::numerics::linalg::solve::spd_solve_in_place;

use crate::numerics::models::rank_one::{PairState, RankOneModel, RealState};
use crate::numerics::monitor::check_cancelled;
use crate::numerics::{Error, Monitor};

/// Iterations at most: from a least-squares start the refinement converges in tens.
pub const MAX_ITERATIONS: usize = 200;
/// Converged when an accepted step lowers the cost by less than this fraction, twice running:
/// below it the step changes the fit by less than rounding of the residual norm matters.
const RELATIVE_DECREASE: f64 = 1e-9;
/// Damping bounds: below the lower one the step is Gauss–Newton's; above the upper one no
/// step descends and the point is a minimum to working precision.
const MIN_DAMPING: f64 = 1e-12;
const MAX_DAMPING: f64 = 1e16;

/// Weighted sample set the refinement fits: Σₖ wₖ²‖Ĥ(iωₖ) − Hₖ‖²_F.
pub struct WeightedData<'a> {
    pub omegas: &'a [f64],
    pub values: &'a [Mat<c64>],
    pub weights: &'a [f64],
}

impl WeightedData<'_> {
    pub fn cost(&self, model: &RankOneModel) -> f64 {
        residual(model, self).iter().map(|r| r * r).sum()
    }
}

/// Refines `model` in place of its start; returns the refined model (never worse than the
/// start: only steps that lower the cost are taken).
pub fn refine(
    start: RankOneModel,
    data: &WeightedData<'_>,
    max_iterations: usize,
    monitor: &dyn Monitor,
) -> Result<RankOneModel, Error> {
    Ok(refine_path(start, data, max_iterations, &[], monitor)?.0)
}

/// `refine`, also returning the model after each number of iterations in `snapshots` (the
/// final model for those the iteration did not reach, having converged before): points on
/// the path from the start to the least-squares minimum, which a held-out error can choose
/// from (early stopping).
pub fn refine_path(
    start: RankOneModel,
    data: &WeightedData<'_>,
    max_iterations: usize,
    snapshots: &[usize],
    monitor: &dyn Monitor,
) -> Result<(RankOneModel, Vec<RankOneModel>), Error> {
    let mut path: Vec<Option<RankOneModel>> = vec![None; snapshots.len()];
    let mut take_snapshots = |done: usize, model: &RankOneModel| {
        for (slot, _) in path.iter_mut().zip(snapshots).filter(|(_, &n)| n == done) {
            *slot = Some(upper_half_plane(model.clone()));
        }
    };
    take_snapshots(0, &start);
    let layout = Layout::of(&start);
    let mut x = layout.pack(&start);
    let mut model = start;
    let mut r = residual(&model, data);
    let mut cost = dot(&r, &r);
    let mut damping = 1e-3;
    let mut scales = vec![0.0; x.len()];
    let mut small_steps = 0;
    // the damped matrix of every trial step, factored in place (`spd_solve_in_place`)
    let mut work = Mat::<f64>::zeros(x.len(), x.len());
    for done in 1..=max_iterations {
        check_cancelled(monitor)?;
        let (normal, gradient) = entry_normal_equations(&model, &layout, data, &r);
        for (k, s) in scales.iter_mut().enumerate() {
            *s = f64::max(*s, normal[(k, k)]);
        }
        let floor = scales.iter().copied().fold(0.0, f64::max) * f64::EPSILON;
        let scaling = (scales.as_slice(), floor);
        let mut accepted = false;
        let mut growth = 2.0;
        while damping <= MAX_DAMPING {
            if let Some(step) = damped_step(&normal, &gradient, scaling, damping, &mut work) {
                let trial_x: Vec<f64> = x.iter().zip(&step).map(|(a, d)| a + d).collect();
                let trial = layout.unpack(&trial_x, &model);
                let trial_r = residual(&trial, data);
                let trial_cost = dot(&trial_r, &trial_r);
                if trial_cost.is_finite() && trial_cost < cost {
                    let decrease = (cost - trial_cost) / cost.max(f64::MIN_POSITIVE);
                    small_steps = if decrease < RELATIVE_DECREASE {
                        small_steps + 1
                    } else {
                        0
                    };
                    let predicted = predicted_decrease(&step, &gradient, scaling, damping);
                    let gain = (cost - trial_cost) / predicted.max(f64::MIN_POSITIVE);
                    (x, model, r, cost) = (trial_x, trial, trial_r, trial_cost);
                    damping = (damping * nielsen_factor(gain)).max(MIN_DAMPING);
                    accepted = true;
                    break;
                }
            }
            damping *= growth;
            growth *= 2.0;
        }
        if !accepted || small_steps >= 2 || cost == 0.0 {
            break;
        }
        take_snapshots(done, &model);
    }
    let model = upper_half_plane(model);
    let path = path
        .into_iter()
        .map(|m| m.unwrap_or_else(|| model.clone()))
        .collect();
    Ok((model, path))
}

/// Each pair by its pole of positive imaginary part (the parameters let ω change sign; the
/// conjugate pair with conjugate factors is the same model).
fn upper_half_plane(mut model: RankOneModel) -> RankOneModel {
    for p in model.pairs.iter_mut().filter(|p| p.pole.im < 0.0) {
        p.pole = p.pole.conj();
        p.c.iter_mut().for_each(|z| *z = z.conj());
        p.b.iter_mut().for_each(|z| *z = z.conj());
    }
    model
}

/// Aᵀ B on this thread: the problems are small, many run at once (one per held-out fold),
/// and a parallel product of a few hundred columns spends more on threads than on flops.
fn sequential_product(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.ncols(), b.ncols());
    faer::linalg::matmul::matmul(
        out.as_mut(),
        faer::Accum::Replace,
        a.transpose(),
        b.as_ref(),
        1.0,
        faer::Par::Seq,
    );
    out
}

/// JᵀJ and Jᵀr from the entry blocks of J: the rows of entry (i, l) of H depend only on the
/// poles, on c_i and b_l of each state and on that entry of each D_q (`Layout::entry_columns`),
/// so each block's product is taken over those columns alone and added in place. For 3 × 3
/// data with 8 pairs that is 51 of 139 columns per block, 7× fewer flops than the dense product
/// (which a 1 × 1 model, with every column in its one block, still takes).
#[cfg(test)]
fn normal_equations(j: &Mat<f64>, r: &[f64], layout: &Layout) -> (Mat<f64>, Mat<f64>) {
    let n_entries = layout.n_y * layout.n_u;
    let residual = Mat::from_fn(r.len(), 1, |i, _| r[i]);
    if n_entries == 1 {
        return (sequential_product(j, j), sequential_product(j, &residual));
    }
    let p = j.ncols();
    let n_frequencies = j.nrows() / (2 * n_entries);
    let mut normal = Mat::<f64>::zeros(p, p);
    let mut gradient = Mat::<f64>::zeros(p, 1);
    for i in 0..layout.n_y {
        for l in 0..layout.n_u {
            let columns = layout.entry_columns(i, l);
            let rows: Vec<usize> = (0..n_frequencies)
                .flat_map(|k| {
                    let row = ((k * layout.n_y + i) * layout.n_u + l) * 2;
                    [row, row + 1]
                })
                .collect();
            let mut block = Mat::<f64>::zeros(rows.len(), columns.len());
            for (b, &c) in columns.iter().enumerate() {
                let (from, mut to) = (j.col(c), block.col_mut(b));
                for (a, &row) in rows.iter().enumerate() {
                    to[a] = from[row];
                }
            }
            let block_r = Mat::from_fn(rows.len(), 1, |a, _| r[rows[a]]);
            let gram = sequential_product(&block, &block);
            let g = sequential_product(&block, &block_r);
            for (a, &ca) in columns.iter().enumerate() {
                gradient[(ca, 0)] += g[(a, 0)];
                for (b, &cb) in columns.iter().enumerate() {
                    normal[(ca, cb)] += gram[(a, b)];
                }
            }
        }
    }
    (normal, gradient)
}

/// JᵀJ and Jᵀr without forming J. Every column of an entry's block of J is a real
/// combination of at most two vectors over the frequencies that do not depend on the entry
/// (`derivative_basis`): wₖ/(iωₖ − p) and wₖ/(iωₖ − p)² of each real pole, their conjugate sums
/// and differences for a pair, wₖ(iωₖ)^q for the polynomial; the entry only sets the
/// coefficients (products of c_i, b_l and the pole: `entry_terms`). So the Gram matrix of the
/// basis, taken once, gives each entry's block of JᵀJ from a few products per element, and the
/// basis against every entry's residual gives Jᵀr: the same sums as the blocks' products,
/// regrouped. Forming each entry's block and its product instead took as long as the damped
/// solves (measured: 1.22 s against 0.55 s in `{"states": 16}` on the 12-frequency 4 × 4
/// wing, 5 479 iterations, the same iterates).
fn entry_normal_equations(
    model: &RankOneModel,
    layout: &Layout,
    data: &WeightedData<'_>,
    r: &[f64],
) -> (Mat<f64>, Mat<f64>) {
    let (n_y, n_u) = (layout.n_y, layout.n_u);
    let n_entries = n_y * n_u;
    let p = layout.len();
    let basis = derivative_basis(model, layout, data);
    let gram = sequential_product(&basis, &basis);
    // column e = i·n_u + l: the residual rows of entry (i, l), real and imaginary parts
    let residuals = Mat::from_fn(basis.nrows(), n_entries, |row, e| {
        r[((row / 2) * n_entries + e) * 2 + row % 2]
    });
    let projected = sequential_product(&basis, &residuals);
    // which basis vectors a column combines is the same for every entry, only the weights
    // differ: the Gram entries each pair of columns needs, gathered once
    let kinds: Vec<[usize; 2]> = entry_terms(model, layout, 0, 0)
        .iter()
        .map(|t| [t[0].0, t[1].0])
        .collect();
    let n_columns = kinds.len();
    let mut pair_gram = vec![0.0; n_columns * n_columns * 4];
    for (b, kb) in kinds.iter().enumerate() {
        for (a, ka) in kinds.iter().enumerate() {
            let at = (b * n_columns + a) * 4;
            for (t, &pa) in ka.iter().enumerate() {
                for (u, &pb) in kb.iter().enumerate() {
                    pair_gram[at + 2 * t + u] = gram[(pa, pb)];
                }
            }
        }
    }
    let mut normal = Mat::<f64>::zeros(p, p);
    let mut gradient = Mat::<f64>::zeros(p, 1);
    for i in 0..n_y {
        for l in 0..n_u {
            let e = i * n_u + l;
            let columns = layout.entry_columns(i, l);
            let weights: Vec<[f64; 2]> = entry_terms(model, layout, i, l)
                .iter()
                .map(|t| [t[0].1, t[1].1])
                .collect();
            for (&ca, (w, k)) in columns.iter().zip(weights.iter().zip(&kinds)) {
                gradient[(ca, 0)] += w[0] * projected[(k[0], e)] + w[1] * projected[(k[1], e)];
            }
            for (b, (&cb, wb)) in columns.iter().zip(&weights).enumerate() {
                let column = normal.col_as_slice_mut(cb);
                let gathered = &pair_gram[b * n_columns * 4..(b + 1) * n_columns * 4];
                for ((&ca, wa), g) in columns.iter().zip(&weights).zip(gathered.chunks_exact(4)) {
                    column[ca] += wa[0] * (wb[0] * g[0] + wb[1] * g[1])
                        + wa[1] * (wb[0] * g[2] + wb[1] * g[3]);
                }
            }
        }
    }
    (normal, gradient)
}

/// The vectors every column of J combines, real and imaginary parts in alternate rows: per
/// real state f₂ = w/(s − p)² and f = w/(s − p); per pair f + g, i(f − g), f₂ + g₂ and
/// i(f₂ − g₂), with g and g₂ those of the conjugate pole; then w·s^q for each power of the
/// polynomial.
fn derivative_basis(model: &RankOneModel, layout: &Layout, data: &WeightedData<'_>) -> Mat<f64> {
    let count = 2 * layout.n_real + 4 * layout.n_pair + layout.degree + 1;
    let mut basis = Mat::<f64>::zeros(2 * data.omegas.len(), count);
    let i_unit = c64::new(0.0, 1.0);
    for (k, &w) in data.omegas.iter().enumerate() {
        let s = c64::new(0.0, w);
        let weight = data.weights[k];
        let mut put = |col: usize, v: c64| {
            basis[(2 * k, col)] = v.re;
            basis[(2 * k + 1, col)] = v.im;
        };
        for (j, st) in model.reals.iter().enumerate() {
            let f = weight / (s - st.pole);
            put(2 * j, f / (s - st.pole));
            put(2 * j + 1, f);
        }
        let pairs_at = 2 * layout.n_real;
        for (j, pr) in model.pairs.iter().enumerate() {
            let f = weight / (s - pr.pole);
            let g = weight / (s - pr.pole.conj());
            let (f2, g2) = (f / (s - pr.pole), g / (s - pr.pole.conj()));
            let at = pairs_at + 4 * j;
            put(at, f + g);
            put(at + 1, i_unit * (f - g));
            put(at + 2, f2 + g2);
            put(at + 3, i_unit * (f2 - g2));
        }
        let mut power = c64::new(weight, 0.0);
        for q in 0..=layout.degree {
            put(pairs_at + 4 * layout.n_pair + q, power);
            power *= s;
        }
    }
    basis
}

/// A column of J on one entry's rows: Σ coefficient · basis column, over at most two terms.
type Terms = [(usize, f64); 2];

/// The columns of entry (i, l), in `Layout::entry_columns` order, as combinations of the
/// `derivative_basis`. With res = c_i b_l of a pair, f·res + g·conj(res) = Re(res)(f + g) +
/// Im(res)·i(f − g), and the other columns alike.
fn entry_terms(model: &RankOneModel, layout: &Layout, i: usize, l: usize) -> Vec<Terms> {
    let mut terms = Vec::with_capacity(3 * layout.n_real + 6 * layout.n_pair + layout.degree + 1);
    for (j, st) in model.reals.iter().enumerate() {
        let (f2, f) = (2 * j, 2 * j + 1);
        terms.push([(f2, st.c[i] * st.b[l] * st.pole), (f2, 0.0)]);
        terms.push([(f, st.b[l]), (f, 0.0)]);
        terms.push([(f, st.c[i]), (f, 0.0)]);
    }
    for (j, pr) in model.pairs.iter().enumerate() {
        let at = 2 * layout.n_real + 4 * j;
        let (sum, difference, sum2, difference2) = (at, at + 1, at + 2, at + 3);
        let res = pr.c[i] * pr.b[l];
        let (b, c) = (pr.b[l], pr.c[i]);
        let sigma = pr.pole.re;
        terms.push([(sum2, sigma * res.re), (difference2, sigma * res.im)]);
        terms.push([(sum2, -res.im), (difference2, res.re)]);
        terms.push([(sum, b.re), (difference, b.im)]);
        terms.push([(sum, -b.im), (difference, b.re)]);
        terms.push([(sum, c.re), (difference, c.im)]);
        terms.push([(sum, -c.im), (difference, c.re)]);
    }
    let poly_at = 2 * layout.n_real + 4 * layout.n_pair;
    for q in 0..=layout.degree {
        terms.push([(poly_at + q, 1.0), (poly_at + q, 0.0)]);
    }
    terms
}

/// Solves (JᵀJ + μ diag(scales)) δ = −Jᵀr; None when the damped matrix is not positive
/// definite to working precision (more damping will make it so).
fn damped_step(
    normal: &Mat<f64>,
    gradient: &Mat<f64>,
    (scales, floor): (&[f64], f64),
    damping: f64,
    work: &mut Mat<f64>,
) -> Option<Vec<f64>> {
    let n = normal.nrows();
    work.copy_from(normal);
    for (i, s) in scales.iter().enumerate() {
        work[(i, i)] += damping * s.max(floor);
    }
    let mut step = gradient.clone();
    spd_solve_in_place(work.as_mut(), step.as_mut())?;
    let step: Vec<f64> = (0..n).map(|i| -step[(i, 0)]).collect();
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// The decrease of the cost ‖r + Jδ‖² the linear model predicts for the damped step δ:
/// −2gᵀδ − δᵀJᵀJδ = δᵀ(μDδ − g), since (JᵀJ + μD)δ = −g (g = Jᵀr, D = diag(scales)).
fn predicted_decrease(
    step: &[f64],
    gradient: &Mat<f64>,
    (scales, floor): (&[f64], f64),
    damping: f64,
) -> f64 {
    step.iter()
        .zip(scales)
        .enumerate()
        .map(|(i, (d, s))| d * (damping * s.max(floor) * d - gradient[(i, 0)]))
        .sum()
}

/// Nielsen's update of the damping after an accepted step (Madsen, Nielsen & Tingleff 2004,
/// eq. 2.21): by the gain ratio ρ of the actual to the predicted decrease, down to a third
/// when the linear model predicted well (ρ near 1) and hardly at all when it did not, so that
/// the next step is rarely refused; a refused step doubles the growth of the next (the loop).
fn nielsen_factor(gain: f64) -> f64 {
    f64::max(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0).powi(3))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Where each state's parameters sit in the vector: a real state [θ, c, b] with p = −e^θ, a
/// pair [θ, ω, Re c, Im c, Re b, Im b] with λ = −e^θ + iω, then the polynomial part D_q
/// entry by entry. The exponential keeps every pole in the open left half plane.
struct Layout {
    n_y: usize,
    n_u: usize,
    n_real: usize,
    n_pair: usize,
    degree: usize,
    /// `entry_columns` of entry e = i·n_u + l, listed once: every iteration walks them
    columns: Vec<Vec<usize>>,
}

impl Layout {
    fn of(model: &RankOneModel) -> Layout {
        let mut layout = Layout {
            n_y: model.n_outputs(),
            n_u: model.n_inputs(),
            n_real: model.reals.len(),
            n_pair: model.pairs.len(),
            degree: model.degree(),
            columns: Vec::new(),
        };
        layout.columns = (0..layout.n_y)
            .flat_map(|i| (0..layout.n_u).map(move |l| (i, l)))
            .map(|(i, l)| layout.list_columns(i, l))
            .collect();
        layout
    }

    fn entry_columns(&self, i: usize, l: usize) -> &[usize] {
        &self.columns[i * self.n_u + l]
    }

    fn real_size(&self) -> usize {
        1 + self.n_y + self.n_u
    }

    fn pair_size(&self) -> usize {
        2 + 2 * (self.n_y + self.n_u)
    }

    fn pair_start(&self, k: usize) -> usize {
        self.n_real * self.real_size() + k * self.pair_size()
    }

    fn poly_start(&self) -> usize {
        self.pair_start(self.n_pair)
    }

    fn len(&self) -> usize {
        self.poly_start() + (self.degree + 1) * self.n_y * self.n_u
    }

    /// The parameters entry (i, l) of H depends on, increasing: each state's pole, c_i and
    /// b_l, and entry (i, l) of each D_q.
    fn list_columns(&self, i: usize, l: usize) -> Vec<usize> {
        let (n_y, n_u) = (self.n_y, self.n_u);
        let mut columns = Vec::new();
        for m in 0..self.n_real {
            let base = m * self.real_size();
            columns.extend([base, base + 1 + i, base + 1 + n_y + l]);
        }
        for k in 0..self.n_pair {
            let base = self.pair_start(k);
            let cb = base + 2 + 2 * n_y;
            columns.extend([
                base,
                base + 1,
                base + 2 + i,
                base + 2 + n_y + i,
                cb + l,
                cb + n_u + l,
            ]);
        }
        for q in 0..=self.degree {
            columns.push(self.poly_start() + q * n_y * n_u + i * n_u + l);
        }
        columns
    }

    fn pack(&self, m: &RankOneModel) -> Vec<f64> {
        let mut x = Vec::with_capacity(self.len());
        for r in &m.reals {
            x.push((-r.pole).max(f64::MIN_POSITIVE).ln());
            x.extend_from_slice(&r.c);
            x.extend_from_slice(&r.b);
        }
        for p in &m.pairs {
            x.push((-p.pole.re).max(f64::MIN_POSITIVE).ln());
            x.push(p.pole.im);
            x.extend(p.c.iter().map(|z| z.re));
            x.extend(p.c.iter().map(|z| z.im));
            x.extend(p.b.iter().map(|z| z.re));
            x.extend(p.b.iter().map(|z| z.im));
        }
        for d in &m.poly {
            for i in 0..self.n_y {
                for l in 0..self.n_u {
                    x.push(d[(i, l)]);
                }
            }
        }
        x
    }

    fn unpack(&self, x: &[f64], like: &RankOneModel) -> RankOneModel {
        let (n_y, n_u) = (self.n_y, self.n_u);
        let reals = (0..self.n_real)
            .map(|j| {
                let v = &x[j * self.real_size()..(j + 1) * self.real_size()];
                RealState {
                    pole: -v[0].exp(),
                    c: v[1..1 + n_y].to_vec(),
                    b: v[1 + n_y..].to_vec(),
                }
            })
            .collect();
        let complex = |re: &[f64], im: &[f64]| -> Vec<c64> {
            re.iter().zip(im).map(|(a, b)| c64::new(*a, *b)).collect()
        };
        let pairs = (0..self.n_pair)
            .map(|k| {
                let v = &x[self.pair_start(k)..self.pair_start(k) + self.pair_size()];
                let (c, b) = v[2..].split_at(2 * n_y);
                PairState {
                    pole: c64::new(-v[0].exp(), v[1]),
                    c: complex(&c[..n_y], &c[n_y..]),
                    b: complex(&b[..n_u], &b[n_u..]),
                }
            })
            .collect();
        let poly = (0..like.poly.len())
            .map(|q| {
                let start = self.poly_start() + q * n_y * n_u;
                Mat::from_fn(n_y, n_u, |i, l| x[start + i * n_u + l])
            })
            .collect();
        RankOneModel { reals, pairs, poly }
    }
}

/// wₖ(Ĥ − H) entry by entry, real and imaginary parts: index ((k·n_y + i)·n_u + l)·2 + part.
fn residual(model: &RankOneModel, data: &WeightedData<'_>) -> Vec<f64> {
    let (n_y, n_u) = (model.n_outputs(), model.n_inputs());
    let mut r = Vec::with_capacity(2 * data.omegas.len() * n_y * n_u);
    for (k, &w) in data.omegas.iter().enumerate() {
        let h = model.eval(c64::new(0.0, w));
        let weight = data.weights[k];
        for i in 0..n_y {
            for l in 0..n_u {
                let e = (h[(i, l)] - data.values[k][(i, l)]) * weight;
                r.push(e.re);
                r.push(e.im);
            }
        }
    }
    r
}

/// ∂residual/∂parameters, analytically (see `Layout` for the parameters).
#[cfg(test)]
fn jacobian(model: &RankOneModel, layout: &Layout, data: &WeightedData<'_>) -> Mat<f64> {
    let (n_y, n_u) = (layout.n_y, layout.n_u);
    let rows = 2 * data.omegas.len() * n_y * n_u;
    let mut j = Mat::<f64>::zeros(rows, layout.len());
    let put = |j: &mut Mat<f64>, k: usize, i: usize, l: usize, col: usize, v: c64| {
        let row = ((k * n_y + i) * n_u + l) * 2;
        j[(row, col)] = v.re;
        j[(row + 1, col)] = v.im;
    };
    let i_unit = c64::new(0.0, 1.0);
    for (k, &w) in data.omegas.iter().enumerate() {
        let s = c64::new(0.0, w);
        let weight = data.weights[k];
        for (m, r) in model.reals.iter().enumerate() {
            let base = m * layout.real_size();
            let f = weight / (s - r.pole);
            let f2 = f / (s - r.pole);
            for i in 0..n_y {
                for l in 0..n_u {
                    put(&mut j, k, i, l, base, f2 * (r.c[i] * r.b[l] * r.pole));
                    put(&mut j, k, i, l, base + 1 + i, f * r.b[l]);
                    put(&mut j, k, i, l, base + 1 + n_y + l, f * r.c[i]);
                }
            }
        }
        for (m, p) in model.pairs.iter().enumerate() {
            let base = layout.pair_start(m);
            let f = weight / (s - p.pole);
            let g = weight / (s - p.pole.conj());
            let (f2, g2) = (f / (s - p.pole), g / (s - p.pole.conj()));
            for i in 0..n_y {
                for l in 0..n_u {
                    let res = p.c[i] * p.b[l];
                    let d_sigma = f2 * res + g2 * res.conj();
                    put(&mut j, k, i, l, base, d_sigma * p.pole.re);
                    put(
                        &mut j,
                        k,
                        i,
                        l,
                        base + 1,
                        i_unit * (f2 * res - g2 * res.conj()),
                    );
                    let (b, c) = (p.b[l], p.c[i]);
                    put(&mut j, k, i, l, base + 2 + i, f * b + g * b.conj());
                    let im_c = i_unit * (f * b - g * b.conj());
                    put(&mut j, k, i, l, base + 2 + n_y + i, im_c);
                    let cb = base + 2 + 2 * n_y;
                    put(&mut j, k, i, l, cb + l, f * c + g * c.conj());
                    put(
                        &mut j,
                        k,
                        i,
                        l,
                        cb + n_u + l,
                        i_unit * (f * c - g * c.conj()),
                    );
                }
            }
        }
        let mut power = c64::new(weight, 0.0);
        for q in 0..=layout.degree {
            let start = layout.poly_start() + q * n_y * n_u;
            for i in 0..n_y {
                for l in 0..n_u {
                    put(&mut j, k, i, l, start + i * n_u + l, power);
                }
            }
            power *= s;
        }
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::NoMonitor;

    fn example() -> RankOneModel {
        RankOneModel {
            reals: vec![RealState {
                pole: -0.4,
                c: vec![1.0, 0.5],
                b: vec![-1.0, 2.0],
            }],
            pairs: vec![PairState {
                pole: c64::new(-0.05, 1.3),
                c: vec![c64::new(0.3, -0.2), c64::new(1.0, 0.1)],
                b: vec![c64::new(0.5, 0.5), c64::new(-0.2, 0.0)],
            }],
            poly: vec![
                Mat::from_fn(2, 2, |i, l| 1.0 + (i * 2 + l) as f64),
                Mat::from_fn(2, 2, |i, l| 0.1 * (i as f64 - l as f64)),
            ],
        }
    }

    /// Three real states and no pair, 3 × 1, a polynomial of degree 2: every kind of column
    /// `entry_terms` writes, in another shape than `example`'s.
    fn reals_only() -> RankOneModel {
        RankOneModel {
            reals: (0..3)
                .map(|j| RealState {
                    pole: -0.2 - 0.7 * j as f64,
                    c: vec![1.0 - 0.3 * j as f64, 0.4, -0.8 + j as f64],
                    b: vec![0.6 + 0.5 * j as f64],
                })
                .collect(),
            pairs: Vec::new(),
            poly: (0..3)
                .map(|q| Mat::from_fn(3, 1, |i, _| 0.5 - 0.2 * (q + i) as f64))
                .collect(),
        }
    }

    /// The normal equations without J equal the blocks' products and the dense products JᵀJ
    /// and Jᵀr to rounding, and the columns outside an entry's list are zero on its rows.
    #[test]
    fn blockwise_normal_equations_equal_the_dense_products() {
        for model in [example(), reals_only()] {
            normal_equations_of(&model);
        }
    }

    /// Seven frequencies and an n_y × n_u value at each that no model of few states fits.
    fn seven_samples(n_y: usize, n_u: usize) -> (Vec<f64>, Vec<Mat<c64>>) {
        let omegas: Vec<f64> = (0..7).map(|k| 0.3 * k as f64 + 0.1).collect();
        let values = omegas
            .iter()
            .map(|w| Mat::from_fn(n_y, n_u, |i, l| c64::new(w * (i + 1) as f64, l as f64 - w)))
            .collect();
        (omegas, values)
    }

    fn normal_equations_of(model: &RankOneModel) {
        let model = model.clone();
        let (n_y, n_u) = (model.n_outputs(), model.n_inputs());
        let (omegas, values) = seven_samples(n_y, n_u);
        let weights: Vec<f64> = (0..omegas.len()).map(|k| 1.0 + 0.2 * k as f64).collect();
        let data = WeightedData {
            omegas: &omegas,
            values: &values,
            weights: &weights,
        };
        let layout = Layout::of(&model);
        let j = jacobian(&model, &layout, &data);
        let r = residual(&model, &data);
        let (normal, gradient) = normal_equations(&j, &r, &layout);
        let (direct, direct_g) = entry_normal_equations(&model, &layout, &data, &r);
        let dense = sequential_product(&j, &j);
        let dense_g = sequential_product(&j, &Mat::from_fn(r.len(), 1, |i, _| r[i]));
        let scale = dense.norm_max();
        // the same sums regrouped: equal to rounding
        assert!((&direct - &normal).norm_max() <= 1e-13 * scale);
        assert!((&direct_g - &gradient).norm_max() <= 1e-13 * dense_g.norm_max().max(scale));
        assert!((&normal - &dense).norm_max() <= 1e-13 * scale);
        assert!((&gradient - &dense_g).norm_max() <= 1e-13 * dense_g.norm_max().max(scale));
        for i in 0..n_y {
            for l in 0..n_u {
                let columns = layout.entry_columns(i, l);
                for k in 0..omegas.len() {
                    let row = ((k * n_y + i) * n_u + l) * 2;
                    for col in (0..j.ncols()).filter(|c| !columns.contains(c)) {
                        assert_eq!((j[(row, col)], j[(row + 1, col)]), (0.0, 0.0));
                    }
                }
            }
        }
    }

    /// The decrease the damping rule credits a step with is that of the linear model, computed
    /// here from the dense Jacobian: ‖r‖² − ‖r + Jδ‖² for the damped step δ, at small and large
    /// damping; and Nielsen's factor is a third for a gain of one or more, one at one half and
    /// two at zero (eq. 2.21 of Madsen, Nielsen & Tingleff).
    #[test]
    fn predicted_decrease_is_the_linear_models() {
        let model = example();
        let (n_y, n_u) = (model.n_outputs(), model.n_inputs());
        let (omegas, values) = seven_samples(n_y, n_u);
        let weights = vec![1.0; omegas.len()];
        let data = WeightedData {
            omegas: &omegas,
            values: &values,
            weights: &weights,
        };
        let layout = Layout::of(&model);
        let j = jacobian(&model, &layout, &data);
        let r = residual(&model, &data);
        let (normal, gradient) = entry_normal_equations(&model, &layout, &data, &r);
        let scales: Vec<f64> = (0..normal.nrows()).map(|k| normal[(k, k)]).collect();
        let mut work = Mat::zeros(normal.nrows(), normal.ncols());
        for damping in [1e-6, 1e-2, 10.0] {
            let step = damped_step(&normal, &gradient, (&scales, 0.0), damping, &mut work).unwrap();
            let linear: Vec<f64> = (0..r.len())
                .map(|row| r[row] + (0..step.len()).map(|c| j[(row, c)] * step[c]).sum::<f64>())
                .collect();
            let expected = dot(&r, &r) - dot(&linear, &linear);
            let got = predicted_decrease(&step, &gradient, (&scales, 0.0), damping);
            assert!(expected > 0.0);
            assert!(
                (got - expected).abs() <= 1e-9 * dot(&r, &r),
                "{got} vs {expected}"
            );
        }
        assert_eq!(nielsen_factor(1.0), 1.0 / 3.0);
        assert_eq!(nielsen_factor(5.0), 1.0 / 3.0);
        assert_eq!(nielsen_factor(0.5), 1.0);
        assert_eq!(nielsen_factor(0.0), 2.0);
    }

    /// The analytic Jacobian equals central differences of the residual.
    #[test]
    fn jacobian_matches_finite_differences() {
        let model = example();
        let omegas: Vec<f64> = (0..9).map(|k| 0.2 * k as f64).collect();
        let values = vec![Mat::<c64>::zeros(2, 2); omegas.len()];
        let weights: Vec<f64> = (0..omegas.len()).map(|k| 1.0 + 0.1 * k as f64).collect();
        let data = WeightedData {
            omegas: &omegas,
            values: &values,
            weights: &weights,
        };
        let layout = Layout::of(&model);
        let x = layout.pack(&model);
        let j = jacobian(&model, &layout, &data);
        let h = 1e-6;
        for col in 0..x.len() {
            let mut plus = x.clone();
            let mut minus = x.clone();
            plus[col] += h;
            minus[col] -= h;
            let rp = residual(&layout.unpack(&plus, &model), &data);
            let rm = residual(&layout.unpack(&minus, &model), &data);
            for row in 0..rp.len() {
                let fd = (rp[row] - rm[row]) / (2.0 * h);
                assert!(
                    (fd - j[(row, col)]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "column {col}, row {row}: {fd} against {}",
                    j[(row, col)]
                );
            }
        }
    }

    /// The path's points are the refinement stopped after that many iterations: the start at
    /// 0, each snapshot's cost no higher than the one before, and the point after n
    /// iterations the model a refinement limited to n iterations returns.
    #[test]
    fn the_path_is_the_refinement_stopped_early() {
        let truth = example();
        let omegas: Vec<f64> = (0..40).map(|k| 0.02 * 1.12f64.powi(k)).collect();
        let values = truth.response(&omegas);
        let weights = vec![1.0; omegas.len()];
        let data = WeightedData {
            omegas: &omegas,
            values: &values,
            weights: &weights,
        };
        let mut start = truth.clone();
        start.reals[0].pole = -0.5;
        start.pairs[0].pole = c64::new(-0.06, 1.2);
        let snapshots = [0, 1, 2, 4, 8, 16];
        let (last, path) = refine_path(start.clone(), &data, 30, &snapshots, &NoMonitor).unwrap();
        assert_eq!(data.cost(&path[0]), data.cost(&start));
        for pair in path.windows(2) {
            assert!(data.cost(&pair[1]) <= data.cost(&pair[0]));
        }
        assert!(data.cost(&last) <= data.cost(&path[5]));
        for (&n, point) in snapshots.iter().zip(&path) {
            let stopped = refine(start.clone(), &data, n, &NoMonitor).unwrap();
            assert_eq!(
                data.cost(&stopped),
                data.cost(point),
                "after {n} iterations"
            );
        }
        assert!(
            data.cost(&path[1]) < data.cost(&start),
            "the first step descends"
        );
    }

    /// From a perturbed start (poles moved by 5–20 %), the refinement returns to the model
    /// that generated the data, to rounding.
    #[test]
    fn refinement_recovers_the_generating_model() {
        let truth = example();
        let omegas: Vec<f64> = (0..40).map(|k| 0.02 * 1.12f64.powi(k)).collect();
        let values = truth.response(&omegas);
        let weights = vec![1.0; omegas.len()];
        let data = WeightedData {
            omegas: &omegas,
            values: &values,
            weights: &weights,
        };
        let mut start = truth.clone();
        start.reals[0].pole = -0.5;
        start.pairs[0].pole = c64::new(-0.06, 1.2);
        start.pairs[0].c[0] += c64::new(0.1, 0.0);
        let refined = refine(start, &data, MAX_ITERATIONS, &NoMonitor).unwrap();
        assert!(
            data.cost(&refined).sqrt() < 1e-10,
            "{}",
            data.cost(&refined)
        );
        assert!((refined.reals[0].pole + 0.4).abs() < 1e-9);
        assert!((refined.pairs[0].pole - c64::new(-0.05, 1.3)).norm() < 1e-9);
    }
}
