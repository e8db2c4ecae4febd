//! What the store keeps of one session: the [`Record`], and its serialisable form
//! [`StoredRecord`] (a configuration and a [`StoredState`]), restored by one path
//! whichever store kept it.

use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::error::StoreError;
use crate::limits::Limits;
use crate::model::session::LastApplied;
use crate::model::{self, Belief, Evidence, Session};
use crate::server::tenant::Tenant;
use crate::wire;

/// What the server keeps of one session: the effective wire configuration (as
/// `GET` returns it) and the model session built from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Shared, never changed after creation: an update clones the record as its
    /// draft, and should copy the belief, not the configuration.
    pub config: Arc<wire::SessionConfig>,
    /// The belief and the step rule's state.
    pub session: Session,
    /// The tenant that created the session and alone may use it.
    pub tenant: Tenant,
    /// When the session was created (wall clock, ms resolution).
    pub created: SystemTime,
}

impl Record {
    /// A new session's record, created now.
    pub fn new(config: Arc<wire::SessionConfig>, session: Session, tenant: Tenant) -> Self {
        Self {
            config,
            session,
            tenant,
            created: from_unix_ms(unix_ms(SystemTime::now())),
        }
    }

    /// Likelihood terms of one observation, |Φ|·|U^H|: what an update costs.
    pub fn work_per_observation(&self) -> usize {
        let config = self.session.config();
        config.space.len() * config.human.actions.len()
    }
}

/// A session's configuration, parsed and validated: both forms a [`Record`] holds.
/// It never changes after the session is created, so a store may keep it and
/// restore later states against it without validating again.
#[derive(Debug, Clone)]
pub struct ValidConfig {
    pub wire: Arc<wire::SessionConfig>,
    pub model: Arc<model::SessionConfig>,
}

impl ValidConfig {
    /// `wire` validated under `limits`; refused (as a backend failure) when a stored
    /// configuration no longer validates.
    pub fn validate(wire: wire::SessionConfig, limits: &Limits) -> Result<Self, StoreError> {
        let model = wire
            .validate(limits)
            .map_err(|e| StoreError::Backend(format!("stored config is invalid: {e}")))?;
        Ok(Self {
            wire: Arc::new(wire),
            model,
        })
    }

    /// A stored configuration in JSON, parsed and validated.
    pub fn from_json(json: &[u8], limits: &Limits) -> Result<Self, StoreError> {
        let wire: wire::SessionConfig = serde_json::from_slice(json)
            .map_err(|e| StoreError::Backend(format!("corrupt stored config: {e}")))?;
        Self::validate(wire, limits)
    }
}

/// The serialisable form of a [`Record`]: everything [`Session::restore`] needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredRecord {
    /// The effective configuration, from which the model session is rebuilt.
    pub config: wire::SessionConfig,
    /// Everything that changed since creation.
    #[serde(flatten)]
    pub state: StoredState,
}

/// What changes in a record after creation (and its owner): the belief, the
/// observation count, the last applied request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredState {
    /// The belief over Φ, row-major.
    pub belief: Vec<f64>,
    /// Observations applied so far.
    pub observations: u64,
    pub last: Option<StoredLastApplied>,
    /// [`Record::tenant`]; absent in records stored before tenants existed, which
    /// belong to the open tenant.
    #[serde(default)]
    pub tenant: Tenant,
    /// [`Record::created`], ms since the Unix epoch; 0 (unknown) in records stored
    /// before it was kept, which restore as created when first read.
    #[serde(default)]
    pub created_ms: u64,
    /// The residual state of the fit test and the evidence weight; absent in records
    /// stored before it was kept, which restore with none.
    #[serde(default)]
    pub evidence: StoredEvidence,
}

/// [`Evidence`], serialisable.
/// A record of the AR(1) estimator's time (its fields `last`, `cross`,
/// `lagged_squares`) reads with fresh sums and its window.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct StoredEvidence {
    pub batch_squares: f64,
    pub batch_spread: f64,
    pub window: Vec<f64>,
    pub out_of_grid: u64,
}

impl From<&Evidence> for StoredEvidence {
    fn from(e: &Evidence) -> Self {
        Self {
            batch_squares: e.batch_squares,
            batch_spread: e.batch_spread,
            window: e.window.iter().copied().collect(),
            out_of_grid: e.out_of_grid,
        }
    }
}

impl From<StoredEvidence> for Evidence {
    fn from(e: StoredEvidence) -> Self {
        Self {
            batch_squares: e.batch_squares,
            batch_spread: e.batch_spread,
            window: e.window.into(),
            out_of_grid: e.out_of_grid,
        }
    }
}

/// `t` in ms since the Unix epoch (0 before it).
pub(crate) fn unix_ms(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

/// The time `ms` after the Unix epoch.
pub(crate) fn from_unix_ms(ms: u64) -> SystemTime {
    UNIX_EPOCH + Duration::from_millis(ms)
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
        Self {
            config: (*record.config).clone(),
            state: StoredState::from(record),
        }
    }
}

impl From<&Record> for StoredState {
    fn from(record: &Record) -> Self {
        let s = &record.session;
        Self {
            belief: s.belief().probs().to_vec(),
            observations: s.observations(),
            last: s.last_applied().map(|l| StoredLastApplied {
                step: l.step,
                fingerprint: l.fingerprint,
                jsd_step: l.jsd_step,
            }),
            tenant: record.tenant.clone(),
            created_ms: unix_ms(record.created),
            evidence: StoredEvidence::from(s.evidence()),
        }
    }
}

impl StoredState {
    /// The record of this state under `config`; refused (as a backend failure) when
    /// the belief does not have |Φ| entries.
    pub fn restore(self, config: &ValidConfig) -> Result<Record, StoreError> {
        if self.belief.len() != config.model.space.len() {
            return Err(StoreError::Backend(format!(
                "stored belief has {} entries, |Φ| = {}",
                self.belief.len(),
                config.model.space.len()
            )));
        }
        let last = self.last.map(|l| LastApplied {
            step: l.step,
            fingerprint: l.fingerprint,
            jsd_step: l.jsd_step,
        });
        let session = Session::restore(
            Arc::clone(&config.model),
            Belief::from_probs_unchecked(self.belief),
            self.observations,
            last,
        )
        .with_evidence(self.evidence.into());
        let created = match self.created_ms {
            0 => SystemTime::now(),
            ms => from_unix_ms(ms),
        };
        Ok(Record {
            config: Arc::clone(&config.wire),
            session,
            tenant: self.tenant,
            created,
        })
    }
}

impl StoredRecord {
    /// The record again; refused (as a backend failure) when the stored config no
    /// longer validates under `limits` or the belief does not have |Φ| entries.
    pub fn restore(self, limits: &Limits) -> Result<Record, StoreError> {
        self.state
            .restore(&ValidConfig::validate(self.config, limits)?)
    }
}
