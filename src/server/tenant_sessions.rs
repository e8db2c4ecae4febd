//! What tenants hold: live sessions per tenant (`--max-sessions-per-tenant`) and
//! hypotheses, per tenant (`--max-tenant-hypotheses`) and in all
//! (`--max-total-hypotheses`), the memory budget of the beliefs.
//!
//! The counts are kept beside the store, in this process: each session's last access
//! through this server and its |Φ|, expired after the store's TTL like the session
//! itself. With several replicas over one shared store each replica counts only the
//! sessions it created (docs/security.md); a store that keeps the per-tenant
//! session count itself (Redis, [`super::SessionStore::counts_tenant_sessions`])
//! enforces that limit instead, exactly across replicas.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use parking_lot::Mutex;

use super::error::ApiError;
use super::retry_after::retry_after_secs;
use super::store::SessionId;
use super::tenant::Tenant;

/// The limits a [`TenantSessions`] enforces.
#[derive(Debug, Clone, Copy)]
pub struct Quotas {
    /// Live sessions per tenant.
    pub sessions_per_tenant: usize,
    /// Hypotheses (the sum of |Φ|) held by one tenant's live sessions.
    pub hypotheses_per_tenant: usize,
    /// Hypotheses held by all live sessions.
    pub hypotheses: usize,
}

#[derive(Debug)]
pub struct TenantSessions {
    quotas: Quotas,
    ttl: Duration,
    state: Mutex<Held>,
}

#[derive(Debug, Default)]
struct Held {
    tenants: HashMap<Tenant, Sessions>,
    /// Hypotheses of every tenant's live and pending sessions.
    hypotheses: usize,
}

#[derive(Debug, Default)]
struct Sessions {
    /// Last access and |Φ| of each live session.
    live: HashMap<SessionId, (Instant, usize)>,
    /// Creations admitted whose id is not known yet.
    pending: usize,
    /// Hypotheses of `live` and `pending`.
    hypotheses: usize,
}

/// A creation admitted under the limits; [`TenantSessions::created`] or dropping it
/// (the creation failed) gives the place back.
#[must_use]
pub struct Admission<'a> {
    owner: &'a TenantSessions,
    tenant: Tenant,
    hypotheses: usize,
    done: bool,
}

impl TenantSessions {
    /// Sessions live for `ttl` after their last access.
    pub fn new(quotas: Quotas, ttl: Duration) -> Self {
        Self {
            quotas,
            ttl,
            state: Mutex::default(),
        }
    }

    /// Drops the expired sessions of `sessions`; returns the hypotheses freed.
    fn expire(&self, sessions: &mut Sessions, now: Instant) -> usize {
        let before = sessions.hypotheses;
        let ttl = self.ttl;
        let mut freed = 0;
        sessions.live.retain(|_, (touched, h)| {
            let live = now.duration_since(*touched) <= ttl;
            if !live {
                freed += *h;
            }
            live
        });
        sessions.hypotheses = before - freed;
        freed
    }

    /// Seconds until the least recently used of `sessions` expires.
    fn retry_after(&self, sessions: &Sessions, now: Instant) -> u64 {
        let oldest = sessions.live.values().map(|(t, _)| *t).min().unwrap_or(now);
        retry_after_secs(self.ttl.saturating_sub(now.duration_since(oldest)))
    }

    /// Admits one more session of `tenant` with `hypotheses` hypotheses, or refuses
    /// it: 429 past the tenant's session or hypothesis limit (with the time until
    /// the tenant's least recently used session expires), 503 past the server's
    /// hypothesis limit.
    pub fn admit(&self, tenant: &Tenant, hypotheses: usize) -> Result<Admission<'_>, ApiError> {
        let now = Instant::now();
        let mut guard = self.state.lock();
        let held = &mut *guard;
        let sessions = held.tenants.entry(tenant.clone()).or_default();
        held.hypotheses -= self.expire(sessions, now);
        if sessions.live.len() + sessions.pending >= self.quotas.sessions_per_tenant {
            return Err(ApiError::TenantSessionLimit {
                limit: self.quotas.sessions_per_tenant,
                retry_after: self.retry_after(sessions, now),
            });
        }
        if sessions.hypotheses + hypotheses > self.quotas.hypotheses_per_tenant {
            return Err(ApiError::TenantHypothesisLimit {
                limit: self.quotas.hypotheses_per_tenant,
                held: sessions.hypotheses,
                requested: hypotheses,
                retry_after: self.retry_after(sessions, now),
            });
        }
        if held.hypotheses + hypotheses > self.quotas.hypotheses {
            // Other tenants' expired sessions are dropped only now: a full sweep,
            // paid by creations near the limit alone.
            let mut freed = 0;
            for other in held.tenants.values_mut() {
                freed += self.expire(other, now);
            }
            held.hypotheses -= freed;
            if held.hypotheses + hypotheses > self.quotas.hypotheses {
                return Err(ApiError::HypothesisLimit {
                    limit: self.quotas.hypotheses,
                });
            }
        }
        let sessions = held.tenants.entry(tenant.clone()).or_default();
        sessions.pending += 1;
        sessions.hypotheses += hypotheses;
        held.hypotheses += hypotheses;
        Ok(Admission {
            owner: self,
            tenant: tenant.clone(),
            hypotheses,
            done: false,
        })
    }

    /// The admitted session was created as `id`.
    pub fn created(&self, mut admission: Admission<'_>, id: SessionId) {
        admission.done = true;
        let mut held = self.state.lock();
        let sessions = held.tenants.entry(admission.tenant.clone()).or_default();
        sessions.pending = sessions.pending.saturating_sub(1);
        sessions
            .live
            .insert(id, (Instant::now(), admission.hypotheses));
    }

    /// The session was used (its TTL starts again).
    pub fn touch(&self, tenant: &Tenant, id: SessionId) {
        if let Some(sessions) = self.state.lock().tenants.get_mut(tenant) {
            if let Some((touched, _)) = sessions.live.get_mut(&id) {
                *touched = Instant::now();
            }
        }
    }

    /// The session was deleted, or found gone.
    pub fn forget(&self, tenant: &Tenant, id: SessionId) {
        let mut guard = self.state.lock();
        let held = &mut *guard;
        if let Some(sessions) = held.tenants.get_mut(tenant) {
            if let Some((_, h)) = sessions.live.remove(&id) {
                sessions.hypotheses -= h;
                held.hypotheses -= h;
            }
        }
    }
}

impl Drop for Admission<'_> {
    fn drop(&mut self) {
        if !self.done {
            let mut guard = self.owner.state.lock();
            let held = &mut *guard;
            if let Some(sessions) = held.tenants.get_mut(&self.tenant) {
                sessions.pending = sessions.pending.saturating_sub(1);
                sessions.hypotheses -= self.hypotheses;
                held.hypotheses -= self.hypotheses;
            }
        }
    }
}
