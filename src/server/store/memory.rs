//! The default, in-process [`SessionStore`].

use std::collections::{BTreeSet, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use parking_lot::RwLock;

use super::record::{from_unix_ms, unix_ms};
use super::{
    upkeep, ListCursor, ListPage, Listing, Record, SessionId, SessionStore, SessionSummary,
    StoreError, StoreFuture, Update, UpdateSite,
};
use crate::server::tenant::Tenant;

/// Sessions in a hash map behind a read–write lock that is never held across an
/// `await`, with each tenant's sessions also in listing order ([`Sessions`]), so
/// that a page of a listing costs O(limit + log n); each session has its own async mutex, so concurrent observations to one
/// session queue up (none is lost) while other sessions proceed. Updates run where
/// [`UpdateSite`] says: a large batch is CPU work that must not stall the reactor.
///
/// A session idle for longer than `ttl` is gone: every access checks it, and
/// [`MemoryStore::spawn_sweeper`] frees the memory of sessions nobody asks for.
#[derive(Debug)]
pub struct MemoryStore {
    sessions: RwLock<Sessions>,
    ttl: Duration,
    max_sessions: usize,
    epoch: Instant,
    /// The wall-clock time of `epoch`, ms since the Unix epoch: expiry times in
    /// listings.
    epoch_unix_ms: u64,
}

/// The live sessions by id, and each tenant's in the order of a listing.
#[derive(Debug, Default)]
struct Sessions {
    by_id: HashMap<SessionId, Arc<Slot>>,
    /// Each tenant's sessions by [`ListCursor`]; a listing reads them from the end
    /// (newest first). A tenant without sessions has no entry.
    by_tenant: HashMap<Tenant, BTreeSet<ListCursor>>,
}

impl Sessions {
    fn len(&self) -> usize {
        self.by_id.len()
    }

    fn get(&self, id: &SessionId) -> Option<&Arc<Slot>> {
        self.by_id.get(id)
    }

    fn insert(&mut self, id: SessionId, slot: Arc<Slot>) {
        self.by_tenant
            .entry(slot.tenant.clone())
            .or_default()
            .insert(slot.cursor(id));
        self.by_id.insert(id, slot);
    }

    fn remove(&mut self, id: SessionId) {
        let Some(slot) = self.by_id.remove(&id) else {
            return;
        };
        if let Some(index) = self.by_tenant.get_mut(&slot.tenant) {
            index.remove(&slot.cursor(id));
            if index.is_empty() {
                self.by_tenant.remove(&slot.tenant);
            }
        }
    }

    /// Removes every session `keep` refuses.
    fn retain(&mut self, mut keep: impl FnMut(&Slot) -> bool) {
        let gone: Vec<SessionId> = self
            .by_id
            .iter()
            .filter(|(_, slot)| !keep(slot))
            .map(|(id, _)| *id)
            .collect();
        for id in gone {
            self.remove(id);
        }
    }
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

impl Slot {
    /// Where the session `id` of this slot sorts in its tenant's listing.
    fn cursor(&self, id: SessionId) -> ListCursor {
        ListCursor {
            created_ms: unix_ms(self.created),
            id,
        }
    }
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
        sessions.retain(|slot| !self.is_expired(slot, now));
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
            sessions.remove(id);
        }
    }

    fn is_current(&self, id: SessionId, slot: &Arc<Slot>) -> bool {
        self.sessions
            .read()
            .get(&id)
            .is_some_and(|s| Arc::ptr_eq(s, slot))
    }
}

impl MemoryStore {
    /// The live sessions of `page` (and one more, if there is one: it tells that
    /// more follow), newest first, and how many sessions were visited for them.
    fn page(&self, tenant: &Tenant, page: ListPage) -> (Vec<SessionSummary>, usize) {
        let now = self.now();
        let ttl_ms = u64::try_from(self.ttl.as_millis()).unwrap_or(u64::MAX);
        let mut summaries = Vec::new();
        let mut expired = Vec::new();
        let mut visited = 0;
        {
            let sessions = self.sessions.read();
            let Some(index) = sessions.by_tenant.get(tenant) else {
                return (summaries, 0);
            };
            let cursors = match page.after {
                Some(after) => index.range(..after),
                None => index.range(..),
            };
            for cursor in cursors.rev() {
                visited += 1;
                let slot = &sessions.by_id[&cursor.id];
                if self.is_expired(slot, now) {
                    expired.push((cursor.id, Arc::clone(slot)));
                    continue;
                }
                let progress = *slot.progress.lock();
                let touched = slot.touched.load(Ordering::Relaxed);
                summaries.push(SessionSummary {
                    id: cursor.id,
                    created: slot.created,
                    expires: from_unix_ms(
                        self.epoch_unix_ms
                            .saturating_add(touched)
                            .saturating_add(ttl_ms),
                    ),
                    steps: progress.steps,
                    last_step: progress.last_step,
                });
                if summaries.len() > page.limit {
                    break;
                }
            }
        }
        // Each expired session is met once: the next page does not see it again.
        if !expired.is_empty() {
            let mut sessions = self.sessions.write();
            for (id, slot) in expired {
                if sessions.get(&id).is_some_and(|s| Arc::ptr_eq(s, &slot)) {
                    sessions.remove(id);
                }
            }
        }
        (summaries, visited)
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
                sessions.retain(|slot| !self.is_expired(slot, now));
            }
            if sessions.len() >= self.max_sessions {
                return Err(StoreError::Full {
                    limit: self.max_sessions,
                });
            }
            let id = loop {
                let id = uuid::Uuid::new_v4();
                if sessions.get(&id).is_none() {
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

    /// The page from the tenant's index: O(limit + log n) sessions read under the
    /// lock, and the expired ones met on the way, which are removed.
    fn list<'a>(&'a self, tenant: &'a Tenant, page: ListPage) -> StoreFuture<'a, Listing> {
        Box::pin(async move {
            let (sessions, _) = self.page(tenant, page);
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
            .by_id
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

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;
    use crate::limits::Limits;
    use crate::model::Session;
    use crate::wire;

    fn record(tenant: &Tenant) -> Record {
        let config: wire::SessionConfig = serde_json::from_value(serde_json::json!({
            "parameters": [{"name": "desired_velocity", "min": 15, "max": 30, "count": 2}]
        }))
        .expect("a config");
        let model = config.validate(&Limits::default()).expect("valid");
        Record::new(Arc::new(config), Session::new(model), tenant.clone())
    }

    /// Every page of `tenant`'s listing, `limit` a page, and the most sessions one
    /// page visited.
    fn all_pages(store: &MemoryStore, tenant: &Tenant, limit: usize) -> (Vec<SessionId>, usize) {
        let mut listed = Vec::new();
        let mut most = 0;
        let mut after = None;
        loop {
            let page = ListPage { limit, after };
            let (sessions, visited) = store.page(tenant, page);
            most = most.max(visited);
            let listing = Listing::page_of(sessions, page);
            listed.extend(listing.sessions.iter().map(|s| s.id));
            match listing.sessions.last() {
                Some(last) if listing.more => after = Some(last.cursor()),
                _ => return (listed, most),
            }
        }
    }

    #[tokio::test]
    async fn a_page_visits_its_own_sessions_alone_however_many_the_store_holds() {
        let store = MemoryStore::new(Duration::from_secs(3600), 100_000);
        let (mine, other) = (Tenant::new("mine"), Tenant::new("other"));
        let (theirs, ours) = (record(&other), record(&mine));
        for _ in 0..20_000 {
            store.create(theirs.clone()).await.expect("created");
        }
        let mut created = HashSet::new();
        for _ in 0..50 {
            created.insert(store.create(ours.clone()).await.expect("created"));
        }
        let (listed, most) = all_pages(&store, &mine, 7);
        assert_eq!(listed.len(), 50);
        assert_eq!(listed.iter().copied().collect::<HashSet<_>>(), created);
        // A page of 7 reads its 7 and the one that tells that more follow.
        assert!(most <= 8, "a page of 7 visited {most} sessions");
        let (_, most) = all_pages(&store, &other, 1);
        assert!(most <= 2, "a page of 1 visited {most} sessions");
    }

    #[tokio::test]
    async fn the_expired_sessions_a_page_meets_are_removed_and_not_met_again() {
        let store = MemoryStore::new(Duration::from_millis(1000), 1000);
        let tenant = Tenant::new("t");
        for _ in 0..30 {
            store.create(record(&tenant)).await.expect("created");
        }
        tokio::time::sleep(Duration::from_millis(1300)).await;
        for _ in 0..3 {
            store.create(record(&tenant)).await.expect("created");
        }
        let page = ListPage {
            limit: 10,
            after: None,
        };
        let (sessions, visited) = store.page(&tenant, page);
        assert_eq!((sessions.len(), visited), (3, 33));
        let (sessions, visited) = store.page(&tenant, page);
        assert_eq!((sessions.len(), visited), (3, 3));
        let held = store.sessions.read();
        assert_eq!(held.len(), 3);
        assert_eq!(held.by_tenant[&tenant].len(), 3);
    }
}
