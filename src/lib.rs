//! Coax: active probing and influencing of human drivers (Wang, Lyu, Dolan).
//!
//! - [`model`]: the mathematics of `docs/model.md` §1–4, free of any I/O.
//! - [`numerics`]: the vector math (fast `exp`, `ln`, log-sum-exp) under the model and the planner.
//! - [`planner`]: the probe and influence planners of `docs/model.md` §5 (dp, exhaustive).
//! - [`wire`]: the JSON shapes of `docs/model.md` §6 and their validation into the model.
//! - [`Limits`]: the size limits of one request.
//! - `server` (feature `server`, default): the HTTP service.
//!
//! `docs/architecture.md` describes the layout, the direction of imports and where a
//! new model, solver, store or endpoint goes, and which items are public.

// Every public item of the library is documented; clippy's `-D warnings` makes a
// missing comment an error in CI.
#![warn(missing_docs)]

mod limits;
pub use limits::Limits;
pub mod model;
pub mod numerics;
pub mod planner;
#[cfg(feature = "server")]
pub mod server;
pub mod wire;
