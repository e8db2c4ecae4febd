//! `POST /v1/sessions/{id}/plan`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use axum::extract::{Path, State};
use axum::{Extension, Json};

use super::responses::{BodyErrors, Internal, NotFound, Unauthorized};
use super::sessions::parse_id;
use crate::planner::{HeldPlan, PlanError, PlanOrder};
use crate::server::deadline::Deadline;
use crate::server::error::ApiError;
use crate::server::events::Kind;
use crate::server::extract::ApiJson;
use crate::server::{AppState, Tenant};
use crate::wire::{PlanEvent, PlanRequest, PlanResponse, Problem};

/// Plans the robot's next actions from the session's current belief (`docs/model.md` §5):
/// `probe` maximises the expected information about the human minus λ·safety cost,
/// `influence` the feature objective under the session's estimate. Planning runs
/// on the planner's own thread pool, one plan at a time, the waiting plans served
/// round-robin by tenant; it never changes the session.
#[utoipa::path(
    post,
    path = "/v1/sessions/{id}/plan",
    tag = "sessions",
    security((), ("bearer" = [])),
    params(("id" = String, Path, description = "Session id (UUID v4)")),
    request_body = PlanRequest,
    responses(
        (status = 200, description = "The plan and its exact objective", body = PlanResponse),
        BodyErrors,
        NotFound,
        (status = 422, description = "Invalid request (`errors` names each field), over the planner's work budget or the exhaustive limit, or no feasible plan", body = Problem, content_type = "application/problem+json"),
        Unauthorized,
        (status = 429, description = "The tenant is over its request rate, or has its limit of plans running or waiting (`--max-plans-per-tenant`)", body = Problem, content_type = "application/problem+json",
            headers(("retry-after" = u64, description = "Seconds to wait before trying again"))),
        Internal,
        (status = 503, description = "The planner holds its limit of queued plans (`--max-queued-plans`; retry after `Retry-After` s), or the request outlived the request timeout", body = Problem, content_type = "application/problem+json",
            headers(("retry-after" = u64, description = "Seconds to wait before trying again (a busy planner)"))),
    )
)]
pub(crate) async fn plan(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    deadline: Deadline,
    Path(id): Path<String>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<Json<PlanResponse>, ApiError> {
    let id = parse_id(&id)?;
    let (start, spec) = request.validate(&state.limits)?;
    let record = state.sessions_of(&tenant).get(id).await?;
    // Prepared once, here; refused now if over the work budget, not after its turn.
    let plan = HeldPlan::new(
        Arc::clone(&state.planner),
        PlanOrder {
            session: record.session,
            start,
            spec,
        },
    );
    plan.check()?;
    // Admission: a full queue answers 503 now; queued plans would only wait out
    // the request timeout while each holds a blocking thread.
    let slot = Arc::clone(&state.plan_slots)
        .try_acquire_owned()
        .map_err(|_| {
            state.metrics.record_plan_rejected();
            ApiError::PlannerBusy {
                limit: state.plan_limit,
            }
        })?;
    // Then the tenant's own share: at most `--max-plans-per-tenant` admitted.
    let mut admission = state.plan_queue.admit(&tenant).map_err(|full| {
        state.metrics.record_plan_rejected();
        ApiError::TenantPlanLimit { limit: full.0 }
    })?;
    let mut stopping = state.stopping.subscribe();
    // The plan's turn on the pool, waited for here rather than on a blocking thread.
    tokio::select! {
        () = admission.turn() => {}
        () = tokio::time::sleep_until(deadline.at) => return Err(deadline.error()),
        _ = stopping.wait_for(|stopping| *stopping) => return Err(ApiError::ShuttingDown),
    }
    // Set at the deadline, at shutdown, or when this handler is dropped (the client
    // went away): the planner then stops within a rollout step and frees the slot.
    let stop = Arc::new(AtomicBool::new(false));
    let _stop_when_dropped = StopWhenDropped(Arc::clone(&stop));
    let flag = Arc::clone(&stop);
    // The planner blocks its caller while its rayon pool works; a blocking-pool
    // thread waits for it, so tokio's workers keep serving other requests.
    let task = tokio::task::spawn_blocking(move || {
        // Held until the planner returns, which it does within a rollout step of
        // `stop`: only then has the next plan the pool.
        let _slot = slot;
        let _turn = admission;
        plan.run(&flag)
    });
    let joined = tokio::select! {
        joined = task => joined,
        () = tokio::time::sleep_until(deadline.at) => {
            stop.store(true, Ordering::Relaxed);
            return Err(deadline.error());
        }
        _ = stopping.wait_for(|stopping| *stopping) => {
            stop.store(true, Ordering::Relaxed);
            return Err(ApiError::ShuttingDown);
        }
    };
    let plan =
        match joined.map_err(|e| ApiError::Internal(format!("the planner task failed: {e}")))? {
            Err(PlanError::Cancelled) => return Err(deadline.error()),
            other => other?,
        };
    // The ranges of the request keep every derived number finite; should one not
    // be, the answer is a 422, never a `null` where a number belongs.
    let finite = plan.value.is_finite()
        && plan.safety_cost.is_finite()
        && plan.info_gain.is_none_or(f64::is_finite)
        && plan.actions.iter().all(|a| a.is_finite())
        && plan
            .predicted
            .iter()
            .flat_map(|s| s.vehicles())
            .all(|v| v.x.is_finite() && v.v.is_finite());
    if !finite {
        return Err(ApiError::Invalid(crate::wire::ValidationErrors::single(
            "state",
            "the plan of this request has values that are not finite numbers",
        )));
    }
    state.metrics.record_plan(plan.micros);
    let response = PlanResponse::from_plan(&plan, &request.state);
    state
        .events
        .publish_with(id, Kind::Plan, || {
            PlanEvent::new(request.mode, request.state, response.clone())
        })
        .await
        .numbered_by(deadline.at)
        .await;
    Ok(Json(response))
}

/// Sets its flag when dropped.
struct StopWhenDropped(Arc<AtomicBool>);

impl Drop for StopWhenDropped {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}
