//! Where sessions live between requests: the [`SessionStore`] trait, the record it
//! keeps per session, and the serialisable form of that record.
//!
//! The trait is object-safe and asynchronous so that a networked store (Redis) can
//! implement it: [`SessionStore::update_with`] is one atomic read-modify-write of one
//! session, which the Redis store ([`super::redis_store`]) implements as an
//! optimistic compare-and-set of a versioned [`StoredRecord`], retried on conflict.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::limits::Limits;
use crate::model::session::LastApplied;
use crate::model::{Belief, Session};
use crate::wire;

/// A session id: a random UUID v4.
pub type SessionId = uuid::Uuid;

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

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StoreError {
    /// No live session has this id (never created, deleted or expired).
    #[error("no session {0}")]
    NotFound(SessionId),
    /// The store holds as many live sessions as it may.
    #[error("the server holds its limit of {limit} live sessions")]
    Full { limit: usize },
    /// The tenant holds as many live sessions as it may (a store that counts them
    /// itself, [`SessionStore::counts_tenant_sessions`]); one expires in
    /// `retry_after` s at most.
    #[error("this tenant holds its limit of {limit} live sessions")]
    TenantFull { limit: usize, retry_after: u64 },
    /// The store failed in a way a retry will not mend (a bug, a corrupt record);
    /// the message is for the log only.
    #[error("session store failure: {0}")]
    Backend(String),
    /// The store cannot be reached right now (down, restarting, too slow); a retry
    /// later may succeed. The message is for the log only.
    #[error("session store unavailable: {0}")]
    Unavailable(String),
    /// Other writers kept changing the session while this update was computed, and
    /// the store gave up after `attempts` tries; nothing was written.
    #[error("session {id} was changed concurrently {attempts} times; nothing was applied")]
    Contended { id: SessionId, attempts: u32 },
}

/// What the server keeps of one session: the effective wire configuration (as
/// `GET` returns it) and the model session built from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Shared, never changed after creation: an update clones the record as its
    /// draft, and should copy the belief, not the configuration.
    pub config: Arc<wire::SessionConfig>,
    pub session: Session,
    /// The tenant that created the session and alone may use it (`""`: the one
    /// tenant of a server without API keys).
    pub tenant: String,
}

impl Record {
    /// Likelihood terms of one observation, |Φ|·|U^H|: what an update costs.
    pub fn work_per_observation(&self) -> usize {
        let config = self.session.config();
        config.space.len() * config.human.actions.len()
    }

    /// Whether an update of this session is cheap enough to run on the async worker
    /// itself: at most [`INLINE_WORK`] likelihood terms per observation (a few µs,
    /// ≤ 20 ms for the largest batch). Handing such an update to the blocking pool
    /// costs more than the update.
    pub fn updates_inline(&self) -> bool {
        self.work_per_observation() <= INLINE_WORK
    }
}

/// See [`Record::updates_inline`]: |Φ| = 30 with |U^H| = 25 is 750.
pub const INLINE_WORK: usize = 4096;

/// The serialisable form of a [`Record`]: everything [`Session::restore`] needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredRecord {
    pub config: wire::SessionConfig,
    /// The belief over Φ, row-major.
    pub belief: Vec<f64>,
    /// Observations applied so far.
    pub observations: u64,
    pub last: Option<StoredLastApplied>,
    /// [`Record::tenant`]; absent in records stored before tenants existed.
    #[serde(default)]
    pub tenant: String,
}

/// [`LastApplied`], serialisable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StoredLastApplied {
    pub step: u64,
    pub fingerprint: u64,
    pub jsd_step: f64,
}

impl From<&Record> for StoredRecord {
    fn from(record: &Record) -> Self {
        let s = &record.session;
        Self {
            config: (*record.config).clone(),
            belief: s.belief().probs().to_vec(),
            observations: s.observations(),
            last: s.last_applied().map(|l| StoredLastApplied {
                step: l.step,
                fingerprint: l.fingerprint,
                jsd_step: l.jsd_step,
            }),
            tenant: record.tenant.clone(),
        }
    }
}

impl StoredRecord {
    /// The record again; refused (as a backend failure) when the stored config no
    /// longer validates under `limits` or the belief does not have |Φ| entries.
    pub fn restore(self, limits: &Limits) -> Result<Record, StoreError> {
        let config = self
            .config
            .validate(limits)
            .map_err(|e| StoreError::Backend(format!("stored config is invalid: {e}")))?;
        if self.belief.len() != config.space.len() {
            return Err(StoreError::Backend(format!(
                "stored belief has {} entries, |Φ| = {}",
                self.belief.len(),
                config.space.len()
            )));
        }
        let last = self.last.map(|l| LastApplied {
            step: l.step,
            fingerprint: l.fingerprint,
            jsd_step: l.jsd_step,
        });
        let session = Session::restore(
            config,
            Belief::from_probs_unchecked(self.belief),
            self.observations,
            last,
        );
        Ok(Record {
            config: Arc::new(self.config),
            session,
            tenant: self.tenant,
        })
    }
}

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

    /// Whether the store can serve requests (`/readyz`).
    fn ping(&self) -> StoreFuture<'_, ()>;

    /// Whether the store enforces the per-tenant session limit itself, for every
    /// replica that shares it (then the server does not count them in-process).
    fn counts_tenant_sessions(&self) -> bool {
        false
    }

    /// How many sessions are live. Synchronous, for `/metrics`: a networked store
    /// answers from a count it refreshes in the background, so the figure may lag
    /// by its refresh period.
    fn live_sessions(&self) -> usize;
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
