//! The bounded pool on which requests compute (issue 12, item 5): instances of models,
//! evaluations, state-space bodies, plots, large JSON bodies.
//!
//! tokio's blocking pool itself is unbounded (512 threads), so a burst of heavy requests would
//! take every core from the job workers and from the threads that answer cheap requests. Work
//! here first takes one of `compute.threads` permits; the others wait, and a request that
//! waits past `server.request_timeout_seconds` is answered 503 by the timeout layer.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use tokio::sync::Semaphore;

use crate::service::error::{ApiError, ApiResult};
use crate::service::test_hooks::TestHooks;

pub struct ComputePool {
    permits: Arc<Semaphore>,
    threads: usize,
    /// tasks waiting for a permit or running
    pending: AtomicU64,
    hooks: TestHooks,
}

impl ComputePool {
    pub fn new(threads: usize) -> ComputePool {
        let threads = threads.max(1);
        ComputePool {
            permits: Arc::new(Semaphore::new(threads)),
            threads,
            pending: AtomicU64::new(0),
            hooks: TestHooks::from_env(),
        }
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Tasks waiting for a thread or running on one.
    pub fn pending(&self) -> u64 {
        self.pending.load(Ordering::Relaxed)
    }

    /// Threads running a computation: the permits taken, which a computation holds until it
    /// ends even when its request was given up.
    pub fn running(&self) -> usize {
        self.threads
            .saturating_sub(self.permits.available_permits())
    }

    /// Runs `work` on a blocking thread once a permit is free. The permit moves into the
    /// thread, so a request given up (timed out, client gone) still holds it until its work
    /// ends: the bound counts running computations, not waiting requests.
    pub async fn run<T: Send + 'static>(
        &self,
        work: impl FnOnce() -> ApiResult<T> + Send + 'static,
    ) -> ApiResult<T> {
        let _pending = PendingGuard::enter(&self.pending);
        let permit = self
            .permits
            .clone()
            .acquire_owned()
            .await
            .map_err(|_| ApiError::internal("the service is shutting down"))?;
        let hooks = self.hooks.clone();
        tokio::task::spawn_blocking(move || {
            let _permit = permit;
            hooks.before_compute();
            work()
        })
        .await
        .map_err(|e| ApiError::internal(format!("the request's computation failed: {e}")))?
    }
}

struct PendingGuard<'a>(&'a AtomicU64);

impl<'a> PendingGuard<'a> {
    fn enter(counter: &'a AtomicU64) -> PendingGuard<'a> {
        counter.fetch_add(1, Ordering::Relaxed);
        PendingGuard(counter)
    }
}

impl Drop for PendingGuard<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::time::Duration;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn no_more_than_the_pool_size_run_at_once() {
        let pool = Arc::new(ComputePool::new(3));
        let running = Arc::new(AtomicUsize::new(0));
        let peak = Arc::new(AtomicUsize::new(0));
        let tasks: Vec<_> = (0..12)
            .map(|_| {
                let (pool, running, peak) = (pool.clone(), running.clone(), peak.clone());
                tokio::spawn(async move {
                    pool.run(move || {
                        let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                        peak.fetch_max(now, Ordering::SeqCst);
                        std::thread::sleep(Duration::from_millis(20));
                        running.fetch_sub(1, Ordering::SeqCst);
                        Ok(())
                    })
                    .await
                })
            })
            .collect();
        for t in tasks {
            t.await.unwrap().unwrap();
        }
        assert_eq!(peak.load(Ordering::SeqCst), 3);
        assert_eq!(pool.pending(), 0);
    }
}
