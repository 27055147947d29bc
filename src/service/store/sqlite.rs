//! The embedded SQLite store (sqlx, runtime-checked queries, migrations embedded at build:
//! `migrations.rs`).
//!
//! Every operation that must be atomic is one statement (conditional INSERT … SELECT,
//! UPDATE … WHERE … RETURNING), so concurrent requests never see half a change; the one
//! two-statement write (finishing a job with its model) takes the write lock up front.

use std::str::FromStr;
use std::time::Duration;

use chrono::{DateTime, Utc};
use serde_json::Value;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteRow};
use sqlx::{Row, SqlitePool};

use super::{
    parse_timestamp, timestamp, BoxFuture, CancelOutcome, DatasetRecord, DeleteOutcome,
    EnqueueLimits, EnqueueOutcome, Heartbeat, JobError, JobInput, JobOutcome, JobRecord, JobStatus,
    ModelRecord, NewJob, PageRequest, RequeueReport, RetryPolicy, Store, StoreError, StoreResult,
};

use super::migrations::SQLITE_MIGRATOR as MIGRATOR;

pub struct SqliteStore {
    pool: SqlitePool,
}

fn db(e: sqlx::Error) -> StoreError {
    StoreError::from_sqlx(e)
}

const DATASET_COLUMNS: &str = "id, name, description, n_inputs, n_outputs, n_frequencies, \
     frequency_unit, parameter, mach_json, size_bytes, created_at, tenant, owner";
const MODEL_COLUMNS: &str = "id, name, kind, time_domain, sampling_time, frequency_unit, form, \
     model_order, n_inputs, n_outputs, mach_lo, mach_hi, source_json, quality_json, created_at, \
     tenant, owner";
const JOB_COLUMNS: &str = "id, kind, dataset_id, model_id, status, progress, request_options, \
     resolved_options, error_title, error_detail, error_fields, result_model_id, attempts, cancel_requested, \
     created_at, started_at, finished_at, tenant, owner, stage, result_json IS NOT NULL AS has_result";

impl SqliteStore {
    pub async fn open(url: &str, max_connections: u32) -> StoreResult<SqliteStore> {
        let options = SqliteConnectOptions::from_str(url)
            .map_err(db)?
            .journal_mode(SqliteJournalMode::Wal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        create_parent_dir(options.get_filename())?;
        let pool = SqlitePoolOptions::new()
            .max_connections(max_connections)
            .connect_with(options)
            .await
            .map_err(db)?;
        let tracked: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = '_sqlx_migrations'",
        )
        .fetch_one(&pool)
        .await
        .map_err(db)?;
        if tracked > 0 {
            let applied: Option<i64> =
                sqlx::query_scalar("SELECT MAX(version) FROM _sqlx_migrations WHERE success")
                    .fetch_one(&pool)
                    .await
                    .map_err(db)?;
            super::check_schema_version(applied, &MIGRATOR)?;
        }
        MIGRATOR
            .run(&pool)
            .await
            .map_err(|e| StoreError::new(format!("migration failed: {e}")))?;
        Ok(SqliteStore { pool })
    }
}

fn create_parent_dir(file: &std::path::Path) -> StoreResult<()> {
    let in_memory = file.as_os_str().is_empty() || file.as_os_str() == ":memory:";
    match file.parent() {
        Some(dir) if !in_memory && !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .map_err(|e| StoreError::new(format!("cannot create {}: {e}", dir.display()))),
        _ => Ok(()),
    }
}

fn json_text(v: &Value) -> String {
    v.to_string()
}

fn parse_json(text: &str) -> StoreResult<Value> {
    serde_json::from_str(text).map_err(|e| StoreError::new(format!("bad JSON in store: {e}")))
}

fn opt_json(text: Option<String>) -> StoreResult<Option<Value>> {
    text.as_deref().map(parse_json).transpose()
}

fn opt_time(text: Option<String>) -> StoreResult<Option<DateTime<Utc>>> {
    text.as_deref().map(parse_timestamp).transpose()
}

fn count(v: i64) -> u64 {
    u64::try_from(v).unwrap_or(0)
}

fn dataset_from_row(row: &SqliteRow) -> StoreResult<DatasetRecord> {
    let mach: Option<String> = row.try_get("mach_json").map_err(db)?;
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
        created_at: parse_timestamp(&row.try_get::<String, _>("created_at").map_err(db)?)?,
        tenant: row.try_get("tenant").map_err(db)?,
        owner: row.try_get("owner").map_err(db)?,
    })
}

fn model_from_row(row: &SqliteRow) -> StoreResult<ModelRecord> {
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
        source: opt_json(row.try_get("source_json").map_err(db)?)?,
        quality: opt_json(row.try_get("quality_json").map_err(db)?)?,
        created_at: parse_timestamp(&row.try_get::<String, _>("created_at").map_err(db)?)?,
        tenant: row.try_get("tenant").map_err(db)?,
        owner: row.try_get("owner").map_err(db)?,
    })
}

fn job_from_row(row: &SqliteRow) -> StoreResult<JobRecord> {
    let status: String = row.try_get("status").map_err(db)?;
    let status = JobStatus::parse(&status)
        .ok_or_else(|| StoreError::new(format!("unknown job status {status:?}")))?;
    let title: Option<String> = row.try_get("error_title").map_err(db)?;
    let detail: Option<String> = row.try_get("error_detail").map_err(db)?;
    let fields: Option<String> = row.try_get("error_fields").map_err(db)?;
    let attempts: i64 = row.try_get("attempts").map_err(db)?;
    let cancel: i64 = row.try_get("cancel_requested").map_err(db)?;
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
        has_result: row.try_get::<i64, _>("has_result").map_err(db)? != 0,
        attempts: u32::try_from(attempts).unwrap_or(0),
        cancel_requested: cancel != 0,
        created_at: parse_timestamp(&row.try_get::<String, _>("created_at").map_err(db)?)?,
        started_at: opt_time(row.try_get("started_at").map_err(db)?)?,
        finished_at: opt_time(row.try_get("finished_at").map_err(db)?)?,
        tenant: row.try_get("tenant").map_err(db)?,
        owner: row.try_get("owner").map_err(db)?,
    })
}

/// What a list shows of one tenant: jobs may be narrowed to a status and to an owner.
#[derive(Default)]
struct PageFilter<'a> {
    status: Option<JobStatus>,
    owner: Option<&'a str>,
}

impl SqliteStore {
    /// One tenant's newest-first page after the cursor. Every parameter appears in the text
    /// whether it is used or not, so the binds are the same for every table.
    async fn fetch_page(
        &self,
        table: &str,
        columns: &str,
        tenant: &str,
        filter: PageFilter<'_>,
        page: &PageRequest,
    ) -> StoreResult<Vec<SqliteRow>> {
        let cursor_sql = if page.after.is_some() {
            "(created_at < ?1 OR (created_at = ?1 AND id < ?2))"
        } else {
            "?1 = ?1 AND ?2 = ?2"
        };
        let filter_sql = if table == "jobs" {
            "(?5 = '' OR status = ?5) AND (?6 = '' OR owner = ?6)"
        } else {
            "?5 = ?5 AND ?6 = ?6"
        };
        let sql = format!(
            "SELECT {columns} FROM {table} WHERE tenant = ?3 AND {cursor_sql} AND {filter_sql} \
             ORDER BY created_at DESC, id DESC LIMIT ?4"
        );
        let (time, id) = page
            .after
            .as_ref()
            .map(|c| (timestamp(c.created_at), c.id.clone()))
            .unwrap_or_default();
        sqlx::query(&sql)
            .bind(time)
            .bind(id)
            .bind(tenant)
            .bind(i64::from(page.limit))
            .bind(filter.status.map(JobStatus::as_str).unwrap_or_default())
            .bind(filter.owner.unwrap_or_default())
            .fetch_all(&self.pool)
            .await
            .map_err(db)
    }

    async fn fetch_job(&self, tenant: &str, id: &str) -> StoreResult<Option<JobRecord>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?1 AND tenant = ?2");
        let row = sqlx::query(&sql)
            .bind(id)
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        row.as_ref().map(job_from_row).transpose()
    }

    /// The owner of the row if it exists in the tenant.
    async fn owner_of(&self, table: &str, tenant: &str, id: &str) -> StoreResult<Option<String>> {
        let sql = format!("SELECT owner FROM {table} WHERE id = ?1 AND tenant = ?2");
        let row = sqlx::query(&sql)
            .bind(id)
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        row.map(|r| r.try_get("owner").map_err(db)).transpose()
    }

    async fn exists(&self, table: &str, tenant: &str, id: &str) -> StoreResult<bool> {
        Ok(self.owner_of(table, tenant, id).await?.is_some())
    }

    async fn body(&self, table: &str, tenant: &str, id: &str) -> StoreResult<Option<String>> {
        let sql = format!("SELECT body FROM {table} WHERE id = ?1 AND tenant = ?2");
        let row = sqlx::query(&sql)
            .bind(id)
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        row.map(|r| r.try_get("body").map_err(db)).transpose()
    }

    async fn do_insert_model(
        conn: &mut sqlx::SqliteConnection,
        m: &ModelRecord,
        body: &str,
    ) -> StoreResult<()> {
        sqlx::query(
            "INSERT INTO models (id, name, kind, time_domain, sampling_time, frequency_unit, form, \
             model_order, n_inputs, n_outputs, mach_lo, mach_hi, source_json, quality_json, body, \
             created_at, tenant, owner, size_bytes) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, \
             ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19)",
        )
        .bind(&m.id)
        .bind(&m.name)
        .bind(&m.kind)
        .bind(&m.time)
        .bind(m.sampling_time)
        .bind(&m.frequency_unit)
        .bind(&m.form)
        .bind(i64::try_from(m.order).unwrap_or(i64::MAX))
        .bind(i64::try_from(m.n_inputs).unwrap_or(i64::MAX))
        .bind(i64::try_from(m.n_outputs).unwrap_or(i64::MAX))
        .bind(m.mach_range.map(|r| r[0]))
        .bind(m.mach_range.map(|r| r[1]))
        .bind(m.source.as_ref().map(json_text))
        .bind(m.quality.as_ref().map(json_text))
        .bind(body)
        .bind(timestamp(m.created_at))
        .bind(&m.tenant)
        .bind(&m.owner)
        .bind(i64::try_from(body.len()).unwrap_or(i64::MAX))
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
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await.map_err(db)?;
        let done = sqlx::query(
            "UPDATE jobs SET status = ?3, progress = CASE WHEN ?3 = 'succeeded' THEN 1.0 ELSE progress END, stage = NULL, \
             error_title = ?4, error_detail = ?5, result_model_id = ?6, finished_at = ?7, \
             error_fields = ?8, result_json = ?9, \
             lease_owner = NULL, lease_expires_at = NULL \
             WHERE id = ?1 AND lease_owner = ?2 AND status = 'running'",
        )
        .bind(job_id)
        .bind(worker)
        .bind(status.as_str())
        .bind(error.map(|e| e.title.clone()))
        .bind(error.map(|e| e.detail.clone()))
        .bind(model.map(|(m, _)| m.id.clone()))
        .bind(timestamp(now))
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
        let now_text = timestamp(now);
        // One transaction with the write lock taken up front: the three rules see the same
        // expired set, and no claim or heartbeat lands between them.
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await.map_err(db)?;
        let expired = "status = 'running' AND lease_expires_at < ?1";
        let cancelled = format!(
            "UPDATE jobs SET status = 'cancelled', finished_at = ?1, lease_owner = NULL, \
             lease_expires_at = NULL WHERE {expired} AND cancel_requested = 1"
        );
        sqlx::query(&cancelled)
            .bind(&now_text)
            .execute(&mut *tx)
            .await
            .map_err(db)?;
        let failed = format!(
            "UPDATE jobs SET status = 'failed', finished_at = ?1, lease_owner = NULL, \
             lease_expires_at = NULL, error_title = 'attempts exhausted', \
             error_detail = 'the job was interrupted ' || attempts || ' times (worker or process died)' \
             WHERE {expired} AND attempts >= ?2"
        );
        let failed = sqlx::query(&failed)
            .bind(&now_text)
            .bind(i64::from(policy.max_attempts))
            .execute(&mut *tx)
            .await
            .map_err(db)?
            .rows_affected();
        // The rest go back to the queue, each after its own backoff.
        let rows = sqlx::query(&format!("SELECT id, attempts FROM jobs WHERE {expired}"))
            .bind(&now_text)
            .fetch_all(&mut *tx)
            .await
            .map_err(db)?;
        let mut requeued = 0;
        for row in &rows {
            let id: String = row.try_get("id").map_err(db)?;
            let attempts: i64 = row.try_get("attempts").map_err(db)?;
            let wait = policy.random_delay(u32::try_from(attempts).unwrap_or(u32::MAX));
            requeued += sqlx::query(
                "UPDATE jobs SET status = 'queued', progress = 0, stage = NULL, lease_owner = NULL, \
                 lease_expires_at = NULL, run_after = ?2 WHERE id = ?1",
            )
            .bind(&id)
            .bind(timestamp(now + wait))
            .execute(&mut *tx)
            .await
            .map_err(db)?
            .rows_affected();
        }
        tx.commit().await.map_err(db)?;
        Ok(RequeueReport { requeued, failed })
    }

    async fn cancel(
        &self,
        tenant: &str,
        id: &str,
        only_owner: Option<&str>,
        now: DateTime<Utc>,
    ) -> StoreResult<CancelOutcome> {
        let mine = "id = ?1 AND tenant = ?3 AND (?4 = '' OR owner = ?4)";
        let queued = format!(
            "UPDATE jobs SET status = 'cancelled', finished_at = ?2 \
             WHERE {mine} AND status = 'queued' RETURNING {JOB_COLUMNS}"
        );
        let row = sqlx::query(&queued)
            .bind(id)
            .bind(timestamp(now))
            .bind(tenant)
            .bind(only_owner.unwrap_or_default())
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        if let Some(row) = row {
            return Ok(CancelOutcome::Cancelled(job_from_row(&row)?));
        }
        let running = format!(
            "UPDATE jobs SET cancel_requested = 1 \
             WHERE {mine} AND ?2 = ?2 AND status = 'running' RETURNING {JOB_COLUMNS}"
        );
        let row = sqlx::query(&running)
            .bind(id)
            .bind(timestamp(now))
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
        let owner_limit = limits
            .owner_active
            .map_or(-1, |n| i64::try_from(n).unwrap_or(i64::MAX));
        let inserted = sqlx::query(
            "INSERT INTO jobs (id, kind, dataset_id, model_id, status, progress, request_options, \
             resolved_options, created_at, tenant, owner) \
             SELECT ?1, ?2, ?3, ?8, 'queued', 0, ?4, ?5, ?6, ?9, ?10 \
             WHERE (EXISTS (SELECT 1 FROM datasets WHERE id = ?3 AND tenant = ?9) \
                    OR EXISTS (SELECT 1 FROM models WHERE id = ?8 AND tenant = ?9)) \
             AND (SELECT COUNT(*) FROM jobs WHERE status = 'queued') < ?7 \
             AND (?11 < 0 OR (SELECT COUNT(*) FROM jobs WHERE tenant = ?9 AND owner = ?10 \
                              AND status IN ('queued', 'running')) < ?11)",
        )
        .bind(&job.id)
        .bind(&job.kind)
        .bind(job.input.dataset_id())
        .bind(json_text(&job.request_options))
        .bind(json_text(&job.resolved_options))
        .bind(timestamp(job.created_at))
        .bind(i64::try_from(limits.queue_length).unwrap_or(i64::MAX))
        .bind(job.input.model_id())
        .bind(&job.tenant)
        .bind(&job.owner)
        .bind(owner_limit)
        .execute(&self.pool)
        .await
        .map_err(db)?
        .rows_affected();
        if inserted == 1 {
            return Ok(EnqueueOutcome::Queued);
        }
        // Which check refused it, looked at after the fact (the insert itself was atomic).
        let input_exists = match &job.input {
            JobInput::Dataset(id) => self.exists("datasets", &job.tenant, id).await?,
            JobInput::Model(id) => self.exists("models", &job.tenant, id).await?,
        };
        if !input_exists {
            return Ok(EnqueueOutcome::InputMissing);
        }
        let active: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE tenant = ?1 AND owner = ?2 \
             AND status IN ('queued', 'running')",
        )
        .bind(&job.tenant)
        .bind(&job.owner)
        .fetch_one(&self.pool)
        .await
        .map_err(db)?;
        if owner_limit >= 0 && active >= owner_limit {
            Ok(EnqueueOutcome::OwnerLimit)
        } else {
            Ok(EnqueueOutcome::QueueFull)
        }
    }

    /// Deletes a dataset or model of the tenant (of `only_owner`, if set) unless a queued or
    /// running job reads it: one statement, so no job can slip in between check and delete.
    async fn delete_input(
        &self,
        table: &str,
        column: &str,
        tenant: &str,
        id: &str,
        only_owner: Option<&str>,
    ) -> StoreResult<DeleteOutcome> {
        let sql = format!(
            "DELETE FROM {table} WHERE id = ?1 AND tenant = ?2 AND (?3 = '' OR owner = ?3) \
             AND NOT EXISTS (SELECT 1 FROM jobs WHERE {column} = ?1 AND tenant = ?2 \
             AND status IN ('queued', 'running'))"
        );
        let deleted = sqlx::query(&sql)
            .bind(id)
            .bind(tenant)
            .bind(only_owner.unwrap_or_default())
            .execute(&self.pool)
            .await
            .map_err(db)?
            .rows_affected();
        if deleted == 1 {
            return Ok(DeleteOutcome::Deleted);
        }
        Ok(match self.owner_of(table, tenant, id).await? {
            None => DeleteOutcome::NotFound,
            Some(owner) if only_owner.is_some_and(|o| o != owner) => DeleteOutcome::NotOwner,
            Some(_) => DeleteOutcome::InUse,
        })
    }

    async fn used(&self, tenant: &str) -> StoreResult<u64> {
        let bytes: i64 = sqlx::query_scalar(
            "SELECT (SELECT COALESCE(SUM(size_bytes), 0) FROM datasets WHERE tenant = ?1) \
             + (SELECT COALESCE(SUM(size_bytes), 0) FROM models WHERE tenant = ?1) \
             + (SELECT COALESCE(SUM(LENGTH(CAST(result_json AS BLOB))), 0) FROM jobs \
                WHERE tenant = ?1)",
        )
        .bind(tenant)
        .fetch_one(&self.pool)
        .await
        .map_err(db)?;
        Ok(count(bytes))
    }
}

impl Store for SqliteStore {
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
            let mach = d
                .mach
                .as_ref()
                .map(|m| serde_json::to_string(m).unwrap_or_else(|_| "[]".into()));
            sqlx::query(
                "INSERT INTO datasets (id, name, description, n_inputs, n_outputs, n_frequencies, \
                 frequency_unit, parameter, mach_json, size_bytes, body, created_at, tenant, owner) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)",
            )
            .bind(&d.id)
            .bind(&d.name)
            .bind(&d.description)
            .bind(i64::try_from(d.n_inputs).unwrap_or(i64::MAX))
            .bind(i64::try_from(d.n_outputs).unwrap_or(i64::MAX))
            .bind(i64::try_from(d.n_frequencies).unwrap_or(i64::MAX))
            .bind(&d.frequency_unit)
            .bind(&d.parameter)
            .bind(mach)
            .bind(i64::try_from(d.size_bytes).unwrap_or(i64::MAX))
            .bind(body)
            .bind(timestamp(d.created_at))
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
                format!("SELECT {DATASET_COLUMNS} FROM datasets WHERE id = ?1 AND tenant = ?2");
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
                .fetch_page(
                    "datasets",
                    DATASET_COLUMNS,
                    tenant,
                    PageFilter::default(),
                    page,
                )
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
            let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE id = ?1 AND tenant = ?2");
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
                .fetch_page("models", MODEL_COLUMNS, tenant, PageFilter::default(), page)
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
                sqlx::query_scalar("SELECT result_json FROM jobs WHERE id = ?1 AND tenant = ?2")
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
                "UPDATE jobs SET result_json = NULL WHERE id = ?1 AND tenant = ?2 \
                 AND (?3 = '' OR owner = ?3) AND result_json IS NOT NULL",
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
            Ok(match self.owner_of("jobs", tenant, id).await? {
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
            let filter = PageFilter {
                status,
                owner: only_owner,
            };
            let rows = self
                .fetch_page("jobs", JOB_COLUMNS, tenant, filter, page)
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
            let sql = format!(
                "UPDATE jobs SET status = 'running', lease_owner = ?1, lease_expires_at = ?2, \
                 attempts = attempts + 1, started_at = COALESCE(started_at, ?3) \
                 WHERE id = (SELECT id FROM jobs WHERE status = 'queued' \
                             AND (run_after IS NULL OR run_after <= ?3) \
                             ORDER BY created_at, id LIMIT 1) \
                 AND status = 'queued' RETURNING {JOB_COLUMNS}"
            );
            let row = sqlx::query(&sql)
                .bind(worker)
                .bind(timestamp(lease_until))
                .bind(timestamp(now))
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
            let row = sqlx::query(
                "UPDATE jobs SET progress = ?3, lease_expires_at = ?4, stage = ?5 \
                 WHERE id = ?1 AND lease_owner = ?2 AND status = 'running' \
                 RETURNING cancel_requested",
            )
            .bind(job_id)
            .bind(worker)
            .bind(progress.clamp(0.0, 1.0))
            .bind(timestamp(lease_until))
            .bind(stage)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
            match row {
                Some(row) => {
                    let cancel: i64 = row.try_get("cancel_requested").map_err(db)?;
                    Ok(Heartbeat::Held {
                        cancel_requested: cancel != 0,
                    })
                }
                None => Ok(Heartbeat::Lost),
            }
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
            let n = sqlx::query(
                "UPDATE jobs SET status = 'queued', progress = 0, stage = NULL, lease_owner = NULL, \
                 lease_expires_at = NULL, attempts = MAX(attempts - 1, 0) \
                 WHERE id = ?1 AND lease_owner = ?2 AND status = 'running' AND cancel_requested = 0",
            )
            .bind(job_id)
            .bind(worker)
            .execute(&self.pool)
            .await
            .map_err(db)?
            .rows_affected();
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

    fn model_exists<'a>(&'a self, tenant: &'a str, id: &'a str) -> BoxFuture<'a, bool> {
        Box::pin(self.exists("models", tenant, id))
    }

    fn job_counts(&self) -> BoxFuture<'_, Vec<(String, JobStatus, u64)>> {
        Box::pin(async move {
            let rows = sqlx::query(
                "SELECT kind, status, COUNT(*) AS n FROM jobs GROUP BY kind, status ORDER BY kind, status",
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
}
