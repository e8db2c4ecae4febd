//! The event stream of a session, `GET /v1/sessions/{id}/events` (Server-Sent
//! Events): what the observation, plan and delete routes publish, and how a
//! stream reads it.
//!
//! - [`hub`]: the channels of watched sessions (a bounded ring each) and the
//!   stream limits;
//! - [`stream`]: one open stream as SSE; [`publish`]: an observation request's
//!   events;
//! - [`redis`]: with `--store redis`, the events through Redis pub/sub, so that a
//!   stream on one replica sees what every replica answers;
//! - [`numbers`]: the numbering of sessions whose channel was evicted;
//! - [`kind`]: the kinds of event; [`settings`]: the flags; [`published`]: what a
//!   route waits on before it answers.
//!
//! Only changes that committed are published (the route answered 2xx), after the
//! commit, and publishing never waits for a reader.

mod hub;
mod kind;
mod numbers;
pub(crate) mod publish;
mod published;
mod redis;
mod settings;
pub(crate) mod stream;

pub(crate) use hub::{Hub, Kind};
pub(crate) use settings::StreamSettings;
