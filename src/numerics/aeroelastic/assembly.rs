//! The aeroelastic state space of paper 000 eq. (2) in seconds, from a structure and an
//! aerodynamic model H(s̄) = C(s̄E − A)⁻¹B + D0 + D1 s̄ + D2 s̄² in reduced time s̄ = s·b/V:
//! M̄ = M − q(b/V)²D2, C̄ = C − q(b/V)D1, K̄ = K − qD0, aerodynamic states in units of V/b.
//!
//! State x = [w, v, x_a]. The structural coordinates are u = w + G·e, where e are the external
//! inputs (the aerodynamic inputs after the first n_s): when D1 or D2 couple e to the
//! generalized forces, the shift G = M̄⁻¹P2 and v = ẇ − H·e with H = M̄⁻¹(P1 − C̄G) keep ė and ë
//! out of the state equation (P_k = q(b/V)^k Σ D_k,se); without such terms G = H = 0 and
//! x = [u, u̇, x_a] exactly as in the paper. Inputs: [e, f] with f the generalized forces;
//! outputs: [u, u̇, loads], loads = q·Σ_l·(aerodynamic outputs after the first n_s).

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

use super::{Flight, Structure};
use crate::numerics::{Error, StateSpace};

/// The aerodynamic model cut into its structural (s) and external (e) inputs and its
/// generalized-force (s) and load (l) outputs, the output scale applied.
struct Blocks {
    n_e: usize,
    n_l: usize,
    n_a: usize,
}

pub fn aeroelastic_state_space(
    structure: &Structure,
    aero: &StateSpace,
    flight: Flight,
) -> Result<StateSpace, Error> {
    let n_s = structure.size();
    if n_s > aero.n_inputs()
        || n_s > aero.n_outputs()
        || structure.output_scale.len() != aero.n_outputs()
    {
        return Err(Error::option(
            "structure.mass",
            "does not match the aerodynamic model's inputs and outputs",
        ));
    }
    let dims = Blocks {
        n_e: aero.n_inputs() - n_s,
        n_l: aero.n_outputs() - n_s,
        n_a: aero.order(),
    };
    let (q, tau) = (flight.dynamic_pressure(), flight.time_scale());
    let scaled = |m: Option<&Mat<f64>>, factor: f64| -> Mat<f64> {
        let (n_y, n_u) = (aero.n_outputs(), aero.n_inputs());
        match m {
            Some(m) => Mat::from_fn(n_y, n_u, |i, j| {
                q * factor * structure.output_scale[i] * m[(i, j)]
            }),
            None => Mat::zeros(n_y, n_u),
        }
    };
    // q τ^k Σ D_k: the polynomial forces per unit of u, u̇, ü (and e, ė, ë)
    let f0 = scaled(Some(&aero.d), 1.0);
    let f1 = scaled(aero.d1.as_ref(), tau);
    let f2 = scaled(aero.d2.as_ref(), tau * tau);
    let ss = |m: &Mat<f64>| m.as_ref().submatrix(0, 0, n_s, n_s).to_owned();
    let se = |m: &Mat<f64>| m.as_ref().submatrix(0, n_s, n_s, dims.n_e).to_owned();
    let ls = |m: &Mat<f64>| m.as_ref().submatrix(n_s, 0, dims.n_l, n_s).to_owned();
    let le = |m: &Mat<f64>| {
        m.as_ref()
            .submatrix(n_s, n_s, dims.n_l, dims.n_e)
            .to_owned()
    };

    let m_bar = &structure.mass - ss(&f2);
    let c_bar = &structure.damping - ss(&f1);
    let k_bar = &structure.stiffness - ss(&f0);
    let lu = m_bar.full_piv_lu();
    let inv = |rhs: MatRef<'_, f64>| -> Result<Mat<f64>, Error> {
        let x = lu.solve(rhs);
        let finite = (0..x.ncols()).all(|j| x.col(j).iter().all(|v| v.is_finite()));
        finite.then_some(x).ok_or_else(|| {
            Error::option(
                "velocity",
                "makes the aeroelastic mass M − q(b/V)²ΣD2 singular: the aerodynamic \
                 apparent mass cancels the structure's",
            )
        })
    };
    let g = inv(se(&f2).as_ref())?;
    let h = inv((se(&f1) - &c_bar * &g).as_ref())?;
    let f_e = se(&f0) - &k_bar * &g - &c_bar * &h;

    let (n_a, n_e, n_l) = (dims.n_a, dims.n_e, dims.n_l);
    let n = 2 * n_s + n_a;
    let n_u = n_e + n_s;
    let b_s = aero.b.as_ref().submatrix(0, 0, n_a, n_s).to_owned();
    let b_e = aero.b.as_ref().submatrix(0, n_s, n_a, n_e).to_owned();
    let c_s = aero.c.as_ref().submatrix(0, 0, n_s, n_a).to_owned();
    let c_l = aero.c.as_ref().submatrix(n_s, 0, n_l, n_a).to_owned();
    let sigma_s = Mat::from_fn(n_s, n_s, |i, j| {
        if i == j {
            q / tau * structure.output_scale[i]
        } else {
            0.0
        }
    });

    // second block row before M̄⁻¹: M̄ v̇ = −K̄w − C̄v + (q/τ)ΣC_s x_a + F_e e + f
    let mut a2 = Mat::<f64>::zeros(n_s, n);
    a2.as_mut().submatrix_mut(0, 0, n_s, n_s).copy_from(-&k_bar);
    a2.as_mut()
        .submatrix_mut(0, n_s, n_s, n_s)
        .copy_from(-&c_bar);
    a2.as_mut()
        .submatrix_mut(0, 2 * n_s, n_s, n_a)
        .copy_from(&sigma_s * &c_s);
    let mut b2 = Mat::<f64>::zeros(n_s, n_u);
    b2.as_mut().submatrix_mut(0, 0, n_s, n_e).copy_from(&f_e);
    b2.as_mut()
        .submatrix_mut(0, n_e, n_s, n_s)
        .copy_from(Mat::<f64>::identity(n_s, n_s));
    let a2 = inv(a2.as_ref())?;
    let b2 = inv(b2.as_ref())?;

    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, n_u);
    for i in 0..n_s {
        a[(i, n_s + i)] = 1.0;
    }
    b.as_mut().submatrix_mut(0, 0, n_s, n_e).copy_from(&h);
    a.as_mut().submatrix_mut(n_s, 0, n_s, n).copy_from(&a2);
    b.as_mut().submatrix_mut(n_s, 0, n_s, n_u).copy_from(&b2);
    a.as_mut()
        .submatrix_mut(2 * n_s, 0, n_a, n_s)
        .copy_from(&b_s);
    a.as_mut()
        .submatrix_mut(2 * n_s, 2 * n_s, n_a, n_a)
        .copy_from(&aero.a * faer::Scale(1.0 / tau));
    b.as_mut()
        .submatrix_mut(2 * n_s, 0, n_a, n_e)
        .copy_from(&b_s * &g + &b_e);

    let n_y = 2 * n_s + n_l;
    let mut c = Mat::<f64>::zeros(n_y, n);
    let mut d = Mat::<f64>::zeros(n_y, n_u);
    let mut d1 = Mat::<f64>::zeros(n_y, n_u);
    let mut d2 = Mat::<f64>::zeros(n_y, n_u);
    for i in 0..n_s {
        c[(i, i)] = 1.0;
        c[(n_s + i, n_s + i)] = 1.0;
    }
    d.as_mut().submatrix_mut(0, 0, n_s, n_e).copy_from(&g);
    d.as_mut().submatrix_mut(n_s, 0, n_s, n_e).copy_from(&h);
    d1.as_mut().submatrix_mut(n_s, 0, n_s, n_e).copy_from(&g);
    if n_l > 0 {
        let (l0, l1, l2) = (ls(&f0), ls(&f1), ls(&f2));
        // loads = l0 u + l1 u̇ + l2 ü + (q/τ)Σ_l C_l x_a + e terms, with ü = v̇ + Hė + Gë
        let mut cl = &l2 * &a2;
        for j in 0..n_s {
            for i in 0..n_l {
                cl[(i, j)] += l0[(i, j)];
                cl[(i, n_s + j)] += l1[(i, j)];
            }
        }
        for i in 0..n_l {
            let factor = q / tau * structure.output_scale[n_s + i];
            for k in 0..n_a {
                cl[(i, 2 * n_s + k)] += factor * c_l[(i, k)];
            }
        }
        c.as_mut().submatrix_mut(2 * n_s, 0, n_l, n).copy_from(&cl);
        let mut dl = &l2 * &b2;
        let mut dl1 = Mat::<f64>::zeros(n_l, n_u);
        let mut dl2 = Mat::<f64>::zeros(n_l, n_u);
        let e0 = &l0 * &g + &l1 * &h + le(&f0);
        let e1 = &l1 * &g + &l2 * &h + le(&f1);
        let e2 = &l2 * &g + le(&f2);
        for i in 0..n_l {
            for j in 0..n_e {
                dl[(i, j)] += e0[(i, j)];
                dl1[(i, j)] = e1[(i, j)];
                dl2[(i, j)] = e2[(i, j)];
            }
        }
        d.as_mut()
            .submatrix_mut(2 * n_s, 0, n_l, n_u)
            .copy_from(&dl);
        d1.as_mut()
            .submatrix_mut(2 * n_s, 0, n_l, n_u)
            .copy_from(&dl1);
        d2.as_mut()
            .submatrix_mut(2 * n_s, 0, n_l, n_u)
            .copy_from(&dl2);
    }
    let e = aero.e.as_ref().map(|e_a| {
        let mut e = Mat::<f64>::identity(n, n);
        e.as_mut()
            .submatrix_mut(2 * n_s, 2 * n_s, n_a, n_a)
            .copy_from(e_a);
        e
    });
    let nonzero = |m: Mat<f64>| (m.norm_max() != 0.0).then_some(m);
    Ok(StateSpace {
        e,
        a,
        b,
        c,
        d,
        d1: nonzero(d1),
        d2: nonzero(d2),
    })
}
