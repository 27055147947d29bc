//! Every kind of bad input gets the status API.md fixes, a problem document naming the
//! field, and leaves nothing stored.

use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

const BODY_LIMIT: usize = 300_000;

async fn start(body_limit: Option<usize>) -> (Server, String, String) {
    let limit = body_limit.map(|l| l.to_string());
    let env: Vec<(&str, &str)> = match &limit {
        Some(l) => vec![("AEROROM_SERVER__BODY_LIMIT_BYTES", l)],
        None => vec![],
    };
    let server = Server::start(&env);
    let dataset_id = server.create_dataset(&siso_dataset("ok")).await;
    let model = read_data("controller8.json");
    let r = server.post("/v1/models", &model).await;
    assert_eq!(r.status(), 201, "import controller8");
    let model_id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    (server, dataset_id, model_id)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_datasets_store_nothing() {
    let (server, _, _) = start(Some(BODY_LIMIT)).await;
    let before = server.stored().await;

    // Malformed JSON: 400.
    let r = server
        .post_raw(
            "/v1/datasets",
            "application/json",
            b"{\"name\": \"x\", ".to_vec(),
        )
        .await;
    assert_problem(r, 400, None).await;

    // Wrong content type: 415.
    let body = serde_json::to_vec(&siso_dataset("text")).unwrap();
    let r = server
        .post_raw("/v1/datasets", "text/plain", body.clone())
        .await;
    assert_problem(r, 415, None).await;
    let r = server.post_raw("/v1/datasets", "", body).await;
    assert_problem(r, 415, None).await;

    // Body over the limit: 413 (random40.json is about 650 kB).
    let big = std::fs::read(data_path("random40.json")).unwrap();
    assert!(big.len() > BODY_LIMIT);
    let r = server
        .post_raw("/v1/datasets", "application/json", big)
        .await;
    assert_problem(r, 413, None).await;

    // A bare NaN token: well-formed enough to read, invalid: 422 at its field.
    let text = serde_json::to_string(&siso_dataset("nan")).unwrap();
    let first_re = text.find("\"re\":[[[").expect("re array") + "\"re\":[[[".len();
    let end = first_re + text[first_re..].find(']').unwrap();
    let nan = format!("{}NaN{}", &text[..first_re], &text[end..]);
    let r = server
        .post_raw("/v1/datasets", "application/json", nan.into_bytes())
        .await;
    assert_problem(r, 422, Some("samples[0].re")).await;

    // A string in place of a number is non-finite too.
    let mut stringy = siso_dataset("stringy");
    stringy["frequencies"][3] = json!("Infinity");
    assert_problem(
        server.post("/v1/datasets", &stringy).await,
        422,
        Some("frequencies"),
    )
    .await;

    // Shape mismatch: one frequency's matrix with a missing column.
    let mut shape = siso_dataset("shape");
    shape["samples"][0]["re"][5] = json!([[]]);
    assert_problem(
        server.post("/v1/datasets", &shape).await,
        422,
        Some("samples[0].re"),
    )
    .await;

    // Frequencies not increasing.
    let mut order = siso_dataset("order");
    order["frequencies"][2] = json!(100.0);
    assert_problem(
        server.post("/v1/datasets", &order).await,
        422,
        Some("frequencies"),
    )
    .await;

    assert_eq!(
        server.stored().await,
        before,
        "a bad dataset left something stored"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_jobs_and_ids_store_nothing() {
    let (server, dataset_id, _) = start(None).await;
    let before = server.stored().await;

    // Unknown option name: 422 naming it.
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id, "options": {"tolerence": 1e-6}}),
        )
        .await;
    assert_problem(r, 422, Some("options.tolerence")).await;
    // Bad option value.
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id, "options": {"tolerance": 2.0}}),
        )
        .await;
    assert_problem(r, 422, Some("options.tolerance")).await;
    // A held-out/fit ratio below 1 bounds nothing a model can reach honestly.
    for bad in [json!(0.5), json!("2"), json!(-1.0)] {
        let r = server
            .post(
                "/v1/jobs",
                &json!({"kind": "realize", "dataset_id": dataset_id, "options": {"max_validation_ratio": bad}}),
            )
            .await;
        assert_problem(r, 422, Some("options.max_validation_ratio")).await;
    }
    // Parametric options on a non-parametric dataset.
    let r = server
        .post("/v1/jobs", &json!({"kind": "realize", "dataset_id": dataset_id, "options": {"parametric": {"method": "global_basis"}}}))
        .await;
    assert_problem(r, 422, Some("options.parametric")).await;
    // Unknown top-level field, unsupported and unknown kinds.
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id, "priority": 1}),
        )
        .await;
    assert_problem(r, 422, Some("priority")).await;
    let r = server
        .post("/v1/jobs", &json!({"kind": "bake", "model_id": "x"}))
        .await;
    assert_problem(r, 422, Some("kind")).await;
    // A job on a model names it in model_id; an unknown one is a 404 naming the field.
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "reduce", "model_id": "no-such-model"}),
        )
        .await;
    assert_problem(r, 404, Some("model_id")).await;
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "reduce", "dataset_id": dataset_id}),
        )
        .await;
    assert_problem(r, 422, Some("dataset_id")).await;
    // Unknown dataset id in a job: 404 naming dataset_id.
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": "no-such-dataset"}),
        )
        .await;
    assert_problem(r, 404, Some("dataset_id")).await;
    // Malformed JSON and wrong content type on jobs too.
    let r = server
        .post_raw("/v1/jobs", "application/json", b"[1,".to_vec())
        .await;
    assert_problem(r, 400, None).await;
    let r = server
        .post_raw(
            "/v1/jobs",
            "application/x-www-form-urlencoded",
            b"kind=realize".to_vec(),
        )
        .await;
    assert_problem(r, 415, None).await;

    // Unknown ids: 404.
    for path in [
        "/v1/datasets/nope",
        "/v1/datasets/nope/data",
        "/v1/models/nope",
        "/v1/models/nope/state-space",
        "/v1/jobs/nope",
        "/v1/no-such-endpoint",
    ] {
        assert_problem(server.get(path).await, 404, None).await;
    }
    for path in ["/v1/datasets/nope", "/v1/models/nope", "/v1/jobs/nope"] {
        assert_problem(server.delete(path).await, 404, None).await;
    }
    let r = server
        .post("/v1/models/nope/evaluate", &json!({"frequencies": [1.0]}))
        .await;
    assert_problem(r, 404, None).await;

    // Bad query parameters: 422 naming them.
    assert_problem(server.get("/v1/datasets?limit=0").await, 422, Some("limit")).await;
    assert_problem(
        server.get("/v1/datasets?limit=501").await,
        422,
        Some("limit"),
    )
    .await;
    assert_problem(
        server.get("/v1/datasets?cursor=zzz").await,
        422,
        Some("cursor"),
    )
    .await;
    assert_problem(
        server.get("/v1/jobs?status=done").await,
        422,
        Some("status"),
    )
    .await;
    assert_problem(
        server.get("/v1/models?colour=red").await,
        422,
        Some("colour"),
    )
    .await;

    assert_eq!(
        server.stored().await,
        before,
        "a bad request left something stored"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_model_requests() {
    let (server, _, model_id) = start(None).await;
    let before = server.stored().await;

    // Too many points: 422 naming frequencies (the limit is 100 000 by default).
    let freqs: Vec<f64> = (0..100_001).map(|k| f64::from(k) * 1e-3).collect();
    let r = server
        .post(
            &format!("/v1/models/{model_id}/evaluate"),
            &json!({"frequencies": freqs}),
        )
        .await;
    assert_problem(r, 422, Some("frequencies")).await;

    // Mach on a non-parametric model: 422 naming mach.
    let r = server
        .get(&format!("/v1/models/{model_id}/state-space?mach=0.5"))
        .await;
    assert_problem(r, 422, Some("mach")).await;
    let r = server
        .post(
            &format!("/v1/models/{model_id}/evaluate"),
            &json!({"mach": 0.5, "frequencies": [1.0]}),
        )
        .await;
    assert_problem(r, 422, Some("mach")).await;
    let r = server
        .get(&format!("/v1/models/{model_id}/state-space?mach=abc"))
        .await;
    assert_problem(r, 422, Some("mach")).await;
    let r = server
        .get(&format!("/v1/models/{model_id}/state-space?form=modal"))
        .await;
    assert_problem(r, 422, Some("form")).await;

    // reduced ↔ physical is not a conversion: 422.
    let r = server
        .post(
            &format!("/v1/models/{model_id}/evaluate"),
            &json!({"frequencies": [1.0], "frequency_unit": "reduced"}),
        )
        .await;
    assert_problem(r, 422, Some("frequency_unit")).await;

    // An invalid model import: 422, nothing stored.
    let mut broken = read_data("controller8.json");
    broken["B"] = json!([[1.0]]);
    assert_problem(server.post("/v1/models", &broken).await, 422, Some("B")).await;

    assert_eq!(
        server.stored().await,
        before,
        "a bad request left something stored"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn odd_bodies_are_client_errors_never_500() {
    let (server, dataset_id, model_id) = start(None).await;
    let before = server.stored().await;
    let deep = format!("{}{}", "[".repeat(5000), "]".repeat(5000));
    let bodies = [
        "null".to_string(),
        "[]".into(),
        "\"text\"".into(),
        "1e999".into(),
        "{}".into(),
        deep,
        r#"{"frequencies": "x", "mach": [1], "samples": {}}"#.into(),
        r#"{"kind": "realize", "dataset_id": 7, "options": []}"#.into(),
        format!(
            r#"{{"kind": "realize", "dataset_id": "{dataset_id}", "options": {{"order": -1, "form": "x"}}}}"#
        ),
        r#"{"frequencies": [], "frequency_unit": "furlongs"}"#.into(),
        r#"{"frequencies": [NaN, -Infinity], "mach": NaN}"#.into(),
        r#"{"name": "x", "A": [[1]], "B": [[1, 2]], "C": [], "D": [[[1]]], "time": "sometimes"}"#
            .into(),
    ];
    let targets = [
        "/v1/datasets".to_string(),
        "/v1/models".into(),
        "/v1/jobs".into(),
        format!("/v1/models/{model_id}/evaluate"),
    ];
    for target in &targets {
        for body in &bodies {
            let r = server
                .post_raw(target, "application/json", body.clone().into_bytes())
                .await;
            let status = r.status().as_u16();
            assert!(
                (400..500).contains(&status),
                "POST {target} {body:.60} answered {status}"
            );
            assert_problem(r, status, None).await;
        }
    }
    assert_eq!(server.stored().await, before);
}

/// The smallest imported models answer like any other: a one-state descriptor model
/// H(s) = c b / (s e − a) + d, checked against that formula.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_state_descriptor_models_are_served() {
    let (server, _, _) = start(None).await;
    let (e, a, b, c, d) = (2.0, -3.0, 0.5, 4.0, 0.25);
    let model = json!({
        "name": "one state", "time": "continuous",
        "E": [[e]], "A": [[a]], "B": [[b]], "C": [[c]], "D": [[d]],
    });
    let r = server.post("/v1/models", &model).await;
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let r = server.get(&format!("/v1/models/{id}/state-space")).await;
    assert_eq!(r.status(), 200);
    let ss: Value = r.json().await.unwrap();
    let poles = poles_of(&ss);
    assert_eq!(poles.len(), 1);
    assert!((poles[0] - C::new(a / e, 0.0)).abs() < 1e-14, "{poles:?}");
    let frequencies = [0.0, 0.3, 7.0];
    let r = server
        .post(
            &format!("/v1/models/{id}/evaluate"),
            &json!({"frequencies": frequencies}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let body: Value = r.json().await.unwrap();
    let values = response(&body["re"], &body["im"]);
    for (w, h) in frequencies.iter().zip(&values) {
        let s = C::new(0.0, *w);
        let expected = C::new(c * b, 0.0) / (s * C::new(e, 0.0) - C::new(a, 0.0)) + C::new(d, 0.0);
        assert!(
            (h[0][0] - expected).abs() < 1e-14,
            "at ω = {w}: {:?}",
            h[0][0]
        );
    }
}

/// A dataset over limits.max_points_per_dataset is a 422 naming the setting; a job whose
/// pencil would not fit jobs.memory_limit_bytes is refused before it is queued, saying what to
/// change; nothing is stored by either.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn points_and_memory_limits_are_clear_errors() {
    let server = Server::start(&[
        ("AEROROM_LIMITS__MAX_POINTS_PER_DATASET", "1000"),
        ("AEROROM_JOBS__MEMORY_LIMIT_BYTES", "1000000"),
    ]);
    let mut big = siso_dataset("too many");
    let frequencies: Vec<f64> = (0..1001).map(|k| 0.01 * f64::from(k)).collect();
    big["frequencies"] = json!(frequencies);
    big["samples"][0]["re"] = json!(vec![[[0.5]]; 1001]);
    big["samples"][0]["im"] = json!(vec![[[0.0]]; 1001]);
    let before = server.stored().await;
    let problem = assert_problem(server.post("/v1/datasets", &big).await, 422, None).await;
    assert!(
        problem
            .to_string()
            .contains("limits.max_points_per_dataset"),
        "{problem}"
    );
    assert_eq!(server.stored().await, before);

    // 640 values, under the limit. 40 frequencies of a SISO set: block directions give an 40 × 40 pencil (12.8 kB per
    // copy); a 4 × 4 set of 40 frequencies with block directions a 160 × 160 one (205 kB per
    // copy, over a 1 MB limit with ten copies), and with svd directions 40 × 40 again.
    let mut mimo = siso_dataset("mimo");
    let block = |x: f64| {
        json!([
            [x, 0.1, 0.2, 0.3],
            [0.0, x, 0.1, 0.2],
            [0.3, 0.0, x, 0.1],
            [0.2, 0.3, 0.0, x]
        ])
    };
    mimo["samples"][0]["re"] = json!((0..40)
        .map(|k| block(1.0 / (1.0 + f64::from(k))))
        .collect::<Vec<_>>());
    mimo["samples"][0]["im"] = json!((0..40)
        .map(|k| block(-0.01 * f64::from(k)))
        .collect::<Vec<_>>());
    // a real system is real at s = 0
    mimo["samples"][0]["im"][0] = json!(vec![vec![0.0; 4]; 4]);
    let dataset_id = server.create_dataset(&mimo).await;
    let before = server.stored().await;
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id, "options": {"tangential": "block"}}),
        )
        .await;
    let problem = assert_problem(r, 422, Some("options.tangential")).await;
    let text = problem.to_string();
    assert!(
        text.contains("memory_limit_bytes") && text.contains("svd"),
        "{text}"
    );
    assert_eq!(server.stored().await, before);
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset_id, "options": {"tangential": "svd"}}),
        )
        .await;
    assert_eq!(r.status(), 202, "svd directions fit");
}

/// The subspace family's `imposed_poles` (issue 25): a non-finite pole, more imposed states
/// than the order, imposed poles with a method that imposes none, and a set given both ways
/// with a pole whose conjugate is missing are each a 422 naming the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_imposed_poles() {
    let (server, dataset_id, _) = start(None).await;
    let before = server.stored().await;
    let job =
        |options: Value| json!({"kind": "realize", "dataset_id": dataset_id, "options": options});
    let poles = json!({"re": [-0.1, -0.2], "im": [1.0, 2.0]});
    let cases = [
        // two pairs are four states
        json!({"method": "sidpev", "order": 3, "imposed_poles": poles}),
        json!({"method": "subspace", "order": 6, "imposed_poles": poles}),
        json!({"method": "loewner", "imposed_poles": poles}),
        json!({"method": "sidort", "order": 6}),
        // given both ways for the first pair, the second's conjugate is missing
        json!({"method": "sidort", "order": 6,
               "imposed_poles": {"re": [-0.1, -0.1, -0.2], "im": [1.0, -1.0, 2.0]}}),
        json!({"method": "sidort", "order": 6, "imposed_poles": {"re": [-0.1], "im": []}}),
        json!({"method": "sidort", "order": 6, "imposed_poles": {"flutter_job_id": "x"}}),
    ];
    for options in cases {
        let r = server.post("/v1/jobs", &job(options.clone())).await;
        assert_problem(r, 422, Some("options.imposed_poles")).await;
    }
    // a non-finite pole: the bare NaN token is read, then refused at its field
    let text = serde_json::to_string(&job(json!({"method": "sidpev", "order": 6,
        "imposed_poles": {"re": [-0.1], "im": [12345.0]}})))
    .unwrap()
    .replace("12345.0", "NaN");
    let r = server
        .post_raw("/v1/jobs", "application/json", text.into_bytes())
        .await;
    assert_problem(r, 422, Some("options.imposed_poles")).await;
    assert_eq!(server.stored().await, before, "a bad job stored something");
}
