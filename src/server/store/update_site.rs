//! Where an update of a record runs, for every store: on the async worker when it
//! is cheap, else on tokio's blocking pool, so that a large batch (CPU work) never
//! stalls the reactor.

use super::error::StoreError;
use super::record::Record;

/// Most likelihood terms per observation ([`Record::work_per_observation`]) of an
/// update run on the async worker itself: a few µs, ≤ 20 ms for the largest batch.
/// Handing such an update to the blocking pool costs more than the update.
/// |Φ| = 30 with |U^H| = 25 is 750.
pub(crate) const INLINE_WORK: usize = 4096;

/// Where an update runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum UpdateSite {
    /// On the async worker: at most [`INLINE_WORK`] terms per observation.
    Inline,
    /// On tokio's blocking pool.
    BlockingPool,
}

impl UpdateSite {
    /// Where an update of `record` runs.
    pub(crate) fn of(record: &Record) -> Self {
        if record.updates_inline() {
            Self::Inline
        } else {
            Self::BlockingPool
        }
    }

    /// Runs `update` here; a panic on the blocking pool is a backend failure.
    pub(crate) async fn run<T: Send + 'static>(
        self,
        update: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, StoreError> {
        match self {
            Self::Inline => Ok(update()),
            Self::BlockingPool => tokio::task::spawn_blocking(update)
                .await
                .map_err(|e| StoreError::Backend(format!("session update panicked: {e}"))),
        }
    }
}

impl Record {
    /// Whether an update of this session is cheap enough to run on the async worker
    /// itself (see [`INLINE_WORK`]).
    pub fn updates_inline(&self) -> bool {
        self.work_per_observation() <= INLINE_WORK
    }
}
