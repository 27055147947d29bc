//! The cost of authentication on the cheapest request, a cached state-space: requests per
//! second with and without a token, the same server build, in the same run (issue 12's
//! report). Not a test (no threshold): run it in release,
//!   cargo test --release --features bench --test bench auth_bench -- --ignored --nocapture
//! It starts an open server and one with tokens (the bucket set out of reach, so the
//! figure is the lookup and the bucket check, not 429s), warms each one's cache, then has 16
//! clients request the state space for 5 s each, twice in alternation.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::support::server::*;
use crate::support::*;
use sha2::{Digest, Sha256};

const CLIENTS: usize = 16;
const SECRET: &str = "bench-secret-0123456789abcdef0123456789abcdef";

async fn model_on(server: &Server, token: Option<&str>) -> String {
    let mut rb = server
        .client
        .post(server.url("/v1/models"))
        .json(&read_data("controller8.json"));
    if let Some(t) = token {
        rb = rb.bearer_auth(t);
    }
    let r = rb.send().await.unwrap();
    assert_eq!(r.status(), 201);
    r.json::<serde_json::Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string()
}

/// Requests per second of CLIENTS concurrent clients for `span`.
async fn hammer(url: String, token: Option<&'static str>, span: Duration) -> f64 {
    let count = Arc::new(AtomicU64::new(0));
    let end = Instant::now() + span;
    let mut tasks = Vec::new();
    for _ in 0..CLIENTS {
        let (url, count) = (url.clone(), count.clone());
        tasks.push(tokio::spawn(async move {
            let client = reqwest::Client::new();
            while Instant::now() < end {
                let mut rb = client.get(&url);
                if let Some(t) = token {
                    rb = rb.bearer_auth(t);
                }
                let r = rb.send().await.unwrap();
                assert_eq!(r.status(), 200);
                r.bytes().await.unwrap();
                count.fetch_add(1, Ordering::Relaxed);
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }
    count.load(Ordering::Relaxed) as f64 / span.as_secs_f64()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore]
async fn cached_state_space_with_and_without_a_token() {
    let open = Server::start(&[]);
    let dir = tempfile::tempdir().unwrap();
    let hash: String = Sha256::digest(SECRET.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let path = dir.path().join("c.toml");
    std::fs::write(
        &path,
        format!(
            "[auth]\nrequests_per_second = 1e9\nburst = 1000000000\n[[auth.tokens]]\nname = \"b\"\n\
             tenant = \"t\"\nscopes = [\"read\", \"write\"]\nhash = \"sha256:{hash}\"\n"
        ),
    )
    .unwrap();
    let closed = Server::start_with_args(&[], &["--config", path.to_str().unwrap()]);
    let open_url = open.url(&format!(
        "/v1/models/{}/state-space",
        model_on(&open, None).await
    ));
    let closed_url = closed.url(&format!(
        "/v1/models/{}/state-space",
        model_on(&closed, Some(SECRET)).await
    ));
    // warm: instances cached, connections made
    hammer(open_url.clone(), None, Duration::from_secs(1)).await;
    hammer(closed_url.clone(), Some(SECRET), Duration::from_secs(1)).await;
    let span = Duration::from_secs(5);
    let mut figures = Vec::new();
    for _ in 0..2 {
        let a = hammer(open_url.clone(), None, span).await;
        let b = hammer(closed_url.clone(), Some(SECRET), span).await;
        figures.push((a, b));
    }
    for (a, b) in &figures {
        println!(
            "cached state-space, {CLIENTS} clients: open {a:.0} req/s, with a token {b:.0} req/s \
             ({:+.1} %)",
            100.0 * (b - a) / a
        );
    }
}
