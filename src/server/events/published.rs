//! [`Published`]: what publishing an event hands back, to wait on until the event
//! has its number.
//!
//! With the Redis fan-out an event is numbered by a relay task, after the route
//! has committed. A route waits for that before it answers, so that an event of an
//! answered request is numbered before any request sent after the answer — on any
//! replica — and a stream shows the session's changes in the order its clients
//! caused them. The wait is bounded by the request's deadline and the Redis call
//! timeout: it can delay an answer, never turn an applied change into a 503.

use std::time::Duration;

use tokio::sync::oneshot;
use tokio::time::Instant;

/// An event handed to the publisher (see the module documentation).
#[must_use = "a route waits for its events to be numbered before it answers"]
pub struct Published(Option<(oneshot::Receiver<()>, Duration)>);

impl Published {
    /// Nothing to wait for: the event was delivered in this process, or dropped.
    pub const fn done() -> Self {
        Self(None)
    }

    /// Sent through Redis: numbered when `numbered` fires, within `cap` unless lost.
    pub(super) const fn pending(numbered: oneshot::Receiver<()>, cap: Duration) -> Self {
        Self(Some((numbered, cap)))
    }

    /// Waits until the event is numbered, the `cap`, or `deadline` (a request
    /// already past its deadline does not wait).
    pub async fn numbered_by(self, deadline: Instant) {
        if let Some((numbered, cap)) = self.0 {
            let until = deadline.min(Instant::now() + cap);
            let _ = tokio::time::timeout_at(until, numbered).await;
        }
    }
}
