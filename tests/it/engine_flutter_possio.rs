//! Paper 000's typical section with a trailing-edge flap (§2) on the Possio data: flutter at
//! Mach 0.15 and 0.52 from a global-basis model of possio_train.json (state-space eigenvalues)
//! and from p-k on possio_check.json, and at half the flutter speed the response to the
//! paper's torque pulse (§5) by `simulate` against the frequency-domain solution of the
//! equations of motion with the sampled forces, computed here (per-frequency solve, FFT).

// index loops read like the textbook elimination and recursion they check
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

use crate::support::{load_dataset, read_data};

use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::aeroelastic::analysis::FlutterCase;
use aerorom::numerics::aeroelastic::crossings::CrossingKind;
use aerorom::numerics::aeroelastic::{Flight, StructureInput};
use aerorom::numerics::jobs::{self, AeroelasticJob, FlutterJob, FlutterMethod};
use aerorom::numerics::models::evaluate::Evaluator;
use aerorom::numerics::models::simulate::simulate;
use aerorom::numerics::models::state_space::TimeDomain;
use aerorom::numerics::{Form, NoMonitor};

const PI: f64 = std::f64::consts::PI;

// Paper 000 §2: Theodorsen's (1935) standard values, structural matrices divided by m·b².
const A_BAR: f64 = -0.2;
const C_BAR: f64 = 0.6;
const X_THETA: f64 = 0.2;
const X_BETA: f64 = 0.002;
const R_THETA2: f64 = 0.5;
const R_BETA2: f64 = 0.02;
const KAPPA: f64 = 0.083;
const OMEGA_H: f64 = 60.7;
const OMEGA_THETA: f64 = 100.0;
const OMEGA_BETA: f64 = 90.0;
const B: f64 = 0.5;
/// Q_a = κU²/(πb²)·diag(−1, 2, 2)·[c_l, c_mθ, c_mβ] is q·diag(output_scale)·H with
/// q = ρU²/2 when ρ = 2κ/(πb²) and output_scale = [−1, 2, 2] (the README says so too).
const OUTPUT_SCALE: [f64; 3] = [-1.0, 2.0, 2.0];

fn density() -> f64 {
    2.0 * KAPPA / (PI * B * B)
}

fn mass() -> Mat<f64> {
    let r_star = R_BETA2 + (C_BAR - A_BAR) * X_BETA;
    let m = [
        [1.0, X_THETA, X_BETA],
        [X_THETA, R_THETA2, r_star],
        [X_BETA, r_star, R_BETA2],
    ];
    Mat::from_fn(3, 3, |i, j| m[i][j])
}

fn stiffness() -> Mat<f64> {
    let k = [
        OMEGA_H * OMEGA_H,
        R_THETA2 * OMEGA_THETA * OMEGA_THETA,
        R_BETA2 * OMEGA_BETA * OMEGA_BETA,
    ];
    Mat::from_fn(3, 3, |i, j| if i == j { k[i] } else { 0.0 })
}

fn structure() -> StructureInput {
    StructureInput {
        mass: mass(),
        stiffness: stiffness(),
        damping: None,
        damping_ratios: None,
        output_scale: Some(OUTPUT_SCALE.to_vec()),
    }
}

const MACHS: [f64; 2] = [0.15, 0.52];
/// Steps of the record compared (6 s): the undamped flap mode is weakly unstable at half the
/// bending–torsion flutter speed in this data (g ≈ +0.004 at Mach 0.15 by both methods), so
/// over a long record its growth, from the pulse's tiny content at its frequency, would
/// dominate the simulation, and the two-sided frequency-domain solution has no growing
/// term. The heave and pitch modes have decayed by e^{-15} in 6 s.
const COMPARED: usize = 500;

fn flutter_job(method: FlutterMethod) -> FlutterJob {
    FlutterJob {
        structure: structure(),
        reference_length: B,
        densities: vec![density()],
        velocities: (0..75).map(|i| 30.0 + 5.0 * i as f64).collect(),
        machs: MACHS.to_vec(),
        method,
        tolerance: 1e-8,
    }
}

/// 4-point Lagrange interpolation of the sampled H(ik) in k and its k-derivative (clamped
/// to the sampled range: below the first sample k = 1e-4, H is its value there).
fn interpolate(k_samples: &[f64], values: &[Mat<c64>], k: f64) -> (Mat<c64>, Mat<c64>) {
    let n = k_samples.len();
    let inside = k >= k_samples[0];
    let k = k.clamp(k_samples[0], k_samples[n - 1]);
    let m = k_samples.partition_point(|&x| x <= k).clamp(2, n - 2);
    let nodes = [m - 2, m - 1, m, m + 1];
    let (rows, cols) = (values[0].nrows(), values[0].ncols());
    let mut value = Mat::<c64>::zeros(rows, cols);
    let mut slope = Mat::<c64>::zeros(rows, cols);
    for &a in &nodes {
        let others: Vec<usize> = nodes.iter().copied().filter(|&b| b != a).collect();
        let denominator: f64 = others
            .iter()
            .map(|&b| k_samples[a] - k_samples[b])
            .product();
        let w: f64 = others.iter().map(|&b| k - k_samples[b]).product::<f64>() / denominator;
        let dw: f64 = (0..3)
            .map(|skip| {
                others
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != skip)
                    .map(|(_, &b)| k - k_samples[b])
                    .product::<f64>()
            })
            .sum::<f64>()
            / denominator;
        value += &values[a] * faer::Scale(c64::new(w, 0.0));
        slope += &values[a] * faer::Scale(c64::new(if inside { dw } else { 0.0 }, 0.0));
    }
    (value, slope)
}

fn normalized_l2(reference: &[f64], other: &[f64]) -> f64 {
    let diff: f64 = reference
        .iter()
        .zip(other)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    diff / reference.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// The displacements [h/b, θ, β](t_n) for the flap torque `inputs` (column 2) from the
/// equations of motion on the line Re s = σ (exponential window, so that a weakly unstable
/// mode is causal): (M s² + K − q·diag(scale)·H(s̄)) ξ(s) = [0, 0, T(s)] at s = σ + iω_j,
/// `forces(k)` = H at s̄ = (σ + iω_j)·b/V with k = ω_j b/V, T(s) the spectrum of the
/// piecewise-linear input the simulation sees (DFT of e^{−σt_n}T(t_n) × (sinh(sh/2)/(sh/2))²),
/// then ξ(t_n) = e^{σt_n}·IFFT.
fn frequency_domain(
    inputs: &[Vec<f64>],
    h: f64,
    sigma: f64,
    velocity: f64,
    forces: &dyn Fn(f64) -> Mat<c64>,
) -> Vec<Vec<f64>> {
    let n = inputs.len();
    let q = 0.5 * density() * velocity * velocity;
    let (mm, kk) = (mass(), stiffness());
    let mut spectrum: Vec<c64> = inputs
        .iter()
        .enumerate()
        .map(|(i, u)| c64::new(u[2] * (-sigma * i as f64 * h).exp(), 0.0))
        .collect();
    fft(&mut spectrum, false);
    let mut outputs = vec![vec![c64::new(0.0, 0.0); n]; 3];
    for j in 0..=n / 2 {
        let omega = 2.0 * PI * j as f64 / (n as f64 * h);
        let s = c64::new(sigma, omega);
        let hs = forces(omega * B / velocity);
        let x = s * (0.5 * h);
        let hold = (x.sinh() / x).powi(2);
        let a: [[c64; 3]; 3] = std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                s * s * mm[(r, c)] + kk[(r, c)] - hs[(r, c)] * (q * OUTPUT_SCALE[r])
            })
        });
        let xi = solve3(
            a,
            [c64::new(0.0, 0.0), c64::new(0.0, 0.0), spectrum[j] * hold],
        );
        for r in 0..3 {
            outputs[r][j] = xi[r];
            if j > 0 && j < n / 2 {
                outputs[r][n - j] = xi[r].conj();
            }
        }
    }
    outputs
        .into_iter()
        .map(|mut column| {
            fft(&mut column, true);
            column
                .iter()
                .enumerate()
                .map(|(i, z)| z.re * (sigma * i as f64 * h).exp() / n as f64)
                .collect()
        })
        .collect()
}

/// Radix-2 FFT, sign −1 forward (len a power of 2).
fn fft(x: &mut [c64], inverse: bool) {
    let n = x.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            x.swap(i, j);
        }
    }
    let sign = if inverse { 1.0 } else { -1.0 };
    let mut len = 2;
    while len <= n {
        let w = c64::new(0.0, sign * 2.0 * PI / len as f64).exp();
        for start in (0..n).step_by(len) {
            let mut wk = c64::new(1.0, 0.0);
            for t in 0..len / 2 {
                let (a, b) = (x[start + t], x[start + t + len / 2] * wk);
                x[start + t] = a + b;
                x[start + t + len / 2] = a - b;
                wk *= w;
            }
        }
        len <<= 1;
    }
}

/// 3 × 3 complex solve by Gaussian elimination with partial pivoting.
fn solve3(mut a: [[c64; 3]; 3], mut b: [c64; 3]) -> [c64; 3] {
    for col in 0..3 {
        let p = (col..3)
            .max_by(|&x, &y| a[x][col].norm().total_cmp(&a[y][col].norm()))
            .unwrap();
        a.swap(col, p);
        b.swap(col, p);
        for r in col + 1..3 {
            let f = a[r][col] / a[col][col];
            for c in col..3 {
                let v = a[col][c];
                a[r][c] -= f * v;
            }
            let v = b[col];
            b[r] -= f * v;
        }
    }
    let mut x = [c64::new(0.0, 0.0); 3];
    for r in (0..3).rev() {
        let mut s = b[r];
        for c in r + 1..3 {
            s -= a[r][c] * x[c];
        }
        x[r] = s / a[r][r];
    }
    x
}

/// Paper 000 §5: T̄(t) = 4(t/t₀)² e^{2 − 1/(1 − t/t₀)} on [0, t₀), 0 after.
fn torque(t: f64) -> f64 {
    const T0: f64 = 0.6;
    let x = t / T0;
    if x >= 1.0 {
        0.0
    } else {
        4.0 * x * x * (2.0 - 1.0 / (1.0 - x)).exp()
    }
}

#[test]
fn possio_flap_section_flutter_and_torque_pulse_response() {
    let dataset = load_dataset("possio_train.json");
    let realize = |options: serde_json::Value| {
        let options = parse_realize_options(Some(&options)).expect("options");
        run_realize(&dataset, &options, &NoMonitor)
            .expect("global-basis model")
            .to_model()
            .expect("engine model")
    };
    // paper 000 §4.2: global basis, σ cut-off 1e-6. The flutter roots from its descriptor
    // form (the improper part in its infinite eigenvalues); the time response needs an ODE
    // form, with the paper's infinite-pole tolerance 2 (poles beyond |s̄| = 2 go into the
    // polynomial part: with the default cut-off the polynomial part of this model is
    // O(1e6) and cancels against its poles, exact on the data but not beyond k = 2.2). The
    // interpolated realization at Mach 0.52 has unstable poles inside the band (a real one at
    // s̄ = 0.21): reflected and left there (`mirror`) the ODE form is 1.6 % off the check data
    // and θ 4.3 % off its solution; `relocate` lets the reflected poles move (0.6 %, θ 1.7 %).
    let descriptor = realize(serde_json::json!(
        {"parametric": {"method": "global_basis"}, "tolerance": 1e-6, "form": "descriptor"}
    ));
    let model = realize(serde_json::json!(
        {"parametric": {"method": "global_basis"}, "tolerance": 1e-6, "pole_cutoff": 2.0,
         "stabilize": "relocate"}
    ));
    let check = load_dataset("possio_check.json");
    let ss = jobs::flutter_model(
        &descriptor,
        &flutter_job(FlutterMethod::StateSpace),
        &NoMonitor,
    )
    .expect("state-space flutter");
    let pk = jobs::flutter_data(&check.data, &flutter_job(FlutterMethod::Pk), &NoMonitor)
        .expect("p-k flutter");
    let raw = read_data("possio_check.json");
    let k_samples: Vec<f64> = raw["frequencies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();

    for (m, mach) in MACHS.iter().enumerate() {
        // every flutter crossing, by both methods, in the same order of velocity
        let flutters = |case: &FlutterCase| -> Vec<(usize, f64, f64)> {
            case.crossings
                .iter()
                .filter(|c| c.kind == CrossingKind::Flutter)
                .map(|c| (c.mode, c.velocity, c.frequency_hz))
                .collect()
        };
        let (by_ss, by_pk) = (flutters(&ss.cases[m]), flutters(&pk.cases[m]));
        for ((mode, v_ss, f_ss), (_, v_pk, f_pk)) in by_ss.iter().zip(&by_pk) {
            let what = if *mode == 2 {
                "flap"
            } else {
                "bending-torsion"
            };
            println!(
                "Mach {mach} {what} flutter: state space V_F = {v_ss:.4} m/s, f_F = {f_ss:.4} \
                 Hz; p-k V_F = {v_pk:.4} m/s, f_F = {f_pk:.4} Hz"
            );
            assert!(
                (v_ss - v_pk).abs() < 0.01 * v_pk,
                "Mach {mach}: {v_ss} vs {v_pk}"
            );
            assert!(
                (f_ss - f_pk).abs() < 0.01 * f_pk,
                "Mach {mach}: {f_ss} vs {f_pk}"
            );
        }
        assert!(
            !by_pk.is_empty() && by_ss.len() == by_pk.len(),
            "Mach {mach}: {by_ss:?} vs {by_pk:?}"
        );

        // The torque pulse at half the bending–torsion flutter speed (heave and pitch, modes
        // 0 and 1 in vacuo; at Mach 0.52 the undamped flap mode 2 flutters first, at a speed
        // whose half puts its reduced frequency beyond the sampled k = 2.2).
        let v_f = by_pk
            .iter()
            .find(|(mode, _, _)| *mode < 2)
            .map(|(_, v, _)| *v)
            .expect("bending-torsion flutter in the range");
        let velocity = 0.5 * v_f;
        let flight = Flight {
            reference_length: B,
            density: density(),
            velocity,
        };
        let job = AeroelasticJob {
            structure: structure(),
            flight,
            mach: Some(*mach),
        };
        let aeroelastic = jobs::aeroelastic(&model, &job, &NoMonitor).expect("aeroelastic model");
        let system = aeroelastic
            .instance(None, Some(Form::Ode))
            .expect("ode form")
            .state_space;
        let h = 0.012;
        let n = 4096;
        // inputs: the generalized forces (no external input): the torque on the flap
        let inputs: Vec<Vec<f64>> = (0..n)
            .map(|i| vec![0.0, 0.0, torque(i as f64 * h)])
            .collect();
        let response =
            simulate(&system, TimeDomain::Continuous, h, &inputs, None).expect("time response");

        // Frequency domain on the line Re s = σ (exponential window): the undamped flap mode
        // is weakly unstable here (see COMPARED), so the plain inverse FFT would give the
        // two-sided, not the causal, response. With σ above every growth rate,
        // (M s² + K − q·diag(scale)·H(s̄)) ξ(s) = [0, 0, T(s)] at s = σ + iω_j, s̄ = s·b/V,
        // H continued off the sampled axis to first order, H(ε + ik) ≈ H(ik) − iε·dH/dk
        // (Cauchy–Riemann), ε = σb/V; T(s) the spectrum of the piecewise-linear input the
        // simulation sees: DFT of e^{−σt_n}T(t_n) × h·(sinh(sh/2)/(sh/2))² / h; then
        // ξ(t_n) = e^{σt_n}·IFFT.
        let growth = system
            .a
            .eigen()
            .expect("eigenvalues of the aeroelastic state matrix")
            .S()
            .column_vector()
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max);
        let sigma = (2.0 * growth).max(0.1);
        println!("Mach {mach}: largest growth rate {growth:.4} 1/s, window σ = {sigma:.4} 1/s");
        let values: Vec<Mat<c64>> = check.data.samples[m].values.clone();
        let epsilon = sigma * B / velocity;
        let from_data = frequency_domain(&inputs, h, sigma, velocity, &|k: f64| {
            let (hk, slope) = interpolate(&k_samples, &values, k);
            &hk - &slope * faer::Scale(c64::new(0.0, epsilon))
        });
        // the same with the aerodynamic model's own H(ε + ik): simulate and the assembly
        // are exact for the model, whatever the model's own error against the data
        let aero = model
            .instance(Some(*mach), None)
            .expect("aerodynamic instance")
            .state_space;
        let evaluator = Evaluator::from_state_space(&aero);
        let from_model = frequency_domain(&inputs, h, sigma, velocity, &|k: f64| {
            evaluator
                .eval(c64::new(epsilon, k))
                .expect("the model's response")
        });
        for (r, name) in ["h/b", "θ", "β"].iter().enumerate() {
            let simulated: Vec<f64> = response.outputs[..COMPARED].iter().map(|y| y[r]).collect();
            let data = normalized_l2(&from_data[r][..COMPARED], &simulated);
            let exact = normalized_l2(&from_model[r][..COMPARED], &simulated);
            println!(
                "Mach {mach}, V = {velocity:.3} m/s: {name} normalized L2 difference from the \
                 data's solution {data:.3e}, from the model's {exact:.3e}"
            );
            assert!(exact < 1e-3, "Mach {mach}: {name}: {exact}");
            assert!(data < 0.02, "Mach {mach}: {name}: {data}");
        }
    }
}

/// The lowest flutter crossing of a case among `modes`: (speed, frequency).
fn boundary_point(case: &FlutterCase, modes: &[usize]) -> Option<(f64, f64)> {
    case.crossings
        .iter()
        .filter(|c| c.kind == CrossingKind::Flutter && modes.contains(&c.mode))
        .map(|c| (c.velocity, c.frequency_hz))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Issue 26 item 4: the flutter boundary over 10 training Mach numbers (every other one of
/// possio_train.json, 0.1 to 0.7) from a 12-state common-pole model (state-space
/// eigenvalues of one job with the list of Mach numbers) agrees with p-k on the training
/// samples themselves at those Mach numbers within 1 % in speed and frequency: the
/// bending–torsion flutter (modes 0 and 1, the flutter speed of paper 000 §2). The undamped
/// flap mode (mode 2) is printed, not compared: from Mach 0.35 its g crosses zero between 30
/// and 50 m/s while staying within a few 1e-3 of it (as the test above notes), so where it
/// crosses is decided by digits of g that neither the model nor p-k on 31 sampled k resolves
/// to 1 % (they differ by 2–6 % there).
#[test]
fn common_pole_flutter_boundary_over_mach_agrees_with_pk_on_the_data() {
    let dataset = load_dataset("possio_train.json");
    let raw = read_data("possio_train.json");
    let machs: Vec<f64> = (0..10)
        .map(|k| raw["samples"][2 * k]["mach"].as_f64().unwrap())
        .collect();
    let options = parse_realize_options(Some(&serde_json::json!(
        {"parametric": {"method": "common_poles"}, "states": 12, "validation": false}
    )))
    .expect("options");
    let model = run_realize(&dataset, &options, &NoMonitor)
        .expect("common-pole model")
        .to_model()
        .expect("engine model");
    let job = |method| FlutterJob {
        machs: machs.clone(),
        ..flutter_job(method)
    };
    let clock = std::time::Instant::now();
    let ss = jobs::flutter_model(&model, &job(FlutterMethod::StateSpace), &NoMonitor)
        .expect("state-space flutter");
    println!(
        "state-space flutter over 10 Mach numbers: {:?}",
        clock.elapsed()
    );
    let pk = jobs::flutter_data(&dataset.data, &job(FlutterMethod::Pk), &NoMonitor)
        .expect("p-k flutter");
    assert_eq!(ss.cases.len(), 10);
    for (m, mach) in machs.iter().enumerate() {
        assert_eq!(ss.cases[m].mach, Some(*mach));
        let flap = |case: &FlutterCase| boundary_point(case, &[2]);
        println!(
            "Mach {mach:.4}: flap-mode crossing (not compared) common poles {:?}, p-k {:?}",
            flap(&ss.cases[m]),
            flap(&pk.cases[m])
        );
        let (v_ss, f_ss) = boundary_point(&ss.cases[m], &[0, 1]).expect("flutter from the model");
        let (v_pk, f_pk) = boundary_point(&pk.cases[m], &[0, 1]).expect("flutter by p-k");
        println!(
            "Mach {mach:.4}: common poles V_F = {v_ss:.3} m/s, f_F = {f_ss:.3} Hz; p-k on the \
             data V_F = {v_pk:.3} m/s, f_F = {f_pk:.3} Hz"
        );
        assert!(
            (v_ss - v_pk).abs() < 0.01 * v_pk,
            "Mach {mach}: {v_ss} vs {v_pk}"
        );
        assert!(
            (f_ss - f_pk).abs() < 0.01 * f_pk,
            "Mach {mach}: {f_ss} vs {f_pk}"
        );
    }
}
