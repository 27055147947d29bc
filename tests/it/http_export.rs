//! `GET /v1/models/{id}/state-space.mat|.npz` (issue 13 item 2; `state-space?format=mat|npz`
//! for older scripts answers the same bytes, outside the document): the files read back by
//! scipy (`scipy.io.loadmat`) and numpy (`numpy.load`) in the test venv hold the JSON body's
//! matrices bit for bit, the sampling time, and the channel names — for a model realized from
//! data (ODE and descriptor form), an instance of a parametric model, and a discrete model.

use crate::support;

use std::time::Duration;

use serde_json::{json, Value};

use crate::support::python::run_python;
use crate::support::server::{assert_problem, Server};

/// Prints {"mat": {...}, "npz": {...}}: matrices as nested lists, text as str, names as lists.
const READ_BACK: &str = r#"
import json, sys
import numpy as np, scipy.io

def text(a):
    return "".join(np.asarray(a).ravel().tolist())

def mat(path):
    out = {}
    for k, v in scipy.io.loadmat(path).items():
        if k.startswith("__"):
            continue
        if v.dtype == object:
            out[k] = [text(c) for c in v.ravel()]
        elif v.dtype.kind == "U":
            out[k] = text(v)
        else:
            assert v.dtype == np.float64, (k, v.dtype)
            out[k] = v.tolist()
    return out

def npz(path):
    with np.load(path) as z:
        out = {k: z[k].tolist() for k in z.files}
        for k in z.files:
            assert z[k].dtype.kind in "fU", (k, z[k].dtype)
    return out

print(json.dumps({"mat": mat(sys.argv[1]), "npz": npz(sys.argv[2])}))
"#;

fn bits(v: &Value) -> Vec<Vec<u64>> {
    support::matrix(v)
        .iter()
        .map(|r| r.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// Downloads the state space as JSON, .mat and .npz, and compares the files with the JSON.
async fn check_exports(server: &Server, model_id: &str, query: &str) {
    let path = format!("/v1/models/{model_id}/state-space?{query}");
    let ss = server.get_json(&path).await;
    let dir = tempfile::tempdir().expect("temp dir");
    let mut files = Vec::new();
    for (format, content_type) in [
        ("mat", "application/x-matlab-data"),
        ("npz", "application/octet-stream"),
    ] {
        let r = server
            .get(&format!(
                "/v1/models/{model_id}/state-space.{format}?{query}"
            ))
            .await;
        assert_eq!(r.status(), 200, "{format}");
        // the query form older scripts use, which the document leaves out so that the JSON
        // operation stays JSON for generated clients: the same file
        let legacy = server
            .client
            .get(server.url(&format!("{path}&format={format}")))
            .send()
            .await
            .expect("GET");
        assert_eq!(legacy.status(), 200, "{format}");
        let header = |name: &str| {
            r.headers()
                .get(name)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("")
                .to_string()
        };
        assert_eq!(header("content-type"), content_type);
        let disposition = header("content-disposition");
        assert!(
            disposition.starts_with("attachment; filename=\"")
                && disposition.ends_with(&format!(".{format}\"")),
            "{disposition}"
        );
        let file = dir.path().join(format!("model.{format}"));
        let bytes = r.bytes().await.expect("body");
        assert_eq!(legacy.bytes().await.expect("body"), bytes, "{format}");
        std::fs::write(&file, bytes).expect("write");
        files.push(file.to_str().expect("path").to_string());
    }
    let out = run_python(READ_BACK, &[&files[0], &files[1]]);
    let read: Value = serde_json::from_str(&out).expect("read-back JSON");
    for kind in ["mat", "npz"] {
        let file = &read[kind];
        for key in ["A", "B", "C", "D", "E", "D1", "D2"] {
            if ss[key].is_null() {
                assert!(file[key].is_null(), "{kind}: {key} is null in the JSON");
            } else {
                assert_eq!(bits(&file[key]), bits(&ss[key]), "{kind}: {key} ({query})");
            }
        }
        let ts = ss["sampling_time"].as_f64().unwrap_or(0.0);
        assert_eq!(file["Ts"], json!([[ts]]), "{kind}: Ts");
        let n_u = support::matrix(&ss["D"])[0].len();
        let names = |v: &Value, n: usize| {
            if v.is_null() {
                json!(vec![""; n])
            } else {
                v.clone()
            }
        };
        assert_eq!(file["InputName"], names(&ss["inputs"], n_u), "{kind}");
        let n_y = support::matrix(&ss["D"]).len();
        assert_eq!(file["OutputName"], names(&ss["outputs"], n_y), "{kind}");
        assert_eq!(file["time"], ss["time"], "{kind}");
        assert_eq!(file["form"], ss["form"], "{kind}");
        assert_eq!(file["model_id"], model_id, "{kind}");
        match ss["mach"].as_f64() {
            Some(m) => assert_eq!(file["mach"], json!([[m]]), "{kind}: mach"),
            None => assert!(file["mach"].is_null(), "{kind}: mach"),
        }
    }
}

async fn realized(server: &Server, dataset_id: &str, options: Value) -> String {
    let job = server.create_job(dataset_id, options).await;
    let done = server
        .wait_job(&job, Some("succeeded"), Duration::from_secs(120))
        .await;
    done["model_id"].as_str().expect("model id").to_string()
}

#[tokio::test]
async fn exports_read_back_with_scipy_and_numpy() {
    let server = Server::start(&[]);

    // realized from data, with named channels: ODE form (D1, D2) and descriptor form (E)
    let mut siso = support::siso_dataset("named");
    siso["inputs"] = json!(["δ elevator"]);
    siso["outputs"] = json!(["pitch rate"]);
    let dataset = server.create_dataset(&siso).await;
    let model = realized(&server, &dataset, json!({})).await;
    check_exports(&server, &model, "form=ode").await;
    check_exports(&server, &model, "form=descriptor").await;

    // a parametric model from an OP4 file (three Mach numbers), at a Mach number between
    let dir = support::data_path("op4");
    let op4 = std::fs::read(dir.join("qhh_multi_mach.op4")).expect("fixture");
    let r = server
        .post_raw(
            "/v1/datasets?matrix=QHH&k=0.01,0.1,0.3,0.6,1&mach=0.3,0.6,0.8",
            "application/x-nastran-op4",
            op4,
        )
        .await;
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.expect("summary")["id"]
        .as_str()
        .expect("id")
        .to_string();
    let parametric = realized(
        &server,
        &id,
        json!({"parametric": {"method": "global_basis"}}),
    )
    .await;
    check_exports(&server, &parametric, "mach=0.45").await;

    // a discrete model, imported, without names
    let r = server
        .post(
            "/v1/models",
            &json!({"name": "discrete", "time": "discrete", "sampling_time": 0.05,
                    "A": [[0.5, 0.1], [-0.2, 0.7]], "B": [[1.0], [0.25]],
                    "C": [[0.3, -1.5], [2.0, 0.0]], "D": [[0.0], [0.1]]}),
        )
        .await;
    assert_eq!(r.status(), 201);
    let discrete = r.json::<Value>().await.expect("summary")["id"]
        .as_str()
        .expect("id")
        .to_string();
    check_exports(&server, &discrete, "").await;

    // an unknown format names the parameter
    let r = server
        .get(&format!("/v1/models/{discrete}/state-space?format=csv"))
        .await;
    assert_problem(r, 422, Some("format")).await;
}
