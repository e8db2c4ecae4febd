//! A typed async client for the Coax v1 API (`docs/model.md` §6).
//!
//! The request and response types are the server's own ([`coax::wire`]), so the two
//! cannot drift apart. Observations are retried on transport errors and 5xx answers:
//! that is safe because the server applies a re-sent step with the same body only
//! once and answers it with the stored result.
//!
//! [`Client::sessions`] walks the caller's sessions page by page
//! ([`Client::list_sessions`] fetches one page); [`Client::events`] follows a
//! session's events as an [`EventStream`] that reopens a dropped connection by itself
//! and resumes with `Last-Event-ID`, so no event is lost or delivered twice
//! ([`events`](EventStream) says how).
//!
//! Against a server started with `--api-keys`, give the client its key with
//! [`Client::with_api_key`]: every request then carries `Authorization: Bearer KEY`
//! (the command-line tools read it from `--api-key` or `COAX_API_KEY`).
//!
//! ```no_run
//! # async fn demo() -> Result<(), coax_client::Error> {
//! use coax_client::{wire, Client};
//! let client = Client::new("http://127.0.0.1:8080");
//! let config: wire::SessionConfig = serde_json::from_str(
//!     r#"{"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]}"#,
//! ).unwrap();
//! let session = client.create_session(&config).await?;
//! println!("{} starts with entropy {:.3} nats", session.id, session.entropy);
//! # Ok(()) }
//! ```

use std::time::Duration;

mod events;
mod listing;
pub mod sse;

pub use events::{EventStream, IDLE_TIMEOUT};
pub use listing::Sessions;
pub use sse::{Event, EventData};

use reqwest::{Method, StatusCode};
use serde::{de::DeserializeOwned, Serialize};

pub use coax::wire;
use wire::{
    Observation, ObservationBatch, ObservationResponse, PlanRequest, PlanResponse, Problem,
    SessionConfig, SessionList, SessionView,
};

/// What can go wrong talking to Coax.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The server answered with a problem document (RFC 9457).
    #[error("{status}: {} — {}", problem.title, problem.detail)]
    Problem {
        status: StatusCode,
        problem: Box<Problem>,
    },
    /// The server answered an unexpected status without a problem document.
    #[error("unexpected {status}: {body}")]
    Unexpected { status: StatusCode, body: String },
    /// A 2xx answer whose body is not the expected JSON.
    #[error("cannot decode the {status} answer: {message}; body: {body}")]
    Decode {
        status: StatusCode,
        message: String,
        body: String,
    },
    /// Connection or timeout failure.
    #[error(transparent)]
    Transport(#[from] reqwest::Error),
    /// An event stream's server sent nothing for this long, not even a keep-alive.
    #[error("no answer within {0:?}")]
    Idle(Duration),
}

impl Error {
    /// The HTTP status, when the server answered.
    pub fn status(&self) -> Option<StatusCode> {
        match self {
            Error::Problem { status, .. }
            | Error::Unexpected { status, .. }
            | Error::Decode { status, .. } => Some(*status),
            Error::Transport(e) => e.status(),
            Error::Idle(_) => None,
        }
    }

    /// Transport failures and 5xx answers may succeed when retried.
    pub(crate) fn is_retryable(&self) -> bool {
        match self {
            Error::Transport(e) => e.is_connect() || e.is_timeout() || e.is_request(),
            Error::Problem { status, .. } | Error::Unexpected { status, .. } => {
                status.is_server_error()
            }
            Error::Decode { .. } => false,
            Error::Idle(_) => true,
        }
    }
}

/// How observation requests are retried.
#[derive(Debug, Clone, Copy)]
pub struct RetryPolicy {
    /// Attempts after the first.
    pub retries: u32,
    /// Delay before the first retry; doubled after each.
    pub backoff: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        Self {
            retries: 3,
            backoff: Duration::from_millis(50),
        }
    }
}

/// A Coax server at one base URL.
#[derive(Debug, Clone)]
pub struct Client {
    http: reqwest::Client,
    base: String,
    retry: RetryPolicy,
    /// Sent as `Authorization: Bearer` on every request when set.
    api_key: Option<String>,
}

impl Client {
    /// A client for the server at `base_url` (e.g. `http://127.0.0.1:8080`).
    pub fn new(base_url: impl Into<String>) -> Self {
        let http = reqwest::Client::builder()
            .timeout(Duration::from_secs(30))
            .build()
            .expect("a TLS backend is compiled in");
        Self::with_http(http, base_url)
    }

    /// A client using a configured `reqwest::Client` (timeouts, proxies, TLS).
    pub fn with_http(http: reqwest::Client, base_url: impl Into<String>) -> Self {
        let base = base_url.into().trim_end_matches('/').to_string();
        Self {
            http,
            base,
            retry: RetryPolicy::default(),
            api_key: None,
        }
    }

    /// Sends `Authorization: Bearer KEY` with every request (the server's
    /// `--api-keys`); `None` sends none.
    pub fn with_api_key(mut self, key: Option<String>) -> Self {
        self.api_key = key.filter(|k| !k.is_empty());
        self
    }

    pub fn with_retry(mut self, retry: RetryPolicy) -> Self {
        self.retry = retry;
        self
    }

    pub fn base_url(&self) -> &str {
        &self.base
    }

    /// `POST /v1/sessions`.
    pub async fn create_session(&self, config: &SessionConfig) -> Result<SessionView, Error> {
        self.send(Method::POST, "/v1/sessions", Some(config)).await
    }

    /// `GET /v1/sessions?limit=&cursor=`: one page of the caller's sessions, newest
    /// first (`limit` 1…500, `None`: the server's 50; `cursor`: the previous page's
    /// `next_cursor`). Renews no session.
    pub async fn list_sessions(
        &self,
        limit: Option<u32>,
        cursor: Option<&str>,
    ) -> Result<SessionList, Error> {
        let mut request = self.request(Method::GET, "/v1/sessions");
        if let Some(limit) = limit {
            request = request.query(&[("limit", limit.to_string())]);
        }
        if let Some(cursor) = cursor {
            request = request.query(&[("cursor", cursor)]);
        }
        decode(check(request.send().await?).await?).await
    }

    /// Every session of the caller, newest first, fetched `limit` at a time as
    /// [`Sessions::next`] needs them.
    pub fn sessions(&self, limit: Option<u32>) -> Sessions {
        Sessions::new(self.clone(), limit)
    }

    /// `GET /v1/sessions/{id}/events`, opened before it returns: follows the
    /// session's events, reconnecting with `Last-Event-ID` ([`EventStream`]);
    /// `last_event_id` resumes after that event.
    pub async fn events(&self, id: &str, last_event_id: Option<u64>) -> Result<EventStream, Error> {
        EventStream::open(self.clone(), id, last_event_id, IDLE_TIMEOUT).await
    }

    /// Like [`events`](Self::events), reopening a stream that is silent for
    /// `idle_timeout` (default [`IDLE_TIMEOUT`]).
    pub async fn events_with_idle_timeout(
        &self,
        id: &str,
        last_event_id: Option<u64>,
        idle_timeout: Duration,
    ) -> Result<EventStream, Error> {
        EventStream::open(self.clone(), id, last_event_id, idle_timeout).await
    }

    /// `GET /v1/sessions/{id}`.
    pub async fn session(&self, id: &str) -> Result<SessionView, Error> {
        self.send::<(), _>(Method::GET, &format!("/v1/sessions/{id}"), None)
            .await
    }

    /// `DELETE /v1/sessions/{id}`.
    pub async fn delete_session(&self, id: &str) -> Result<(), Error> {
        let path = format!("/v1/sessions/{id}");
        let response = self.request(Method::DELETE, &path).send().await?;
        check(response).await.map(drop)
    }

    /// `POST /v1/sessions/{id}/observations` with one observation, retried by the
    /// [`RetryPolicy`] (safe by the step rule).
    pub async fn observe(
        &self,
        id: &str,
        observation: &Observation,
    ) -> Result<ObservationResponse, Error> {
        self.send_retrying(&format!("/v1/sessions/{id}/observations"), observation)
            .await
    }

    /// `POST /v1/sessions/{id}/observations` with a batch, applied all or nothing.
    pub async fn observe_batch(
        &self,
        id: &str,
        observations: Vec<Observation>,
    ) -> Result<ObservationResponse, Error> {
        let body = ObservationBatch { observations };
        self.send_retrying(&format!("/v1/sessions/{id}/observations"), &body)
            .await
    }

    /// `POST /v1/sessions/{id}/plan`.
    pub async fn plan(&self, id: &str, request: &PlanRequest) -> Result<PlanResponse, Error> {
        self.send(
            Method::POST,
            &format!("/v1/sessions/{id}/plan"),
            Some(request),
        )
        .await
    }

    /// Whether the server accepts this client's API key (or needs none): asks for
    /// a session that cannot exist, which a server answers 404 once the key is
    /// accepted and 401 otherwise. Lets a tool fail at start rather than on its
    /// first session.
    pub async fn authorized(&self) -> Result<(), Error> {
        const NO_SESSION: &str = "/v1/sessions/00000000-0000-0000-0000-000000000000";
        match self
            .send::<(), serde_json::Value>(Method::GET, NO_SESSION, None)
            .await
        {
            Err(e) if e.status() == Some(StatusCode::NOT_FOUND) => Ok(()),
            Err(e) => Err(e),
            Ok(_) => Ok(()),
        }
    }

    /// `GET /healthz`: whether the process is up.
    pub async fn healthy(&self) -> Result<(), Error> {
        let response = self.request(Method::GET, "/healthz").send().await?;
        check(response).await.map(drop)
    }

    /// `GET /readyz`: whether the server can reach its session store.
    pub async fn ready(&self) -> Result<(), Error> {
        let response = self.request(Method::GET, "/readyz").send().await?;
        check(response).await.map(drop)
    }

    /// A request to `path` with the API key, if any.
    pub(crate) fn request(&self, method: Method, path: &str) -> reqwest::RequestBuilder {
        let request = self.http.request(method, format!("{}{path}", self.base));
        match &self.api_key {
            Some(key) => request.bearer_auth(key),
            None => request,
        }
    }

    async fn send_retrying<B: Serialize, T: DeserializeOwned>(
        &self,
        path: &str,
        body: &B,
    ) -> Result<T, Error> {
        let mut delay = self.retry.backoff;
        let mut attempt = 0;
        loop {
            match self.send(Method::POST, path, Some(body)).await {
                Err(e) if attempt < self.retry.retries && e.is_retryable() => {
                    attempt += 1;
                    tokio::time::sleep(delay).await;
                    delay *= 2;
                }
                other => return other,
            }
        }
    }

    async fn send<B: Serialize, T: DeserializeOwned>(
        &self,
        method: Method,
        path: &str,
        body: Option<&B>,
    ) -> Result<T, Error> {
        let mut request = self.request(method, path);
        if let Some(body) = body {
            request = request.json(body);
        }
        decode(check(request.send().await?).await?).await
    }
}

/// A 2xx answer's JSON body.
async fn decode<T: DeserializeOwned>(response: reqwest::Response) -> Result<T, Error> {
    let status = response.status();
    let body = response.bytes().await?;
    serde_json::from_slice(&body).map_err(|e| Error::Decode {
        status,
        message: e.to_string(),
        body: String::from_utf8_lossy(&body[..body.len().min(2048)]).into_owned(),
    })
}

/// Passes 2xx responses through; turns others into [`Error`], keeping the problem
/// document when there is one.
pub(crate) async fn check(response: reqwest::Response) -> Result<reqwest::Response, Error> {
    let status = response.status();
    if status.is_success() {
        return Ok(response);
    }
    let body = response.text().await?;
    match serde_json_problem(&body) {
        Some(problem) => Err(Error::Problem {
            status,
            problem: Box::new(problem),
        }),
        None => Err(Error::Unexpected { status, body }),
    }
}

fn serde_json_problem(body: &str) -> Option<Problem> {
    serde_json::from_str(body).ok()
}
