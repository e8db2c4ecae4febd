//! `POST /v1/sessions`, `GET` and `DELETE /v1/sessions/{id}`.

use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::{Extension, Json};

use super::responses::{
    BodyErrors, Internal, NotFound, RateLimited, StoreUnavailable, Unauthorized,
};
use crate::model::Session;
use crate::server::deadline::{commit_by, Deadline};
use crate::server::error::ApiError;
use crate::server::extract::ApiJson;
use crate::server::store::{Record, SessionId};
use crate::server::{timestamp, AppState, Tenant};
use crate::wire::{Estimate, Hypothesis, Problem, SessionConfig, SessionView};

/// Creates a session from a configuration; every field but `parameters` has a
/// default, and the answer shows the effective configuration.
#[utoipa::path(
    post,
    path = "/v1/sessions",
    tag = "sessions",
    security((), ("bearer" = [])),
    request_body = SessionConfig,
    responses(
        (status = 201, description = "Created; `Location` names the session", body = SessionView,
            headers(("location" = String, description = "/v1/sessions/{id}"))),
        BodyErrors,
        (status = 422, description = "Invalid configuration; `errors` names each field", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The server holds its limit of live sessions or of hypotheses (`--max-total-hypotheses`), or the session store cannot be reached (then with `Retry-After`)", body = Problem, content_type = "application/problem+json",
            headers(("retry-after" = u32, description = "Seconds after which a retry may succeed"))),
        Unauthorized,
        (status = 429, description = "The tenant is over its request rate, or (creating a session) holds its limit of live sessions or of hypotheses (`--max-tenant-hypotheses`)", body = Problem, content_type = "application/problem+json",
            headers(("retry-after" = u64, description = "Seconds to wait before trying again"))),
        Internal,
    )
)]
pub(crate) async fn create_session(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    deadline: Deadline,
    ApiJson(config): ApiJson<SessionConfig>,
) -> Result<Response, ApiError> {
    let shared = state.configs.get(config, &state.limits)?;
    let record = Record::new(shared.wire.clone(), shared.session(), tenant.clone());
    let view_of = record.clone();
    let sessions = state.sessions_of(&tenant);
    let admission = sessions.admit(view_of.session.hypotheses().len())?;
    let store = std::sync::Arc::clone(&state.store);
    let id = commit_by(deadline, move |gate| async move {
        if !gate.try_commit() {
            return Err(deadline.error());
        }
        Ok(store.create(record).await?)
    })
    .await?;
    sessions.created(admission, id);
    let expires = timestamp::rfc3339(view_of.created + state.session_ttl);
    let view = session_view(id, &view_of, expires);
    let location = format!("/v1/sessions/{id}");
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response())
}

/// The session: effective configuration, steps applied, belief, estimate, entropy.
#[utoipa::path(
    get,
    path = "/v1/sessions/{id}",
    tag = "sessions",
    security((), ("bearer" = [])),
    params(("id" = String, Path, description = "Session id (UUID v4)")),
    responses(
        (status = 200, description = "The session", body = SessionView),
        NotFound,
        StoreUnavailable,
        Unauthorized,
        RateLimited,
        Internal,
    )
)]
pub(crate) async fn get_session(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    Path(id): Path<String>,
) -> Result<Json<SessionView>, ApiError> {
    let id = parse_id(&id)?;
    let record = state.sessions_of(&tenant).get(id).await?;
    Ok(Json(session_view(id, &record, state.expires_if_used_now())))
}

/// Deletes the session.
#[utoipa::path(
    delete,
    path = "/v1/sessions/{id}",
    tag = "sessions",
    security((), ("bearer" = [])),
    params(("id" = String, Path, description = "Session id (UUID v4)")),
    responses(
        (status = 204, description = "Deleted"),
        NotFound,
        StoreUnavailable,
        Unauthorized,
        RateLimited,
        Internal,
    )
)]
pub(crate) async fn delete_session(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    deadline: Deadline,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    let id = parse_id(&id)?;
    let sessions = state.sessions_of(&tenant);
    // The owner never changes, so checking it first leaves no race that matters.
    sessions.get(id).await?;
    let store = std::sync::Arc::clone(&state.store);
    commit_by(deadline, move |gate| async move {
        if !gate.try_commit() {
            return Err(deadline.error());
        }
        Ok(store.delete(id).await?)
    })
    .await?;
    sessions.deleted(id);
    let published = state.events.end(id, crate::wire::EndReason::Deleted);
    published.numbered_by(deadline.at).await;
    Ok(StatusCode::NO_CONTENT)
}

/// The session id of a path; one that is not a UUID in its canonical spelling
/// (hyphenated, lower-case, as every answer gives it) names no session (404): the
/// braced, `urn:uuid:`, unhyphenated and upper-case spellings do not reach it.
pub(crate) fn parse_id(id: &str) -> Result<SessionId, ApiError> {
    let unknown = || ApiError::UnknownSession(crate::server::error::clip(id, 64));
    let parsed = SessionId::parse_str(id).map_err(|_| unknown())?;
    let mut canonical = uuid::Uuid::encode_buffer();
    if &*parsed.hyphenated().encode_lower(&mut canonical) != id {
        return Err(unknown());
    }
    Ok(parsed)
}

/// The view of session `id`, which expires at `expires_at` (RFC 3339).
pub(crate) fn session_view(id: SessionId, record: &Record, expires_at: String) -> SessionView {
    let session = &record.session;
    let belief = session.belief();
    SessionView {
        id: id.to_string(),
        created: timestamp::rfc3339(record.created),
        expires_at,
        config: (*record.config).clone(),
        steps: session.observations(),
        last_step: session.last_applied().map(|l| l.step),
        belief: belief.probs().to_vec(),
        hypotheses: hypotheses(session),
        estimate: Estimate::of(session),
        entropy: belief.entropy(),
    }
}

/// Φ in the belief's order: each hypothesis's family and parameter values.
pub(crate) fn hypotheses(session: &Session) -> Vec<Hypothesis> {
    let space = &session.config().space;
    (0..space.len())
        .map(|h| Hypothesis {
            model: space.family(h).into(),
            values: space
                .axes()
                .iter()
                .enumerate()
                .map(|(axis, a)| (a.param.name().to_string(), space.value(h, axis)))
                .collect(),
        })
        .collect()
}
