//! Prometheus metrics in the text exposition format (version 0.0.4), kept by hand:
//! a few series do not justify a metrics framework.
//!
//! Series:
//! - `coax_http_requests_total{method, route, status}`: counter;
//! - `coax_http_request_duration_seconds{method, route, status}`: histogram, s;
//! - `coax_sessions_live`: gauge, sessions held by the store;
//! - `coax_belief_updates_total`: counter, observations applied to beliefs.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use parking_lot::Mutex;

/// Upper bounds of the latency histogram's buckets, s.
const BUCKETS: [f64; 14] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
];

#[derive(Debug, Default)]
pub struct Metrics {
    requests: Mutex<BTreeMap<RequestKey, Latencies>>,
    belief_updates: AtomicU64,
    plans: AtomicU64,
    plan_micros: AtomicU64,
    plans_rejected: AtomicU64,
}

#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct RequestKey {
    method: String,
    route: String,
    status: u16,
}

#[derive(Debug, Default)]
struct Latencies {
    /// Non-cumulative counts per bucket of [`BUCKETS`], then one for +Inf.
    buckets: [u64; BUCKETS.len() + 1],
    count: u64,
    sum: f64,
}

impl Metrics {
    /// Records one finished request; `route` is the matched route template.
    pub fn record_request(&self, method: &str, route: &str, status: u16, seconds: f64) {
        let key = RequestKey {
            method: method.to_string(),
            route: route.to_string(),
            status,
        };
        let mut requests = self.requests.lock();
        let l = requests.entry(key).or_default();
        let bucket = BUCKETS
            .iter()
            .position(|&le| seconds <= le)
            .unwrap_or(BUCKETS.len());
        l.buckets[bucket] += 1;
        l.count += 1;
        l.sum += seconds;
    }

    /// Counts `n` observations applied to a belief.
    pub fn record_belief_updates(&self, n: u64) {
        self.belief_updates.fetch_add(n, Ordering::Relaxed);
    }

    /// Counts one plan computed in `micros` µs of planner time.
    pub fn record_plan(&self, micros: u64) {
        self.plans.fetch_add(1, Ordering::Relaxed);
        self.plan_micros.fetch_add(micros, Ordering::Relaxed);
    }

    /// A plan answered 503 because the planner's queue was full.
    pub fn record_plan_rejected(&self) {
        self.plans_rejected.fetch_add(1, Ordering::Relaxed);
    }

    /// Every series, in the text exposition format.
    pub fn render(&self, live_sessions: usize) -> String {
        let mut out = String::new();
        let requests = self.requests.lock();
        out.push_str("# HELP coax_http_requests_total HTTP requests answered.\n");
        out.push_str("# TYPE coax_http_requests_total counter\n");
        for (k, l) in requests.iter() {
            let _ = writeln!(
                out,
                "coax_http_requests_total{{{}}} {}",
                k.labels(),
                l.count
            );
        }
        out.push_str("# HELP coax_http_request_duration_seconds HTTP request latency.\n");
        out.push_str("# TYPE coax_http_request_duration_seconds histogram\n");
        for (k, l) in requests.iter() {
            let labels = k.labels();
            let mut cumulative = 0;
            for (i, n) in l.buckets.iter().enumerate() {
                cumulative += n;
                let le = BUCKETS.get(i).map_or("+Inf".to_string(), |b| b.to_string());
                let _ = writeln!(
                    out,
                    "coax_http_request_duration_seconds_bucket{{{labels},le=\"{le}\"}} {cumulative}"
                );
            }
            let _ = writeln!(
                out,
                "coax_http_request_duration_seconds_sum{{{labels}}} {}",
                l.sum
            );
            let _ = writeln!(
                out,
                "coax_http_request_duration_seconds_count{{{labels}}} {}",
                l.count
            );
        }
        drop(requests);
        scalar(
            &mut out,
            "coax_sessions_live",
            "gauge",
            "Sessions held by the store.",
            live_sessions,
        );
        let updates = self.belief_updates.load(Ordering::Relaxed);
        scalar(
            &mut out,
            "coax_belief_updates_total",
            "counter",
            "Observations applied to beliefs.",
            updates,
        );
        let plans = self.plans.load(Ordering::Relaxed);
        scalar(
            &mut out,
            "coax_plans_total",
            "counter",
            "Plans computed.",
            plans,
        );
        let seconds = self.plan_micros.load(Ordering::Relaxed) as f64 * 1e-6;
        scalar(
            &mut out,
            "coax_plan_compute_seconds_total",
            "counter",
            "Planner time spent on plans.",
            seconds,
        );
        scalar(
            &mut out,
            "coax_plans_rejected_total",
            "counter",
            "Plans answered 503 because the planner held its limit of queued plans.",
            self.plans_rejected.load(Ordering::Relaxed),
        );
        out
    }
}

/// One unlabelled series in the text exposition format: its HELP and TYPE lines, then
/// its value.
fn scalar(out: &mut String, name: &str, kind: &str, help: &str, value: impl std::fmt::Display) {
    let _ = writeln!(
        out,
        "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {value}"
    );
}

impl RequestKey {
    fn labels(&self) -> String {
        format!(
            "method=\"{}\",route=\"{}\",status=\"{}\"",
            self.method,
            escape(&self.route),
            self.status
        )
    }
}

fn escape(label: &str) -> String {
    label
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// Middleware: counts and times every request by its route template (not its raw
/// path, so that session ids do not explode the label set).
pub async fn track(State(metrics): State<Arc<Metrics>>, req: Request, next: Next) -> Response {
    let start = Instant::now();
    let method = req.method().to_string();
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let response = next.run(req).await;
    metrics.record_request(
        &method,
        &route,
        response.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    response
}
