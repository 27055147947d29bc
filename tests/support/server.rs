//! The real `aerorom serve` binary on an ephemeral port with a temporary SQLite store, driven
//! with reqwest; problem-document and metrics checks.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::conformance::checked;

pub struct Server {
    child: Option<Child>,
    pub base: String,
    pub dir: PathBuf,
    env: Vec<(String, String)>,
    args: Vec<String>,
    _temp: Option<tempfile::TempDir>,
    pub client: reqwest::Client,
}

impl Server {
    /// A server on a fresh store, with extra `AEROROM_*` settings.
    pub fn start(env: &[(&str, &str)]) -> Server {
        Server::start_with_args(env, &[])
    }

    /// A server on a fresh store with extra arguments after `serve`.
    pub fn start_with_args(env: &[(&str, &str)], args: &[&str]) -> Server {
        let temp = tempfile::tempdir().expect("temp dir");
        let dir = temp.path().to_path_buf();
        // no load balancer fronts a test instance: it stops listening once drained, unless
        // the test asks for a drain period
        let mut env: Vec<(String, String)> = env
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        if !env
            .iter()
            .any(|(k, _)| k == "AEROROM_SERVER__DRAIN_SECONDS")
        {
            env.push(("AEROROM_SERVER__DRAIN_SECONDS".into(), "0".into()));
        }
        let mut server = Server {
            child: None,
            base: String::new(),
            dir,
            env,
            args: args.iter().map(|a| a.to_string()).collect(),
            _temp: Some(temp),
            client: reqwest::Client::builder()
                .timeout(Duration::from_secs(120))
                // the server closes a keep-alive connection idle for header_timeout_seconds
                // (10 by default); a pooled connection kept longer may be closed as a request
                // goes out on it (IncompleteMessage after a pause such as a venv install)
                .pool_idle_timeout(Duration::from_secs(5))
                .build()
                .expect("client"),
        };
        server.spawn();
        server
    }

    /// Changes one `AEROROM_*` setting for the next `restart`.
    pub fn set_env(&mut self, key: &str, value: &str) {
        self.env.retain(|(k, _)| k != key);
        self.env.push((key.to_string(), value.to_string()));
    }

    /// Starts the process again on the same store (after `kill` or `terminate`).
    pub fn restart(&mut self) {
        assert!(self.child.is_none(), "stop the server before restarting it");
        self.spawn();
    }

    fn spawn(&mut self) {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("server.log"))
            .expect("log file");
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_aerorom"));
        cmd.arg("serve")
            .args(&self.args)
            .current_dir(&self.dir)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log));
        for (k, _) in std::env::vars() {
            if k.starts_with("AEROROM_") {
                cmd.env_remove(k);
            }
        }
        let url = format!("sqlite://{}/aerorom.db?mode=rwc", self.dir.display());
        cmd.env("AEROROM_LISTEN", "127.0.0.1:0")
            .env("AEROROM_DATABASE_URL", url)
            .env("AEROROM_SERVER__SHUTDOWN_GRACE_SECONDS", "2");
        for (k, v) in &self.env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("start aerorom serve");
        let stdout = child.stdout.take().expect("stdout");
        let mut line = String::new();
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("read first line");
        let addr = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("server did not start: {line:?}\n{}", self.log()));
        self.base = format!("http://{addr}");
        self.child = Some(child);
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("server.log")).unwrap_or_default()
    }

    /// The log once it holds `needle` (the service writes its lines after it answers), or
    /// after `timeout` whatever it holds, for the caller's assertion to say what is missing.
    pub fn log_once_it_holds(&self, needle: &str, timeout: Duration) -> String {
        let started = std::time::Instant::now();
        loop {
            let log = self.log();
            if log.contains(needle) || started.elapsed() > timeout {
                return log;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Polls a metric until `done` holds of it, or panics after `timeout`.
    pub async fn wait_metric(&self, name: &str, done: impl Fn(f64) -> bool, timeout: Duration) {
        let started = std::time::Instant::now();
        loop {
            let value = self.metric(name).await;
            if done(value) {
                return;
            }
            assert!(
                started.elapsed() < timeout,
                "{name} is still {value} after {timeout:?}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// SIGKILL: the process dies with whatever it was doing.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// SIGTERM, then waits for the process to exit; returns how long that took.
    pub fn terminate(&mut self) -> Duration {
        let started = Instant::now();
        if let Some(mut child) = self.child.take() {
            let status = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status()
                .expect("kill -TERM");
            assert!(status.success());
            let deadline = Instant::now() + Duration::from_secs(30);
            loop {
                if child.try_wait().expect("wait").is_some() {
                    break;
                }
                if Instant::now() > deadline {
                    let _ = child.kill();
                    panic!("server did not stop after SIGTERM\n{}", self.log());
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        started.elapsed()
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    // every answer is checked against the committed OpenAPI document (support::conformance)
    pub async fn get(&self, path: &str) -> reqwest::Response {
        let r = self.client.get(self.url(path)).send().await.expect("GET");
        checked("GET", path, r).await
    }

    pub async fn delete(&self, path: &str) -> reqwest::Response {
        let r = self
            .client
            .delete(self.url(path))
            .send()
            .await
            .expect("DELETE");
        checked("DELETE", path, r).await
    }

    pub async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        let r = self
            .client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("POST");
        checked("POST", path, r).await
    }

    pub async fn post_raw(
        &self,
        path: &str,
        content_type: &str,
        body: Vec<u8>,
    ) -> reqwest::Response {
        let r = self
            .client
            .post(self.url(path))
            .header("content-type", content_type)
            .body(body)
            .send()
            .await
            .expect("POST");
        checked("POST", path, r).await
    }

    pub async fn get_json(&self, path: &str) -> Value {
        let r = self.get(path).await;
        assert_eq!(r.status(), 200, "GET {path}");
        r.json().await.expect("JSON")
    }

    /// Posts a dataset and returns its id.
    pub async fn create_dataset(&self, dataset: &Value) -> String {
        let r = self.post("/v1/datasets", dataset).await;
        assert_eq!(r.status(), 201, "POST /v1/datasets");
        let v: Value = r.json().await.expect("JSON");
        v["id"].as_str().expect("id").to_string()
    }

    /// Imports a model and returns its id.
    pub async fn import_model(&self, model: &Value) -> String {
        let r = self.post("/v1/models", model).await;
        assert_eq!(r.status(), 201, "POST /v1/models");
        let v: Value = r.json().await.expect("JSON");
        v["id"].as_str().expect("id").to_string()
    }

    /// Posts a realize job and returns its id.
    pub async fn create_job(&self, dataset_id: &str, options: Value) -> String {
        let r = self
            .post(
                "/v1/jobs",
                &json!({"kind": "realize", "dataset_id": dataset_id, "options": options}),
            )
            .await;
        assert_eq!(r.status(), 202, "POST /v1/jobs");
        let v: Value = r.json().await.expect("JSON");
        v["id"].as_str().expect("id").to_string()
    }

    /// Polls until the job reaches `status` (or any terminal status when `None`).
    pub async fn wait_job(&self, id: &str, status: Option<&str>, timeout: Duration) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            let job = self.get_json(&format!("/v1/jobs/{id}")).await;
            let s = job["status"].as_str().unwrap_or("").to_string();
            let done = match status {
                Some(want) => s == want,
                None => matches!(s.as_str(), "succeeded" | "failed" | "cancelled"),
            };
            if done {
                return job;
            }
            if Instant::now() > deadline {
                panic!(
                    "job {id} still {s} (waiting for {status:?}): {job}\n{}",
                    self.log()
                );
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Every dataset, model and job id in the store, to show a request stored nothing (ids
    /// only: a running job's progress and stage move on between two looks).
    pub async fn stored(&self) -> (Vec<String>, Vec<String>, Vec<String>) {
        let ids = |page: Value| -> Vec<String> {
            page["items"]
                .as_array()
                .expect("a page's items")
                .iter()
                .map(|item| item["id"].as_str().expect("an id").to_string())
                .collect()
        };
        (
            ids(self.get_json("/v1/datasets?limit=500").await),
            ids(self.get_json("/v1/models?limit=500").await),
            ids(self.get_json("/v1/jobs?limit=500").await),
        )
    }

    pub async fn metric(&self, name: &str) -> f64 {
        let text = self
            .get("/metrics")
            .await
            .text()
            .await
            .expect("metrics text");
        metric_value(&text, name).unwrap_or(0.0)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The value of an unlabelled series (or a series given with its labels) in Prometheus text.
pub fn metric_value(text: &str, series: &str) -> Option<f64> {
    text.lines().filter(|l| !l.starts_with('#')).find_map(|l| {
        let (name, value) = l.rsplit_once(' ')?;
        (name == series).then(|| value.parse().ok())?
    })
}

/// Checks a problem document: status, content type, and (when given) a field it names.
pub async fn assert_problem(r: reqwest::Response, status: u16, field: Option<&str>) -> Value {
    assert_eq!(r.status(), status, "status");
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    assert!(
        ct.starts_with("application/problem+json"),
        "content type {ct}"
    );
    let body: Value = r.json().await.expect("problem JSON");
    assert_eq!(body["status"], status, "{body}");
    assert!(
        body["title"].is_string() && body["detail"].is_string(),
        "{body}"
    );
    if let Some(field) = field {
        let errors = body["errors"].as_array().cloned().unwrap_or_default();
        assert!(
            errors
                .iter()
                .any(|e| e["field"].as_str().is_some_and(|f| f.starts_with(field))),
            "no error names {field}: {body}"
        );
    }
    body
}
