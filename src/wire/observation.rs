use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A traffic state: exactly one robot and one human, any number of background
/// vehicles (up to the server's limit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TrafficState {
    /// Every vehicle, in any order (at most the server's vehicle limit).
    pub vehicles: Vec<VehicleState>,
}

/// One vehicle (`docs/model.md` §2.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleState {
    /// The client's name for the vehicle, echoed in predicted states.
    pub id: String,
    /// Who drives it.
    pub role: VehicleRole,
    /// Lane index, −100 … 100 (`wire::ranges::MAX_LANE`); vehicles interact only
    /// within a lane.
    #[schema(minimum = -100, maximum = 100)]
    pub lane: i64,
    /// Front-bumper position along the road, m.
    pub x: f64,
    /// Speed, m/s (≥ 0).
    pub v: f64,
    /// Length, m.
    #[serde(default = "default_length")]
    #[schema(default = default_length)]
    pub length: f64,
}

fn default_length() -> f64 {
    crate::model::Vehicle::DEFAULT_LENGTH
}

/// Who drives a vehicle, and so how the model treats it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum VehicleRole {
    /// The robot: its actions are the plan's.
    Robot,
    /// The human whose model the session estimates.
    Human,
    /// Any other vehicle: drives by IDM with `background`'s parameters.
    Background,
}

/// The example of one observation: of [`Observation`], and of the request body,
/// which may be one.
fn observation_example() -> serde_json::Value {
    serde_json::json!({
        "step": 0,
        "state": {"vehicles": [
            {"id": "robot", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0},
            {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 20.0},
            {"id": "car-1", "role": "background", "lane": 1, "x": 30.0, "v": 22.0}
        ]},
        "robot_action": 0.0,
        "human_action": 0.4
    })
}

/// One observation (s, u_R, u_H).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = observation_example)]
pub struct Observation {
    /// The client's step counter: strictly increasing; re-sending the last applied
    /// step with the same body is a safe retry.
    pub step: u64,
    /// The state in which both acted.
    pub state: TrafficState,
    /// The robot's acceleration in that step, m/s².
    pub robot_action: f64,
    /// The human's observed acceleration, m/s² (need not be on the action grid).
    pub human_action: f64,
}

/// Several observations, applied in order, all or nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"observations": [
    {"step": 0, "state": {"vehicles": [
        {"id": "robot", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0},
        {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 20.0},
        {"id": "car-1", "role": "background", "lane": 1, "x": 30.0, "v": 22.0}
    ]}, "robot_action": 0.0, "human_action": 0.4},
    {"step": 1, "state": {"vehicles": [
        {"id": "robot", "role": "robot", "lane": 0, "x": 62.0, "v": 20.0},
        {"id": "human", "role": "human", "lane": 0, "x": 2.0, "v": 20.04},
        {"id": "car-1", "role": "background", "lane": 1, "x": 32.2, "v": 22.0}
    ]}, "robot_action": 0.0, "human_action": 0.3}
]}))]
pub struct ObservationBatch {
    /// In increasing `step` order (at most the server's batch limit).
    pub observations: Vec<Observation>,
}

/// The body of `POST /v1/sessions/{id}/observations`: one observation or a batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
#[schema(example = observation_example)]
pub enum ObservationRequest {
    /// Several observations, all or nothing.
    Batch(ObservationBatch),
    /// One observation.
    Single(Observation),
}

/// The belief after an observation request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "step": 0,
    "belief": [
        0.28166739919063094,
        0.3868903264067937,
        0.33144227440257534
    ],
    "estimate": {
        "map": {
            "desired_velocity": 25.0
        },
        "mean": {
            "desired_velocity": 25.248874376059725
        },
        "models": {
            "features": 1.0
        },
        "map_model": "features",
        "level": 0.9,
        "intervals": {
            "desired_velocity": {
                "lower": 17.5,
                "upper": 32.5
            }
        },
        "sd": {
            "desired_velocity": 3.9071477300930204
        },
        "fit": {
            "window": 50,
            "observations": 1,
            "flagged": false,
            "out_of_grid": 0
        },
        "evidence": {
            "correlation": 0.0,
            "weight": 1.0
        }
    },
    "entropy": 1.090289295684763,
    "jsd_step": 0.0020842985350976043,
    "applied": 1,
    "warnings": [],
    "expires_at": "2026-12-17T13:00:00.100Z"
}))]
pub struct ObservationResponse {
    /// The step of the request's last observation.
    pub step: u64,
    /// The belief over Φ, row-major.
    pub belief: Vec<f64>,
    /// Estimates, intervals and the model fit under that belief.
    pub estimate: super::Estimate,
    /// H(belief), nats.
    pub entropy: f64,
    /// JSD(belief before, belief after) of the request's last observation, nats.
    pub jsd_step: f64,
    /// Observations this request applied: 0 for a replayed retry.
    pub applied: u64,
    /// What was accepted but deserves a look: each observed human action outside the
    /// human action grid's cells, by field (`human_action`, or
    /// `observations[i].human_action` in a batch). Empty when none.
    pub warnings: Vec<super::FieldError>,
    /// When the session expires unless it is used again, RFC 3339 UTC (this
    /// request renewed it).
    #[schema(example = "2026-12-17T13:00:00.000Z")]
    pub expires_at: String,
}
