//! `POST /v1/sessions/{id}/observations`.

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::{Extension, Json};
use serde::de::IgnoredAny;
use serde::Deserialize;

use super::responses::{
    BodyErrors, Internal, NotFound, RateLimited, StoreUnavailable, Unauthorized,
};
use super::sessions::parse_id;
use crate::limits::Limits;
use crate::model;
use crate::server::deadline::{commit_by, Deadline};
use crate::server::error::ApiError;
use crate::server::events::publish;
use crate::server::extract::{decode, decode_naming_field, JsonBytes};
use crate::server::owned_sessions::check_owner;
use crate::server::{AppState, Tenant};
use crate::wire::{self, Estimate, FieldError, ObservationRequest, ObservationResponse, Problem};

/// Applies one observation, or `{"observations": [...]}` in order and all or
/// nothing. Steps must increase; re-sending the last applied request is a safe
/// retry (same answer, `applied: 0`); an older step, or the last one with another
/// body, is 409. A refused request leaves the session as it was.
#[utoipa::path(
    post,
    path = "/v1/sessions/{id}/observations",
    tag = "sessions",
    security((), ("bearer" = [])),
    params(("id" = String, Path, description = "Session id (UUID v4)")),
    request_body = ObservationRequest,
    responses(
        (status = 200, description = "The belief after the request", body = ObservationResponse),
        BodyErrors,
        NotFound,
        (status = 409, description = "A stale or conflicting `step`", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid observation; `errors` names each field", body = Problem, content_type = "application/problem+json"),
        StoreUnavailable,
        Unauthorized,
        RateLimited,
        Internal,
    )
)]
pub(crate) async fn observe(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    deadline: Deadline,
    Path(id): Path<String>,
    JsonBytes(body): JsonBytes,
) -> Result<Answer, ApiError> {
    let id = parse_id(&id)?;
    let (batch, is_batch, ids, received) = parse_observations(&body, &state.limits)?;
    // A batch's events need the belief after each of its observations.
    let replay = is_batch && state.events.watched(id).await;
    let owner = tenant.clone();
    let store = Arc::clone(&state.store);
    // The update commits only if it claims the gate before the deadline.
    let answer = commit_by(deadline, move |gate| async move {
        let answer = store
            .update(id, move |record| {
                check_owner(record, &owner, id)?;
                let before = replay.then(|| record.session.clone());
                let was_flagged = record.session.fit().flagged;
                let outcome =
                    record
                        .session
                        .observe_tagged(&batch, Some(ids))
                        .map_err(|error| ApiError::Observation {
                            error,
                            batch: is_batch,
                        })?;
                let answer = response(&record.session, outcome, is_batch);
                if !is_finite(&answer) {
                    // Never committed, never answered with a `null`.
                    return Err(ApiError::Invalid(crate::wire::ValidationErrors::single(
                        if is_batch {
                            "observations"
                        } else {
                            "human_action"
                        },
                        "the belief after this observation is not finite",
                    )));
                }
                if !gate.try_commit() {
                    return Err(deadline.error());
                }
                let steps = before.and_then(|b| publish::replay(&b, &batch));
                Ok::<_, ApiError>((answer, steps, was_flagged))
            })
            .await;
        Ok(answer)
    })
    .await?;
    // The store renewed the session whatever the answer (a 409 or 422 included).
    state.sessions_of(&tenant).note(id, &answer);
    let (mut response, steps, was_flagged) = answer??;
    response.expires_at = state.expires_if_used_now();
    state.metrics.record_belief_updates(response.applied);
    let flagged = response.estimate.fit.flagged;
    state.metrics.record_fit(
        response.warnings.len() as u64,
        flagged && response.applied > 0,
        flagged && !was_flagged,
    );
    if response.applied > 0 {
        publish::observations(&state.events, id, received, steps, &response)
            .await
            .numbered_by(deadline.at)
            .await;
    }
    Ok(Answer(response))
}

/// The answer as JSON, as axum's `Json` writes it, into a buffer sized for it at once:
/// `Json` starts at 128 bytes and reallocates its way up to an answer's ≈ 1.3 KB
/// (|Φ| 30), more with a larger belief.
pub(crate) struct Answer(ObservationResponse);

impl IntoResponse for Answer {
    fn into_response(self) -> Response {
        let mut body = Vec::with_capacity(1536 + 24 * self.0.belief.len());
        match serde_json::to_writer(&mut body, &self.0) {
            Ok(()) => (
                [(
                    header::CONTENT_TYPE,
                    HeaderValue::from_static("application/json"),
                )],
                body,
            )
                .into_response(),
            // `Json`'s own answer to a value it cannot write.
            Err(_) => Json(self.0).into_response(),
        }
    }
}

/// Only whether the body has an `observations` key: a batch is told from a single
/// observation by that key, so that each is decoded (and its errors named) as what
/// it is, rather than by serde's untagged guessing.
#[derive(Deserialize)]
struct BatchProbe {
    observations: Option<IgnoredAny>,
}

/// The validated observations of a body, whether it was a batch, the digest of its
/// vehicle ids (see [`ids_digest`]) and the observations as received (for events).
fn parse_observations(
    body: &[u8],
    limits: &Limits,
) -> Result<(Vec<model::Observation>, bool, u64, Vec<wire::Observation>), ApiError> {
    // Most bodies are one valid observation, decoded as that without the probe: an
    // observation has no `observations` field and refuses unknown ones, so a body
    // that decodes as one is never a batch.
    let single = match serde_json::from_slice::<wire::Observation>(body) {
        Ok(single) => single,
        Err(_) => {
            let is_batch = serde_json::from_slice::<BatchProbe>(body)
                .map(|p| p.observations.is_some())
                .unwrap_or(false);
            if is_batch {
                let batch: wire::ObservationBatch = decode(body)?;
                let observations = wire::validate_batch(&batch.observations, limits)?;
                let ids = ids_digest(&batch.observations);
                return Ok((observations, true, ids, batch.observations));
            }
            // It failed as one observation already: only the error is left to name.
            decode_naming_field(body)?
        }
    };
    let ids = ids_digest(std::slice::from_ref(&single));
    let validated = single.validate("", limits)?;
    Ok((vec![validated], false, ids, vec![single]))
}

/// A digest of every vehicle id of `batch`, in order: the part of a request that the
/// model's observations do not keep, so that the retry fingerprint covers the whole
/// request. SHA-256, so that every replica and version computes the same.
fn ids_digest(batch: &[wire::Observation]) -> u64 {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for o in batch {
        h.update((o.state.vehicles.len() as u64).to_le_bytes());
        for v in &o.state.vehicles {
            h.update((v.id.len() as u64).to_le_bytes());
            h.update(v.id.as_bytes());
        }
    }
    let out = h.finalize();
    u64::from_le_bytes(out[..8].try_into().expect("8 bytes"))
}

/// Whether every number of `answer` is finite.
fn is_finite(answer: &ObservationResponse) -> bool {
    answer.entropy.is_finite()
        && answer.jsd_step.is_finite()
        && answer.belief.iter().all(|p| p.is_finite())
        && answer
            .estimate
            .map
            .values()
            .chain(answer.estimate.mean.values())
            .all(|x| x.is_finite())
}

fn response(
    session: &model::Session,
    outcome: model::ObservationOutcome,
    is_batch: bool,
) -> ObservationResponse {
    let belief = session.belief();
    let (lo, hi) = model::predictive::action_span(&session.config().human);
    let warnings = outcome
        .out_of_grid
        .iter()
        .map(|&i| FieldError {
            field: if is_batch {
                format!("observations[{i}].human_action")
            } else {
                "human_action".to_string()
            },
            message: format!(
                "outside the human action grid's cells [{lo}, {hi}] m/s²: accepted, and counted against the model fit"
            ),
        })
        .collect();
    ObservationResponse {
        step: outcome.step,
        belief: belief.probs().to_vec(),
        estimate: Estimate::of(session),
        entropy: belief.entropy(),
        jsd_step: outcome.jsd_step,
        applied: outcome.applied as u64,
        warnings,
        // Filled in once the store has renewed the session.
        expires_at: String::new(),
    }
}
