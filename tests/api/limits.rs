//! Resource limits: the request body, the request time, the planner's work budget,
//! live sessions per tenant and the request rate per tenant.

use std::time::Duration;

use axum::http::{Method, StatusCode};

use crate::helpers::{config, keys_file, settings, TestApp};
use crate::plan::probe;

const KEY_A: &str = "limits-key-a";
const KEY_B: &str = "limits-key-b";

fn keys() -> std::path::PathBuf {
    keys_file(&format!("a:{KEY_A}\nb:{KEY_B}\n"))
}

async fn create_as(app: &TestApp, key: &str) -> crate::helpers::TestResponse {
    app.request_as(key, Method::POST, "/v1/sessions", Some(&config()))
        .await
}

#[tokio::test]
async fn a_body_over_the_limit_is_413() {
    let mut s = settings();
    s.max_body_bytes = 1024;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let body = format!(r#"{{"parameters": [], "pad": "{}"}}"#, "x".repeat(2048));
    let p = app
        .post_raw("/v1/sessions", body)
        .await
        .problem(StatusCode::PAYLOAD_TOO_LARGE);
    assert!(
        p["detail"].as_str().is_some_and(|d| d.contains("1024")),
        "{p}"
    );
}

#[tokio::test]
async fn a_plan_over_the_work_budget_is_422_naming_the_horizon() {
    let mut s = settings();
    s.limits.max_plan_work = 10.0;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let r = app
        .post(&format!("/v1/sessions/{id}/plan"), &probe("dp"))
        .await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(p["type"], "urn:coax:problem:plan-too-large");
    assert_eq!(r.fields(), ["horizon"]);
}

#[tokio::test]
async fn a_tenant_past_its_session_limit_is_429_with_retry_after_and_others_are_not() {
    let mut s = settings();
    s.access.api_keys_file = Some(keys());
    s.access.max_sessions_per_tenant = Some(2);
    let app = TestApp::with(s, Duration::from_secs(3600));
    let first = create_as(&app, KEY_A).await.json()["id"]
        .as_str()
        .expect("id")
        .to_string();
    assert_eq!(create_as(&app, KEY_A).await.status, StatusCode::CREATED);
    let r = create_as(&app, KEY_A).await;
    let p = r.problem(StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(p["type"], "urn:coax:problem:tenant-session-limit");
    let retry: u64 = r
        .header("retry-after")
        .and_then(|v| v.parse().ok())
        .expect("Retry-After in seconds");
    assert!((1..=3600).contains(&retry), "{retry}");

    assert_eq!(create_as(&app, KEY_B).await.status, StatusCode::CREATED);
    let deleted = app
        .request_as(
            KEY_A,
            Method::DELETE,
            &format!("/v1/sessions/{first}"),
            None,
        )
        .await;
    assert_eq!(deleted.status, StatusCode::NO_CONTENT);
    assert_eq!(create_as(&app, KEY_A).await.status, StatusCode::CREATED);
}

#[tokio::test]
async fn expired_sessions_do_not_count_against_the_tenant_limit() {
    let mut s = settings();
    s.access.max_sessions_per_tenant = Some(1);
    s.session_ttl_secs = 1;
    let app = TestApp::with(s, Duration::from_millis(100));
    // The tracker takes the TTL from the settings (1 s).
    app.create_session(&config()).await;
    app.post("/v1/sessions", &config())
        .await
        .problem(StatusCode::TOO_MANY_REQUESTS);
    tokio::time::sleep(Duration::from_millis(1100)).await;
    app.create_session(&config()).await;
}

#[tokio::test]
async fn a_tenant_over_its_request_rate_is_429_with_retry_after_and_others_are_not() {
    let mut s = settings();
    s.access.api_keys_file = Some(keys());
    s.access.rate_limit_per_sec = Some(1);
    s.access.rate_limit_burst = Some(3);
    let app = TestApp::with(s, Duration::from_secs(3600));
    let uri = "/v1/sessions/7d444840-9dc0-41f2-a3b6-5ab5a8fbd9a9";
    for _ in 0..3 {
        let r = app.request_as(KEY_A, Method::GET, uri, None).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{}", r.text());
    }
    let r = app.request_as(KEY_A, Method::GET, uri, None).await;
    let p = r.problem(StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(p["type"], "urn:coax:problem:rate-limited");
    assert_eq!(r.header("retry-after"), Some("1"));
    let other = app.request_as(KEY_B, Method::GET, uri, None).await;
    assert_eq!(other.status, StatusCode::NOT_FOUND);
    // Probes are never rate-limited.
    assert_eq!(app.get("/healthz").await.status, StatusCode::OK);
}

#[test]
fn the_defaults_leave_rate_and_per_tenant_limits_off() {
    let s = coax::server::ServerSettings::defaults();
    assert_eq!(s.access.rate_limit_per_sec, None);
    assert_eq!(s.access.max_sessions_per_tenant, None);
}

#[tokio::test]
async fn sessions_kept_alive_by_refused_observations_still_count_against_the_tenant() {
    let mut s = settings();
    s.access.max_sessions_per_tenant = Some(2);
    s.session_ttl_secs = 1;
    let app = TestApp::with(s, Duration::from_secs(1));
    let mut ids = Vec::new();
    for _ in 0..2 {
        let id = app.create_session(&config()).await;
        let r = app.observe(&id, &crate::helpers::observation(5, 0)).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        ids.push(id);
    }
    // Only stale steps (409) for longer than the TTL: the store keeps both alive.
    for _ in 0..8 {
        tokio::time::sleep(Duration::from_millis(200)).await;
        for id in &ids {
            let r = app.observe(id, &crate::helpers::observation(1, 0)).await;
            r.problem(StatusCode::CONFLICT);
        }
    }
    app.post("/v1/sessions", &config())
        .await
        .problem(StatusCode::TOO_MANY_REQUESTS);
    use coax::server::SessionStore;
    assert_eq!(app.store.live_sessions(), 2, "both are still live");
}

/// A session of `count` hypotheses.
fn of(count: u64) -> serde_json::Value {
    serde_json::json!({"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": count}]})
}

#[tokio::test]
async fn hypotheses_held_are_bounded_per_tenant_429_and_in_all_503() {
    let mut s = settings();
    s.access.api_keys_file = Some(keys());
    s.max_tenant_hypotheses = 60;
    s.max_total_hypotheses = 100;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let create = |key: &'static str, count: u64| {
        let app = &app;
        async move {
            app.request_as(key, Method::POST, "/v1/sessions", Some(&of(count)))
                .await
        }
    };
    let first = create(KEY_A, 50).await;
    assert_eq!(first.status, StatusCode::CREATED, "{}", first.text());
    let first = first.json()["id"].as_str().expect("id").to_string();
    let r = create(KEY_A, 20).await;
    let p = r.problem(StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(p["type"], "urn:coax:problem:tenant-hypothesis-limit");
    assert!(r.header("retry-after").is_some());
    assert_eq!(create(KEY_A, 10).await.status, StatusCode::CREATED);
    assert_eq!(create(KEY_B, 40).await.status, StatusCode::CREATED);
    // 100 held in all: one more is past the server's limit, whoever asks.
    let r = create(KEY_B, 1).await;
    let p = r.problem(StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(p["type"], "urn:coax:problem:hypothesis-limit");
    assert_eq!(r.header("retry-after"), Some("1"));
    use coax::server::SessionStore;
    assert_eq!(
        app.store.live_sessions(),
        3,
        "refused creations changed nothing"
    );
    // Deleting frees the hypotheses.
    let deleted = app
        .request_as(
            KEY_A,
            Method::DELETE,
            &format!("/v1/sessions/{first}"),
            None,
        )
        .await;
    assert_eq!(deleted.status, StatusCode::NO_CONTENT);
    assert_eq!(create(KEY_B, 20).await.status, StatusCode::CREATED);
}

#[test]
fn the_hypothesis_budget_defaults_fit_a_small_container() {
    let s = coax::server::ServerSettings::defaults();
    assert_eq!(s.max_total_hypotheses, 4_194_304);
    assert_eq!(s.max_tenant_hypotheses, 2_097_152);
}

#[tokio::test]
async fn the_work_budget_counts_the_vehicles() {
    let mut s = settings();
    s.limits.max_plan_work = 3e6;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let plan = |vehicles: usize| {
        let mut v = vec![
            serde_json::json!({"id": "robot", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0}),
            serde_json::json!({"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 20.0}),
        ];
        for i in 0..vehicles - 2 {
            v.push(
                serde_json::json!({"id": format!("c{i}"), "role": "background",
                "lane": 1 + i % 2, "x": -200.0 + 40.0 * (i / 2) as f64, "v": 22.0}),
            );
        }
        serde_json::json!({"mode": "probe", "state": {"vehicles": v}, "horizon": 3, "hold": 5})
    };
    // |Φ| = 5, K = 3, hold 5: W ≈ 1.3·10⁶ with 3 vehicles, 1.8·10⁷ with 64.
    let r = app.post(&format!("/v1/sessions/{id}/plan"), &plan(3)).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let r = app
        .post(&format!("/v1/sessions/{id}/plan"), &plan(64))
        .await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(p["type"], "urn:coax:problem:plan-too-large");
    assert!(
        p["detail"]
            .as_str()
            .is_some_and(|d| d.contains("vehicles = 64")),
        "{p}"
    );
}
