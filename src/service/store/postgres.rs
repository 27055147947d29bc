//! The PostgreSQL store: several aerorom instances on one database (sqlx, runtime-checked
//! queries, migrations in `migrations/postgres/` embedded at build and run at start).
//!
//! The queue follows the usual database-queue pattern (crates.io's worker, Que, Oban): a job
//! is a row; a claim is one statement that picks the oldest claimable row with
//! `FOR UPDATE SKIP LOCKED` and sets its lease (owner, expiry, attempt count) in the same
//! transaction, so two workers of any instances never get the same job and never wait on
//! each other. Finishing checks in its transaction that the worker still holds the lease
//! (the row is locked by the `UPDATE`), so a worker that lost it cannot store a result.
//! `NOTIFY` tells the other instances about queued jobs and deleted models; a listener task
//! relays them as [`StoreEvent`]s.

use std::time::Duration;

use chrono::{DateTime, Utc};
use serde_json::Value;
use sqlx::postgres::{PgConnectOptions, PgListener, PgPoolOptions, PgRow};
use sqlx::{PgPool, Row};
use tokio::sync::broadcast;

use super::{
    BoxFuture, CancelOutcome, DatasetRecord, DeleteOutcome, EnqueueLimits, EnqueueOutcome,
    Heartbeat, JobError, JobInput, JobOutcome, JobRecord, JobStatus, ModelRecord, NewJob,
    PageRequest, RequeueReport, RetryPolicy, Store, StoreError, StoreEvent, StoreResult,
};

use super::migrations::POSTGRES_MIGRATOR as MIGRATOR;

/// `NOTIFY` channels: a job became claimable; a model was deleted (payload: its id).
const JOBS_CHANNEL: &str = "aerorom_jobs";
const MODELS_CHANNEL: &str = "aerorom_models";

/// Serializes enqueues across the fleet, so the queue limit is the database's and holds
/// under concurrent posts (an arbitrary 64-bit key, the ASCII of "aeroromq").
const ENQUEUE_LOCK: i64 = 0x6165_726f_726f_6d71;

pub struct PgStore {
    pool: PgPool,
    events: broadcast::Sender<StoreEvent>,
    listener: tokio::task::JoinHandle<()>,
}

impl Drop for PgStore {
    fn drop(&mut self) {
        self.listener.abort();
    }
}

fn db(e: sqlx::Error) -> StoreError {
    StoreError::from_sqlx(e)
}

const DATASET_COLUMNS: &str = "id, name, description, n_inputs, n_outputs, n_frequencies, \
     frequency_unit, parameter, mach::text AS mach, size_bytes, created_at, tenant, owner";
const MODEL_COLUMNS: &str = "id, name, kind, time_domain, sampling_time, frequency_unit, form, \
     model_order, n_inputs, n_outputs, mach_lo, mach_hi, source::text AS source, \
     quality::text AS quality, created_at, tenant, owner";
const JOB_COLUMNS: &str = "id, kind, dataset_id, model_id, status, progress, \
     request_options::text AS request_options, resolved_options::text AS resolved_options, \
     error_title, error_detail, error_fields, result_model_id, attempts, cancel_requested, created_at, \
     started_at, finished_at, tenant, owner, stage, result_json IS NOT NULL AS has_result";

impl PgStore {
    pub async fn open(
        url: &str,
        max_connections: u32,
        acquire_timeout: Duration,
    ) -> StoreResult<PgStore> {
        let options: PgConnectOptions = url
            .parse()
            .map_err(|e| StoreError::new(format!("bad PostgreSQL URL: {e}")))?;
        let pool = PgPoolOptions::new()
            .max_connections(max_connections)
            .acquire_timeout(acquire_timeout)
            .connect_with(options)
            .await
            .map_err(|e| StoreError::new(format!("cannot connect to PostgreSQL: {e}")))?;
        let tracked: bool =
            sqlx::query_scalar("SELECT to_regclass('_sqlx_migrations') IS NOT NULL")
                .fetch_one(&pool)
                .await
                .map_err(db)?;
        if tracked {
            let applied: Option<i64> =
                sqlx::query_scalar("SELECT MAX(version) FROM _sqlx_migrations WHERE success")
                    .fetch_one(&pool)
                    .await
                    .map_err(db)?;
            super::check_schema_version(applied, &MIGRATOR)?;
        }
        // sqlx takes an advisory lock around the migration, so instances starting together
        // migrate once.
        MIGRATOR
            .run(&pool)
            .await
            .map_err(|e| StoreError::new(format!("migration failed: {e}")))?;
        let (events, _) = broadcast::channel(1024);
        let listener = tokio::spawn(listen(url.to_string(), events.clone()));
        Ok(PgStore {
            pool,
            events,
            listener,
        })
    }
}

/// Relays `NOTIFY`s as events for as long as the store lives, reconnecting (with backoff)
/// whenever the connection is lost; after a reconnection it sends `Resync`, since
/// notifications sent meanwhile are gone.
async fn listen(url: String, events: broadcast::Sender<StoreEvent>) {
    let mut wait = Duration::from_millis(100);
    let mut first = true;
    loop {
        let connected = async {
            let mut l = PgListener::connect(&url).await?;
            l.listen_all([JOBS_CHANNEL, MODELS_CHANNEL]).await?;
            Ok::<_, sqlx::Error>(l)
        }
        .await;
        let mut listener = match connected {
            Ok(l) => l,
            Err(e) => {
                tracing::warn!(error = %e, "LISTEN connection failed; retrying");
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(Duration::from_secs(5));
                continue;
            }
        };
        wait = Duration::from_millis(100);
        if !first {
            tracing::info!("LISTEN connection back");
            let _ = events.send(StoreEvent::Resync);
        }
        first = false;
        loop {
            match listener.try_recv().await {
                Ok(Some(n)) => {
                    let event = if n.channel() == MODELS_CHANNEL {
                        StoreEvent::ModelDeleted(n.payload().to_string())
                    } else {
                        StoreEvent::JobQueued
                    };
                    let _ = events.send(event);
                }
                Ok(None) => {
                    // sqlx reconnected underneath: whatever came meanwhile is lost
                    tracing::info!("LISTEN connection lost and reconnected");
                    let _ = events.send(StoreEvent::Resync);
                }
                Err(e) => {
                    tracing::warn!(error = %e, "LISTEN connection lost");
                    break;
                }
            }
        }
    }
}

fn parse_json(text: &str) -> StoreResult<Value> {
    serde_json::from_str(text).map_err(|e| StoreError::new(format!("bad JSON in store: {e}")))
}

fn opt_json(text: Option<String>) -> StoreResult<Option<Value>> {
    text.as_deref().map(parse_json).transpose()
}

fn count(v: i64) -> u64 {
    u64::try_from(v).unwrap_or(0)
}

fn big(v: u64) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

fn text_body(bytes: Vec<u8>) -> StoreResult<String> {
    String::from_utf8(bytes)
        .map_err(|e| StoreError::new(format!("a stored body is not UTF-8: {e}")))
}

fn dataset_from_row(row: &PgRow) -> StoreResult<DatasetRecord> {
    let mach: Option<String> = row.try_get("mach").map_err(db)?;
    let mach = match mach {
        Some(text) => Some(
            serde_json::from_str(&text)
                .map_err(|e| StoreError::new(format!("bad mach list: {e}")))?,
        ),
        None => None,
    };
    Ok(DatasetRecord {
        id: row.try_get("id").map_err(db)?,
        name: row.try_get("name").map_err(db)?,
        description: row.try_get("description").map_err(db)?,
        n_inputs: count(row.try_get("n_inputs").map_err(db)?),
        n_outputs: count(row.try_get("n_outputs").map_err(db)?),
        n_frequencies: count(row.try_get("n_frequencies").map_err(db)?),
        frequency_unit: row.try_get("frequency_unit").map_err(db)?,
        parameter: row.try_get("parameter").map_err(db)?,
        mach,
        size_bytes: count(row.try_get("size_bytes").map_err(db)?),
        created_at: row.try_get("created_at").map_err(db)?,
        tenant: row.try_get("tenant").map_err(db)?,
        owner: row.try_get("owner").map_err(db)?,
    })
}

fn model_from_row(row: &PgRow) -> StoreResult<ModelRecord> {
    let lo: Option<f64> = row.try_get("mach_lo").map_err(db)?;
    let hi: Option<f64> = row.try_get("mach_hi").map_err(db)?;
    Ok(ModelRecord {
        id: row.try_get("id").map_err(db)?,
        name: row.try_get("name").map_err(db)?,
        kind: row.try_get("kind").map_err(db)?,
        time: row.try_get("time_domain").map_err(db)?,
        sampling_time: row.try_get("sampling_time").map_err(db)?,
        frequency_unit: row.try_get("frequency_unit").map_err(db)?,
        form: row.try_get("form").map_err(db)?,
        order: count(row.try_get("model_order").map_err(db)?),
        n_inputs: count(row.try_get("n_inputs").map_err(db)?),
        n_outputs: count(row.try_get("n_outputs").map_err(db)?),
        mach_range: lo.zip(hi).map(|(lo, hi)| [lo, hi]),
        source: opt_json(row.try_get("source").map_err(db)?)?,
        quality: opt_json(row.try_get("quality").map_err(db)?)?,
        created_at: row.try_get("created_at").map_err(db)?,
        tenant: row.try_get("tenant").map_err(db)?,
        owner: row.try_get("owner").map_err(db)?,
    })
}

fn job_from_row(row: &PgRow) -> StoreResult<JobRecord> {
    let status: String = row.try_get("status").map_err(db)?;
    let status = JobStatus::parse(&status)
        .ok_or_else(|| StoreError::new(format!("unknown job status {status:?}")))?;
    let title: Option<String> = row.try_get("error_title").map_err(db)?;
    let detail: Option<String> = row.try_get("error_detail").map_err(db)?;
    let fields: Option<String> = row.try_get("error_fields").map_err(db)?;
    let attempts: i32 = row.try_get("attempts").map_err(db)?;
    Ok(JobRecord {
        id: row.try_get("id").map_err(db)?,
        kind: row.try_get("kind").map_err(db)?,
        dataset_id: row.try_get("dataset_id").map_err(db)?,
        input_model_id: row.try_get("model_id").map_err(db)?,
        status,
        progress: row.try_get("progress").map_err(db)?,
        stage: row.try_get("stage").map_err(db)?,
        request_options: parse_json(&row.try_get::<String, _>("request_options").map_err(db)?)?,
        resolved_options: parse_json(&row.try_get::<String, _>("resolved_options").map_err(db)?)?,
        error: title.map(|title| JobError {
            title,
            detail: detail.unwrap_or_default(),
            fields: JobError::fields_from_json(fields.as_deref()),
        }),
        model_id: row.try_get("result_model_id").map_err(db)?,
        has_result: row.try_get("has_result").map_err(db)?,
        attempts: u32::try_from(attempts).unwrap_or(0),
        cancel_requested: row.try_get("cancel_requested").map_err(db)?,
        created_at: row.try_get("created_at").map_err(db)?,
        started_at: row.try_get("started_at").map_err(db)?,
        finished_at: row.try_get("finished_at").map_err(db)?,
        tenant: row.try_get("tenant").map_err(db)?,
        owner: row.try_get("owner").map_err(db)?,
    })
}

impl PgStore {
    /// One tenant's newest-first page after the cursor; jobs may be narrowed to a status and
    /// an owner ('' for any).
    async fn fetch_page(
        &self,
        table: &str,
        columns: &str,
        tenant: &str,
        filter: (Option<JobStatus>, Option<&str>),
        page: &PageRequest,
    ) -> StoreResult<Vec<PgRow>> {
        // Every parameter appears in the text whether it is used or not (PostgreSQL refuses a
        // bind of more parameters than the statement has).
        let filter_sql = if table == "jobs" {
            "($3 = '' OR status = $3) AND ($6 = '' OR owner = $6)"
        } else {
            "$3 = $3 AND $6 = $6"
        };
        let sql = format!(
            "SELECT {columns} FROM {table} \
             WHERE tenant = $5 AND ($1::timestamptz IS NULL OR (created_at, id) < ($1, $2)) \
             AND {filter_sql} ORDER BY created_at DESC, id DESC LIMIT $4"
        );
        let (time, id) = match &page.after {
            Some(c) => (Some(c.created_at), c.id.clone()),
            None => (None, String::new()),
        };
        sqlx::query(&sql)
            .bind(time)
            .bind(id)
            .bind(filter.0.map(JobStatus::as_str).unwrap_or_default())
            .bind(i64::from(page.limit))
            .bind(tenant)
            .bind(filter.1.unwrap_or_default())
            .fetch_all(&self.pool)
            .await
            .map_err(db)
    }

    async fn fetch_job(&self, tenant: &str, id: &str) -> StoreResult<Option<JobRecord>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1 AND tenant = $2");
        let row = sqlx::query(&sql)
            .bind(id)
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        row.as_ref().map(job_from_row).transpose()
    }

    async fn exists(&self, table: &str, tenant: &str, id: &str) -> StoreResult<bool> {
        let sql = format!("SELECT EXISTS (SELECT 1 FROM {table} WHERE id = $1 AND tenant = $2)");
        sqlx::query_scalar(&sql)
            .bind(id)
            .bind(tenant)
            .fetch_one(&self.pool)
            .await
            .map_err(db)
    }

    async fn body(&self, table: &str, tenant: &str, id: &str) -> StoreResult<Option<String>> {
        let sql = format!("SELECT body FROM {table} WHERE id = $1 AND tenant = $2");
        let bytes: Option<Vec<u8>> = sqlx::query_scalar(&sql)
            .bind(id)
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        bytes.map(text_body).transpose()
    }

    async fn used(&self, tenant: &str) -> StoreResult<u64> {
        let bytes: i64 = sqlx::query_scalar(
            "SELECT ((SELECT COALESCE(SUM(size_bytes), 0) FROM datasets WHERE tenant = $1) \
             + (SELECT COALESCE(SUM(size_bytes), 0) FROM models WHERE tenant = $1) \
             + (SELECT COALESCE(SUM(OCTET_LENGTH(result_json)), 0) FROM jobs \
                WHERE tenant = $1))::bigint",
        )
        .bind(tenant)
        .fetch_one(&self.pool)
        .await
        .map_err(db)?;
        Ok(count(bytes))
    }

    async fn do_insert_model(
        conn: &mut sqlx::PgConnection,
        m: &ModelRecord,
        body: &str,
    ) -> StoreResult<()> {
        sqlx::query(
            "INSERT INTO models (id, name, kind, time_domain, sampling_time, frequency_unit, form, \
             model_order, n_inputs, n_outputs, mach_lo, mach_hi, source, quality, body, \
             created_at, tenant, owner, size_bytes) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, \
             $10, $11, $12, $13::jsonb, $14::jsonb, $15, $16, $17, $18, $19)",
        )
        .bind(&m.id)
        .bind(&m.name)
        .bind(&m.kind)
        .bind(&m.time)
        .bind(m.sampling_time)
        .bind(&m.frequency_unit)
        .bind(&m.form)
        .bind(big(m.order))
        .bind(big(m.n_inputs))
        .bind(big(m.n_outputs))
        .bind(m.mach_range.map(|r| r[0]))
        .bind(m.mach_range.map(|r| r[1]))
        .bind(m.source.as_ref().map(Value::to_string))
        .bind(m.quality.as_ref().map(Value::to_string))
        .bind(body.as_bytes())
        .bind(m.created_at)
        .bind(&m.tenant)
        .bind(&m.owner)
        .bind(big(body.len() as u64))
        .execute(conn)
        .await
        .map_err(db)?;
        Ok(())
    }

    async fn finish(
        &self,
        job_id: &str,
        worker: &str,
        outcome: &JobOutcome,
        now: DateTime<Utc>,
    ) -> StoreResult<bool> {
        let (status, error, model, result) = match outcome {
            JobOutcome::Succeeded { model, body } => {
                (JobStatus::Succeeded, None, Some((model, body)), None)
            }
            JobOutcome::Analysed { result } => (JobStatus::Succeeded, None, None, Some(result)),
            JobOutcome::Failed(e) => (JobStatus::Failed, Some(e), None, None),
            JobOutcome::Cancelled => (JobStatus::Cancelled, None, None, None),
        };
        let mut tx = self.pool.begin().await.map_err(db)?;
        // The fence: the UPDATE locks the row and only matches while this worker holds the
        // lease; the model is inserted in the same transaction, so a result is stored only
        // together with the job's end, and only by the lease's holder.
        let done = sqlx::query(
            "UPDATE jobs SET status = $3, \
             progress = CASE WHEN $3 = 'succeeded' THEN 1.0 ELSE progress END, stage = NULL, \
             error_title = $4, error_detail = $5, result_model_id = $6, finished_at = $7, \
             error_fields = $8, result_json = $9, \
             lease_owner = NULL, lease_expires_at = NULL \
             WHERE id = $1 AND lease_owner = $2 AND status = 'running'",
        )
        .bind(job_id)
        .bind(worker)
        .bind(status.as_str())
        .bind(error.map(|e| e.title.clone()))
        .bind(error.map(|e| e.detail.clone()))
        .bind(model.map(|(m, _)| m.id.clone()))
        .bind(now)
        .bind(error.and_then(JobError::fields_json))
        .bind(result)
        .execute(&mut *tx)
        .await
        .map_err(db)?
        .rows_affected()
            == 1;
        if !done {
            tx.rollback().await.map_err(db)?;
            return Ok(false);
        }
        if let Some((m, body)) = model {
            Self::do_insert_model(&mut tx, m, body).await?;
        }
        tx.commit().await.map_err(db)?;
        Ok(true)
    }

    async fn requeue(
        &self,
        now: DateTime<Utc>,
        policy: &RetryPolicy,
    ) -> StoreResult<RequeueReport> {
        let mut tx = self.pool.begin().await.map_err(db)?;
        // The expired leases this reaper handles, locked; another instance's reaper skips
        // them rather than waiting, and a late heartbeat of their old worker waits for us
        // and then finds the lease gone.
        let rows = sqlx::query(
            "SELECT id, attempts, cancel_requested FROM jobs \
             WHERE status = 'running' AND lease_expires_at < $1 FOR UPDATE SKIP LOCKED",
        )
        .bind(now)
        .fetch_all(&mut *tx)
        .await
        .map_err(db)?;
        let mut report = RequeueReport::default();
        for row in &rows {
            let id: String = row.try_get("id").map_err(db)?;
            let attempts: i32 = row.try_get("attempts").map_err(db)?;
            let cancel: bool = row.try_get("cancel_requested").map_err(db)?;
            let attempts = u32::try_from(attempts).unwrap_or(0);
            if cancel {
                sqlx::query(
                    "UPDATE jobs SET status = 'cancelled', finished_at = $2, lease_owner = NULL, \
                     lease_expires_at = NULL WHERE id = $1",
                )
                .bind(&id)
                .bind(now)
                .execute(&mut *tx)
                .await
                .map_err(db)?;
            } else if attempts >= policy.max_attempts {
                sqlx::query(
                    "UPDATE jobs SET status = 'failed', finished_at = $2, lease_owner = NULL, \
                     lease_expires_at = NULL, error_title = 'attempts exhausted', \
                     error_detail = 'the job was interrupted ' || attempts || \
                     ' times (worker or process died)' WHERE id = $1",
                )
                .bind(&id)
                .bind(now)
                .execute(&mut *tx)
                .await
                .map_err(db)?;
                report.failed += 1;
            } else {
                sqlx::query(
                    "UPDATE jobs SET status = 'queued', progress = 0, stage = NULL, lease_owner = NULL, \
                     lease_expires_at = NULL, run_after = $2 WHERE id = $1",
                )
                .bind(&id)
                .bind(now + policy.random_delay(attempts))
                .execute(&mut *tx)
                .await
                .map_err(db)?;
                report.requeued += 1;
            }
        }
        if report.requeued > 0 {
            notify_job(&mut tx).await?;
        }
        tx.commit().await.map_err(db)?;
        Ok(report)
    }

    async fn cancel(
        &self,
        tenant: &str,
        id: &str,
        only_owner: Option<&str>,
        now: DateTime<Utc>,
    ) -> StoreResult<CancelOutcome> {
        let mine = "id = $1 AND tenant = $3 AND ($4 = '' OR owner = $4)";
        let queued = format!(
            "UPDATE jobs SET status = 'cancelled', finished_at = $2 \
             WHERE {mine} AND status = 'queued' RETURNING {JOB_COLUMNS}"
        );
        let row = sqlx::query(&queued)
            .bind(id)
            .bind(now)
            .bind(tenant)
            .bind(only_owner.unwrap_or_default())
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        if let Some(row) = row {
            return Ok(CancelOutcome::Cancelled(job_from_row(&row)?));
        }
        let running = format!(
            "UPDATE jobs SET cancel_requested = TRUE \
             WHERE {mine} AND $2::timestamptz IS NOT NULL AND status = 'running' \
             RETURNING {JOB_COLUMNS}"
        );
        let row = sqlx::query(&running)
            .bind(id)
            .bind(now)
            .bind(tenant)
            .bind(only_owner.unwrap_or_default())
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        if let Some(row) = row {
            return Ok(CancelOutcome::Requested(job_from_row(&row)?));
        }
        Ok(match self.fetch_job(tenant, id).await? {
            Some(job) if only_owner.is_some_and(|o| o != job.owner) => CancelOutcome::NotOwner,
            Some(job) => CancelOutcome::Finished(job),
            None => CancelOutcome::NotFound,
        })
    }

    async fn enqueue(&self, job: &NewJob, limits: EnqueueLimits) -> StoreResult<EnqueueOutcome> {
        let mut tx = self.pool.begin().await.map_err(db)?;
        // The input row is share-locked until the job is committed: a concurrent delete of
        // the input waits, then sees the job and refuses (or it went first, and the lock
        // finds nothing).
        let (table, id) = match &job.input {
            JobInput::Dataset(id) => ("datasets", id),
            JobInput::Model(id) => ("models", id),
        };
        let present = sqlx::query(&format!(
            "SELECT 1 FROM {table} WHERE id = $1 AND tenant = $2 FOR SHARE"
        ))
        .bind(id)
        .bind(&job.tenant)
        .fetch_optional(&mut *tx)
        .await
        .map_err(db)?
        .is_some();
        if !present {
            return Ok(EnqueueOutcome::InputMissing);
        }
        sqlx::query("SELECT pg_advisory_xact_lock($1)")
            .bind(ENQUEUE_LOCK)
            .execute(&mut *tx)
            .await
            .map_err(db)?;
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status = 'queued'")
            .fetch_one(&mut *tx)
            .await
            .map_err(db)?;
        if count(queued) >= limits.queue_length {
            return Ok(EnqueueOutcome::QueueFull);
        }
        if let Some(limit) = limits.owner_active {
            // under the same advisory lock, so two posts of one token cannot both pass
            let active: i64 = sqlx::query_scalar(
                "SELECT COUNT(*) FROM jobs WHERE tenant = $1 AND owner = $2 \
                 AND status IN ('queued', 'running')",
            )
            .bind(&job.tenant)
            .bind(&job.owner)
            .fetch_one(&mut *tx)
            .await
            .map_err(db)?;
            if count(active) >= limit {
                return Ok(EnqueueOutcome::OwnerLimit);
            }
        }
        sqlx::query(
            "INSERT INTO jobs (id, kind, dataset_id, model_id, status, progress, request_options, \
             resolved_options, created_at, tenant, owner) \
             VALUES ($1, $2, $3, $4, 'queued', 0, $5::jsonb, $6::jsonb, $7, $8, $9)",
        )
        .bind(&job.id)
        .bind(&job.kind)
        .bind(job.input.dataset_id())
        .bind(job.input.model_id())
        .bind(job.request_options.to_string())
        .bind(job.resolved_options.to_string())
        .bind(job.created_at)
        .bind(&job.tenant)
        .bind(&job.owner)
        .execute(&mut *tx)
        .await
        .map_err(db)?;
        notify_job(&mut tx).await?;
        tx.commit().await.map_err(db)?;
        Ok(EnqueueOutcome::Queued)
    }

    /// Deletes an input unless a queued or running job reads it. The row lock comes first,
    /// so the job check (a later statement, a fresh snapshot) sees every job an enqueue
    /// committed while holding its share lock.
    async fn delete_input(
        &self,
        table: &str,
        column: &str,
        tenant: &str,
        id: &str,
        only_owner: Option<&str>,
    ) -> StoreResult<DeleteOutcome> {
        let mut tx = self.pool.begin().await.map_err(db)?;
        let owner: Option<String> = sqlx::query_scalar(&format!(
            "SELECT owner FROM {table} WHERE id = $1 AND tenant = $2 FOR UPDATE"
        ))
        .bind(id)
        .bind(tenant)
        .fetch_optional(&mut *tx)
        .await
        .map_err(db)?;
        let Some(owner) = owner else {
            return Ok(DeleteOutcome::NotFound);
        };
        if only_owner.is_some_and(|o| o != owner) {
            return Ok(DeleteOutcome::NotOwner);
        }
        let in_use: bool = sqlx::query_scalar(&format!(
            "SELECT EXISTS (SELECT 1 FROM jobs WHERE {column} = $1 \
             AND status IN ('queued', 'running'))"
        ))
        .bind(id)
        .fetch_one(&mut *tx)
        .await
        .map_err(db)?;
        if in_use {
            return Ok(DeleteOutcome::InUse);
        }
        sqlx::query(&format!(
            "DELETE FROM {table} WHERE id = $1 AND tenant = $2"
        ))
        .bind(id)
        .bind(tenant)
        .execute(&mut *tx)
        .await
        .map_err(db)?;
        if table == "models" {
            sqlx::query("SELECT pg_notify($1, $2)")
                .bind(MODELS_CHANNEL)
                .bind(id)
                .execute(&mut *tx)
                .await
                .map_err(db)?;
        }
        tx.commit().await.map_err(db)?;
        Ok(DeleteOutcome::Deleted)
    }
}

/// Wakes idle workers of every instance once the transaction commits.
async fn notify_job(conn: &mut sqlx::PgConnection) -> StoreResult<()> {
    sqlx::query("SELECT pg_notify($1, '')")
        .bind(JOBS_CHANNEL)
        .execute(conn)
        .await
        .map_err(db)?;
    Ok(())
}

impl Store for PgStore {
    fn ping(&self) -> BoxFuture<'_, ()> {
        Box::pin(async move {
            sqlx::query("SELECT 1")
                .execute(&self.pool)
                .await
                .map_err(db)?;
            Ok(())
        })
    }

    fn insert_dataset<'a>(&'a self, d: &'a DatasetRecord, body: &'a str) -> BoxFuture<'a, ()> {
        Box::pin(async move {
            let mach = match &d.mach {
                Some(m) => Some(
                    serde_json::to_string(m)
                        .map_err(|e| StoreError::new(format!("mach list: {e}")))?,
                ),
                None => None,
            };
            sqlx::query(
                "INSERT INTO datasets (id, name, description, n_inputs, n_outputs, n_frequencies, \
                 frequency_unit, parameter, mach, size_bytes, body, created_at, tenant, owner) \
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9::jsonb, $10, $11, $12, $13, $14)",
            )
            .bind(&d.id)
            .bind(&d.name)
            .bind(&d.description)
            .bind(big(d.n_inputs))
            .bind(big(d.n_outputs))
            .bind(big(d.n_frequencies))
            .bind(&d.frequency_unit)
            .bind(&d.parameter)
            .bind(mach)
            .bind(big(d.size_bytes))
            .bind(body.as_bytes())
            .bind(d.created_at)
            .bind(&d.tenant)
            .bind(&d.owner)
            .execute(&self.pool)
            .await
            .map_err(db)?;
            Ok(())
        })
    }

    fn get_dataset<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
    ) -> BoxFuture<'a, Option<DatasetRecord>> {
        Box::pin(async move {
            let sql =
                format!("SELECT {DATASET_COLUMNS} FROM datasets WHERE id = $1 AND tenant = $2");
            let row = sqlx::query(&sql)
                .bind(id)
                .bind(tenant)
                .fetch_optional(&self.pool)
                .await
                .map_err(db)?;
            row.as_ref().map(dataset_from_row).transpose()
        })
    }

    fn get_dataset_body<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
    ) -> BoxFuture<'a, Option<String>> {
        Box::pin(self.body("datasets", tenant, id))
    }

    fn list_datasets<'a>(
        &'a self,
        tenant: &'a str,
        page: &'a PageRequest,
    ) -> BoxFuture<'a, Vec<DatasetRecord>> {
        Box::pin(async move {
            let rows = self
                .fetch_page("datasets", DATASET_COLUMNS, tenant, (None, None), page)
                .await?;
            rows.iter().map(dataset_from_row).collect()
        })
    }

    fn delete_dataset<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
    ) -> BoxFuture<'a, DeleteOutcome> {
        Box::pin(self.delete_input("datasets", "dataset_id", tenant, id, only_owner))
    }

    fn insert_model<'a>(&'a self, m: &'a ModelRecord, body: &'a str) -> BoxFuture<'a, ()> {
        Box::pin(async move {
            let mut conn = self.pool.acquire().await.map_err(db)?;
            Self::do_insert_model(&mut conn, m, body).await
        })
    }

    fn get_model<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<ModelRecord>> {
        Box::pin(async move {
            let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE id = $1 AND tenant = $2");
            let row = sqlx::query(&sql)
                .bind(id)
                .bind(tenant)
                .fetch_optional(&self.pool)
                .await
                .map_err(db)?;
            row.as_ref().map(model_from_row).transpose()
        })
    }

    fn get_model_body<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<String>> {
        Box::pin(self.body("models", tenant, id))
    }

    fn list_models<'a>(
        &'a self,
        tenant: &'a str,
        page: &'a PageRequest,
    ) -> BoxFuture<'a, Vec<ModelRecord>> {
        Box::pin(async move {
            let rows = self
                .fetch_page("models", MODEL_COLUMNS, tenant, (None, None), page)
                .await?;
            rows.iter().map(model_from_row).collect()
        })
    }

    fn delete_model<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
    ) -> BoxFuture<'a, DeleteOutcome> {
        Box::pin(self.delete_input("models", "model_id", tenant, id, only_owner))
    }

    fn enqueue_job<'a>(
        &'a self,
        job: &'a NewJob,
        limits: EnqueueLimits,
    ) -> BoxFuture<'a, EnqueueOutcome> {
        Box::pin(self.enqueue(job, limits))
    }

    fn get_job<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<JobRecord>> {
        Box::pin(self.fetch_job(tenant, id))
    }

    fn get_job_result<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, Option<String>> {
        Box::pin(async move {
            let result: Option<Option<String>> =
                sqlx::query_scalar("SELECT result_json FROM jobs WHERE id = $1 AND tenant = $2")
                    .bind(id)
                    .bind(tenant)
                    .fetch_optional(&self.pool)
                    .await
                    .map_err(db)?;
            Ok(result.flatten())
        })
    }

    fn delete_job_result<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
    ) -> BoxFuture<'a, DeleteOutcome> {
        Box::pin(async move {
            let dropped = sqlx::query(
                "UPDATE jobs SET result_json = NULL WHERE id = $1 AND tenant = $2 \
                 AND ($3 = '' OR owner = $3) AND result_json IS NOT NULL",
            )
            .bind(id)
            .bind(tenant)
            .bind(only_owner.unwrap_or_default())
            .execute(&self.pool)
            .await
            .map_err(db)?
            .rows_affected();
            if dropped == 1 {
                return Ok(DeleteOutcome::Deleted);
            }
            let owner: Option<String> =
                sqlx::query_scalar("SELECT owner FROM jobs WHERE id = $1 AND tenant = $2")
                    .bind(id)
                    .bind(tenant)
                    .fetch_optional(&self.pool)
                    .await
                    .map_err(db)?;
            Ok(match owner {
                Some(owner) if only_owner.is_some_and(|o| o != owner) => DeleteOutcome::NotOwner,
                _ => DeleteOutcome::NotFound,
            })
        })
    }

    fn list_jobs<'a>(
        &'a self,
        tenant: &'a str,
        only_owner: Option<&'a str>,
        status: Option<JobStatus>,
        page: &'a PageRequest,
    ) -> BoxFuture<'a, Vec<JobRecord>> {
        Box::pin(async move {
            let rows = self
                .fetch_page("jobs", JOB_COLUMNS, tenant, (status, only_owner), page)
                .await?;
            rows.iter().map(job_from_row).collect()
        })
    }

    fn cancel_job<'a>(
        &'a self,
        tenant: &'a str,
        id: &'a str,
        only_owner: Option<&'a str>,
        now: DateTime<Utc>,
    ) -> BoxFuture<'a, CancelOutcome> {
        Box::pin(self.cancel(tenant, id, only_owner, now))
    }

    fn storage_used<'a>(&'a self, tenant: &'a str) -> BoxFuture<'a, u64> {
        Box::pin(self.used(tenant))
    }

    fn claim_next_job<'a>(
        &'a self,
        worker: &'a str,
        now: DateTime<Utc>,
        lease_until: DateTime<Utc>,
    ) -> BoxFuture<'a, Option<JobRecord>> {
        Box::pin(async move {
            // One statement, so one transaction: the oldest claimable job is locked (rows
            // other claims hold are skipped, not waited for) and leased before the lock is
            // released at commit.
            let sql = format!(
                "WITH next AS ( \
                   SELECT id FROM jobs WHERE status = 'queued' \
                   AND (run_after IS NULL OR run_after <= $3) \
                   ORDER BY created_at, id LIMIT 1 FOR UPDATE SKIP LOCKED) \
                 UPDATE jobs SET status = 'running', lease_owner = $1, lease_expires_at = $2, \
                 attempts = jobs.attempts + 1, started_at = COALESCE(jobs.started_at, $3) \
                 FROM next WHERE jobs.id = next.id RETURNING {}",
                JOB_COLUMNS
                    .split(", ")
                    .map(|c| format!("jobs.{c}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            let row = sqlx::query(&sql)
                .bind(worker)
                .bind(lease_until)
                .bind(now)
                .fetch_optional(&self.pool)
                .await
                .map_err(db)?;
            row.as_ref().map(job_from_row).transpose()
        })
    }

    fn heartbeat<'a>(
        &'a self,
        job_id: &'a str,
        worker: &'a str,
        progress: f64,
        stage: Option<&'a str>,
        lease_until: DateTime<Utc>,
    ) -> BoxFuture<'a, Heartbeat> {
        Box::pin(async move {
            let cancel: Option<bool> = sqlx::query_scalar(
                "UPDATE jobs SET progress = $3, lease_expires_at = $4, stage = $5 \
                 WHERE id = $1 AND lease_owner = $2 AND status = 'running' \
                 RETURNING cancel_requested",
            )
            .bind(job_id)
            .bind(worker)
            .bind(progress.clamp(0.0, 1.0))
            .bind(lease_until)
            .bind(stage)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
            Ok(match cancel {
                Some(cancel_requested) => Heartbeat::Held { cancel_requested },
                None => Heartbeat::Lost,
            })
        })
    }

    fn finish_job<'a>(
        &'a self,
        job_id: &'a str,
        worker: &'a str,
        outcome: &'a JobOutcome,
        now: DateTime<Utc>,
    ) -> BoxFuture<'a, bool> {
        Box::pin(self.finish(job_id, worker, outcome, now))
    }

    fn release_job<'a>(&'a self, job_id: &'a str, worker: &'a str) -> BoxFuture<'a, bool> {
        Box::pin(async move {
            let mut tx = self.pool.begin().await.map_err(db)?;
            let n = sqlx::query(
                "UPDATE jobs SET status = 'queued', progress = 0, stage = NULL, lease_owner = NULL, \
                 lease_expires_at = NULL, attempts = GREATEST(attempts - 1, 0) \
                 WHERE id = $1 AND lease_owner = $2 AND status = 'running' \
                 AND NOT cancel_requested",
            )
            .bind(job_id)
            .bind(worker)
            .execute(&mut *tx)
            .await
            .map_err(db)?
            .rows_affected();
            if n == 1 {
                notify_job(&mut tx).await?;
            }
            tx.commit().await.map_err(db)?;
            Ok(n == 1)
        })
    }

    fn requeue_expired<'a>(
        &'a self,
        now: DateTime<Utc>,
        policy: &'a RetryPolicy,
    ) -> BoxFuture<'a, RequeueReport> {
        Box::pin(self.requeue(now, policy))
    }

    fn job_counts(&self) -> BoxFuture<'_, Vec<(String, JobStatus, u64)>> {
        Box::pin(async move {
            let rows = sqlx::query(
                "SELECT kind, status, COUNT(*) AS n FROM jobs GROUP BY kind, status \
                 ORDER BY kind, status",
            )
            .fetch_all(&self.pool)
            .await
            .map_err(db)?;
            let mut out = Vec::with_capacity(rows.len());
            for row in &rows {
                let status: String = row.try_get("status").map_err(db)?;
                if let Some(status) = JobStatus::parse(&status) {
                    out.push((
                        row.try_get("kind").map_err(db)?,
                        status,
                        count(row.try_get("n").map_err(db)?),
                    ));
                }
            }
            Ok(out)
        })
    }

    fn model_exists<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, bool> {
        Box::pin(self.exists("models", tenant, id))
    }

    fn is_shared(&self) -> bool {
        true
    }

    fn subscribe(&self) -> Option<broadcast::Receiver<StoreEvent>> {
        Some(self.events.subscribe())
    }
}
