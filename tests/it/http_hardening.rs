//! Issue 12, items 5 and 6: what the service does when probed as an attacker would probe it,
//! and the bounds on what one request may take. Most probes speak raw HTTP/1.1 over a socket,
//! because a well-behaved client library cannot send what these tests send.

use crate::support;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use crate::support::conformance::{check_raw, checked};
use crate::support::server::*;
use crate::support::*;
use serde_json::{json, Value};

/// The server's address without the scheme.
fn addr(server: &Server) -> String {
    server.base.trim_start_matches("http://").to_string()
}

/// Sends `request` as written and reads until the server closes or `wait` passes.
fn raw(server: &Server, request: &[u8], wait: Duration) -> String {
    let mut stream = TcpStream::connect(addr(server)).expect("connect");
    stream.set_read_timeout(Some(wait)).expect("timeout");
    stream.write_all(request).expect("write");
    let mut out = Vec::new();
    let _ = stream.read_to_end(&mut out);
    String::from_utf8_lossy(&out).into_owned()
}

fn status_of(response: &str) -> u16 {
    response
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

/// The JSON body of a raw response (after the blank line), or Null.
fn body_of(response: &str) -> Value {
    response
        .split_once("\r\n\r\n")
        .and_then(|(_, body)| serde_json::from_str(body.trim()).ok())
        .unwrap_or(Value::Null)
}

fn header_of<'a>(response: &'a str, name: &str) -> Option<&'a str> {
    let head = response.split_once("\r\n\r\n").map_or(response, |(h, _)| h);
    head.lines().find_map(|line| {
        let (n, v) = line.split_once(':')?;
        n.trim().eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// GET `path` with a Host header of the test's choice; the answer is checked against the
/// OpenAPI document (support::conformance), the 421 of a foreign host included.
fn get_with_host(server: &Server, path: &str, host: &str) -> String {
    let request = format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n");
    let response = raw(server, request.as_bytes(), Duration::from_secs(10));
    check_raw("GET", path, response.as_bytes());
    response
}

fn assert_raw_problem(response: &str, status: u16) -> Value {
    assert_eq!(status_of(response), status, "{response}");
    let content_type = header_of(response, "content-type").unwrap_or("");
    assert!(
        content_type.starts_with("application/problem+json"),
        "{response}"
    );
    let body = body_of(response);
    assert_eq!(body["status"], status, "{response}");
    assert!(body["detail"].is_string(), "{response}");
    body
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_loopback_host_names_are_served_by_default_and_the_list_is_configurable() {
    let server = Server::start(&[]);
    let port = addr(&server).rsplit_once(':').unwrap().1.to_string();
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        format!("[::1]:{port}"),
    ] {
        let r = get_with_host(&server, "/v1/datasets", &host);
        assert_eq!(status_of(&r), 200, "{host}: {r}");
    }
    // DNS rebinding: the attacker's name, resolved to 127.0.0.1, arrives in Host
    for host in [
        "attacker.example",
        "attacker.example:8080",
        "127.0.0.1.nip.io",
    ] {
        let r = get_with_host(&server, "/v1/datasets", host);
        let body = assert_raw_problem(&r, 421);
        assert!(
            body["detail"]
                .as_str()
                .unwrap()
                .contains("server.allowed_hosts"),
            "{body}"
        );
    }
    // even the open paths: a rebinding page must not read /metrics either
    assert_raw_problem(&get_with_host(&server, "/metrics", "attacker.example"), 421);

    let named = Server::start(&[("AEROROM_SERVER__ALLOWED_HOSTS", "[\"aerorom.test\"]")]);
    let r = get_with_host(&named, "/healthz", "aerorom.test:443");
    assert_eq!(status_of(&r), 200, "{r}");
    assert_raw_problem(&get_with_host(&named, "/healthz", "localhost"), 421);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unsafe_request_ids_are_replaced_and_safe_ones_kept() {
    let server = Server::start(&[]);
    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .header("x-request-id", "ci-run-42.step:3")
        .send()
        .await
        .unwrap();
    let r = checked("GET", "/v1/datasets", r).await;
    assert_eq!(r.headers()["x-request-id"], "ci-run-42.step:3");
    let mut last_id = String::new();
    for bad in [
        "<script>alert(1)</script>".to_string(),
        "a b".to_string(),
        "x".repeat(129),
    ] {
        let r = server
            .client
            .get(server.url("/v1/datasets"))
            .header("x-request-id", &bad)
            .send()
            .await
            .unwrap();
        let r = checked("GET", "/v1/datasets", r).await;
        let id = r.headers()["x-request-id"].to_str().unwrap().to_string();
        assert_ne!(id, bad);
        assert!(
            uuid::Uuid::parse_str(&id).is_ok(),
            "replaced by a UUID: {id}"
        );
        last_id = id;
    }
    // the last request's line is the last to be written
    let log = server.log_once_it_holds(&last_id, Duration::from_secs(10));
    assert!(log.contains(&last_id), "the replacing id is logged");
    assert!(log.contains("ci-run-42.step:3"), "the safe id is logged");
    assert!(!log.contains("<script>"), "markup never reaches the log");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_response_says_nosniff_and_docs_has_a_strict_policy() {
    let server = Server::start(&[]);
    for path in [
        "/healthz",
        "/docs",
        "/openapi.json",
        "/metrics",
        "/v1/datasets",
        "/v1/models/nope",
        "/no/such/path",
    ] {
        let r = server.get(path).await;
        assert_eq!(
            r.headers()
                .get("x-content-type-options")
                .map(|v| v.to_str().unwrap()),
            Some("nosniff"),
            "{path}"
        );
    }
    let r = server.get("/docs").await;
    let policy = r.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .to_string();
    let page = r.text().await.unwrap();
    assert!(policy.starts_with("default-src 'none'"), "{policy}");
    assert!(!policy.contains("unsafe-inline") && !policy.contains("unsafe-eval"));
    // the policy's hashes are those of the page's own script and style, computed here
    for (open, close) in [("<script>", "</script>"), ("<style>", "</style>")] {
        let inside = page
            .split_once(open)
            .unwrap()
            .1
            .split_once(close)
            .unwrap()
            .0;
        let digest = sha2_base64(inside.as_bytes());
        assert!(
            policy.contains(&format!("'sha256-{digest}'")),
            "{open}: {policy}"
        );
    }
}

/// SHA-256 in base64, by Python's hashlib (an independent implementation).
fn sha2_base64(bytes: &[u8]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("block");
    std::fs::write(&path, bytes).unwrap();
    support::python::run_python(
        "import base64, hashlib, sys\n\
         print(base64.b64encode(hashlib.sha256(open(sys.argv[1], 'rb').read()).digest()).decode())",
        &[path.to_str().unwrap()],
    )
    .trim()
    .to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn long_targets_and_headers_are_problem_documents() {
    let server = Server::start(&[
        ("AEROROM_SERVER__MAX_URI_BYTES", "2048"),
        ("AEROROM_SERVER__MAX_HEADER_BYTES", "4096"),
    ]);
    let r = server
        .get(&format!("/v1/datasets?cursor={}", "a".repeat(3000)))
        .await;
    let body = assert_problem(r, 414, None).await;
    assert!(body["detail"]
        .as_str()
        .unwrap()
        .contains("server.max_uri_bytes"));
    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .header("x-padding", "p".repeat(5000))
        .send()
        .await
        .unwrap();
    let r = checked("GET", "/v1/datasets", r).await;
    let body = assert_problem(r, 431, None).await;
    assert!(body["detail"]
        .as_str()
        .unwrap()
        .contains("server.max_header_bytes"));
    // just under the limits is served
    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .header("x-padding", "p".repeat(3000))
        .send()
        .await
        .unwrap();
    let r = checked("GET", "/v1/datasets", r).await;
    assert_eq!(r.status(), 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_or_idle_connections_are_closed_and_do_not_block_others() {
    let server = Server::start(&[
        ("AEROROM_SERVER__HEADER_TIMEOUT_SECONDS", "1"),
        ("AEROROM_SERVER__MAX_CONNECTIONS", "32"),
    ]);
    // a head that never ends: closed after the header timeout, not held for minutes (not
    // checked against the OpenAPI document: the request never ends, so no operation of the
    // document is asked for, and the connection may close with no answer at all)
    let started = Instant::now();
    let r = raw(
        &server,
        b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ",
        Duration::from_secs(20),
    );
    let held = started.elapsed();
    assert!(!r.starts_with("HTTP/1.1 200"), "{r}");
    assert!(held < Duration::from_secs(10), "held {held:?}");

    // an idle keep-alive connection is closed too, after its response
    let mut stream = TcpStream::connect(addr(&server)).unwrap();
    stream
        .write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let started = Instant::now();
    let mut all = Vec::new();
    let _ = stream.read_to_end(&mut all);
    let text = String::from_utf8_lossy(&all);
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    check_raw("GET", "/healthz", &all);
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "idle connection kept"
    );

    // more half-open connections than the limit: the service answers once they are closed
    let half_open: Vec<TcpStream> = (0..64)
        .filter_map(|_| TcpStream::connect(addr(&server)).ok())
        .collect();
    let started = Instant::now();
    let r = tokio::task::spawn_blocking({
        let server_addr = addr(&server);
        move || {
            let mut s = TcpStream::connect(server_addr).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
            s.write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
                .unwrap();
            let mut out = String::new();
            let _ = s.read_to_string(&mut out);
            out
        }
    })
    .await
    .unwrap();
    assert!(r.starts_with("HTTP/1.1 200"), "{r}");
    check_raw("GET", "/healthz", r.as_bytes());
    // 64 idle connections over a limit of 32 are dropped within two header timeouts
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "{:?}",
        started.elapsed()
    );
    drop(half_open);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_that_stalls_is_a_408() {
    let server = Server::start(&[("AEROROM_SERVER__BODY_TIMEOUT_SECONDS", "1")]);
    let request = b"POST /v1/datasets HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n{\"name\": \"slow";
    let started = Instant::now();
    let r = raw(&server, request, Duration::from_secs(20));
    assert_raw_problem(&r, 408);
    check_raw("POST", "/v1/datasets", r.as_bytes());
    assert!(started.elapsed() < Duration::from_secs(10));
    // nothing was stored
    let page = server.get_json("/v1/datasets").await;
    assert_eq!(page["items"], json!([]));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_slower_than_the_timeout_is_a_503_and_nothing_is_half_written() {
    // every computation of a request (here the import's parsing) takes 3 s; the limit is 1 s
    let server = Server::start(&[
        ("AEROROM_SERVER__REQUEST_TIMEOUT_SECONDS", "1"),
        ("AEROROM_TEST_COMPUTE_DELAY_MS", "3000"),
    ]);
    let started = Instant::now();
    let r = server
        .post("/v1/models", &read_data("controller8.json"))
        .await;
    let elapsed = started.elapsed();
    assert_eq!(
        r.headers().get("retry-after").map(|v| v.to_str().unwrap()),
        Some("1")
    );
    let body = assert_problem(r, 503, None).await;
    assert!(body["detail"]
        .as_str()
        .unwrap()
        .contains("server.request_timeout_seconds"));
    assert!(elapsed < Duration::from_millis(2500), "{elapsed:?}");
    let r = server.get("/healthz").await;
    assert_eq!(r.status(), 200);
    // the abandoned computation ends on its thread; the model it would have made is not stored
    server
        .wait_metric(
            "aerorom_compute_running",
            |n| n == 0.0,
            Duration::from_secs(30),
        )
        .await;
    let page = server.get_json("/v1/models").await;
    assert_eq!(page["items"], json!([]));
}

async fn import_controller(server: &Server) -> String {
    server.import_model(&read_data("controller8.json")).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_misses_of_one_instance_build_it_once() {
    // every computation takes 400 ms, so the 16 requests overlap
    let server = Server::start(&[("AEROROM_TEST_COMPUTE_DELAY_MS", "400")]);
    let id = import_controller(&server).await;
    let before = server.metric("aerorom_model_instance_builds_total").await;
    let url = server.url(&format!("/v1/models/{id}/state-space"));
    let bodies = get_concurrently(&server.client, &url, 16).await;
    assert!(bodies.windows(2).all(|w| w[0] == w[1]));
    assert_eq!(bodies[0]["A"], read_data("controller8.json")["A"]);
    let after = server.metric("aerorom_model_instance_builds_total").await;
    assert_eq!(after - before, 1.0, "one build for 16 concurrent misses");
}

/// GETs `url` from `count` tasks at once and returns the JSON bodies.
async fn get_concurrently(client: &reqwest::Client, url: &str, count: usize) -> Vec<Value> {
    let mut set = tokio::task::JoinSet::new();
    for _ in 0..count {
        let (client, url) = (client.clone(), url.to_string());
        set.spawn(async move {
            let r = client.get(&url).send().await.unwrap();
            // the path after http://host:port
            let path = format!("/{}", url.splitn(4, '/').nth(3).unwrap_or(""));
            let r = checked("GET", &path, r).await;
            assert_eq!(r.status(), 200);
            r.json::<Value>().await.unwrap()
        });
    }
    let mut bodies = Vec::new();
    while let Some(body) = set.join_next().await {
        bodies.push(body.unwrap());
    }
    bodies
}

/// A diagonal ODE model of `n` states, 2 inputs and 2 outputs, written compactly (zeros as 0).
fn diagonal_model(n: usize) -> String {
    let mut a = String::with_capacity(2 * n * n + 4 * n);
    a.push('[');
    for i in 0..n {
        if i > 0 {
            a.push(',');
        }
        a.push('[');
        for j in 0..n {
            if j > 0 {
                a.push(',');
            }
            if i == j {
                a.push_str(&format!("-{}", 1 + i));
            } else {
                a.push('0');
            }
        }
        a.push(']');
    }
    a.push(']');
    let b: Vec<Vec<f64>> = (0..n).map(|i| vec![1.0, (i % 3) as f64]).collect();
    let c: Vec<Vec<f64>> = (0..2)
        .map(|k| (0..n).map(|i| ((i + k) % 2) as f64).collect())
        .collect();
    format!(
        "{{\"name\":\"diag{n}\",\"time\":\"continuous\",\"A\":{a},\"B\":{},\"C\":{},\"D\":[[0,0],[0,0]]}}",
        serde_json::to_string(&b).unwrap(),
        serde_json::to_string(&c).unwrap()
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cache_is_bounded_in_bytes() {
    // 16 MB: a 2 000-state instance's A alone is 8 · 2000² = 32 MB, so it is served, not kept
    let server = Server::start(&[("AEROROM_CACHE__CAPACITY_BYTES", "16000000")]);
    let small = import_controller(&server).await;
    let r = server
        .post_raw(
            "/v1/models",
            "application/json",
            diagonal_model(2000).into_bytes(),
        )
        .await;
    assert_eq!(r.status(), 201);
    let large = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();

    let ss = server
        .get_json(&format!("/v1/models/{large}/state-space"))
        .await;
    assert_eq!(ss["A"].as_array().unwrap().len(), 2000);
    assert_eq!(ss["A"][1999][1999], json!(-2000.0));
    server
        .get_json(&format!("/v1/models/{small}/state-space"))
        .await;
    assert_eq!(server.metric("aerorom_model_cache_entries").await, 1.0);
    let bytes = server.metric("aerorom_model_cache_bytes").await;
    // the small one: its A alone is 8 · 8² bytes
    assert!((512.0..16e6).contains(&bytes), "{bytes}");
    // the large one is built again on each request, the small one is not
    let builds = server.metric("aerorom_model_instance_builds_total").await;
    server
        .get_json(&format!("/v1/models/{large}/state-space"))
        .await;
    server
        .get_json(&format!("/v1/models/{small}/state-space"))
        .await;
    let rebuilt = server.metric("aerorom_model_instance_builds_total").await - builds;
    assert_eq!(rebuilt, 1.0);

    let roomy = Server::start(&[("AEROROM_CACHE__CAPACITY_BYTES", "268435456")]);
    let r = roomy
        .post_raw(
            "/v1/models",
            "application/json",
            diagonal_model(2000).into_bytes(),
        )
        .await;
    let large = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    roomy
        .get_json(&format!("/v1/models/{large}/state-space"))
        .await;
    let bytes = roomy.metric("aerorom_model_cache_bytes").await;
    assert!(bytes >= 8.0 * 2000.0 * 2000.0, "A alone is 32 MB: {bytes}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn out_of_range_numbers_and_empty_models_are_422() {
    let server = Server::start(&[]);
    // 1e400 overflows a double: like NaN, a 422 naming the field, wherever it is sent
    let mut dataset = siso_dataset("big");
    dataset["samples"][0]["re"][3][0][0] = json!("OVERFLOW");
    let bad = serde_json::to_string(&dataset)
        .unwrap()
        .replace("\"OVERFLOW\"", "1e400");
    let r = server
        .post_raw("/v1/datasets", "application/json", bad.into_bytes())
        .await;
    assert_problem(r, 422, Some("samples[0].re[3]")).await;

    let id = import_controller(&server).await;
    let r = server
        .post_raw(
            &format!("/v1/models/{id}/evaluate"),
            "application/json",
            b"{\"frequencies\": [1.0, 1e400]}".to_vec(),
        )
        .await;
    assert_problem(r, 422, Some("frequencies")).await;
    let r = server
        .get(&format!("/v1/models/{id}/state-space?mach=1e400"))
        .await;
    assert_problem(r, 422, Some("mach")).await;
    let mut model = read_data("controller8.json");
    let model_text = serde_json::to_string(&model).unwrap();
    let first_a = model["A"][0][0].to_string();
    let bad = model_text.replacen(&first_a, "-1e400", 1);
    let r = server
        .post_raw("/v1/models", "application/json", bad.into_bytes())
        .await;
    assert_problem(r, 422, Some("A")).await;

    // a model without states, inputs or outputs describes nothing
    model["A"] = json!([]);
    model["B"] = json!([]);
    model["C"] = json!([]);
    model["D"] = json!([]);
    let r = server.post("/v1/models", &model).await;
    assert_problem(r, 422, None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fields_of_the_other_time_domain_are_refused() {
    let server = Server::start(&[]);
    let mut continuous = read_data("controller8.json");
    continuous["sampling_time"] = json!(0.05);
    let r = server.post("/v1/models", &continuous).await;
    assert_problem(r, 422, Some("sampling_time")).await;

    let discrete = json!({"name": "lag", "time": "discrete", "sampling_time": 0.05,
        "A": [[0.5]], "B": [[1.0]], "C": [[1.0]], "D1": [[1.0]]});
    let r = server.post("/v1/models", &discrete).await;
    assert_problem(r, 422, Some("D1")).await;
    let mut without = discrete.clone();
    without.as_object_mut().unwrap().remove("D1");
    let r = server.post("/v1/models", &without).await;
    assert_eq!(r.status(), 201);
    // D may be omitted: zero
    let ss = server
        .get_json(&format!(
            "/v1/models/{}/state-space",
            r.json::<Value>().await.unwrap()["id"].as_str().unwrap()
        ))
        .await;
    assert_eq!(ss["D"], json!([[0.0]]));
}
