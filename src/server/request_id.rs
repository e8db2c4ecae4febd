//! `x-request-id`: each request's id, taken from the client when it is sane, else a
//! fresh UUID v4; echoed on every answer (errors included) and carried by the
//! request's tracing span, so that every log line of the request names it.
//!
//! One small middleware rather than tower-http's `SetRequestId`/`PropagateRequestId`
//! pair: those keep whatever value a client sends, and an id that goes into every
//! log line must first be bounded and checked.

use axum::extract::Request;
use axum::http::{HeaderName, HeaderValue};
use axum::middleware::Next;
use axum::response::Response;

/// The header.
pub(crate) const HEADER: HeaderName = HeaderName::from_static("x-request-id");

/// Longest client-chosen id kept, bytes; a longer one is replaced.
pub(crate) const MAX_LEN: usize = 128;

/// Middleware: gives the request its id (see the module documentation) and puts it
/// on the answer.
pub(crate) async fn assign(mut req: Request, next: Next) -> Response {
    let id = req
        .headers()
        .get(&HEADER)
        .filter(|v| is_acceptable(v))
        .cloned()
        .unwrap_or_else(fresh);
    req.headers_mut().insert(HEADER, id.clone());
    let mut response = next.run(req).await;
    response.headers_mut().insert(HEADER, id);
    response
}

/// The request's id, as [`assign`] set it ("-" outside it).
pub(crate) fn of(req: &Request) -> &str {
    req.headers()
        .get(&HEADER)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
}

/// 1 to [`MAX_LEN`] visible ASCII characters (no space, no control character): safe
/// in a log line and a header.
fn is_acceptable(value: &HeaderValue) -> bool {
    let bytes = value.as_bytes();
    !bytes.is_empty() && bytes.len() <= MAX_LEN && bytes.iter().all(|b| b.is_ascii_graphic())
}

fn fresh() -> HeaderValue {
    let mut buffer = uuid::Uuid::encode_buffer();
    let id = uuid::Uuid::new_v4().hyphenated().encode_lower(&mut buffer);
    HeaderValue::from_str(id).expect("a UUID is a valid header value")
}
