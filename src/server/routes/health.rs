//! `GET /healthz`, `GET /readyz`, `GET /metrics`.

use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;
use axum::Json;
use serde::Serialize;
use utoipa::ToSchema;

use super::responses::Internal;
use crate::server::error::ApiError;
use crate::server::AppState;
use crate::wire::Problem;

/// A liveness or readiness answer.
#[derive(Debug, Serialize, ToSchema)]
#[schema(example = json!({"status": "ok"}))]
pub(crate) struct Health {
    /// Always `"ok"`.
    #[schema(example = "ok")]
    pub status: &'static str,
}

/// Liveness: the process answers.
#[utoipa::path(
    get,
    path = "/healthz",
    tag = "operations",
    responses(
        (status = 200, description = "Alive", body = Health),
        Internal,
    )
)]
pub(crate) async fn healthz() -> Json<Health> {
    Json(Health { status: "ok" })
}

/// Readiness: the session store answers.
#[utoipa::path(
    get,
    path = "/readyz",
    tag = "operations",
    responses(
        (status = 200, description = "Ready", body = Health),
        (status = 503, description = "The session store cannot be reached", body = Problem, content_type = "application/problem+json"),
    )
)]
pub(crate) async fn readyz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    state.store.ping().await.map_err(ApiError::Unready)?;
    Ok(Json(Health { status: "ok" }))
}

/// Prometheus metrics: `coax_http_requests_total` and
/// `coax_http_request_duration_seconds` by method, route and status,
/// `coax_sessions_live`, `coax_belief_updates_total`.
#[utoipa::path(
    get,
    path = "/metrics",
    tag = "operations",
    security((), ("bearer" = [])),
    responses(
        (status = 200, description = "Prometheus text format 0.0.4", body = String, content_type = "text/plain"),
        (status = 401, description = "`--metrics-key` is set and the request does not carry it as `Authorization: Bearer`", body = Problem, content_type = "application/problem+json",
            headers(("www-authenticate" = String, description = "`Bearer`"))),
        Internal,
    )
)]
pub(crate) async fn metrics(State(state): State<AppState>) -> impl IntoResponse {
    let snapshot = crate::server::metrics::Snapshot {
        live_sessions: state.store.live_sessions(),
        plans_admitted: state
            .plan_limit
            .saturating_sub(state.plan_slots.available_permits()),
        plans_running: state.planner.running(),
        plans_admitted_max: state.plan_limit,
    };
    let text = state.metrics.render(&snapshot);
    (
        [(header::CONTENT_TYPE, crate::server::metrics::CONTENT_TYPE)],
        text,
    )
}
