//! The store: one trait over the persistence of datasets, models and jobs.
//!
//! Everything above this trait (handlers, workers) is backend-neutral: the job queue's
//! claim, lease and requeue rules are store operations, so a PostgreSQL implementation can do
//! them with `FOR UPDATE SKIP LOCKED` while SQLite does them with single-statement updates.
//! Futures are boxed so the trait is object-safe and the app holds an `Arc<dyn Store>`.

mod migrations;
pub mod postgres;
pub mod sqlite;

#[cfg(test)]
mod conformance;
/// Fresh PostgreSQL databases for the tests: the unit tests and the integration tests, which
/// `cargo test` builds against the debug build of the library (or `test-hooks` in a release).
#[cfg(any(test, debug_assertions, feature = "test-hooks"))]
pub mod pg_test;

use std::future::Future;
use std::pin::Pin;

use base64::Engine as _;
use chrono::{DateTime, SecondsFormat, Utc};
use serde_json::Value;

pub type StoreResult<T> = Result<T, StoreError>;
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = StoreResult<T>> + Send + 'a>>;

/// A failure of the backend itself (never a client's fault).
#[derive(Debug, Clone)]
pub struct StoreError {
    pub message: String,
    /// The database could not be reached or refused work for now (connection lost, server
    /// shutting down, pool exhausted): a 503 that a retry may cure, not a 500.
    pub unavailable: bool,
}

impl StoreError {
    /// A store error that is not an outage (a defect, corrupt data).
    pub fn new(message: impl Into<String>) -> StoreError {
        StoreError {
            message: message.into(),
            unavailable: false,
        }
    }

    pub fn unavailable(message: impl Into<String>) -> StoreError {
        StoreError {
            message: message.into(),
            unavailable: true,
        }
    }

    /// Classifies a driver error: lost or refused connections are outages.
    pub fn from_sqlx(e: sqlx::Error) -> StoreError {
        let outage = match &e {
            sqlx::Error::Io(_)
            | sqlx::Error::Tls(_)
            | sqlx::Error::Protocol(_)
            | sqlx::Error::PoolTimedOut
            | sqlx::Error::PoolClosed
            | sqlx::Error::WorkerCrashed => true,
            sqlx::Error::Database(d) => d.code().is_some_and(|code| {
                // PostgreSQL classes 08 (connection exception), 53 (insufficient resources),
                // 57 (operator intervention: admin shutdown, pg_terminate_backend), 58
                // (system error); 55000: the database does not accept connections now.
                // SQLite 5 and 6: database busy or locked.
                ["08", "53", "57", "58"].iter().any(|c| code.starts_with(c))
                    || code == "55000"
                    || code == "5"
                    || code == "6"
            }),
            _ => false,
        };
        StoreError {
            message: e.to_string(),
            unavailable: outage,
        }
    }
}

impl std::fmt::Display for StoreError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "store error: {}", self.message)
    }
}

impl std::error::Error for StoreError {}

/// The one timestamp format of the store and the API: fixed width, so text order is time order.
pub fn timestamp(t: DateTime<Utc>) -> String {
    t.to_rfc3339_opts(SecondsFormat::Micros, true)
}

pub fn parse_timestamp(text: &str) -> StoreResult<DateTime<Utc>> {
    DateTime::parse_from_rfc3339(text)
        .map(|t| t.with_timezone(&Utc))
        .map_err(|e| StoreError::new(format!("bad timestamp {text:?}: {e}")))
}

#[derive(Debug, Clone)]
pub struct DatasetRecord {
    pub id: String,
    pub name: String,
    pub description: Option<String>,
    pub n_inputs: u64,
    pub n_outputs: u64,
    pub n_frequencies: u64,
    pub frequency_unit: String,
    pub parameter: Option<String>,
    pub mach: Option<Vec<f64>>,
    pub size_bytes: u64,
    pub created_at: DateTime<Utc>,
    /// the tenant it belongs to, and the name of the token that stored it
    pub tenant: String,
    pub owner: String,
}

#[derive(Debug, Clone)]
pub struct ModelRecord {
    pub id: String,
    pub name: String,
    pub kind: String,
    pub time: String,
    pub sampling_time: Option<f64>,
    pub frequency_unit: String,
    pub form: String,
    pub order: u64,
    pub n_inputs: u64,
    pub n_outputs: u64,
    pub mach_range: Option<[f64; 2]>,
    /// `{"job_id", "dataset_id", "options"}` for a model built by a job.
    pub source: Option<Value>,
    pub quality: Option<Value>,
    pub created_at: DateTime<Utc>,
    /// the tenant it belongs to, and the name of the token that imported it or created its job
    pub tenant: String,
    pub owner: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    pub fn parse(text: &str) -> Option<JobStatus> {
        JobStatus::ALL.into_iter().find(|s| s.as_str() == text)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct JobError {
    pub title: String,
    pub detail: String,
    /// (field, message) of each field error of the problem the job failed with
    pub fields: Vec<(String, String)>,
}

impl JobError {
    pub fn new(title: impl Into<String>, detail: impl Into<String>) -> JobError {
        JobError {
            title: title.into(),
            detail: detail.into(),
            fields: Vec::new(),
        }
    }

    /// The field errors as stored: a JSON array of {"field", "message"}, None when empty.
    pub fn fields_json(&self) -> Option<String> {
        (!self.fields.is_empty()).then(|| {
            let items: Vec<Value> = self
                .fields
                .iter()
                .map(|(field, message)| serde_json::json!({"field": field, "message": message}))
                .collect();
            Value::Array(items).to_string()
        })
    }

    /// The field errors from their stored form; unreadable text reads as none.
    pub fn fields_from_json(text: Option<&str>) -> Vec<(String, String)> {
        let Some(Ok(Value::Array(items))) = text.map(serde_json::from_str::<Value>) else {
            return Vec::new();
        };
        items
            .iter()
            .filter_map(|item| {
                Some((
                    item.get("field")?.as_str()?.to_string(),
                    item.get("message")?.as_str()?.to_string(),
                ))
            })
            .collect()
    }
}

/// What a job works on: a dataset (realize) or a model (reduce, discretize).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobInput {
    Dataset(String),
    Model(String),
}

impl JobInput {
    pub fn dataset_id(&self) -> Option<&str> {
        match self {
            JobInput::Dataset(id) => Some(id),
            JobInput::Model(_) => None,
        }
    }

    pub fn model_id(&self) -> Option<&str> {
        match self {
            JobInput::Model(id) => Some(id),
            JobInput::Dataset(_) => None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct JobRecord {
    pub id: String,
    pub kind: String,
    /// the dataset a realize job reads
    pub dataset_id: Option<String>,
    /// the model a reduce or discretize job reads
    pub input_model_id: Option<String>,
    pub status: JobStatus,
    pub progress: f64,
    /// the name of the stage a running job is in (null before it starts and once it ended)
    pub stage: Option<String>,
    /// The options as the client sent them: what the worker parses again.
    pub request_options: Value,
    /// The options with defaults filled in: what the API shows.
    pub resolved_options: Value,
    pub error: Option<JobError>,
    /// the model the job built, once it succeeded
    pub model_id: Option<String>,
    /// the job keeps a result document (a flutter job that succeeded): `get_job_result`
    pub has_result: bool,
    pub attempts: u32,
    pub cancel_requested: bool,
    pub created_at: DateTime<Utc>,
    pub started_at: Option<DateTime<Utc>>,
    pub finished_at: Option<DateTime<Utc>>,
    /// the tenant it belongs to, and the name of the token that queued it; the model it
    /// builds belongs to them too
    pub tenant: String,
    pub owner: String,
}

#[derive(Debug, Clone)]
pub struct NewJob {
    pub id: String,
    pub kind: String,
    pub input: JobInput,
    pub request_options: Value,
    pub resolved_options: Value,
    pub created_at: DateTime<Utc>,
    pub tenant: String,
    pub owner: String,
}

/// Where a page starts: just after (older than) this item.
#[derive(Debug, Clone, PartialEq)]
pub struct Cursor {
    pub created_at: DateTime<Utc>,
    pub id: String,
}

impl Cursor {
    pub fn encode(&self) -> String {
        let raw = format!("{}|{}", timestamp(self.created_at), self.id);
        base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(raw)
    }

    pub fn decode(text: &str) -> Option<Cursor> {
        let raw = base64::engine::general_purpose::URL_SAFE_NO_PAD
            .decode(text)
            .ok()?;
        let raw = String::from_utf8(raw).ok()?;
        let (time, id) = raw.split_once('|')?;
        let created_at = parse_timestamp(time).ok()?;
        Some(Cursor {
            created_at,
            id: id.to_string(),
        })
    }
}

/// Newest first; `limit` items at most, starting after `after`.
#[derive(Debug, Clone)]
pub struct PageRequest {
    pub limit: u32,
    pub after: Option<Cursor>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeleteOutcome {
    Deleted,
    NotFound,
    InUse,
    /// It exists in the tenant, but the caller may delete only what its own token created.
    NotOwner,
}

/// What bounds an enqueue: the whole queue, and the queued plus running jobs of the job's
/// owner (its token) if set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnqueueLimits {
    pub queue_length: u64,
    pub owner_active: Option<u64>,
}

#[derive(Debug, Clone)]
pub enum EnqueueOutcome {
    Queued,
    QueueFull,
    /// the owner has `owner_active` jobs queued or running already
    OwnerLimit,
    /// the dataset or model the job names does not exist in the job's tenant
    InputMissing,
}

#[derive(Debug, Clone)]
pub enum CancelOutcome {
    NotFound,
    /// It exists in the tenant, but the caller may cancel only its own token's jobs.
    NotOwner,
    /// It was queued and is now cancelled.
    Cancelled(JobRecord),
    /// It is running; its worker stops it at the next checkpoint.
    Requested(JobRecord),
    /// It had already finished.
    Finished(JobRecord),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heartbeat {
    Held {
        cancel_requested: bool,
    },
    /// The lease expired and the job was requeued or finished elsewhere: drop the work.
    Lost,
}

/// One value per finished job: boxing the large variant would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum JobOutcome {
    Succeeded {
        model: ModelRecord,
        body: String,
    },
    /// an analysis (a flutter job): its result document, JSON text, kept with the job
    Analysed {
        result: String,
    },
    Failed(JobError),
    Cancelled,
}

/// How jobs whose worker died are retried: at most `max_attempts` claims in all, the
/// `n`-th retry waiting `min(backoff_max, backoff_base · 2^(n−1))`, of which a random half
/// (equal jitter), so that the jobs of a dead instance do not all come back at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetryPolicy {
    pub max_attempts: u32,
    pub backoff_base: std::time::Duration,
    pub backoff_max: std::time::Duration,
}

impl RetryPolicy {
    /// The wait before a job that used `attempts` claims may be claimed again; `jitter` in
    /// [0, 1] picks the point in the upper half of the exponential step.
    pub fn delay(&self, attempts: u32, jitter: f64) -> std::time::Duration {
        let exponent = attempts.saturating_sub(1).min(62);
        let step = self
            .backoff_base
            .checked_mul(1u32 << exponent.min(31))
            .unwrap_or(self.backoff_max)
            .min(self.backoff_max);
        step.mul_f64(0.5 + 0.5 * jitter.clamp(0.0, 1.0))
    }

    /// `delay` with a fresh random jitter.
    pub fn random_delay(&self, attempts: u32) -> chrono::Duration {
        let bits = uuid::Uuid::new_v4().as_u128() as u64;
        let jitter = (bits >> 11) as f64 / (1u64 << 53) as f64;
        let d = self.delay(attempts, jitter);
        chrono::Duration::microseconds(i64::try_from(d.as_micros()).unwrap_or(i64::MAX))
    }
}

/// What one instance learns from the others through the store (PostgreSQL `NOTIFY`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StoreEvent {
    /// A job became claimable (queued, released or requeued).
    JobQueued,
    /// A model was deleted: drop its cached instances.
    ModelDeleted(String),
    /// The notification connection was lost and is back: events may have been missed, so
    /// drop every cached instance and look at the queue.
    Resync,
}

#[derive(Debug, Clone, Default)]
pub struct RequeueReport {
    pub requeued: u64,
    pub failed: u64,
}

/// Every method that reads or changes a dataset, model or job by id or lists them takes the
/// tenant, and the backends filter by it in the query itself (issue 12): an id of another
/// tenant is not found, whatever the handler does. `only_owner` (a token's name) narrows a
/// delete, cancel or job list to what that token created; `None` is the admin's view of the
/// whole tenant. The worker methods (claim, heartbeat, finish, release, requeue) work on
/// every tenant's jobs: the job row carries its tenant and owner to the model it builds.
pub trait Store: Send + Sync {
    fn ping(&self) -> BoxFuture<'_, ()>;

    fn insert_dataset<'a>(&'a self, record: &'a DatasetRecord, body: &'a str) -> BoxFuture<'a, ()>;
    fn get_dataset<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
    ) -> BoxFuture<'a, Option<DatasetRecord>>;
    /// The dataset exactly as posted.
    fn get_dataset_body<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
    ) -> BoxFuture<'a, Option<String>>;
    fn list_datasets<'a>(
        &'a self,
        tenant: &'a str,
        page: &'a PageRequest,
    ) -> BoxFuture<'a, Vec<DatasetRecord>>;
    /// Refuses (InUse) while a queued or running job names the dataset.
    fn delete_dataset<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
    ) -> BoxFuture<'a, DeleteOutcome>;

    fn insert_model<'a>(&'a self, record: &'a ModelRecord, body: &'a str) -> BoxFuture<'a, ()>;
    fn get_model<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<ModelRecord>>;
    /// The serialized engine model.
    fn get_model_body<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<String>>;
    fn list_models<'a>(
        &'a self,
        tenant: &'a str,
        page: &'a PageRequest,
    ) -> BoxFuture<'a, Vec<ModelRecord>>;
    /// Refuses (InUse) while a queued or running job reads the model.
    fn delete_model<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
    ) -> BoxFuture<'a, DeleteOutcome>;

    /// Inserts the job as queued unless the limits are reached or its input (dataset or
    /// model) does not exist in the job's tenant, atomically with every check.
    fn enqueue_job<'a>(
        &'a self,
        job: &'a NewJob,
        limits: EnqueueLimits,
    ) -> BoxFuture<'a, EnqueueOutcome>;
    fn get_job<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<JobRecord>>;
    /// The result document of a job that produced an analysis (None: no such job in the
    /// tenant, or no result).
    fn get_job_result<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<String>>;
    /// Drops a finished job's result document (the job's record stays); NotFound when the job
    /// is unknown or has none.
    fn delete_job_result<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
    ) -> BoxFuture<'a, DeleteOutcome>;
    fn list_jobs<'a>(
        &'a self,
        tenant: &'a str,
        only_owner: Option<&'a str>,
        status: Option<JobStatus>,
        page: &'a PageRequest,
    ) -> BoxFuture<'a, Vec<JobRecord>>;
    fn cancel_job<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
        now: DateTime<Utc>,
    ) -> BoxFuture<'a, CancelOutcome>;
    /// Bytes the tenant stores: its datasets as posted, its models' serialized bodies and its
    /// jobs' result documents.
    fn storage_used<'a>(&'a self, tenant: &'a str) -> BoxFuture<'a, u64>;

    /// Takes the oldest queued job for `worker`, marks it running and leases it until
    /// `lease_until`; each claim counts one attempt.
    fn claim_next_job<'a>(
        &'a self,
        worker: &'a str,
        now: DateTime<Utc>,
        lease_until: DateTime<Utc>,
    ) -> BoxFuture<'a, Option<JobRecord>>;
    /// Renews the lease and records progress and stage; tells whether a cancel was requested.
    fn heartbeat<'a>(
        &'a self,
        job_id: &'a str,
        worker: &'a str,
        progress: f64,
        stage: Option<&'a str>,
        lease_until: DateTime<Utc>,
    ) -> BoxFuture<'a, Heartbeat>;
    /// Ends a job the worker still holds (false: it no longer does, nothing changed); a
    /// succeeded job's model is inserted in the same transaction.
    fn finish_job<'a>(
        &'a self,
        job_id: &'a str,
        worker: &'a str,
        outcome: &'a JobOutcome,
        now: DateTime<Utc>,
    ) -> BoxFuture<'a, bool>;
    /// Gives a held job back to the queue without counting the interrupted attempt.
    fn release_job<'a>(&'a self, job_id: &'a str, worker: &'a str) -> BoxFuture<'a, bool>;
    /// Running jobs whose lease expired go back to the queue, claimable again after the
    /// policy's backoff, or fail once they used up its `max_attempts`; those whose cancel
    /// was requested end cancelled.
    fn requeue_expired<'a>(
        &'a self,
        now: DateTime<Utc>,
        policy: &'a RetryPolicy,
    ) -> BoxFuture<'a, RequeueReport>;
    /// Number of jobs by (kind, status), for /metrics.
    fn job_counts(&self) -> BoxFuture<'_, Vec<(String, JobStatus, u64)>>;
    /// Whether the model exists in the tenant (the cache's coherence check on a shared store).
    fn model_exists<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, bool>;

    /// Whether other instances may share this store (they may delete a model this instance
    /// has cached, or queue jobs it should wake up for).
    fn is_shared(&self) -> bool {
        false
    }

    /// Events from the other instances, if the backend relays them.
    fn subscribe(&self) -> Option<tokio::sync::broadcast::Receiver<StoreEvent>> {
        None
    }
}

/// Refuses a database whose schema is newer than the migrations this binary embeds (a
/// newer aerorom migrated it): running on it could corrupt what the newer version wrote.
pub(crate) fn check_schema_version(
    applied: Option<i64>,
    migrator: &sqlx::migrate::Migrator,
) -> StoreResult<()> {
    let known = migrator.iter().map(|m| m.version).max().unwrap_or(0);
    match applied {
        Some(v) if v > known => Err(StoreError::new(format!(
            "the database schema is at version {v}, newer than the newest this aerorom knows \
             ({known}): upgrade aerorom, or point it at another database"
        ))),
        _ => Ok(()),
    }
}

/// Opens the store a URL names and brings its schema up to date.
pub async fn open(url: &str, max_connections: u32) -> StoreResult<std::sync::Arc<dyn Store>> {
    open_with(url, max_connections, std::time::Duration::from_secs(30)).await
}

/// `open`, with the longest wait for a pooled connection before a request gets a 503.
pub async fn open_with(
    url: &str,
    max_connections: u32,
    acquire_timeout: std::time::Duration,
) -> StoreResult<std::sync::Arc<dyn Store>> {
    if url.starts_with("sqlite:") {
        let store = sqlite::SqliteStore::open(url, max_connections).await?;
        Ok(std::sync::Arc::new(store))
    } else if url.starts_with("postgres:") || url.starts_with("postgresql:") {
        let store = postgres::PgStore::open(url, max_connections, acquire_timeout).await?;
        Ok(std::sync::Arc::new(store))
    } else {
        Err(StoreError::new(format!("unsupported database URL {url:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cursor_round_trips_and_rejects_garbage() {
        let c = Cursor {
            created_at: parse_timestamp("2026-01-02T03:04:05.123456Z").unwrap(),
            id: "abc|def".into(),
        };
        assert_eq!(Cursor::decode(&c.encode()), Some(c));
        assert_eq!(Cursor::decode("!!"), None);
        assert_eq!(Cursor::decode("Zm9v"), None);
    }
}
