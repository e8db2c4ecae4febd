//! Where sessions live between requests: the [`SessionStore`] trait and what every
//! backend shares.
//!
//! - [`error`]: how a store call fails; [`listing`]: a page of a tenant's sessions;
//! - [`record`]: the [`Record`] kept per session, its serialisable form, and the one
//!   path that restores it;
//! - [`update_site`]: whether an update runs on the async worker or the blocking pool;
//! - [`upkeep`]: a store's periodic work; [`spec`]: `--store`, which backend to open;
//! - [`session_store`]: the trait; [`settings`]: what opening one needs;
//! - [`memory`]: the in-process store; [`redis`]: the one in Redis, shared by replicas.
//!
//! The trait is object-safe and asynchronous so that a networked store (Redis) can
//! implement it: [`SessionStore::update_with`] is one atomic read-modify-write of one
//! session, which the Redis store implements as an optimistic compare-and-set of a
//! versioned [`StoredState`], retried on conflict.
//!
//! A new backend is one module here, a [`StoreSpec`] variant and its arm in [`open`].

mod error;
mod listing;
mod memory;
mod record;
mod redis;
mod session_store;
mod settings;
mod spec;
mod update_site;
pub(crate) mod upkeep;

use std::sync::Arc;

pub use self::error::{SessionId, StoreError};
pub(crate) use self::listing::{ListCursor, Listing};
pub use self::listing::{ListPage, SessionSummary};
pub use self::memory::MemoryStore;
pub use self::record::{Record, StoredRecord};
pub(crate) use self::record::{StoredEvidence, StoredLastApplied, StoredState, ValidConfig};
pub(crate) use self::redis::event_counter_key;
pub use self::redis::{codec as redis_codec, RedisStore};
pub use self::session_store::{SessionStore, StoreFuture, Update};
pub(crate) use self::settings::{OpenError, StoreSettings};
pub use self::spec::{StoreSpec, StoreSpecError};
pub(crate) use self::update_site::UpdateSite;

/// The store `settings.spec` names. A networked store does not connect yet: the
/// server starts while it is down, and `/readyz` tells when it is reachable.
pub(crate) async fn open(settings: &StoreSettings) -> Result<Arc<dyn SessionStore>, OpenError> {
    Ok(match &settings.spec {
        StoreSpec::Memory => Arc::new(MemoryStore::new(settings.ttl, settings.max_sessions)),
        StoreSpec::Redis(url) => Arc::new(RedisStore::open(url, settings).await?),
    })
}
