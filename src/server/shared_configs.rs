//! One copy of a configuration per distinct configuration, not per session: a fleet
//! creates thousands of sessions with the same body, and each copy (the wire form,
//! the validated model form and its |Φ| hypotheses) is 3.6 KiB at |Φ| 30, four
//! fifths of a session (measured with `examples/session_bytes.rs`).
//!
//! The table keeps weak references: a configuration lives as long as a session (or a
//! request) holds it, and the entries of configurations no longer held are dropped
//! whenever the table has doubled since it was last pruned, so that it holds at most
//! about twice the live configurations.

use std::collections::HashMap;
use std::sync::{Arc, Weak};

use crate::limits::Limits;
use crate::model::{self, HumanParams, Session};
use crate::wire::{self, ValidationErrors};

/// A validated configuration, as sessions share it.
#[derive(Debug, Clone)]
pub(crate) struct SharedConfig {
    pub(crate) wire: Arc<wire::SessionConfig>,
    pub(crate) model: Arc<model::SessionConfig>,
    pub(crate) hypotheses: Arc<[HumanParams]>,
}

impl SharedConfig {
    /// A new session of this configuration.
    pub(crate) fn session(&self) -> Session {
        Session::new_shared(Arc::clone(&self.model), Arc::clone(&self.hypotheses))
    }
}

struct Entry {
    wire: Weak<wire::SessionConfig>,
    model: Weak<model::SessionConfig>,
    hypotheses: Weak<[HumanParams]>,
}

impl Entry {
    fn upgrade(&self) -> Option<SharedConfig> {
        Some(SharedConfig {
            wire: self.wire.upgrade()?,
            model: self.model.upgrade()?,
            hypotheses: self.hypotheses.upgrade()?,
        })
    }
}

/// The live configurations by their JSON form.
#[derive(Default)]
pub(crate) struct SharedConfigs {
    table: parking_lot::Mutex<Table>,
}

#[derive(Default)]
struct Table {
    entries: HashMap<String, Entry>,
    /// The table is pruned when it reaches this many entries.
    prune_at: usize,
}

/// The fewest entries a prune leaves room for.
const MIN_PRUNE_AT: usize = 64;

impl std::fmt::Debug for SharedConfigs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SharedConfigs")
            .field("entries", &self.table.lock().entries.len())
            .finish()
    }
}

impl SharedConfigs {
    /// `config` validated under `limits`, the copy already held for an equal
    /// configuration if there is one. Validation depends on the configuration and
    /// the limits alone, and `limits` are the server's for its whole life, so an
    /// equal configuration validates to an equal result.
    pub(crate) fn get(
        &self,
        config: wire::SessionConfig,
        limits: &Limits,
    ) -> Result<SharedConfig, ValidationErrors> {
        // Equal JSON is equal configurations: every number is written so that it
        // reads back to itself.
        let key = serde_json::to_string(&config).ok();
        if let Some(shared) = key
            .as_ref()
            .and_then(|key| self.table.lock().entries.get(key)?.upgrade())
        {
            return Ok(shared);
        }
        let model = config.validate(limits)?;
        let shared = SharedConfig {
            hypotheses: model.hypotheses().into(),
            wire: Arc::new(config),
            model,
        };
        if let Some(key) = key {
            let mut table = self.table.lock();
            if table.entries.len() >= table.prune_at {
                table.entries.retain(|_, e| e.wire.strong_count() > 0);
                table.prune_at = (2 * table.entries.len()).max(MIN_PRUNE_AT);
            }
            table.entries.insert(
                key,
                Entry {
                    wire: Arc::downgrade(&shared.wire),
                    model: Arc::downgrade(&shared.model),
                    hypotheses: Arc::downgrade(&shared.hypotheses),
                },
            );
        }
        Ok(shared)
    }

    /// Entries held, live or not yet pruned.
    #[cfg(test)]
    fn len(&self) -> usize {
        self.table.lock().entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(count: u64) -> wire::SessionConfig {
        serde_json::from_value(serde_json::json!({
            "parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": count}]
        }))
        .expect("a config")
    }

    #[test]
    fn sessions_of_one_configuration_share_one_copy() {
        let configs = SharedConfigs::default();
        let limits = Limits::default();
        let a = configs.get(config(30), &limits).expect("valid");
        let b = configs.get(config(30), &limits).expect("valid");
        assert!(Arc::ptr_eq(&a.wire, &b.wire));
        assert!(Arc::ptr_eq(&a.model, &b.model));
        assert!(Arc::ptr_eq(&a.hypotheses, &b.hypotheses));
        let (s, t) = (a.session(), b.session());
        assert!(Arc::ptr_eq(s.shared_hypotheses(), t.shared_hypotheses()));
        assert_eq!(
            s,
            Session::new(config(30).validate(&limits).expect("valid"))
        );
        let other = configs.get(config(29), &limits).expect("valid");
        assert!(!Arc::ptr_eq(&a.model, &other.model));
        assert_eq!(other.hypotheses.len(), 29);
    }

    #[test]
    fn an_invalid_configuration_is_refused_every_time() {
        let configs = SharedConfigs::default();
        let limits = Limits::default();
        assert!(configs.get(config(0), &limits).is_err());
        assert!(configs.get(config(0), &limits).is_err());
        assert_eq!(configs.len(), 0);
    }

    #[test]
    fn configurations_no_longer_held_are_pruned() {
        let configs = SharedConfigs::default();
        let limits = Limits::default();
        let kept = configs.get(config(1), &limits).expect("valid");
        for count in 2..=10 * MIN_PRUNE_AT as u64 {
            drop(configs.get(config(count), &limits).expect("valid"));
        }
        assert!(configs.len() <= MIN_PRUNE_AT, "{} entries", configs.len());
        let again = configs.get(config(1), &limits).expect("valid");
        assert!(Arc::ptr_eq(&kept.model, &again.model));
    }
}
