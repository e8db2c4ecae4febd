//! The request timeout of the requests that change a session (create, observe,
//! delete): either the change commits and the answer says so, or the answer is the
//! timeout's 503 and nothing commits, never both.
//!
//! The change runs in a task of its own, which the timeout does not cancel, and
//! claims a [`CommitGate`] right before the change becomes visible. At the
//! request's [`Deadline`] the handler closes the gate unless the change has claimed
//! it: then the answer is 503 and the change can no longer commit; once claimed, the
//! handler waits for the change and answers its result, however late.
//!
//! The router's own timeout (`TimeoutLayer`) is a backstop after the deadline, by
//! [`AppState::commit_grace`](super::AppState::commit_grace), for requests that are
//! slow to send their body and for the other routes.

use std::future::Future;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{FromRequestParts, Request};
use axum::http::request::Parts;
use axum::middleware::Next;
use axum::response::Response;
use tokio::time::Instant;

use super::error::ApiError;

/// When the request's time is up: its start plus the request timeout.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Deadline {
    pub at: Instant,
    /// The request timeout, for the answer's message.
    pub limit: Duration,
}

impl Deadline {
    /// The timeout's error.
    pub(crate) fn error(&self) -> ApiError {
        ApiError::Timeout { limit: self.limit }
    }
}

/// Middleware: stamps each request with its [`Deadline`].
pub(crate) async fn stamp(limit: Duration, mut req: Request, next: Next) -> Response {
    req.extensions_mut().insert(Deadline {
        at: Instant::now() + limit,
        limit,
    });
    next.run(req).await
}

impl<S: Send + Sync> FromRequestParts<S> for Deadline {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        parts
            .extensions
            .get::<Self>()
            .copied()
            .ok_or_else(|| ApiError::Internal("the request has no deadline".into()))
    }
}

const OPEN: u8 = 0;
const COMMITTING: u8 = 1;
const TIMED_OUT: u8 = 2;

/// Who decides a request's outcome: its change (committing) or its timeout.
#[derive(Debug, Default)]
pub(crate) struct CommitGate(AtomicU8);

impl CommitGate {
    /// Claims the right to commit; `false` once the request has been answered 503.
    /// A change calls it right before it becomes visible, and changes nothing when
    /// it gives `false`. Claiming again (a retried compare-and-set) gives `true`.
    pub(crate) fn try_commit(&self) -> bool {
        match self
            .0
            .compare_exchange(OPEN, COMMITTING, Ordering::AcqRel, Ordering::Acquire)
        {
            Ok(_) => true,
            Err(state) => state == COMMITTING,
        }
    }

    /// Closes the gate unless the change has claimed it; whether it is closed.
    fn time_out(&self) -> bool {
        match self
            .0
            .compare_exchange(OPEN, TIMED_OUT, Ordering::AcqRel, Ordering::Acquire)
        {
            Ok(_) => true,
            Err(state) => state == TIMED_OUT,
        }
    }
}

/// Runs `change` (see the module's documentation: it claims the gate right before
/// its change becomes visible) in a task of its own and answers its result, or the
/// timeout's 503 when `deadline` passes before the change has claimed the gate.
pub(crate) async fn commit_by<T, F>(
    deadline: Deadline,
    change: impl FnOnce(Arc<CommitGate>) -> F,
) -> Result<T, ApiError>
where
    F: Future<Output = Result<T, ApiError>> + Send + 'static,
    T: Send + 'static,
{
    let gate = Arc::new(CommitGate::default());
    let mut task = tokio::spawn(change(Arc::clone(&gate)));
    let joined = tokio::select! {
        joined = &mut task => joined,
        () = tokio::time::sleep_until(deadline.at) => {
            if gate.time_out() {
                // It can no longer commit; whatever it still computes is wasted.
                task.abort();
                return Err(deadline.error());
            }
            task.await
        }
    };
    joined.map_err(|e| ApiError::Internal(format!("the request's task failed: {e}")))?
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gate_is_claimed_or_closed_once() {
        let gate = CommitGate::default();
        assert!(gate.try_commit());
        assert!(gate.try_commit());
        assert!(!gate.time_out());
        let gate = CommitGate::default();
        assert!(gate.time_out());
        assert!(!gate.try_commit());
    }
}
