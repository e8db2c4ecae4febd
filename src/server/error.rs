//! The one HTTP error type: every failure becomes an RFC 9457 problem document
//! (`application/problem+json`), its status chosen in [`ApiError::status`] by one
//! exhaustive `match` over the domain errors.
//!
//! Status policy (also in the OpenAPI document):
//! - 400: the body is not JSON (syntax error, trailing characters, truncated);
//! - 404: no live session has the id (never created, deleted, expired, not a UUID);
//! - 409: the observation's `step` is older than the last applied one, or equal to
//!   it with another body;
//! - 413: the body is over the size limit; 415: the content type is not JSON;
//! - 422: well-formed JSON whose values are invalid: wrong types, unknown or missing
//!   fields, numbers out of range (`1e999`), failed validation, steps that do not
//!   increase within a batch, an observation no hypothesis can explain, a plan over
//!   the planner's work budget or the exhaustive limit, or with no feasible answer;
//! - 401: keys are configured and the request has no valid `Authorization: Bearer`
//!   key (with `WWW-Authenticate: Bearer`);
//! - 429 (with `Retry-After`): the tenant is over its request rate, or holds its
//!   limit of live sessions, or it or the server holds its limit of event streams;
//! - 503: the server holds its limit of live sessions (a capacity condition of the
//!   server, not the client's request rate, hence not 429);
//! - 503 with `Retry-After` when the session store cannot be reached (Redis down or
//!   too slow) or the session was changed concurrently too often to apply the
//!   update; nothing was applied, and re-sending the request is safe (the `step`
//!   rule answers a request that did get through as a retry);
//! - 503 also from `/readyz` when the session store does not answer;
//! - 503 with `Retry-After` when the planner holds its limit of queued plans: an
//!   overloaded planner answers at once rather than letting requests pile up until
//!   they time out;
//! - 500: anything else, a panic included; the body says nothing internal and the
//!   cause is logged once.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};

use super::store::StoreError;
use crate::model::SessionError;
use crate::planner::PlanError;
use crate::wire::ValidationErrors;
use crate::wire::{FieldError, Problem};

/// The media type of every error body.
pub(crate) const PROBLEM_JSON: &str = "application/problem+json";

/// `Retry-After` of a 503 for a store that is down or contended, s: long enough
/// for a reconnect attempt (the Redis store retries its connection within ~1 s),
/// short enough that a client loses little time.
pub(crate) const RETRY_AFTER_SECS: u32 = 1;

/// Why a request is refused: each variant is answered with its status
/// ([`ApiError::status`]) and a problem document naming the offending fields.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON; `field` is where parsing stopped, when known.
    #[error("malformed JSON: {message}")]
    MalformedJson {
        /// The path of the value parsing stopped at (`human.model`), if any.
        field: Option<String>,
        /// What the parser found wrong there.
        message: String,
    },
    /// Well-formed input with invalid values, each field named.
    #[error("invalid request: {0}")]
    Invalid(ValidationErrors),
    /// The body is not declared `application/json`.
    #[error("unsupported content type")]
    UnsupportedMediaType,
    /// The body is longer than `--max-body-bytes`.
    #[error("the body is over the limit of {limit} bytes")]
    PayloadTooLarge {
        /// The body limit, bytes.
        limit: usize,
    },
    /// The path's id is not a UUID, so it names no session.
    #[error("no session {0}")]
    UnknownSession(String),
    /// An observation request the session refused; `batch` tells how fields are named.
    #[error("{error}")]
    Observation {
        /// What the session refused.
        error: SessionError,
        /// The request was a batch: fields are named `observations[i].…`.
        batch: bool,
    },
    /// A plan request the planner refused (too big, or nothing feasible).
    #[error("{0}")]
    Plan(PlanError),
    /// A store call failed; the status follows the [`StoreError`].
    #[error(transparent)]
    Store(StoreError),
    /// The session store does not answer (`/readyz`); the cause is logged only.
    #[error("the session store is not reachable or not usable (see the log)")]
    Unready(StoreError),
    /// No valid API key (keys are configured); the key is never part of the message.
    #[error("a valid API key is required: `Authorization: Bearer KEY`")]
    Unauthorized,
    /// The tenant is over its request rate; `retry_after` in whole seconds.
    #[error("too many requests: retry in {retry_after} s")]
    RateLimited {
        /// Seconds until a request is admitted again (`Retry-After`).
        retry_after: u64,
    },
    /// The tenant holds `limit` live sessions; one expires in `retry_after` s at most.
    #[error("this tenant holds its limit of {limit} live sessions")]
    TenantSessionLimit {
        /// Live sessions a tenant may hold.
        limit: usize,
        /// Seconds until one of them expires at the latest (`Retry-After`).
        retry_after: u64,
    },
    /// The tenant's live sessions hold `held` hypotheses; `requested` more would pass
    /// its `limit`. One of its sessions expires in `retry_after` s at most.
    #[error("this tenant's sessions hold {held} hypotheses; {requested} more would pass its limit of {limit}")]
    TenantHypothesisLimit {
        /// Hypotheses a tenant's live sessions may hold together.
        limit: usize,
        /// Hypotheses they hold now.
        held: usize,
        /// Hypotheses of the session asked for.
        requested: usize,
        /// Seconds until one of its sessions expires at the latest (`Retry-After`).
        retry_after: u64,
    },
    /// All live sessions together hold the server's limit of hypotheses.
    #[error("the server's sessions hold its limit of {limit} hypotheses; retry later")]
    HypothesisLimit {
        /// `--max-total-hypotheses`.
        limit: usize,
    },
    /// The tenant (`per_tenant`) or the server holds its limit of open event streams.
    #[error("{} holds its limit of {limit} open event streams; close one or retry later", if *per_tenant { "this tenant" } else { "the server" })]
    StreamLimit {
        /// Open streams allowed (per tenant, or for the whole server).
        limit: usize,
        /// The tenant's limit was reached, not the server's.
        per_tenant: bool,
    },
    /// The planner holds `limit` plans, running or waiting for its threads.
    #[error("the planner is busy with its limit of {limit} queued plans; retry later")]
    PlannerBusy {
        /// `--max-queued-plans`.
        limit: usize,
    },
    /// The tenant holds `limit` plans, running or waiting for the planner.
    #[error("this tenant has its limit of {limit} plans running or waiting; retry later")]
    TenantPlanLimit {
        /// `--max-plans-per-tenant`.
        limit: usize,
    },
    /// A request header is malformed or repeated (400); `name` is lower-case.
    #[error("header `{name}`: {message}")]
    BadHeader {
        /// The header's name, lower-case.
        name: &'static str,
        /// What is wrong with its value.
        message: String,
    },
    /// The server is stopping (SIGTERM) and abandoned the request's work.
    #[error("the server is shutting down; retry on another replica or later")]
    ShuttingDown,
    /// The request outlived the request timeout; nothing was changed.
    #[error("the request took longer than the server's limit of {} s", limit.as_secs_f64())]
    Timeout {
        /// `--request-timeout-secs`.
        limit: std::time::Duration,
    },
    /// A bug or a failure of the machinery; the message is logged, never sent.
    #[error("internal error: {0}")]
    Internal(String),
}

impl From<ValidationErrors> for ApiError {
    fn from(e: ValidationErrors) -> Self {
        Self::Invalid(e)
    }
}

impl From<PlanError> for ApiError {
    fn from(e: PlanError) -> Self {
        Self::Plan(e)
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::TenantFull { limit, retry_after } => {
                Self::TenantSessionLimit { limit, retry_after }
            }
            e => Self::Store(e),
        }
    }
}

impl ApiError {
    /// The HTTP status this error is answered with.
    pub fn status(&self) -> StatusCode {
        match self {
            Self::MalformedJson { .. } | Self::BadHeader { .. } => StatusCode::BAD_REQUEST,
            Self::Invalid(_) => StatusCode::UNPROCESSABLE_ENTITY,
            Self::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            Self::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            Self::UnknownSession(_) => StatusCode::NOT_FOUND,
            Self::Observation { error, .. } => match error {
                SessionError::StaleStep { .. } | SessionError::ConflictingRetry { .. } => {
                    StatusCode::CONFLICT
                }
                SessionError::BatchNotIncreasing { .. } | SessionError::Belief { .. } => {
                    StatusCode::UNPROCESSABLE_ENTITY
                }
            },
            Self::Plan(error) => match error {
                PlanError::OverBudget { .. }
                | PlanError::TooManySequences { .. }
                | PlanError::NoFeasiblePlan { .. } => StatusCode::UNPROCESSABLE_ENTITY,
                PlanError::Cancelled => StatusCode::SERVICE_UNAVAILABLE,
            },
            Self::Store(error) => match error {
                StoreError::NotFound(_) => StatusCode::NOT_FOUND,
                StoreError::Full { .. } => StatusCode::SERVICE_UNAVAILABLE,
                StoreError::TenantFull { .. } => StatusCode::TOO_MANY_REQUESTS,
                StoreError::Backend(_) => StatusCode::INTERNAL_SERVER_ERROR,
                StoreError::Unavailable(_) | StoreError::Contended { .. } => {
                    StatusCode::SERVICE_UNAVAILABLE
                }
            },
            Self::Unready(_)
            | Self::PlannerBusy { .. }
            | Self::Timeout { .. }
            | Self::ShuttingDown => StatusCode::SERVICE_UNAVAILABLE,
            Self::Unauthorized => StatusCode::UNAUTHORIZED,
            Self::RateLimited { .. }
            | Self::TenantSessionLimit { .. }
            | Self::TenantHypothesisLimit { .. }
            | Self::TenantPlanLimit { .. }
            | Self::StreamLimit { .. } => StatusCode::TOO_MANY_REQUESTS,
            Self::HypothesisLimit { .. } => StatusCode::SERVICE_UNAVAILABLE,
            Self::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The problem document; for a 500, or a store that cannot be reached, it says
    /// nothing of the cause.
    pub fn problem(&self) -> Problem {
        let status = self.status();
        if status == StatusCode::INTERNAL_SERVER_ERROR {
            return problem(status, "An internal error occurred.".into(), Vec::new());
        }
        let (errors, more) = bounded(self.field_errors());
        let detail = match self {
            Self::Store(StoreError::Unavailable(_)) => {
                "the session store cannot be reached; retry later (re-sending an observation is safe)".into()
            }
            // Built from the listed, clipped errors: never the whole list.
            Self::Invalid(_) => {
                let shown: Vec<String> = errors
                    .iter()
                    .take(3)
                    .map(|e| format!("{}: {}", e.field, e.message))
                    .collect();
                let mut detail = format!("invalid request: {}", shown.join("; "));
                let unshown = errors.len().saturating_sub(3) + more;
                if unshown > 0 {
                    detail.push_str(&format!("; and {unshown} more"));
                }
                detail
            }
            _ => clip(&self.to_string(), MAX_DETAIL_BYTES),
        };
        let detail = if more > 0 {
            format!(
                "{detail} ({} errors; the first {MAX_LISTED_ERRORS} are listed, and {more} more)",
                MAX_LISTED_ERRORS + more
            )
        } else {
            detail
        };
        let Some((slug, title)) = self.class() else {
            return problem(status, detail, errors);
        };
        Problem {
            kind: format!("urn:coax:problem:{slug}"),
            title: title.into(),
            status: status.as_u16(),
            detail,
            errors,
        }
    }

    /// Seconds after which a retry may succeed, for the `Retry-After` header.
    fn retry_after(&self) -> Option<u64> {
        match self {
            Self::Store(StoreError::Unavailable(_) | StoreError::Contended { .. })
            | Self::Unready(_)
            | Self::PlannerBusy { .. }
            | Self::TenantPlanLimit { .. }
            | Self::ShuttingDown
            | Self::HypothesisLimit { .. }
            | Self::StreamLimit { .. } => Some(u64::from(RETRY_AFTER_SECS)),
            Self::RateLimited { retry_after }
            | Self::TenantSessionLimit { retry_after, .. }
            | Self::TenantHypothesisLimit { retry_after, .. } => Some(*retry_after),
            Self::Unauthorized => None,
            Self::MalformedJson { .. }
            | Self::BadHeader { .. }
            | Self::Invalid(_)
            | Self::UnsupportedMediaType
            | Self::PayloadTooLarge { .. }
            | Self::UnknownSession(_)
            | Self::Observation { .. }
            | Self::Plan(_)
            | Self::Store(
                StoreError::NotFound(_) | StoreError::Full { .. } | StoreError::TenantFull { .. },
            )
            | Self::Store(StoreError::Backend(_))
            | Self::Timeout { .. }
            | Self::Internal(_) => None,
        }
    }

    /// The problem type's slug and title; `None` for a bare HTTP status
    /// (`about:blank`).
    fn class(&self) -> Option<(&'static str, &'static str)> {
        match self {
            Self::MalformedJson { .. } => Some(("malformed-json", "Malformed JSON")),
            Self::BadHeader { .. } => Some(("bad-header", "Bad request header")),
            Self::Invalid(_) => Some(("invalid-request", "Invalid request")),
            Self::Observation { error, .. } => match error {
                SessionError::StaleStep { .. } | SessionError::ConflictingRetry { .. } => {
                    Some(("step-conflict", "Step conflict"))
                }
                SessionError::BatchNotIncreasing { .. } | SessionError::Belief { .. } => {
                    Some(("invalid-request", "Invalid request"))
                }
            },
            Self::UnknownSession(_) | Self::Store(StoreError::NotFound(_)) => {
                Some(("session-not-found", "Session not found"))
            }
            Self::Store(StoreError::Full { .. }) => {
                Some(("session-limit", "Session limit reached"))
            }
            Self::Store(StoreError::TenantFull { .. }) => {
                Some(("tenant-session-limit", "Tenant session limit reached"))
            }
            Self::Store(StoreError::Unavailable(_)) => {
                Some(("store-unavailable", "Session store unavailable"))
            }
            Self::Store(StoreError::Contended { .. }) => {
                Some(("session-contended", "Session busy"))
            }
            Self::Unready(_) => Some(("not-ready", "Not ready")),
            Self::PlannerBusy { .. } => Some(("planner-busy", "Planner busy")),
            Self::TenantPlanLimit { .. } => {
                Some(("tenant-plan-limit", "Tenant plan limit reached"))
            }
            Self::ShuttingDown => Some(("shutting-down", "Shutting down")),
            Self::Unauthorized => Some(("unauthorized", "Unauthorized")),
            Self::RateLimited { .. } => Some(("rate-limited", "Too many requests")),
            Self::TenantSessionLimit { .. } => {
                Some(("tenant-session-limit", "Tenant session limit reached"))
            }
            Self::TenantHypothesisLimit { .. } => {
                Some(("tenant-hypothesis-limit", "Tenant hypothesis limit reached"))
            }
            Self::HypothesisLimit { .. } => {
                Some(("hypothesis-limit", "Server hypothesis limit reached"))
            }
            Self::StreamLimit { .. } => Some(("stream-limit", "Stream limit reached")),
            Self::Plan(error) => match error {
                PlanError::OverBudget { .. } | PlanError::TooManySequences { .. } => {
                    Some(("plan-too-large", "Plan request too large"))
                }
                PlanError::NoFeasiblePlan { .. } => Some(("no-feasible-plan", "No feasible plan")),
                PlanError::Cancelled => None,
            },
            Self::UnsupportedMediaType
            | Self::PayloadTooLarge { .. }
            | Self::Store(StoreError::Backend(_))
            | Self::Timeout { .. }
            | Self::Internal(_) => None,
        }
    }

    fn field_errors(&self) -> Vec<FieldError> {
        let one = |field: String, message: String| vec![FieldError { field, message }];
        match self {
            Self::MalformedJson { field, message } => field
                .clone()
                .map(|f| one(f, message.clone()))
                .unwrap_or_default(),
            Self::Invalid(errors) => errors.0.clone(),
            Self::BadHeader { name, message } => one(format!("header:{name}"), message.clone()),
            Self::Observation { error, batch } => {
                let at = |index: usize, name: &str| match (batch, name) {
                    (true, "") => format!("observations[{index}]"),
                    (true, _) => format!("observations[{index}].{name}"),
                    (false, _) => name.to_string(),
                };
                let field = match error {
                    SessionError::StaleStep { .. } | SessionError::ConflictingRetry { .. } => {
                        at(0, "step")
                    }
                    SessionError::BatchNotIncreasing { index, .. } => at(*index, "step"),
                    SessionError::Belief { index, .. } => at(*index, "human_action"),
                };
                one(field, error.to_string())
            }
            // The field a client changes to make the request acceptable.
            Self::Plan(PlanError::Cancelled) => Vec::new(),
            Self::Plan(error) => {
                let field = match error {
                    PlanError::OverBudget { .. } => "horizon",
                    PlanError::TooManySequences { .. } => "solver",
                    PlanError::NoFeasiblePlan { .. } | PlanError::Cancelled => "state",
                };
                one(field.to_string(), error.to_string())
            }
            Self::UnsupportedMediaType
            | Self::PayloadTooLarge { .. }
            | Self::UnknownSession(_)
            | Self::Store(_)
            | Self::Unready(_)
            | Self::PlannerBusy { .. }
            | Self::TenantPlanLimit { .. }
            | Self::Unauthorized
            | Self::RateLimited { .. }
            | Self::TenantSessionLimit { .. }
            | Self::StreamLimit { .. }
            | Self::Timeout { .. }
            | Self::ShuttingDown
            | Self::Internal(_) => Vec::new(),
            // The field whose size is refused.
            Self::TenantHypothesisLimit { .. } | Self::HypothesisLimit { .. } => {
                one("parameters".into(), self.to_string())
            }
        }
    }
}

/// Most field errors a problem document lists; `detail` counts the rest.
pub(crate) const MAX_LISTED_ERRORS: usize = 100;

/// Longest `field` or `message` of a listed error, bytes: longer ones are cut and end
/// in `…`, so that a huge name in a request is not echoed back.
pub(crate) const MAX_ECHO_BYTES: usize = 256;

/// Longest `detail`, bytes, cut likewise.
pub(crate) const MAX_DETAIL_BYTES: usize = 1024;

/// At most [`MAX_LISTED_ERRORS`] of `errors`, each clipped to [`MAX_ECHO_BYTES`],
/// and how many were left out.
fn bounded(mut errors: Vec<FieldError>) -> (Vec<FieldError>, usize) {
    let more = errors.len().saturating_sub(MAX_LISTED_ERRORS);
    errors.truncate(MAX_LISTED_ERRORS);
    for e in &mut errors {
        if e.field.len() > MAX_ECHO_BYTES {
            e.field = clip(&e.field, MAX_ECHO_BYTES);
        }
        if e.message.len() > MAX_ECHO_BYTES {
            e.message = clip(&e.message, MAX_ECHO_BYTES);
        }
    }
    (errors, more)
}

/// `text`, cut to at most `max` bytes on a character boundary, ending in `…` if cut.
pub(crate) fn clip(text: &str, max: usize) -> String {
    if text.len() <= max {
        return text.to_string();
    }
    let mut end = max.saturating_sub('…'.len_utf8());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}…", &text[..end])
}

/// A problem document for a bare HTTP status (`about:blank`, RFC 9457 §4.2.1).
pub(crate) fn problem(status: StatusCode, detail: String, errors: Vec<FieldError>) -> Problem {
    Problem {
        kind: "about:blank".into(),
        title: status.canonical_reason().unwrap_or("Error").into(),
        status: status.as_u16(),
        detail,
        errors,
    }
}

/// The answer to a panic in a handler or a middleware (the catch-panic layer of
/// [`crate::server::app`]): the 500 problem document of every internal error, the
/// panic's message logged once, never sent.
pub(crate) fn panic_response(panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let message = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("no message");
    ApiError::Internal(format!("panic: {message}")).into_response()
}

/// `problem` as an `application/problem+json` response.
pub(crate) fn problem_response(problem: &Problem) -> Response {
    let status = StatusCode::from_u16(problem.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    let body = serde_json::to_vec(problem).unwrap_or_default();
    (
        status,
        [(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON))],
        body,
    )
        .into_response()
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        match &self {
            Self::Unready(cause) => tracing::warn!(error = %cause, "not ready"),
            _ if status == StatusCode::INTERNAL_SERVER_ERROR => {
                tracing::error!(error = %self, "request failed");
            }
            _ if status.is_server_error() => tracing::warn!(error = %self, "request refused"),
            _ => {}
        }
        let mut response = problem_response(&self.problem());
        let headers = response.headers_mut();
        if let Some(secs) = self.retry_after() {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(secs));
        }
        if let Self::Unauthorized = self {
            headers.insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        response
    }
}
