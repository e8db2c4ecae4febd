//! A store's periodic work (freeing expired sessions, recounting live ones), run in
//! the background until the store is dropped.

use std::future::Future;
use std::sync::{Arc, Weak};
use std::time::Duration;

use super::SessionStore;

/// Runs `round` on `store` every `period` (the first at once) until the store is
/// dropped; a round holds the store only while it runs.
pub(crate) fn every<S, F, R>(
    store: &Arc<S>,
    period: Duration,
    round: F,
) -> tokio::task::JoinHandle<()>
where
    S: ?Sized + Send + Sync + 'static,
    F: Fn(Arc<S>) -> R + Send + 'static,
    R: Future<Output = ()> + Send,
{
    let store: Weak<S> = Arc::downgrade(store);
    tokio::spawn(async move {
        let mut ticks = tokio::time::interval(period);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            ticks.tick().await;
            let Some(store) = store.upgrade() else { return };
            round(store).await;
        }
    })
}

/// Runs [`SessionStore::upkeep`] every [`SessionStore::upkeep_period`] until the
/// store is dropped; `None` for a store without upkeep.
pub(crate) fn spawn(store: &Arc<dyn SessionStore>) -> Option<tokio::task::JoinHandle<()>> {
    let period = store.upkeep_period()?;
    Some(every(store, period, |store| async move {
        if let Err(e) = store.upkeep().await {
            tracing::debug!(error = %e, "the session store's upkeep failed");
        }
    }))
}
