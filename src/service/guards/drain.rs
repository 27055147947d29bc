//! Early answers that every client can read (issue 23): a request refused before its body is
//! read (401, 403, 429, 413, a 404 on a POST…) has its body read and discarded before the
//! answer goes out, up to the body limit and within the body timeout, then the connection
//! closes. Otherwise the answer is sent while the client is still writing, the socket closes
//! with unread data and the client — Python's urllib, any client that writes its whole body
//! before reading — sees a reset or a broken pipe instead of the problem document.
//!
//! The handlers get a proxy of the body that reads through a shared slot; whatever they leave
//! unread is still in the slot when their response comes back.

use std::pin::Pin;
use std::sync::{Arc, Mutex, PoisonError};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::extract::Request;
use axum::http::{header, HeaderValue};
use axum::response::Response;
use http_body::{Frame, SizeHint};
use http_body_util::BodyExt;

type Slot = Arc<Mutex<Option<Body>>>;

/// The request body as the handlers see it: every read goes to the body in the slot.
struct Proxy(Slot);

impl http_body::Body for Proxy {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        let mut slot = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        match slot.as_mut() {
            Some(body) => Pin::new(body).poll_frame(cx),
            None => Poll::Ready(None),
        }
    }

    fn is_end_stream(&self) -> bool {
        let slot = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        slot.as_ref().is_none_or(http_body::Body::is_end_stream)
    }

    fn size_hint(&self) -> SizeHint {
        let slot = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        slot.as_ref()
            .map_or_else(|| SizeHint::with_exact(0), http_body::Body::size_hint)
    }
}

/// Splits the request's body into the proxy the handlers read and the slot it reads from.
pub fn tap(request: Request) -> (Request, Slot) {
    let (parts, body) = request.into_parts();
    let slot: Slot = Arc::new(Mutex::new(Some(body)));
    let proxy = Body::new(Proxy(slot.clone()));
    (Request::from_parts(parts, proxy), slot)
}

/// Reads and drops what the handlers left of the body, at most `limit` bytes within `timeout`;
/// when it could not read it all, the answer closes the connection.
pub async fn drain_rest(
    slot: Slot,
    mut response: Response,
    limit: usize,
    timeout: Duration,
) -> Response {
    let rest = slot.lock().unwrap_or_else(PoisonError::into_inner).take();
    let Some(mut body) = rest else {
        return response;
    };
    if http_body::Body::is_end_stream(&body) {
        return response;
    }
    let drained = tokio::time::timeout(timeout, async {
        let mut read = 0usize;
        while let Some(frame) = body.frame().await {
            let Ok(frame) = frame else { return false };
            read += frame.data_ref().map_or(0, Bytes::len);
            if read > limit {
                return false;
            }
        }
        true
    })
    .await
    .unwrap_or(false);
    if !drained {
        response
            .headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
    }
    response
}
