//! Authentication, scopes, tenants, rate limits and quotas (issue 12 items 1–4) against the
//! real server: each status for every resource, two tenants at once, and the token command.
//!
//! Secrets are made up here and their SHA-256 computed here (sha2), independently of the
//! service's own hashing, and written into a configuration file the server reads.

use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use crate::support::server::*;
use crate::support::*;
use base64::Engine as _;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

/// (name, tenant, scopes, extra TOML lines of the token's table)
type TokenSpec<'a> = (&'a str, &'a str, &'a str, &'a str);

fn secret_of(name: &str) -> String {
    format!("test-secret-{name}-0123456789abcdef0123456789abcdef")
}

fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A configuration file with `[auth]` settings and one table per token.
fn config_file(dir: &tempfile::TempDir, auth: &str, tokens: &[TokenSpec]) -> PathBuf {
    let mut text = format!("[auth]\n{auth}\n");
    for (name, tenant, scopes, extra) in tokens {
        let scopes: Vec<String> = scopes.split(',').map(|s| format!("{s:?}")).collect();
        text.push_str(&format!(
            "[[auth.tokens]]\nname = {name:?}\ntenant = {tenant:?}\nscopes = [{}]\nhash = \"sha256:{}\"\n{extra}\n",
            scopes.join(", "),
            sha256_hex(&secret_of(name))
        ));
    }
    let path = dir.path().join("aerorom.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn start(auth: &str, tokens: &[TokenSpec], env: &[(&str, &str)]) -> (tempfile::TempDir, Server) {
    let dir = tempfile::tempdir().unwrap();
    let path = config_file(&dir, auth, tokens);
    let server = Server::start_with_args(env, &["--config", path.to_str().unwrap()]);
    (dir, server)
}

/// One client of the server presenting one token (or none, or a wrong one).
struct As<'a> {
    server: &'a Server,
    secret: Option<String>,
}

fn as_token<'a>(server: &'a Server, name: &str) -> As<'a> {
    As {
        server,
        secret: Some(secret_of(name)),
    }
}

impl As<'_> {
    async fn send(&self, method: &str, path: &str, body: Option<&Value>) -> reqwest::Response {
        let method_name = method;
        let method = reqwest::Method::from_bytes(method.as_bytes()).unwrap();
        let mut rb = self.server.client.request(method, self.server.url(path));
        if let Some(s) = &self.secret {
            rb = rb.bearer_auth(s);
        }
        if let Some(b) = body {
            rb = rb.json(b);
        }
        let r = rb.send().await.expect("request");
        crate::support::conformance::checked(method_name, path, r).await
    }

    async fn get(&self, path: &str) -> reqwest::Response {
        self.send("GET", path, None).await
    }

    async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        self.send("POST", path, Some(body)).await
    }

    async fn delete(&self, path: &str) -> reqwest::Response {
        self.send("DELETE", path, None).await
    }

    async fn created(&self, path: &str, body: &Value) -> String {
        let r = self.post(path, body).await;
        assert!(
            r.status() == 201 || r.status() == 202,
            "POST {path}: {}",
            r.status()
        );
        r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string()
    }

    async fn json(&self, path: &str) -> Value {
        let r = self.get(path).await;
        assert_eq!(r.status(), 200, "GET {path}");
        r.json().await.unwrap()
    }
}

/// The ids a tenant's objects have: a dataset, a model, a job.
struct Objects {
    dataset: String,
    model: String,
    job: String,
}

async fn make_objects(client: &As<'_>) -> Objects {
    let dataset = client.created("/v1/datasets", &siso_dataset("d")).await;
    let model = client
        .created("/v1/models", &read_data("controller8.json"))
        .await;
    let job = client
        .created(
            "/v1/jobs",
            &json!({"kind": "realize", "dataset_id": dataset, "options": {"order": 3}}),
        )
        .await;
    Objects {
        dataset,
        model,
        job,
    }
}

/// Every operation on the API with the ids it names: (method, path, body).
fn operations(o: &Objects) -> Vec<(&'static str, String, Option<Value>)> {
    let evaluate = json!({"frequencies": [0.5, 1.0]});
    vec![
        ("GET", "/v1/datasets".into(), None),
        ("POST", "/v1/datasets".into(), Some(siso_dataset("x"))),
        ("GET", format!("/v1/datasets/{}", o.dataset), None),
        ("GET", format!("/v1/datasets/{}/data", o.dataset), None),
        ("DELETE", format!("/v1/datasets/{}", o.dataset), None),
        ("GET", "/v1/models".into(), None),
        (
            "POST",
            "/v1/models".into(),
            Some(read_data("controller8.json")),
        ),
        ("GET", format!("/v1/models/{}", o.model), None),
        ("GET", format!("/v1/models/{}/state-space", o.model), None),
        (
            "POST",
            format!("/v1/models/{}/evaluate", o.model),
            Some(evaluate),
        ),
        ("DELETE", format!("/v1/models/{}", o.model), None),
        ("GET", "/v1/jobs".into(), None),
        (
            "POST",
            "/v1/jobs".into(),
            Some(json!({"kind": "realize", "dataset_id": o.dataset})),
        ),
        ("GET", format!("/v1/jobs/{}", o.job), None),
        ("DELETE", format!("/v1/jobs/{}", o.job), None),
    ]
}

fn challenge(r: &reqwest::Response) -> String {
    r.headers()
        .get("www-authenticate")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string()
}

const WING: &[TokenSpec] = &[
    ("alice", "wing", "read,write", ""),
    ("carol", "wing", "read,write", ""),
    ("boss", "wing", "read,write,admin", ""),
    ("reader", "wing", "read", ""),
    ("bob", "tail", "read,write", ""),
];

// Jobs never finish here (every checkpoint sleeps a minute), so they stay queued or running
// and every delete of their input is a 409 unless the test cancels them.
const SLOW_JOBS: &[(&str, &str)] = &[("AEROROM_TEST_CHECKPOINT_DELAY_MS", "60000")];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_or_with_a_bad_token_every_operation_is_401() {
    let (_dir, server) = start("open_metrics = false\nopen_docs = false", WING, SLOW_JOBS);
    let objects = make_objects(&as_token(&server, "alice")).await;
    let nobody = As {
        server: &server,
        secret: None,
    };
    let forged = As {
        server: &server,
        secret: Some(secret_of("mallory")),
    };
    for (method, path, body) in operations(&objects) {
        let r = nobody.send(method, &path, body.as_ref()).await;
        let c = challenge(&r);
        assert!(
            c.starts_with("Bearer realm=\"aerorom\""),
            "{method} {path}: {c}"
        );
        assert!(!c.contains("error="), "{c}");
        let p = assert_problem(r, 401, None).await;
        assert!(!p.to_string().contains(&objects.dataset), "{p}");
        let r = forged.send(method, &path, body.as_ref()).await;
        assert!(
            challenge(&r).contains("error=\"invalid_token\""),
            "{method} {path}"
        );
        assert_problem(r, 401, None).await;
    }
    // a scheme other than Bearer is a 401 too
    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .header("authorization", format!("Basic {}", secret_of("alice")))
        .send()
        .await
        .unwrap();
    assert!(challenge(&r).contains("invalid_request"));
    assert_problem(r, 401, None).await;
    // the probes are always open; metrics and docs were configured closed
    assert_eq!(nobody.get("/healthz").await.status(), 200);
    assert_eq!(nobody.get("/readyz").await.status(), 200);
    for path in ["/metrics", "/docs", "/openapi.json"] {
        assert_problem(nobody.get(path).await, 401, None).await;
        // any valid token opens them, whatever its scopes
        assert_eq!(
            as_token(&server, "reader").get(path).await.status(),
            200,
            "{path}"
        );
    }
    // nothing was created by the refused requests
    let all = as_token(&server, "boss");
    assert_eq!(
        all.json("/v1/datasets").await["items"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert_eq!(
        all.json("/v1/models").await["items"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert_eq!(
        all.json("/v1/jobs").await["items"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert!(server.log().contains("authentication on"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_and_docs_are_open_by_default() {
    let (_dir, server) = start("", WING, &[]);
    let nobody = As {
        server: &server,
        secret: None,
    };
    for path in ["/healthz", "/readyz", "/metrics", "/docs", "/openapi.json"] {
        assert_eq!(nobody.get(path).await.status(), 200, "{path}");
    }
    assert_problem(nobody.get("/v1/models").await, 401, None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_read_token_reads_and_evaluates_but_every_write_is_403() {
    let (_dir, server) = start("", WING, SLOW_JOBS);
    let objects = make_objects(&as_token(&server, "alice")).await;
    let reader = as_token(&server, "reader");
    for (method, path, body) in operations(&objects) {
        let r = reader.send(method, &path, body.as_ref()).await;
        let writes = method == "DELETE" || (method == "POST" && !path.ends_with("/evaluate"));
        if writes {
            let c = challenge(&r);
            assert!(
                c.contains("error=\"insufficient_scope\"") && c.contains("scope=\"write\""),
                "{method} {path}: {c}"
            );
            assert_problem(r, 403, None).await;
        } else {
            assert_eq!(r.status(), 200, "{method} {path}");
        }
    }
    // a write-only token cannot read
    let (_dir2, server2) = start("", &[("w", "wing", "write", "")], &[]);
    let w = as_token(&server2, "w");
    assert_problem(w.get("/v1/datasets").await, 403, None).await;
    assert_eq!(
        w.post("/v1/datasets", &siso_dataset("ok")).await.status(),
        201
    );
}

/// The 404 for another tenant's id is the 404 for an id that never existed, word for word
/// but the id.
async fn assert_same_as_unknown(
    client: &As<'_>,
    method: &str,
    path: &str,
    id: &str,
    body: Option<&Value>,
) {
    let r = client.send(method, path, body).await;
    let foreign = assert_problem(r, 404, None).await;
    let unknown_id = "00000000-0000-4000-8000-000000000000";
    let r = client
        .send(method, &path.replace(id, unknown_id), body)
        .await;
    let unknown = assert_problem(r, 404, None).await;
    assert_eq!(
        foreign.to_string().replace(id, unknown_id),
        unknown.to_string(),
        "{method} {path}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_tenants_ids_are_404_for_every_operation() {
    let (_dir, server) = start("", WING, SLOW_JOBS);
    let alice = as_token(&server, "alice");
    let bob = as_token(&server, "bob");
    let objects = make_objects(&alice).await;
    // alice's instance is in the cache before bob asks for it
    assert_eq!(
        alice
            .get(&format!("/v1/models/{}/state-space", objects.model))
            .await
            .status(),
        200
    );
    for (method, path, body) in operations(&objects) {
        let id = [&objects.dataset, &objects.model, &objects.job]
            .into_iter()
            .find(|id| path.contains(id.as_str()));
        match id {
            Some(id) => assert_same_as_unknown(&bob, method, &path, id, body.as_ref()).await,
            None if method == "GET" => {
                // bob's lists hold nothing of alice's
                let page = bob.json(&path).await;
                assert_eq!(page["items"], json!([]), "{path}");
            }
            None => {}
        }
    }
    // a job naming another tenant's input is refused like one naming a missing input
    let body = json!({"kind": "realize", "dataset_id": objects.dataset});
    let p = assert_problem(bob.post("/v1/jobs", &body).await, 404, Some("dataset_id")).await;
    assert!(!p.to_string().contains(&objects.model));
    let body = json!({"kind": "reduce", "model_id": objects.model, "options": {"order": 2}});
    assert_problem(bob.post("/v1/jobs", &body).await, 404, Some("model_id")).await;
    // alice still has everything bob tried to delete
    alice
        .json(&format!("/v1/datasets/{}", objects.dataset))
        .await;
    alice.json(&format!("/v1/models/{}", objects.model)).await;
    let job = alice.json(&format!("/v1/jobs/{}", objects.job)).await;
    assert_ne!(job["status"], "cancelled");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn owners_and_admins_within_a_tenant() {
    let (_dir, server) = start("", WING, SLOW_JOBS);
    let alice = as_token(&server, "alice");
    let carol = as_token(&server, "carol");
    let boss = as_token(&server, "boss");
    let a = make_objects(&alice).await;
    let c = make_objects(&carol).await;
    // read sees the whole tenant
    let datasets = carol.json("/v1/datasets").await;
    assert_eq!(datasets["items"].as_array().unwrap().len(), 2);
    // a non-admin lists its own jobs; the admin all of the tenant's
    let ids = |page: Value| -> HashSet<String> {
        page["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        ids(carol.json("/v1/jobs").await),
        HashSet::from([c.job.clone()])
    );
    assert_eq!(
        ids(boss.json("/v1/jobs").await),
        HashSet::from([c.job.clone(), a.job.clone()])
    );
    // another token's objects: 403 for a write token, allowed for the admin
    assert_problem(
        carol.delete(&format!("/v1/jobs/{}", a.job)).await,
        403,
        None,
    )
    .await;
    assert_problem(
        carol.delete(&format!("/v1/models/{}", a.model)).await,
        403,
        None,
    )
    .await;
    assert_problem(
        carol.delete(&format!("/v1/datasets/{}", a.dataset)).await,
        403,
        None,
    )
    .await;
    let r = boss.delete(&format!("/v1/jobs/{}", a.job)).await;
    assert!(r.status() == 200 || r.status() == 202, "{}", r.status());
    assert_eq!(
        boss.delete(&format!("/v1/models/{}", a.model))
            .await
            .status(),
        204
    );
    // carol cancels her own job, then deletes her own model
    let r = carol.delete(&format!("/v1/jobs/{}", c.job)).await;
    assert!(r.status() == 200 || r.status() == 202, "{}", r.status());
    assert_eq!(
        carol
            .delete(&format!("/v1/models/{}", c.model))
            .await
            .status(),
        204
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_its_request_rate_a_token_gets_429_on_every_operation() {
    // one request per 1000 s and a bucket of one: the first request passes, the rest wait
    let tokens: &[TokenSpec] = &[
        ("alice", "wing", "read,write", ""),
        (
            "slow",
            "wing",
            "read,write",
            "requests_per_second = 0.001\nburst = 1",
        ),
    ];
    let (_dir, server) = start("", tokens, SLOW_JOBS);
    let objects = make_objects(&as_token(&server, "alice")).await;
    let slow = as_token(&server, "slow");
    assert_eq!(slow.get("/v1/datasets").await.status(), 200);
    for (method, path, body) in operations(&objects) {
        let r = slow.send(method, &path, body.as_ref()).await;
        let retry: u64 = r.headers()["retry-after"]
            .to_str()
            .unwrap()
            .parse()
            .unwrap();
        assert!((1..=1000).contains(&retry), "{method} {path}: {retry}");
        assert_problem(r, 429, None).await;
    }
    // other tokens have buckets of their own
    assert_eq!(
        as_token(&server, "alice")
            .get("/v1/datasets")
            .await
            .status(),
        200
    );
    // the probes are never limited
    assert_eq!(slow.get("/healthz").await.status(), 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_token_over_its_active_jobs_gets_429() {
    let tokens: &[TokenSpec] = &[
        ("one", "wing", "read,write", "max_active_jobs = 1"),
        ("other", "wing", "read,write", ""),
    ];
    let (_dir, server) = start("", tokens, SLOW_JOBS);
    let one = as_token(&server, "one");
    let dataset = one.created("/v1/datasets", &siso_dataset("d")).await;
    let job = json!({"kind": "realize", "dataset_id": dataset});
    one.created("/v1/jobs", &job).await;
    let r = one.post("/v1/jobs", &job).await;
    assert_eq!(r.headers()["retry-after"], "5");
    let p = assert_problem(r, 429, None).await;
    assert!(
        p["detail"].as_str().unwrap().contains("max_active_jobs"),
        "{p}"
    );
    // another token of the tenant has its own count
    as_token(&server, "other").created("/v1/jobs", &job).await;
    // and the refused job was not stored
    let jobs = one.json("/v1/jobs").await;
    assert_eq!(jobs["items"].as_array().unwrap().len(), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tenant_over_its_storage_quota_gets_413_with_quota_and_usage() {
    // names of one length: both bodies have the same size
    let first = siso_dataset("one-1");
    let size = serde_json::to_vec(&first).unwrap().len() as u64;
    // exactly the first dataset fits
    let auth = format!("storage_quota_bytes = {size}");
    let (_dir, server) = start(&auth, WING, &[]);
    let alice = as_token(&server, "alice");
    let dataset = alice.created("/v1/datasets", &first).await;
    let second = siso_dataset("one-2");
    let second_size = serde_json::to_vec(&second).unwrap().len() as u64;
    let model = read_data("controller8.json");
    let model_size = serde_json::to_vec(&model).unwrap().len() as u64;
    let job = json!({"kind": "realize", "dataset_id": dataset});
    for (path, body, adding) in [
        ("/v1/datasets", &second, second_size),
        ("/v1/models", &model, model_size),
        ("/v1/jobs", &job, 0),
    ] {
        let p = assert_problem(alice.post(path, body).await, 413, None).await;
        assert_eq!(
            (&p["quota_bytes"], &p["used_bytes"], &p["request_bytes"]),
            (&json!(size), &json!(size), &json!(adding)),
            "{path}: {p}"
        );
    }
    assert_eq!(second_size, size);
    // another tenant has a quota of its own
    as_token(&server, "bob")
        .created("/v1/datasets", &second)
        .await;
    // deleting frees the space
    assert_eq!(
        alice
            .delete(&format!("/v1/datasets/{dataset}"))
            .await
            .status(),
        204
    );
    alice.created("/v1/datasets", &second).await;
}

/// Polls a job of `client` until it succeeded.
async fn wait_succeeded(client: &As<'_>, job_id: &str) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    loop {
        let status = client.json(&format!("/v1/jobs/{job_id}")).await["status"].clone();
        if status == "succeeded" {
            return;
        }
        assert!(status == "queued" || status == "running", "{status}");
        assert!(
            std::time::Instant::now() < deadline,
            "the job did not finish"
        );
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
}

/// Roots imposed from another tenant's flutter job (`imposed_poles.flutter_job_id`) are refused
/// as from a flutter job that does not exist: the same 404, naming the field; the owner's
/// tenant resolves the same request.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_tenants_flutter_job_is_unknown_to_imposed_poles() {
    let (_dir, server) = start("", WING, &[]);
    let alice = as_token(&server, "alice");
    let bob = as_token(&server, "bob");
    let data = crate::http_flutter::dataset();
    let flutter_data = alice.created("/v1/datasets", &data).await;
    let job = json!({"kind": "flutter", "dataset_id": flutter_data,
                     "options": crate::http_flutter::options()});
    let flutter_job = alice.created("/v1/jobs", &job).await;
    wait_succeeded(&alice, &flutter_job).await;
    let realize = |dataset: &str, flutter: &str| {
        json!({"kind": "realize", "dataset_id": dataset,
               "options": {"method": "sidort", "order": 4,
                           "imposed_poles": {"flutter_job_id": flutter, "velocity": 10.0}}})
    };
    let field = "options.imposed_poles.flutter_job_id";
    let bobs_data = bob.created("/v1/datasets", &data).await;
    let theirs = bob
        .post("/v1/jobs", &realize(&bobs_data, &flutter_job))
        .await;
    let theirs = assert_problem(theirs, 404, Some(field)).await;
    let missing = bob
        .post("/v1/jobs", &realize(&bobs_data, "no-such-job"))
        .await;
    let missing = assert_problem(missing, 404, Some(field)).await;
    assert_eq!(theirs["title"], missing["title"]);
    assert_eq!(theirs["errors"], missing["errors"]);
    alice
        .created("/v1/jobs", &realize(&flutter_data, &flutter_job))
        .await;
}

/// A flutter job's result document is stored in the tenant too: once it is there, a tenant
/// that had room for one more job has none, its usage counts the document to the byte, and
/// deleting the result (`DELETE /v1/jobs/{id}/result`) frees it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_flutter_result_counts_toward_the_storage_quota_until_deleted() {
    let dataset = crate::http_flutter::dataset();
    let size = serde_json::to_vec(&dataset).unwrap().len() as u64;
    let auth = format!("storage_quota_bytes = {}", size + 1);
    let (_dir, server) = start(&auth, WING, &[]);
    let alice = as_token(&server, "alice");
    let dataset_id = alice.created("/v1/datasets", &dataset).await;
    let job = json!({"kind": "flutter", "dataset_id": dataset_id,
                     "options": crate::http_flutter::options()});
    let job_id = alice.created("/v1/jobs", &job).await;
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    loop {
        let status = alice.json(&format!("/v1/jobs/{job_id}")).await["status"].clone();
        if status == "succeeded" {
            break;
        }
        assert!(status == "queued" || status == "running", "{status}");
        assert!(
            std::time::Instant::now() < deadline,
            "the flutter job did not finish"
        );
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    let result = alice.get(&format!("/v1/jobs/{job_id}/result")).await;
    assert_eq!(result.status(), 200);
    let result_size = result.bytes().await.unwrap().len() as u64;
    let p = assert_problem(alice.post("/v1/jobs", &job).await, 413, None).await;
    assert_eq!(p["used_bytes"], json!(size + result_size), "{p}");
    // deleting frees the space, once
    let path = format!("/v1/jobs/{job_id}/result");
    assert_eq!(alice.delete(&path).await.status(), 204);
    assert_problem(alice.delete(&path).await, 404, None).await;
    assert_problem(alice.get(&path).await, 404, None).await;
    alice.created("/v1/jobs", &job).await;
}

/// The ids in a page and, decoded, the id its cursor continues after.
fn page_ids(page: &Value) -> Vec<String> {
    let mut ids: Vec<String> = page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["id"].as_str().unwrap().to_string())
        .collect();
    if let Some(cursor) = page["next_cursor"].as_str() {
        let raw = base64::engine::general_purpose::URL_SAFE_NO_PAD
            .decode(cursor)
            .unwrap();
        let raw = String::from_utf8(raw).unwrap();
        ids.push(raw.split_once('|').unwrap().1.to_string());
    }
    ids
}

/// One tenant's client: creates objects, pages through every list, and asks for the other
/// tenant's ids; returns every id it saw in any response.
async fn tenant_client(
    server: Arc<Server>,
    name: &'static str,
    mine: Arc<Mutex<HashSet<String>>>,
    theirs: Arc<Mutex<HashSet<String>>>,
) -> HashSet<String> {
    let client = As {
        server: &server,
        secret: Some(secret_of(name)),
    };
    let mut seen = HashSet::new();
    for round in 0..6 {
        let d = client
            .created("/v1/datasets", &siso_dataset(&format!("{name} {round}")))
            .await;
        let m = client
            .created("/v1/models", &read_data("controller8.json"))
            .await;
        let j = client
            .created("/v1/jobs", &json!({"kind": "realize", "dataset_id": d}))
            .await;
        mine.lock().unwrap().extend([d, m, j]);
        for list in ["/v1/datasets", "/v1/models", "/v1/jobs"] {
            let mut path = format!("{list}?limit=2");
            loop {
                let page = client.json(&path).await;
                seen.extend(page_ids(&page));
                match page["next_cursor"].as_str() {
                    Some(c) => path = format!("{list}?limit=2&cursor={c}"),
                    None => break,
                }
            }
        }
        let foreign: Vec<String> = theirs.lock().unwrap().iter().cloned().collect();
        for id in foreign {
            for path in [
                format!("/v1/datasets/{id}"),
                format!("/v1/models/{id}"),
                format!("/v1/jobs/{id}"),
            ] {
                let r = client.get(&path).await;
                assert_eq!(r.status(), 404, "{name} GET {path}");
                let text = r.text().await.unwrap();
                // the error repeats the id asked for and nothing else of the other tenant
                seen.extend(
                    theirs
                        .lock()
                        .unwrap()
                        .iter()
                        .filter(|t| **t != id && text.contains(t.as_str()))
                        .cloned(),
                );
            }
        }
    }
    seen
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_tenants_at_once_never_see_each_others_ids() {
    // hundreds of requests per client: no rate limit in the way
    let auth = "requests_per_second = 1000000.0\nburst = 1000000";
    let (_dir, server) = start(auth, WING, SLOW_JOBS);
    let server = Arc::new(server);
    let wing: Arc<Mutex<HashSet<String>>> = Arc::default();
    let tail: Arc<Mutex<HashSet<String>>> = Arc::default();
    let a = tokio::spawn(tenant_client(
        server.clone(),
        "alice",
        wing.clone(),
        tail.clone(),
    ));
    let b = tokio::spawn(tenant_client(
        server.clone(),
        "bob",
        tail.clone(),
        wing.clone(),
    ));
    let (seen_a, seen_b) = (a.await.unwrap(), b.await.unwrap());
    let (wing, tail) = (wing.lock().unwrap().clone(), tail.lock().unwrap().clone());
    assert_eq!(wing.len(), 18);
    assert!(
        seen_a.is_subset(&wing),
        "alice saw {:?}",
        seen_a.difference(&wing)
    );
    assert!(
        seen_b.is_subset(&tail),
        "bob saw {:?}",
        seen_b.difference(&tail)
    );
    // each saw all of its own
    assert_eq!(seen_a, wing);
    assert_eq!(seen_b, tail);
}

fn aerorom() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_aerorom"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn token_create_prints_a_secret_and_the_table_that_admits_it() {
    let out = aerorom()
        .args([
            "token",
            "create",
            "--name",
            "ci",
            "--tenant",
            "wing-team",
            "--scopes",
            "read,write",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: Value = serde_json::from_slice(&out.stdout).unwrap();
    let secret = printed["secret"].as_str().unwrap().to_string();
    let config = printed["config"].as_str().unwrap().to_string();
    assert_eq!(printed.as_object().unwrap().len(), 2);
    // the table holds SHA-256 of the secret, computed here, and never the secret
    let table: toml::Table = toml::from_str(&config).unwrap();
    let token = &table["auth"]["tokens"][0];
    assert_eq!(
        token["hash"].as_str().unwrap(),
        format!("sha256:{}", sha256_hex(&secret))
    );
    assert_eq!(token["name"].as_str(), Some("ci"));
    assert_eq!(token["tenant"].as_str(), Some("wing-team"));
    assert!(!config.contains(&secret));
    // 256 bits at least: 32 bytes are 43 base64 characters
    assert!(secret.len() >= 43, "{secret}");

    // appended to a configuration file, it lets the secret in and nothing else
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("aerorom.toml");
    std::fs::write(&path, format!("[jobs]\nworkers = 1\n\n{config}")).unwrap();
    let server = Server::start_with_args(&[], &["--config", path.to_str().unwrap()]);
    let ci = As {
        server: &server,
        secret: Some(secret.clone()),
    };
    ci.created("/v1/datasets", &siso_dataset("ci")).await;
    let wrong = As {
        server: &server,
        secret: Some(format!("{secret}x")),
    };
    assert_problem(wrong.get("/v1/datasets").await, 401, None).await;

    // a bad scope is refused at once, naming it
    let out = aerorom()
        .args([
            "token",
            "create",
            "--name",
            "ci",
            "--tenant",
            "t",
            "--scopes",
            "read,root",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("root"));
}

/// `serve` that must refuse to start: its exit status and what it said.
fn refused(env: &[(&str, &str)], config: Option<&str>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = aerorom();
    cmd.arg("serve").current_dir(dir.path());
    if let Some(text) = config {
        let path = dir.path().join("c.toml");
        std::fs::write(&path, text).unwrap();
        cmd.arg("--config").arg(path);
    }
    for (k, _) in std::env::vars() {
        if k.starts_with("AEROROM_") {
            cmd.env_remove(k);
        }
    }
    let url = format!("sqlite://{}/a.db?mode=rwc", dir.path().display());
    cmd.env("AEROROM_DATABASE_URL", url);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().unwrap();
    assert!(
        !out.status.success(),
        "it started: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("listening on"));
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn an_open_service_stays_on_loopback_and_required_needs_tokens() {
    let e = refused(&[("AEROROM_LISTEN", "0.0.0.0:0")], None);
    assert!(e.contains("allow_open_beyond_loopback"), "{e}");
    let e = refused(
        &[
            ("AEROROM_LISTEN", "127.0.0.1:0"),
            ("AEROROM_AUTH__REQUIRED", "true"),
        ],
        None,
    );
    assert!(e.contains("auth.required"), "{e}");
    let e = refused(
        &[("AEROROM_LISTEN", "127.0.0.1:0")],
        Some("[[auth.tokens]]\nname = \"x\"\ntenant = \"t\"\nscopes = [\"read\"]\nhash = \"sha256:00\"\n"),
    );
    assert!(e.contains("auth.tokens[0]") && e.contains("hash"), "{e}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn open_mode_says_so_and_serves_without_tokens() {
    let server = Server::start(&[]);
    let first_lines: String = server.log().lines().take(3).collect::<Vec<_>>().join("\n");
    assert!(first_lines.contains("authentication OFF"), "{first_lines}");
    server.create_dataset(&siso_dataset("open")).await;
    // a token is ignored in the open mode: there is nothing to check it against
    let r = server
        .client
        .get(server.url("/v1/datasets"))
        .bearer_auth("anything")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    // open beyond loopback with the explicit override
    let wide = Server::start(&[
        ("AEROROM_LISTEN", "0.0.0.0:0"),
        ("AEROROM_AUTH__ALLOW_OPEN_BEYOND_LOOPBACK", "true"),
    ]);
    assert!(wide.log().contains("authentication OFF"));
}
