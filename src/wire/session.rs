use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Estimate, HumanModelName, SessionConfig};

/// A session as `POST /v1/sessions` and `GET /v1/sessions/{id}` return it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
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
    pub estimate: Estimate,
    /// H(belief), nats.
    pub entropy: f64,
}

/// One hypothesis of Φ: a human model family and a value of each estimated
/// parameter (the others keep the configuration's values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"model": "features", "values": {"desired_velocity": 24.83}}))]
pub struct Hypothesis {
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
    pub sessions: Vec<SessionListItem>,
    /// Pass as `cursor` for the next page; `null` on the last page.
    pub next_cursor: Option<String>,
}

/// One session of a [`SessionList`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SessionListItem {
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
