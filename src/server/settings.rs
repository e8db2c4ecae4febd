//! The server's settings: command-line flags, each also an environment variable.

use std::net::SocketAddr;
use std::time::Duration;

use clap::{Args, Parser, Subcommand, ValueEnum};

use super::store::{StoreSettings, StoreSpec};
use crate::limits::Limits;

/// Coax: a belief-tracking, planning REST service for robot–human driving pairs.
#[derive(Debug, Clone, Parser)]
#[command(version, about)]
pub struct Settings {
    /// What to do; none is `serve`.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The server's flags (read by every command: `healthcheck` probes `--bind`).
    #[command(flatten)]
    pub server: ServerSettings,
}

/// The subcommands of `coax`.
#[derive(Debug, Clone, Subcommand)]
pub enum Command {
    /// Serve the API (the default).
    Serve,
    /// Print the OpenAPI document and exit (`coax openapi > openapi/openapi.json`).
    Openapi,
    /// Ask the server at the configured bind address for `GET /healthz`; exit 0 if
    /// it answers 200 within the timeout, 1 otherwise (the container HEALTHCHECK).
    Healthcheck {
        /// Give up after this long, ms.
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
}

/// How the server runs: where it listens, its store, timeouts and limits.
#[derive(Debug, Clone, Args)]
pub struct ServerSettings {
    /// Address to listen on; port 0 picks a free port.
    #[arg(long, env = "COAX_BIND", default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    /// Log line format, on stderr (text is coloured only on a terminal).
    #[arg(long, env = "COAX_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// Least severe level logged: error, warn, info (one line per request), debug
    /// or trace. `RUST_LOG`, when set, takes its place (finer: `info,tower_http=warn`).
    #[arg(long, env = "COAX_LOG_LEVEL", default_value = "info")]
    pub log_level: tracing::Level,
    /// Origins allowed to call the API from a browser (CORS), comma-separated, each
    /// `http(s)://host[:port]`, or `*` for any; none by default (CORS off).
    #[arg(long, env = "COAX_CORS_ORIGINS", value_delimiter = ',',
          value_parser = super::cors::parse_origin)]
    pub cors_origins: Vec<String>,
    /// A session idle for this long is deleted, s.
    #[arg(long, env = "COAX_SESSION_TTL_SECS", default_value_t = 3600,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub session_ttl_secs: u64,
    /// Most live sessions; creating one more is answered 503.
    #[arg(long, env = "COAX_MAX_SESSIONS", default_value_t = 10_000)]
    pub max_sessions: usize,
    /// Most hypotheses (the sum of |Φ|) held by all live sessions: the beliefs'
    /// memory budget, ~110 bytes each (4 194 304: ~450 MiB). Past it, creating a
    /// session is answered 503 with `Retry-After`.
    #[arg(long, env = "COAX_MAX_TOTAL_HYPOTHESES", default_value_t = 4_194_304,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_total_hypotheses: u64,
    /// Most hypotheses held by one tenant's live sessions (without API keys, by
    /// all clients together); past it, creating a session is answered 429.
    #[arg(long, env = "COAX_MAX_TENANT_HYPOTHESES", default_value_t = 2_097_152,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_tenant_hypotheses: u64,
    /// Largest request body, bytes; larger ones are answered 413.
    #[arg(long, env = "COAX_MAX_BODY_BYTES", default_value_t = 1024 * 1024)]
    pub max_body_bytes: usize,
    /// Longest a request may take, s; slower ones are answered 503.
    #[arg(long, env = "COAX_REQUEST_TIMEOUT_SECS", default_value_t = 30,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub request_timeout_secs: u64,
    /// Threads of the planner's dedicated pool (0: one per core). Planning never
    /// runs on the async workers.
    #[arg(long, env = "COAX_PLANNER_THREADS", default_value_t = 0)]
    pub planner_threads: usize,
    /// Plans admitted at once, running or waiting for the planner's threads; more
    /// are answered 503 with `Retry-After` instead of queueing.
    #[arg(long, env = "COAX_MAX_QUEUED_PLANS", default_value_t = 64,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_queued_plans: u64,
    /// Plans one tenant may have admitted
    /// at once, running or waiting; more are answered 429 with `Retry-After`. The
    /// planner runs one plan at a time and serves the waiting ones round-robin by
    /// tenant, so a plan waits for at most the plan running and one plan of each
    /// other tenant with plans waiting. It applies when the keys file names two or
    /// more tenants; one tenant (or every client, without keys) has no one to leave
    /// room for and is bounded by `--max-queued-plans` alone.
    #[arg(long, env = "COAX_MAX_PLANS_PER_TENANT", default_value_t = 16,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_plans_per_tenant: u64,
    /// Where sessions live: `memory` (this process only, lost on exit) or a Redis
    /// URL `redis://[[USER]:PASSWORD@]HOST:PORT/DB` (`rediss://` for TLS), shared
    /// by every replica that names it and kept across restarts.
    #[arg(long, env = "COAX_STORE", default_value = "memory")]
    pub store: StoreSpec,
    /// PEM file of the CA that a `rediss://` store's certificate must chain to
    /// (a private CA); without it, the public roots built in.
    #[arg(long, env = "COAX_REDIS_CA")]
    pub redis_ca: Option<std::path::PathBuf>,
    /// Longest one call to a networked session store may take, ms; a slower (or
    /// unreachable) store is answered 503 with `Retry-After`.
    #[arg(long, env = "COAX_STORE_TIMEOUT_MS", default_value_t = 1000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub store_timeout_ms: u64,
    /// Most connections open at once; lowered at start-up to stay below the
    /// open-files limit (whose soft value is raised to the hard one). Past it new
    /// connections wait in the listen backlog.
    #[arg(long, env = "COAX_MAX_CONNECTIONS", default_value_t = 16_384,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_connections: u64,
    /// Longest a request head may take to arrive, s, from the connection's accept
    /// or the request's first byte; slower connections are closed.
    #[arg(long, env = "COAX_HEADER_READ_TIMEOUT_SECS", default_value_t = 10,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub header_read_timeout_secs: u64,
    /// Longest a keep-alive connection may wait for its next request, s.
    #[arg(long, env = "COAX_IDLE_TIMEOUT_SECS", default_value_t = 120,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub idle_timeout_secs: u64,
    /// Longest a shutdown (SIGTERM, Ctrl-C) waits for the requests in flight and
    /// the open streams to finish, s; connections still open then are dropped.
    #[arg(long, env = "COAX_SHUTDOWN_TIMEOUT_SECS", default_value_t = 5,
          value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub shutdown_timeout_secs: u64,
    /// The size limits of one request.
    #[command(flatten)]
    pub limits: LimitSettings,
    /// Open event streams and what each watched session keeps for them.
    #[command(flatten)]
    pub streams: super::events::StreamSettings,
    /// API keys, `/metrics` key and per-tenant limits (docs/security.md).
    #[command(flatten)]
    pub access: super::access::AccessSettings,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line.
    Json,
}

/// Every field of [`Limits`], as a flag; the defaults are [`Limits::default`]'s.
#[derive(Debug, Clone, Args)]
pub struct LimitSettings {
    /// Largest |Φ| of a session.
    #[arg(long, env = "COAX_MAX_HYPOTHESES", default_value_t = Limits::default().max_hypotheses)]
    pub max_hypotheses: usize,
    /// Most estimated parameters per session.
    #[arg(long, env = "COAX_MAX_PARAMETERS", default_value_t = Limits::default().max_parameters)]
    pub max_parameters: usize,
    /// Largest action grid (U^H or U^R).
    #[arg(long, env = "COAX_MAX_ACTIONS", default_value_t = Limits::default().max_actions)]
    pub max_actions: usize,
    /// Most vehicles in one state.
    #[arg(long, env = "COAX_MAX_VEHICLES", default_value_t = Limits::default().max_vehicles)]
    pub max_vehicles: usize,
    /// Most observations in one batch.
    #[arg(long, env = "COAX_MAX_BATCH", default_value_t = Limits::default().max_batch)]
    pub max_batch: usize,
    /// Largest |acceleration| accepted in an observation, m/s².
    #[arg(long, env = "COAX_MAX_ABS_ACTION", default_value_t = Limits::default().max_abs_action)]
    pub max_abs_action: f64,
    /// Most stages K of a plan.
    #[arg(long, env = "COAX_MAX_HORIZON", default_value_t = Limits::default().max_horizon)]
    pub max_horizon: usize,
    /// Most steps a plan's stage may hold its action.
    #[arg(long, env = "COAX_MAX_HOLD", default_value_t = Limits::default().max_hold)]
    pub max_hold: usize,
    /// Most sequences |U^R|^K the `exhaustive` solver enumerates.
    #[arg(long, env = "COAX_MAX_PLAN_SEQUENCES", default_value_t = Limits::default().max_plan_sequences)]
    pub max_plan_sequences: u64,
    /// The planner's work budget per request (docs/planner.md).
    #[arg(long, env = "COAX_MAX_PLAN_WORK", default_value_t = Limits::default().max_plan_work)]
    pub max_plan_work: f64,
}

impl From<&LimitSettings> for Limits {
    fn from(s: &LimitSettings) -> Self {
        Self {
            max_hypotheses: s.max_hypotheses,
            max_parameters: s.max_parameters,
            max_actions: s.max_actions,
            max_vehicles: s.max_vehicles,
            max_batch: s.max_batch,
            max_abs_action: s.max_abs_action,
            max_horizon: s.max_horizon,
            max_hold: s.max_hold,
            max_plan_sequences: s.max_plan_sequences,
            max_plan_work: s.max_plan_work,
        }
    }
}

impl ServerSettings {
    /// The settings of `coax` run with no flags (`COAX_…` variables still apply).
    pub fn defaults() -> Self {
        Settings::parse_from(["coax"]).server
    }

    /// The size limits of one request, from the `--max-…` flags.
    pub fn limits(&self) -> Limits {
        Limits::from(&self.limits)
    }

    /// How long an idle session lives (`--session-ttl-secs`).
    pub fn session_ttl(&self) -> Duration {
        Duration::from_secs(self.session_ttl_secs)
    }

    /// The planner's pool size: `planner_threads`, or one per core.
    pub fn planner_threads(&self) -> usize {
        if self.planner_threads > 0 {
            self.planner_threads
        } else {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        }
    }

    /// Longest a request may take (`--request-timeout-secs`).
    pub fn request_timeout(&self) -> Duration {
        Duration::from_secs(self.request_timeout_secs)
    }

    /// The connection bounds, before the cap is fitted to the open-files limit.
    pub fn connections(&self) -> super::serve::ConnectionSettings {
        super::serve::ConnectionSettings {
            max_connections: usize::try_from(self.max_connections).unwrap_or(usize::MAX),
            header_read_timeout: Duration::from_secs(self.header_read_timeout_secs),
            idle_timeout: Duration::from_secs(self.idle_timeout_secs),
            shutdown_timeout: Duration::from_secs(self.shutdown_timeout_secs),
        }
    }

    /// Longest one call to the session store may take (`--store-timeout-ms`).
    pub fn store_timeout(&self) -> Duration {
        Duration::from_millis(self.store_timeout_ms)
    }

    /// What opening the session store needs.
    pub fn store_settings(&self) -> StoreSettings {
        StoreSettings {
            spec: self.store.clone(),
            limits: self.limits(),
            ttl: self.session_ttl(),
            max_sessions: self.max_sessions,
            max_sessions_per_tenant: self
                .access
                .max_sessions_per_tenant
                .map(|n| usize::try_from(n).unwrap_or(usize::MAX)),
            timeout: self.store_timeout(),
            redis_ca: self.redis_ca.clone(),
        }
    }
}
