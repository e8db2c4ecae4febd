//! Following a session's events (`GET /v1/sessions/{id}/events`): [`EventStream`]
//! reconnects by itself and resumes with `Last-Event-ID`.
//!
//! The stream is opened by [`Client::events`](crate::Client::events), so every
//! event after that moment is delivered (the server sends nothing earlier unless
//! asked with a last event id). When the connection drops, the server closes it
//! without `end`, or nothing (not even the server's keep-alive comment, every 15 s)
//! comes for the idle timeout, the stream reopens, after the server's `retry` if it
//! sent one, asking for the events after the last one delivered: the server replays
//! those it still keeps (`--event-buffer`), so none is lost or delivered twice;
//! those it no longer keeps come as one `lagged` event. Opening is retried by the
//! client's [`RetryPolicy`](crate::RetryPolicy) on transport errors, 429 and 5xx;
//! past it the error is returned (a 404 when the session is gone meanwhile). After
//! `end` (the session deleted or expired) [`EventStream::next`] returns `None`.

use std::time::Duration;

use reqwest::{Method, StatusCode};

use crate::sse::{Event, EventData, Parser};
use crate::{check, Client, Error};

/// Time without a byte after which a stream is taken for dead and reopened: three
/// of the server's 15 s keep-alive periods.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(45);

/// The total timeout of the stream's request: a stream lasts as long as its
/// session, so only [`IDLE_TIMEOUT`] bounds it (the client's own 30 s would cut it).
const NO_TOTAL_TIMEOUT: Duration = Duration::from_secs(365 * 24 * 3600);

/// An open event stream (module docs).
#[derive(Debug)]
pub struct EventStream {
    client: Client,
    path: String,
    last_event_id: Option<u64>,
    response: Option<reqwest::Response>,
    parser: Parser,
    pending: std::collections::VecDeque<Event>,
    idle_timeout: Duration,
    reconnects: u64,
    ended: bool,
}

impl EventStream {
    pub(crate) async fn open(
        client: Client,
        id: &str,
        last_event_id: Option<u64>,
        idle_timeout: Duration,
    ) -> Result<Self, Error> {
        let mut stream = Self {
            client,
            path: format!("/v1/sessions/{id}/events"),
            last_event_id,
            response: None,
            parser: Parser::default(),
            pending: Default::default(),
            idle_timeout,
            reconnects: 0,
            ended: false,
        };
        stream.connect().await?;
        Ok(stream)
    }

    /// The id of the last event delivered (or the one given to resume after).
    pub fn last_event_id(&self) -> Option<u64> {
        self.last_event_id
    }

    /// How many times the stream has been reopened.
    pub fn reconnects(&self) -> u64 {
        self.reconnects
    }

    /// The next event; `None` after `end`. An error is returned only when the
    /// stream could not be reopened (module docs).
    pub async fn next(&mut self) -> Option<Result<Event, Error>> {
        loop {
            if let Some(event) = self.pending.pop_front() {
                if let Some(id) = event.id {
                    self.last_event_id = Some(id);
                }
                if matches!(event.data, EventData::End(_)) {
                    self.ended = true;
                    self.pending.clear();
                    self.response = None;
                }
                return Some(Ok(event));
            }
            if self.ended {
                return None;
            }
            let Some(response) = self.response.as_mut() else {
                let retry = self
                    .parser
                    .retry_ms
                    .map_or(Duration::ZERO, Duration::from_millis);
                self.parser.reset();
                tokio::time::sleep(retry).await;
                self.reconnects += 1;
                if let Err(e) = self.connect().await {
                    self.ended = true;
                    return Some(Err(e));
                }
                continue;
            };
            match tokio::time::timeout(self.idle_timeout, response.chunk()).await {
                Ok(Ok(Some(bytes))) => self.pending.extend(self.parser.feed(&bytes)),
                // Closed without `end`, cut, or idle: reopen from the last id.
                Ok(Ok(None) | Err(_)) | Err(_) => self.response = None,
            }
        }
    }

    async fn connect(&mut self) -> Result<(), Error> {
        let retry = self.client.retry;
        let mut delay = retry.backoff;
        let mut attempt = 0;
        loop {
            let mut request = self
                .client
                .request(Method::GET, &self.path)
                .header("accept", "text/event-stream")
                .timeout(NO_TOTAL_TIMEOUT);
            if let Some(id) = self.last_event_id {
                request = request.header("last-event-id", id.to_string());
            }
            let sent = tokio::time::timeout(self.idle_timeout, request.send()).await;
            let result = match sent {
                Ok(Ok(response)) => check(response).await,
                Ok(Err(e)) => Err(Error::Transport(e)),
                Err(_) => Err(Error::Idle(self.idle_timeout)),
            };
            match result {
                Ok(response) => {
                    self.response = Some(response);
                    return Ok(());
                }
                Err(e)
                    if attempt < retry.retries
                        && (e.is_retryable()
                            || e.status() == Some(StatusCode::TOO_MANY_REQUESTS)) =>
                {
                    attempt += 1;
                    tokio::time::sleep(delay).await;
                    delay *= 2;
                }
                Err(e) => return Err(e),
            }
        }
    }
}
