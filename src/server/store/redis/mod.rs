//! A [`SessionStore`] in Redis: sessions shared by every replica that names the same
//! Redis, kept across restarts of the server.
//!
//! # Layout
//!
//! - `coax:session:{id}`, a hash: `v` the record's version (an integer, 1 at
//!   creation, +1 per write), `c` the wire configuration as JSON (written once, and
//!   read and validated once per process: it never changes), `s` the state (belief,
//!   observation count, [`LastApplied`], owner) in the binary form of [`codec`], `h`
//!   the head of `s` (all but the belief: what a listing reads), `t` the owning
//!   tenant. The key expires after the TTL; every access renews it.
//! - `coax:events:{id}:seq`, the number of the session's last event
//!   ([`crate::server::events`]), renewed with the session (so a session used
//!   without events keeps its numbering) and deleted by its `end`.
//! - `coax:sessions`, a sorted set: session id → the key's expiry time (ms, Redis'
//!   clock). It counts live sessions for the session limit and `/metrics` without
//!   `SCAN`; expired members are pruned on every create and every count refresh.
//! - `coax:tenant:{tenant}`, a sorted set like the index: the tenant's live sessions
//!   → expiry, for the per-tenant limit across replicas.
//! - `coax:created:{tenant}`, a sorted set: the tenant's sessions → creation time
//!   (ms, the creating server's clock), for listing them newest first; pruned with
//!   `coax:tenant:{tenant}` (an id leaves both when it expires there).
//!
//! [`scripts`] holds the Lua that changes these keys, one atomic script a step.
//!
//! # Updates
//!
//! [`SessionStore::update_with`] is optimistic: read `v` and the record, run the
//! update locally (where [`UpdateSite`] says), then write with a Lua compare-and-set that
//! succeeds only if `v` is still what was read. On a conflict it retries, after a
//! random (jittered, exponentially growing) pause, up to [`MAX_ATTEMPTS`] times.
//! The write is one script, so it is atomic: a replica that dies before it wrote
//! nothing, one that dies after it wrote everything; no lock is ever held, so a
//! dead replica blocks nobody. A batch is one write. The `step` rule holds across
//! replicas because [`LastApplied`] is part of the versioned record.
//!
//! # Faults
//!
//! Every Redis call is bounded by the store timeout; a call that fails for a
//! transient reason (connection refused or dropped, timeout, Redis loading its
//! data) is [`StoreError::Unavailable`] (503 with `Retry-After`). The connection
//! manager reconnects by itself, so service resumes when Redis is back. A call that
//! timed out may still have been applied by Redis: the client's retry of the same
//! request is then answered by the `step` rule as a replay.
//!
//! [`LastApplied`]: crate::model::session::LastApplied

mod client;
pub mod codec;
mod scripts;

use std::collections::HashMap;
use std::hash::{BuildHasher, Hasher};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use ::redis::aio::{ConnectionManager, ConnectionManagerConfig};
use ::redis::{RedisError, RetryMethod};

use self::codec::{decode_state, decode_summary, encode_head, encode_state};
use self::scripts::{COMPARE_AND_SET, COUNT, CREATE, DELETE, LIST, LOAD};
use super::record::{from_unix_ms, unix_ms};
use super::{
    ListPage, Listing, OpenError, Record, SessionId, SessionStore, SessionSummary, StoreError,
    StoreFuture, StoreSettings, StoredState, Update, UpdateSite, ValidConfig,
};
use crate::limits::Limits;
use crate::server::retry_after::retry_after_secs;
use crate::server::tenant::Tenant;

/// Tries of one update before it is refused as [`StoreError::Contended`].
pub(crate) const MAX_ATTEMPTS: u32 = 32;

const INDEX_KEY: &str = "coax:sessions";

fn session_key(id: SessionId) -> String {
    format!("{SESSION_PREFIX}{id}")
}

/// The prefix of `coax:tenant:{tenant}` (see the module documentation).
const TENANT_PREFIX: &str = "coax:tenant:";

/// The prefix of `coax:created:{tenant}` (see the module documentation).
const CREATED_PREFIX: &str = "coax:created:";

/// The prefix of every session key, [`session_key`].
const SESSION_PREFIX: &str = "coax:session:";

/// `coax:events:{id}:seq`, the number of the session's last event (see the module
/// documentation): the event fan-out increments it, the store renews it.
pub(crate) fn event_counter_key(id: SessionId) -> String {
    format!("coax:events:{id}:seq")
}

/// Most configurations [`RedisStore`] keeps parsed; past it the cache starts over.
const CONFIG_CACHE_ENTRIES: usize = 65_536;

/// Sessions in Redis (see the module documentation).
pub struct RedisStore {
    connection: ConnectionManager,
    /// Each session's configuration, parsed and validated: it never changes after
    /// the session is created (and ids are never reused), so each process does this
    /// once per session and then reads only the version and the state from Redis.
    configs: parking_lot::Mutex<HashMap<SessionId, Arc<ValidConfig>>>,
    limits: Limits,
    ttl: Duration,
    max_sessions: usize,
    /// The per-tenant limit, counted in Redis (`coax:tenant:{tenant}`).
    max_sessions_per_tenant: Option<usize>,
    /// Bound on every Redis call.
    timeout: Duration,
    /// Live sessions as last counted ([`RedisStore::refresh_count`]).
    live: AtomicUsize,
    /// The eviction policy could not be read (and that was logged).
    policy_unreadable: AtomicBool,
}

impl std::fmt::Debug for RedisStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RedisStore")
            .field("ttl", &self.ttl)
            .field("max_sessions", &self.max_sessions)
            .field("timeout", &self.timeout)
            .finish_non_exhaustive()
    }
}

impl RedisStore {
    /// A store at `url` whose sessions expire after `ttl` idle, that holds at most
    /// `max_sessions` live sessions (across all replicas) and gives every Redis call
    /// at most `timeout`. It does not connect yet: a Redis that is down makes the
    /// requests (and `/readyz`) fail, not the start of the server.
    pub fn new(
        url: &str,
        limits: Limits,
        ttl: Duration,
        max_sessions: usize,
        timeout: Duration,
    ) -> Result<Self, StoreError> {
        Self::with_client(
            client::client(url, None)?,
            limits,
            ttl,
            max_sessions,
            timeout,
        )
    }

    /// [`RedisStore::new`] over a client already made ([`client::client`]: TLS
    /// with a given CA, say).
    pub fn with_client(
        client: ::redis::Client,
        limits: Limits,
        ttl: Duration,
        max_sessions: usize,
        timeout: Duration,
    ) -> Result<Self, StoreError> {
        let config = ConnectionManagerConfig::new()
            .set_connection_timeout(Some(timeout))
            .set_response_timeout(Some(timeout))
            // Few, quick reconnect attempts: each request that finds the connection
            // broken starts a new round, so recovery follows Redis' return quickly.
            .set_number_of_retries(2)
            .set_min_delay(Duration::from_millis(50))
            .set_max_delay(Duration::from_millis(500));
        let connection = ConnectionManager::new_lazy_with_config(client, config)
            .map_err(|e| StoreError::Backend(format!("cannot set up Redis: {e}")))?;
        Ok(Self {
            connection,
            configs: parking_lot::Mutex::default(),
            limits,
            ttl,
            max_sessions,
            max_sessions_per_tenant: None,
            timeout,
            live: AtomicUsize::new(0),
            policy_unreadable: AtomicBool::new(false),
        })
    }

    /// The store of `settings` at `url`, refused when Redis is known to evict keys
    /// ([`RedisStore::check_eviction_policy`]); one that cannot be reached yet is
    /// checked by `/readyz` when it can.
    pub async fn open(url: &str, settings: &StoreSettings) -> Result<Self, OpenError> {
        let store = Self::with_client(
            client::client(url, settings.redis_ca.as_deref())?,
            settings.limits,
            settings.ttl,
            settings.max_sessions,
            settings.timeout,
        )?
        .with_tenant_limit(settings.max_sessions_per_tenant);
        let policy = tokio::time::timeout(settings.timeout, store.check_eviction_policy()).await;
        if let Ok(Err(StoreError::Backend(e))) = policy {
            return Err(OpenError::Unsafe(e));
        }
        Ok(store)
    }

    /// This store with a limit of live sessions per tenant, counted in Redis, so
    /// that it holds across the replicas (`None`: no limit).
    pub fn with_tenant_limit(mut self, limit: Option<usize>) -> Self {
        self.max_sessions_per_tenant = limit;
        self
    }

    /// Refuses a Redis that may evict keys: only `maxmemory-policy noeviction` keeps
    /// every acknowledged session (an evicting Redis drops sessions silently and
    /// leaves their index entries holding places of the session limit). A Redis that
    /// does not allow `CONFIG GET` (a managed one) cannot be checked: a warning.
    pub async fn check_eviction_policy(&self) -> Result<(), StoreError> {
        let answer: Result<Vec<String>, StoreError> = self
            .call(
                ::redis::cmd("CONFIG")
                    .arg("GET")
                    .arg("maxmemory-policy")
                    .query_async(&mut self.conn()),
            )
            .await;
        match answer {
            Ok(pair) => match pair.get(1).map(String::as_str) {
                Some("noeviction") => Ok(()),
                Some(policy) => Err(StoreError::Backend(format!(
                    "Redis has maxmemory-policy {policy}; Coax needs noeviction \
                     (docs/redis.md): an evicting Redis drops sessions silently"
                ))),
                None => Ok(()),
            },
            Err(StoreError::Unavailable(e)) => Err(StoreError::Unavailable(e)),
            Err(e) => {
                // Once per process: `/readyz` asks again every few seconds, and an
                // ACL without `CONFIG` stays that way.
                if !self.policy_unreadable.swap(true, Ordering::Relaxed) {
                    tracing::warn!(error = %e, "cannot read Redis' maxmemory-policy; it must be noeviction");
                }
                Ok(())
            }
        }
    }

    /// Counts live sessions now (and prunes the index); returns the count.
    pub async fn refresh_count(&self) -> Result<usize, StoreError> {
        let invocation = COUNT.key(INDEX_KEY);
        let live: usize = self.call(invocation.invoke_async(&mut self.conn())).await?;
        self.live.store(live, Ordering::Relaxed);
        Ok(live)
    }

    fn conn(&self) -> ConnectionManager {
        self.connection.clone()
    }

    fn ttl_ms(&self) -> u64 {
        self.ttl.as_millis().max(1) as u64
    }

    /// `call`, bounded by the store timeout, its error classified.
    async fn call<T>(
        &self,
        call: impl std::future::Future<Output = Result<T, RedisError>>,
    ) -> Result<T, StoreError> {
        match tokio::time::timeout(self.timeout, call).await {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(e)) => Err(classify(&e)),
            Err(_) => Err(StoreError::Unavailable(format!(
                "Redis did not answer within {} ms",
                self.timeout.as_millis()
            ))),
        }
    }

    /// The session's version and record, its expiry renewed.
    async fn load(&self, id: SessionId) -> Result<(u64, Record), StoreError> {
        let cached = self.configs.lock().get(&id).cloned();
        let mut invocation = LOAD.key(session_key(id));
        invocation
            .key(INDEX_KEY)
            .key(event_counter_key(id))
            .arg(self.ttl_ms())
            .arg(id.to_string())
            .arg(if cached.is_some() { "0" } else { "1" })
            .arg(TENANT_PREFIX);
        let found: Option<(u64, Option<Vec<u8>>, Vec<u8>)> =
            self.call(invocation.invoke_async(&mut self.conn())).await?;
        let (version, config, state) = found.ok_or(StoreError::NotFound(id))?;
        let config = match cached {
            Some(config) => config,
            None => self.parse_config(id, &config.unwrap_or_default())?,
        };
        Ok((version, decode_state(&state)?.restore(&config)?))
    }

    /// Parses and validates a stored configuration, and keeps it.
    fn parse_config(&self, id: SessionId, json: &[u8]) -> Result<Arc<ValidConfig>, StoreError> {
        let config = Arc::new(ValidConfig::from_json(json, &self.limits)?);
        let mut configs = self.configs.lock();
        if configs.len() >= CONFIG_CACHE_ENTRIES {
            configs.clear();
        }
        configs.insert(id, Arc::clone(&config));
        Ok(config)
    }

    /// Writes `record`'s state if the session is still at `version`; `Ok(false)`
    /// on a conflict.
    async fn compare_and_set(
        &self,
        id: SessionId,
        version: u64,
        record: &Record,
    ) -> Result<bool, StoreError> {
        let state = StoredState::from(record);
        let mut invocation = COMPARE_AND_SET.key(session_key(id));
        invocation
            .key(INDEX_KEY)
            .key(event_counter_key(id))
            .arg(version)
            .arg(encode_state(&state))
            .arg(self.ttl_ms())
            .arg(id.to_string())
            .arg(TENANT_PREFIX)
            .arg(encode_head(&state));
        let outcome: i64 = self.call(invocation.invoke_async(&mut self.conn())).await?;
        match outcome {
            1 => Ok(true),
            0 => Ok(false),
            _ => Err(StoreError::NotFound(id)),
        }
    }
}

/// Transient failures (the connection, a timeout, Redis busy loading or failing
/// over) are [`StoreError::Unavailable`]; anything else is a [`StoreError::Backend`].
fn classify(e: &RedisError) -> StoreError {
    // Out of memory (`maxmemory` with `noeviction`): nothing was written, and a
    // retry may succeed once sessions expire or are deleted.
    if e.code() == Some("OOM") {
        return StoreError::Unavailable(format!("Redis is out of memory: {e}"));
    }
    // No password sent where one is required, or a wrong one: a setting to fix, not
    // a bug of the request. 503 (and `/readyz` 503), as for a Redis out of reach,
    // so that the replica is taken out of service, with the cause in the log. An
    // unauthenticated client's first large command is refused by Redis as
    // "Protocol error: unauthenticated multibulk length", not as NOAUTH.
    if e.kind() == ::redis::ErrorKind::AuthenticationFailed
        || e.code() == Some("NOAUTH")
        || e.to_string().contains("unauthenticated")
    {
        return StoreError::Unavailable(format!("Redis refused the credentials: {e}"));
    }
    // A stored value that does not convert (a corrupt version field, say) stays
    // corrupt whatever the retry: a 500, logged, rather than a retryable 503.
    if matches!(
        e.kind(),
        ::redis::ErrorKind::Parse | ::redis::ErrorKind::UnexpectedReturnType
    ) {
        return StoreError::Backend(e.to_string());
    }
    let transient = e.is_io_error()
        || e.is_timeout()
        || e.is_connection_dropped()
        || e.is_connection_refusal()
        || !matches!(e.retry_method(), RetryMethod::NoRetry);
    if transient {
        StoreError::Unavailable(e.to_string())
    } else {
        StoreError::Backend(e.to_string())
    }
}

/// A random pause before try `attempt` (1, 2, …) of a conflicting update: uniform in
/// [0, min(1 ms · 2^attempt, 64 ms)], so that writers that collided spread out.
fn backoff(attempt: u32) -> Duration {
    let cap_us = 1000u64 << attempt.min(6);
    let random = std::collections::hash_map::RandomState::new()
        .build_hasher()
        .finish();
    Duration::from_micros(random % (cap_us + 1))
}

impl SessionStore for RedisStore {
    fn create(&self, record: Record) -> StoreFuture<'_, SessionId> {
        Box::pin(async move {
            let config = serde_json::to_vec(&*record.config)
                .map_err(|e| StoreError::Backend(format!("cannot serialise config: {e}")))?;
            let stored = StoredState::from(&record);
            let (state, head) = (encode_state(&stored), encode_head(&stored));
            loop {
                let id = uuid::Uuid::new_v4();
                let mut invocation = CREATE.key(session_key(id));
                invocation
                    .key(INDEX_KEY)
                    .key(format!("{TENANT_PREFIX}{}", record.tenant))
                    .key(format!("{CREATED_PREFIX}{}", record.tenant))
                    .arg(&config)
                    .arg(&state)
                    .arg(self.ttl_ms())
                    .arg(self.max_sessions)
                    .arg(id.to_string())
                    .arg(self.max_sessions_per_tenant.unwrap_or(0))
                    .arg(record.tenant.as_str())
                    .arg(unix_ms(record.created))
                    .arg(&head);
                let (outcome, wait_ms): (i64, u64) =
                    self.call(invocation.invoke_async(&mut self.conn())).await?;
                match outcome {
                    -1 => {
                        return Err(StoreError::Full {
                            limit: self.max_sessions,
                        })
                    }
                    -2 => continue,
                    -3 => {
                        return Err(StoreError::TenantFull {
                            limit: self.max_sessions_per_tenant.unwrap_or(0),
                            retry_after: retry_after_secs(Duration::from_millis(wait_ms)),
                        })
                    }
                    live => {
                        self.live.store(live.max(0) as usize, Ordering::Relaxed);
                        return Ok(id);
                    }
                }
            }
        })
    }

    fn get(&self, id: SessionId) -> StoreFuture<'_, Record> {
        Box::pin(async move { Ok(self.load(id).await?.1) })
    }

    fn delete(&self, id: SessionId) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let mut invocation = DELETE.key(session_key(id));
            invocation
                .key(INDEX_KEY)
                .arg(id.to_string())
                .arg(TENANT_PREFIX)
                .arg(CREATED_PREFIX);
            let deleted: i64 = self.call(invocation.invoke_async(&mut self.conn())).await?;
            self.configs.lock().remove(&id);
            if deleted == 0 {
                return Err(StoreError::NotFound(id));
            }
            // Saturating: the count may be stale.
            let _ = self
                .live
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
            Ok(())
        })
    }

    fn update_with(&self, id: SessionId, update: Update) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let mut update = update;
            for attempt in 1..=MAX_ATTEMPTS {
                let (version, mut record) = self.load(id).await?;
                // The loaded record is this try's own draft: a failed update leaves
                // nothing to undo.
                let (returned, record, commit) = UpdateSite::of(&record)
                    .run(move || {
                        let commit = update(&mut record);
                        (update, record, commit)
                    })
                    .await?;
                update = returned;
                if !commit || self.compare_and_set(id, version, &record).await? {
                    return Ok(());
                }
                tokio::time::sleep(backoff(attempt)).await;
            }
            Err(StoreError::Contended {
                id,
                attempts: MAX_ATTEMPTS,
            })
        })
    }

    /// One script: the page is read from the tenant's creation index, O(log n + page).
    fn list<'a>(&'a self, tenant: &'a Tenant, page: ListPage) -> StoreFuture<'a, Listing> {
        Box::pin(async move {
            let mut invocation = LIST.key(format!("{CREATED_PREFIX}{tenant}"));
            invocation.key(format!("{TENANT_PREFIX}{tenant}"));
            match page.after {
                Some(after) => invocation.arg(after.created_ms).arg(after.id.to_string()),
                None => invocation.arg("+inf").arg(""),
            };
            invocation
                .arg(page.limit.saturating_add(1))
                .arg(SESSION_PREFIX);
            let rows: Vec<(String, u64, Vec<u8>)> =
                self.call(invocation.invoke_async(&mut self.conn())).await?;
            let more = rows.len() > page.limit;
            let sessions = rows
                .into_iter()
                .take(page.limit)
                .map(|(id, expires_ms, head)| {
                    let id = SessionId::parse_str(&id)
                        .map_err(|_| StoreError::Backend(format!("corrupt session id {id:?}")))?;
                    let head = decode_summary(&head)?;
                    Ok(SessionSummary {
                        id,
                        created: from_unix_ms(head.created_ms),
                        expires: from_unix_ms(expires_ms),
                        steps: head.observations,
                        last_step: head.last.map(|l| l.step),
                    })
                })
                .collect::<Result<_, StoreError>>()?;
            Ok(Listing { sessions, more })
        })
    }

    /// `EXISTS`, which leaves the key's expiry as it is.
    fn exists(&self, id: SessionId) -> StoreFuture<'_, bool> {
        Box::pin(async move {
            let found: bool = self
                .call(
                    ::redis::cmd("EXISTS")
                        .arg(session_key(id))
                        .query_async(&mut self.conn()),
                )
                .await?;
            Ok(found)
        })
    }

    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let _: String = self
                .call(::redis::cmd("PING").query_async(&mut self.conn()))
                .await?;
            self.check_eviction_policy().await
        })
    }

    fn counts_tenant_sessions(&self) -> bool {
        self.max_sessions_per_tenant.is_some()
    }

    fn live_sessions(&self) -> usize {
        self.live.load(Ordering::Relaxed)
    }

    /// The live-session count of `/metrics` lags by at most this.
    fn upkeep_period(&self) -> Option<Duration> {
        Some(Duration::from_secs(5))
    }

    fn upkeep(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            self.refresh_count().await?;
            Ok(())
        })
    }
}
