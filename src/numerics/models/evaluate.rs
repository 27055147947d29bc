//! Fast frequency-response evaluation: the modal (pole–residue) form costs O(n·n_y·n_u) per
//! point after one eigendecomposition; a descriptor model falls back to one LU solve per point.

use crate::numerics::models::state_space::matrix_bytes;
use faer::{c64, Mat};

use crate::numerics::linalg::eigen::is_diagonal;
use crate::numerics::linalg::solve::{solve_complex, to_complex};
use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::state_space::{add_polynomial, StateSpace};
use crate::numerics::Error;

/// Above this condition estimate of the eigenvector matrix the modal form would lose digits;
/// the evaluator then solves (sI − A) x = B per point instead.
const MODAL_CONDITION_LIMIT: f64 = 1e8;

pub enum Evaluator {
    Modal(Box<Modal>),
    Direct(Box<StateSpace>),
}

/// H(s) = Σₖ lₖ rₖ / (s − pₖ) + D + D1 s + D2 s², lₖ a column, rₖ a row. The sum is formed
/// with every row of `left` and column of `right` divided by its largest magnitude and the
/// factors applied to the result: a model of data near 1e300 has B and C near 1e150, and a
/// term near a pole would overflow where the response itself does not.
pub struct Modal {
    poles: Vec<c64>,
    left: Mat<c64>,
    right: Mat<c64>,
    row_factors: Vec<f64>,
    column_factors: Vec<f64>,
    d: Mat<f64>,
    d1: Option<Mat<f64>>,
    d2: Option<Mat<f64>>,
}

impl Evaluator {
    /// Bytes of its arrays (for cache bounds).
    pub fn heap_bytes(&self) -> u64 {
        let complex = std::mem::size_of::<c64>();
        match self {
            Evaluator::Direct(ss) => ss.heap_bytes(),
            Evaluator::Modal(m) => {
                let optional = |d: &Option<Mat<f64>>| d.as_ref().map_or(0, matrix_bytes);
                let complex_entries = m.poles.len()
                    + m.left.nrows() * m.left.ncols()
                    + m.right.nrows() * m.right.ncols();
                let factors = m.row_factors.len() + m.column_factors.len();
                (complex_entries * complex + factors * std::mem::size_of::<f64>()) as u64
                    + matrix_bytes(&m.d)
                    + optional(&m.d1)
                    + optional(&m.d2)
            }
        }
    }

    pub fn from_pole_residue(model: &PoleResidue) -> Self {
        let n = model.order();
        let n_y = model.d0.nrows();
        let n_u = model.d0.ncols();
        let mut poles = Vec::with_capacity(n);
        let mut left = Mat::<c64>::zeros(n_y, n);
        let mut right = Mat::<c64>::zeros(n, n_u);
        let mut next = 0;
        let mut push = |pole: c64, c: &dyn Fn(usize) -> c64, b: &dyn Fn(usize) -> c64| {
            poles.push(pole);
            for i in 0..n_y {
                left[(i, next)] = c(i);
            }
            for j in 0..n_u {
                right[(next, j)] = b(j);
            }
            next += 1;
        };
        for t in &model.real_terms {
            for k in 0..t.c.ncols() {
                push(
                    c64::new(t.pole, 0.0),
                    &|i| c64::new(t.c[(i, k)], 0.0),
                    &|j| c64::new(t.b[(k, j)], 0.0),
                );
            }
        }
        for t in &model.pair_terms {
            for k in 0..t.c.ncols() {
                push(t.pole, &|i| t.c[(i, k)], &|j| t.b[(k, j)]);
                push(t.pole.conj(), &|i| t.c[(i, k)].conj(), &|j| {
                    t.b[(k, j)].conj()
                });
            }
        }
        let (left, right, row_factors, column_factors) = balanced(left, right);
        Evaluator::Modal(Box::new(Modal {
            poles,
            left,
            right,
            row_factors,
            column_factors,
            d: model.d0.clone(),
            d1: Some(model.d1.clone()),
            d2: Some(model.d2.clone()),
        }))
    }

    /// Modal form of an ODE-form model when its A is safely diagonalizable, else direct solves.
    pub fn from_state_space(model: &StateSpace) -> Self {
        if model.e.is_none() {
            if let Some(modal) = Modal::diagonalize(model) {
                return Evaluator::Modal(Box::new(modal));
            }
        }
        Evaluator::Direct(Box::new(model.clone()))
    }

    pub fn eval(&self, s: c64) -> Result<Mat<c64>, Error> {
        let h = match self {
            Evaluator::Modal(m) => m.eval(s),
            Evaluator::Direct(ss) => direct_eval(ss, s),
        };
        h.filter(is_finite)
            .ok_or(Error::SingularAt { re: s.re, im: s.im })
    }

    /// H(iω) at every ω.
    pub fn eval_imaginary_axis(&self, omegas: &[f64]) -> Result<Vec<Mat<c64>>, Error> {
        omegas
            .iter()
            .map(|&w| self.eval(c64::new(0.0, w)))
            .collect()
    }
}

impl Modal {
    fn diagonalize(model: &StateSpace) -> Option<Modal> {
        let n = model.order();
        let (poles, c_v, v_inv_b) = if is_diagonal(model.a.as_ref()) {
            // already modal: no O(n³) eigen-decomposition for a large diagonal model
            let poles = (0..n).map(|k| c64::new(model.a[(k, k)], 0.0)).collect();
            (
                poles,
                to_complex(model.c.as_ref()),
                to_complex(model.b.as_ref()),
            )
        } else {
            let eigen = model.a.eigen().ok()?;
            let v = eigen.U().to_owned();
            let identity = Mat::<c64>::from_fn(n, n, |i, j| c64::new((i == j) as u8 as f64, 0.0));
            let v_inv = solve_complex(v.as_ref(), identity.as_ref())?;
            let condition = v.norm_l2() * v_inv.norm_l2();
            if condition.is_nan() || condition >= MODAL_CONDITION_LIMIT {
                return None;
            }
            let poles: Vec<c64> = (0..n).map(|k| eigen.S()[k]).collect();
            (
                poles,
                to_complex(model.c.as_ref()) * &v,
                v_inv * to_complex(model.b.as_ref()),
            )
        };
        let (left, right, row_factors, column_factors) = balanced(c_v, v_inv_b);
        Some(Modal {
            poles,
            left,
            right,
            row_factors,
            column_factors,
            d: model.d.clone(),
            d1: model.d1.clone(),
            d2: model.d2.clone(),
        })
    }

    fn eval(&self, s: c64) -> Option<Mat<c64>> {
        let n_y = self.left.nrows();
        let n_u = self.right.ncols();
        let mut h = Mat::<c64>::zeros(n_y, n_u);
        for (k, &p) in self.poles.iter().enumerate() {
            let gap = s - p;
            if gap.norm() == 0.0 {
                return None;
            }
            let weight = 1.0 / gap;
            for j in 0..n_u {
                let rj = self.right[(k, j)] * weight;
                for i in 0..n_y {
                    h[(i, j)] += self.left[(i, k)] * rj;
                }
            }
        }
        unbalance(&mut h, &self.row_factors, &self.column_factors);
        add_polynomial(&mut h, s, &self.d, self.d1.as_ref(), self.d2.as_ref());
        Some(h)
    }
}

/// Rows of `left` and columns of `right` divided by their largest magnitudes (one where zero),
/// with those factors.
fn balanced(mut left: Mat<c64>, mut right: Mat<c64>) -> (Mat<c64>, Mat<c64>, Vec<f64>, Vec<f64>) {
    let largest = |values: &mut dyn Iterator<Item = f64>| {
        let m = values.fold(0.0f64, f64::max);
        if m > 0.0 && m.is_finite() {
            m
        } else {
            1.0
        }
    };
    let rows: Vec<f64> = (0..left.nrows())
        .map(|i| largest(&mut (0..left.ncols()).map(|k| left[(i, k)].norm())))
        .collect();
    let columns: Vec<f64> = (0..right.ncols())
        .map(|j| largest(&mut (0..right.nrows()).map(|k| right[(k, j)].norm())))
        .collect();
    for k in 0..left.ncols() {
        for (i, f) in rows.iter().enumerate() {
            left[(i, k)] /= *f;
        }
    }
    for (j, f) in columns.iter().enumerate() {
        for k in 0..right.nrows() {
            right[(k, j)] /= *f;
        }
    }
    (left, right, rows, columns)
}

fn unbalance(h: &mut Mat<c64>, rows: &[f64], columns: &[f64]) {
    for (j, cf) in columns.iter().enumerate() {
        for (i, rf) in rows.iter().enumerate() {
            // one factor at a time: their product alone may overflow
            h[(i, j)] = h[(i, j)] * *rf * *cf;
        }
    }
}

/// C (sE − A)⁻¹ B + D + D1 s + D2 s² by one LU factorization.
pub fn direct_eval(model: &StateSpace, s: c64) -> Option<Mat<c64>> {
    let n = model.order();
    let pencil = Mat::<c64>::from_fn(n, n, |i, j| {
        let e = match &model.e {
            Some(e) => e[(i, j)],
            None => (i == j) as u8 as f64,
        };
        s * e - model.a[(i, j)]
    });
    let (c, b, rows, columns) =
        balanced(to_complex(model.c.as_ref()), to_complex(model.b.as_ref()));
    let x = solve_complex(pencil.as_ref(), b.as_ref())?;
    let mut h = c * x;
    unbalance(&mut h, &rows, &columns);
    add_polynomial(&mut h, s, &model.d, model.d1.as_ref(), model.d2.as_ref());
    Some(h)
}

fn is_finite(h: &Mat<c64>) -> bool {
    (0..h.ncols()).all(|j| {
        h.col(j)
            .iter()
            .all(|z| z.re.is_finite() && z.im.is_finite())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;

    /// The modal form of a diagonalizable A and one LU solve per point are two routes to the
    /// same H(s); they must agree to rounding, for a diagonal A (read off, no decomposition)
    /// as for a full one.
    #[test]
    fn modal_and_direct_evaluation_agree() {
        for diagonal in [false, true] {
            modal_and_direct_agree(diagonal);
        }
    }

    fn modal_and_direct_agree(diagonal: bool) {
        let mut rng = Rng::new(11);
        let n = 12;
        let mut a = Mat::from_fn(n, n, |i, j| {
            let x = 0.3 * rng.normal();
            if diagonal && i != j {
                0.0
            } else {
                x
            }
        });
        for i in 0..n {
            a[(i, i)] -= 2.0;
        }
        let ss = StateSpace {
            e: None,
            a,
            b: Mat::from_fn(n, 3, |_, _| rng.normal()),
            c: Mat::from_fn(2, n, |_, _| rng.normal()),
            d: Mat::from_fn(2, 3, |_, _| rng.normal()),
            d1: Some(Mat::from_fn(2, 3, |_, _| rng.normal())),
            d2: None,
        };
        let modal = Evaluator::from_state_space(&ss);
        assert!(matches!(modal, Evaluator::Modal(_)));
        for w in [0.0, 0.3, 1.0, 7.5, 100.0] {
            let s = c64::new(0.0, w);
            let h = modal.eval(s).unwrap();
            let reference = direct_eval(&ss, s).unwrap();
            let scale = reference.norm_max();
            assert!((&h - &reference).norm_max() <= 1e-12 * scale, "ω = {w}");
        }
    }
}
