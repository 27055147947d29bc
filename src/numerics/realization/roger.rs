//! Roger's rational function approximation Q(p) ≈ A0 + A1 p + A2 p² + Σⱼ Aⱼ₊₂ p/(p + bⱼ)
//! with fixed lag roots (Roger 1977, AGARD CP-228; Tiffany & Adams 1988, NASA TP-2776).

use faer::{Mat, MatRef};

use crate::numerics::linalg::solve::least_squares;
use crate::numerics::models::pole_residue::{PoleResidue, RealTerm};
use crate::numerics::realization::lags::{
    check_degree, lag, polynomial_part, powers, resolve, Lags, Weighted,
};
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::Error;

#[derive(Debug, Clone, PartialEq)]
pub struct RogerOptions {
    pub lags: Lags,
    /// 0, 1 or 2: the highest power of p in the polynomial part.
    pub polynomial_degree: usize,
}

/// Roger's approximation of the data, as a pole–residue model with min(n_y, n_u) states per lag.
pub fn roger(fit: &FitSet<'_>, options: &RogerOptions) -> Result<PoleResidue, Error> {
    check_degree(options.polynomial_degree)?;
    let data = Weighted::new(fit)?;
    let roots = resolve(&options.lags, fit.omegas)?;
    let coefficients = fit_coefficients(&data, &roots, options.polynomial_degree)?;
    Ok(to_pole_residue(&coefficients, &roots))
}

/// A0..A_degree, then one n_y × n_u matrix per lag.
#[derive(Debug, Clone)]
pub(crate) struct RogerCoefficients {
    pub poly: Vec<Mat<f64>>,
    pub lags: Vec<Mat<f64>>,
}

/// The weighted least-squares coefficients. Every entry of Q has the same basis functions and
/// the weights depend on the frequency only, so one design serves all n_y·n_u entries.
pub(crate) fn fit_coefficients(
    data: &Weighted<'_>,
    roots: &[f64],
    degree: usize,
) -> Result<RogerCoefficients, Error> {
    let n_basis = degree + 1 + roots.len();
    if data.real_equations() < n_basis {
        return Err(Error::InvalidData(format!(
            "{} frequencies give {} real equations per entry, fewer than the {n_basis} \
             unknowns of degree {degree} with {} lags",
            data.p.len(),
            data.real_equations(),
            roots.len()
        )));
    }
    let x = least_squares(design(data, roots, degree).as_ref(), rhs(data).as_ref());
    if !all_finite(x.as_ref()) {
        return Err(Error::InvalidData(
            "the data do not determine Roger's coefficients (singular design)".into(),
        ));
    }
    let (n_y, n_u) = (data.n_y, data.n_u);
    let matrix = |row: usize| Mat::from_fn(n_y, n_u, |i, j| x[(row, i + n_y * j)]);
    Ok(RogerCoefficients {
        poly: (0..=degree).map(matrix).collect(),
        lags: (degree + 1..n_basis).map(matrix).collect(),
    })
}

/// Rows 2k, 2k+1: wₖ times the real and imaginary parts of 1, p, p², p/(p+bⱼ) at p = iωₖ.
fn design(data: &Weighted<'_>, roots: &[f64], degree: usize) -> Mat<f64> {
    let mut a = Mat::<f64>::zeros(data.real_equations(), degree + 1 + roots.len());
    for (k, (&p, &w)) in data.p.iter().zip(&data.weights).enumerate() {
        let basis = powers(p, degree).chain(roots.iter().map(|&b| lag(p, b)));
        for (col, phi) in basis.enumerate() {
            a[(2 * k, col)] = w * phi.re;
            a[(2 * k + 1, col)] = w * phi.im;
        }
    }
    a
}

/// One right-hand side per entry (i, j), column i + n_y·j.
fn rhs(data: &Weighted<'_>) -> Mat<f64> {
    let n_y = data.n_y;
    let mut b = Mat::<f64>::zeros(data.real_equations(), n_y * data.n_u);
    for (k, (h, &w)) in data.values.iter().zip(&data.weights).enumerate() {
        for j in 0..data.n_u {
            for i in 0..n_y {
                b[(2 * k, i + n_y * j)] = w * h[(i, j)].re;
                b[(2 * k + 1, i + n_y * j)] = w * h[(i, j)].im;
            }
        }
    }
    b
}

pub(crate) fn all_finite(x: MatRef<'_, f64>) -> bool {
    (0..x.ncols()).all(|j| x.col(j).iter().all(|v| v.is_finite()))
}

/// p/(p+b) = 1 − b/(p+b): each lag adds Aⱼ₊₂ to D0 and a real pole −bⱼ with residue −bⱼAⱼ₊₂,
/// realized by a full-rank factorization with min(n_y, n_u) states (the residue is generically
/// of full rank, so no fewer states reproduce it).
pub(crate) fn to_pole_residue(coefficients: &RogerCoefficients, roots: &[f64]) -> PoleResidue {
    let (n_y, n_u) = (coefficients.poly[0].nrows(), coefficients.poly[0].ncols());
    let [mut d0, d1, d2] = polynomial_part(&coefficients.poly, n_y, n_u);
    let mut real_terms = Vec::with_capacity(roots.len());
    for (a, &b) in coefficients.lags.iter().zip(roots) {
        d0 += a;
        let residue = a * faer::Scale(-b);
        let (c, b_factor) = if n_u <= n_y {
            (residue, Mat::<f64>::identity(n_u, n_u))
        } else {
            (Mat::<f64>::identity(n_y, n_y), residue)
        };
        real_terms.push(RealTerm {
            pole: -b,
            c,
            b: b_factor,
        });
    }
    PoleResidue {
        real_terms,
        pair_terms: Vec::new(),
        d0,
        d1,
        d2,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::numerics::linalg::rng::Rng;
    use crate::numerics::models::evaluate::Evaluator;
    use crate::numerics::models::metrics::relative_errors;
    use faer::c64;

    /// Q(iω) of Roger's form, straight from its definition (for tests and comparisons).
    pub(crate) fn eval_roger(
        coefficients: &RogerCoefficients,
        roots: &[f64],
        omega: f64,
    ) -> Mat<c64> {
        let p = c64::new(0.0, omega);
        let (n_y, n_u) = (coefficients.poly[0].nrows(), coefficients.poly[0].ncols());
        Mat::from_fn(n_y, n_u, |i, j| {
            let poly: c64 = powers(p, coefficients.poly.len() - 1)
                .zip(&coefficients.poly)
                .map(|(x, a)| x * a[(i, j)])
                .sum();
            let lags: c64 = roots
                .iter()
                .zip(&coefficients.lags)
                .map(|(&b, a)| lag(p, b) * a[(i, j)])
                .sum();
            poly + lags
        })
    }

    /// The HA145A doublet-lattice GAFs of tests/data: reduced frequencies and 2 × 2 matrices.
    pub(crate) fn ha145a() -> (Vec<f64>, Vec<Mat<c64>>) {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ha145a_dlm.json");
        let text = std::fs::read_to_string(path).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        let number = |v: &serde_json::Value| v.as_f64().unwrap();
        let omegas: Vec<f64> = json["frequencies"]
            .as_array()
            .unwrap()
            .iter()
            .map(number)
            .collect();
        let sample = &json["samples"][0];
        let values = (0..omegas.len())
            .map(|k| {
                let (re, im) = (&sample["re"][k], &sample["im"][k]);
                Mat::from_fn(2, 2, |i, j| c64::new(number(&re[i][j]), number(&im[i][j])))
            })
            .collect();
        (omegas, values)
    }

    /// The worst relative error ‖Ĥ − H‖_F/‖H‖_F at the data of the model fitted to all of it,
    /// and the worst over interior frequencies i of the error at ωᵢ of the model fitted
    /// without ωᵢ.
    pub(crate) fn fit_and_leave_one_out(
        omegas: &[f64],
        values: &[Mat<c64>],
        method: &dyn Fn(&FitSet<'_>) -> Result<PoleResidue, Error>,
    ) -> (f64, f64, usize) {
        let model = method(&FitSet { omegas, values }).unwrap();
        let response = Evaluator::from_pole_residue(&model)
            .eval_imaginary_axis(omegas)
            .unwrap();
        let worst = |errors: Vec<f64>| errors.into_iter().fold(0.0, f64::max);
        let fit_error = worst(relative_errors(values, &response).unwrap());
        let mut held_out = 0.0f64;
        for i in 1..omegas.len() - 1 {
            let keep = |k: &usize| *k != i;
            let w: Vec<f64> = (0..omegas.len()).filter(keep).map(|k| omegas[k]).collect();
            let v: Vec<Mat<c64>> = (0..omegas.len())
                .filter(keep)
                .map(|k| values[k].clone())
                .collect();
            let m = method(&FitSet {
                omegas: &w,
                values: &v,
            })
            .unwrap();
            let h = Evaluator::from_pole_residue(&m)
                .eval(c64::new(0.0, omegas[i]))
                .unwrap();
            held_out = held_out.max((&h - &values[i]).norm_l2() / values[i].norm_l2());
        }
        (fit_error, held_out, model.order())
    }

    /// Issue 8's figures for Roger on real doublet-lattice data (printed with --nocapture), and
    /// the time of one fit on all 21 frequencies.
    #[test]
    fn ha145a_leave_one_out() {
        let (omegas, values) = ha145a();
        for n in [2, 4] {
            let options = RogerOptions {
                lags: Lags::Count(n),
                polynomial_degree: 2,
            };
            let clock = std::time::Instant::now();
            roger(
                &FitSet {
                    omegas: &omegas,
                    values: &values,
                },
                &options,
            )
            .unwrap();
            let once = clock.elapsed();
            let (fit, loo, order) =
                fit_and_leave_one_out(&omegas, &values, &|f| roger(f, &options));
            println!(
                "Roger, {n} lags, {order} states: fit {fit:.3e}, leave-one-out {loo:.3e}, \
                 one fit {once:?}"
            );
            if n == 4 {
                assert!(loo < 0.2, "Roger 4 lags leave-one-out {loo}");
            }
        }
    }

    pub(crate) fn random_matrix(rng: &mut Rng, n_y: usize, n_u: usize) -> Mat<f64> {
        Mat::from_fn(n_y, n_u, |_, _| rng.normal())
    }

    /// Data generated exactly from a Roger model with known coefficients and lags.
    #[test]
    fn recovers_an_exact_roger_model() {
        let mut rng = Rng::new(7);
        let roots = [0.2, 0.7, 1.9];
        let truth = RogerCoefficients {
            poly: (0..3).map(|_| random_matrix(&mut rng, 2, 3)).collect(),
            lags: (0..3).map(|_| random_matrix(&mut rng, 2, 3)).collect(),
        };
        let omegas: Vec<f64> = (0..30).map(|k| 0.1 * k as f64).collect();
        let values: Vec<Mat<c64>> = omegas
            .iter()
            .map(|&w| eval_roger(&truth, &roots, w))
            .collect();
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let data = Weighted::new(&fit).unwrap();
        let got = fit_coefficients(&data, &roots, 2).unwrap();
        for (g, t) in got
            .poly
            .iter()
            .chain(&got.lags)
            .zip(truth.poly.iter().chain(&truth.lags))
        {
            assert!((g - t).norm_max() < 1e-9, "{:?} vs {:?}", g, t);
        }
        let options = RogerOptions {
            lags: Lags::Roots(roots.to_vec()),
            polynomial_degree: 2,
        };
        let model = roger(&fit, &options).unwrap();
        assert_eq!(model.order(), 3 * 2);
        let response = Evaluator::from_pole_residue(&model)
            .eval_imaginary_axis(&omegas)
            .unwrap();
        let worst = relative_errors(&values, &response)
            .unwrap()
            .into_iter()
            .fold(0.0, f64::max);
        assert!(worst < 1e-10, "worst relative error {worst}");
    }

    #[test]
    fn errors_name_the_lags_or_the_data() {
        let omegas: Vec<f64> = (0..4).map(|k| 0.5 * k as f64).collect();
        let values: Vec<Mat<c64>> = omegas
            .iter()
            .map(|&w| Mat::from_fn(2, 2, |i, j| c64::new(1.0 + (i + j) as f64, w)))
            .collect();
        let fit = FitSet {
            omegas: &omegas,
            values: &values,
        };
        let with = |lags| RogerOptions {
            lags,
            polynomial_degree: 2,
        };
        for lags in [Lags::Count(0), Lags::Roots(vec![0.5, -1.0])] {
            match roger(&fit, &with(lags)) {
                Err(Error::InvalidOption { option, .. }) => assert_eq!(option, "lags"),
                other => panic!("{other:?}"),
            }
        }
        // 4 frequencies, 8 real equations; degree 2 with 6 lags has 9 unknowns per entry
        assert!(matches!(
            roger(&fit, &with(Lags::Count(6))),
            Err(Error::InvalidData(_))
        ));
        let cubic = RogerOptions {
            lags: Lags::Count(1),
            polynomial_degree: 3,
        };
        assert!(matches!(
            roger(&fit, &cubic),
            Err(Error::InvalidOption { option, .. }) if option == "polynomial_degree"
        ));
    }
}
