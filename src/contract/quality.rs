//! The `quality` block of API.md from the engine's `Quality`.

use serde_json::{json, Value};

use crate::contract::matrix::number;
use crate::numerics::models::quality::Quality;

/// Singular values beyond this many carry no information for choosing an order.
const REPORTED_SINGULAR_VALUES: usize = 200;

pub fn quality_json(q: &Quality) -> Value {
    let mut v = json!({
        "normalized_error": number(q.normalized_error),
        "max_abs_error": number(q.max_abs_error),
        "singular_values": q.singular_values.iter().take(REPORTED_SINGULAR_VALUES).map(|&s| number(s)).collect::<Vec<_>>(),
        "stable": q.stable,
    });
    if !q.per_mach.is_empty() {
        v["per_mach"] = q
            .per_mach
            .iter()
            .map(|t| json!({"mach": t.mach, "normalized_error": number(t.normalized_error)}))
            .collect();
    }
    if !q.warnings.is_empty() {
        v["warnings"] = json!(q.warnings);
    }
    v
}
