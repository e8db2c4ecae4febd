//! [`Numbers`]: where the numbering of a session's events stands once its channel
//! was evicted (the memory store; with Redis the count lives in Redis).
//!
//! A channel without readers may be evicted for another session's (at
//! `--max-streams` channels). Its session's events go on, unbuilt: here each is
//! counted, so that the channel made again for that session numbers on from where
//! its events are, and a `Last-Event-ID` from before the eviction is read in the
//! same numbering and answered with `lagged` and the exact count it missed.
//!
//! At most [`KEPT`] sessions are kept. Past it one is forgotten, and `floor` rises
//! above every number it gave: a channel made for a session not kept numbers from
//! `floor`, and a resume from below that gets `lagged` with `skipped: 0`
//! (unknown), never a silent gap.

use std::collections::HashMap;

use crate::server::store::SessionId;

/// Most evicted sessions whose numbering is kept (~50 bytes each).
pub(crate) const KEPT: usize = 65_536;

/// Where a channel's numbering starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Start {
    /// The number of its next event.
    pub(crate) next: u64,
    /// Events numbered below this one are not known to it: a resume from below
    /// cannot tell how many it missed.
    pub(crate) known_from: u64,
}

impl Start {
    /// A session never watched: numbered from 1.
    pub(crate) const FIRST: Self = Self {
        next: 1,
        known_from: 1,
    };
}

/// The numbering of evicted channels (see the module documentation).
#[derive(Debug)]
pub(crate) struct Numbers {
    kept: HashMap<SessionId, Start>,
    /// Above every number given by a channel whose numbering was forgotten.
    floor: u64,
}

impl Default for Numbers {
    fn default() -> Self {
        Self {
            kept: HashMap::new(),
            floor: 1,
        }
    }
}

impl Numbers {
    /// The channel of `id` was evicted at `start` (its next number, and what it
    /// knew).
    pub(crate) fn keep(&mut self, id: SessionId, start: Start) {
        if self.kept.len() >= KEPT && !self.kept.contains_key(&id) {
            if let Some(&gone) = self.kept.keys().next() {
                if let Some(forgotten) = self.kept.remove(&gone) {
                    self.floor = self.floor.max(forgotten.next + 1);
                }
            }
        }
        self.kept.insert(id, start);
    }

    /// Where a new channel of `id` starts; forgets `id`.
    pub(crate) fn take(&mut self, id: SessionId) -> Start {
        self.kept.remove(&id).unwrap_or(Start {
            next: self.floor,
            known_from: self.floor,
        })
    }

    /// Counts `n` events of `id` published while it has no channel; whether `id`
    /// is kept here.
    pub(crate) fn count(&mut self, id: SessionId, n: u64) -> bool {
        match self.kept.get_mut(&id) {
            Some(start) => {
                start.next = start.next.saturating_add(n);
                true
            }
            None => false,
        }
    }

    /// `id` is gone (deleted).
    pub(crate) fn forget(&mut self, id: SessionId) {
        self.kept.remove(&id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forgotten_session_raises_the_floor_above_its_numbers() {
        let mut numbers = Numbers::default();
        let ids: Vec<SessionId> = (0..=KEPT).map(|_| uuid::Uuid::new_v4()).collect();
        for (i, id) in ids.iter().enumerate() {
            numbers.keep(
                *id,
                Start {
                    next: 10 + i as u64,
                    known_from: 1,
                },
            );
        }
        assert_eq!(numbers.kept.len(), KEPT);
        let forgotten = ids
            .iter()
            .find(|id| !numbers.kept.contains_key(id))
            .expect("one");
        let start = numbers.take(*forgotten);
        assert!(
            start.known_from > 10 && start.next == start.known_from,
            "{start:?}"
        );
        assert!(numbers.count(ids[KEPT], 1));
        assert_eq!(numbers.take(ids[KEPT]).next, 10 + KEPT as u64 + 1);
    }
}
