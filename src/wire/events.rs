//! The data of the events of `GET /v1/sessions/{id}/events` (Server-Sent Events):
//! one `observation` per applied observation, one `plan` per plan answered, `lagged`
//! when a reader fell behind, and `end` when the session is gone.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Estimate, PlanMode, PlanResponse, PlanStats, TrafficState};

/// An applied observation and the belief after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ObservationEvent {
    /// The observation's `step`.
    pub step: u64,
    /// The observed state, as in the observation request.
    pub state: TrafficState,
    /// The robot's acceleration, m/s², as observed.
    pub robot_action: f64,
    /// The human's acceleration, m/s², as observed.
    pub human_action: f64,
    /// The belief over Φ after this observation, row-major.
    pub belief: Vec<f64>,
    /// Point estimates under that belief.
    pub estimate: Estimate,
    /// H(belief), nats.
    pub entropy: f64,
    /// JSD(belief before, belief after) of this observation, nats.
    pub jsd_step: f64,
}

/// A plan answered: the plan request's mode and start state, and the answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanEvent {
    /// The request's `mode`.
    pub mode: PlanMode,
    /// The state the plan starts from (the request's `state`).
    pub state: TrafficState,
    /// The answer's `actions`, m/s² per stage.
    pub actions: Vec<f64>,
    /// The answer's `action` (`actions[0]`), m/s².
    pub action: f64,
    /// The answer's `value`.
    pub value: f64,
    /// The answer's `info_gain` (probe only), nats.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub info_gain: Option<f64>,
    /// The answer's `safety_cost`.
    pub safety_cost: f64,
    /// The answer's `predicted` states.
    pub predicted: Vec<TrafficState>,
    /// The answer's `stats`.
    pub stats: PlanStats,
}

impl PlanEvent {
    /// The event of `plan`, the answer to a request in `mode` from `state`.
    pub fn new(mode: PlanMode, state: TrafficState, plan: PlanResponse) -> Self {
        Self {
            mode,
            state,
            actions: plan.actions,
            action: plan.action,
            value: plan.value,
            info_gain: plan.info_gain,
            safety_cost: plan.safety_cost,
            predicted: plan.predicted,
            stats: plan.stats,
        }
    }
}

/// The reader fell behind (or resumed after events that are no longer kept):
/// `skipped` events were dropped for it; 0 when how many is not known.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct LaggedEvent {
    /// Events dropped for this reader; 0: unknown.
    pub skipped: u64,
}

/// The session is gone; the stream closes after this event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct EndEvent {
    /// Why the session is gone.
    pub reason: EndReason,
}

/// Why a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// `DELETE /v1/sessions/{id}`.
    Deleted,
    /// Idle for longer than the session TTL.
    Expired,
}
