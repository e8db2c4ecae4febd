//! The per-tenant limit of live sessions (`--max-sessions-per-tenant`).
//!
//! The count is kept beside the store, in this process: each session's last access
//! through this server, expired after the store's TTL like the session itself. With
//! several replicas over one shared store each replica counts only the sessions it
//! created (docs/security.md).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use parking_lot::Mutex;

use super::access::{retry_after_secs, Tenant};
use super::error::ApiError;
use super::store::SessionId;

#[derive(Debug)]
pub struct TenantSessions {
    limit: usize,
    ttl: Duration,
    tenants: Mutex<HashMap<Tenant, Sessions>>,
}

#[derive(Debug, Default)]
struct Sessions {
    /// Last access of each live session.
    live: HashMap<SessionId, Instant>,
    /// Creations admitted whose id is not known yet.
    pending: usize,
}

/// A creation admitted under the limit; [`TenantSessions::created`] or dropping it
/// (the creation failed) gives the place back.
#[must_use]
pub struct Admission<'a> {
    owner: &'a TenantSessions,
    tenant: Tenant,
    done: bool,
}

impl TenantSessions {
    /// At most `limit` live sessions per tenant, each live for `ttl` after its last
    /// access.
    pub fn new(limit: usize, ttl: Duration) -> Self {
        Self {
            limit,
            ttl,
            tenants: Mutex::default(),
        }
    }

    /// Admits one more session of `tenant`, or refuses it with 429 and the time
    /// until the tenant's least recently used session expires.
    pub fn admit(&self, tenant: &Tenant) -> Result<Admission<'_>, ApiError> {
        let now = Instant::now();
        let mut tenants = self.tenants.lock();
        let sessions = tenants.entry(tenant.clone()).or_default();
        sessions
            .live
            .retain(|_, touched| now.duration_since(*touched) <= self.ttl);
        if sessions.live.len() + sessions.pending >= self.limit {
            let oldest = sessions.live.values().min().copied().unwrap_or(now);
            let wait = self.ttl.saturating_sub(now.duration_since(oldest));
            return Err(ApiError::TenantSessionLimit {
                limit: self.limit,
                retry_after: retry_after_secs(wait),
            });
        }
        sessions.pending += 1;
        Ok(Admission {
            owner: self,
            tenant: tenant.clone(),
            done: false,
        })
    }

    /// The admitted session was created as `id`.
    pub fn created(&self, mut admission: Admission<'_>, id: SessionId) {
        admission.done = true;
        let mut tenants = self.tenants.lock();
        let sessions = tenants.entry(admission.tenant.clone()).or_default();
        sessions.pending = sessions.pending.saturating_sub(1);
        sessions.live.insert(id, Instant::now());
    }

    /// The session was used (its TTL starts again).
    pub fn touch(&self, tenant: &Tenant, id: SessionId) {
        if let Some(sessions) = self.tenants.lock().get_mut(tenant) {
            if let Some(touched) = sessions.live.get_mut(&id) {
                *touched = Instant::now();
            }
        }
    }

    /// The session was deleted, or found gone.
    pub fn forget(&self, tenant: &Tenant, id: SessionId) {
        if let Some(sessions) = self.tenants.lock().get_mut(tenant) {
            sessions.live.remove(&id);
        }
    }
}

impl Drop for Admission<'_> {
    fn drop(&mut self) {
        if !self.done {
            if let Some(sessions) = self.owner.tenants.lock().get_mut(&self.tenant) {
                sessions.pending = sessions.pending.saturating_sub(1);
            }
        }
    }
}
