//! `GET /v1/sessions`: the caller's sessions, newest first, a page at a time.

use axum::extract::{Query, State};
use axum::{Extension, Json};

use super::responses::{Internal, RateLimited, StoreUnavailable, Unauthorized};
use crate::server::error::ApiError;
use crate::server::store::{ListCursor, ListPage};
use crate::server::{timestamp, AppState, Tenant};
use crate::wire::{FieldError, Problem, SessionList, SessionListItem, ValidationErrors};

/// Sessions per page unless `limit` says otherwise.
pub(crate) const DEFAULT_LIMIT: usize = 50;
/// Largest `limit`.
pub(crate) const MAX_LIMIT: usize = 500;

/// The caller's live sessions (its tenant's; every session when the server has no
/// API keys), newest first. Listing renews no session.
#[utoipa::path(
    get,
    path = "/v1/sessions",
    tag = "sessions",
    security((), ("bearer" = [])),
    params(
        ("limit" = Option<u32>, Query, minimum = 1, maximum = 500, example = 50,
            description = "Sessions per page, 1…500; default 50"),
        ("cursor" = Option<String>, Query,
            description = "The `next_cursor` of the previous page; absent for the first page"),
    ),
    responses(
        (status = 200, description = "A page of sessions, newest first", body = SessionList),
        (status = 422, description = "Invalid `limit` or `cursor`, or an unknown query parameter; `errors` names it", body = Problem, content_type = "application/problem+json"),
        StoreUnavailable,
        Unauthorized,
        RateLimited,
        Internal,
    )
)]
pub(crate) async fn list_sessions(
    State(state): State<AppState>,
    Extension(tenant): Extension<Tenant>,
    Query(query): Query<Vec<(String, String)>>,
) -> Result<Json<SessionList>, ApiError> {
    let page = parse_page(&query)?;
    let listing = state.store.list(&tenant, page).await?;
    let next_cursor = listing
        .more
        .then(|| listing.sessions.last().map(|s| s.cursor().encode()))
        .flatten();
    let sessions = listing
        .sessions
        .into_iter()
        .map(|s| SessionListItem {
            id: s.id.to_string(),
            created: timestamp::rfc3339(s.created),
            last_step: s.last_step,
            steps: s.steps,
            expires_at: timestamp::rfc3339(s.expires),
        })
        .collect();
    Ok(Json(SessionList {
        sessions,
        next_cursor,
    }))
}

/// The page a query asks for; every bad parameter named (422).
fn parse_page(query: &[(String, String)]) -> Result<ListPage, ApiError> {
    let mut errors = Vec::new();
    let mut error = |field: &str, message: String| {
        errors.push(FieldError {
            field: field.into(),
            message,
        });
    };
    let mut page = ListPage {
        limit: DEFAULT_LIMIT,
        after: None,
    };
    let mut seen = Vec::new();
    for (name, value) in query {
        if seen.contains(&name.as_str()) {
            error(name, "given more than once".into());
            continue;
        }
        seen.push(name.as_str());
        match name.as_str() {
            "limit" => match value.parse::<usize>() {
                Ok(n) if (1..=MAX_LIMIT).contains(&n) => page.limit = n,
                _ => error(
                    "limit",
                    format!("must be an integer from 1 to {MAX_LIMIT}, got {value:?}"),
                ),
            },
            "cursor" => match ListCursor::decode(value) {
                Some(cursor) => page.after = Some(cursor),
                None => error(
                    "cursor",
                    "not a cursor this server gave (`next_cursor` of a listing)".into(),
                ),
            },
            _ => error(name, "unknown query parameter (`limit`, `cursor`)".into()),
        }
    }
    if errors.is_empty() {
        Ok(page)
    } else {
        Err(ApiError::Invalid(ValidationErrors(errors)))
    }
}
