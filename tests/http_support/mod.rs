//! Shared harness of the HTTP tests: the real `aerorom serve` binary on an ephemeral port
//! with a temporary SQLite store, driven with reqwest; plus the tests' own dense evaluation
//! of returned matrices.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

pub struct Server {
    child: Option<Child>,
    pub base: String,
    pub dir: PathBuf,
    env: Vec<(String, String)>,
    args: Vec<String>,
    _temp: Option<tempfile::TempDir>,
    pub client: reqwest::Client,
}

pub fn data_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(name)
}

pub fn read_data(name: &str) -> Value {
    let text = std::fs::read_to_string(data_path(name)).expect("reference data readable");
    serde_json::from_str(&text).expect("reference data is JSON")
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
        let env = env
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let mut server = Server {
            child: None,
            base: String::new(),
            dir,
            env,
            args: args.iter().map(|a| a.to_string()).collect(),
            _temp: Some(temp),
            client: reqwest::Client::builder()
                .timeout(Duration::from_secs(120))
                .build()
                .expect("client"),
        };
        server.spawn();
        server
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

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.expect("GET")
    }

    pub async fn delete(&self, path: &str) -> reqwest::Response {
        self.client
            .delete(self.url(path))
            .send()
            .await
            .expect("DELETE")
    }

    pub async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("POST")
    }

    pub async fn post_raw(
        &self,
        path: &str,
        content_type: &str,
        body: Vec<u8>,
    ) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .header("content-type", content_type)
            .body(body)
            .send()
            .await
            .expect("POST")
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

    /// Every dataset, model and job id in the store, to show a request stored nothing.
    pub async fn stored(&self) -> (Value, Value, Value) {
        (
            self.get_json("/v1/datasets?limit=500").await,
            self.get_json("/v1/models?limit=500").await,
            self.get_json("/v1/jobs?limit=500").await,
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

/// A small SISO dataset of H(s) = 0.5 + 1/(s + 1) + 2/(s² + 0.4 s + 4) (3 states), rad/s.
pub fn siso_dataset(name: &str) -> Value {
    let freqs: Vec<f64> = (0..40).map(|k| 0.05 * f64::from(k) * 2.0).collect();
    let (mut re, mut im) = (Vec::new(), Vec::new());
    for &w in &freqs {
        let s = C::new(0.0, w);
        let h = C::new(0.5, 0.0)
            + C::new(1.0, 0.0) / (s + C::new(1.0, 0.0))
            + C::new(2.0, 0.0) / (s * s + s * C::new(0.4, 0.0) + C::new(4.0, 0.0));
        re.push(json!([[h.re]]));
        im.push(json!([[h.im]]));
    }
    json!({
        "name": name, "frequency_unit": "rad/s", "frequencies": freqs,
        "samples": [{"re": re, "im": im}]
    })
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct C {
    pub re: f64,
    pub im: f64,
}

impl C {
    pub const ZERO: C = C { re: 0.0, im: 0.0 };
    pub fn new(re: f64, im: f64) -> C {
        C { re, im }
    }
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    pub fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
}

impl std::ops::Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
}
impl std::ops::Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
}
impl std::ops::Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl std::ops::Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        let d = o.norm_sqr();
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
}

pub fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .map(|rows| {
            rows.iter()
                .map(|r| {
                    r.as_array()
                        .expect("row")
                        .iter()
                        .map(|x| x.as_f64().expect("number"))
                        .collect()
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The sample point of a frequency in a unit: s = i·ω (rad/s, reduced) or 2πi·f (hz).
pub fn sample_point(unit: &str, f: f64) -> C {
    match unit {
        "hz" => C::new(0.0, std::f64::consts::TAU * f),
        _ => C::new(0.0, f),
    }
}

/// H(s) = C (sE − A)⁻¹ B + D + D1 s + D2 s² of a state-space body, by dense Gaussian
/// elimination with partial pivoting: independent of the service's modal evaluation.
#[allow(clippy::needless_range_loop)] // index loops read like the textbook elimination
pub fn dense_response(ss: &Value, s: C) -> Vec<Vec<C>> {
    let a = matrix(&ss["A"]);
    let b = matrix(&ss["B"]);
    let c = matrix(&ss["C"]);
    let d = matrix(&ss["D"]);
    let n = a.len();
    let (ny, nu) = (d.len(), d.first().map_or(0, Vec::len));
    let e = if ss["E"].is_null() {
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
            .collect()
    } else {
        matrix(&ss["E"])
    };
    // M = sE − A, right-hand sides B.
    let mut m: Vec<Vec<C>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| s * C::new(e[i][j], 0.0) - C::new(a[i][j], 0.0))
                .collect()
        })
        .collect();
    let mut x: Vec<Vec<C>> = (0..n)
        .map(|i| (0..nu).map(|j| C::new(b[i][j], 0.0)).collect())
        .collect();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .expect("pivot");
        m.swap(k, p);
        x.swap(k, p);
        for i in k + 1..n {
            let f = m[i][k] / m[k][k];
            for j in k..n {
                let t = m[k][j];
                m[i][j] = m[i][j] - f * t;
            }
            for j in 0..nu {
                let t = x[k][j];
                x[i][j] = x[i][j] - f * t;
            }
        }
    }
    for k in (0..n).rev() {
        for j in 0..nu {
            let mut acc = x[k][j];
            for l in k + 1..n {
                acc = acc - m[k][l] * x[l][j];
            }
            x[k][j] = acc / m[k][k];
        }
    }
    let poly = |key: &str, power: C| -> Vec<Vec<C>> {
        let p = matrix(&ss[key]);
        (0..ny)
            .map(|i| {
                (0..nu)
                    .map(|j| p.get(i).map_or(C::ZERO, |row| C::new(row[j], 0.0) * power))
                    .collect()
            })
            .collect()
    };
    let (d1, d2) = (poly("D1", s), poly("D2", s * s));
    (0..ny)
        .map(|i| {
            (0..nu)
                .map(|j| {
                    let mut h = C::new(d[i][j], 0.0) + d1[i][j] + d2[i][j];
                    for k in 0..n {
                        h = h + C::new(c[i][k], 0.0) * x[k][j];
                    }
                    h
                })
                .collect()
        })
        .collect()
}

/// `re`/`im` arrays `[n_f][n_y][n_u]` as complex matrices.
pub fn response(re: &Value, im: &Value) -> Vec<Vec<Vec<C>>> {
    let (re, im) = (re.as_array().expect("re"), im.as_array().expect("im"));
    re.iter()
        .zip(im)
        .map(|(r, i)| {
            matrix(r)
                .into_iter()
                .zip(matrix(i))
                .map(|(rr, ii)| rr.into_iter().zip(ii).map(|(a, b)| C::new(a, b)).collect())
                .collect()
        })
        .collect()
}

/// Paper 001 eq. (53): sqrt(Σ‖H − Ĥ‖²_F / Σ‖H‖²_F).
pub fn normalized_error(reference: &[Vec<Vec<C>>], model: &[Vec<Vec<C>>]) -> f64 {
    let (mut err, mut norm) = (0.0, 0.0);
    for (h, m) in reference.iter().zip(model) {
        for (hr, mr) in h.iter().zip(m) {
            for (a, b) in hr.iter().zip(mr) {
                err += (*a - *b).norm_sqr();
                norm += a.norm_sqr();
            }
        }
    }
    (err / norm).sqrt()
}

/// Largest per-frequency relative difference ‖a(s) − b(s)‖_F / ‖b(s)‖_F of two responses.
pub fn max_relative_difference(a: &[Vec<Vec<C>>], b: &[Vec<Vec<C>>]) -> f64 {
    assert_eq!(a.len(), b.len(), "number of frequencies");
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        let (mut diff, mut norm) = (0.0, 0.0);
        for (xr, yr) in x.iter().zip(y) {
            for (p, q) in xr.iter().zip(yr) {
                diff += (*p - *q).norm_sqr();
                norm += q.norm_sqr();
            }
        }
        worst = worst.max((diff / norm.max(f64::MIN_POSITIVE)).sqrt());
    }
    worst
}
