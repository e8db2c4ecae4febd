//! The JSON shapes of `docs/model.md` §6, shared by the server and its clients.
//!
//! These types only describe the wire; [`validate`] turns them into the model's
//! validated types (parse, don't validate), naming the offending field on failure.
//! Unknown fields are rejected everywhere: a misspelt setting must not be silently
//! replaced by its default.
//!
//! - [`config`]: the session configuration; [`observation`]: observations and the
//!   belief after them; [`plan`]: plan requests and answers; [`session`]: a session
//!   and a page of sessions; [`events`]: the event stream's data; [`problem`]: error
//!   documents;
//! - [`validate`] and [`validate_plan`]: wire → model, every bad field named, into
//!   [`validation_errors`], with the one-value checks of [`checker`]; [`ranges`]: the
//!   value bounds they check.
//!
//! The modules are private: the shapes are re-exported here by name.

// An item only the crate uses says `pub(crate)`, so the surface above stays the list.
#![warn(unreachable_pub)]

mod checker;
mod config;
mod estimate;
mod events;
mod observation;
mod plan;
mod problem;
mod ranges;
mod session;
mod validate;
mod validate_plan;
mod validation_errors;

/// The solvers are the planner's own type: a new one is registered in one place.
pub use crate::planner::Solver;
pub use config::{
    ActionGrid, BackgroundConfig, BeliefConfig, EvidenceCounting, FeatureWeights, GridScale,
    HumanConfig, HumanModelName, HumanModels, ParameterGrid, ParameterName, Prior, PriorName,
    RobotConfig, SessionConfig, SpeedBand,
};
pub use estimate::{Estimate, EvidenceWeight, FitReport, IntervalBounds};
pub use events::{EndEvent, EndReason, LaggedEvent, ObservationEvent, PlanEvent};
pub use observation::{
    Observation, ObservationBatch, ObservationRequest, ObservationResponse, TrafficState,
    VehicleRole, VehicleState,
};
pub use plan::{
    EstimateKind, Feature, FeatureTarget, Information, PlanMode, PlanRequest, PlanResponse,
    PlanStats,
};
pub use problem::{FieldError, Problem};
pub use session::{Hypothesis, SessionList, SessionListItem, SessionView};
pub use validate::validate_batch;
pub use validation_errors::ValidationErrors;
