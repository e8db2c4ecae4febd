//! `GET /v1/sessions/{id}/events`.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::Extension;

use super::responses::{Internal, NotFound, StoreUnavailable, Unauthorized};
use super::sessions::parse_id;
use crate::server::error::ApiError;
use crate::server::events::stream::{sse, Watch};
use crate::server::write_progress::WriteProgress;
use crate::server::{AppState, Tenant};
use crate::wire::Problem;

/// The session's events as they happen, as Server-Sent Events, each with `id:` (the
/// session's event number, from 1, +1 per event, kept while nobody watches) and `event:`: `observation` (one
/// per applied observation, a batch one per observation in it: `step`, `state`,
/// `robot_action`, `human_action`, and the `belief`, `estimate`, `entropy` and
/// `jsd_step` after it; `ObservationEvent`), `plan` (one per plan answered: the
/// request's `mode` and `state` and the answer; `PlanEvent`), `lagged` (the reader
/// fell behind and `skipped` events were dropped for it; `LaggedEvent`, no `id`) and
/// `end` (`reason`: `deleted` or `expired`; `EndEvent`), after which the stream
/// closes. Nothing earlier is sent, unless `Last-Event-ID` names an event: then the
/// kept events after it come first (the session keeps its last `--event-buffer`
/// events), or `lagged` for those no longer kept. A stream is written at most once
/// per `--event-coalesce-ms` (20 ms): an event is sent at once, or, if the last
/// write was sooner, at the end of that window with the others of it, so no later
/// than 20 ms after it happens. A comment line every 15 s keeps an idle stream open;
/// a stream whose reader takes nothing for `--event-stall-secs` (30 s) while an
/// event waits is closed (reconnect with `Last-Event-ID`).
/// Reading the stream does not renew the session.
#[utoipa::path(
    get,
    path = "/v1/sessions/{id}/events",
    tag = "sessions",
    security((), ("bearer" = [])),
    params(
        ("id" = String, Path, description = "Session id (UUID v4)"),
        ("last-event-id" = Option<u64>, Header, description = "Resume after this event number"),
    ),
    responses(
        (status = 200, description = "The event stream (never ends by itself but with `end`)", body = StreamEvent, content_type = "text/event-stream"),
        (status = 400, description = "`Last-Event-ID` is not an event number", body = Problem, content_type = "application/problem+json"),
        NotFound,
        Unauthorized,
        (status = 429, description = "The tenant is over its request rate, or it or the server holds its limit of open streams (`--max-streams-per-tenant`, `--max-streams`)", body = Problem, content_type = "application/problem+json",
            headers(("retry-after" = u64, description = "Seconds to wait before trying again"))),
        Internal,
        StoreUnavailable,
    )
)]
pub(crate) async fn events(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    Path(id): Path<String>,
    progress: Option<Extension<std::sync::Arc<WriteProgress>>>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let id = parse_id(&id)?;
    let last_event_id = last_event_id(&headers)?;
    state.sessions_of(&tenant).get(id).await?;
    let subscription = state.events.open(id, &tenant, last_event_id).await?;
    let watch = Watch {
        id,
        hub: std::sync::Arc::clone(&state.events),
        store: std::sync::Arc::clone(&state.store),
        stopping: state.stopping.subscribe(),
        progress: progress.map(|Extension(p)| p),
    };
    if let Some(progress) = &watch.progress {
        progress.want_small_buffer();
    }
    let mut response = sse(subscription, watch).into_response();
    let h = response.headers_mut();
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    // nginx: pass each event on as it comes (deploy/nginx.conf sets it too).
    h.insert("x-accel-buffering", HeaderValue::from_static("no"));
    Ok(response)
}

/// `Last-Event-ID`, when given: an event number.
fn last_event_id(headers: &HeaderMap) -> Result<Option<u64>, ApiError> {
    let mut values = headers.get_all("last-event-id").iter();
    let Some(value) = values.next() else {
        return Ok(None);
    };
    let bad = |message: &str| ApiError::BadHeader {
        name: "last-event-id",
        message: message.into(),
    };
    if values.next().is_some() {
        return Err(bad("given more than once"));
    }
    let text = value.to_str().map_err(|_| bad("not text"))?.trim();
    let n = text
        .parse::<u64>()
        .map_err(|_| bad("must be an event number (a non-negative integer)"))?;
    // The document declares an int64, as every JSON client can send it.
    if n > i64::MAX as u64 {
        return Err(bad("must be at most 2^63 − 1"));
    }
    Ok(Some(n))
}

/// One Server-Sent Event as a reader parses it, for the document: `event` names
/// the kind (`observation`, `plan`, `lagged`, `end`), `data` is its JSON (the
/// `ObservationEvent`, `PlanEvent`, `LaggedEvent` or `EndEvent` schema), `id` its
/// number (none on `lagged`).
#[derive(utoipa::ToSchema)]
#[allow(dead_code)]
pub(crate) struct StreamEvent {
    event: String,
    data: String,
    id: Option<String>,
}
