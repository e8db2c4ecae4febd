//! One open stream as Server-Sent Events: a [`Subscription`]'s events, `lagged`
//! for what it missed, `end` when the session is gone (deleted, or found expired
//! by the periodic check), and nothing more once the server stops.
//!
//! A reader that does not read holds little: the stream takes its next event only
//! once the connection has written what it was given ([`WriteProgress`]), so at
//! most one write's worth ([`WRITE_BURST`], or one larger event) waits in the
//! process, and the socket's send buffer is small. A stream whose socket accepts
//! nothing for `--event-stall-secs` while an event waits is closed.

use std::sync::Arc;

use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use futures_util::Stream;
use tokio::time::{Instant, Interval};

use super::hub::{Hub, Out, Subscription};
use super::settings::{KEEP_ALIVE, WRITE_BURST};
use crate::server::store::{SessionId, SessionStore};
use crate::server::write_progress::WriteProgress;
use crate::wire::{EndReason, LaggedEvent};

/// What a stream needs besides its subscription.
pub(crate) struct Watch {
    pub id: SessionId,
    pub hub: Arc<Hub>,
    pub store: Arc<dyn SessionStore>,
    pub stopping: tokio::sync::watch::Receiver<bool>,
    /// The connection's writes; `None` off a real connection (in-process tests).
    pub progress: Option<Arc<WriteProgress>>,
}

/// Where a stream stands between two events.
struct State {
    sub: Subscription,
    watch: Watch,
    /// The expiry check's clock, started at the first poll.
    ticks: Option<Interval>,
    /// When the stream last gave an event.
    wrote: Option<Instant>,
    /// Bytes given since the connection last flushed, and that flush's count.
    unflushed: usize,
    seen_flushes: u64,
    /// Closed for a stalled reader: nothing follows.
    closed: bool,
}

/// What waiting for the connection's flush came to.
enum Wait {
    Flushed,
    Stalled,
    Stopping,
}

/// The SSE response of `subscription`, with keep-alive comments.
pub(crate) fn sse(
    subscription: Subscription,
    watch: Watch,
) -> Sse<impl Stream<Item = Result<SseEvent, std::io::Error>>> {
    let state = State {
        sub: subscription,
        watch,
        ticks: None,
        wrote: None,
        unflushed: 0,
        seen_flushes: 0,
        closed: false,
    };
    let stream = futures_util::stream::unfold(state, |mut s| async move {
        if s.closed {
            return None;
        }
        let mut ticks = s.ticks.take().unwrap_or_else(|| {
            // How often to check that the session has not expired.
            let every = s.watch.hub.expiry_check();
            let mut t = tokio::time::interval_at(Instant::now() + every, every);
            t.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            t
        });
        loop {
            if let Some(progress) = s.watch.progress.clone() {
                let flushes = progress.flushes();
                if flushes != s.seen_flushes {
                    s.seen_flushes = flushes;
                    s.unflushed = 0;
                }
                if s.unflushed >= WRITE_BURST {
                    match flushed(&progress, &mut s).await {
                        Wait::Flushed => continue,
                        Wait::Stopping => return None,
                        Wait::Stalled => {
                            tracing::debug!(session = %s.watch.id, "closing a stalled stream");
                            s.closed = true;
                            let stalled = std::io::Error::new(
                                std::io::ErrorKind::TimedOut,
                                "the reader took nothing for --event-stall-secs",
                            );
                            return Some((Err(stalled), s));
                        }
                    }
                }
            }
            if let Some(out) = s.sub.try_next() {
                s.wrote = Some(Instant::now());
                s.unflushed += match &out {
                    Out::Event(e) => e.data.len(),
                    Out::Lagged(_) => 1,
                };
                s.ticks = Some(ticks);
                return Some((Ok(to_sse(&out)), s));
            }
            if s.sub.finished() {
                return None;
            }
            tokio::select! {
                () = s.sub.changed() => {
                    // At most one write per `coalesce`: an event that comes
                    // sooner after the last write waits for the window's end,
                    // with those that follow it, and hyper writes ready frames
                    // as one `writev` (one write and one wake-up for them all,
                    // on both sides). A stream written less often has no wait.
                    if let Some(until) = s.wrote.map(|t| t + s.watch.hub.coalesce()) {
                        if Instant::now() < until {
                            tokio::select! {
                                () = tokio::time::sleep_until(until) => {}
                                () = stopped(&mut s.watch.stopping) => return None,
                            }
                        }
                    }
                }
                _ = ticks.tick() => {
                    // Not `get`: that would renew the session it watches.
                    if let Ok(false) = s.watch.store.exists(s.watch.id).await {
                        s.watch.hub.end_here(s.watch.id, EndReason::Expired);
                    }
                }
                () = stopped(&mut s.watch.stopping) => return None,
            }
        }
    });
    Sse::new(stream).keep_alive(KeepAlive::new().interval(KEEP_ALIVE))
}

/// Waits until the connection has written what it was given; `Stalled` if its
/// socket accepted no byte for `--event-stall-secs` meanwhile.
async fn flushed(progress: &WriteProgress, s: &mut State) -> Wait {
    let stall = s.watch.hub.stall();
    loop {
        let before = progress.written();
        tokio::select! {
            () = progress.flushed_since(s.seen_flushes) => return Wait::Flushed,
            () = tokio::time::sleep(stall) => {
                if progress.written() == before {
                    return Wait::Stalled;
                }
            }
            () = stopped(&mut s.watch.stopping) => return Wait::Stopping,
        }
    }
}

/// Completes once the server stops (at once if it has).
async fn stopped(stopping: &mut tokio::sync::watch::Receiver<bool>) {
    let _ = stopping.wait_for(|stopping| *stopping).await;
}

fn to_sse(out: &Out) -> SseEvent {
    match out {
        Out::Event(e) => SseEvent::default()
            .id(e.seq.to_string())
            .event(e.kind.name())
            .data(&*e.data),
        Out::Lagged(skipped) => SseEvent::default()
            .event("lagged")
            .data(serde_json::to_string(&LaggedEvent { skipped: *skipped }).unwrap_or_default()),
    }
}
