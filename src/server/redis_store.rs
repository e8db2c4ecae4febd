//! A [`SessionStore`] in Redis: sessions shared by every replica that names the same
//! Redis, kept across restarts of the server.
//!
//! # Layout
//!
//! - `coax:session:{id}`, a hash: `v` the record's version (an integer, 1 at
//!   creation, +1 per write), `c` the wire configuration as JSON (written once, and
//!   read and validated once per process: it never changes), `s` the state (belief,
//!   observation count, [`LastApplied`]) in the binary form of [`encode_state`]. The
//!   key expires after the TTL; every access renews it.
//! - `coax:sessions`, a sorted set: session id → the key's expiry time (ms, Redis'
//!   clock). It counts live sessions for the session limit and `/metrics` without
//!   `SCAN`; expired members are pruned on every create and every count refresh.
//!
//! # Updates
//!
//! [`SessionStore::update_with`] is optimistic: read `v` and the record, run the
//! update locally (on the blocking pool), then write with a Lua compare-and-set that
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

use std::collections::HashMap;
use std::hash::{BuildHasher, Hasher};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Weak};
use std::time::Duration;

use redis::aio::{ConnectionManager, ConnectionManagerConfig};
use redis::{RedisError, RetryMethod, Script};

use super::store::{
    Record, SessionId, SessionStore, StoreError, StoreFuture, StoredLastApplied, StoredRecord,
    Update,
};
use crate::limits::Limits;
use crate::model::session::LastApplied;
use crate::model::{self, Belief, Session};
use crate::wire;

/// Tries of one update before it is refused as [`StoreError::Contended`].
pub const MAX_ATTEMPTS: u32 = 32;

const INDEX_KEY: &str = "coax:sessions";

fn session_key(id: SessionId) -> String {
    format!("coax:session:{id}")
}

/// The prefix of `coax:tenant:{tenant}`, a sorted set like the index: the tenant's
/// live sessions → expiry (ms), for the per-tenant limit across replicas.
const TENANT_PREFIX: &str = "coax:tenant:";

/// Creates a session unless a limit is reached. KEYS: session, index, the tenant's
/// index. ARGV: config, state, ttl ms, limit, id, tenant limit (0: none), tenant.
/// Returns `{live count after, 0}`, `{-1, 0}` when full, `{-2, 0}` when the id is
/// taken, `{-3, ms until the tenant's oldest session expires}` when the tenant is
/// at its limit.
static CREATE: LazyLock<Script> = LazyLock::new(|| {
    Script::new(
        // A flagged script (Redis 7): refused whole, before it runs, while Redis
        // is out of memory, so that a create never half-writes.
        r"#!lua
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
redis.call('ZREMRANGEBYSCORE', KEYS[2], '-inf', now)
local live = redis.call('ZCARD', KEYS[2])
if live >= tonumber(ARGV[4]) then return {-1, 0} end
redis.call('ZREMRANGEBYSCORE', KEYS[3], '-inf', now)
local tenant_limit = tonumber(ARGV[6])
if tenant_limit > 0 and redis.call('ZCARD', KEYS[3]) >= tenant_limit then
  local oldest = redis.call('ZRANGE', KEYS[3], 0, 0, 'WITHSCORES')
  return {-3, math.max(0, tonumber(oldest[2]) - now)}
end
if redis.call('EXISTS', KEYS[1]) == 1 then return {-2, 0} end
redis.call('HSET', KEYS[1], 'v', 1, 'c', ARGV[1], 's', ARGV[2], 't', ARGV[7])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
redis.call('ZADD', KEYS[2], now + tonumber(ARGV[3]), ARGV[5])
redis.call('ZADD', KEYS[3], now + tonumber(ARGV[3]), ARGV[5])
return {live + 1, 0}
",
    )
});

/// Reads a session and renews its expiry (in the index and its tenant's). KEYS:
/// session, index. ARGV: ttl ms, id, `1` to include the configuration, the tenant
/// index prefix. Returns nil, or `[version, config or nil, state]`.
static LOAD: LazyLock<Script> = LazyLock::new(|| {
    Script::new(
        // Reads, and renews expiries, which takes no memory: allowed out of memory.
        r"#!lua flags=allow-oom
local r
if ARGV[3] == '1' then
  r = redis.call('HMGET', KEYS[1], 'v', 'c', 's')
else
  local vs = redis.call('HMGET', KEYS[1], 'v', 's')
  r = {vs[1], false, vs[2]}
end
if not r[1] then return false end
redis.call('PEXPIRE', KEYS[1], ARGV[1])
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
redis.call('ZADD', KEYS[2], 'XX', now + tonumber(ARGV[1]), ARGV[2])
local tenant = redis.call('HGET', KEYS[1], 't')
if tenant then
  redis.call('ZADD', ARGV[4] .. tenant, 'XX', now + tonumber(ARGV[1]), ARGV[2])
end
return r
",
    )
});

/// Writes the state if the version is still the one read. KEYS: session, index.
/// ARGV: expected version, state, ttl ms, id, the tenant index prefix. Returns 1
/// written, 0 conflict, -1 gone.
static COMPARE_AND_SET: LazyLock<Script> = LazyLock::new(|| {
    Script::new(
        // Refused whole while Redis is out of memory, like `CREATE`.
        r"#!lua
local v = redis.call('HGET', KEYS[1], 'v')
if not v then return -1 end
if v ~= ARGV[1] then return 0 end
redis.call('HINCRBY', KEYS[1], 'v', 1)
redis.call('HSET', KEYS[1], 's', ARGV[2])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
redis.call('ZADD', KEYS[2], 'XX', now + tonumber(ARGV[3]), ARGV[4])
local tenant = redis.call('HGET', KEYS[1], 't')
if tenant then
  redis.call('ZADD', ARGV[5] .. tenant, 'XX', now + tonumber(ARGV[3]), ARGV[4])
end
return 1
",
    )
});

/// Deletes a session. KEYS: session, index. ARGV: id, the tenant index prefix.
/// Returns 1 deleted, 0 absent.
static DELETE: LazyLock<Script> = LazyLock::new(|| {
    Script::new(
        // Frees memory: allowed out of memory.
        r"#!lua flags=allow-oom
local tenant = redis.call('HGET', KEYS[1], 't')
if tenant then redis.call('ZREM', ARGV[2] .. tenant, ARGV[1]) end
local n = redis.call('DEL', KEYS[1])
redis.call('ZREM', KEYS[2], ARGV[1])
return n
",
    )
});

/// Prunes expired members of the index and counts the rest. KEYS: index.
static COUNT: LazyLock<Script> = LazyLock::new(|| {
    Script::new(
        // Prunes: allowed out of memory.
        r"#!lua flags=allow-oom
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', now)
return redis.call('ZCARD', KEYS[1])
",
    )
});

/// Most configurations [`RedisStore`] keeps parsed; past it the cache starts over.
const CONFIG_CACHE_ENTRIES: usize = 65_536;

/// A session's configuration, parsed and validated: it never changes after the
/// session is created (and ids are never reused), so each process does this once
/// per session and then reads only the version and the state from Redis.
struct Config {
    wire: Arc<wire::SessionConfig>,
    model: Arc<model::SessionConfig>,
}

/// Sessions in Redis (see the module documentation).
pub struct RedisStore {
    connection: ConnectionManager,
    configs: parking_lot::Mutex<HashMap<SessionId, Arc<Config>>>,
    limits: Limits,
    ttl: Duration,
    max_sessions: usize,
    /// The per-tenant limit, counted in Redis (`coax:tenant:{tenant}`).
    max_sessions_per_tenant: Option<usize>,
    /// Bound on every Redis call.
    timeout: Duration,
    /// Live sessions as last counted ([`RedisStore::refresh_count`]).
    live: AtomicUsize,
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
        let client = redis::Client::open(url)
            .map_err(|e| StoreError::Backend(format!("invalid Redis URL: {e}")))?;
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
        })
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
                redis::cmd("CONFIG")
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
                tracing::warn!(error = %e, "cannot read Redis' maxmemory-policy; it must be noeviction");
                Ok(())
            }
        }
    }

    /// Recounts live sessions every `period` until the store is dropped.
    pub fn spawn_counter(self: &Arc<Self>, period: Duration) -> tokio::task::JoinHandle<()> {
        let store: Weak<Self> = Arc::downgrade(self);
        tokio::spawn(async move {
            let mut ticks = tokio::time::interval(period);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                ticks.tick().await;
                let Some(store) = store.upgrade() else { return };
                if let Err(e) = store.refresh_count().await {
                    tracing::debug!(error = %e, "cannot count live sessions");
                }
            }
        })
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
        let (belief, observations, last, tenant) = decode_state(&state)?;
        if belief.len() != config.model.space.len() {
            return Err(StoreError::Backend(format!(
                "stored belief has {} entries, |Φ| = {}",
                belief.len(),
                config.model.space.len()
            )));
        }
        let last = last.map(|l| LastApplied {
            step: l.step,
            fingerprint: l.fingerprint,
            jsd_step: l.jsd_step,
        });
        let session = Session::restore(
            Arc::clone(&config.model),
            Belief::from_probs_unchecked(belief),
            observations,
            last,
        );
        let record = Record {
            config: Arc::clone(&config.wire),
            tenant,
            session,
        };
        Ok((version, record))
    }

    /// Parses and validates a stored configuration, and keeps it.
    fn parse_config(&self, id: SessionId, json: &[u8]) -> Result<Arc<Config>, StoreError> {
        let wire: wire::SessionConfig = serde_json::from_slice(json)
            .map_err(|e| StoreError::Backend(format!("corrupt stored config: {e}")))?;
        let model = wire
            .validate(&self.limits)
            .map_err(|e| StoreError::Backend(format!("stored config is invalid: {e}")))?;
        let config = Arc::new(Config {
            wire: Arc::new(wire),
            model,
        });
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
        let state = encode_state(&StoredRecord::from(record));
        let mut invocation = COMPARE_AND_SET.key(session_key(id));
        invocation
            .key(INDEX_KEY)
            .arg(version)
            .arg(state)
            .arg(self.ttl_ms())
            .arg(id.to_string())
            .arg(TENANT_PREFIX);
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
    // A stored value that does not convert (a corrupt version field, say) stays
    // corrupt whatever the retry: a 500, logged, rather than a retryable 503.
    if matches!(
        e.kind(),
        redis::ErrorKind::Parse | redis::ErrorKind::UnexpectedReturnType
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

/// Format 1 had no tenant; format 2 adds it (format 1 reads as the open tenant).
const STATE_FORMAT: u8 = 2;

/// The state of a record in a compact binary form that keeps every f64 bit for bit:
/// format byte (2), the owning tenant (u16 length + UTF-8), observations (u64), a flag
/// byte for [`StoredLastApplied`] and, if set, its step (u64), fingerprint (u64) and
/// `jsd_step` (f64), then the belief as f64 — all little-endian.
pub fn encode_state(record: &StoredRecord) -> Vec<u8> {
    let tenant = record.tenant.as_bytes();
    let tenant = &tenant[..tenant.len().min(usize::from(u16::MAX))];
    let mut out = Vec::with_capacity(36 + tenant.len() + 8 * record.belief.len());
    out.push(STATE_FORMAT);
    out.extend_from_slice(&(tenant.len() as u16).to_le_bytes());
    out.extend_from_slice(tenant);
    out.extend_from_slice(&record.observations.to_le_bytes());
    match record.last {
        None => out.push(0),
        Some(last) => {
            out.push(1);
            out.extend_from_slice(&last.step.to_le_bytes());
            out.extend_from_slice(&last.fingerprint.to_le_bytes());
            out.extend_from_slice(&last.jsd_step.to_bits().to_le_bytes());
        }
    }
    for p in &record.belief {
        out.extend_from_slice(&p.to_bits().to_le_bytes());
    }
    out
}

/// The stored record of a configuration (JSON) and a state ([`encode_state`]).
pub fn decode(config: &[u8], state: &[u8]) -> Result<StoredRecord, StoreError> {
    let config: wire::SessionConfig = serde_json::from_slice(config)
        .map_err(|e| StoreError::Backend(format!("corrupt stored config: {e}")))?;
    let (belief, observations, last, tenant) = decode_state(state)?;
    Ok(StoredRecord {
        config,
        tenant,
        belief,
        observations,
        last,
    })
}

/// Belief, observation count, last applied request and tenant of a state
/// ([`encode_state`]).
type State = (Vec<f64>, u64, Option<StoredLastApplied>, String);

fn decode_state(state: &[u8]) -> Result<State, StoreError> {
    let corrupt = |what: &str| StoreError::Backend(format!("corrupt stored session: {what}"));
    let mut rest = state;
    let mut take = |n: usize| -> Result<&[u8], StoreError> {
        if rest.len() < n {
            return Err(corrupt("state is truncated"));
        }
        let (head, tail) = rest.split_at(n);
        rest = tail;
        Ok(head)
    };
    let word = |bytes: &[u8]| u64::from_le_bytes(bytes.try_into().expect("8 bytes"));
    let tenant = match take(1)? {
        [1] => String::new(),
        [STATE_FORMAT] => {
            let len = u16::from_le_bytes(take(2)?.try_into().expect("2 bytes"));
            String::from_utf8(take(usize::from(len))?.to_vec())
                .map_err(|_| corrupt("tenant is not UTF-8"))?
        }
        _ => return Err(corrupt("unknown state format")),
    };
    let observations = word(take(8)?);
    let last = match take(1)? {
        [0] => None,
        [1] => Some(StoredLastApplied {
            step: word(take(8)?),
            fingerprint: word(take(8)?),
            jsd_step: f64::from_bits(word(take(8)?)),
        }),
        _ => return Err(corrupt("bad flag")),
    };
    if rest.len() % 8 != 0 {
        return Err(corrupt("belief is not a whole number of f64"));
    }
    let belief = rest
        .chunks_exact(8)
        .map(|b| f64::from_bits(word(b)))
        .collect();
    Ok((belief, observations, last, tenant))
}

impl SessionStore for RedisStore {
    fn create(&self, record: Record) -> StoreFuture<'_, SessionId> {
        Box::pin(async move {
            let stored = StoredRecord::from(&record);
            let config = serde_json::to_vec(&stored.config)
                .map_err(|e| StoreError::Backend(format!("cannot serialise config: {e}")))?;
            let state = encode_state(&stored);
            loop {
                let id = uuid::Uuid::new_v4();
                let mut invocation = CREATE.key(session_key(id));
                invocation
                    .key(INDEX_KEY)
                    .key(format!("{TENANT_PREFIX}{}", record.tenant))
                    .arg(&config)
                    .arg(&state)
                    .arg(self.ttl_ms())
                    .arg(self.max_sessions)
                    .arg(id.to_string())
                    .arg(self.max_sessions_per_tenant.unwrap_or(0))
                    .arg(&record.tenant);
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
                            retry_after: super::access::retry_after_secs(Duration::from_millis(
                                wait_ms,
                            )),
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
                .arg(TENANT_PREFIX);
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
                let (version, record) = self.load(id).await?;
                let (returned, record, commit) = tokio::task::spawn_blocking(move || {
                    let mut record = record;
                    let commit = update(&mut record);
                    (update, record, commit)
                })
                .await
                .map_err(|e| StoreError::Backend(format!("session update panicked: {e}")))?;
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

    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let _: String = self
                .call(redis::cmd("PING").query_async(&mut self.conn()))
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
}
