//! Latency histograms (µs, HDR) and counters per endpoint, shared by every user.
//!
//! goose keeps its own metrics, but in whole milliseconds; loopback answers take a
//! fraction of one, so the report's percentiles come from here. Request and error
//! counts are kept by both and cross-checked in the report.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use hdrhistogram::Histogram;
use serde::Serialize;

/// What a simulated robot asks the server.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Endpoint {
    Create,
    Observe,
    Plan,
    Read,
    FinalRead,
    Delete,
}

impl Endpoint {
    pub const ALL: [Endpoint; 6] = [
        Endpoint::Create,
        Endpoint::Observe,
        Endpoint::Plan,
        Endpoint::Read,
        Endpoint::FinalRead,
        Endpoint::Delete,
    ];

    /// The name in goose's metrics and in the report.
    pub fn name(self) -> &'static str {
        match self {
            Endpoint::Create => "POST /v1/sessions",
            Endpoint::Observe => "POST /v1/sessions/{id}/observations",
            Endpoint::Plan => "POST /v1/sessions/{id}/plan",
            Endpoint::Read => "GET /v1/sessions/{id}",
            Endpoint::FinalRead => "GET /v1/sessions/{id} (final check)",
            Endpoint::Delete => "DELETE /v1/sessions/{id}",
        }
    }

    /// Whether latencies are kept only in the steady window (every robot started):
    /// the per-step requests are; session creation and teardown happen outside it.
    pub fn steady_only(self) -> bool {
        matches!(self, Endpoint::Observe | Endpoint::Plan | Endpoint::Read)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// One endpoint's numbers.
struct Counter {
    /// Latency of answered requests, µs.
    latency: Mutex<Histogram<u64>>,
    /// Requests sent, over the whole run.
    sent: AtomicU64,
    /// Requests sent in the steady window.
    steady: AtomicU64,
    /// Answers with another status than expected, and transport failures.
    errors: AtomicU64,
    /// Answers by status; 0 is a transport failure (no answer).
    statuses: Mutex<BTreeMap<u16, u64>>,
}

impl Counter {
    fn new() -> Self {
        Self {
            // 1 µs to 120 s at 3 significant digits.
            latency: Mutex::new(Histogram::new_with_bounds(1, 120_000_000, 3).expect("bounds")),
            sent: AtomicU64::new(0),
            steady: AtomicU64::new(0),
            errors: AtomicU64::new(0),
            statuses: Mutex::default(),
        }
    }
}

pub struct Stats {
    counters: Vec<Counter>,
}

impl Default for Stats {
    fn default() -> Self {
        Self {
            counters: Endpoint::ALL.iter().map(|_| Counter::new()).collect(),
        }
    }
}

/// One endpoint in the report.
#[derive(Debug, Clone, Serialize)]
pub struct EndpointSummary {
    pub endpoint: String,
    /// Requests over the whole run.
    pub requests: u64,
    /// Requests per second in the steady window (per-step endpoints only).
    pub rate_per_s: Option<f64>,
    pub errors: u64,
    /// Answers by status; "transport" is a request with no answer.
    pub statuses: BTreeMap<String, u64>,
    /// Latency percentiles, ms (of the steady window for per-step endpoints).
    pub p50_ms: f64,
    pub p95_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
    /// Requests the percentiles are taken over.
    pub timed: u64,
}

impl Stats {
    /// Records one request: its status (`None`: no answer), whether that status is
    /// the expected one, and how long it took.
    pub fn record(
        &self,
        endpoint: Endpoint,
        status: Option<u16>,
        ok: bool,
        took: Duration,
        steady: bool,
    ) {
        let c = &self.counters[endpoint.index()];
        c.sent.fetch_add(1, Ordering::Relaxed);
        if steady {
            c.steady.fetch_add(1, Ordering::Relaxed);
        }
        if !ok {
            c.errors.fetch_add(1, Ordering::Relaxed);
        }
        *c.statuses
            .lock()
            .expect("no panics while held")
            .entry(status.unwrap_or(0))
            .or_default() += 1;
        if status.is_some() && (steady || !endpoint.steady_only()) {
            let micros = u64::try_from(took.as_micros()).unwrap_or(u64::MAX);
            c.latency
                .lock()
                .expect("no panics while held")
                .saturating_record(micros.max(1));
        }
    }

    pub fn errors(&self) -> u64 {
        self.counters
            .iter()
            .map(|c| c.errors.load(Ordering::Relaxed))
            .sum()
    }

    /// Every endpoint that saw a request; rates over a steady window of `steady_s`.
    pub fn summary(&self, steady_s: f64) -> Vec<EndpointSummary> {
        Endpoint::ALL
            .iter()
            .filter_map(|&e| {
                let c = &self.counters[e.index()];
                let requests = c.sent.load(Ordering::Relaxed);
                if requests == 0 {
                    return None;
                }
                let h = c.latency.lock().expect("no panics while held");
                let ms = |q: f64| h.value_at_quantile(q) as f64 / 1000.0;
                let statuses = c
                    .statuses
                    .lock()
                    .expect("no panics while held")
                    .iter()
                    .map(|(&s, &n)| {
                        let key = if s == 0 {
                            "transport".to_string()
                        } else {
                            s.to_string()
                        };
                        (key, n)
                    })
                    .collect();
                Some(EndpointSummary {
                    endpoint: e.name().to_string(),
                    requests,
                    rate_per_s: (e.steady_only() && steady_s > 0.0)
                        .then(|| c.steady.load(Ordering::Relaxed) as f64 / steady_s),
                    errors: c.errors.load(Ordering::Relaxed),
                    statuses,
                    p50_ms: ms(0.50),
                    p95_ms: ms(0.95),
                    p99_ms: ms(0.99),
                    max_ms: h.max() as f64 / 1000.0,
                    timed: h.len(),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unexpected_statuses_and_unanswered_requests_are_errors_and_only_answers_are_timed() {
        let stats = Stats::default();
        let ms = Duration::from_millis;
        stats.record(Endpoint::Observe, Some(200), true, ms(2), true);
        stats.record(Endpoint::Observe, Some(409), false, ms(4), true);
        stats.record(Endpoint::Observe, None, false, ms(30_000), true);
        stats.record(Endpoint::Observe, Some(200), true, ms(1), false);
        let s = &stats.summary(2.0)[0];
        assert_eq!((s.requests, s.errors, s.timed), (4, 2, 2));
        assert_eq!(s.rate_per_s, Some(1.5));
        assert_eq!(s.statuses["transport"], 1);
        assert!((s.max_ms - 4.0).abs() < 0.01);
        assert_eq!(stats.errors(), 2);
    }
}
