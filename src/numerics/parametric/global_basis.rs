//! Global basis (paper 000 §3.3, after Yue, Feng and Benner 2019): one partition and one set of
//! tangential directions for every training Mach, one left and one right basis from the SVDs of
//! the horizontally and vertically stacked local pencils, every local quadruple projected onto
//! them (eq. 7), and the projected matrices interpolated in Mach (eq. 10).

use faer::{c64, Mat};

use crate::numerics::linalg::svd::RankRule;
use crate::numerics::models::loewner::{build_pencil, concat_columns, projection_bases, Side};
use crate::numerics::models::poles::{finite_poles, pole_multiplicity};
use crate::numerics::models::scaling::Scaling;
use crate::numerics::models::state_space::Descriptor;
use crate::numerics::models::tangential::{directions, resolve, split};
use crate::numerics::monitor::checkpoint;
use crate::numerics::parametric::ParametricModel;
use crate::numerics::realization::ode_settings;
use crate::numerics::{Error, Monitor};

const SEED: u64 = 0x610B_A1BA_5150_0001;

pub fn build(model: &mut ParametricModel, monitor: &dyn Monitor) -> Result<(), Error> {
    let scaled: Vec<f64> = model.omegas.iter().map(|w| w / model.scale).collect();
    let options = &model.options;
    let (left, right) = split(scaled.len(), options.partition);
    let tangential = resolve(
        options.tangential,
        &scaled,
        &left,
        &right,
        model.n_outputs(),
        model.n_inputs(),
    );
    // common directions: from the Mach-averaged data, so that none of the training Mach values
    // is preferred
    // one scaling for every Mach value, so that the local realizations stay comparable; one
    // factor for all channels (`Scaling::uniform` says why)
    let all: Vec<Mat<c64>> = model.samples.iter().flatten().cloned().collect();
    let units = Scaling::of(&all).uniform();
    let normalized: Vec<Vec<Mat<c64>>> = model
        .samples
        .iter()
        .map(|values| values.iter().map(|h| units.normalize(h)).collect())
        .collect();
    let reference = mean_response(&normalized);
    let dirs = directions(tangential, &reference, &scaled, &left, &right, SEED);
    let mut pencils = Vec::with_capacity(normalized.len());
    for (l, values) in normalized.iter().enumerate() {
        let side = |nodes: &[usize], directions| Side {
            omegas: nodes.iter().map(|&k| scaled[k]).collect(),
            values: nodes.iter().map(|&k| &values[k]).collect(),
            directions,
        };
        pencils.push(build_pencil(
            &side(&left, &dirs.left),
            &side(&right, &dirs.right),
            monitor,
        )?);
        checkpoint(monitor, 0.3 * (l + 1) as f64 / normalized.len() as f64)?;
    }
    let horizontal: Vec<_> = pencils
        .iter()
        .flat_map(|p| [p.l.as_ref(), p.ls.as_ref()])
        .collect();
    let vertical: Vec<_> = pencils
        .iter()
        .flat_map(|p| [p.l.transpose(), p.ls.transpose()])
        .collect();
    let rule = RankRule {
        order: options.order,
        tolerance: options.tolerance,
    };
    let bases = projection_bases(
        concat_columns(&horizontal).as_ref(),
        concat_columns(&vertical).as_ref(),
        rule,
        SEED,
        monitor,
    )?;
    checkpoint(monitor, 0.6)?;
    model.local = pencils
        .iter()
        .map(|p| p.project(bases.y.as_ref(), bases.x.as_ref()))
        .collect();
    model.singular_values = bases.singular_values;
    let cutoff = ode_settings(options, model.scale).cutoff;
    let mut most = 0;
    for local in &model.local {
        most = most.max(pole_multiplicity(&finite_poles(local, cutoff)?));
    }
    model.pole_count = Some(most);
    model.units = Some(units);
    Ok(())
}

fn mean_response(samples: &[Vec<Mat<c64>>]) -> Vec<Mat<c64>> {
    let count = samples.len() as f64;
    (0..samples[0].len())
        .map(|k| {
            let (n_y, n_u) = (samples[0][k].nrows(), samples[0][k].ncols());
            Mat::from_fn(n_y, n_u, |i, j| {
                samples.iter().map(|s| s[k][(i, j)]).sum::<c64>() / count
            })
        })
        .collect()
}

/// Ψ(M) = Σ_l φ_l(M) Ψ_l for Ψ ∈ {E, A, B, C} (eq. 10).
pub fn interpolate(local: &[Descriptor], phi: &[f64]) -> Descriptor {
    let combine = |pick: &dyn Fn(&Descriptor) -> &Mat<f64>| {
        let first = pick(&local[0]);
        let mut out = Mat::<f64>::zeros(first.nrows(), first.ncols());
        for (d, &w) in local.iter().zip(phi) {
            if w != 0.0 {
                out += pick(d) * faer::Scale(w);
            }
        }
        out
    };
    Descriptor {
        e: combine(&|d| &d.e),
        a: combine(&|d| &d.a),
        b: combine(&|d| &d.b),
        c: combine(&|d| &d.c),
    }
}
