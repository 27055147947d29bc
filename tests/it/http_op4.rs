//! `POST /v1/datasets` with an OP4 body (issue 13 item 1): the QHH of files written by
//! pyNastran becomes a dataset in reduced frequency whose values equal the written ones to the
//! last bit, block j of the matrix being Q(i·k_j) for the j-th (Mach, k) pair, Mach-major; and
//! every mismatch is a 422 naming the query parameter or the OP4 line.

use crate::support;

use serde_json::Value;

use crate::support::server::{assert_problem, Server};

const OP4: &str = "application/x-nastran-op4";

fn fixture(name: &str) -> (Vec<u8>, Value) {
    let dir = support::data_path("op4");
    let op4 = std::fs::read(dir.join(format!("{name}.op4"))).expect("op4 fixture");
    let json = std::fs::read(dir.join(format!("{name}.json"))).expect("json fixture");
    (op4, serde_json::from_slice(&json).expect("fixture JSON"))
}

fn list(v: &Value) -> String {
    v.as_array()
        .expect("list")
        .iter()
        .map(|x| x.as_f64().expect("number").to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// The QHH entry of a fixture's JSON.
fn qhh(expected: &Value) -> &Value {
    expected["matrices"]
        .as_array()
        .expect("matrices")
        .iter()
        .find(|m| m["name"] == "QHH")
        .expect("QHH in the fixture")
}

/// The stored dataset holds block (mach b, k kk) of the written matrix at sample b,
/// frequency kk, bit for bit.
fn assert_blocks(data: &Value, expected: &Value) {
    let q = qhh(expected);
    let single = q["precision"] == "single";
    let exact = |x: &Value| {
        let x = x.as_f64().expect("number");
        if single {
            f64::from(x as f32)
        } else {
            x
        }
    };
    let n_h = q["nrows"].as_u64().expect("nrows") as usize;
    let ks = expected["k"].as_array().expect("k");
    let samples = data["samples"].as_array().expect("samples");
    let n_mach = expected["mach"].as_array().map_or(1, Vec::len);
    assert_eq!(samples.len(), n_mach);
    assert_eq!(data["frequencies"], expected["k"]);
    assert_eq!(data["frequency_unit"], "reduced");
    for (b, sample) in samples.iter().enumerate() {
        if n_mach > 1 {
            assert_eq!(sample["mach"], expected["mach"][b]);
        }
        for kk in 0..ks.len() {
            for i in 0..n_h {
                for j in 0..n_h {
                    let column = (b * ks.len() + kk) * n_h + j;
                    for part in ["re", "im"] {
                        let got = sample[part][kk][i][j].as_f64().expect("stored number");
                        assert_eq!(
                            got.to_bits(),
                            exact(&q[part][i][column]).to_bits(),
                            "sample {b} k {kk} entry ({i}, {j}) {part}"
                        );
                    }
                }
            }
        }
    }
}

async fn post_op4(server: &Server, query: &str, body: Vec<u8>) -> reqwest::Response {
    server
        .post_raw(&format!("/v1/datasets?{query}"), OP4, body)
        .await
}

#[tokio::test]
async fn op4_files_become_datasets_bit_for_bit() {
    let server = Server::start(&[]);
    for name in [
        "qhh_dense_double",
        "qhh_dense_single",
        "qhh_sparse_double",
        "qhh_bigmat_double",
        "qhh_multi_mach",
        "several",
    ] {
        let (op4, expected) = fixture(name);
        let mut query = format!("matrix=QHH&k={}&name={name}", list(&expected["k"]));
        if expected["mach"].is_array() {
            query.push_str(&format!("&mach={}", list(&expected["mach"])));
        }
        let r = post_op4(&server, &query, op4).await;
        assert_eq!(
            r.status(),
            201,
            "{name}: {}",
            r.text().await.unwrap_or_default()
        );
        let summary: Value = r.json().await.expect("summary");
        assert_eq!(summary["name"], name);
        assert_eq!(summary["frequency_unit"], "reduced");
        assert_eq!(summary["n_inputs"], 3);
        assert_eq!(summary["n_outputs"], 3);
        let id = summary["id"].as_str().expect("id");
        let data = server.get_json(&format!("/v1/datasets/{id}/data")).await;
        assert_blocks(&data, &expected);
        if expected["mach"].is_array() {
            assert_eq!(summary["parameter"], "mach");
            assert_eq!(summary["mach"], expected["mach"]);
        }
    }
}

#[tokio::test]
async fn one_mach_number_makes_a_plain_dataset() {
    let server = Server::start(&[]);
    let (op4, expected) = fixture("qhh_dense_double");
    let query = format!("matrix=QHH&k={}&mach=0.5", list(&expected["k"]));
    let r = post_op4(&server, &query, op4).await;
    assert_eq!(r.status(), 201);
    let summary: Value = r.json().await.expect("summary");
    assert!(summary["parameter"].is_null(), "{summary}");
    assert!(
        summary["description"]
            .as_str()
            .unwrap_or("")
            .contains("Mach 0.5"),
        "{summary}"
    );
}

#[tokio::test]
async fn mismatches_name_the_parameter_or_the_record() {
    let server = Server::start(&[]);
    let (op4, expected) = fixture("qhh_dense_double");
    let ks = list(&expected["k"]);
    let before = server.stored().await;

    // 8 blocks in the file, 7 values of k
    let fewer = ks.rsplit_once(',').expect("several k").0.to_string();
    let r = post_op4(&server, &format!("matrix=QHH&k={fewer}"), op4.clone()).await;
    let body = assert_problem(r, 422, Some("k")).await;
    assert!(body.to_string().contains("8 blocks"), "{body}");

    // 8 blocks are 8 values of k at one Mach number, not at three
    let r = post_op4(
        &server,
        &format!("matrix=QHH&k={ks}&mach=0.3,0.5,0.7"),
        op4.clone(),
    )
    .await;
    assert_problem(r, 422, Some("mach")).await;

    // a matrix the file does not hold: the message lists those it does
    let r = post_op4(&server, &format!("matrix=KHH&k={ks}"), op4.clone()).await;
    let body = assert_problem(r, 422, Some("matrix")).await;
    assert!(body.to_string().contains("QHH"), "{body}");

    // required and well-formed parameters
    let r = post_op4(&server, &format!("k={ks}"), op4.clone()).await;
    assert_problem(r, 422, Some("matrix")).await;
    let r = post_op4(&server, "matrix=QHH", op4.clone()).await;
    assert_problem(r, 422, Some("k")).await;
    let r = post_op4(&server, "matrix=QHH&k=0.1,abc", op4.clone()).await;
    assert_problem(r, 422, Some("k[1]")).await;
    let r = post_op4(
        &server,
        &format!("matrix=QHH&k={ks}&mach=0.5,x"),
        op4.clone(),
    )
    .await;
    assert_problem(r, 422, Some("mach[1]")).await;
    let r = post_op4(&server, &format!("matrix=QHH&k={ks}&order=4"), op4.clone()).await;
    assert_problem(r, 422, Some("order")).await;

    // k must rise, as a dataset's frequencies must
    let falling: Vec<&str> = ks.split(',').rev().collect();
    let r = post_op4(
        &server,
        &format!("matrix=QHH&k={}", falling.join(",")),
        op4.clone(),
    )
    .await;
    assert_problem(r, 422, Some("k[1]")).await;

    // Mach numbers as a parametric dataset's: distinct, in [0, 1)
    let (multi, multi_expected) = fixture("qhh_multi_mach");
    let mks = list(&multi_expected["k"]);
    let r = post_op4(
        &server,
        &format!("matrix=QHH&k={mks}&mach=0.3,0.6,1.2"),
        multi,
    )
    .await;
    assert_problem(r, 422, Some("mach[2]")).await;

    // the OP4 parameters with a JSON body
    let r = server
        .post(
            &format!("/v1/datasets?k={ks}"),
            &support::siso_dataset("json with k"),
        )
        .await;
    assert_problem(r, 422, Some("k")).await;

    // neither JSON nor OP4
    let r = server
        .post_raw("/v1/datasets?matrix=QHH", "text/plain", op4.clone())
        .await;
    assert_problem(r, 415, None).await;

    assert_eq!(server.stored().await, before, "nothing was stored");
}

#[tokio::test]
async fn broken_files_name_the_line() {
    let server = Server::start(&[]);
    let (op4, expected) = fixture("qhh_dense_double");
    let query = format!("matrix=QHH&k={}", list(&expected["k"]));
    let message = |body: &Value| {
        body["errors"][0]["message"]
            .as_str()
            .unwrap_or("")
            .to_string()
    };

    // binary OP4
    let (binary, _) = fixture("qhh_binary");
    let r = post_op4(&server, &query, binary).await;
    let body = assert_problem(r, 422, Some("body")).await;
    assert!(message(&body).contains("line 1:"), "{body}");
    assert!(message(&body).contains("binary"), "{body}");

    // truncated in the middle of the matrix
    let text = String::from_utf8(op4).expect("text");
    let cut = &text[..text.len() / 2];
    let cut = &cut[..cut.rfind('\n').expect("a line")];
    let lines = cut.lines().count();
    let r = post_op4(&server, &query, cut.as_bytes().to_vec()).await;
    let body = assert_problem(r, 422, Some("body")).await;
    assert!(
        message(&body).contains(&format!("line {lines}:")) || message(&body).contains("NW"),
        "{body}"
    );

    // a header with an unknown type
    let bad = text.replacen("       4QHH", "       7QHH", 1);
    let r = post_op4(&server, &query, bad.into_bytes()).await;
    let body = assert_problem(r, 422, Some("body")).await;
    assert!(message(&body).starts_with("OP4 line 1:"), "{body}");
}
