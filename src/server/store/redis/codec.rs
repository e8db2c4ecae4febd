//! The binary form of a [`StoredState`] in Redis (the `s` field of a session's hash),
//! which keeps every f64 bit for bit.
//!
//! Format 5: format byte (5), the owning tenant (u16 length + UTF-8), the creation
//! time (u64, ms since the Unix epoch), observations (u64), a flag byte for
//! [`StoredLastApplied`] and, if set, its step (u64), fingerprint (u64) and
//! `jsd_step` (f64), then |Φ| (u32) and the belief as f64, then the residual state
//! ([`StoredEvidence`]): the two batch sums (f64 each), the out-of-grid count (u64)
//! and the window (u32 length, f64s) — all little-endian.
//! Format 4 kept the AR(1) estimator's state in place of the sums (a flag byte, an
//! optional f64 and two f64s); it reads with its window, its out-of-grid count and
//! fresh sums. Format 3 is format 4 without |Φ| and the residual state (the
//! belief is the rest; it reads with no residuals). Format 2 is
//! format 3 without the creation time (it reads as unknown, 0); format 1, written
//! before tenants existed, is format 2 without the tenant: it reads as the open
//! tenant's.
//!
//! The head alone (the state up to |Φ|, or up to the belief in formats 1-3,
//! [`encode_head`]) is also kept in its own field (`h`), so that a listing reads
//! only that, whatever the belief's size; [`decode_summary`] reads it (or a whole
//! state of any format: it stops at the head).

use crate::server::store::{
    StoreError, StoredEvidence, StoredLastApplied, StoredRecord, StoredState,
};
use crate::server::tenant::Tenant;
use crate::wire;

/// The format [`encode_state`] writes.
const STATE_FORMAT: u8 = 5;
/// The format with the AR(1) estimator's residual state, still read.
const STATE_FORMAT_AR1: u8 = 4;
/// The format without the residual state, still read.
const STATE_FORMAT_NO_EVIDENCE: u8 = 3;
/// The format without a creation time, still read.
const STATE_FORMAT_UNDATED: u8 = 2;
/// The format without a tenant, still read.
const STATE_FORMAT_UNTENANTED: u8 = 1;

/// `state` in its binary form (see the module documentation): its head
/// ([`encode_head`]), then |Φ|, the belief and the residual state.
pub fn encode_state(state: &StoredState) -> Vec<u8> {
    let e = &state.evidence;
    // |Φ|, the two sums, the out-of-grid count, the window's length.
    let mut out = encode_head_with_room(state, 32 + 8 * (state.belief.len() + e.window.len()));
    out.extend_from_slice(&(state.belief.len() as u32).to_le_bytes());
    for p in &state.belief {
        out.extend_from_slice(&p.to_bits().to_le_bytes());
    }
    out.extend_from_slice(&e.batch_squares.to_bits().to_le_bytes());
    out.extend_from_slice(&e.batch_spread.to_bits().to_le_bytes());
    out.extend_from_slice(&e.out_of_grid.to_le_bytes());
    out.extend_from_slice(&(e.window.len() as u32).to_le_bytes());
    for z in &e.window {
        out.extend_from_slice(&z.to_bits().to_le_bytes());
    }
    out
}

/// The head of `state` (everything before |Φ|), as [`encode_state`] begins: what
/// a listing reads.
pub fn encode_head(state: &StoredState) -> Vec<u8> {
    encode_head_with_room(state, 0)
}

/// The head, in a buffer with `room` more bytes reserved.
fn encode_head_with_room(state: &StoredState, room: usize) -> Vec<u8> {
    let tenant = state.tenant.as_str().as_bytes();
    let tenant = &tenant[..tenant.len().min(usize::from(u16::MAX))];
    let mut out = Vec::with_capacity(44 + tenant.len() + room);
    out.push(STATE_FORMAT);
    out.extend_from_slice(&(tenant.len() as u16).to_le_bytes());
    out.extend_from_slice(tenant);
    out.extend_from_slice(&state.created_ms.to_le_bytes());
    out.extend_from_slice(&state.observations.to_le_bytes());
    match state.last {
        None => out.push(0),
        Some(last) => {
            out.push(1);
            out.extend_from_slice(&last.step.to_le_bytes());
            out.extend_from_slice(&last.fingerprint.to_le_bytes());
            out.extend_from_slice(&last.jsd_step.to_bits().to_le_bytes());
        }
    }
    out
}

/// The head of a stored state: everything but the belief.
#[derive(Debug, Clone, PartialEq)]
pub struct StateHead {
    /// The session's owner.
    pub tenant: Tenant,
    /// When it was created, ms since the Unix epoch.
    pub created_ms: u64,
    /// Observations applied so far.
    pub observations: u64,
    /// The last request applied (the step rule's memory); `None` before the first.
    pub last: Option<StoredLastApplied>,
}

/// The state of its binary form ([`encode_state`], or format 1 or 2); refused (as
/// a backend failure) when it is truncated or malformed.
pub fn decode_state(state: &[u8]) -> Result<StoredState, StoreError> {
    let (head, rest) = decode_head(state)?;
    let (belief, evidence) = if state[0] == STATE_FORMAT || state[0] == STATE_FORMAT_AR1 {
        decode_tail(rest, state[0])?
    } else {
        if rest.len() % 8 != 0 {
            return Err(corrupt("belief is not a whole number of f64"));
        }
        (floats(rest), StoredEvidence::default())
    };
    Ok(StoredState {
        belief,
        observations: head.observations,
        last: head.last,
        tenant: head.tenant,
        created_ms: head.created_ms,
        evidence,
    })
}

/// Format 5's (or 4's) belief and residual state.
fn decode_tail(mut rest: &[u8], format: u8) -> Result<(Vec<f64>, StoredEvidence), StoreError> {
    let mut take = |n: usize| -> Result<&[u8], StoreError> {
        if rest.len() < n {
            return Err(corrupt("state is truncated"));
        }
        let (head, tail) = rest.split_at(n);
        rest = tail;
        Ok(head)
    };
    let count = |b: &[u8]| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize;
    let n = count(take(4)?);
    let belief = floats(take(n.checked_mul(8).ok_or_else(|| corrupt("|Φ|"))?)?);
    let (batch_squares, batch_spread) = if format == STATE_FORMAT_AR1 {
        match take(1)? {
            [0] => {}
            [1] => drop(take(8)?),
            _ => return Err(corrupt("bad flag")),
        }
        take(16)?;
        (0.0, 0.0)
    } else {
        (
            f64::from_bits(word(take(8)?)),
            f64::from_bits(word(take(8)?)),
        )
    };
    let out_of_grid = word(take(8)?);
    let w = count(take(4)?);
    let window = floats(take(w.checked_mul(8).ok_or_else(|| corrupt("window"))?)?);
    if !rest.is_empty() {
        return Err(corrupt("trailing bytes"));
    }
    Ok((
        belief,
        StoredEvidence {
            batch_squares,
            batch_spread,
            window,
            out_of_grid,
        },
    ))
}

fn floats(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|b| f64::from_bits(word(b)))
        .collect()
}

/// The head of a state's binary form, which may be cut after the head
/// ([`encode_head`]).
pub fn decode_summary(state: &[u8]) -> Result<StateHead, StoreError> {
    Ok(decode_head(state)?.0)
}

fn corrupt(what: &str) -> StoreError {
    StoreError::Backend(format!("corrupt stored session: {what}"))
}

fn word(bytes: &[u8]) -> u64 {
    u64::from_le_bytes(bytes.try_into().expect("8 bytes"))
}

/// The head of `state` and the rest (the belief's bytes).
fn decode_head(state: &[u8]) -> Result<(StateHead, &[u8]), StoreError> {
    let mut rest = state;
    let mut take = |n: usize| -> Result<&[u8], StoreError> {
        if rest.len() < n {
            return Err(corrupt("state is truncated"));
        }
        let (head, tail) = rest.split_at(n);
        rest = tail;
        Ok(head)
    };
    let format = take(1)?[0];
    let tenant = match format {
        STATE_FORMAT_UNTENANTED => Tenant::open(),
        STATE_FORMAT | STATE_FORMAT_AR1 | STATE_FORMAT_NO_EVIDENCE | STATE_FORMAT_UNDATED => {
            let len = u16::from_le_bytes(take(2)?.try_into().expect("2 bytes"));
            let name = std::str::from_utf8(take(usize::from(len))?)
                .map_err(|_| corrupt("tenant is not UTF-8"))?;
            Tenant::new(name)
        }
        _ => return Err(corrupt("unknown state format")),
    };
    let created_ms = if format >= STATE_FORMAT_NO_EVIDENCE {
        word(take(8)?)
    } else {
        0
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
    let head = StateHead {
        tenant,
        created_ms,
        observations,
        last,
    };
    Ok((head, rest))
}

/// The stored record of a configuration (JSON, the `c` field) and a state
/// ([`encode_state`]).
pub fn decode(config: &[u8], state: &[u8]) -> Result<StoredRecord, StoreError> {
    let config: wire::SessionConfig = serde_json::from_slice(config)
        .map_err(|e| StoreError::Backend(format!("corrupt stored config: {e}")))?;
    Ok(StoredRecord {
        config,
        state: decode_state(state)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(tenant: Tenant) -> StoredState {
        StoredState {
            belief: vec![0.25, 0.75, f64::MIN_POSITIVE, 1.0 / 3.0],
            observations: 7,
            last: Some(StoredLastApplied {
                step: 7,
                fingerprint: 0xdead_beef,
                jsd_step: 1e-300,
            }),
            tenant,
            created_ms: 1_781_000_000_123,
            evidence: StoredEvidence {
                batch_squares: 12.5,
                batch_spread: 13.25,
                window: vec![0.1, -0.3],
                out_of_grid: 2,
            },
        }
    }

    #[test]
    fn a_state_round_trips_bit_for_bit() {
        for tenant in [Tenant::open(), Tenant::new("team-a")] {
            let s = state(tenant);
            assert_eq!(decode_state(&encode_state(&s)).expect("decodes"), s);
        }
    }

    /// The length of `s`'s head (everything before |Φ|), with a last request.
    fn head_len(s: &StoredState) -> usize {
        3 + s.tenant.as_str().len() + 8 + 8 + 1 + 24
    }

    /// Format 5 with format 4's residual state: a flag byte, a residual, two sums.
    fn format_4(s: &StoredState) -> Vec<u8> {
        let mut old = encode_state(s);
        let at = head_len(s) + 4 + 8 * s.belief.len();
        old.splice(at..at + 16, [[1u8].as_slice(), &[0u8; 24]].concat());
        old[0] = STATE_FORMAT_AR1;
        old
    }

    #[test]
    fn a_state_of_format_4_reads_with_its_window_and_fresh_sums() {
        let s = state(Tenant::new("team-a"));
        let back = decode_state(&format_4(&s)).expect("decodes");
        let evidence = StoredEvidence {
            batch_squares: 0.0,
            batch_spread: 0.0,
            ..s.evidence.clone()
        };
        assert_eq!(back, StoredState { evidence, ..s });
    }

    /// Format 5 less |Φ| and the residual state: format 3.
    fn format_3(s: &StoredState) -> Vec<u8> {
        let mut old = encode_state(s);
        let head = head_len(s);
        old.drain(head..head + 4);
        old.truncate(head + 8 * s.belief.len());
        old[0] = STATE_FORMAT_NO_EVIDENCE;
        old
    }

    #[test]
    fn a_state_of_format_3_reads_with_no_residuals() {
        let s = state(Tenant::new("team-a"));
        let back = decode_state(&format_3(&s)).expect("decodes");
        assert_eq!(
            back,
            StoredState {
                evidence: StoredEvidence::default(),
                ..s
            }
        );
    }

    /// Format 3 less the creation time: format 2.
    fn format_2(s: &StoredState) -> Vec<u8> {
        let mut old = format_3(s);
        let at = 3 + s.tenant.as_str().len();
        old.drain(at..at + 8);
        old[0] = STATE_FORMAT_UNDATED;
        old
    }

    #[test]
    fn a_state_of_format_2_reads_as_of_unknown_creation() {
        let s = state(Tenant::new("team-a"));
        let back = decode_state(&format_2(&s)).expect("decodes");
        assert_eq!(back.created_ms, 0);
        assert_eq!(back.belief, s.belief);
        assert_eq!(back.tenant, s.tenant);
    }

    #[test]
    fn a_state_of_format_1_reads_as_the_open_tenants() {
        let s = state(Tenant::open());
        let mut old = format_2(&s);
        // Format 2 with an empty tenant is format 1 with the two length bytes.
        old.drain(0..3);
        old.insert(0, STATE_FORMAT_UNTENANTED);
        let back = decode_state(&old).expect("decodes");
        assert_eq!(
            back,
            StoredState {
                created_ms: 0,
                evidence: StoredEvidence::default(),
                ..s
            }
        );
    }

    #[test]
    fn the_head_alone_gives_the_summary() {
        let s = state(Tenant::new("team-a"));
        let bytes = encode_state(&s);
        let head = decode_summary(&bytes[..head_len(&s)]).expect("head");
        assert_eq!(head.created_ms, s.created_ms);
        assert_eq!(head.observations, 7);
        assert_eq!(head.last, s.last);
        assert_eq!(encode_head(&s).len(), head_len(&s));
        assert_eq!(decode_summary(&encode_head(&s)).expect("head"), head);
        assert!(bytes.starts_with(&encode_head(&s)));
    }
}
