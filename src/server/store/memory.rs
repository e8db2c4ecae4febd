//! The default, in-process [`SessionStore`].

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use parking_lot::RwLock;

use super::record::{from_unix_ms, unix_ms};
use super::{
    upkeep, ListPage, Listing, Record, SessionId, SessionStore, SessionSummary, StoreError,
    StoreFuture, Update, UpdateSite,
};
use crate::server::tenant::Tenant;

/// Sessions in a hash map behind a read–write lock that is never held across an
/// `await`; each session has its own async mutex, so concurrent observations to one
/// session queue up (none is lost) while other sessions proceed. Updates run where
/// [`UpdateSite`] says: a large batch is CPU work that must not stall the reactor.
///
/// A session idle for longer than `ttl` is gone: every access checks it, and
/// [`MemoryStore::spawn_sweeper`] frees the memory of sessions nobody asks for.
#[derive(Debug)]
pub struct MemoryStore {
    sessions: RwLock<HashMap<SessionId, Arc<Slot>>>,
    ttl: Duration,
    max_sessions: usize,
    epoch: Instant,
    /// The wall-clock time of `epoch`, ms since the Unix epoch: expiry times in
    /// listings.
    epoch_unix_ms: u64,
}

#[derive(Debug)]
struct Slot {
    record: Arc<tokio::sync::Mutex<Record>>,
    /// Last access, ms since the store's epoch.
    touched: AtomicU64,
    /// The record's owner and creation time, which never change, and its progress
    /// after the last update: what a listing shows without locking the record.
    tenant: Tenant,
    created: std::time::SystemTime,
    progress: parking_lot::Mutex<Progress>,
}

/// Observations applied and the last step.
#[derive(Debug, Clone, Copy)]
struct Progress {
    steps: u64,
    last_step: Option<u64>,
}

impl Progress {
    fn of(record: &Record) -> Self {
        Self {
            steps: record.session.observations(),
            last_step: record.session.last_applied().map(|l| l.step),
        }
    }
}

impl MemoryStore {
    /// A store whose sessions expire after `ttl` idle and that holds at most
    /// `max_sessions` live sessions.
    pub fn new(ttl: Duration, max_sessions: usize) -> Self {
        Self {
            sessions: RwLock::default(),
            ttl,
            max_sessions,
            epoch: Instant::now(),
            epoch_unix_ms: unix_ms(std::time::SystemTime::now()),
        }
    }

    /// Removes expired sessions every `period` until the store is dropped.
    pub fn spawn_sweeper(self: &Arc<Self>, period: Duration) -> tokio::task::JoinHandle<()> {
        upkeep::every(self, period, |store| async move {
            store.sweep();
        })
    }

    /// Removes every expired session; returns how many.
    pub fn sweep(&self) -> usize {
        let now = self.now();
        let mut sessions = self.sessions.write();
        let before = sessions.len();
        sessions.retain(|_, slot| !self.is_expired(slot, now));
        before - sessions.len()
    }

    fn now(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    fn is_expired(&self, slot: &Slot, now: u64) -> bool {
        let idle = now.saturating_sub(slot.touched.load(Ordering::Relaxed));
        u128::from(idle) > self.ttl.as_millis()
    }

    /// The live slot of `id`, touched; an expired one is removed.
    fn live(&self, id: SessionId) -> Result<Arc<Slot>, StoreError> {
        let now = self.now();
        let slot = self
            .sessions
            .read()
            .get(&id)
            .cloned()
            .ok_or(StoreError::NotFound(id))?;
        if self.is_expired(&slot, now) {
            self.remove_if_same(id, &slot);
            return Err(StoreError::NotFound(id));
        }
        slot.touched.fetch_max(now, Ordering::Relaxed);
        Ok(slot)
    }

    fn remove_if_same(&self, id: SessionId, slot: &Arc<Slot>) {
        let mut sessions = self.sessions.write();
        if sessions.get(&id).is_some_and(|s| Arc::ptr_eq(s, slot)) {
            sessions.remove(&id);
        }
    }

    fn is_current(&self, id: SessionId, slot: &Arc<Slot>) -> bool {
        self.sessions
            .read()
            .get(&id)
            .is_some_and(|s| Arc::ptr_eq(s, slot))
    }
}

impl SessionStore for MemoryStore {
    fn create(&self, record: Record) -> StoreFuture<'_, SessionId> {
        Box::pin(async move {
            let now = self.now();
            let slot = Arc::new(Slot {
                tenant: record.tenant.clone(),
                created: record.created,
                progress: parking_lot::Mutex::new(Progress::of(&record)),
                record: Arc::new(tokio::sync::Mutex::new(record)),
                touched: AtomicU64::new(now),
            });
            let mut sessions = self.sessions.write();
            if sessions.len() >= self.max_sessions {
                sessions.retain(|_, slot| !self.is_expired(slot, now));
            }
            if sessions.len() >= self.max_sessions {
                return Err(StoreError::Full {
                    limit: self.max_sessions,
                });
            }
            let id = loop {
                let id = uuid::Uuid::new_v4();
                if !sessions.contains_key(&id) {
                    break id;
                }
            };
            sessions.insert(id, slot);
            Ok(id)
        })
    }

    fn get(&self, id: SessionId) -> StoreFuture<'_, Record> {
        Box::pin(async move {
            let slot = self.live(id)?;
            let record = slot.record.lock().await.clone();
            Ok(record)
        })
    }

    fn delete(&self, id: SessionId) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let slot = self.live(id)?;
            self.remove_if_same(id, &slot);
            Ok(())
        })
    }

    fn update_with(&self, id: SessionId, mut update: Update) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let slot = self.live(id)?;
            let mut record = Arc::clone(&slot.record).lock_owned().await;
            // Deleted (or expired and swept) while this update waited its turn.
            if !self.is_current(id, &slot) {
                return Err(StoreError::NotFound(id));
            }
            let mut apply = move |record: &mut Record| {
                let mut draft = record.clone();
                if update(&mut draft) {
                    *record = draft;
                }
                Progress::of(record)
            };
            let progress = UpdateSite::of(&record)
                .run(move || apply(&mut record))
                .await?;
            *slot.progress.lock() = progress;
            slot.touched.fetch_max(self.now(), Ordering::Relaxed);
            Ok(())
        })
    }

    /// Every live session of the tenant, sorted: O(n log n) in the store's sessions
    /// (at most `--max-sessions`), a few ms for 10 000.
    fn list<'a>(&'a self, tenant: &'a Tenant, page: ListPage) -> StoreFuture<'a, Listing> {
        Box::pin(async move {
            let now = self.now();
            let ttl_ms = u64::try_from(self.ttl.as_millis()).unwrap_or(u64::MAX);
            let sessions = self
                .sessions
                .read()
                .iter()
                .filter(|(_, slot)| slot.tenant == *tenant && !self.is_expired(slot, now))
                .map(|(id, slot)| {
                    let progress = *slot.progress.lock();
                    let touched = slot.touched.load(Ordering::Relaxed);
                    SessionSummary {
                        id: *id,
                        created: slot.created,
                        expires: from_unix_ms(
                            self.epoch_unix_ms
                                .saturating_add(touched)
                                .saturating_add(ttl_ms),
                        ),
                        steps: progress.steps,
                        last_step: progress.last_step,
                    }
                })
                .collect();
            Ok(Listing::page_of(sessions, page))
        })
    }

    fn exists(&self, id: SessionId) -> StoreFuture<'_, bool> {
        Box::pin(async move {
            let now = self.now();
            Ok(self
                .sessions
                .read()
                .get(&id)
                .is_some_and(|slot| !self.is_expired(slot, now)))
        })
    }

    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async { Ok(()) })
    }

    fn live_sessions(&self) -> usize {
        let now = self.now();
        self.sessions
            .read()
            .values()
            .filter(|slot| !self.is_expired(slot, now))
            .count()
    }

    /// A quarter of the TTL, within [0.1 s, 1 min]: an expired session's memory is
    /// freed at most that late.
    fn upkeep_period(&self) -> Option<Duration> {
        Some((self.ttl / 4).clamp(Duration::from_millis(100), Duration::from_secs(60)))
    }

    fn upkeep(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            self.sweep();
            Ok(())
        })
    }
}
