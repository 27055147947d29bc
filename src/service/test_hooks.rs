//! Fault-injection hooks for the service's own tests, compiled into debug builds (which
//! `cargo test` makes) and, for tests of a release build, with the `test-hooks` feature: the
//! release binary users run has none of them. They act only when their variable is set.
//!
//! - `AEROROM_TEST_CHECKPOINT_DELAY_MS`: every progress report of a job sleeps this long, so
//!   a small job runs long enough to be cancelled, timed out or interrupted — and it stops at
//!   the engine's own next checkpoint, as a real long job would.
//! - `AEROROM_TEST_PANIC_DATASET_NAME`: a job on a dataset of this name panics.
//! - `AEROROM_TEST_COMPUTE_DELAY_MS`: every task of the compute pool sleeps this long on its
//!   thread first, so that a cheap request is as slow as a heavy one (timeouts, single flight).

#[cfg(any(debug_assertions, feature = "test-hooks"))]
use std::time::Duration;

#[derive(Debug, Clone, Default)]
pub struct TestHooks {
    #[cfg(any(debug_assertions, feature = "test-hooks"))]
    checkpoint_delay: Option<Duration>,
    #[cfg(any(debug_assertions, feature = "test-hooks"))]
    panic_dataset: Option<String>,
    #[cfg(any(debug_assertions, feature = "test-hooks"))]
    compute_delay: Option<Duration>,
}

impl TestHooks {
    #[cfg(any(debug_assertions, feature = "test-hooks"))]
    pub fn from_env() -> TestHooks {
        let millis = |name: &str| {
            std::env::var(name)
                .ok()
                .and_then(|v| v.parse::<u64>().ok())
                .map(Duration::from_millis)
        };
        TestHooks {
            checkpoint_delay: millis("AEROROM_TEST_CHECKPOINT_DELAY_MS"),
            panic_dataset: std::env::var("AEROROM_TEST_PANIC_DATASET_NAME").ok(),
            compute_delay: millis("AEROROM_TEST_COMPUTE_DELAY_MS"),
        }
    }

    #[cfg(not(any(debug_assertions, feature = "test-hooks")))]
    pub fn from_env() -> TestHooks {
        TestHooks::default()
    }

    /// Called at every progress report of a job.
    pub fn at_checkpoint(&self) {
        #[cfg(any(debug_assertions, feature = "test-hooks"))]
        if let Some(delay) = self.checkpoint_delay {
            std::thread::sleep(delay);
        }
    }

    /// Called on the compute pool's thread before each task.
    pub fn before_compute(&self) {
        #[cfg(any(debug_assertions, feature = "test-hooks"))]
        if let Some(delay) = self.compute_delay {
            std::thread::sleep(delay);
        }
    }

    /// Called with the job's input before it runs.
    pub fn before_job(&self, _input_body: &str) {
        #[cfg(any(debug_assertions, feature = "test-hooks"))]
        if let Some(name) = &self.panic_dataset {
            let named = serde_json::from_str::<serde_json::Value>(_input_body)
                .ok()
                .is_some_and(|v| v["name"].as_str() == Some(name.as_str()));
            if named {
                panic!("AEROROM_TEST_PANIC_DATASET_NAME matched dataset {name:?}");
            }
        }
    }
}
