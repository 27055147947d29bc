//! The bilinear (Tustin) map s = c(z − 1)/(z + 1), c = 2/h, or c = ω_p/tan(ω_p h/2) with
//! prewarping at ω_p (Franklin, Powell & Workman §6.3.1; paper 004 §5 compares it with
//! Algorithm 1). The state space is scipy's generalized bilinear form with α = 1/2.

use faer::linalg::solvers::Solve;
use faer::Mat;

use crate::numerics::discretization::ProperModel;
use crate::numerics::Error;

/// The constant c of s = c(z − 1)/(z + 1): 2/h, or ω_p/tan(ω_p h/2), which makes the discrete
/// response at z = e^{iω_p h} equal the continuous one at iω_p (0 < ω_p < π/h).
pub fn bilinear_constant(h: f64, prewarp: Option<f64>) -> f64 {
    match prewarp {
        None => 2.0 / h,
        Some(w) => w / (w * h / 2.0).tan(),
    }
}

/// K_d(z) = K(c(z − 1)/(z + 1)) with T = 2/c: M = I − AT/2, A_d = M⁻¹(I + AT/2),
/// B_d = M⁻¹BT, C_d = CM⁻¹, D_d = D + C B_d/2. A pole of K at s = c has no image (z = ∞).
pub fn bilinear(model: &ProperModel, c: f64) -> Result<ProperModel, Error> {
    let n = model.a.nrows();
    let t = 2.0 / c;
    let identity = Mat::<f64>::identity(n, n);
    let m = &identity - &model.a * (t / 2.0);
    let lu = m.full_piv_lu();
    let a = lu.solve(&identity + &model.a * (t / 2.0));
    let b = lu.solve(&model.b * t);
    // C M⁻¹ = (M⁻ᵀ Cᵀ)ᵀ
    let c_d = m
        .transpose()
        .to_owned()
        .full_piv_lu()
        .solve(model.c.transpose().to_owned())
        .transpose()
        .to_owned();
    let d = &model.d + &model.c * &b * 0.5;
    let finite = [&a, &b, &c_d, &d]
        .iter()
        .all(|x| (0..x.ncols()).all(|j| x.col(j).iter().all(|v| v.is_finite())));
    if !finite {
        return Err(Error::option(
            "sampling_time",
            format!(
                "the model has a pole at s = {c} (= 2/h, or the prewarped constant): the \
                 bilinear map sends it to z = ∞; choose another sampling time or prewarp \
                 frequency"
            ),
        ));
    }
    Ok(ProperModel { a, b, c: c_d, d })
}
