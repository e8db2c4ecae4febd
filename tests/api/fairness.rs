//! The planner between tenants: one tenant's long plans keep another tenant's
//! plan waiting for at most the one running, and a tenant holds at most
//! `--max-plans-per-tenant` plans admitted.

use std::time::{Duration, Instant};

use axum::body::Body;
use axum::http::{Method, Request, StatusCode};
use serde_json::{json, Value};
use tower::ServiceExt;

use crate::helpers::{keys_file, settings, TestApp};
use crate::plan::state;

const HEAVY: &str = "fairness-key-of-the-heavy-tenant-0123";
const LIGHT: &str = "fairness-key-of-the-light-tenant-4567";

fn app(configure: impl FnOnce(&mut coax::server::ServerSettings)) -> TestApp {
    let mut s = settings();
    s.access.api_keys_file = Some(keys_file(&format!("heavy:{HEAVY}\nlight:{LIGHT}\n")));
    // Long enough for a long plan and the one that waits for it on a busy machine.
    s.request_timeout_secs = 300;
    configure(&mut s);
    TestApp::with(s, Duration::from_secs(3600))
}

/// The largest session (|Φ| = 4096, |U^H| = |U^R| = 101), whose probe plan of K = 2
/// stages of 5 steps is under the default work budget and takes seconds: six of
/// them once kept another tenant's plan waiting past its timeout.
fn large() -> Value {
    json!({
        "parameters": [{"name": "desired_velocity", "min": 10, "max": 36, "count": 4096}],
        "human": {"actions": {"min": -4, "max": 2, "count": 101}},
        "robot": {"actions": {"min": -3, "max": 2, "count": 101}}
    })
}

fn long_plan() -> Value {
    json!({"mode": "probe", "state": state(), "horizon": 2, "hold": 5})
}

/// Thirteen parallel sections on the pool (one per stage and the re-evaluation),
/// against the long plan's three: without turns, each section waits behind one
/// section of every plan in the pool, so the short plan waits for all of them.
fn short_plan() -> Value {
    json!({"mode": "probe", "state": state(), "horizon": 12, "hold": 5})
}

async fn create(app: &TestApp, key: &str, config: &Value) -> String {
    let r = app
        .request_as(key, Method::POST, "/v1/sessions", Some(config))
        .await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
    r.json()["id"].as_str().expect("id").to_string()
}

/// A plan's status, problem document, `Retry-After` and when it was answered.
type Answer = (StatusCode, Value, Option<String>, Instant);

/// `POST …/plan` as `key`, in a task of its own: its status, problem type and
/// `Retry-After`, and when it was answered.
fn spawn_plan(app: &TestApp, key: &str, id: &str, body: &Value) -> tokio::task::JoinHandle<Answer> {
    let request = Request::builder()
        .method(Method::POST)
        .uri(format!("/v1/sessions/{id}/plan"))
        .header("authorization", format!("Bearer {key}"))
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .expect("request");
    let router = app.router.clone();
    tokio::spawn(async move {
        let response = router.oneshot(request).await.expect("infallible");
        let answered = Instant::now();
        let status = response.status();
        let retry_after = response
            .headers()
            .get("retry-after")
            .map(|v| v.to_str().expect("ascii").to_string());
        let body = axum::body::to_bytes(response.into_body(), usize::MAX)
            .await
            .expect("body");
        let body = serde_json::from_slice(&body).unwrap_or(Value::Null);
        (status, body, retry_after, answered)
    })
}

/// Waits until `admitted` more plans than the `free` queue slots left hold slots,
/// and one of them is computing.
async fn wait_admitted(app: &TestApp, free: usize, admitted: usize) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while app.state.plan_slots.available_permits() > free - admitted
        || app.state.planner.running() == 0
    {
        assert!(Instant::now() < deadline, "the plans were not admitted");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // The last one's handler passes from its queue slot to its tenant's share.
    tokio::time::sleep(Duration::from_millis(100)).await;
}

/// The tests of this file one at a time: each measures a long plan's time, which
/// the other's long plans would stretch.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// How many of `plans` were answered by now.
fn answered(plans: &[tokio::task::JoinHandle<Answer>]) -> usize {
    plans.iter().filter(|p| p.is_finished()).count()
}

/// Another tenant's long plans keep a tenant's plan waiting for the one that has
/// the pool, not for all of them. Measured in this run: one long plan alone, then
/// eight at once and the other tenant's short plan behind them. Without turns the
/// pool served the short plan's sections behind every long plan's (it waited 6.7–8.4
/// times one long plan's time); now it waits for at most the one running when it came.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tenants_plan_waits_for_the_running_plan_of_another_tenant_not_for_all_its_plans() {
    const LONG: usize = 8;
    let _alone = ONE_AT_A_TIME.lock().await;
    let app = app(|_| {});
    let heavy = create(&app, HEAVY, &large()).await;
    let light = create(&app, LIGHT, &crate::helpers::config()).await;

    let started = Instant::now();
    let (status, body, _, done) = spawn_plan(&app, HEAVY, &heavy, &long_plan())
        .await
        .expect("the long plan alone");
    assert_eq!(status, StatusCode::OK, "{body}");
    let alone = done - started;
    let started = Instant::now();
    let (status, body, _, done) = spawn_plan(&app, LIGHT, &light, &short_plan())
        .await
        .expect("the short plan alone");
    assert_eq!(status, StatusCode::OK, "{body}");
    let short_alone = done - started;

    let free = app.state.plan_slots.available_permits();
    let long: Vec<_> = (0..LONG)
        .map(|_| spawn_plan(&app, HEAVY, &heavy, &long_plan()))
        .collect();
    wait_admitted(&app, free, LONG).await;
    let started = Instant::now();
    let (status, body, _, done) = spawn_plan(&app, LIGHT, &light, &short_plan())
        .await
        .expect("the short plan");
    assert_eq!(status, StatusCode::OK, "{body}");
    let waited = done - started;
    let before = answered(&long);
    println!(
        "long plan alone {alone:?}, short plan alone {short_alone:?}; behind {LONG} long \
         plans the short plan was answered after {waited:?}, {before} long plans before it"
    );
    for plan in long {
        plan.abort();
    }
    // The long plan running when the short one came, then the short one: at most
    // one long plan's time, twice that for a busy machine.
    let bound = alone * 2 + short_alone + Duration::from_secs(1);
    assert!(
        waited <= bound,
        "the short plan waited {waited:?}, more than {bound:?} (one long plan: {alone:?})"
    );
    assert!(before <= 1, "{before} long plans were answered before it");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tenant_holds_at_most_its_limit_of_plans_and_another_tenant_still_plans() {
    let _alone = ONE_AT_A_TIME.lock().await;
    let app = app(|s| s.max_plans_per_tenant = 2);
    let heavy = create(&app, HEAVY, &large()).await;
    let light = create(&app, LIGHT, &crate::helpers::config()).await;
    let free = app.state.plan_slots.available_permits();
    let long: Vec<_> = (0..2)
        .map(|_| spawn_plan(&app, HEAVY, &heavy, &long_plan()))
        .collect();
    wait_admitted(&app, free, 2).await;

    let (status, body, retry_after, _) = spawn_plan(&app, HEAVY, &heavy, &long_plan())
        .await
        .expect("the third plan");
    assert_eq!(status, StatusCode::TOO_MANY_REQUESTS, "{body}");
    assert_eq!(body["type"], "urn:coax:problem:tenant-plan-limit");
    assert_eq!(retry_after.as_deref(), Some("1"));

    let (status, body, _, _) = spawn_plan(&app, LIGHT, &light, &short_plan())
        .await
        .expect("the other tenant's plan");
    assert_eq!(status, StatusCode::OK, "{body}");
    for plan in long {
        plan.abort();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_tenant_is_bounded_by_the_queue_alone_not_by_its_share() {
    // A fleet of one tenant's robots: the share that leaves room for other tenants
    // would only turn its plans away while the queue has places.
    let _alone = ONE_AT_A_TIME.lock().await;
    let app = app(|s| {
        s.max_plans_per_tenant = 2;
        s.max_queued_plans = 4;
        s.access.api_keys_file = Some(keys_file(&format!("heavy:{HEAVY}\n")));
    });
    let heavy = create(&app, HEAVY, &large()).await;
    let free = app.state.plan_slots.available_permits();
    let long: Vec<_> = (0..4)
        .map(|_| spawn_plan(&app, HEAVY, &heavy, &long_plan()))
        .collect();
    wait_admitted(&app, free, 4).await;
    assert_eq!(
        answered(&long),
        0,
        "a plan within the queue was turned away"
    );

    let (status, body, retry_after, _) = spawn_plan(&app, HEAVY, &heavy, &long_plan())
        .await
        .expect("the fifth plan");
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "{body}");
    assert_eq!(body["type"], "urn:coax:problem:planner-busy");
    assert_eq!(retry_after.as_deref(), Some("1"));
    for plan in long {
        plan.abort();
    }
}
