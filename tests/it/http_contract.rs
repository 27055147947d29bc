//! Issue 23: answers a client can rely on — no silent `null` where a number overflowed.

use serde_json::{json, Value};

use crate::support::server::{assert_problem, Server};

/// H(s) = 1/(s + 1e-310) at s = 0 is 1e310, beyond f64: the answer names the frequency, where
/// it used to be a `null` in the matrix that a client would read as a missing value.
#[tokio::test]
async fn a_response_that_overflows_is_a_problem_naming_the_frequency() {
    let server = Server::start(&[]);
    let model = server
        .import_model(
            &json!({"name": "nearly an integrator", "time": "continuous",
            "frequency_unit": "rad/s", "A": [[-1e-310]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]}),
        )
        .await;
    let path = format!("/v1/models/{model}/evaluate");
    let r = server
        .post(
            &path,
            &json!({"frequencies": [1.0, 0.0], "frequency_unit": "hz"}),
        )
        .await;
    assert_problem(r, 422, Some("frequencies[1]")).await;
    // a frequency away from the pole is answered: |H(2πi)| = 1/(2π)
    let r = server
        .post(
            &path,
            &json!({"frequencies": [1.0], "frequency_unit": "hz"}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let body: serde_json::Value = r.json().await.unwrap();
    let (re, im) = (
        body["re"][0][0][0].as_f64().unwrap(),
        body["im"][0][0][0].as_f64().unwrap(),
    );
    let magnitude = (re * re + im * im).sqrt();
    assert!(
        (magnitude - 1.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12,
        "{body}"
    );
}

/// A client that writes its whole request before it reads (Python's urllib, many CI steps),
/// posting a large body with a read-only token: it reads the 403 problem document, where the
/// service used to answer and close while the body was still coming (a broken pipe).
#[test]
fn a_refused_large_body_is_read_before_the_answer() {
    use std::io::{Read, Write};

    let created = std::process::Command::new(env!("CARGO_BIN_EXE_aerorom"))
        .args([
            "token", "create", "--name", "reader", "--tenant", "t", "--scopes", "read",
        ])
        .output()
        .unwrap();
    let token: serde_json::Value = serde_json::from_slice(&created.stdout).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("aerorom.toml");
    std::fs::write(&config, token["config"].as_str().unwrap()).unwrap();
    let server = Server::start_with_args(&[], &["--config", config.to_str().unwrap()]);

    // 8 MB: well beyond what the socket buffers of both ends hold, so the writes must wait
    // for the service to read
    let body = format!(
        "{{\"name\": \"big\", \"description\": \"{}\"}}",
        "x".repeat(8 << 20)
    );
    let mut stream =
        std::net::TcpStream::connect(server.base.trim_start_matches("http://")).unwrap();
    stream
        .set_read_timeout(Some(std::time::Duration::from_secs(60)))
        .unwrap();
    let head = format!(
        "POST /v1/datasets HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        token["secret"].as_str().unwrap(),
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream
        .write_all(body.as_bytes())
        .expect("the whole body is accepted before the answer");
    let mut answer = Vec::new();
    let mut buffer = [0u8; 4096];
    loop {
        match stream.read(&mut buffer) {
            Ok(0) => break,
            Ok(n) => answer.extend_from_slice(&buffer[..n]),
            Err(e) => panic!("reading the answer: {e}"),
        }
        let text = String::from_utf8_lossy(&answer);
        if let Some((headers, body)) = text.split_once("\r\n\r\n") {
            let length = headers.lines().find_map(|l| {
                l.to_ascii_lowercase()
                    .strip_prefix("content-length:")
                    .map(|v| v.trim().parse::<usize>().unwrap())
            });
            if length.is_some_and(|n| body.len() >= n) {
                break;
            }
        }
    }
    let text = String::from_utf8_lossy(&answer);
    assert!(text.starts_with("HTTP/1.1 403"), "{text}");
    crate::support::conformance::check_raw("POST", "/v1/datasets", &answer);
    assert!(text.contains("application/problem+json"), "{text}");
    assert!(text.contains("\"status\":403"), "{text}");
}

/// Issue 23 item 3: what is sure to fail is refused when the job is posted. An exact hold of a
/// model with a polynomial part (D1·s) or a singular E is a 422 naming `model_id` and saying
/// the way out; the Loewner-driven method, which reads only the response, is queued.
#[tokio::test]
async fn an_exact_hold_of_an_improper_model_is_refused_at_post() {
    let server = Server::start(&[]);
    let with_d1 = server
        .import_model(&json!({"name": "lag plus derivative", "time": "continuous",
            "frequency_unit": "rad/s", "A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]],
            "D1": [[0.5]]}))
        .await;
    // E = diag(1, 0): one finite pole and an infinite one
    let singular_e = server
        .import_model(&json!({"name": "descriptor", "time": "continuous",
            "frequency_unit": "rad/s", "E": [[1.0, 0.0], [0.0, 0.0]],
            "A": [[-1.0, 0.0], [0.0, 1.0]], "B": [[1.0], [1.0]], "C": [[1.0, 1.0]], "D": [[0.0]]}))
        .await;
    for model in [&with_d1, &singular_e] {
        for method in ["zoh", "foh", "tustin"] {
            let r = server
                .post(
                    "/v1/jobs",
                    &json!({"kind": "discretize", "model_id": model,
                    "options": {"sampling_time": 0.05, "method": method}}),
                )
                .await;
            let problem = assert_problem(r, 422, Some("model_id")).await;
            assert!(
                problem.to_string().contains("loewner"),
                "{method}: {problem}"
            );
        }
    }
    let jobs = server.get_json("/v1/jobs").await;
    assert_eq!(jobs["items"], json!([]), "nothing was queued");
    let r = server
        .post(
            "/v1/jobs",
            &json!({"kind": "discretize", "model_id": with_d1,
            "options": {"sampling_time": 0.05, "method": "loewner"}}),
        )
        .await;
    assert_eq!(r.status(), 202, "{}", r.text().await.unwrap_or_default());
}

/// A descriptor model of order `finite + polynomial blocks`: two finite poles (−1, and −0.2 ± 3i
/// through a 2 × 2 block), and for each coefficient `d_k` of s^k (k ≥ 1) a nilpotent Jordan
/// block N of size k + 1 in E with A = I there: (sN − I)⁻¹ = −Σ sʲNʲ, so that C = −d_k e₁ᵀ and
/// B = e_{k+1} add d_k·s^k to H(s) (the construction of an improper transfer function's
/// infinite part).
fn descriptor_with_polynomial(coefficients: &[f64]) -> Value {
    let sizes: Vec<usize> = (0..coefficients.len()).map(|k| k + 2).collect();
    let n = 3 + sizes.iter().sum::<usize>();
    let mut e = vec![vec![0.0; n]; n];
    let mut a = vec![vec![0.0; n]; n];
    let (mut b, mut c) = (vec![vec![0.0]; n], vec![vec![0.0; n]]);
    e[0][0] = 2.0;
    a[0][0] = -2.0;
    b[0][0] = 1.0;
    c[0][0] = 0.7;
    // -0.2 ± 3i, with E = [[1, 0.5], [0, 1]] (invertible but not the identity)
    e[1][1] = 1.0;
    e[1][2] = 0.5;
    e[2][2] = 1.0;
    let (sigma, omega) = (-0.2, 3.0);
    // A = E·[[σ, −ω], [ω, σ]]
    a[1][1] = sigma + 0.5 * omega;
    a[1][2] = -omega + 0.5 * sigma;
    a[2][1] = omega;
    a[2][2] = sigma;
    b[1][0] = 1.0;
    b[2][0] = -0.5;
    c[0][1] = 0.3;
    c[0][2] = 1.1;
    let mut at = 3;
    for (k, &d) in coefficients.iter().enumerate() {
        let size = k + 2;
        for i in 0..size {
            a[at + i][at + i] = 1.0;
            if i + 1 < size {
                e[at + i][at + i + 1] = 1.0;
            }
        }
        c[0][at] = -d;
        b[at + size - 1][0] = 1.0;
        at += size;
    }
    json!({"name": "descriptor", "time": "continuous", "frequency_unit": "rad/s",
        "E": e, "A": a, "B": b, "C": c, "D": [[0.25]]})
}

/// Issue 23 item 5: the ODE form of imported descriptor models, E invertible or singular with
/// a polynomial part up to s²; it answers as the descriptor model does (a dense solve of
/// (sE − A)x = B here), and a part of degree 3 is a 422 naming `form`.
#[tokio::test]
async fn imported_descriptor_models_have_an_ode_form() {
    use crate::support::{max_relative_difference, responses};
    let server = Server::start(&[]);
    let frequencies = [0.0, 0.05, 0.9, 3.0, 3.1, 47.0, 2000.0];
    for coefficients in [vec![], vec![0.4], vec![0.4, -0.03]] {
        let descriptor = descriptor_with_polynomial(&coefficients);
        let id = server.import_model(&descriptor).await;
        let r = server
            .get(&format!("/v1/models/{id}/state-space?form=ode"))
            .await;
        assert_eq!(
            r.status(),
            200,
            "{coefficients:?}: {}",
            r.text().await.unwrap_or_default()
        );
        let ode: Value = r.json().await.unwrap();
        assert_eq!(ode["form"], "ode");
        assert!(ode["E"].is_null(), "{ode}");
        let want = responses(&descriptor, "rad/s", &frequencies);
        let got = responses(&ode, "rad/s", &frequencies);
        let difference = max_relative_difference(&got, &want);
        assert!(difference < 1e-8, "{coefficients:?}: {difference:e}");
        // three finite poles, no state for the polynomial part
        assert_eq!(ode["A"].as_array().unwrap().len(), 3, "{coefficients:?}");
    }
    let cubic = server
        .import_model(&descriptor_with_polynomial(&[0.4, 0.0, 0.01]))
        .await;
    let r = server
        .get(&format!("/v1/models/{cubic}/state-space?form=ode"))
        .await;
    assert_problem(r, 422, Some("form")).await;
}
