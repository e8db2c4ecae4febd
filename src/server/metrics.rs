//! Prometheus metrics in the text exposition format (version 0.0.4), kept with
//! `prometheus-client` (the Prometheus project's Rust client).
//!
//! Why that crate rather than a registry of our own, or `metrics` +
//! `metrics-exporter-prometheus` (`docs/architecture.md`, "Decisions"):
//! - its label sets are types: every label here is an enum or a `&'static str`
//!   chosen from a fixed list, so no label can take its value from a request, and
//!   the series are bounded whatever the requests say;
//! - each server has its own [`Registry`], where `metrics` installs one global
//!   recorder per process (the tests run many servers in one process);
//! - a request updates its series' atomics under a shared read lock; only the
//!   first request of a new label set takes the write lock, and there are at most
//!   `methods × routes × statuses` of those.
//!
//! Series:
//! - `coax_http_requests_total{method, route, status}`: counter;
//! - `coax_http_request_duration_seconds{method, route, status}`: histogram, s;
//! - `coax_sessions_live`: gauge, sessions held by the store;
//! - `coax_belief_updates_total`: counter, observations applied to beliefs;
//! - `coax_out_of_grid_actions_total`: counter, observed human actions outside the
//!   human action grid (accepted, answered with a warning);
//! - `coax_fit_alarms_total`: counter, observation answers whose model-fit test is
//!   flagged (`estimate.fit.flagged`); `coax_fit_alarms_raised_total`: counter, of
//!   those the ones that turned a session's flag on, i.e. sessions newly flagged;
//! - `coax_plans_total`, `coax_plan_compute_seconds_total`, `coax_plans_rejected_total`;
//! - `coax_plans_running`: gauge, plans the planner is computing now (one at a
//!   time has its pool, [`plan_queue`](super::plan_queue)); `coax_plans_queued`:
//!   gauge, plans admitted but waiting for their turn; `coax_plans_admitted_max`: gauge, the
//!   admission limit (`--max-queued-plans`): running + queued never exceed it,
//!   and past it a plan is answered 503;
//! - `process_cpu_seconds_total`, `process_resident_memory_bytes`,
//!   `process_open_fds`, `process_max_fds`, `process_threads`: see
//!   [`process_metrics`](super::process_metrics).
//!
//! Labels, each from a closed set: `method` one of the nine methods of RFC 9110
//! or `other`; `route` one of [`ROUTES`] (the route templates, never the raw path),
//! `other` for a matched route not in the list and `unmatched` for none; `status`
//! the status code the server answered, which the server chooses.

use std::fmt::Write;
use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::Method;
use axum::middleware::Next;
use axum::response::Response;
use prometheus_client::encoding::{EncodeLabelSet, EncodeLabelValue, LabelValueEncoder};
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;

/// Upper bounds of the latency histogram's buckets, s.
const BUCKETS: [f64; 14] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
];

/// The route templates a `route` label may name: the route table's, the
/// documentation's and the dashboard's.
pub const ROUTES: [&str; 15] = [
    "/v1/sessions",
    "/v1/sessions/{id}",
    "/v1/sessions/{id}/observations",
    "/v1/sessions/{id}/plan",
    "/v1/sessions/{id}/events",
    "/healthz",
    "/readyz",
    "/metrics",
    "/openapi.json",
    "/docs",
    "/docs/",
    "/docs/{*rest}",
    "/ui",
    "/ui/",
    "/ui/{file}",
];

/// The `method` label.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum MethodLabel {
    Get,
    Head,
    Post,
    Put,
    Delete,
    Connect,
    Options,
    Trace,
    Patch,
    Other,
}

impl MethodLabel {
    fn of(method: &Method) -> Self {
        match *method {
            Method::GET => Self::Get,
            Method::HEAD => Self::Head,
            Method::POST => Self::Post,
            Method::PUT => Self::Put,
            Method::DELETE => Self::Delete,
            Method::CONNECT => Self::Connect,
            Method::OPTIONS => Self::Options,
            Method::TRACE => Self::Trace,
            Method::PATCH => Self::Patch,
            _ => Self::Other,
        }
    }

    fn as_str(self) -> &'static str {
        match self {
            Self::Get => "GET",
            Self::Head => "HEAD",
            Self::Post => "POST",
            Self::Put => "PUT",
            Self::Delete => "DELETE",
            Self::Connect => "CONNECT",
            Self::Options => "OPTIONS",
            Self::Trace => "TRACE",
            Self::Patch => "PATCH",
            Self::Other => "other",
        }
    }
}

impl EncodeLabelValue for MethodLabel {
    fn encode(&self, encoder: &mut LabelValueEncoder) -> Result<(), std::fmt::Error> {
        encoder.write_str(self.as_str())
    }
}

/// The `route` label of a request matched to `matched` (`None`: no route).
fn route_label(matched: Option<&str>) -> &'static str {
    match matched {
        None => "unmatched",
        Some(path) => ROUTES
            .iter()
            .find(|r| **r == path)
            .copied()
            .unwrap_or("other"),
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct RequestLabels {
    method: MethodLabel,
    route: &'static str,
    status: u16,
}

type LatencyFamily = Family<RequestLabels, Histogram, fn() -> Histogram>;

fn latency_histogram() -> Histogram {
    Histogram::new(BUCKETS)
}

/// The server's series; one per [`AppState`](super::AppState).
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latencies: LatencyFamily,
    sessions_live: Gauge,
    belief_updates: Counter,
    out_of_grid: Counter,
    fit_alarms: Counter,
    fit_alarms_raised: Counter,
    plans: Counter,
    plan_seconds: Counter<f64, AtomicU64>,
    plans_rejected: Counter,
    plans_running: Gauge,
    plans_queued: Gauge,
    plans_admitted_max: Gauge,
}

/// What `/metrics` reads from the rest of the server at each scrape.
#[derive(Debug, Clone, Copy, Default)]
pub struct Snapshot {
    /// Sessions the store holds.
    pub live_sessions: usize,
    /// Plans holding an admission permit: running or queued.
    pub plans_admitted: usize,
    /// Plans the planner is computing ([`Planner::running`](crate::planner::Planner::running)).
    pub plans_running: usize,
    /// The admission limit.
    pub plans_admitted_max: usize,
}

fn gauge_value(n: usize) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

impl Default for Metrics {
    fn default() -> Self {
        let mut registry = Registry::default();
        let requests = Family::<RequestLabels, Counter>::default();
        registry.register(
            "coax_http_requests",
            "HTTP requests answered",
            requests.clone(),
        );
        let latencies: LatencyFamily = Family::new_with_constructor(latency_histogram);
        registry.register(
            "coax_http_request_duration_seconds",
            "HTTP request latency",
            latencies.clone(),
        );
        let sessions_live = Gauge::default();
        registry.register(
            "coax_sessions_live",
            "Sessions held by the store",
            sessions_live.clone(),
        );
        let belief_updates = Counter::default();
        registry.register(
            "coax_belief_updates",
            "Observations applied to beliefs",
            belief_updates.clone(),
        );
        let out_of_grid = Counter::default();
        registry.register(
            "coax_out_of_grid_actions",
            "Observed human actions outside the human action grid",
            out_of_grid.clone(),
        );
        let fit_alarms = Counter::default();
        registry.register(
            "coax_fit_alarms",
            "Observation answers whose model-fit test is flagged",
            fit_alarms.clone(),
        );
        let fit_alarms_raised = Counter::default();
        registry.register(
            "coax_fit_alarms_raised",
            "Observation answers that turned a session's model-fit flag on",
            fit_alarms_raised.clone(),
        );
        let plans = Counter::default();
        registry.register("coax_plans", "Plans computed", plans.clone());
        let plan_seconds = Counter::<f64, AtomicU64>::default();
        registry.register(
            "coax_plan_compute_seconds",
            "Planner time spent on plans",
            plan_seconds.clone(),
        );
        let plans_rejected = Counter::default();
        registry.register(
            "coax_plans_rejected",
            "Plans answered 503 because the planner held its limit of queued plans",
            plans_rejected.clone(),
        );
        let plans_running = Gauge::default();
        registry.register(
            "coax_plans_running",
            "Plans the planner is computing",
            plans_running.clone(),
        );
        let plans_queued = Gauge::default();
        registry.register(
            "coax_plans_queued",
            "Plans admitted and waiting to start",
            plans_queued.clone(),
        );
        let plans_admitted_max = Gauge::default();
        registry.register(
            "coax_plans_admitted_max",
            "Most plans admitted at once (running and queued); more are answered 503",
            plans_admitted_max.clone(),
        );
        registry.register_collector(Box::new(super::process_metrics::ProcessCollector));
        Self {
            registry,
            requests,
            latencies,
            sessions_live,
            belief_updates,
            out_of_grid,
            fit_alarms,
            fit_alarms_raised,
            plans,
            plan_seconds,
            plans_rejected,
            plans_running,
            plans_queued,
            plans_admitted_max,
        }
    }
}

impl Metrics {
    /// Records one finished request; `route` is the matched route template, if any.
    pub fn record_request(&self, method: &Method, route: Option<&str>, status: u16, seconds: f64) {
        let labels = RequestLabels {
            method: MethodLabel::of(method),
            route: route_label(route),
            status,
        };
        self.requests.get_or_create(&labels).inc();
        self.latencies.get_or_create(&labels).observe(seconds);
    }

    /// Counts `n` observations applied to a belief.
    pub fn record_belief_updates(&self, n: u64) {
        self.belief_updates.inc_by(n);
    }

    /// Counts an observation answer's out-of-grid actions and its fit flag
    /// (`raised`: the flag was off before the request).
    pub fn record_fit(&self, out_of_grid: u64, flagged: bool, raised: bool) {
        self.out_of_grid.inc_by(out_of_grid);
        if flagged {
            self.fit_alarms.inc();
        }
        if raised {
            self.fit_alarms_raised.inc();
        }
    }

    /// Counts one plan computed in `micros` µs of planner time.
    pub fn record_plan(&self, micros: u64) {
        self.plans.inc();
        self.plan_seconds.inc_by(micros as f64 * 1e-6);
    }

    /// A plan answered 503 because the planner's queue was full.
    pub fn record_plan_rejected(&self) {
        self.plans_rejected.inc();
    }

    /// Every series, in the text exposition format, the gauges set from `now`.
    pub fn render(&self, now: &Snapshot) -> String {
        self.sessions_live.set(gauge_value(now.live_sessions));
        // A plan counts as admitted before it starts and until it has finished, so
        // running ≤ admitted but for the instant between the two counts' reads.
        let running = now.plans_running.min(now.plans_admitted);
        self.plans_running.set(gauge_value(running));
        self.plans_queued
            .set(gauge_value(now.plans_admitted.saturating_sub(running)));
        self.plans_admitted_max
            .set(gauge_value(now.plans_admitted_max));
        let mut out = String::new();
        if let Err(e) =
            prometheus_client::encoding::prometheus_text::encode(&mut out, &self.registry)
        {
            tracing::error!(error = %e, "cannot render the metrics");
            let _ = writeln!(out, "# the metrics could not be rendered");
        }
        out
    }
}

/// The content type of [`Metrics::render`]'s text.
pub(crate) const CONTENT_TYPE: &str = prometheus_client::encoding::prometheus_text::CONTENT_TYPE;

/// Middleware: counts and times every request by its method, route template and
/// status, each from a closed set (see the module's documentation).
pub(crate) async fn track(
    State(metrics): State<Arc<Metrics>>,
    req: Request,
    next: Next,
) -> Response {
    let start = Instant::now();
    let method = req.method().clone();
    let route = req.extensions().get::<MatchedPath>().cloned();
    let response = next.run(req).await;
    metrics.record_request(
        &method,
        route.as_ref().map(MatchedPath::as_str),
        response.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_come_from_closed_sets() {
        let metrics = Metrics::default();
        for n in 0..50 {
            let method = Method::from_bytes(format!("M{n}{}", "X".repeat(1000)).as_bytes())
                .expect("a token");
            metrics.record_request(&method, Some(&format!("/raw/{n}")), 404, 0.001);
            metrics.record_request(&method, None, 405, 0.001);
        }
        let text = metrics.render(&Snapshot::default());
        let series = text
            .lines()
            .filter(|l| l.starts_with("coax_http_requests_total{"))
            .count();
        assert_eq!(series, 2, "{text}");
        assert!(text.len() < 10_000, "{} bytes", text.len());
        assert!(text
            .contains(r#"coax_http_requests_total{method="other",route="other",status="404"} 50"#));
        assert!(text.contains(
            r#"coax_http_requests_total{method="other",route="unmatched",status="405"} 50"#
        ));
    }
}
