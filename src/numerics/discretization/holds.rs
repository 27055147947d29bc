//! Exact sampled equivalents of a continuous state space behind a hold (Franklin, Powell &
//! Workman, Digital Control of Dynamic Systems, §6.3.2 zero-order and §6.3.3 triangle hold).

use faer::Mat;

use crate::numerics::discretization::ProperModel;
use crate::numerics::linalg::expm::expm;
use crate::numerics::Error;

/// Zero-order hold: exp([[A, B], [0, 0]]·h) = [[Φ, Γ], [0, I]], Φ = e^{Ah},
/// Γ = ∫₀ʰ e^{Aτ} dτ B; the discrete model is (Φ, Γ, C, D).
pub fn zero_order_hold(model: &ProperModel, h: f64) -> Result<ProperModel, Error> {
    let (n, m) = (model.a.nrows(), model.b.ncols());
    let augmented = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
        (true, true) => model.a[(i, j)] * h,
        (true, false) => model.b[(i, j - n)] * h,
        _ => 0.0,
    });
    let e = expm(augmented.as_ref())?;
    Ok(ProperModel {
        a: e.submatrix(0, 0, n, n).to_owned(),
        b: e.submatrix(0, n, n, m).to_owned(),
        c: model.c.clone(),
        d: model.d.clone(),
    })
}

/// First-order (triangle, non-causal) hold, the convention of scipy's `cont2discrete(…,
/// method='foh')`: with exp([[Ah, Bh, 0], [0, 0, I], [0, 0, 0]]) = [[Φ, Γ₁, Γ₂], …],
/// A_d = Φ, B_d = Γ₁ − Γ₂ + ΦΓ₂, C_d = C, D_d = D + CΓ₂. Its transfer function is
/// H_d(z) = (z − 1)²/(hz) · Z{H(s)/s²}.
pub fn first_order_hold(model: &ProperModel, h: f64) -> Result<ProperModel, Error> {
    let (n, m) = (model.a.nrows(), model.b.ncols());
    let size = n + 2 * m;
    let augmented = Mat::from_fn(size, size, |i, j| {
        if i < n && j < n {
            model.a[(i, j)] * h
        } else if i < n && j < n + m {
            model.b[(i, j - n)] * h
        } else if i >= n && i < n + m && j == i + m {
            1.0
        } else {
            0.0
        }
    });
    let e = expm(augmented.as_ref())?;
    let phi = e.submatrix(0, 0, n, n).to_owned();
    let gamma1 = e.submatrix(0, n, n, m).to_owned();
    let gamma2 = e.submatrix(0, n + m, n, m).to_owned();
    Ok(ProperModel {
        b: &gamma1 - &gamma2 + &phi * &gamma2,
        d: &model.d + &model.c * &gamma2,
        a: phi,
        c: model.c.clone(),
    })
}
