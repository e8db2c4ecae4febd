//! The [`SessionStore`] trait every backend implements, and the typed update the
//! routes call on it.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use super::error::{SessionId, StoreError};
use super::listing::{ListPage, Listing};
use super::record::Record;
use crate::server::tenant::Tenant;

/// A boxed future, so that [`SessionStore`] stays object-safe.
pub type StoreFuture<'a, T> = Pin<Box<dyn Future<Output = Result<T, StoreError>> + Send + 'a>>;

/// An update of one record; it returns whether the record must be written back
/// (`false`: the update failed and the record is left as it was).
///
/// It is `FnMut` because an optimistic store runs it again, on a fresh copy of the
/// record, when another writer changed the record in between; only the run whose
/// result is written back (or, for `false`, the last run) counts, so an update must
/// depend on nothing but the record it is given.
pub type Update = Box<dyn FnMut(&mut Record) -> bool + Send + 'static>;

/// Live sessions by id.
///
/// Requirements on an implementation:
/// - [`update_with`](Self::update_with) is atomic per session: concurrent updates of
///   one session are serialised so that none is lost, and an update that returns
///   `false` leaves the stored record exactly as it was;
/// - an update of one session never waits for another session;
/// - a session idle for longer than the store's TTL behaves as if deleted.
pub trait SessionStore: Send + Sync + 'static {
    /// Stores a new session under a fresh id.
    fn create(&self, record: Record) -> StoreFuture<'_, SessionId>;

    /// A copy of the session's record.
    fn get(&self, id: SessionId) -> StoreFuture<'_, Record>;

    /// Deletes the session.
    fn delete(&self, id: SessionId) -> StoreFuture<'_, ()>;

    /// Runs `update` on the session's record, atomically (see the trait's contract);
    /// `update` may run more than once (see [`Update`]).
    fn update_with(&self, id: SessionId, update: Update) -> StoreFuture<'_, ()>;

    /// A page of `tenant`'s live sessions, newest first ([`super::listing`]). It
    /// renews no session: listing is not using.
    fn list<'a>(&'a self, tenant: &'a Tenant, page: ListPage) -> StoreFuture<'a, Listing> {
        let _ = (tenant, page);
        Box::pin(async {
            Err(StoreError::Backend(
                "this store cannot list sessions".into(),
            ))
        })
    }

    /// Whether the session is live, without renewing it (an event stream's check
    /// for expiry must not keep its session alive). The default asks
    /// [`get`](Self::get), which does renew: a store overrides it.
    fn exists(&self, id: SessionId) -> StoreFuture<'_, bool> {
        Box::pin(async move {
            match self.get(id).await {
                Ok(_) => Ok(true),
                Err(StoreError::NotFound(_)) => Ok(false),
                Err(e) => Err(e),
            }
        })
    }

    /// Whether the store can serve requests (`/readyz`).
    fn ping(&self) -> StoreFuture<'_, ()>;

    /// Whether the store enforces the per-tenant session limit itself, for every
    /// replica that shares it (then the server does not count them in-process).
    fn counts_tenant_sessions(&self) -> bool {
        false
    }

    /// How many sessions are live. Synchronous, for `/metrics`: a networked store
    /// answers from a count it refreshes in its [`upkeep`](Self::upkeep), so the
    /// figure may lag by its [`upkeep_period`](Self::upkeep_period).
    fn live_sessions(&self) -> usize;

    /// How often the store's [`upkeep`](Self::upkeep) is due while the server runs
    /// ([`upkeep::spawn`]); `None`: the store has none.
    fn upkeep_period(&self) -> Option<Duration> {
        None
    }

    /// One round of the store's periodic work: freeing expired sessions nobody asks
    /// for, recounting live ones.
    fn upkeep(&self) -> StoreFuture<'_, ()> {
        Box::pin(async { Ok(()) })
    }
}

impl dyn SessionStore {
    /// Runs `f` on the session's record atomically and returns its result; the
    /// record is written back only when `f` returns `Ok`. `f` may run more than once
    /// (see [`Update`]); the result returned is that of the run that counted.
    pub async fn update<T, E>(
        &self,
        id: SessionId,
        mut f: impl FnMut(&mut Record) -> Result<T, E> + Send + 'static,
    ) -> Result<Result<T, E>, StoreError>
    where
        T: Send + 'static,
        E: Send + 'static,
    {
        let slot = Arc::new(parking_lot::Mutex::new(None));
        let out = Arc::clone(&slot);
        self.update_with(
            id,
            Box::new(move |record| {
                let result = f(record);
                let commit = result.is_ok();
                *out.lock() = Some(result);
                commit
            }),
        )
        .await?;
        let result = slot.lock().take();
        result.ok_or_else(|| StoreError::Backend("the store did not run the update".into()))
    }
}
