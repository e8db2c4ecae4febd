//! One open stream as Server-Sent Events: a [`Subscription`]'s events, `lagged`
//! for what it missed, `end` when the session is gone (deleted, or found expired
//! by the periodic check), and nothing more once the server stops.

use std::convert::Infallible;
use std::sync::Arc;

use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use futures_util::Stream;

use super::hub::{Hub, Out, Subscription};
use super::settings::KEEP_ALIVE;
use crate::server::store::{SessionId, SessionStore};
use crate::wire::{EndReason, LaggedEvent};

/// What a stream needs besides its subscription.
pub(crate) struct Watch {
    pub id: SessionId,
    pub hub: Arc<Hub>,
    pub store: Arc<dyn SessionStore>,
    pub stopping: tokio::sync::watch::Receiver<bool>,
}

/// The SSE response of `subscription`, with keep-alive comments.
pub(crate) fn sse(
    subscription: Subscription,
    watch: Watch,
) -> Sse<impl Stream<Item = Result<SseEvent, Infallible>>> {
    let stream = futures_util::stream::unfold(
        (subscription, watch, None::<tokio::time::Interval>, None),
        |(mut sub, mut watch, ticks, wrote)| async move {
            let mut ticks = ticks.unwrap_or_else(|| {
                // How often to check that the session has not expired.
                let every = watch.hub.expiry_check();
                let mut t = tokio::time::interval_at(tokio::time::Instant::now() + every, every);
                t.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
                t
            });
            loop {
                if let Some(out) = sub.try_next() {
                    let now = Some(tokio::time::Instant::now());
                    return Some((Ok(to_sse(&out)), (sub, watch, Some(ticks), now)));
                }
                if sub.finished() {
                    return None;
                }
                tokio::select! {
                    () = sub.changed() => {
                        // At most one write per `coalesce`: an event that comes
                        // sooner after the last write waits for the window's end,
                        // with those that follow it, and hyper writes ready frames
                        // as one `writev` (one write and one wake-up for them all,
                        // on both sides). A stream written less often has no wait.
                        if let Some(until) = wrote.map(|t| t + watch.hub.coalesce()) {
                            if tokio::time::Instant::now() < until {
                                tokio::select! {
                                    () = tokio::time::sleep_until(until) => {}
                                    () = stopped(&mut watch.stopping) => return None,
                                }
                            }
                        }
                    }
                    _ = ticks.tick() => {
                        // Not `get`: that would renew the session it watches.
                        if let Ok(false) = watch.store.exists(watch.id).await {
                            watch.hub.end_here(watch.id, EndReason::Expired);
                        }
                    }
                    () = stopped(&mut watch.stopping) => return None,
                }
            }
        },
    );
    Sse::new(stream).keep_alive(KeepAlive::new().interval(KEEP_ALIVE))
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
