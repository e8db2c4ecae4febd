//! [`StoreSettings`]: what opening a store needs; [`OpenError`]: why it cannot open.

use std::path::PathBuf;
use std::time::Duration;

use super::error::StoreError;
use super::spec::StoreSpec;
use crate::limits::Limits;

/// What opening a store needs: the backend and the bounds every backend keeps.
#[derive(Debug, Clone)]
pub struct StoreSettings {
    pub spec: StoreSpec,
    /// The limits a stored configuration is validated against when it is read back.
    pub limits: Limits,
    /// A session idle for this long is gone.
    pub ttl: Duration,
    /// Most live sessions (across every replica of a shared store).
    pub max_sessions: usize,
    /// Most live sessions per tenant, for a store that counts them itself
    /// ([`SessionStore::counts_tenant_sessions`]); `None`: no limit.
    pub max_sessions_per_tenant: Option<usize>,
    /// Bound on every call to a networked store.
    pub timeout: Duration,
    /// The CA (PEM) a `rediss://` store's certificate must chain to, instead of
    /// the public roots built in.
    pub redis_ca: Option<PathBuf>,
}

/// Why a store cannot be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The store cannot be set up (an invalid Redis URL, say).
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The store is set up so that it would lose sessions (an evicting Redis); the
    /// message says what to change.
    #[error("{0}")]
    Unsafe(String),
}
