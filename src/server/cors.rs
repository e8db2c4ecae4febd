//! Cross-origin requests from browsers: off unless `--cors-origins` names the
//! origins allowed (or `*`, any). tower-http's `CorsLayer` answers the `OPTIONS`
//! preflight itself, before the API-key check (a preflight carries no credentials),
//! and adds the `Access-Control-*` headers to every answer to an allowed origin.

use std::time::Duration;

use axum::http::{header, HeaderValue, Method};
use tower_http::cors::{AllowOrigin, CorsLayer};

use super::request_id;

/// How long a browser may cache a preflight's answer.
pub(crate) const MAX_AGE: Duration = Duration::from_secs(600);

/// The layer for `origins` (`None`: CORS off, the default).
pub(crate) fn layer(origins: &[String]) -> Option<CorsLayer> {
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(
            origins
                .iter()
                .map(|o| HeaderValue::from_str(o).expect("checked by parse_origin")),
        )
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::DELETE])
            .allow_headers([
                header::AUTHORIZATION,
                header::CONTENT_TYPE,
                request_id::HEADER,
                header::HeaderName::from_static("last-event-id"),
            ])
            .expose_headers([request_id::HEADER, header::LOCATION, header::RETRY_AFTER])
            .max_age(MAX_AGE),
    )
}

/// One origin of `--cors-origins`: `*`, or `http(s)://host[:port]` exactly as a
/// browser sends it in `Origin` (no path, no trailing slash).
pub fn parse_origin(text: &str) -> Result<String, String> {
    let text = text.trim();
    if text == "*" {
        return Ok(text.into());
    }
    let rest = text
        .strip_prefix("https://")
        .or_else(|| text.strip_prefix("http://"))
        .ok_or_else(|| format!("{text:?} is not `*` or an http(s)://host[:port] origin"))?;
    let valid = !rest.is_empty()
        && rest
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'-' | b':' | b'[' | b']'));
    if valid {
        Ok(text.into())
    } else {
        Err(format!(
            "{text:?} is not an origin: http(s)://host[:port], no path or trailing slash"
        ))
    }
}
