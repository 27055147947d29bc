//! RFC 9457 problem documents: the one error shape of the contract.

use serde::Serialize;
use utoipa::ToSchema;

/// A field-level validation error.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FieldError {
    /// Path of the offending field, e.g. `samples[3].re[2][0][1]`.
    pub field: String,
    pub message: String,
}

/// An RFC 9457 problem document (`application/problem+json`).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Problem {
    #[serde(rename = "type")]
    pub kind: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    /// Present for validation errors (422): every error found, with its field path.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Option<Vec<FieldError>>)]
    pub errors: Vec<FieldError>,
    /// Extension members of a storage-quota refusal (RFC 9457 §3.2); none by default.
    /// Boxed: every `Result<_, Problem>` carries it, and most never use it. Its members are
    /// added to this schema as optional properties (`service::openapi::QuotaMembers`): utoipa
    /// would describe an optional flattened struct as an `allOf` with `null`.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    #[schema(ignore)]
    pub quota: Option<Box<QuotaUsage>>,
}

/// Storage quota refusals (413): the tenant's quota and usage, in bytes.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct QuotaUsage {
    /// The tenant's quota in bytes (auth.storage_quota_bytes).
    pub quota_bytes: u64,
    /// The bytes the tenant stores now.
    pub used_bytes: u64,
    /// The bytes the request would add (0 for a job).
    pub request_bytes: u64,
}

impl Problem {
    pub fn new(status: u16, title: &str, detail: impl Into<String>) -> Self {
        Problem {
            kind: "about:blank".to_string(),
            title: title.to_string(),
            status,
            detail: detail.into(),
            errors: Vec::new(),
            quota: None,
        }
    }

    pub fn bad_request(detail: impl Into<String>) -> Self {
        Problem::new(400, "malformed request", detail)
    }

    pub fn not_found(detail: impl Into<String>) -> Self {
        Problem::new(404, "not found", detail)
    }

    pub fn conflict(detail: impl Into<String>) -> Self {
        Problem::new(409, "conflict", detail)
    }

    /// 422 with the field errors that made the request invalid.
    pub fn unprocessable(detail: impl Into<String>, errors: Vec<FieldError>) -> Self {
        let mut problem = Problem::new(422, "validation failed", detail);
        problem.errors = errors;
        problem
    }

    /// 422 for a single field.
    pub fn invalid_field(field: impl Into<String>, message: impl Into<String>) -> Self {
        let error = FieldError {
            field: field.into(),
            message: message.into(),
        };
        Problem::unprocessable(format!("{}: {}", error.field, error.message), vec![error])
    }

    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_else(|_| serde_json::json!({"status": self.status}))
    }
}

/// Collects every problem of a request before answering, so a client fixes them in one round.
#[derive(Default)]
pub struct Errors {
    list: Vec<FieldError>,
    overflow: usize,
}

/// Enough to locate every kind of mistake without a megabyte of error text.
const MAX_REPORTED: usize = 100;

impl Errors {
    pub fn push(&mut self, field: impl Into<String>, message: impl Into<String>) {
        if self.list.len() < MAX_REPORTED {
            self.list.push(FieldError {
                field: field.into(),
                message: message.into(),
            });
        } else {
            self.overflow += 1;
        }
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    pub fn into_result(self, what: &str) -> Result<(), Problem> {
        if self.list.is_empty() {
            return Ok(());
        }
        Err(self.into_problem(what))
    }

    /// The 422 listing every error recorded (at least one).
    pub fn into_problem(self, what: &str) -> Problem {
        let count = self.list.len() + self.overflow;
        let mut detail = format!("{what} has {count} invalid field(s)");
        if self.overflow > 0 {
            detail.push_str(&format!("; the first {MAX_REPORTED} are listed"));
        }
        Problem::unprocessable(detail, self.list)
    }

    /// The errors as (field, message) pairs, to be pushed into another collection.
    pub fn into_list(self) -> Vec<(String, String)> {
        self.list
            .into_iter()
            .map(|e| (e.field, e.message))
            .collect()
    }
}
