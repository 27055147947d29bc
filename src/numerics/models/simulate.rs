//! Time responses of a state-space model to inputs sampled every h and linear in between:
//! continuous models by the exact first-order hold, x_{k+1} = Φx_k + Γ₀u_k + Γ₁(u_{k+1} − u_k)
//! with [[Φ, Γ₀, Γ₁], …] = exp([[Ah, Bh, 0], [0, 0, I], [0, 0, 0]]) (Franklin, Powell &
//! Workman, "Digital Control of Dynamic Systems", §6.3.2); discrete models by their recursion.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

use crate::numerics::linalg::expm::expm;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::{Error, StateSpace};

#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    pub time: Vec<f64>,
    /// outputs[k] = y(t_k), n_y values
    pub outputs: Vec<Vec<f64>>,
}

/// `inputs[k]` = u(t_k) (n_u values each), t_k = k·h; `initial_state` x(0) (zero when None).
/// A D1 term is fed the slope of the piecewise-linear input, the mean of the slopes on both
/// sides of a sample (one-sided at the ends); a D2 term needs the input's second derivative,
/// which a piecewise-linear input does not have, and is refused.
pub fn simulate(
    model: &StateSpace,
    time: TimeDomain,
    time_step: f64,
    inputs: &[Vec<f64>],
    initial_state: Option<&[f64]>,
) -> Result<Response, Error> {
    if model.d2.as_ref().is_some_and(|d2| d2.norm_max() != 0.0) {
        return Err(Error::option(
            "model_id",
            "has a second-degree polynomial part D2 (it needs the input's second derivative, \
             which a piecewise-linear input does not have): reduce or realize it with \
             polynomial_degree ≤ 1, or assemble it into an aeroelastic model first",
        ));
    }
    if !(time_step.is_finite() && time_step > 0.0) {
        return Err(Error::option("time_step", "must be a positive number"));
    }
    if !(inputs.len().saturating_sub(1) as f64 * time_step).is_finite() {
        return Err(Error::option(
            "time_step",
            "times the record's length exceeds the largest double",
        ));
    }
    if let TimeDomain::Discrete { sampling_time } = time {
        if (time_step - sampling_time).abs() > 1e-9 * sampling_time {
            return Err(Error::option(
                "time_step",
                format!("must be the discrete model's sampling time {sampling_time}"),
            ));
        }
    }
    let (n, n_u, n_y) = (model.order(), model.n_inputs(), model.n_outputs());
    if let Some((k, _)) = inputs.iter().enumerate().find(|(_, u)| u.len() != n_u) {
        return Err(Error::option(
            &format!("inputs[{k}]"),
            format!("must have one value per model input ({n_u})"),
        ));
    }
    let x0 = match initial_state {
        Some(x) if x.len() != n => {
            return Err(Error::option(
                "initial_state",
                format!("must have one value per state ({n})"),
            ))
        }
        Some(x) => x.to_vec(),
        None => vec![0.0; n],
    };
    let (a, b) = ode_matrices(model)?;
    let step = match time {
        TimeDomain::Continuous => Step::first_order_hold(a.as_ref(), b.as_ref(), time_step)?,
        TimeDomain::Discrete { .. } => Step {
            phi: a,
            gamma0: b,
            gamma1: Mat::zeros(n, n_u),
        },
    };
    let mut x = Mat::<f64>::from_fn(n, 1, |i, _| x0[i]);
    let mut outputs = Vec::with_capacity(inputs.len());
    let column = |u: &[f64]| Mat::<f64>::from_fn(n_u, 1, |i, _| u[i]);
    for k in 0..inputs.len() {
        let u = column(&inputs[k]);
        let mut y = &model.c * &x + &model.d * &u;
        if let Some(d1) = &model.d1 {
            let slope = input_slope(inputs, k, time_step);
            y += d1 * column(&slope);
        }
        outputs.push((0..n_y).map(|i| y[(i, 0)]).collect());
        if k + 1 < inputs.len() {
            let du = column(&inputs[k + 1]) - &u;
            x = &step.phi * &x + &step.gamma0 * &u + &step.gamma1 * &du;
        }
    }
    if outputs.iter().flatten().any(|y: &f64| !y.is_finite()) {
        return Err(Error::NonFinite("the time response"));
    }
    Ok(Response {
        time: (0..inputs.len()).map(|k| k as f64 * time_step).collect(),
        outputs,
    })
}

struct Step {
    phi: Mat<f64>,
    gamma0: Mat<f64>,
    gamma1: Mat<f64>,
}

impl Step {
    fn first_order_hold(a: MatRef<'_, f64>, b: MatRef<'_, f64>, h: f64) -> Result<Step, Error> {
        let (n, m) = (a.nrows(), b.ncols());
        let mut big = Mat::<f64>::zeros(n + 2 * m, n + 2 * m);
        big.as_mut()
            .submatrix_mut(0, 0, n, n)
            .copy_from(a * faer::Scale(h));
        big.as_mut()
            .submatrix_mut(0, n, n, m)
            .copy_from(b * faer::Scale(h));
        for i in 0..m {
            big[(n + i, n + m + i)] = 1.0;
        }
        let e = expm(big.as_ref())?;
        Ok(Step {
            phi: e.as_ref().submatrix(0, 0, n, n).to_owned(),
            gamma0: e.as_ref().submatrix(0, n, n, m).to_owned(),
            gamma1: e.as_ref().submatrix(0, n + m, n, m).to_owned(),
        })
    }
}

/// (A, B) of x' = Ax + Bu: a descriptor model's E must be invertible.
fn ode_matrices(model: &StateSpace) -> Result<(Mat<f64>, Mat<f64>), Error> {
    match &model.e {
        None => Ok((model.a.clone(), model.b.clone())),
        Some(e) => {
            let lu = e.full_piv_lu();
            let (a, b) = (lu.solve(&model.a), lu.solve(&model.b));
            let finite =
                |m: &Mat<f64>| (0..m.ncols()).all(|j| m.col(j).iter().all(|x| x.is_finite()));
            if finite(&a) && finite(&b) {
                Ok((a, b))
            } else {
                Err(Error::option(
                    "model_id",
                    "is a descriptor model with a singular E: simulate its ODE form (form=ode)",
                ))
            }
        }
    }
}

fn input_slope(inputs: &[Vec<f64>], k: usize, h: f64) -> Vec<f64> {
    let last = inputs.len() - 1;
    let (lo, hi) = (k.saturating_sub(1), (k + 1).min(last));
    if hi == lo {
        return vec![0.0; inputs[k].len()];
    }
    let span = (hi - lo) as f64 * h;
    inputs[hi]
        .iter()
        .zip(&inputs[lo])
        .map(|(a, b)| (a - b) / span)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ẋ = −x + u with u = t (a ramp) from x(0) = 0 has x(t) = t − 1 + e^{−t} exactly, which
    /// the first-order hold reproduces at every sample whatever the step.
    #[test]
    fn first_order_hold_is_exact_for_a_ramp() {
        let model = StateSpace {
            e: None,
            a: Mat::from_fn(1, 1, |_, _| -1.0),
            b: Mat::from_fn(1, 1, |_, _| 1.0),
            c: Mat::from_fn(1, 1, |_, _| 1.0),
            d: Mat::zeros(1, 1),
            d1: None,
            d2: None,
        };
        let h = 0.37;
        let inputs: Vec<Vec<f64>> = (0..30).map(|k| vec![k as f64 * h]).collect();
        let r = simulate(&model, TimeDomain::Continuous, h, &inputs, None).unwrap();
        for (t, y) in r.time.iter().zip(&r.outputs) {
            let exact = t - 1.0 + (-t).exp();
            assert!((y[0] - exact).abs() < 1e-13, "{t}: {} vs {exact}", y[0]);
        }
    }
}
