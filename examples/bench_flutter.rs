//! Flutter sweep timing (issue 22): a 10-mode structure with a 30-state aerodynamic model
//! (Roger form, three lags per coordinate, Q(s̄) = D0 + D1 s̄ + D2 s̄² + Σ_j A_j s̄/(s̄ + γ_j)),
//! 100 velocities, by the state-space eigenvalues and by p-k on the model sampled at 30
//! reduced frequencies.
//!
//!     cargo run --release --features bench --example bench_flutter

use std::time::Instant;

use aerorom::numerics::aeroelastic::StructureInput;
use aerorom::numerics::jobs::{flutter_data, flutter_model, FlutterJob, FlutterMethod};
use aerorom::numerics::linalg::rng::Rng;
use aerorom::numerics::model::{LinearModel, Model};
use aerorom::numerics::models::evaluate::Evaluator;
use aerorom::numerics::models::state_space::TimeDomain;
use aerorom::numerics::{Form, FrequencyData, FrequencyUnit, NoMonitor, Sample, StateSpace};
use faer::{c64, Mat};

const MODES: usize = 10;
const LAGS: [f64; 3] = [0.2, 0.6, 1.5];

fn symmetric(rng: &mut Rng, scale: f64) -> Mat<f64> {
    let m = Mat::from_fn(MODES, MODES, |_, _| rng.normal());
    Mat::from_fn(MODES, MODES, |i, j| {
        scale * (0.5 * (m[(i, j)] + m[(j, i)]) + if i == j { 1.0 } else { 0.0 })
    })
}

fn main() {
    let mut rng = Rng::new(22);
    // Roger: x_j' = −γ_j x_j + s̄·u … realized as x_j' = −γ_j x_j + u, force A_j(u − γ_j x_j)
    let n = MODES * LAGS.len();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, MODES);
    let mut c = Mat::<f64>::zeros(MODES, n);
    let mut d = -&symmetric(&mut rng, 0.5);
    for (j, gamma) in LAGS.iter().enumerate() {
        let aj = Mat::from_fn(MODES, MODES, |_, _| 0.1 * rng.normal());
        for i in 0..MODES {
            a[(j * MODES + i, j * MODES + i)] = -gamma;
            b[(j * MODES + i, i)] = 1.0;
        }
        for r in 0..MODES {
            for col in 0..MODES {
                c[(r, j * MODES + col)] = -gamma * aj[(r, col)];
                d[(r, col)] += aj[(r, col)];
            }
        }
    }
    let aero = StateSpace {
        e: None,
        a,
        b,
        c,
        d,
        d1: Some(-&symmetric(&mut rng, 0.3)),
        d2: Some(-&symmetric(&mut rng, 0.05)),
    };
    let model = Model::Linear(LinearModel {
        time: TimeDomain::Continuous,
        unit: FrequencyUnit::Reduced,
        form: Form::Ode,
        ode: Some(aero.clone()),
        descriptor: None,
        quality: None,
    });
    let omega: Vec<f64> = (0..MODES)
        .map(|i| std::f64::consts::TAU * (2.0 + 2.0 * i as f64))
        .collect();
    let structure = StructureInput {
        mass: Mat::identity(MODES, MODES),
        stiffness: Mat::from_fn(
            MODES,
            MODES,
            |i, j| {
                if i == j {
                    omega[i] * omega[i]
                } else {
                    0.0
                }
            },
        ),
        damping: None,
        damping_ratios: Some(vec![0.01; MODES]),
        output_scale: None,
    };
    let job = |method| FlutterJob {
        structure: structure.clone(),
        reference_length: 1.0,
        densities: vec![1.225],
        velocities: (0..100).map(|i| 20.0 + 3.0 * i as f64).collect(),
        machs: Vec::new(),
        method,
        tolerance: 1e-6,
    };
    let evaluator = Evaluator::from_state_space(&aero);
    let k: Vec<f64> = (0..30).map(|i| 2.5 * i as f64 / 29.0).collect();
    let data = FrequencyData {
        unit: FrequencyUnit::Reduced,
        samples: vec![Sample {
            mach: None,
            values: k
                .iter()
                .map(|&k| evaluator.eval(c64::new(0.0, k)).expect("response"))
                .collect(),
        }],
        frequencies: k,
        warnings: Vec::new(),
    };

    let start = Instant::now();
    let ss = flutter_model(&model, &job(FlutterMethod::StateSpace), &NoMonitor).expect("ss");
    let t_ss = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let pk = flutter_data(&data, &job(FlutterMethod::Pk), &NoMonitor).expect("pk");
    let t_pk = start.elapsed().as_secs_f64();
    println!(
        "{MODES} modes, {n} aerodynamic states, 100 velocities: state space {t_ss:.3} s ({} \
         crossings), p-k on 30 samples {t_pk:.3} s ({} crossings, warnings {:?})",
        ss.cases[0].crossings.len(),
        pk.cases[0].crossings.len(),
        pk.warnings
    );
    for (label, case) in [("state space", &ss.cases[0]), ("p-k", &pk.cases[0])] {
        for c in case.crossings.iter().take(4) {
            println!(
                "  {label}: {} mode {} at V = {:.3}, f = {:.3} Hz",
                c.kind.as_str(),
                c.mode,
                c.velocity,
                c.frequency_hz
            );
        }
    }
}
