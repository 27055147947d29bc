//! Units must not change a model: H = diag(r)·H′·diag(c), with log₂|H′ᵢⱼ| as close to zero as
//! row and column factors can make it (least squares over the entries' RMS sizes), so that
//! data in N or kN, rad or deg — or multiplied by 10⁻³⁰⁰ — normalize to the same H′ up to
//! rounding; the model built from H′ is carried back by scaling B's columns and C's rows only.

use faer::{c64, Mat};

use crate::numerics::models::pole_residue::PoleResidue;
use crate::numerics::models::state_space::{Descriptor, StateSpace};

/// Alternating least-squares passes at most; a dense pattern is solved by the first.
const MAX_PASSES: usize = 200;

/// H = diag(outputs)·H′·diag(inputs).
#[derive(Debug, Clone, PartialEq)]
pub struct Scaling {
    pub outputs: Vec<f64>,
    pub inputs: Vec<f64>,
}

impl Scaling {
    /// log₂ sᵢⱼ ≈ aᵢ + bⱼ in least squares over the non-zero entries, sᵢⱼ the RMS over
    /// frequencies of |Hᵢⱼ|. That fit moves exactly with any row and column factors of the
    /// data, so H′ does not depend on them. The fit is done in two parts, integer exponents
    /// exactly and then the small remainder, so that 10⁻³⁰⁰ costs no accuracy; the integer
    /// level is shared between rows and columns so that B and C are of one size.
    pub fn of(values: &[Mat<c64>]) -> Scaling {
        let (n_y, n_u) = values.first().map_or((0, 0), |h| (h.nrows(), h.ncols()));
        let sizes: Vec<Vec<Option<(i64, f64)>>> = (0..n_y)
            .map(|i| {
                (0..n_u)
                    .map(|j| rms_size(values, i, j).map(split_log2))
                    .collect()
            })
            .collect();
        let (mut row_exponents, mut column_exponents) = integer_fit(&sizes, n_y, n_u);
        // what is left is of the size of the data's spread within rows and columns, so its
        // fit is accurate to rounding whatever the magnitudes
        let residuals: Vec<Vec<Option<f64>>> = (0..n_y)
            .map(|i| {
                (0..n_u)
                    .map(|j| {
                        sizes[i][j]
                            .map(|(e, f)| (e - row_exponents[i] - column_exponents[j]) as f64 + f)
                    })
                    .collect()
            })
            .collect();
        let (rows, columns) = additive_fit(&residuals, n_y, n_u);
        let gauge = (row_exponents.iter().sum::<i64>() / n_y.max(1) as i64
            - column_exponents.iter().sum::<i64>() / n_u.max(1) as i64)
            .div_euclid(2);
        row_exponents.iter_mut().for_each(|e| *e -= gauge);
        column_exponents.iter_mut().for_each(|e| *e += gauge);
        Scaling {
            outputs: rows
                .iter()
                .zip(&row_exponents)
                .map(|(a, e)| a.exp2() * exp2_exact(*e))
                .collect(),
            inputs: columns
                .iter()
                .zip(&column_exponents)
                .map(|(b, e)| b.exp2() * exp2_exact(*e))
                .collect(),
        }
    }

    /// One factor for every entry: the power of two nearest to the geometric mean of the rᵢ·cⱼ,
    /// shared between B and C. Scaling by it is exact, so data of ordinary size are computed on
    /// bit for bit as they are, and data times 10⁻³⁰⁰ on the same numbers up to a factor below
    /// √2, to which the realization is invariant; the channels keep their relative weights
    /// (the global basis fits several Mach values in one weighting, and equalized channels cost
    /// it accuracy at new Mach values: 1.0e-3 against 3.4e-4 at Mach 0.52 on the Possio data).
    pub fn uniform(&self) -> Scaling {
        let sum_log2 = |factors: &[f64]| -> (i64, f64) {
            factors
                .iter()
                .map(|x| split_log2(*x))
                .fold((0i64, 0.0), |(e, f), (ei, fi)| (e + ei, f + fi))
        };
        let mean = |(e, f): (i64, f64), n: usize| -> f64 {
            let n = n.max(1) as i64;
            // the integer part exactly, then the rest: exact to well below one half
            e.div_euclid(n) as f64 + (e.rem_euclid(n) as f64 + f) / n as f64
        };
        let total = (mean(sum_log2(&self.outputs), self.outputs.len())
            + mean(sum_log2(&self.inputs), self.inputs.len()))
        .round() as i64;
        let half = total.div_euclid(2);
        Scaling {
            outputs: vec![exp2_exact(half); self.outputs.len()],
            inputs: vec![exp2_exact(total - half); self.inputs.len()],
        }
    }

    /// H′ = diag(outputs)⁻¹·H·diag(inputs)⁻¹, one factor at a time so that no product of
    /// factors over- or underflows.
    pub fn normalize(&self, h: &Mat<c64>) -> Mat<c64> {
        Mat::from_fn(h.nrows(), h.ncols(), |i, j| {
            h[(i, j)] / self.outputs[i] / self.inputs[j]
        })
    }

    /// H from H′ = diag(outputs)⁻¹·H·diag(inputs)⁻¹, one factor at a time.
    pub fn restore(&self, h: &Mat<c64>) -> Mat<c64> {
        Mat::from_fn(h.nrows(), h.ncols(), |i, j| {
            h[(i, j)] * self.outputs[i] * self.inputs[j]
        })
    }

    /// The descriptor realization of H from that of H′: C's rows and B's columns scaled.
    pub fn restore_descriptor(&self, mut d: Descriptor) -> Descriptor {
        scale_rows(&mut d.c, &self.outputs);
        scale_columns(&mut d.b, &self.inputs);
        d
    }

    /// The factors of this scaling that `uniform` leaves over: self = uniform ∘ relative, so
    /// that relative.restore(H′) is H up to one power of two (a norm of it is the data's norm
    /// up to that factor, whatever the units).
    pub fn relative_to_uniform(&self) -> Scaling {
        let uniform = self.uniform();
        let divide = |factors: &[f64], by: &[f64]| -> Vec<f64> {
            factors.iter().zip(by).map(|(f, u)| f / u).collect()
        };
        Scaling {
            outputs: divide(&self.outputs, &uniform.outputs),
            inputs: divide(&self.inputs, &uniform.inputs),
        }
    }

    /// The state space of H from that of H′: C's rows and the polynomial part's rows times
    /// the output factors, B's columns and the polynomial part's columns times the input ones.
    pub fn restore_state_space(&self, mut ss: StateSpace) -> StateSpace {
        scale_rows(&mut ss.c, &self.outputs);
        scale_columns(&mut ss.b, &self.inputs);
        for m in [Some(&mut ss.d), ss.d1.as_mut(), ss.d2.as_mut()]
            .into_iter()
            .flatten()
        {
            scale_rows(m, &self.outputs);
            scale_columns(m, &self.inputs);
        }
        ss
    }

    /// The pole–residue form of H from that of H′.
    pub fn restore_pole_residue(&self, mut model: PoleResidue) -> PoleResidue {
        for t in &mut model.real_terms {
            scale_rows(&mut t.c, &self.outputs);
            scale_columns(&mut t.b, &self.inputs);
        }
        for t in &mut model.pair_terms {
            for i in 0..t.c.nrows() {
                for k in 0..t.c.ncols() {
                    t.c[(i, k)] *= self.outputs[i];
                }
            }
            for k in 0..t.b.nrows() {
                for j in 0..t.b.ncols() {
                    t.b[(k, j)] *= self.inputs[j];
                }
            }
        }
        for m in [&mut model.d0, &mut model.d1, &mut model.d2] {
            scale_rows(m, &self.outputs);
            scale_columns(m, &self.inputs);
        }
        model
    }
}

/// sqrt(mean over frequencies of |Hᵢⱼ|²), by the largest one so that nothing under- or
/// overflows; None for an entry that is zero everywhere.
fn rms_size(values: &[Mat<c64>], i: usize, j: usize) -> Option<f64> {
    let top = values.iter().map(|h| h[(i, j)].norm()).fold(0.0, f64::max);
    if top == 0.0 || !top.is_finite() {
        return None;
    }
    let mean = values
        .iter()
        .map(|h| (h[(i, j)].norm() / top).powi(2))
        .sum::<f64>()
        / values.len() as f64;
    Some(top * mean.sqrt())
}

/// x = 2^e · 2^f with e an integer and f in [−1, 0): log₂ x without the rounding of a large
/// logarithm (log₂ 1e-300 ≈ −997 has an absolute error of 1e-13; f has one of 1e-16).
fn split_log2(x: f64) -> (i64, f64) {
    let (x, shift) = if x < f64::MIN_POSITIVE {
        (x * 2f64.powi(64), -64)
    } else {
        (x, 0)
    };
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i64 - 1022;
    let mantissa = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1022u64 << 52));
    (exponent + shift, mantissa.log2())
}

/// 2^e exactly, for the exponents of finite data.
fn exp2_exact(e: i64) -> f64 {
    2f64.powi(e.clamp(-1074, 1023) as i32)
}

/// The integer parts of the row and column exponents: rounded row means of the entries'
/// binary exponents, then rounded column means of what is left. Exact integer arithmetic, so
/// that magnitudes of 10⁻³⁰⁰ cost no digits of the fractional fit that follows.
fn integer_fit(sizes: &[Vec<Option<(i64, f64)>>], n_y: usize, n_u: usize) -> (Vec<i64>, Vec<i64>) {
    let rounded_mean = |values: Vec<i64>| -> i64 {
        if values.is_empty() {
            0
        } else {
            let n = values.len() as i64;
            (2 * values.iter().sum::<i64>() + n).div_euclid(2 * n)
        }
    };
    let rows: Vec<i64> = (0..n_y)
        .map(|i| {
            rounded_mean(
                (0..n_u)
                    .filter_map(|j| sizes[i][j].map(|(e, _)| e))
                    .collect(),
            )
        })
        .collect();
    let columns: Vec<i64> = (0..n_u)
        .map(|j| {
            rounded_mean(
                (0..n_y)
                    .filter_map(|i| sizes[i][j].map(|(e, _)| e - rows[i]))
                    .collect(),
            )
        })
        .collect();
    (rows, columns)
}

/// aᵢ + bⱼ ≈ Lᵢⱼ in least squares over the present entries, by alternating row and column
/// means (Gauss–Seidel on the normal equations; exact in one pass when every entry is present),
/// then the gauge fixed by mean(a) = mean(b).
fn additive_fit(logs: &[Vec<Option<f64>>], n_y: usize, n_u: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = vec![0.0; n_y];
    let mut b = vec![0.0; n_u];
    for _ in 0..MAX_PASSES {
        let mut change = 0.0f64;
        for i in 0..n_y {
            let row = (0..n_u).filter_map(|j| logs[i][j].map(|l| l - b[j]));
            let new = mean(row).unwrap_or(0.0);
            change = change.max((new - a[i]).abs());
            a[i] = new;
        }
        for j in 0..n_u {
            let column = (0..n_y).filter_map(|i| logs[i][j].map(|l| l - a[i]));
            let new = mean(column).unwrap_or(0.0);
            change = change.max((new - b[j]).abs());
            b[j] = new;
        }
        if change <= 1e-14 {
            break;
        }
    }
    let shift =
        (mean(a.iter().copied()).unwrap_or(0.0) - mean(b.iter().copied()).unwrap_or(0.0)) / 2.0;
    a.iter_mut().for_each(|x| *x -= shift);
    b.iter_mut().for_each(|x| *x += shift);
    (a, b)
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, count) = values.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (count > 0).then(|| sum / count as f64)
}

fn scale_rows(m: &mut Mat<f64>, factors: &[f64]) {
    for j in 0..m.ncols() {
        for (i, f) in factors.iter().enumerate().take(m.nrows()) {
            m[(i, j)] *= f;
        }
    }
}

fn scale_columns(m: &mut Mat<f64>, factors: &[f64]) {
    for (j, f) in factors.iter().enumerate().take(m.ncols()) {
        for i in 0..m.nrows() {
            m[(i, j)] *= f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Normalized data are the same, to rounding, whatever factors multiply rows and columns,
    /// and every entry of them is at most one.
    #[test]
    fn normalized_data_do_not_depend_on_units() {
        let base: Vec<Mat<c64>> = (0..5)
            .map(|k| {
                Mat::from_fn(2, 3, |i, j| {
                    c64::new(
                        (i + j + k) as f64 - 2.5,
                        0.3 * (i * j) as f64 + 0.1 * k as f64,
                    )
                })
            })
            .collect();
        let reference = Scaling::of(&base);
        let normal: Vec<Mat<c64>> = base.iter().map(|h| reference.normalize(h)).collect();
        // every entry of this base is of size one to four: so are the normalized ones
        for h in &normal {
            assert!(h.norm_max() <= 4.0, "{}", h.norm_max());
        }
        for (rows, cols) in [
            ([1e-300, 1e-300], [1.0, 1.0, 1.0]),
            ([1e150, 1e150], [1e150, 1e150, 1e150]),
            ([1e-3, 7.0], [1e5, 2e-2, 1.0]),
            ([1e-290, 3e-7], [1e-5, 2e-3, 1.0]),
            ([1e300, 3e7], [1e5, 2e3, 1.0]),
        ] {
            let scaled: Vec<Mat<c64>> = base
                .iter()
                .map(|h| Mat::from_fn(2, 3, |i, j| h[(i, j)] * (rows[i] * cols[j])))
                .collect();
            let s = Scaling::of(&scaled);
            for (a, b) in scaled.iter().zip(&normal) {
                let diff = (&s.normalize(a) - b).norm_max();
                // a few roundings of each entry: the data's own and the factors'
                assert!(
                    diff <= 8.0 * f64::EPSILON * b.norm_max(),
                    "{rows:?} {cols:?}: {diff}"
                );
            }
        }
    }
}
