//! Prometheus text exposition of the service's counters, written by hand: a few series do
//! not justify a metrics crate.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;

use crate::service::app::AppState;
use crate::service::store::JobStatus;

/// Upper bounds of the latency histogram, seconds.
const BUCKETS: [f64; 12] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0,
];

#[derive(Default)]
struct Histogram {
    counts: [u64; BUCKETS.len()],
    sum: f64,
    count: u64,
}

#[derive(Default)]
struct HttpSeries {
    /// (route, method, status) → requests.
    requests: BTreeMap<(String, String, u16), u64>,
    /// route → latency histogram.
    latency: BTreeMap<String, Histogram>,
}

#[derive(Default)]
pub struct Metrics {
    http: Mutex<HttpSeries>,
    /// instances built from the store (the misses that computed: one per single flight)
    instance_builds: std::sync::atomic::AtomicU64,
}

/// What a scrape reads from the rest of the service at that moment.
pub struct Snapshot {
    /// This instance's id (the prefix of its workers' lease owners): the jobs series are the
    /// shared database's, the worker and cache series this instance's own.
    pub instance: String,
    pub jobs: Vec<(String, JobStatus, u64)>,
    pub workers: usize,
    pub busy_workers: usize,
    pub cache_hits: u64,
    pub cache_misses: u64,
    pub cache_entries: usize,
    pub cache_bytes: u64,
    pub compute_threads: usize,
    pub compute_pending: u64,
    pub compute_running: usize,
}

impl Metrics {
    fn lock(&self) -> MutexGuard<'_, HttpSeries> {
        self.http.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn instance_built(&self) {
        self.instance_builds
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    pub fn record(&self, route: &str, method: &str, status: u16, elapsed: Duration) {
        let seconds = elapsed.as_secs_f64();
        let mut http = self.lock();
        *http
            .requests
            .entry((route.to_string(), method.to_string(), status))
            .or_default() += 1;
        let h = http.latency.entry(route.to_string()).or_default();
        for (count, bound) in h.counts.iter_mut().zip(BUCKETS) {
            if seconds <= bound {
                *count += 1;
            }
        }
        h.sum += seconds;
        h.count += 1;
    }

    pub fn render(&self, s: &Snapshot) -> String {
        let mut out = String::new();
        let name = "aerorom_instance_info";
        let _ = writeln!(
            out,
            "# HELP {name} This instance; aerorom_jobs and aerorom_queue_depth are the store's \
             (shared by every instance on it), the worker and cache series this instance's.\n\
             # TYPE {name} gauge\n{name}{{instance=\"{}\"}} 1",
            escape(&s.instance)
        );
        self.render_http(&mut out);
        render_jobs(&mut out, &s.jobs);
        let utilization = if s.workers == 0 {
            0.0
        } else {
            s.busy_workers as f64 / s.workers as f64
        };
        let gauges = [
            (
                "aerorom_workers",
                "Worker slots of the job pool.",
                s.workers as f64,
            ),
            (
                "aerorom_workers_busy",
                "Workers running a job now.",
                s.busy_workers as f64,
            ),
            (
                "aerorom_worker_utilization",
                "Busy workers / workers.",
                utilization,
            ),
            (
                "aerorom_model_cache_entries",
                "Model instances in the cache.",
                s.cache_entries as f64,
            ),
            (
                "aerorom_model_cache_bytes",
                "Estimated bytes of the cached instances (bounded by cache.capacity_bytes).",
                s.cache_bytes as f64,
            ),
            (
                "aerorom_compute_threads",
                "Threads of the compute pool (compute.threads).",
                s.compute_threads as f64,
            ),
            (
                "aerorom_compute_pending",
                "Computations of requests running on the pool or waiting for a thread.",
                s.compute_pending as f64,
            ),
            (
                "aerorom_compute_running",
                "Threads of the compute pool running a computation; a request given up (timed \
                 out, client gone) holds its thread until its computation ends.",
                s.compute_running as f64,
            ),
        ];
        for (name, help, value) in gauges {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} gauge\n{name} {value}"
            );
        }
        let counters = [
            (
                "aerorom_model_cache_hits_total",
                "Instance requests served from the cache.",
                s.cache_hits,
            ),
            (
                "aerorom_model_cache_misses_total",
                "Instance requests not found in the cache.",
                s.cache_misses,
            ),
            (
                "aerorom_model_instance_builds_total",
                "Instances built from a stored model; concurrent misses of one instance build it once.",
                self.instance_builds
                    .load(std::sync::atomic::Ordering::Relaxed),
            ),
        ];
        for (name, help, value) in counters {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} counter\n{name} {value}"
            );
        }
        out
    }

    fn render_http(&self, out: &mut String) {
        let http = self.lock();
        let name = "aerorom_http_requests_total";
        let _ = writeln!(
            out,
            "# HELP {name} HTTP requests by route, method and status."
        );
        let _ = writeln!(out, "# TYPE {name} counter");
        for ((route, method, status), n) in &http.requests {
            let _ = writeln!(
                out,
                "{name}{{route=\"{}\",method=\"{method}\",status=\"{status}\"}} {n}",
                escape(route)
            );
        }
        let name = "aerorom_http_request_duration_seconds";
        let _ = writeln!(out, "# HELP {name} HTTP request latency by route.");
        let _ = writeln!(out, "# TYPE {name} histogram");
        for (route, h) in &http.latency {
            let route = escape(route);
            for (count, bound) in h.counts.iter().zip(BUCKETS) {
                let _ = writeln!(
                    out,
                    "{name}_bucket{{route=\"{route}\",le=\"{bound}\"}} {count}"
                );
            }
            let _ = writeln!(
                out,
                "{name}_bucket{{route=\"{route}\",le=\"+Inf\"}} {}",
                h.count
            );
            let _ = writeln!(out, "{name}_sum{{route=\"{route}\"}} {}", h.sum);
            let _ = writeln!(out, "{name}_count{{route=\"{route}\"}} {}", h.count);
        }
    }
}

fn render_jobs(out: &mut String, jobs: &[(String, JobStatus, u64)]) {
    let name = "aerorom_jobs";
    let _ = writeln!(out, "# HELP {name} Jobs in the store by kind and state.");
    let _ = writeln!(out, "# TYPE {name} gauge");
    let mut kinds: Vec<&str> = jobs.iter().map(|(k, _, _)| k.as_str()).collect();
    if !kinds.contains(&"realize") {
        kinds.push("realize");
    }
    kinds.sort_unstable();
    kinds.dedup();
    // Every state of every kind is written, zeros included, so dashboards see the series.
    for kind in kinds {
        for status in JobStatus::ALL {
            let n: u64 = jobs
                .iter()
                .filter(|(k, s, _)| k == kind && *s == status)
                .map(|(_, _, n)| n)
                .sum();
            let _ = writeln!(
                out,
                "{name}{{kind=\"{}\",state=\"{}\"}} {n}",
                escape(kind),
                status.as_str()
            );
        }
    }
    let queued: u64 = jobs
        .iter()
        .filter(|(_, s, _)| *s == JobStatus::Queued)
        .map(|(_, _, n)| n)
        .sum();
    let name = "aerorom_queue_depth";
    let _ = writeln!(out, "# HELP {name} Jobs waiting to be claimed.");
    let _ = writeln!(out, "# TYPE {name} gauge\n{name} {queued}");
}

fn escape(label: &str) -> String {
    label
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// Middleware: counts every request by its route template (not its path, which would make
/// one series per id) and status.
pub async fn track(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = req.method().to_string();
    let started = std::time::Instant::now();
    let response = next.run(req).await;
    state.metrics.record(
        &route,
        &method,
        response.status().as_u16(),
        started.elapsed(),
    );
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_series() {
        let m = Metrics::default();
        m.record("/healthz", "GET", 200, Duration::from_millis(2));
        let text = m.render(&Snapshot {
            instance: "abc".into(),
            jobs: vec![("realize".into(), JobStatus::Queued, 3)],
            workers: 2,
            busy_workers: 1,
            cache_hits: 4,
            cache_misses: 5,
            cache_entries: 1,
            cache_bytes: 0,
            compute_threads: 1,
            compute_pending: 0,
            compute_running: 0,
        });
        assert!(text.contains(
            "aerorom_http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"} 1"
        ));
        assert!(text.contains("aerorom_jobs{kind=\"realize\",state=\"queued\"} 3"));
        assert!(text.contains("aerorom_queue_depth 3"));
        assert!(text.contains("aerorom_worker_utilization 0.5"));
        assert!(text.contains("aerorom_model_cache_hits_total 4"));
        assert!(text.contains("le=\"+Inf\"} 1"));
        assert!(text.contains("aerorom_instance_info{instance=\"abc\"} 1"));
    }
}
