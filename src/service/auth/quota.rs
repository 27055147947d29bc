//! The per-tenant storage quota (`auth.storage_quota_bytes`): datasets as posted plus models
//! as stored. It is checked before a write against the store's sum, so concurrent uploads of
//! one tenant may overshoot it by what they add at the same moment (no lock spans the check
//! and the insert; the overshoot is bounded by server.body_limit_bytes per concurrent upload).

use axum::http::StatusCode;

use crate::contract::problem::QuotaUsage;
use crate::service::app::AppState;
use crate::service::error::{ApiError, ApiResult};

/// Refuses `adding` more bytes (0: a job, which adds a model) when the tenant would exceed
/// its quota, with a 413 whose problem document has `quota_bytes` and `used_bytes`.
pub async fn check(state: &AppState, tenant: &str, adding: u64) -> ApiResult<()> {
    let quota = state.config.auth.storage_quota_bytes;
    if quota == 0 {
        return Ok(());
    }
    let used = state.store.storage_used(tenant).await?;
    let over = if adding == 0 {
        used >= quota
    } else {
        used.saturating_add(adding) > quota
    };
    if !over {
        return Ok(());
    }
    let mut e = ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        format!(
            "tenant {tenant:?} stores {used} of its {quota} bytes (auth.storage_quota_bytes); \
             this request would add {adding}: delete datasets or models first"
        ),
    );
    e.problem.title = "storage quota exceeded".into();
    e.problem.quota = Some(Box::new(QuotaUsage {
        quota_bytes: quota,
        used_bytes: used,
        request_bytes: adding,
    }));
    Err(e)
}
