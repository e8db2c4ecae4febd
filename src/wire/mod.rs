//! The JSON shapes of `docs/model.md` §6, shared by the server and its clients.
//!
//! These types only describe the wire; [`validate`] turns them into the model's
//! validated types (parse, don't validate), naming the offending field on failure.
//! Unknown fields are rejected everywhere: a misspelt setting must not be silently
//! replaced by its default.

mod config;
mod events;
mod observation;
mod plan;
mod problem;
pub mod ranges;
mod session;
pub mod validate;
pub mod validate_plan;
mod validation_errors;

pub use config::*;
pub use events::*;
pub use observation::*;
pub use plan::*;
pub use problem::*;
pub use session::*;
pub use validation_errors::ValidationErrors;
