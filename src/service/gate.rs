//! Bounds how many large request bodies are parsed at once: parsing holds the samples (and,
//! while they are checked, the text), so memory follows this bound, not the number of clients.

use std::sync::Arc;

use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use crate::config::LimitsConfig;
use crate::service::error::{ApiError, ApiResult};

pub struct ParseGate {
    large_body_bytes: usize,
    permits: Arc<Semaphore>,
}

impl ParseGate {
    pub fn new(limits: &LimitsConfig) -> ParseGate {
        ParseGate {
            large_body_bytes: limits.large_body_bytes,
            permits: Arc::new(Semaphore::new(limits.large_bodies_at_once)),
        }
    }

    /// Waits for a turn when the body is large; small bodies never wait.
    pub async fn acquire_for(&self, body_bytes: usize) -> ApiResult<Option<OwnedSemaphorePermit>> {
        if body_bytes < self.large_body_bytes {
            return Ok(None);
        }
        let permit = self
            .permits
            .clone()
            .acquire_owned()
            .await
            .map_err(|_| ApiError::internal("the service is shutting down".to_string()))?;
        Ok(Some(permit))
    }
}
