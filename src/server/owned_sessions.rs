//! One tenant's sessions: the session store as a request's tenant sees it.
//!
//! Another tenant's session is answered exactly as one that does not exist (404
//! `session-not-found`), so that a tenant cannot learn whether an id is in use; and
//! every answer of the store keeps the tenant's counts ([`TenantSessions`]) in step:
//! a session found is renewed there too, one found gone is forgotten.

use std::sync::Arc;

use super::error::ApiError;
use super::store::{Record, SessionId, SessionStore, StoreError};
use super::tenant::Tenant;
use super::tenant_sessions::{Admission, TenantSessions};

/// The sessions of `tenant` (see the module documentation).
#[derive(Clone, Copy)]
pub struct OwnedSessions<'a> {
    store: &'a Arc<dyn SessionStore>,
    counts: &'a TenantSessions,
    tenant: &'a Tenant,
}

impl<'a> OwnedSessions<'a> {
    pub fn new(
        store: &'a Arc<dyn SessionStore>,
        counts: &'a TenantSessions,
        tenant: &'a Tenant,
    ) -> Self {
        Self {
            store,
            counts,
            tenant,
        }
    }

    /// Admits one more session of `hypotheses` hypotheses under the tenant's limits
    /// ([`TenantSessions::admit`]); [`OwnedSessions::created`] takes the place.
    pub fn admit(&self, hypotheses: usize) -> Result<Admission<'a>, ApiError> {
        self.counts.admit(self.tenant, hypotheses)
    }

    /// The admitted session was created as `id`.
    pub fn created(&self, admission: Admission<'a>, id: SessionId) {
        self.counts.created(admission, id);
    }

    /// The record of session `id` when the tenant owns it, renewed in the counts.
    pub async fn get(&self, id: SessionId) -> Result<Record, ApiError> {
        let found = self.store.get(id).await;
        if let Err(StoreError::NotFound(_)) = &found {
            self.counts.forget(self.tenant, id);
        }
        let record = found?;
        check_owner(&record, self.tenant, id)?;
        self.counts.touch(self.tenant, id);
        Ok(record)
    }

    /// The store answered `answer` to a change of session `id`: it renewed the
    /// session whatever the change's own outcome, or found it gone.
    pub fn note<T>(&self, id: SessionId, answer: &Result<T, StoreError>) {
        match answer {
            Ok(_) => self.counts.touch(self.tenant, id),
            Err(StoreError::NotFound(_)) => self.counts.forget(self.tenant, id),
            Err(_) => {}
        }
    }

    /// Session `id` was deleted.
    pub fn deleted(&self, id: SessionId) {
        self.counts.forget(self.tenant, id);
    }
}

/// [`StoreError::NotFound`] unless `tenant` owns `record`: for use inside an update,
/// which runs on the record the store holds at that moment.
pub(crate) fn check_owner(record: &Record, tenant: &Tenant, id: SessionId) -> Result<(), ApiError> {
    if record.tenant == *tenant {
        Ok(())
    } else {
        Err(ApiError::Store(StoreError::NotFound(id)))
    }
}
