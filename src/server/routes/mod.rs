//! The one route table: the router and the OpenAPI document come from this list.

pub mod health;
pub mod observations;
pub mod plan;
pub mod sessions;

use axum::Router;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "Coax",
        description = "Active probing and influencing of human drivers: sessions hold a \
belief over the human's parameters (SPEC §1–4) and update it from observations.\n\n\
Errors are RFC 9457 problem documents (`application/problem+json`): 400 for a body \
that is not JSON; 404 for an unknown, deleted or expired session; 409 for a stale or \
conflicting `step`; 413 for a body over the size limit; 415 for a content type other \
than JSON; 422 for well-formed JSON with invalid values (wrong type, unknown or missing \
field, number out of range such as `1e999`, failed validation), each field named in \
`errors[].field` as a dotted path; 503 when the server holds its limit of live \
sessions, a request outlives the request timeout, or the session store cannot be \
reached or is contended (then with `Retry-After`; re-sending an observation is safe); \
500 otherwise."
    ),
    tags(
        (name = "sessions", description = "Sessions and their beliefs"),
        (name = "operations", description = "Liveness, readiness and metrics")
    )
)]
struct ApiDoc;

/// The routes of SPEC §6 and their OpenAPI document.
pub fn router(state: AppState) -> (Router, utoipa::openapi::OpenApi) {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(sessions::create_session))
        .routes(routes!(sessions::get_session, sessions::delete_session))
        .routes(routes!(observations::observe))
        .routes(routes!(plan::plan))
        .routes(routes!(health::healthz))
        .routes(routes!(health::readyz))
        .routes(routes!(health::metrics))
        .with_state(state)
        .split_for_parts()
}
