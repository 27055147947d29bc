//! Flutter by state-space eigenvalues and by p-k against answers computed here: the typical
//! section with Theodorsen's exact C(k) (Bessel functions by quadrature, the classical flutter
//! determinant solved in the test), and a constructed pair of modes whose frequencies cross.

use faer::{c64, Mat};

use aerorom::numerics::aeroelastic::analysis::FlutterCase;
use aerorom::numerics::aeroelastic::crossings::CrossingKind;
use aerorom::numerics::aeroelastic::StructureInput;
use aerorom::numerics::jobs::{self, FlutterJob, FlutterMethod, RealizeJob};
use aerorom::numerics::model::{LinearModel, Model};
use aerorom::numerics::models::state_space::TimeDomain;
use aerorom::numerics::{
    Error, Form, FrequencyData, FrequencyUnit, NoMonitor, RealizeOptions, Sample, StateSpace,
};

const PI: f64 = std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Theodorsen's function from Bessel functions of the first and second kind, by quadrature of
// their integral representations (Watson §6.21, Abramowitz & Stegun 9.1.21-22).

/// Composite Simpson's rule with `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut sum = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(a + i as f64 * h);
    }
    sum * h / 3.0
}

/// J_n(x) = (1/π)∫₀^π cos(nτ − x sin τ) dτ.
fn bessel_j(n: i32, x: f64) -> f64 {
    let nf = f64::from(n);
    simpson(|t| (nf * t - x * t.sin()).cos(), 0.0, PI, 2000) / PI
}

/// Y_n(x) = (1/π)∫₀^π sin(x sin τ − nτ) dτ − (1/π)∫₀^∞ (e^{nt} + (−1)ⁿe^{−nt}) e^{−x sinh t} dt.
fn bessel_y(n: i32, x: f64) -> f64 {
    let nf = f64::from(n);
    let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
    let first = simpson(|t| (x * t.sin() - nf * t).sin(), 0.0, PI, 2000) / PI;
    // e^{−x sinh t} < e^{−60} beyond t = asinh(60/x)
    let end = (60.0 / x).asinh() + 1.0;
    let second = simpson(
        |t| ((nf * t).exp() + sign * (-nf * t).exp()) * (-x * t.sinh()).exp(),
        0.0,
        end,
        20_000,
    ) / PI;
    first - second
}

/// C(k) = H₁⁽²⁾(k) / (H₁⁽²⁾(k) + i H₀⁽²⁾(k)), H_n⁽²⁾ = J_n − i Y_n.
fn theodorsen(k: f64) -> c64 {
    if k == 0.0 {
        return c64::new(1.0, 0.0);
    }
    let h0 = c64::new(bessel_j(0, k), -bessel_y(0, k));
    let h1 = c64::new(bessel_j(1, k), -bessel_y(1, k));
    h1 / (h1 + c64::new(0.0, 1.0) * h0)
}

/// The tabulated values of F + iG (Bisplinghoff, Ashley & Halfman, table 5-1) check the
/// quadrature before anything depends on it.
#[test]
fn theodorsen_function_matches_its_table() {
    for (k, f, g) in [
        (0.1, 0.8319, -0.1723),
        (0.5, 0.5979, -0.1507),
        (1.0, 0.5394, -0.1003),
    ] {
        let c = theodorsen(k);
        assert!(
            (c.re - f).abs() < 1e-4 && (c.im - g).abs() < 1e-4,
            "C({k}) = {c}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// The Hodges–Pierce typical section (Hodges & Pierce, "Introduction to Structural Dynamics and
// Aeroelasticity", §5.5): a = −1/5, x_θ = 1/10, μ = 20, r² = 6/25, ω_h/ω_θ = 2/5, in physical
// units with b = 0.75 m, ω_θ = 40 rad/s, ρ = 1.1 kg/m³. Coordinates [h/b, θ] (h down, θ nose up).

const A: f64 = -0.2;
const X_THETA: f64 = 0.1;
const MU: f64 = 20.0;
const R2: f64 = 6.0 / 25.0;
const SIGMA: f64 = 0.4;
const B: f64 = 0.75;
const OMEGA_THETA: f64 = 40.0;
const RHO: f64 = 1.1;

fn mass_per_span() -> f64 {
    MU * PI * RHO * B * B
}

fn section_mass() -> Mat<f64> {
    let mb2 = mass_per_span() * B * B;
    Mat::from_fn(2, 2, |i, j| mb2 * [[1.0, X_THETA], [X_THETA, R2]][i][j])
}

fn section_stiffness() -> Mat<f64> {
    let mb2 = mass_per_span() * B * B;
    let w2 = OMEGA_THETA * OMEGA_THETA;
    Mat::from_fn(2, 2, |i, j| {
        mb2 * [[SIGMA * SIGMA * w2, 0.0], [0.0, R2 * w2]][i][j]
    })
}

/// Generalized forces per unit dynamic pressure at s̄ = ik from Theodorsen's lift and moment
/// about the elastic axis: [−L·b, M_EA] = q·Q(ik)·[h/b, θ].
fn theodorsen_forces(k: f64) -> Mat<c64> {
    let s = c64::new(0.0, k);
    let c = theodorsen(k);
    let one = c64::new(1.0, 0.0);
    let circulation_h = 2.0 * c * s;
    let circulation_theta = 2.0 * c * (one + (0.5 - A) * s);
    let lift = [s * s + circulation_h, s - A * s * s + circulation_theta];
    let moment = [
        A * s * s + (A + 0.5) * circulation_h,
        -(0.5 - A) * s - (0.125 + A * A) * s * s + (A + 0.5) * circulation_theta,
    ];
    let scale = 2.0 * PI * B * B;
    Mat::from_fn(2, 2, |i, j| {
        scale * if i == 0 { -lift[j] } else { moment[j] }
    })
}

/// The root of the classical flutter determinant det(λK − M − ρb²/(2k²)·Q(ik)) = 0 with
/// λ = 1/ω² real: (V_F, ω_F) at the lowest flutter speed, found by scanning k for a sign
/// change of the artificial damping g = Im λ / Re λ of either root, then bisection.
fn determinant_flutter() -> (f64, f64) {
    let (m, k_s) = (section_mass(), section_stiffness());
    let roots = |k: f64| -> [c64; 2] {
        let q = theodorsen_forces(k);
        let f = RHO * B * B / (2.0 * k * k);
        let a = |i: usize, j: usize| c64::new(m[(i, j)], 0.0) + f * q[(i, j)];
        // λ² K11 K22 − λ (K11 A22 + K22 A11) + det A = 0 (K diagonal)
        let qa = c64::new(k_s[(0, 0)] * k_s[(1, 1)], 0.0);
        let qb = -(k_s[(0, 0)] * a(1, 1) + k_s[(1, 1)] * a(0, 0));
        let qc = a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let mut r = [(-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa)];
        r.sort_by(|x, y| x.re.total_cmp(&y.re));
        r
    };
    let g = |k: f64, j: usize| {
        let l = roots(k)[j];
        l.im / l.re
    };
    let (k_lo, k_hi, steps) = (0.05, 2.0, 400);
    let grid: Vec<(f64, [f64; 2])> = (0..=steps)
        .map(|i| {
            let k = k_lo + (k_hi - k_lo) * i as f64 / steps as f64;
            let r = roots(k);
            (k, [r[0].im / r[0].re, r[1].im / r[1].re])
        })
        .collect();
    let mut best: Option<(f64, f64)> = None;
    for j in 0..2 {
        for pair in grid.windows(2) {
            let ((k0, g0), (k1, g1)) = ((pair[0].0, pair[0].1[j]), (pair[1].0, pair[1].1[j]));
            // a genuine crossing, not a jump between the two roots' branches
            if g0.signum() == g1.signum() || (g0 - g1).abs() > 0.05 {
                continue;
            }
            let (mut lo, mut hi, mut glo) = (k0, k1, g0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let gm = g(mid, j);
                if gm.signum() == glo.signum() {
                    (lo, glo) = (mid, gm);
                } else {
                    hi = mid;
                }
            }
            let k = 0.5 * (lo + hi);
            let omega = 1.0 / roots(k)[j].re.sqrt();
            let v = omega * B / k;
            if best.is_none_or(|(bv, _)| v < bv) {
                best = Some((v, omega));
            }
        }
    }
    best.expect("the typical section flutters")
}

/// Reduced frequencies of the samples: log-spaced on [1e-3, 3] (the heave and pitch roots of
/// the sweep below stay under k = 2).
fn sample_k() -> Vec<f64> {
    let n = 80;
    (0..n)
        .map(|i| 10f64.powf(-3.0 + (3f64.log10() + 3.0) * i as f64 / (n - 1) as f64))
        .collect()
}

fn section_data() -> FrequencyData {
    let k = sample_k();
    FrequencyData {
        unit: FrequencyUnit::Reduced,
        samples: vec![Sample {
            mach: None,
            values: k.iter().map(|&k| theodorsen_forces(k)).collect(),
        }],
        frequencies: k,
        warnings: Vec::new(),
    }
}

fn section_job(method: FlutterMethod) -> FlutterJob {
    FlutterJob {
        structure: StructureInput {
            mass: section_mass(),
            stiffness: section_stiffness(),
            damping: None,
            damping_ratios: None,
            output_scale: None,
        },
        reference_length: B,
        densities: vec![RHO],
        velocities: (0..41).map(|i| 20.0 + 2.0 * i as f64).collect(),
        machs: Vec::new(),
        method,
        tolerance: 1e-8,
    }
}

fn first_flutter(case: &FlutterCase) -> (f64, f64) {
    let c = case
        .crossings
        .iter()
        .find(|c| c.kind == CrossingKind::Flutter)
        .expect("a flutter crossing");
    (c.velocity, c.frequency_hz * 2.0 * PI)
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn typical_section_flutter_by_pk_and_state_space_matches_the_flutter_determinant() {
    let (v_ref, w_ref) = determinant_flutter();
    println!(
        "determinant: V_F = {v_ref:.5} m/s (U/bω_θ = {:.5}), ω_F = {w_ref:.5} rad/s (ω/ω_θ = {:.5})",
        v_ref / (B * OMEGA_THETA),
        w_ref / OMEGA_THETA
    );
    let data = section_data();

    let pk = jobs::flutter_data(&data, &section_job(FlutterMethod::Pk), &NoMonitor)
        .expect("p-k on the samples");
    let (v_pk, w_pk) = first_flutter(&pk.cases[0]);
    println!(
        "pk:          V_F = {v_pk:.5} m/s, ω_F = {w_pk:.5} rad/s ({:.2e}, {:.2e})",
        relative(v_pk, v_ref),
        relative(w_pk, w_ref)
    );
    assert!(relative(v_pk, v_ref) < 5e-3, "p-k {v_pk} vs {v_ref}");
    assert!(relative(w_pk, w_ref) < 5e-3, "p-k {w_pk} vs {w_ref}");

    let realize = RealizeJob {
        options: RealizeOptions::default(),
        parametric: None,
        compare: None,
    };
    let model = jobs::realize(&data, &realize, &NoMonitor).expect("a model of the samples");
    let ss = jobs::flutter_model(&model, &section_job(FlutterMethod::StateSpace), &NoMonitor)
        .expect("state-space flutter");
    let (v_ss, w_ss) = first_flutter(&ss.cases[0]);
    println!(
        "state space: V_F = {v_ss:.5} m/s, ω_F = {w_ss:.5} rad/s ({:.2e}, {:.2e}), {} aerodynamic states",
        relative(v_ss, v_ref),
        relative(w_ss, w_ref),
        model.order().unwrap_or(0)
    );
    assert!(
        relative(v_ss, v_ref) < 5e-3,
        "state space {v_ss} vs {v_ref}"
    );
    assert!(
        relative(w_ss, w_ref) < 5e-3,
        "state space {w_ss} vs {w_ref}"
    );

    // below the flutter speed every mode is damped (g < 0), above it one is not
    for case in [&pk.cases[0], &ss.cases[0]] {
        for (i, v) in case.velocities.iter().enumerate() {
            let worst = case
                .modes
                .iter()
                .filter_map(|m| m.damping[i])
                .fold(f64::NEG_INFINITY, f64::max);
            if *v < 0.99 * v_ref {
                assert!(worst < 0.0, "g = {worst} at {v} m/s below flutter");
            } else if *v > 1.01 * v_ref {
                assert!(worst > 0.0, "g = {worst} at {v} m/s above flutter");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Two modes whose frequencies cross: modal stiffness 100 and 196 (rad/s)², aerodynamic
// stiffness −0.8·q and +0.8·q and damping per mode, no coupling in modal coordinates, seen in
// physical coordinates u = Φη with mode shapes Φ that are not orthogonal. Every root is known
// in closed form: p² + q(b/V)γᵢ p + (kᵢ − q dᵢ) = 0, with the mode's shape fixed.

const PHI: [[f64; 2]; 2] = [[1.0, 0.5], [-0.3, 1.0]];
const MODAL_K: [f64; 2] = [100.0, 196.0];
const MODAL_D0: [f64; 2] = [-0.8, 0.8];
const MODAL_GAMMA: [f64; 2] = [0.02, 0.06];

fn phi_inverse() -> [[f64; 2]; 2] {
    let det = PHI[0][0] * PHI[1][1] - PHI[0][1] * PHI[1][0];
    [
        [PHI[1][1] / det, -PHI[0][1] / det],
        [-PHI[1][0] / det, PHI[0][0] / det],
    ]
}

/// Φ⁻ᵀ diag(d) Φ⁻¹: a modal diagonal matrix in physical coordinates.
fn physical(d: [f64; 2]) -> Mat<f64> {
    let p = phi_inverse();
    Mat::from_fn(2, 2, |i, j| (0..2).map(|m| p[m][i] * d[m] * p[m][j]).sum())
}

fn crossing_structure() -> StructureInput {
    StructureInput {
        mass: physical([1.0, 1.0]),
        stiffness: physical(MODAL_K),
        damping: None,
        damping_ratios: None,
        output_scale: None,
    }
}

/// Q(s̄) = D0 + D1 s̄ and one aerodynamic lag state that the structure drives but that feeds no
/// force back (C = 0): its root −V/b is real and must not be taken for a mode.
fn crossing_model() -> Model {
    let ss = StateSpace {
        e: None,
        a: Mat::from_fn(1, 1, |_, _| -1.0),
        b: Mat::from_fn(1, 2, |_, j| [1.0, -0.7][j]),
        c: Mat::zeros(2, 1),
        d: physical(MODAL_D0),
        d1: Some(physical([-MODAL_GAMMA[0], -MODAL_GAMMA[1]])),
        d2: None,
    };
    Model::Linear(LinearModel {
        time: TimeDomain::Continuous,
        unit: FrequencyUnit::Reduced,
        form: Form::Ode,
        ode: Some(ss),
        descriptor: None,
        quality: None,
    })
}

fn crossing_data() -> FrequencyData {
    let k: Vec<f64> = (0..60).map(|i| 0.05 * i as f64).collect();
    let (d0, d1) = (
        physical(MODAL_D0),
        physical([-MODAL_GAMMA[0], -MODAL_GAMMA[1]]),
    );
    FrequencyData {
        unit: FrequencyUnit::Reduced,
        samples: vec![Sample {
            mach: None,
            values: k
                .iter()
                .map(|&k| Mat::from_fn(2, 2, |i, j| c64::new(d0[(i, j)], k * d1[(i, j)])))
                .collect(),
        }],
        frequencies: k,
        warnings: Vec::new(),
    }
}

/// The exact root of modal coordinate m at V (ρ = b = 1).
fn exact_root(m: usize, v: f64) -> c64 {
    let q = 0.5 * v * v;
    let damping = q / v * MODAL_GAMMA[m];
    let stiffness = MODAL_K[m] - q * MODAL_D0[m];
    c64::new(
        -0.5 * damping,
        (stiffness - 0.25 * damping * damping).sqrt(),
    )
}

fn crossing_job(method: FlutterMethod) -> FlutterJob {
    FlutterJob {
        structure: crossing_structure(),
        reference_length: 1.0,
        densities: vec![1.0],
        // the frequencies cross at q = 96/1.6 = 60, V = √120 ≈ 10.954, between two samples
        velocities: (0..39).map(|i| 1.0 + 0.5 * i as f64).collect(),
        machs: Vec::new(),
        method,
        tolerance: 1e-12,
    }
}

fn check_crossing_modes(case: &FlutterCase, label: &str) {
    // the vacuum modes in ascending frequency: mode 0 is modal coordinate 0 (10 rad/s)
    for (m, curve) in case.modes.iter().enumerate() {
        for (i, v) in case.velocities.iter().enumerate() {
            let exact = exact_root(m, *v);
            let got = curve.roots[i];
            assert!(
                (got - exact).norm() < 1e-7 * exact.norm(),
                "{label}: mode {m} at V = {v}: {got} vs {exact}"
            );
        }
    }
    let f = |m: usize, i: usize| case.modes[m].frequency_hz[i];
    let last = case.velocities.len() - 1;
    assert!(
        f(0, 0) < f(1, 0) && f(0, last) > f(1, last),
        "{label}: the frequencies cross"
    );
}

#[test]
fn modes_whose_frequencies_cross_stay_on_their_own_curves() {
    let ss = jobs::flutter_model(
        &crossing_model(),
        &crossing_job(FlutterMethod::StateSpace),
        &NoMonitor,
    )
    .expect("state-space flutter");
    check_crossing_modes(&ss.cases[0], "state space");
    let pk_model = jobs::flutter_model(
        &crossing_model(),
        &crossing_job(FlutterMethod::Pk),
        &NoMonitor,
    )
    .expect("p-k on the model");
    check_crossing_modes(&pk_model.cases[0], "p-k on the model");
    let pk_data = jobs::flutter_data(
        &crossing_data(),
        &crossing_job(FlutterMethod::Pk),
        &NoMonitor,
    )
    .expect("p-k on the data");
    check_crossing_modes(&pk_data.cases[0], "p-k on the data");
    // every mode is damped and nothing diverges in this range: no crossing is reported
    assert!(
        ss.cases[0].crossings.is_empty(),
        "{:?}",
        ss.cases[0].crossings
    );
}

/// Divergence: a real root through zero where det(K − q·Q(0)) = 0. With modal aerodynamic
/// stiffness +2.5 on the first mode, q_D = 100/2.5 = 40, V_D = √80 (ρ = 1).
#[test]
fn divergence_is_reported_at_the_static_instability() {
    let d0 = physical([2.5, -0.1]);
    let data = FrequencyData {
        unit: FrequencyUnit::Reduced,
        samples: vec![Sample {
            mach: None,
            values: (0..40)
                .map(|i| {
                    let k = 0.05 * i as f64;
                    Mat::from_fn(2, 2, |r, c| {
                        c64::new(d0[(r, c)], -0.05 * k * (r == c) as u8 as f64)
                    })
                })
                .collect(),
        }],
        frequencies: (0..40).map(|i| 0.05 * i as f64).collect(),
        warnings: Vec::new(),
    };
    let mut job = crossing_job(FlutterMethod::Pk);
    job.velocities = (0..30).map(|i| 1.0 + 0.5 * i as f64).collect();
    let case = &jobs::flutter_data(&data, &job, &NoMonitor)
        .expect("p-k")
        .cases[0];
    let divergence: Vec<_> = case
        .crossings
        .iter()
        .filter(|c| c.kind == CrossingKind::Divergence)
        .collect();
    assert_eq!(divergence.len(), 1, "{:?}", case.crossings);
    let expected = 80f64.sqrt();
    assert!(
        relative(divergence[0].velocity, expected) < 1e-9,
        "{:?}",
        divergence[0]
    );
    assert!(relative(divergence[0].dynamic_pressure, 40.0) < 1e-9);
    assert_eq!(divergence[0].mode, 0);
}

// ---------------------------------------------------------------------------------------------
// Bad input is an error naming the field.

fn field_of(e: Error) -> String {
    match e {
        Error::InvalidOption { option, .. } => option,
        other => panic!("expected an option error, got {other:?}"),
    }
}

#[test]
fn bad_structures_are_refused_naming_the_field() {
    let data = crossing_data();
    let run = |structure: StructureInput| {
        let mut job = crossing_job(FlutterMethod::Pk);
        job.structure = structure;
        field_of(jobs::flutter_data(&data, &job, &NoMonitor).expect_err("refused"))
    };
    let mut s = crossing_structure();
    s.mass = Mat::identity(3, 3);
    s.stiffness = Mat::identity(3, 3);
    assert_eq!(
        run(s),
        "structure.mass",
        "larger than the data's coordinates"
    );
    let mut s = crossing_structure();
    s.mass[(0, 1)] += 0.5;
    assert_eq!(run(s), "structure.mass", "not symmetric");
    let mut s = crossing_structure();
    s.mass = Mat::from_fn(2, 2, |i, j| if i == j { [1.0, -1.0][i] } else { 0.0 });
    assert_eq!(run(s), "structure.mass", "indefinite");
    let mut s = crossing_structure();
    s.stiffness = Mat::identity(3, 3);
    assert_eq!(run(s), "structure.stiffness");
    let mut s = crossing_structure();
    s.stiffness[(1, 1)] = f64::NAN;
    assert_eq!(run(s), "structure.stiffness");
    let mut s = crossing_structure();
    s.damping_ratios = Some(vec![0.01]);
    assert_eq!(run(s), "structure.damping_ratios");
    let mut s = crossing_structure();
    s.output_scale = Some(vec![1.0, 2.0, 3.0]);
    assert_eq!(run(s), "structure.output_scale");

    // a state-space flutter analysis reads a model, and a model in reduced frequency
    let mut job = crossing_job(FlutterMethod::StateSpace);
    assert_eq!(
        field_of(jobs::flutter_data(&data, &job, &NoMonitor).expect_err("refused")),
        "method"
    );
    let Model::Linear(mut physical_model) = crossing_model() else {
        unreachable!()
    };
    physical_model.unit = FrequencyUnit::RadPerS;
    job.method = FlutterMethod::StateSpace;
    let e = jobs::flutter_model(&Model::Linear(physical_model), &job, &NoMonitor);
    assert_eq!(field_of(e.expect_err("refused")), "model_id");
}
