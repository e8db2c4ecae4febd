//! The HTTP service (`docs/model.md` §6): a thin adapter from JSON over HTTP to
//! [`crate::model`].
//!
//! - [`routes`]: the one route table, from which the router and the OpenAPI
//!   document are both built, and one module per resource;
//! - [`extract`]: the JSON extractor; [`error`]: the problem-document error type;
//! - [`store`]: the [`SessionStore`] trait and its backends (in-process, Redis);
//! - [`events`]: the event stream of a session (Server-Sent Events);
//! - [`tenant`]: who owns a session; [`access`]: API keys and rate limits;
//!   [`tenant_sessions`]: what each tenant holds; [`owned_sessions`]: the store as
//!   one tenant sees it;
//! - [`metrics`]: Prometheus series; [`settings`]: flags and environment;
//!   [`setup_error`]: why the server cannot start;
//! - [`plan_queue`]: the planner's turns, round-robin by tenant;
//! - [`serve`]: the accept loop (connection cap, connection timeouts, graceful
//!   shutdown, its timeout); [`write_progress`]: what a connection's socket tells
//!   its response; [`deadline`]: the request timeout of the changing requests (the
//!   change commits and is answered, or neither); [`retry_after`]: the header's unit;
//! - [`embedded`]: a server inside this process on a loopback port (the simulator's
//!   and the load tests' embedded mode);
//! - [`request_id`]: `x-request-id`; [`logging`]: the log; [`cors`]: browsers;
//!   [`timestamp`]: times on the wire; [`process_metrics`]: the process's own series;
//! - [`healthcheck`]: `coax healthcheck`, the container's probe; [`ui`]: the
//!   dashboard `/ui`.
//!
//! The modules are private; what the binary, the tests and the clients use is
//! re-exported below by name (`docs/architecture.md`, "The library's public surface").

// An item only the crate uses says `pub(crate)`, so the re-exports stay the surface.
#![warn(unreachable_pub)]

mod access;
mod cors;
mod deadline;
mod embedded;
mod error;
mod events;
mod extract;
mod healthcheck;
mod logging;
mod metrics;
mod owned_sessions;
mod plan_queue;
mod process_metrics;
mod request_id;
mod retry_after;
mod routes;
mod serve;
mod settings;
mod setup_error;
mod shared_configs;
mod store;
mod tenant;
mod tenant_sessions;
mod timestamp;
mod ui;
mod write_progress;

use std::io;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{DefaultBodyLimit, MatchedPath, Request};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::{middleware, Extension, Router};
use tokio::sync::Semaphore;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use tower_http::LatencyUnit;
use tracing::Level;
use utoipa_swagger_ui::SwaggerUi;

pub use access::{Access, AccessSettings, ApiKeys};
pub use cors::parse_origin as parse_cors_origin;
pub use embedded::EmbeddedServer;
pub use error::ApiError;
pub use extract::decode as decode_json;
pub use healthcheck::{probe as healthcheck, target as healthcheck_target, HealthcheckError};
pub use logging::init as init_logging;
pub use metrics::{Metrics, ROUTES as METRIC_ROUTES};
pub use serve::{raise_fd_limit, serve, ConnectionSettings};
pub use settings::{Command, ServerSettings, Settings};
pub use setup_error::SetupError;
pub use store::{
    redis_codec, ListPage, MemoryStore, Record, RedisStore, SessionId, SessionStore,
    SessionSummary, StoreError, StoreFuture, StoreSpec, StoreSpecError, StoredRecord, Update,
};
pub use tenant::Tenant;
pub use ui::CONTENT_SECURITY_POLICY;

use crate::limits::Limits;
use crate::planner::{Planner, PlannerConfig};
use extract::BodyLimit;
use owned_sessions::OwnedSessions;
use tenant_sessions::TenantSessions;

/// What every handler shares: its [`AppFields`] behind one `Arc`, so that the
/// clones axum makes of it for each request (one per boxed layer and per `State`
/// extractor, ≈ 20 for an observation) each cost one reference count. Read through
/// `Deref`; a change before the app is built (`DerefMut`) copies the fields if they
/// are shared, so a clone stays an independent value as it was.
#[derive(Clone)]
pub struct AppState(Arc<AppFields>);

impl std::ops::Deref for AppState {
    type Target = AppFields;

    fn deref(&self) -> &AppFields {
        &self.0
    }
}

impl std::ops::DerefMut for AppState {
    fn deref_mut(&mut self) -> &mut AppFields {
        Arc::make_mut(&mut self.0)
    }
}

/// The fields of [`AppState`].
#[derive(Clone)]
pub struct AppFields {
    /// Where the sessions live.
    pub store: Arc<dyn SessionStore>,
    pub(crate) limits: Limits,
    pub(crate) metrics: Arc<Metrics>,
    /// The planner and its dedicated thread pool.
    pub planner: Arc<Planner>,
    /// Largest request body, bytes.
    pub(crate) max_body_bytes: usize,
    /// Longest a request may take.
    pub request_timeout: Duration,
    /// How long an idle session lives: every use renews it to this.
    pub(crate) session_ttl: Duration,
    /// How much longer than `request_timeout` the router's backstop timeout waits:
    /// a change that claimed its commit before the deadline is answered with its
    /// result ([`deadline`]); two store calls and a second.
    pub(crate) commit_grace: Duration,
    /// API keys, the `/metrics` key and the request rate limit.
    pub access: Arc<Access>,
    /// What each tenant holds: live sessions and hypotheses, under their limits.
    pub(crate) tenant_sessions: Arc<TenantSessions>,
    /// One permit per plan admitted (running or queued for the planner's pool).
    pub plan_slots: Arc<Semaphore>,
    /// The number of those permits, `--max-queued-plans`.
    pub(crate) plan_limit: usize,
    /// Which admitted plan has the planner's pool, and the turns of the others:
    /// round-robin by tenant, at most `--max-plans-per-tenant` of each when there are
    /// several tenants.
    pub(crate) plan_queue: Arc<plan_queue::PlanQueue>,
    /// The CORS layer of `--cors-origins` (`None`: off).
    pub(crate) cors: Option<tower_http::cors::CorsLayer>,
    /// `true` once the server stops: running plans are abandoned (503), so that
    /// SIGTERM ends the process within seconds.
    pub stopping: Arc<tokio::sync::watch::Sender<bool>>,
    /// The event streams: watched sessions' recent events and the open streams.
    pub events: Arc<events::Hub>,
    /// One copy of each configuration the live sessions were created with.
    pub(crate) configs: Arc<shared_configs::SharedConfigs>,
}

impl AppState {
    /// The state of a server with `settings` over `store`.
    ///
    /// # Panics
    /// When the API keys file cannot be read or is invalid, or the planner's pool
    /// does not start; [`AppState::try_new`] returns that as an error.
    pub fn new(store: Arc<dyn SessionStore>, settings: &ServerSettings) -> Self {
        Self::try_new(store, settings).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The state of a server with `settings` over `store`, or why the settings
    /// cannot be used (the API keys file, the planner's pool).
    pub fn try_new(
        store: Arc<dyn SessionStore>,
        settings: &ServerSettings,
    ) -> Result<Self, SetupError> {
        let access = Access::from_settings(&settings.access)?;
        let size = |n: u64| usize::try_from(n).unwrap_or(usize::MAX);
        let quotas = tenant_sessions::Quotas {
            sessions_per_tenant: if store.counts_tenant_sessions() {
                usize::MAX
            } else {
                settings
                    .access
                    .max_sessions_per_tenant
                    .map_or(usize::MAX, size)
            },
            hypotheses_per_tenant: size(settings.max_tenant_hypotheses),
            hypotheses: size(settings.max_total_hypotheses),
        };
        let tenant_sessions = Arc::new(TenantSessions::new(quotas, settings.session_ttl()));
        let limits = settings.limits();
        let plan_limit = usize::try_from(settings.max_queued_plans)
            .unwrap_or(usize::MAX)
            .min(Semaphore::MAX_PERMITS);
        // A tenant's share leaves room in the queue for the others; with one tenant
        // there are none, and the queue alone bounds its plans.
        let per_tenant = if access.tenants() > 1 {
            size(settings.max_plans_per_tenant)
        } else {
            plan_limit
        };
        let redis = match &settings.store {
            StoreSpec::Redis(url) => Some((url.as_str(), settings.store_timeout())),
            StoreSpec::Memory => None,
        };
        let events = events::Hub::new(&settings.streams, settings.session_ttl(), redis)
            .map_err(store::OpenError::from)?;
        let planner = Planner::new(PlannerConfig::from_limits(
            &limits,
            settings.planner_threads(),
        ))?;
        Ok(Self(Arc::new(AppFields {
            store,
            limits,
            metrics: Arc::default(),
            planner: Arc::new(planner),
            max_body_bytes: settings.max_body_bytes,
            request_timeout: settings.request_timeout(),
            session_ttl: settings.session_ttl(),
            commit_grace: 2 * settings.store_timeout() + Duration::from_secs(1),
            access: Arc::new(access),
            tenant_sessions,
            plan_slots: Arc::new(Semaphore::new(plan_limit)),
            plan_limit,
            plan_queue: Arc::new(plan_queue::PlanQueue::new(per_tenant)),
            cors: cors::layer(&settings.cors_origins),
            stopping: Arc::new(tokio::sync::watch::Sender::new(false)),
            events,
            configs: Arc::default(),
        })))
    }

    /// When a session used now expires, RFC 3339: every use renews it to the TTL.
    pub fn expires_if_used_now(&self) -> String {
        timestamp::rfc3339(std::time::SystemTime::now() + self.session_ttl)
    }

    /// The sessions of `tenant`, its counts kept in step with every store answer.
    pub fn sessions_of<'a>(&'a self, tenant: &'a Tenant) -> OwnedSessions<'a> {
        OwnedSessions::new(&self.store, &self.tenant_sessions, tenant)
    }
}

/// The whole service: the route table, `/openapi.json`, `/docs`, the dashboard `/ui`
/// ([`ui`]), and the middleware
/// (metrics, one tracing span per request, timeout, body limit, problem bodies for
/// errors raised outside the handlers, a 500 problem document for a panic).
pub fn app(state: AppState) -> Router {
    app_with(state, Router::new())
}

/// [`app`] with `extra` routes merged beside the route table, under the same
/// middleware: how a test exercises the middleware on a route of its own (one that
/// panics, say) without the service having one.
pub fn app_with(state: AppState, extra: Router) -> Router {
    let limit = state.max_body_bytes;
    let timeout = state.request_timeout;
    let backstop = timeout + state.commit_grace;
    let metrics = Arc::clone(&state.metrics);
    let access = Arc::clone(&state.access);
    let cors = state.cors.clone();
    let (router, api) = routes::router(state);
    let router = router
        .merge(extra)
        .merge(SwaggerUi::new("/docs").url("/openapi.json", api))
        .merge(ui::router())
        .fallback(|| async {
            error::problem_response(&error::problem(
                StatusCode::NOT_FOUND,
                "no such resource".into(),
                Vec::new(),
            ))
        })
        .layer(Extension(BodyLimit(limit)))
        // axum's own 2 MB default would otherwise cap bodies below a larger setting.
        .layer(DefaultBodyLimit::max(limit))
        .layer(RequestBodyLimitLayer::new(limit))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::SERVICE_UNAVAILABLE,
            backstop,
        ))
        .layer(middleware::from_fn(
            move |req: Request, next: middleware::Next| deadline::stamp(timeout, req, next),
        ))
        .layer(middleware::map_response(move |r: Response| async move {
            problem_for_bare_error(r, limit, timeout)
        }))
        // Before the body is read: an unauthenticated or rate-limited request costs
        // no more than its headers.
        .layer(middleware::from_fn_with_state(access, access::guard))
        .layer(middleware::from_fn(bounded_head))
        // Inside the trace, metrics and request-id layers, so that a panic's 500 is
        // logged, counted and carries the id like any other answer.
        .layer(CatchPanicLayer::custom(error::panic_response))
        // One line per request at INFO (target `tower_http`, so `RUST_LOG=info,tower_http=warn`
        // drops them), with method, route template, status, latency and request id.
        // Refusals that matter to an operator (5xx) are logged by `ApiError` at WARN/ERROR.
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &Request| {
                    let route = req
                        .extensions()
                        .get::<MatchedPath>()
                        .map_or("unmatched", MatchedPath::as_str);
                    // At ERROR, so that it is enabled under any filter: every event
                    // of the request, at any level, carries its id.
                    tracing::error_span!(
                        "request",
                        method = %req.method(),
                        route,
                        request_id = request_id::of(req),
                    )
                })
                .on_response(
                    DefaultOnResponse::new()
                        .level(Level::INFO)
                        .latency_unit(LatencyUnit::Micros),
                )
                // A 500's cause is logged once, by `ApiError`; not again here.
                .on_failure(()),
        )
        .layer(middleware::from_fn_with_state(metrics, metrics::track));
    // Outside the API-key check: a preflight carries no credentials.
    let router = match cors {
        Some(cors) => router.layer(cors),
        None => router,
    };
    // Outermost, so that every answer has the id, a preflight's included.
    router.layer(middleware::from_fn(request_id::assign))
}

/// The OpenAPI document of [`app`], as served at `/openapi.json`, built from the
/// route table alone.
pub fn openapi() -> utoipa::openapi::OpenApi {
    routes::openapi()
}

/// Longest request target (path and query) answered other than 414, bytes.
pub const MAX_URI_BYTES: usize = 8 * 1024;
/// Most request headers answered other than 431.
pub const MAX_HEADERS: usize = 100;
/// Largest total size of the request headers (names and values), bytes, answered
/// other than 431.
pub const MAX_HEADER_BYTES: usize = 32 * 1024;

/// Middleware: 414 and 431 as problem documents for a request target or headers
/// over [`MAX_URI_BYTES`], [`MAX_HEADERS`] or [`MAX_HEADER_BYTES`]. hyper's own
/// limits lie further out (a 65 534-byte target, [`serve::HYPER_MAX_HEADERS`]
/// headers, a head of ~400 KB) and are answered by hyper itself, without a body.
async fn bounded_head(req: Request, next: middleware::Next) -> Response {
    let uri = req.uri().path_and_query().map_or(0, |p| p.as_str().len());
    if uri > MAX_URI_BYTES {
        return error::problem_response(&error::problem(
            StatusCode::URI_TOO_LONG,
            format!("the request target is {uri} bytes, over the limit of {MAX_URI_BYTES}"),
            Vec::new(),
        ));
    }
    let headers = req.headers();
    let bytes: usize = headers
        .iter()
        .map(|(name, value)| name.as_str().len() + value.len())
        .sum();
    if headers.len() > MAX_HEADERS || bytes > MAX_HEADER_BYTES {
        return error::problem_response(&error::problem(
            StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            format!(
                "{} headers of {bytes} bytes; the limits are {MAX_HEADERS} headers and \
                 {MAX_HEADER_BYTES} bytes",
                headers.len()
            ),
            Vec::new(),
        ));
    }
    next.run(req).await
}

/// Gives an error response that is not a problem document (raised by the router or
/// a middleware: 405, 413, the timeout's 503) a problem document.
fn problem_for_bare_error(response: Response, limit: usize, timeout: Duration) -> Response {
    let status = response.status();
    let is_problem = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes() == error::PROBLEM_JSON.as_bytes());
    if !(status.is_client_error() || status.is_server_error()) || is_problem {
        return response;
    }
    let detail = match status {
        StatusCode::PAYLOAD_TOO_LARGE => format!("the body is over the limit of {limit} bytes"),
        StatusCode::SERVICE_UNAVAILABLE => format!(
            "the request took longer than the server's limit of {} s",
            timeout.as_secs_f64()
        ),
        StatusCode::METHOD_NOT_ALLOWED => "this resource does not support the method".into(),
        _ => status.canonical_reason().unwrap_or("error").into(),
    };
    let (mut parts, _) = response.into_parts();
    let fresh = error::problem_response(&error::problem(status, detail, Vec::new()));
    parts.headers.remove(header::CONTENT_LENGTH);
    let (fresh_parts, body) = fresh.into_parts();
    parts.headers.extend(fresh_parts.headers);
    Response::from_parts(parts, body).into_response()
}

/// A bound, not yet running server.
pub struct Application {
    listener: tokio::net::TcpListener,
    router: Router,
    store: Arc<dyn SessionStore>,
    connections: serve::ConnectionSettings,
    stopping: Arc<tokio::sync::watch::Sender<bool>>,
}

impl Application {
    /// Binds `settings.bind` (port 0: a free port) and builds the service over the
    /// store `settings.store` names ([`store::open`]).
    pub async fn build(settings: &ServerSettings) -> Result<Self, SetupError> {
        let store = store::open(&settings.store_settings()).await?;
        let state = AppState::try_new(Arc::clone(&store), settings)?;
        match state.access.keys() {
            None => tracing::warn!(
                "no API keys configured (--api-keys): /v1 is open to anyone who can reach it"
            ),
            Some(keys) => tracing::info!(tenants = keys.tenants(), "API keys required on /v1"),
        }
        let mut connections = settings.connections();
        let fd_limit = serve::raise_fd_limit();
        connections.max_connections = serve::connection_cap(connections.max_connections, fd_limit);
        tracing::info!(
            open_files = fd_limit,
            max_connections = connections.max_connections,
            "connection limit"
        );
        let listener = tokio::net::TcpListener::bind(settings.bind).await?;
        let stopping = Arc::clone(&state.stopping);
        Ok(Self {
            stopping,
            listener,
            router: app(state),
            store,
            connections,
        })
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// The port actually bound (the one picked for port 0).
    pub fn port(&self) -> io::Result<u16> {
        Ok(self.local_addr()?.port())
    }

    /// Serves until `shutdown` completes, then finishes the requests in flight.
    pub async fn run_until(
        self,
        shutdown: impl std::future::Future<Output = ()> + Send + 'static,
    ) -> io::Result<()> {
        let upkeep = store::upkeep::spawn(&self.store);
        let stopping = self.stopping;
        let shutdown = async move {
            shutdown.await;
            // Abandon the plans in flight: graceful shutdown then waits only for
            // requests that end quickly.
            stopping.send_replace(true);
        };
        let result = serve::serve(self.listener, self.router, self.connections, shutdown).await;
        if let Some(upkeep) = upkeep {
            upkeep.abort();
        }
        result
    }

    /// Serves until SIGINT or SIGTERM.
    pub async fn run(self) -> io::Result<()> {
        self.run_until(shutdown_signal()).await
    }
}

/// Completes on SIGINT (Ctrl-C) or, on Unix, SIGTERM.
pub async fn shutdown_signal() {
    let interrupt = async {
        if let Err(e) = tokio::signal::ctrl_c().await {
            tracing::error!(error = %e, "cannot listen for SIGINT");
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(e) => {
                tracing::error!(error = %e, "cannot listen for SIGTERM");
                std::future::pending::<()>().await;
            }
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = interrupt => tracing::info!("SIGINT: shutting down"),
        () = terminate => tracing::info!("SIGTERM: shutting down"),
    }
}
