//! The subspace family of paper 001 — `subspace` (§III.A), `stable_subspace` (§IV), `sidort`
//! (§V) and `sidpev` (§VI.A) — on random40.json and on its half-unstable twin built here the
//! way §VII.B builds it (the aeroelastic set whose flutter pair is imposed from a flutter job
//! is http_imposed_flutter.rs). Every error is paper 001's eq. (53) between the data and the
//! response of the returned matrices, and every pole is an eigenvalue of the returned A, both
//! computed here.

use crate::support::*;
use faer::{c64, Mat};
use serde_json::{json, Value};

use aerorom::contract::dataset::validate_dataset;
use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::linalg::rng::Rng;
use aerorom::numerics::NoMonitor;

const N_Y: usize = 7;
const N_U: usize = 11;
const PAIRS: usize = 20;

/// The state-space body (ODE form) of a realization of `data` with `options`, no held-out
/// refits (they measure nothing here).
fn realize(data: &Value, mut options: Value) -> Value {
    let dataset = validate_dataset(data).expect("valid dataset");
    options["validation"] = json!(false);
    let options = parse_realize_options(Some(&options)).expect("valid options");
    let model = run_realize(&dataset, &options, &NoMonitor).expect("realization succeeds");
    model
        .instantiate(None, Some("ode"))
        .expect("instance")
        .state_space_with_quality_json(None)
}

/// Eq. (53) between the data of `data` and the response of `ss` at its frequencies.
fn error(data: &Value, ss: &Value) -> f64 {
    let unit = data["frequency_unit"].as_str().expect("unit");
    normalized_error(&samples(data, 0), &responses(ss, unit, &frequencies(data)))
}

/// The largest distance, relative to |p|, from each pole of `wanted` to the nearest pole of
/// `ss` (computed here from A).
fn worst_pole_distance(ss: &Value, wanted: &[C]) -> f64 {
    let poles = poles_of(ss);
    wanted
        .iter()
        .map(|p| {
            poles
                .iter()
                .map(|q| (*q - *p).abs() / p.abs())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Paper 001 §VII.A's modes: damping 0.1, natural frequencies 0.1–5 Hz in 20 equal steps,
/// those `mirrored` picks in the right half plane (λ → −λ̄), s in rad/s.
fn modes(mirrored: impl Fn(usize) -> bool) -> Vec<c64> {
    let zeta: f64 = 0.1;
    (0..PAIRS)
        .flat_map(|k| {
            let w = std::f64::consts::TAU * (0.1 + (5.0 - 0.1) * k as f64 / (PAIRS - 1) as f64);
            let re = if mirrored(k) { zeta * w } else { -zeta * w };
            let im = w * (1.0 - zeta * zeta).sqrt();
            [c64::new(re, im), c64::new(re, -im)]
        })
        .collect()
}

/// The twin of random40 (§VII.B): the same construction — the modes above, random complex
/// residue directions in conjugate pairs, a random full-rank D, 200 points on 0–10 Hz with
/// f = 0 — with every other mode mirrored: 40 states, 20 of them unstable.
fn twin() -> (Value, Vec<c64>) {
    let poles = modes(|k| k % 2 == 1);
    let mut rng = Rng::new(40);
    let mut b = Mat::<c64>::zeros(2 * PAIRS, N_U);
    let mut c = Mat::<c64>::zeros(N_Y, 2 * PAIRS);
    for k in 0..PAIRS {
        for j in 0..N_U {
            let z = c64::new(rng.normal(), rng.normal());
            b[(2 * k, j)] = z;
            b[(2 * k + 1, j)] = z.conj();
        }
        let size = poles[2 * k].re.abs();
        for i in 0..N_Y {
            let z = c64::new(rng.normal(), rng.normal()) * size;
            c[(i, 2 * k)] = z;
            c[(i, 2 * k + 1)] = z.conj();
        }
    }
    let d = Mat::from_fn(N_Y, N_U, |_, _| rng.normal());
    let frequencies: Vec<f64> = (0..200).map(|k| 10.0 * k as f64 / 199.0).collect();
    let values: Vec<Vec<Vec<C>>> = frequencies
        .iter()
        .map(|&f| {
            let s = c64::new(0.0, std::f64::consts::TAU * f);
            (0..N_Y)
                .map(|i| {
                    (0..N_U)
                        .map(|j| {
                            let h = (0..2 * PAIRS).fold(c64::new(d[(i, j)], 0.0), |h, r| {
                                h + c[(i, r)] * b[(r, j)] / (s - poles[r])
                            });
                            C::new(h.re, h.im)
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let unstable = poles.into_iter().filter(|p| p.re > 0.0).collect();
    let mut body = dataset_body("hz", &frequencies, &values);
    body["name"] = json!("half-unstable random 40");
    (body, unstable)
}

fn as_c(poles: &[c64]) -> Vec<C> {
    poles.iter().map(|p| C::new(p.re, p.im)).collect()
}

fn imposed(poles: &[c64]) -> Value {
    json!({"re": poles.iter().map(|p| p.re).collect::<Vec<_>>(),
           "im": poles.iter().map(|p| p.im).collect::<Vec<_>>()})
}

/// random40 is of order 40 and stable: both methods recover it at order 40, and the stable
/// one has every pole in the open left half plane (issue 25).
#[test]
fn random40_order_40_subspace_and_stable_subspace() {
    let data = read_data("random40.json");
    for method in ["subspace", "stable_subspace"] {
        let ss = realize(&data, json!({"method": method, "order": 40}));
        let e = error(&data, &ss);
        println!("random40 {method} order 40: error {e:.3e}");
        assert!(e <= 1e-9, "{method}: error {e:e}");
        assert_eq!(poles_of(&ss).len(), 40);
        if method == "stable_subspace" {
            assert!(is_stable(&ss), "{method}: an unstable pole");
        }
    }
}

/// Paper 001 Fig. 3 (left): the error decreases with the order up to the system's 40.
#[test]
fn random40_error_decreases_with_the_order() {
    let data = read_data("random40.json");
    let errors: Vec<f64> = [10, 20, 30, 40]
        .iter()
        .map(|&n| {
            error(
                &data,
                &realize(&data, json!({"method": "subspace", "order": n})),
            )
        })
        .collect();
    println!("random40 subspace orders 10/20/30/40: {errors:?}");
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    assert!(errors[3] <= 1e-9);
}

/// The twin: `subspace` finds the unstable poles where the data put them; `stable_subspace`
/// has none; `sidpev` with the 20 unstable poles imposed recovers the system (the truth is in
/// its class); `sidort` contains them and stays within 10× of `sidpev`'s error.
#[test]
fn half_unstable_twin() {
    let (data, unstable) = twin();
    let free = realize(&data, json!({"method": "subspace", "order": 40}));
    let e = error(&data, &free);
    let at = worst_pole_distance(&free, &as_c(&unstable));
    println!("twin subspace: error {e:.3e}, unstable poles within {at:.1e}");
    assert!(e <= 1e-9, "subspace error {e:e}");
    assert!(at <= 1e-9, "unstable poles moved by {at:e}");

    let stable = realize(&data, json!({"method": "stable_subspace", "order": 40}));
    let e = error(&data, &stable);
    println!("twin stable_subspace: error {e:.3e}");
    assert!(
        is_stable(&stable),
        "stable_subspace returned an unstable pole"
    );

    let options =
        |method: &str| json!({"method": method, "order": 40, "imposed_poles": imposed(&unstable)});
    let sidpev = realize(&data, options("sidpev"));
    let e_pev = error(&data, &sidpev);
    let at = worst_pole_distance(&sidpev, &as_c(&unstable));
    println!("twin sidpev: error {e_pev:.3e}, imposed poles within {at:.1e}");
    assert!(e_pev <= 1e-6, "sidpev error {e_pev:e}");
    assert!(at <= 1e-9, "sidpev imposed poles moved by {at:e}");
    let free_unstable = poles_of(&sidpev).iter().filter(|p| p.re >= 0.0).count();
    assert_eq!(
        free_unstable,
        unstable.len(),
        "sidpev: an unstable free pole"
    );

    let sidort = realize(&data, options("sidort"));
    let e_ort = error(&data, &sidort);
    let at = worst_pole_distance(&sidort, &as_c(&unstable));
    println!("twin sidort: error {e_ort:.3e}, imposed poles within {at:.1e}");
    assert!(at <= 1e-9, "sidort imposed poles moved by {at:e}");
    assert!(
        e_ort <= 10.0 * e_pev.max(f64::EPSILON),
        "sidort {e_ort:e} vs sidpev {e_pev:e}"
    );
}

/// Paper 001's own SIDORT (eqs. 42–43, free eigenvectors orthogonal to the imposed ones) on the
/// twin: it contains the imposed poles, but the orthogonality is an assumption the system does
/// not satisfy, so its error is what it is; reported, and bounded only by the data's size.
#[test]
fn twin_sidort_with_the_orthogonal_complement_of_the_paper() {
    let (data, unstable) = twin();
    let ss = realize(
        &data,
        json!({"method": "sidort", "order": 40, "imposed_poles": imposed(&unstable),
               "sidort_complement": "orthogonal"}),
    );
    let e = error(&data, &ss);
    let at = worst_pole_distance(&ss, &as_c(&unstable));
    println!("twin sidort (orthogonal complement): error {e:.3e}, imposed poles within {at:.1e}");
    assert!(at <= 1e-9, "imposed poles moved by {at:e}");
    assert!(e < 1.0, "error {e:e}");
}

/// `compare` and the held-out error cover the subspace family like the other methods: each
/// cell has a fit and a held-out error, and the model's `quality.validation_error` is set.
#[test]
fn compare_and_validation_cover_the_subspace_family() {
    let data = read_data("random40.json");
    let dataset = validate_dataset(&data).expect("valid dataset");
    let options = json!({"method": "subspace", "order": 20, "validation": true,
        "compare": {"methods": ["subspace", "stable_subspace"], "states": [20]}});
    let options = parse_realize_options(Some(&options)).expect("valid options");
    let model = run_realize(&dataset, &options, &NoMonitor).expect("realization succeeds");
    let body = model
        .instantiate(None, Some("ode"))
        .expect("instance")
        .state_space_with_quality_json(None);
    let quality = &body["quality"];
    println!(
        "quality: validation {} comparison {}",
        quality["validation_error"], quality["comparison"]
    );
    assert!(quality["validation_error"]["value"]
        .as_f64()
        .is_some_and(f64::is_finite));
    let rows = quality["comparison"].as_array().expect("comparison rows");
    for method in ["subspace", "stable_subspace"] {
        let row = rows
            .iter()
            .find(|r| r["method"] == method)
            .unwrap_or_else(|| panic!("{method} compared"));
        assert_eq!(row["states"], 20);
        assert!(row["fit_error"].as_f64().is_some_and(|e| e < 1.0), "{row}");
        assert!(
            row["validation_error"].as_f64().is_some_and(f64::is_finite),
            "{row}"
        );
    }
}
