//! Release-mode benchmark of the rank decision and its cost (asserts nothing about time).
//!
//! cargo run --release --features bench --example bench_rank [N ...]
//!
//! For the delayed flexible 3 × 2 set (paper 004 §2) at N = 250 … 4000 frequencies and each
//! direction mode, `realize` with {"tolerance": 1e-8, "form": "descriptor"}: wall time, order
//! and normalized error (computed here from the returned matrices); then the same pencil
//! through a dense, accurate SVD (one-sided Jacobi after faer's SVD): its order at 1e-8, the
//! error of the model projected on its singular vectors, and its time.

#[path = "common/delayed.rs"]
mod delayed;

use std::time::Instant;

use faer::{c64, Mat};

use aerorom::numerics::linalg::jacobi::accurate_left_svd;
use aerorom::numerics::models::evaluate::Evaluator;
use aerorom::numerics::models::metrics::normalized_error;
use aerorom::numerics::models::response::frequency_scale;
use aerorom::numerics::models::scaling::Scaling;
use aerorom::numerics::models::state_space::StateSpace;
use aerorom::numerics::models::tangential::Partition;
use aerorom::numerics::realization::loewner_pencil;
use aerorom::numerics::{realize, Form, FrequencyData, NoMonitor, RealizeOptions, Tangential};

const TOLERANCE: f64 = 1e-8;
/// Pencil rows past which the dense reference (minutes of Jacobi sweeps) is skipped, and block
/// directions (3N × 2N) are not run at all.
const DENSE_ROWS_LIMIT: usize = 3000;

fn error_of(model: &StateSpace, data: &FrequencyData) -> f64 {
    let values = Evaluator::from_state_space(model)
        .eval_imaginary_axis(&data.angular_frequencies())
        .expect("evaluation");
    normalized_error(&data.samples[0].values, &values).expect("finite")
}

/// The pencil `realize` builds (normalized data, scaled frequencies, the same directions),
/// projected on the leading singular vectors of a dense accurate SVD of each side.
fn dense_reference(data: &FrequencyData, tangential: Tangential) -> (usize, f64, f64) {
    let started = Instant::now();
    let omegas = data.angular_frequencies();
    let scale = frequency_scale(&omegas);
    let scaled: Vec<f64> = omegas.iter().map(|w| w / scale).collect();
    let units = Scaling::of(&data.samples[0].values);
    let values: Vec<Mat<c64>> = data.samples[0]
        .values
        .iter()
        .map(|h| units.normalize(h))
        .collect();
    let pencil = loewner_pencil(
        &values,
        &scaled,
        tangential,
        Partition::Alternate,
        &NoMonitor,
    )
    .expect("pencil");
    let (y, sigmas) =
        accurate_left_svd(pencil.horizontal().as_ref(), TOLERANCE / 10.0, &NoMonitor).expect("svd");
    let (x, _) = accurate_left_svd(
        pencil.vertical_transposed().as_ref(),
        TOLERANCE / 10.0,
        &NoMonitor,
    )
    .expect("svd");
    let order = sigmas
        .iter()
        .filter(|&&s| s > TOLERANCE * sigmas[0])
        .count();
    let descriptor = pencil.project(y.subcols(0, order), x.subcols(0, order));
    let model = units.restore_state_space(descriptor.into_physical(scale));
    let seconds = started.elapsed().as_secs_f64();
    (order, error_of(&model, data), seconds)
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![250, 500, 1000, 2000, 4000]
    } else {
        sizes
    };
    println!("N\tdirections\tseconds\torder\terror\tdense order\tdense error\tdense seconds");
    for &n in &sizes {
        let data = delayed::delayed_flexible(n);
        for tangential in [Tangential::Block, Tangential::Random, Tangential::Svd] {
            let rows = if tangential == Tangential::Block {
                3 * n
            } else {
                n
            };
            if rows > DENSE_ROWS_LIMIT && tangential == Tangential::Block {
                println!(
                    "{n}\t{tangential:?}\t(skipped: a {} × {} pencil)",
                    3 * n,
                    2 * n
                );
                continue;
            }
            let options = RealizeOptions {
                tangential,
                tolerance: TOLERANCE,
                form: Form::Descriptor,
                ..Default::default()
            };
            let started = Instant::now();
            let model = realize(&data, &options, &NoMonitor).expect("realization");
            let seconds = started.elapsed().as_secs_f64();
            let order = model.descriptor.as_ref().map_or(0, |d| d.order());
            let error = error_of(&model.state_space(Form::Descriptor), &data);
            let dense = if rows > DENSE_ROWS_LIMIT {
                "-\t-\t-".to_string()
            } else {
                let (o, e, t) = dense_reference(&data, tangential);
                format!("{o}\t{e:.2e}\t{t:.2}")
            };
            println!("{n}\t{tangential:?}\t{seconds:.2}\t{order}\t{error:.2e}\t{dense}");
        }
    }
}
