//! [`StoreError`]: how a store call fails, whatever the backend.

/// A session id: a random UUID v4.
pub type SessionId = uuid::Uuid;

/// Why a store call failed; each maps to one answer ([`ApiError`](crate::server::ApiError)).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StoreError {
    /// No live session has this id (never created, deleted or expired).
    #[error("no session {0}")]
    NotFound(SessionId),
    /// The store holds as many live sessions as it may.
    #[error("the server holds its limit of {limit} live sessions")]
    Full {
        /// `--max-sessions`.
        limit: usize,
    },
    /// The tenant holds as many live sessions as it may (a store that counts them
    /// itself, [`SessionStore::counts_tenant_sessions`]); one expires in
    /// `retry_after` s at most.
    #[error("this tenant holds its limit of {limit} live sessions")]
    TenantFull {
        /// Live sessions a tenant may hold.
        limit: usize,
        /// Seconds until one of them expires at the latest.
        retry_after: u64,
    },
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
    Contended {
        /// The session.
        id: SessionId,
        /// Tries made before giving up.
        attempts: u32,
    },
}
