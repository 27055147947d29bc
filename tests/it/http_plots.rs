//! `GET /v1/models/{id}/plots/{kind}.svg` (issue 13 item 3) for a non-parametric model
//! (ha145a_dlm.json realized), a parametric one (possio_train.json, global basis) and a
//! discrete one (controller8.json discretized at h = 0.05 s): every kind that applies is a
//! 200 image/svg+xml that parses as XML, carries its axis labels, and holds as many curves
//! (polylines of stroke width 2), data points and poles (circles) as asked, counted from the
//! data files and the state-space endpoint; bad options are 422s naming them.

use std::time::Duration;

use crate::support::server::{assert_problem, Server};
use crate::support::*;
use serde_json::{json, Value};

/// What a plot holds, counted from its XML.
struct Svg {
    curves: usize,
    circles: usize,
    texts: Vec<String>,
}

impl Svg {
    fn has_text(&self, part: &str) -> bool {
        self.texts.iter().any(|t| t.contains(part))
    }
}

fn count(svg: &str) -> Svg {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    let nodes: Vec<roxmltree::Node> = doc.descendants().filter(|n| n.is_element()).collect();
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    Svg {
        curves: nodes
            .iter()
            .filter(|n| {
                n.tag_name().name() == "polyline" && n.attribute("stroke-width") == Some("2")
            })
            .count(),
        circles: nodes
            .iter()
            .filter(|n| n.tag_name().name() == "circle")
            .count(),
        texts: nodes
            .iter()
            .filter(|n| n.tag_name().name() == "text")
            .filter_map(|n| n.text().map(str::to_string))
            .collect(),
    }
}

async fn plot(server: &Server, model: &str, kind: &str, query: &str) -> Svg {
    let path = format!("/v1/models/{model}/plots/{kind}.svg{query}");
    let r = server.get(&path).await;
    let status = r.status();
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let body = r.text().await.unwrap();
    assert_eq!(status, 200, "GET {path}: {body}");
    assert_eq!(ct, "image/svg+xml", "GET {path}");
    count(&body)
}

async fn refused(server: &Server, model: &str, kind: &str, query: &str, field: &str) {
    let path = format!("/v1/models/{model}/plots/{kind}.svg{query}");
    assert_problem(server.get(&path).await, 422, Some(field)).await;
}

async fn realize(server: &Server, dataset: &Value, options: Value) -> (String, String) {
    let dataset_id = server.create_dataset(dataset).await;
    let job = server.create_job(&dataset_id, options).await;
    let job = server.wait_job(&job, None, Duration::from_secs(600)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    (dataset_id, job["model_id"].as_str().unwrap().to_string())
}

fn positive_frequencies(dataset: &Value) -> usize {
    frequencies(dataset).iter().filter(|f| **f > 0.0).count()
}

fn pole_count(ss: &Value) -> usize {
    ss["poles"]["re"].as_array().map_or(0, Vec::len)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn non_parametric_model_every_kind() {
    let server = Server::start(&[]);
    let data = read_data("ha145a_dlm.json");
    let (dataset_id, id) = realize(&server, &data, json!({})).await;
    let n_f = positive_frequencies(&data);

    // two pairs: a gain and a phase curve each; data dots in both panels, and one legend dot
    let bode = plot(&server, &id, "bode", "?channels=1-1,2-1").await;
    assert_eq!(bode.curves, 4);
    assert_eq!(bode.circles, 2 * 2 * n_f + 1);
    for label in [
        "gain (dB)",
        "phase (deg)",
        "reduced frequency k",
        "Q1 ← q1",
        "Q2 ← q1",
    ] {
        assert!(
            bode.has_text(label),
            "bode lacks {label:?}: {:?}",
            bode.texts
        );
    }
    assert!(bode.has_text("HA145A"), "the title names the model");
    // every pair by default
    assert_eq!(plot(&server, &id, "bode", "").await.curves, 2 * 4);

    let sigma = plot(&server, &id, "sigma", "?frequencies=0.01,1").await;
    assert_eq!(sigma.curves, 2);
    assert!(sigma.has_text("singular value of H (dB)") && sigma.has_text("σ2"));

    let ss = server
        .get_json(&format!("/v1/models/{id}/state-space"))
        .await;
    let poles = plot(&server, &id, "poles", "").await;
    assert_eq!(poles.circles, pole_count(&ss) + 1);
    assert!(poles.has_text("imaginary axis (dashed)") && poles.has_text("Re s̄ (reduced, U/b)"));

    let summary = server.get_json(&format!("/v1/models/{id}")).await;
    let sv = summary["quality"]["singular_values"].as_array().unwrap();
    let positive = sv.iter().filter(|v| v.as_f64().unwrap() > 0.0).count();
    let decay = plot(&server, &id, "singular-values", "").await;
    assert_eq!((decay.curves, decay.circles), (1, positive));
    assert!(decay.has_text("σᵢ / σ₁") && decay.has_text("index i"));
    assert!(
        decay.texts.iter().any(|t| t.contains("order r = ")),
        "{:?}",
        decay.texts
    );

    let error = plot(&server, &id, "error", "").await;
    assert_eq!((error.curves, error.circles), (1, n_f + 1));
    assert!(error.has_text("‖Ĥ − H‖_F / ‖H‖_F"));

    refused(&server, &id, "mach-sweep", "", "kind").await;
    refused(&server, &id, "bode", "?channels=3-1", "channels").await;
    refused(&server, &id, "bode", "?channels=1:1", "channels").await;
    refused(&server, &id, "bode", "?frequencies=5,1", "frequencies").await;
    refused(&server, &id, "bode", "?frequencies=0,1", "frequencies").await;
    refused(&server, &id, "bode", "?mach=0.5", "mach").await;
    refused(&server, &id, "bode", "?colour=red", "colour").await;
    refused(&server, &id, "poles", "?frequencies=1,2", "frequencies").await;
    refused(&server, &id, "sigma", "?channels=1-1", "channels").await;
    refused(&server, &id, "singular-values", "?mach=0.5", "mach").await;
    let r = server
        .get(&format!("/v1/models/{id}/plots/nyquist.svg"))
        .await;
    assert_problem(r, 404, None).await;
    let r = server.get("/v1/models/nope/plots/bode.svg").await;
    assert_problem(r, 404, None).await;

    // without its dataset the error plot has nothing to compare with; bode draws no dots
    assert_eq!(
        server
            .delete(&format!("/v1/datasets/{dataset_id}"))
            .await
            .status(),
        204
    );
    refused(&server, &id, "error", "", "kind").await;
    let bode = plot(&server, &id, "bode", "?channels=1-1").await;
    assert_eq!((bode.curves, bode.circles), (2, 0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parametric_model_every_kind() {
    let server = Server::start(&[]);
    let data = read_data("possio_train.json");
    let options = json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6});
    let (_, id) = realize(&server, &data, options).await;
    let n_f = positive_frequencies(&data);
    let machs: Vec<f64> = data["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["mach"].as_f64().unwrap())
        .collect();

    // Mach 0.4 is a training Mach: its samples are drawn over the curves
    let training = machs[9];
    assert!((training - 0.4).abs() < 1e-9);
    let bode = plot(
        &server,
        &id,
        "bode",
        &format!("?mach={training}&channels=1-1,2-2,3-3"),
    )
    .await;
    assert_eq!(bode.curves, 6);
    assert_eq!(bode.circles, 2 * 3 * n_f + 1);
    assert!(bode.has_text("c_m_theta ← theta") && bode.has_text("Mach 0.4"));
    // between training values there are no data to draw
    let between = plot(&server, &id, "bode", "?mach=0.42&channels=1-1").await;
    assert_eq!((between.curves, between.circles), (2, 0));

    assert_eq!(plot(&server, &id, "sigma", "?mach=0.42").await.curves, 3);
    let ss = server
        .get_json(&format!("/v1/models/{id}/state-space?mach=0.42"))
        .await;
    assert_eq!(
        plot(&server, &id, "poles", "?mach=0.42").await.circles,
        pole_count(&ss) + 1
    );
    let decay = plot(&server, &id, "singular-values", "").await;
    assert!(decay.curves == 1 && decay.circles > 0);

    // the error at every training Mach, or at those asked
    assert_eq!(plot(&server, &id, "error", "").await.curves, machs.len());
    let one = plot(&server, &id, "error", &format!("?mach={training}")).await;
    assert_eq!((one.curves, one.circles), (1, n_f + 1));

    let sweep = plot(&server, &id, "mach-sweep", "").await;
    assert_eq!(sweep.curves, 5);
    let sweep = plot(&server, &id, "mach-sweep", "?mach=0.3,0.5,0.6&entry=2-1").await;
    assert_eq!((sweep.curves, sweep.circles), (3, 0));
    assert!(
        sweep.has_text("Mach 0.6") && sweep.texts.iter().any(|t| t.contains("c_m_theta ← h/b"))
    );

    refused(&server, &id, "bode", "", "mach").await;
    refused(&server, &id, "bode", "?mach=0.3,0.5", "mach").await;
    refused(&server, &id, "bode", "?mach=0.9", "mach").await;
    refused(&server, &id, "poles", "?mach=fast", "mach").await;
    refused(&server, &id, "error", "?mach=0.42", "mach").await;
    refused(&server, &id, "mach-sweep", "?entry=4-1", "entry").await;
    refused(&server, &id, "mach-sweep", "?entry=0-1", "entry").await;
    refused(&server, &id, "mach-sweep", "?channels=1-1", "channels").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn discrete_model_every_kind() {
    let server = Server::start(&[]);
    let r = server
        .post("/v1/models", &read_data("controller8.json"))
        .await;
    assert_eq!(r.status(), 201);
    let continuous = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let h = 0.05;
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "discretize", "model_id": continuous,
                    "options": {"sampling_time": h, "method": "zoh"}}),
        )
        .await;
    assert_eq!(r.status(), 202);
    let job = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let job = server.wait_job(&job, None, Duration::from_secs(120)).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let id = job["model_id"].as_str().unwrap().to_string();

    let bode = plot(&server, &id, "bode", "").await;
    assert_eq!((bode.curves, bode.circles), (2 * 4, 0));
    assert!(bode.has_text("frequency ω (rad/s)") && bode.has_text("discrete, h = 0.05 s"));
    let nyquist = std::f64::consts::PI / h;
    plot(&server, &id, "bode", &format!("?frequencies=0.1,{nyquist}")).await;
    refused(
        &server,
        &id,
        "bode",
        &format!("?frequencies=0.1,{}", 1.01 * nyquist),
        "frequencies",
    )
    .await;
    assert_eq!(plot(&server, &id, "sigma", "").await.curves, 2);

    let ss = server
        .get_json(&format!("/v1/models/{id}/state-space"))
        .await;
    let poles = plot(&server, &id, "poles", "").await;
    assert_eq!(poles.circles, pole_count(&ss) + 1);
    assert!(poles.has_text("unit circle |z| = 1 (dashed)") && poles.has_text("Re z"));

    // neither Loewner singular values nor data: refused naming the kind
    refused(&server, &id, "singular-values", "", "kind").await;
    refused(&server, &id, "error", "", "kind").await;
    refused(&server, &id, "mach-sweep", "", "kind").await;
    // the continuous model it came from was imported: the same
    refused(&server, &continuous, "error", "", "kind").await;
    assert_eq!(plot(&server, &continuous, "poles", "").await.circles, 8 + 1);
}
