//! Times on the wire: RFC 3339 in UTC with millisecond precision
//! (`2026-12-17T12:00:00.000Z`), formatted by `chrono` rather than by hand.

use std::time::SystemTime;

use chrono::{DateTime, SecondsFormat, Utc};

/// `t` as RFC 3339 UTC, ms precision.
pub(crate) fn rfc3339(t: SystemTime) -> String {
    DateTime::<Utc>::from(t).to_rfc3339_opts(SecondsFormat::Millis, true)
}
