//! The one route table: the router and the OpenAPI document come from this list.
//!
//! One module per resource: [`sessions`] (create, get, delete), [`session_list`],
//! [`observations`], [`plan`], [`events`] (the stream), [`health`] (`/healthz`,
//! `/readyz`, `/metrics`); [`responses`]: the error answers they share.

mod events;
mod health;
mod observations;
mod plan;
mod responses;
mod session_list;
mod sessions;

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
belief over the human's parameters (docs/model.md §1–4) and update it from observations.\n\n\
Errors are RFC 9457 problem documents (`application/problem+json`): 400 for a body \
that is not JSON or a request with two `Authorization` headers; 404 for an unknown, \
deleted or expired session (ids are UUIDs in their canonical spelling, hyphenated and \
lower-case; other spellings name no session); 414 for a request target over 8 KiB and \
431 for more than 100 headers or 32 KiB of them; 409 for a stale or \
conflicting `step`; 413 for a body over the size limit; 415 for a content type other \
than JSON; 422 for well-formed JSON with invalid values (wrong type, unknown or missing \
field, number out of range such as `1e999`, failed validation), each field named in \
`errors[].field` as a dotted path (at most 100 listed; `detail` counts the rest); 503 when the server holds its limit of live \
sessions, a request outlives the request timeout, or the session store cannot be \
reached or is contended (then with `Retry-After`; re-sending an observation is safe); \
500 otherwise.\n\n\
Access and limits (docs/security.md): when the server has API keys (`--api-keys FILE`, \
one `tenant:key` or `tenant:sha256:<hex>` a line) every `/v1` request needs \
`Authorization: Bearer KEY`, else 401 with `WWW-Authenticate: Bearer`; without keys the \
API is open. A session belongs to the tenant that created it: for any other tenant it \
is 404, exactly as an id that does not exist. `/healthz` and `/readyz` are always open; \
`/metrics` needs `Bearer METRICS_KEY` when `--metrics-key` is set. Limits, each a flag \
and a `COAX_*` variable: the request body (`--max-body-bytes`, default 1 MiB, 413), \
the time of one request (`--request-timeout-secs`, default 30 s, 503), the planner's \
work budget (`--max-plan-work`, 422), live sessions in all (`--max-sessions`, default \
10 000, 503) and per tenant (`--max-sessions-per-tenant`, default unlimited, 429 with \
`Retry-After`), hypotheses held by live sessions in all (`--max-total-hypotheses`, \
default 4 194 304, 503) and per tenant (`--max-tenant-hypotheses`, default 2 097 152, \
429), and `/v1` requests per tenant (`--rate-limit-per-sec`, with \
`--rate-limit-burst` defaulting to one second's worth; default off; 429 with \
`Retry-After`). Duplicate keys in a JSON object are refused (422, naming the key).\n\n\
Every answer carries `x-request-id`: the request's own when it is 1–128 visible ASCII \
characters, else a fresh UUID; the server's log lines of the request name it. Times are \
RFC 3339 in UTC (`2026-12-17T12:00:00.000Z`); every use of a session renews its expiry \
(`expires_at`) to the session TTL. Browsers may call the API only from the origins the \
server allows (`--cors-origins`; none by default)."
    ),
    modifiers(&BearerScheme),
    // The data of each event type of `GET /v1/sessions/{id}/events`, which a
    // `text/event-stream` response cannot name as its body.
    components(schemas(
        crate::wire::ObservationEvent,
        crate::wire::PlanEvent,
        crate::wire::LaggedEvent,
        crate::wire::EndEvent
    )),
    tags(
        (name = "sessions", description = "Sessions and their beliefs"),
        (name = "operations", description = "Liveness, readiness and metrics")
    )
)]
struct ApiDoc;

/// The `bearer` security scheme the `/v1` operations and `/metrics` name.
struct BearerScheme;

impl utoipa::Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let scheme = HttpBuilder::new()
            .scheme(HttpAuthScheme::Bearer)
            .description(Some(
                "An API key of the server's keys file (`--api-keys`), or the `/metrics` key",
            ))
            .build();
        openapi
            .components
            .get_or_insert_with(Default::default)
            .add_security_scheme("bearer", SecurityScheme::Http(scheme));
    }
}

/// The route table: every route with its handler and its OpenAPI operation.
fn table() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(
            sessions::create_session,
            session_list::list_sessions
        ))
        .routes(routes!(sessions::get_session, sessions::delete_session))
        .routes(routes!(observations::observe))
        .routes(routes!(plan::plan))
        .routes(routes!(events::events))
        .routes(routes!(health::healthz))
        .routes(routes!(health::readyz))
        .routes(routes!(health::metrics))
}

/// The routes over `state`, and their OpenAPI document.
pub(crate) fn router(state: AppState) -> (Router, utoipa::openapi::OpenApi) {
    let (router, mut api) = table().split_for_parts();
    finish(&mut api);
    (router.with_state(state), api)
}

/// The OpenAPI document of [`router`], from the route table alone: no state is
/// built (no planner pool, no settings read).
pub(crate) fn openapi() -> utoipa::openapi::OpenApi {
    let (_, mut api) = table().split_for_parts();
    finish(&mut api);
    api
}

/// What the route table's document gets on top, served and printed alike.
fn finish(api: &mut utoipa::openapi::OpenApi) {
    link_created_session(api);
    without_object_defaults(api);
}

/// Leaves out the `default` of a property whose default is an object (the robot's
/// and the human's action grids, the feature weights, the speed band): SDK
/// generators cannot take a default on a property that refers to another schema
/// (openapi-python-client drops the whole schema, and with it every schema that
/// uses it). The referred schema states its own fields' defaults where it has them,
/// and the property's description states the grid's.
fn without_object_defaults(api: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::{RefOr, Schema};
    let Some(components) = api.components.as_mut() else {
        return;
    };
    for schema in components.schemas.values_mut() {
        let RefOr::T(Schema::Object(object)) = schema else {
            continue;
        };
        for property in object.properties.values_mut() {
            if let RefOr::T(Schema::OneOf(one_of)) = property {
                if one_of.default.as_ref().is_some_and(|d| d.is_object()) {
                    one_of.default = None;
                }
            }
        }
    }
}

/// OpenAPI links from the `id` of `POST /v1/sessions`'s answer to the operations on
/// that session, so that clients and stateful fuzzers (schemathesis) can follow them.
fn link_created_session(api: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::extensions::Extensions;
    use utoipa::openapi::link::LinkBuilder;
    use utoipa::openapi::RefOr;
    let created = api
        .paths
        .paths
        .get_mut("/v1/sessions")
        .and_then(|item| item.post.as_mut())
        .and_then(|op| op.responses.responses.get_mut("201"));
    let Some(RefOr::T(created)) = created else {
        return;
    };
    for (name, operation) in [
        ("GetSession", "get_session"),
        ("DeleteSession", "delete_session"),
        ("Observe", "observe"),
        ("Plan", "plan"),
    ] {
        // utoipa 5.5 serialises `Link::operation_id` as `operation_id`, not as the
        // spec's `operationId`; the key goes in through the flattened extensions.
        let link = LinkBuilder::new()
            .parameter("id", "$response.body#/id")
            .extensions(Some(Extensions::from_iter([("operationId", operation)])))
            .build();
        created.links.insert(name.to_string(), RefOr::T(link));
    }
}
