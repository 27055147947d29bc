//! The job queue's workers: claim a job from the store with a lease, run it on a dedicated
//! thread, keep the lease alive and the progress current, and record how it ended.
//!
//! Each worker is an async task that only supervises; the engine runs on a thread of its own
//! (never on the runtime's threads), so a long realization cannot stall request handling and
//! a panic in it is caught on that thread. A worker never gives up on its thread: to stop a
//! job (cancel, time limit, shutdown, lost lease) it asks the engine to stop at its next
//! checkpoint and waits for the thread to return, so no job thread outlives its job.

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, AtomicU8, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use chrono::Utc;
use tokio::sync::{oneshot, watch, Notify};
use tokio::task::JoinHandle;
use tracing::Instrument;

use crate::config::JobsConfig;
use crate::contract::jobs::JobKind;
use crate::service::engine::{self, JobInput, Owner};
use crate::service::store::{
    Heartbeat, JobError, JobInput as StoreInput, JobOutcome, JobRecord, RetryPolicy, Store,
    StoreResult,
};
use crate::service::test_hooks::TestHooks;

/// Why a running job was asked to stop; the first reason given wins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StopReason {
    None = 0,
    User = 1,
    TimeLimit = 2,
    Shutdown = 3,
    LeaseLost = 4,
}

/// Progress and cancellation shared between a job's thread and its supervisor.
pub struct JobMonitor {
    progress: AtomicU64,
    /// the engine's current stage name (written by the job's thread, read by the renewals)
    stage: std::sync::Mutex<Option<&'static str>>,
    reason: AtomicU8,
    deadline: Instant,
    pub(crate) hooks: TestHooks,
}

impl JobMonitor {
    pub fn new(deadline: Instant) -> JobMonitor {
        JobMonitor::with_hooks(deadline, TestHooks::default())
    }

    pub fn with_hooks(deadline: Instant, hooks: TestHooks) -> JobMonitor {
        JobMonitor {
            progress: AtomicU64::new(0f64.to_bits()),
            stage: std::sync::Mutex::new(None),
            reason: AtomicU8::new(StopReason::None as u8),
            deadline,
            hooks,
        }
    }

    pub fn set_progress(&self, fraction: f64) {
        if fraction.is_finite() {
            let f = fraction.clamp(0.0, 1.0);
            self.progress.store(f.to_bits(), Ordering::Relaxed);
        }
    }

    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
    }

    pub fn set_stage(&self, name: &'static str) {
        if let Ok(mut stage) = self.stage.lock() {
            *stage = Some(name);
        }
    }

    pub fn stage(&self) -> Option<&'static str> {
        self.stage.lock().ok().and_then(|s| *s)
    }

    pub fn stop(&self, reason: StopReason) {
        let _ = self.reason.compare_exchange(
            StopReason::None as u8,
            reason as u8,
            Ordering::SeqCst,
            Ordering::SeqCst,
        );
    }

    pub fn reason(&self) -> StopReason {
        match self.reason.load(Ordering::SeqCst) {
            1 => StopReason::User,
            2 => StopReason::TimeLimit,
            3 => StopReason::Shutdown,
            4 => StopReason::LeaseLost,
            _ => StopReason::None,
        }
    }

    /// What the engine's checkpoints ask: stop requested, or the time limit passed.
    pub fn should_stop(&self) -> bool {
        if self.reason() == StopReason::None && Instant::now() >= self.deadline {
            self.stop(StopReason::TimeLimit);
        }
        self.reason() != StopReason::None
    }
}

type ThreadResult = Result<Result<JobOutcome, JobError>, ()>;

// One value per job: boxing the large variant would buy nothing.
#[allow(clippy::large_enum_variant)]
enum Decision {
    Finish(JobOutcome),
    Release,
    Drop,
}

pub struct JobSystem {
    store: Arc<dyn Store>,
    config: JobsConfig,
    notify: Notify,
    running: Mutex<HashMap<String, Arc<JobMonitor>>>,
    busy: AtomicUsize,
    alive: AtomicUsize,
    /// `Some(t)`: shutting down; jobs still running at `t` give their lease back.
    shutdown: watch::Sender<Option<Instant>>,
    instance: String,
    hooks: TestHooks,
}

impl JobSystem {
    pub fn new(store: Arc<dyn Store>, config: JobsConfig) -> Arc<JobSystem> {
        let instance = uuid::Uuid::new_v4().simple().to_string();
        Arc::new(JobSystem {
            store,
            config,
            notify: Notify::new(),
            running: Mutex::new(HashMap::new()),
            busy: AtomicUsize::new(0),
            alive: AtomicUsize::new(0),
            shutdown: watch::channel(None).0,
            instance: instance[..12].to_string(),
            hooks: TestHooks::from_env(),
        })
    }

    /// Spawns the workers and the lease reaper on the current runtime.
    pub fn start(self: &Arc<Self>) -> Vec<JoinHandle<()>> {
        let mut handles = vec![tokio::spawn(self.clone().reaper())];
        for index in 0..self.config.workers {
            self.alive.fetch_add(1, Ordering::SeqCst);
            handles.push(tokio::spawn(self.clone().worker(index)));
        }
        handles
    }

    pub fn workers(&self) -> usize {
        self.config.workers
    }

    pub fn busy(&self) -> usize {
        self.busy.load(Ordering::SeqCst)
    }

    /// Ready: every worker is alive and the pool is not shutting down.
    pub fn is_running(&self) -> bool {
        self.shutdown.borrow().is_none() && self.alive.load(Ordering::SeqCst) == self.config.workers
    }

    /// A job was queued: wake an idle worker now instead of at its next poll.
    pub fn job_queued(&self) {
        self.notify.notify_one();
    }

    /// Jobs may have been queued unseen (e.g. the store's notifications were lost): every
    /// idle worker looks at the queue.
    pub fn wake_all(&self) {
        self.notify.notify_waiters();
    }

    /// This instance's id: the prefix of its workers' lease owner names.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    fn retry_policy(&self) -> RetryPolicy {
        RetryPolicy {
            max_attempts: self.config.max_attempts,
            backoff_base: Duration::from_secs_f64(self.config.retry_backoff_seconds),
            backoff_max: Duration::from_secs_f64(self.config.retry_backoff_max_seconds),
        }
    }

    /// A cancel was recorded in the store: stop the job at once if it runs in this process
    /// (elsewhere its worker sees the flag at its next heartbeat).
    pub fn cancel_local(&self, job_id: &str) {
        if let Some(m) = self.lock_running().get(job_id) {
            m.stop(StopReason::User);
        }
    }

    pub fn begin_shutdown(&self, grace: Duration) {
        self.shutdown.send_replace(Some(Instant::now() + grace));
        self.notify.notify_waiters();
    }

    fn lock_running(&self) -> MutexGuard<'_, HashMap<String, Arc<JobMonitor>>> {
        self.running.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn lease(&self) -> Duration {
        Duration::from_secs_f64(self.config.lease_seconds)
    }

    fn lease_until(&self) -> chrono::DateTime<Utc> {
        Utc::now() + chrono::Duration::milliseconds(self.lease().as_millis() as i64)
    }

    /// Renewal (and progress) interval: a third of the lease, at most a second so the
    /// progress a client sees is fresh.
    fn heartbeat_interval(&self) -> Duration {
        (self.lease() / 3).clamp(Duration::from_millis(20), Duration::from_secs(1))
    }

    async fn reaper(self: Arc<Self>) {
        let period = (self.lease() / 2).clamp(Duration::from_millis(100), Duration::from_secs(5));
        let mut shutdown = self.shutdown.subscribe();
        loop {
            match self
                .store
                .requeue_expired(Utc::now(), &self.retry_policy())
                .await
            {
                Ok(r) if r.requeued + r.failed > 0 => {
                    tracing::info!(requeued = r.requeued, failed = r.failed, "expired leases");
                    self.notify.notify_waiters();
                }
                Ok(_) => {}
                Err(e) => tracing::warn!(error = %e, "requeue of expired leases failed"),
            }
            tokio::select! {
                _ = tokio::time::sleep(period) => {}
                _ = shutdown.changed() => return,
            }
        }
    }

    async fn worker(self: Arc<Self>, index: usize) {
        // Counted down however the task ends, so readiness sees a worker that died.
        let _alive = AliveGuard(&self.alive);
        let worker_id = format!("{}-{index}", self.instance);
        let poll = Duration::from_secs_f64(self.config.poll_interval_seconds);
        let mut shutdown = self.shutdown.subscribe();
        while shutdown.borrow().is_none() {
            let claimed = self
                .store
                .claim_next_job(&worker_id, Utc::now(), self.lease_until())
                .await;
            match claimed {
                Ok(Some(job)) => self.run(&worker_id, job).await,
                Ok(None) => {
                    tokio::select! {
                        _ = self.notify.notified() => {}
                        _ = tokio::time::sleep(poll) => {}
                        _ = shutdown.changed() => {}
                    }
                }
                Err(e) => {
                    tracing::warn!(error = %e, worker = %worker_id, "claiming a job failed");
                    tokio::time::sleep(poll).await;
                }
            }
        }
    }

    async fn run(&self, worker: &str, job: JobRecord) {
        let span =
            tracing::info_span!("job", job_id = %job.id, kind = %job.kind, attempt = job.attempts);
        async {
            self.busy.fetch_add(1, Ordering::SeqCst);
            tracing::info!("claimed");
            let limit = Duration::from_secs_f64(self.config.time_limit_seconds);
            let monitor = Arc::new(JobMonitor::with_hooks(
                Instant::now() + limit,
                self.hooks.clone(),
            ));
            if job.cancel_requested {
                monitor.stop(StopReason::User);
            }
            self.lock_running().insert(job.id.clone(), monitor.clone());
            let supervised = match self.spawn_thread(&job, &monitor).await {
                Ok(rx) => self.supervise(worker, &job.id, &monitor, rx).await,
                Err(e) => Some(Ok(Err(e))),
            };
            let decision = decide(supervised, monitor.reason(), limit);
            self.apply(worker, &job.id, decision).await;
            self.lock_running().remove(&job.id);
            self.busy.fetch_sub(1, Ordering::SeqCst);
        }
        .instrument(span)
        .await
    }

    async fn spawn_thread(
        &self,
        job: &JobRecord,
        monitor: &Arc<JobMonitor>,
    ) -> Result<oneshot::Receiver<ThreadResult>, JobError> {
        let input = self.job_input(job).await?;
        let (tx, rx) = oneshot::channel();
        let monitor = monitor.clone();
        let span = tracing::Span::current();
        let threads = self.config.threads_per_job;
        std::thread::Builder::new()
            .name(format!("job-{}", &job.id[..job.id.len().min(8)]))
            .stack_size(16 << 20)
            .spawn(move || {
                let _entered = span.enter();
                let run = || {
                    crate::numerics::threads::with_budget(threads, || {
                        engine::run_job(&input, &monitor)
                    })
                };
                let result = catch_unwind(AssertUnwindSafe(run)).map_err(|payload| {
                    // the message may quote a dependency's source paths: the log keeps
                    // it, the client gets a plain statement
                    tracing::error!(panic = %panic_message(payload), "the engine panicked");
                });
                let _ = tx.send(result);
            })
            .map_err(|e| JobError {
                title: "internal error".into(),
                detail: format!("cannot start a job thread: {e}"),
                fields: Vec::new(),
            })?;
        Ok(rx)
    }

    async fn job_input(&self, job: &JobRecord) -> Result<JobInput, JobError> {
        let internal = |detail: String| JobError {
            title: "internal error".into(),
            detail,
            fields: Vec::new(),
        };
        let kind = JobKind::parse(&job.kind)
            .ok_or_else(|| internal(format!("unknown job kind {:?}", job.kind)))?;
        let reads = kind.input_fields();
        let input = match (&job.dataset_id, &job.input_model_id) {
            (Some(id), None) if reads.contains(&"dataset_id") => StoreInput::Dataset(id.clone()),
            (None, Some(id)) if reads.contains(&"model_id") => StoreInput::Model(id.clone()),
            _ => return Err(internal("the job names no input of its kind".into())),
        };
        let body = match &input {
            StoreInput::Dataset(id) => self.store.get_dataset_body(&job.tenant, id).await,
            StoreInput::Model(id) => self.store.get_model_body(&job.tenant, id).await,
        }
        .map_err(|e| internal(e.to_string()))?;
        let body = body.ok_or_else(|| {
            let (what, id) = match &input {
                StoreInput::Dataset(id) => ("dataset", id),
                StoreInput::Model(id) => ("model", id),
            };
            JobError {
                title: format!("{what} missing"),
                detail: format!("{what} {id} no longer exists"),
                fields: Vec::new(),
            }
        })?;
        Ok(JobInput {
            job_id: job.id.clone(),
            kind,
            input,
            input_body: body,
            request_options: job.request_options.clone(),
            resolved_options: job.resolved_options.clone(),
            memory_limit: self.config.memory_limit_bytes,
            owner: Owner {
                tenant: job.tenant.clone(),
                name: job.owner.clone(),
            },
        })
    }

    /// Renews the lease and relays stop requests until the job's thread returns its result
    /// (None: the thread ended without one).
    async fn supervise(
        &self,
        worker: &str,
        job_id: &str,
        monitor: &JobMonitor,
        mut rx: oneshot::Receiver<ThreadResult>,
    ) -> Option<ThreadResult> {
        let mut ticks = tokio::time::interval(self.heartbeat_interval());
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let shutdown = self.shutdown.subscribe();
        let mut renewed = Instant::now();
        let mut stop_logged = false;
        loop {
            tokio::select! {
                result = &mut rx => return result.ok(),
                _ = ticks.tick() => {}
            }
            if monitor.reason() != StopReason::LeaseLost {
                renewed = self.renew(worker, job_id, monitor, renewed).await;
            }
            if Instant::now() >= monitor.deadline {
                monitor.stop(StopReason::TimeLimit);
            }
            let grace = *shutdown.borrow();
            if grace.is_some_and(|t| Instant::now() >= t) {
                monitor.stop(StopReason::Shutdown);
            }
            if monitor.reason() != StopReason::None && !stop_logged {
                tracing::info!(reason = ?monitor.reason(), "stop requested; waiting for the engine's next checkpoint");
                stop_logged = true;
            }
        }
    }

    /// One lease renewal. A lease that the store took back, or that could not be renewed for
    /// as long as it lasts (another worker may have claimed the job by now), stops the job:
    /// its result will not be written.
    async fn renew(
        &self,
        worker: &str,
        job_id: &str,
        monitor: &JobMonitor,
        renewed: Instant,
    ) -> Instant {
        let beat = self
            .store
            .heartbeat(
                job_id,
                worker,
                monitor.progress(),
                monitor.stage(),
                self.lease_until(),
            )
            .await;
        if let Err(e) = &beat {
            tracing::warn!(error = %e, "lease renewal failed");
        }
        let (renewed, stop) = lease_after(beat, renewed, Instant::now(), self.lease());
        if let Some(reason) = stop {
            if reason == StopReason::LeaseLost {
                tracing::warn!("the lease is no longer ours; stopping the job");
            }
            monitor.stop(reason);
        }
        renewed
    }

    async fn apply(&self, worker: &str, job_id: &str, decision: Decision) {
        let result = match &decision {
            Decision::Finish(outcome) => {
                log_outcome(outcome);
                self.store
                    .finish_job(job_id, worker, outcome, Utc::now())
                    .await
            }
            Decision::Release => {
                tracing::info!("shutdown grace over: lease released");
                self.store.release_job(job_id, worker).await
            }
            Decision::Drop => {
                tracing::warn!("lease lost: result dropped");
                Ok(true)
            }
        };
        match result {
            Ok(true) => {}
            Ok(false) => tracing::warn!("the job was no longer ours to finish"),
            Err(e) => tracing::error!(error = %e, "recording the job's end failed"),
        }
    }
}

struct AliveGuard<'a>(&'a AtomicUsize);

impl Drop for AliveGuard<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

fn log_outcome(outcome: &JobOutcome) {
    match outcome {
        JobOutcome::Succeeded { model, .. } => tracing::info!(model_id = %model.id, "succeeded"),
        JobOutcome::Analysed { result } => {
            tracing::info!(result_bytes = result.len(), "succeeded")
        }
        JobOutcome::Failed(e) => tracing::warn!(title = %e.title, detail = %e.detail, "failed"),
        JobOutcome::Cancelled => tracing::info!("cancelled"),
    }
}

/// After one renewal attempt: when the lease was last known to be ours, and why the job must
/// stop, if it must. A store that cannot be reached for as long as a lease lasts means the
/// lease may have expired and been claimed by another worker: the job stops as if lost.
fn lease_after(
    beat: StoreResult<Heartbeat>,
    renewed: Instant,
    now: Instant,
    lease: Duration,
) -> (Instant, Option<StopReason>) {
    match beat {
        Ok(Heartbeat::Held { cancel_requested }) => {
            (now, cancel_requested.then_some(StopReason::User))
        }
        Ok(Heartbeat::Lost) => (renewed, Some(StopReason::LeaseLost)),
        Err(_) if now.duration_since(renewed) >= lease => (renewed, Some(StopReason::LeaseLost)),
        Err(_) => (renewed, None),
    }
}

/// How a job ends, from what its thread returned and why it was asked to stop (if it was).
fn decide(result: Option<ThreadResult>, reason: StopReason, limit: Duration) -> Decision {
    let time_limit = || {
        Decision::Finish(JobOutcome::Failed(JobError {
            title: "time limit exceeded".into(),
            detail: format!(
                "the job ran longer than jobs.time_limit_seconds ({} s)",
                limit.as_secs_f64()
            ),
            fields: Vec::new(),
        }))
    };
    match (reason, result) {
        // Another worker may own the job now: whatever this one computed is not written.
        (StopReason::LeaseLost, _) => Decision::Drop,
        // A cancel wins over whatever the engine returned: the client no longer wants it.
        (StopReason::User, _) => Decision::Finish(JobOutcome::Cancelled),
        (_, None) => Decision::Finish(JobOutcome::Failed(JobError {
            title: "internal error".into(),
            detail: "the job's thread ended without a result".into(),
            fields: Vec::new(),
        })),
        (_, Some(Err(()))) => Decision::Finish(JobOutcome::Failed(JobError {
            title: "internal error".into(),
            detail: "the engine panicked: a defect of aerorom, not of the request; the \
                     server's log has the details"
                .into(),
            fields: Vec::new(),
        })),
        (StopReason::TimeLimit, Some(Ok(Err(_)))) => time_limit(),
        (StopReason::Shutdown, Some(Ok(Err(_)))) => Decision::Release,
        (_, Some(Ok(Err(e)))) => Decision::Finish(JobOutcome::Failed(e)),
        (_, Some(Ok(Ok(outcome)))) => Decision::Finish(outcome),
    }
}

fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::store::StoreError;

    #[test]
    fn first_stop_reason_wins_and_deadline_stops() {
        let m = JobMonitor::new(Instant::now() + Duration::from_secs(60));
        assert!(!m.should_stop());
        m.stop(StopReason::User);
        m.stop(StopReason::Shutdown);
        assert_eq!(m.reason(), StopReason::User);
        let late = JobMonitor::new(Instant::now());
        assert!(late.should_stop());
        assert_eq!(late.reason(), StopReason::TimeLimit);
    }

    #[test]
    fn a_lease_that_cannot_be_renewed_for_its_length_stops_the_job() {
        let lease = Duration::from_secs(3);
        let t0 = Instant::now();
        let failed = || Err(StoreError::new("connection refused"));
        // a failure inside the lease keeps the job running on the old renewal time
        assert_eq!(
            lease_after(failed(), t0, t0 + Duration::from_secs(2), lease),
            (t0, None)
        );
        // a whole lease without renewal: another worker may own the job now
        assert_eq!(
            lease_after(failed(), t0, t0 + lease, lease),
            (t0, Some(StopReason::LeaseLost))
        );
        let later = t0 + Duration::from_secs(1);
        assert_eq!(
            lease_after(Ok(Heartbeat::Lost), t0, later, lease),
            (t0, Some(StopReason::LeaseLost))
        );
        assert_eq!(
            lease_after(
                Ok(Heartbeat::Held {
                    cancel_requested: true
                }),
                t0,
                later,
                lease
            ),
            (later, Some(StopReason::User))
        );
        // and a lost lease's result is never written, whatever the engine returned
        assert!(matches!(
            decide(
                Some(Ok(Err(JobError {
                    title: "t".into(),
                    detail: "d".into(),
                    fields: Vec::new(),
                }))),
                StopReason::LeaseLost,
                lease
            ),
            Decision::Drop
        ));
    }

    #[test]
    fn a_cancel_wins_over_a_result() {
        let failed = || {
            Some(Ok(Err(JobError {
                title: "t".into(),
                detail: "d".into(),
                fields: Vec::new(),
            })))
        };
        let limit = Duration::from_secs(1);
        assert!(matches!(
            decide(failed(), StopReason::User, limit),
            Decision::Finish(JobOutcome::Cancelled)
        ));
        assert!(matches!(
            decide(failed(), StopReason::Shutdown, limit),
            Decision::Release
        ));
        assert!(matches!(
            decide(Some(Err(())), StopReason::None, limit),
            Decision::Finish(JobOutcome::Failed(_))
        ));
    }
}
