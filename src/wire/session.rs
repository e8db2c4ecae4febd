use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Estimate, SessionConfig};

/// A session as `POST /v1/sessions` and `GET /v1/sessions/{id}` return it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SessionView {
    /// Random (UUID v4) session id.
    pub id: String,
    /// The effective configuration, every default filled in.
    pub config: SessionConfig,
    /// Observations applied so far.
    pub steps: u64,
    /// The step of the last applied observation, if any.
    pub last_step: Option<u64>,
    /// The belief over Φ, row-major.
    pub belief: Vec<f64>,
    pub estimate: Estimate,
    /// H(belief), nats.
    pub entropy: f64,
}
