//! Issue 23: answers a client can rely on — no silent `null` where a number overflowed.

use serde_json::json;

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
    assert!(text.contains("application/problem+json"), "{text}");
    assert!(text.contains("\"status\":403"), "{text}");
}
