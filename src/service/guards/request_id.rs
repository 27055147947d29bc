//! An incoming `x-request-id` is kept only when it is short and of safe characters; any
//! other (markup, control characters, a kilobyte of text) is replaced by a fresh UUID, so
//! what a client sends never reaches the logs or the response verbatim.

use axum::extract::Request;
use axum::middleware::Next;
use axum::response::Response;

use crate::service::app::REQUEST_ID;

/// Longest request id kept.
pub const MAX_LEN: usize = 128;

pub fn is_safe(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= MAX_LEN
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b':'))
}

/// Drops an unsafe id; the request-id layer after this one then assigns a UUID.
pub async fn sanitize(mut request: Request, next: Next) -> Response {
    let unsafe_id = request.headers().get_all(REQUEST_ID).iter().count() > 1
        || request
            .headers()
            .get(REQUEST_ID)
            .is_some_and(|v| !v.to_str().is_ok_and(is_safe));
    if unsafe_id {
        request.headers_mut().remove(REQUEST_ID);
    }
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::is_safe;

    #[test]
    fn safe_ids() {
        assert!(is_safe("ci-run-42"));
        assert!(is_safe("0f8c1a2e-7d1b-4a55-9a51-7b1fb1a8a001"));
        assert!(is_safe("trace:abc.def_1"));
        assert!(!is_safe("<script>alert(1)</script>"));
        assert!(!is_safe("a b"));
        assert!(!is_safe("line\nbreak"));
        assert!(!is_safe(""));
        assert!(!is_safe(&"x".repeat(129)));
    }
}
