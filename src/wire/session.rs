use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Estimate, HumanModelName, SessionConfig};

/// A session as `POST /v1/sessions` and `GET /v1/sessions/{id}` return it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "id": "3f0c9a3e-8d5b-4c1e-9a27-6d2f1b7e4c10",
    "created": "2026-12-17T12:00:00.000Z",
    "expires_at": "2026-12-17T13:00:00.000Z",
    "config": {
        "dt": 0.1,
        "parameters": [
            {
                "name": "desired_velocity",
                "min": 20.0,
                "max": 30.0,
                "count": 3,
                "scale": "linear"
            }
        ],
        "human": {
            "rationality": 1.0,
            "actions": {
                "min": -4.0,
                "max": 2.0,
                "count": 25
            },
            "model": "features",
            "weights": {
                "speed": 1.0,
                "accel": 1.0,
                "headway": 0.0,
                "safety": 1.0,
                "following": 100.0
            },
            "desired_velocity": 25.0,
            "desired_headway": 30.0,
            "min_gap": 2.0,
            "time_gap": 1.5,
            "a_max": 0.73,
            "b": 1.67,
            "delta": 4.0,
            "b_max": 9.0
        },
        "robot": {
            "actions": {
                "min": -3.0,
                "max": 2.0,
                "count": 9
            },
            "speed": {
                "min": 0.0,
                "max": null
            }
        },
        "background": {
            "a_max": 0.73,
            "b": 1.67,
            "v0": 25.0,
            "time_gap": 1.5,
            "min_gap": 2.0,
            "delta": 4.0,
            "b_max": 9.0
        },
        "belief": {
            "prior": "uniform",
            "mixing": 0.0,
            "evidence": "tempered",
            "level": 0.9,
            "fit_window": 50,
            "fit_alarm": 0.01
        }
    },
    "steps": 0,
    "last_step": null,
    "belief": [
        0.3333333333333333,
        0.3333333333333333,
        0.3333333333333333
    ],
    "hypotheses": [
        {
            "model": "features",
            "values": {
                "desired_velocity": 20.0
            }
        },
        {
            "model": "features",
            "values": {
                "desired_velocity": 25.0
            }
        },
        {
            "model": "features",
            "values": {
                "desired_velocity": 30.0
            }
        }
    ],
    "estimate": {
        "map": {
            "desired_velocity": 20.0
        },
        "mean": {
            "desired_velocity": 25.0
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
            "desired_velocity": 4.0824829046386295
        },
        "fit": {
            "window": 50,
            "observations": 0,
            "flagged": false,
            "out_of_grid": 0
        },
        "evidence": {
            "correlation": 0.0,
            "weight": 1.0
        }
    },
    "entropy": 1.0986122886681096
}))]
pub struct SessionView {
    /// Random (UUID v4) session id.
    pub id: String,
    /// When the session was created, RFC 3339 UTC.
    #[schema(example = "2026-12-17T12:00:00.000Z")]
    pub created: String,
    /// When the session expires unless it is used again, RFC 3339 UTC: every use
    /// (this answer's request included) renews it to the server's session TTL.
    #[schema(example = "2026-12-17T13:00:00.000Z")]
    pub expires_at: String,
    /// The effective configuration, every default filled in.
    pub config: SessionConfig,
    /// Observations applied so far.
    pub steps: u64,
    /// The step of the last applied observation, if any.
    pub last_step: Option<u64>,
    /// The belief over Φ, row-major.
    pub belief: Vec<f64>,
    /// Φ itself, in the order of `belief`: `hypotheses[i]` is the hypothesis whose
    /// probability is `belief[i]`.
    pub hypotheses: Vec<Hypothesis>,
    /// Point estimates under the belief.
    pub estimate: Estimate,
    /// H(belief), nats.
    pub entropy: f64,
}

/// One hypothesis of Φ: a human model family and a value of each estimated
/// parameter (the others keep the configuration's values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"model": "features", "values": {"desired_velocity": 24.83}}))]
pub struct Hypothesis {
    /// The human model family.
    pub model: HumanModelName,
    /// The value of each estimated parameter, keyed by name.
    #[schema(value_type = Object, example = json!({"desired_velocity": 24.83}))]
    pub values: BTreeMap<String, f64>,
}

/// A page of the caller's sessions, newest first (`GET /v1/sessions`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "sessions": [{
        "id": "3f0c9a3e-8d5b-4c1e-9a27-6d2f1b7e4c10",
        "created": "2026-12-17T12:00:00.000Z",
        "last_step": 41,
        "steps": 42,
        "expires_at": "2026-12-17T13:00:04.200Z"
    }],
    "next_cursor": "1797508800000-3f0c9a3e-8d5b-4c1e-9a27-6d2f1b7e4c10"
}))]
pub struct SessionList {
    /// At most `limit` sessions, newest first.
    pub sessions: Vec<SessionListItem>,
    /// Pass as `cursor` for the next page; `null` on the last page.
    pub next_cursor: Option<String>,
}

/// One session of a [`SessionList`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "id": "3f0c9a3e-8d5b-4c1e-9a27-6d2f1b7e4c10",
    "created": "2026-12-17T12:00:00.000Z",
    "last_step": 41,
    "steps": 42,
    "expires_at": "2026-12-17T13:00:04.200Z"
}))]
pub struct SessionListItem {
    /// The session id (UUID v4).
    pub id: String,
    /// RFC 3339 UTC.
    pub created: String,
    /// The step of the last applied observation, if any.
    pub last_step: Option<u64>,
    /// Observations applied so far.
    pub steps: u64,
    /// When the session expires unless it is used before, RFC 3339 UTC.
    pub expires_at: String,
}
