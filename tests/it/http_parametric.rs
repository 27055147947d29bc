//! A parametric model over Mach: global-basis realization of possio_train.json, instances
//! cached by Mach, checked against possio_check.json.

use std::time::Duration;

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn possio_global_basis_at_mach_052() {
    let server = Server::start(&[]);
    let train = read_data("possio_train.json");
    let check = read_data("possio_check.json");

    let dataset_id = server.create_dataset(&train).await;
    let summary = server.get_json(&format!("/v1/datasets/{dataset_id}")).await;
    assert_eq!(summary["parameter"], "mach");
    assert_eq!(summary["mach"].as_array().map(Vec::len), Some(19));

    let options = json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6});
    let job_id = server.create_job(&dataset_id, options).await;
    let job = server
        .wait_job(&job_id, None, Duration::from_secs(600))
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["options"]["parametric"]["method"], "global_basis");
    let model_id = job["model_id"].as_str().unwrap().to_string();

    let model = server.get_json(&format!("/v1/models/{model_id}")).await;
    assert_eq!(model["kind"], "parametric");
    let range = model["mach_range"].as_array().expect("mach_range");
    assert!(range[0].as_f64().unwrap() <= 0.1 + 1e-12 && range[1].as_f64().unwrap() >= 0.7 - 1e-12);

    // Twice at Mach 0.52: the second is a cache hit, visible in /metrics.
    let path = format!("/v1/models/{model_id}/state-space?mach=0.52");
    let (hits0, misses0) = cache_counts(&server).await;
    let first = server.get_json(&path).await;
    let (hits1, misses1) = cache_counts(&server).await;
    let second = server.get_json(&path).await;
    let (hits2, misses2) = cache_counts(&server).await;
    assert_eq!(first, second);
    assert_eq!(first["mach"], 0.52);
    assert_eq!((hits1 - hits0, misses1 - misses0), (0.0, 1.0));
    assert_eq!((hits2 - hits1, misses2 - misses1), (1.0, 0.0));

    // Evaluate at possio_check.json's frequencies, Mach 0.52.
    let sample = check["samples"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| (s["mach"].as_f64().unwrap() - 0.52).abs() < 1e-12)
        .expect("check sample at Mach 0.52");
    let got = evaluate_at_check_frequencies(&server, &model_id, &check).await;
    let error = normalized_error(&response(&sample["re"], &sample["im"]), &got);
    println!("normalized error at Mach 0.52 against possio_check.json: {error:e}");
    assert!(error <= 5e-4, "normalized error at Mach 0.52: {error:e}");

    // The same instance answered evaluate: a hit, no new miss.
    let (hits3, misses3) = cache_counts(&server).await;
    assert_eq!((hits3 - hits2, misses3 - misses2), (1.0, 0.0));

    // The evaluation agrees with the returned matrices (to the conditioning of sE − A at
    // the lowest reduced frequencies, which a dense solve and a modal form reach differently).
    let mine = dense_at_check_frequencies(&first, &check);
    let rel = max_relative_difference(&got, &mine);
    assert!(rel <= 1e-7, "service vs dense evaluation: {rel:e}");

    // Mach outside the range, or missing, is a 422 naming mach.
    for query in ["?mach=0.95", "?mach=0.01", ""] {
        let r = server
            .get(&format!("/v1/models/{model_id}/state-space{query}"))
            .await;
        assert_problem(r, 422, Some("mach")).await;
    }
    let r = server
        .post(
            &format!("/v1/models/{model_id}/evaluate"),
            &json!({"mach": 0.9, "frequencies": [0.1]}),
        )
        .await;
    assert_problem(r, 422, Some("mach")).await;

    // Deleting the model drops its instances: the next request is a 404, not a cache hit.
    let entries = server.metric("aerorom_model_cache_entries").await;
    assert!(entries >= 1.0);
    assert_eq!(
        server
            .delete(&format!("/v1/models/{model_id}"))
            .await
            .status(),
        204
    );
    assert_eq!(
        server.metric("aerorom_model_cache_entries").await,
        entries - 1.0
    );
    assert_problem(server.get(&path).await, 404, None).await;
}

async fn cache_counts(server: &Server) -> (f64, f64) {
    (
        server.metric("aerorom_model_cache_hits_total").await,
        server.metric("aerorom_model_cache_misses_total").await,
    )
}

/// A common-pole model over HTTP (issue 26 item 1): the job records its method, every
/// instance has the asked number of states and stable poles (computed in the test from the
/// returned matrices), the poles are the same at two Mach numbers, and `evaluate` agrees with
/// a dense solve of the returned matrices. Without the leave-one-Mach-out validation (17 more
/// joint fits), which engine_common_poles checks.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn possio_common_poles_over_http() {
    let server = Server::start(&[]);
    let train = read_data("possio_train.json");
    let check = read_data("possio_check.json");
    let dataset_id = server.create_dataset(&train).await;
    let options =
        json!({"parametric": {"method": "common_poles"}, "states": 8, "validation": false});
    let job_id = server.create_job(&dataset_id, options).await;
    let job = server
        .wait_job(&job_id, None, Duration::from_secs(600))
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["options"]["parametric"]["method"], "common_poles");
    let model_id = job["model_id"].as_str().unwrap().to_string();

    let mut poles = Vec::new();
    for mach in ["0.15", "0.52"] {
        let ss = server
            .get_json(&format!("/v1/models/{model_id}/state-space?mach={mach}"))
            .await;
        assert_eq!(matrix(&ss["A"]).len(), 8, "states at Mach {mach}");
        assert!(is_stable(&ss), "an unstable instance at Mach {mach}");
        let mut p = poles_of(&ss);
        p.sort_by(|a, b| (a.re, a.im).partial_cmp(&(b.re, b.im)).unwrap());
        poles.push((p, ss));
    }
    for (a, b) in poles[0].0.iter().zip(&poles[1].0) {
        let distance = (a.re - b.re).hypot(a.im - b.im);
        assert!(
            distance <= 1e-9 * a.abs().max(1.0),
            "pole {a:?} at Mach 0.15 against {b:?} at 0.52"
        );
    }

    let ss = &poles[1].1;
    let got = evaluate_at_check_frequencies(&server, &model_id, &check).await;
    let mine = dense_at_check_frequencies(ss, &check);
    let rel = max_relative_difference(&got, &mine);
    assert!(rel <= 1e-7, "service vs dense evaluation: {rel:e}");
}

/// The model's response at Mach 0.52 at possio_check.json's frequencies, by `evaluate`.
async fn evaluate_at_check_frequencies(
    server: &Server,
    model_id: &str,
    check: &Value,
) -> Vec<Vec<Vec<C>>> {
    let r = server
        .post(
            &format!("/v1/models/{model_id}/evaluate"),
            &json!({"mach": 0.52, "frequencies": check["frequencies"], "frequency_unit": "reduced"}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let ev: Value = r.json().await.unwrap();
    response(&ev["re"], &ev["im"])
}

/// The response of a returned state space at possio_check.json's frequencies, by a dense solve.
fn dense_at_check_frequencies(ss: &Value, check: &Value) -> Vec<Vec<Vec<C>>> {
    let freqs: Vec<f64> = serde_json::from_value(check["frequencies"].clone()).unwrap();
    freqs
        .iter()
        .map(|&k| dense_response(ss, sample_point("reduced", k)))
        .collect()
}

/// T₀(x), …, T_d(x) by the three-term recurrence, written here from the definition the
/// document gives.
fn chebyshev(x: f64, degree: usize) -> Vec<f64> {
    let mut t = vec![1.0, x];
    while t.len() <= degree {
        let k = t.len();
        t.push(2.0 * x * t[k - 1] - t[k - 2]);
    }
    t.truncate(degree + 1);
    t
}

/// An LPV model over HTTP (issue 26 item 2): `degree` is checked at job creation against the
/// dataset, naming options.parametric.degree; GET /v1/models/{id}/lpv gives the coefficient
/// matrices, whose Chebyshev sum — evaluated here at Mach 0.37 and 0.52 — is the state space
/// GET …/state-space?mach= returns, to rounding; the Mach-sweep plot draws it; a model that
/// is not LPV answers 404.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn possio_lpv_over_http() {
    let server = Server::start(&[]);
    let train = read_data("possio_train.json");
    let dataset_id = server.create_dataset(&train).await;
    for options in [
        json!({"parametric": {"method": "lpv", "degree": 19}, "states": 8}),
        json!({"parametric": {"method": "lpv"}, "states": 8}),
        json!({"parametric": {"method": "global_basis", "degree": 2}}),
    ] {
        let r = server
            .post(
                "/v1/jobs",
                &json!({"kind": "realize", "dataset_id": dataset_id, "options": options}),
            )
            .await;
        assert_problem(r, 422, Some("options.parametric.degree")).await;
    }
    let degree = 8;
    let options = json!({"parametric": {"method": "lpv", "degree": degree}, "states": 8,
                         "validation": false});
    let job_id = server.create_job(&dataset_id, options).await;
    let job = server
        .wait_job(&job_id, None, Duration::from_secs(600))
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["options"]["parametric"]["degree"], degree);
    let model_id = job["model_id"].as_str().unwrap().to_string();

    let lpv = server.get_json(&format!("/v1/models/{model_id}/lpv")).await;
    assert_eq!(lpv["basis"], "chebyshev");
    assert_eq!(lpv["degree"], degree);
    assert_eq!(lpv["order"], 8);
    let terms = lpv["terms"].as_array().expect("terms");
    assert_eq!(terms.len(), degree + 1);
    let (centre, half_width) = (
        lpv["variable"]["centre"].as_f64().unwrap(),
        lpv["variable"]["half_width"].as_f64().unwrap(),
    );
    assert!((centre - 0.4).abs() < 1e-12 && (half_width - 0.3).abs() < 1e-12);
    for mach in [0.37, 0.52] {
        let t = chebyshev((mach - centre) / half_width, degree);
        let ss = server
            .get_json(&format!("/v1/models/{model_id}/state-space?mach={mach}"))
            .await;
        for key in ["A", "B", "C", "D", "D1", "D2"] {
            let got = matrix(&ss[key]);
            let coefficients: Vec<Vec<Vec<f64>>> = terms.iter().map(|c| matrix(&c[key])).collect();
            for (i, row) in got.iter().enumerate() {
                for (j, &value) in row.iter().enumerate() {
                    let want: f64 = coefficients.iter().zip(&t).map(|(c, w)| c[i][j] * w).sum();
                    // rounding is relative to the terms of the sum (a few ulps each, and one
                    // more where the served form scales a pair's factors by √2 and back)
                    let size: f64 = coefficients
                        .iter()
                        .zip(&t)
                        .map(|(c, w)| (c[i][j] * w).abs())
                        .sum();
                    assert!(
                        (value - want).abs() <= 32.0 * f64::EPSILON * size,
                        "Mach {mach}: {key}[{i}][{j}] = {value}, Σ Tᵢ(x) {key}ᵢ = {want}"
                    );
                }
            }
        }
    }

    check_lfr(&server, &model_id, &terms_system_matrices(terms)).await;

    // the Mach sweep draws the instances of the LPV model like any parametric model's
    let sweep = server
        .get(&format!(
            "/v1/models/{model_id}/plots/mach-sweep.svg?mach=0.2,0.37,0.6"
        ))
        .await;
    assert_eq!(sweep.status(), 200);
    assert!(sweep.text().await.unwrap().contains("<svg"));

    let imported = server
        .import_model(
            &json!({"name": "one pole", "time": "continuous", "frequency_unit": "rad/s",
                              "A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]}),
        )
        .await;
    assert_problem(
        server.get(&format!("/v1/models/{imported}/lpv")).await,
        404,
        None,
    )
    .await;
    assert_problem(server.get("/v1/models/no-such-model/lpv").await, 404, None).await;
    assert_problem(
        server.get(&format!("/v1/models/{imported}/lfr")).await,
        404,
        None,
    )
    .await;
}

/// S = [[A, B, 0, 0], [C, D, D1, D2]] of a JSON state space or LPV term.
fn system_matrix(ss: &Value) -> Vec<Vec<f64>> {
    let part = |key: &str| matrix(&ss[key]);
    let (a, b, c, d, d1, d2) = (
        part("A"),
        part("B"),
        part("C"),
        part("D"),
        part("D1"),
        part("D2"),
    );
    let zero = vec![0.0; b[0].len() * 2];
    let top = a
        .iter()
        .zip(&b)
        .map(|(a, b)| [a.clone(), b.clone(), zero.clone()].concat());
    let bottom =
        (0..c.len()).map(|i| [c[i].clone(), d[i].clone(), d1[i].clone(), d2[i].clone()].concat());
    top.chain(bottom).collect()
}

fn terms_system_matrices(terms: &[Value]) -> Vec<Vec<Vec<f64>>> {
    terms.iter().map(system_matrix).collect()
}

fn frobenius(m: &[Vec<f64>]) -> f64 {
    m.iter().flatten().map(|x| x * x).sum::<f64>().sqrt()
}

/// GET /v1/models/{id}/lfr: S(x) = M11 + x·M12·(I − x·M22)⁻¹·M21, evaluated here by forward
/// substitution (M22 is the chains' shift, strictly lower triangular), is the state space
/// served at Mach 0.37 and 0.52. Rounding: the conversion of the Chebyshev sum to powers of x
/// multiplies the terms' roundings by at most Σⱼ|tᵢⱼ| ≤ (1 + √2)ᵈ (about 1.2·10³ for d = 8),
/// so the difference is bounded by 8 (1 + √2)ᵈ ε Σᵢ‖Sᵢ‖ (Sᵢ the Chebyshev terms' system
/// matrices; measured: 0.1–0.3 ε Σᵢ‖Sᵢ‖, a few ε of ‖S‖).
async fn check_lfr(server: &Server, model_id: &str, chebyshev_terms: &[Vec<Vec<f64>>]) {
    let lfr = server.get_json(&format!("/v1/models/{model_id}/lfr")).await;
    let (m11, m12, m21, m22) = (
        matrix(&lfr["M11"]),
        matrix(&lfr["M12"]),
        matrix(&lfr["M21"]),
        matrix(&lfr["M22"]),
    );
    let size = lfr["delta_size"].as_u64().expect("delta_size") as usize;
    let chains = lfr["chains"].as_array().expect("chains");
    let rows_of_delta: u64 = chains
        .iter()
        .map(|c| c["length"].as_u64().unwrap() * c["size"].as_u64().unwrap())
        .sum();
    assert_eq!(rows_of_delta as usize, size, "{chains:?}");
    assert_eq!((m22.len(), m21.len(), m12[0].len()), (size, size, size));
    for (i, row) in m22.iter().enumerate() {
        assert!(
            row[i..].iter().all(|&x| x == 0.0),
            "M22 row {i} is not strictly lower"
        );
    }
    let scale: f64 = chebyshev_terms.iter().map(|s| frobenius(s)).sum();
    let degree = chebyshev_terms.len() as i32 - 1;
    // 8 roundings of each converted term: the SVD's, the products' and the sums'
    let bound = 8.0 * (1.0 + 2f64.sqrt()).powi(degree) * f64::EPSILON * scale;
    let (centre, half_width) = (
        lfr["variable"]["centre"].as_f64().unwrap(),
        lfr["variable"]["half_width"].as_f64().unwrap(),
    );
    for mach in [0.37, 0.52] {
        let x = (mach - centre) / half_width;
        let ss = server
            .get_json(&format!("/v1/models/{model_id}/state-space?mach={mach}"))
            .await;
        let want = system_matrix(&ss);
        let mut difference = 0.0;
        for column in 0..m11[0].len() {
            // (I − x·M22)·w = x·M21[:, column], forward substitution
            let mut w = vec![0.0; size];
            for i in 0..size {
                let below: f64 = (0..i).map(|k| m22[i][k] * w[k]).sum();
                w[i] = x * (m21[i][column] + below);
            }
            for (i, row) in m12.iter().enumerate() {
                let got = m11[i][column] + row.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>();
                difference += (got - want[i][column]).powi(2);
            }
        }
        let difference = difference.sqrt();
        println!(
            "LFR at Mach {mach}: Δ of size {size}, ‖S_lfr − S‖ = {difference:.2e} = {:.1} ε Σ‖Sᵢ‖ \
             (‖S‖ = {:.2e}, Σ‖Sᵢ‖ = {scale:.2e})",
            difference / (f64::EPSILON * scale),
            frobenius(&want)
        );
        assert!(difference <= bound, "Mach {mach}: {difference} > {bound}");
    }
}
