//! The Loewner realization of one sample set: pencil → SVD projection → descriptor model
//! (paper 000 eq. 7) → stable ODE form (paper 000 §4.1), with its quality block.

use faer::{c64, Mat};

use crate::numerics::linalg::svd::RankRule;
use crate::numerics::models::data::Response;
use crate::numerics::models::loewner::{build_pencil, projection_bases, LoewnerPencil, Side};
use crate::numerics::models::metrics::{max_abs_error, normalized_error};
use crate::numerics::models::poles::finite_poles;
use crate::numerics::models::quality::Quality;
use crate::numerics::models::response::{descriptor_response, fit_grid, frequency_scale};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::stability::{is_stable, Stabilize};
use crate::numerics::models::state_space::{Descriptor, StateSpace};
use crate::numerics::models::tangential::{directions, split, Partition, Tangential};
use crate::numerics::monitor::{begin_stage, checkpoint};
use crate::numerics::realization::hinf_projection::projected_descriptor;
use crate::numerics::realization::ode_form::{ode_form, OdeSettings};
use crate::numerics::realization::options::{
    Plan, RealizeOptions, RealizedModel, DEFAULT_CUTOFF_FACTOR, SEED,
};
use crate::numerics::realization::residue_fit::FitSet;
use crate::numerics::{Error, Monitor};

/// Everything of `realize` after the data checks; the parametric methods reuse it.
///
/// The data are normalized first (`models::scaling`: units must not change the model) and the
/// frequencies scaled to a largest |s| of one; both are undone in the returned model.
pub fn realize_response(
    response: &Response,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    begin_stage(monitor, "pencil", 0.0)?;
    let scale = frequency_scale(&response.omegas);
    let scaled: Vec<f64> = response.omegas.iter().map(|w| w / scale).collect();
    let plan = Plan::new(&scaled, response.n_outputs(), response.n_inputs(), options);
    plan.check_order(options)?;
    let units = Scaling::of(&response.values);
    let normalized: Vec<Mat<c64>> = response.values.iter().map(|h| units.normalize(h)).collect();
    let (descriptor, singular_values) =
        descriptor_realization(&normalized, &scaled, plan.tangential, options, monitor)?;
    begin_stage(monitor, "ODE form", 0.7)?;

    // the optimal RH∞ projection is optimal in the data's units: the normalization's row and
    // column factors would change the H∞ norm it minimizes, so it works on the data scaled by
    // one power of two only
    let (descriptor, normalized, units) = match options.stabilize {
        Stabilize::Hinf => {
            let relative = units.relative_to_uniform();
            let values = normalized.iter().map(|h| relative.restore(h)).collect();
            (
                relative.restore_descriptor(descriptor),
                values,
                units.uniform(),
            )
        }
        _ => (descriptor, normalized, units),
    };
    let settings = ode_settings(options, scale);
    let (fit_omegas, fit_values) = fit_points(&descriptor, &scaled, &normalized, &settings)?;
    let fit = FitSet {
        omegas: &fit_omegas,
        values: &fit_values,
    };
    let ode = units.restore_pole_residue(ode_form(&descriptor, &fit, &settings)?.rescaled(scale));
    begin_stage(monitor, "quality", 0.9)?;

    let descriptor =
        units.restore_state_space(stabilized_descriptor(descriptor, options.stabilize, scale)?);
    let mut model = RealizedModel {
        form: options.form,
        descriptor: Some(descriptor),
        ode,
        quality: Quality::default(),
        tangential: plan.tangential,
    };
    model.quality = quality(&model, response, singular_values)?;
    checkpoint(monitor, 1.0)?;
    Ok(model)
}

/// The descriptor form in the model's variable: Köhler's projection for `hinf` (paper 002
/// eq. 8), the Loewner realization itself otherwise (`mirror` and `drop` act on the ODE form's
/// poles; a descriptor model has no such poles to move).
fn stabilized_descriptor(
    descriptor: Descriptor,
    stabilize: Stabilize,
    scale: f64,
) -> Result<StateSpace, Error> {
    if stabilize != Stabilize::Hinf {
        return Ok(descriptor.into_physical(scale));
    }
    let projected = projected_descriptor(&descriptor)?;
    let mut physical = projected.descriptor.into_physical(scale);
    physical.d = projected.d;
    // D1 s′ + D2 s′² with s′ = s/scale, the variable the pencil was realized in
    physical.d1 = projected.d1.map(|d1| d1 * faer::Scale(1.0 / scale));
    physical.d2 = projected
        .d2
        .map(|d2| d2 * faer::Scale(1.0 / (scale * scale)));
    Ok(physical)
}

/// The least-squares step of the ODE form needs several times more equations than unknowns,
/// or it oscillates between the samples: with fewer, the descriptor model's own response (which
/// interpolates the data) is added between consecutive samples.
pub const EQUATIONS_PER_UNKNOWN: usize = 4;

fn fit_points(
    descriptor: &Descriptor,
    scaled: &[f64],
    values: &[Mat<c64>],
    settings: &OdeSettings,
) -> Result<(Vec<f64>, Vec<Mat<c64>>), Error> {
    let poles = finite_poles(descriptor, settings.cutoff)?;
    let unknowns: usize = poles
        .iter()
        .map(|p| if p.im == 0.0 { 1 } else { 2 })
        .sum::<usize>()
        + settings.polynomial_degree
        + 1;
    if 2 * scaled.len() >= EQUATIONS_PER_UNKNOWN * unknowns {
        return Ok((scaled.to_vec(), values.to_vec()));
    }
    let between: Vec<f64> = fit_grid(scaled, 1.0)
        .into_iter()
        .filter(|w| scaled.binary_search_by(|x| x.total_cmp(w)).is_err())
        .collect();
    let mut omegas = scaled.to_vec();
    let mut fit_values = values.to_vec();
    omegas.extend_from_slice(&between);
    fit_values.extend(descriptor_response(descriptor, &between)?);
    Ok((omegas, fit_values))
}

pub fn ode_settings(options: &RealizeOptions, scale: f64) -> OdeSettings {
    OdeSettings {
        cutoff: options
            .pole_cutoff
            .map_or(DEFAULT_CUTOFF_FACTOR, |c| c / scale),
        stabilize: options.stabilize,
        hinf_refit: options.hinf_refit,
        polynomial_degree: options.polynomial_degree,
        pole_count: None,
        truncate_residues: true,
    }
}

/// The real Loewner pencil of (normalized) data at scaled frequencies, with the partition and
/// directions a realization uses: what the rank decision is taken on.
pub fn loewner_pencil(
    values: &[Mat<c64>],
    scaled: &[f64],
    tangential: Tangential,
    partition: Partition,
    monitor: &dyn Monitor,
) -> Result<LoewnerPencil, Error> {
    let (left, right) = split(scaled.len(), partition);
    let dirs = directions(tangential, values, scaled, &left, &right, SEED);
    let side = |nodes: &[usize], directions| Side {
        omegas: nodes.iter().map(|&k| scaled[k]).collect(),
        values: nodes.iter().map(|&k| &values[k]).collect(),
        directions,
    };
    build_pencil(
        &side(&left, &dirs.left),
        &side(&right, &dirs.right),
        monitor,
    )
}

fn descriptor_realization(
    values: &[Mat<c64>],
    scaled: &[f64],
    tangential: Tangential,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<(Descriptor, Vec<f64>), Error> {
    let pencil = loewner_pencil(values, scaled, tangential, options.partition, monitor)?;
    begin_stage(monitor, "singular values", 0.15)?;
    let rule = RankRule {
        order: options.order,
        tolerance: options.tolerance,
    };
    let bases = projection_bases(
        pencil.horizontal().as_ref(),
        pencil.vertical_transposed().as_ref(),
        rule,
        SEED,
        monitor,
    )?;
    checkpoint(monitor, 0.6)?;
    Ok((
        pencil.project(bases.y.as_ref(), bases.x.as_ref()),
        bases.singular_values,
    ))
}

fn quality(
    model: &RealizedModel,
    response: &Response,
    singular_values: Vec<f64>,
) -> Result<Quality, Error> {
    let values = model
        .evaluator(model.form)
        .eval_imaginary_axis(&response.omegas)?;
    Ok(Quality {
        normalized_error: normalized_error(&response.values, &values)?,
        max_abs_error: max_abs_error(&response.values, &values)?,
        singular_values,
        stable: is_stable(&model.poles(model.form)?),
        ..Quality::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::jacobi::accurate_left_svd;
    use crate::numerics::linalg::svd::dominant_left_subspace;
    use crate::numerics::NoMonitor;

    /// A flexible 3 × 2 model with an input delay (paper 004 §2): irrational, so its Loewner
    /// singular values decay slowly, with no gap for a rank decision to hide in.
    fn delayed(n: usize) -> (Vec<f64>, Vec<Mat<c64>>) {
        let omegas: Vec<f64> = (0..n).map(|k| 0.01 + 40.0 * k as f64 / n as f64).collect();
        let values = omegas
            .iter()
            .map(|&w| {
                let s = c64::new(0.0, w);
                let delay = c64::new((0.2 * w).cos(), -(0.2 * w).sin());
                Mat::from_fn(3, 2, |i, j| {
                    let mut h = c64::new(0.0, 0.0);
                    for mode in 0..12 {
                        let wn = 1.0 + 3.0 * mode as f64;
                        let gain = ((i + 1) as f64 * (mode + j + 1) as f64).sin();
                        h += c64::new(gain, 0.0) / (s * s + s * (0.04 * wn) + wn * wn);
                    }
                    h * delay
                })
            })
            .collect();
        (omegas, values)
    }

    /// The order a tolerance selects on real Loewner pencils (one direction per point, large
    /// enough for the randomized path) equals the count of a dense, accurate SVD of the same
    /// pencil at every tolerance down to 1e-12, and every value down to the tolerance is listed.
    #[test]
    fn rank_equals_the_dense_rank_on_real_pencils() {
        for (n, tangential) in [(700, Tangential::Svd), (1000, Tangential::Random)] {
            let (omegas, values) = delayed(n);
            let scale = frequency_scale(&omegas);
            let scaled: Vec<f64> = omegas.iter().map(|w| w / scale).collect();
            let pencil = loewner_pencil(
                &values,
                &scaled,
                tangential,
                Partition::Alternate,
                &NoMonitor,
            )
            .expect("pencil");
            let horizontal = pencil.horizontal();
            let (_, dense) =
                accurate_left_svd(horizontal.as_ref(), 1e-13, &NoMonitor).expect("dense");
            for tolerance in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
                let expected = dense.iter().filter(|&&s| s > tolerance * dense[0]).count();
                let rule = RankRule {
                    order: None,
                    tolerance,
                };
                let found = dominant_left_subspace(horizontal.as_ref(), rule, SEED, &NoMonitor)
                    .expect("subspace");
                assert_eq!(
                    found.basis.ncols(),
                    expected,
                    "n = {n}, {tangential:?}, tolerance {tolerance:e}"
                );
                let listed = found
                    .sigmas
                    .iter()
                    .filter(|&&s| s > tolerance * found.sigmas[0])
                    .count();
                assert_eq!(listed, expected, "listed values, tolerance {tolerance:e}");
            }
        }
    }
}
