//! API keys and tenants: who may call `/v1`, and that one tenant can neither use
//! nor detect another tenant's sessions.

use axum::http::{Method, StatusCode};
use coax::server::SessionStore;
use serde_json::Value;

use crate::helpers::{config, keys_file, observation, settings, TestApp};
use crate::plan::probe;

const KEY_A: &str = "key-of-tenant-a-0123456789";
const KEY_B: &str = "key-of-tenant-b-9876543210";

/// A server with keys for tenants `a` (plain) and `b` (hashed).
fn app_with_keys() -> TestApp {
    let mut s = settings();
    let hashed = sha256_hex(KEY_B);
    s.access.api_keys_file = Some(keys_file(&format!(
        "# tenants\ntenant-a:{KEY_A}\n\ntenant-b:sha256:{hashed}\n"
    )));
    TestApp::with(s, std::time::Duration::from_secs(3600))
}

fn sha256_hex(key: &str) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(key.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[tokio::test]
async fn with_keys_a_v1_request_without_a_valid_key_is_401_with_www_authenticate() {
    let app = app_with_keys();
    let no_key = app.post("/v1/sessions", &config()).await;
    let wrong = app
        .request_as("not-a-key", Method::POST, "/v1/sessions", Some(&config()))
        .await;
    let basic = app
        .request_with(
            Method::GET,
            "/v1/sessions/00000000-0000-4000-8000-000000000000",
            &[("authorization", &format!("Basic {KEY_A}"))],
            axum::body::Body::empty(),
        )
        .await;
    let digest_as_key = app
        .request_as(
            &format!("sha256:{}", sha256_hex(KEY_B)),
            Method::GET,
            "/v1/sessions/00000000-0000-4000-8000-000000000000",
            None,
        )
        .await;
    for r in [no_key, wrong, basic, digest_as_key] {
        let p = r.problem(StatusCode::UNAUTHORIZED);
        assert_eq!(p["type"], "urn:coax:problem:unauthorized");
        assert_eq!(r.header("www-authenticate"), Some("Bearer"));
        assert!(!r.text().contains(KEY_A));
    }
    assert_eq!(app.store.live_sessions(), 0);
}

#[tokio::test]
async fn with_keys_plain_and_hashed_keys_are_accepted_and_probes_stay_open() {
    let app = app_with_keys();
    app.create_as(KEY_A).await;
    app.create_as(KEY_B).await;
    for path in ["/healthz", "/readyz", "/openapi.json", "/metrics"] {
        assert_eq!(app.get(path).await.status, StatusCode::OK, "{path}");
    }
}

#[tokio::test]
async fn without_keys_the_api_is_open() {
    let app = TestApp::new();
    assert!(app.state.access.is_open());
    app.create_session(&config()).await;
}

#[tokio::test]
async fn metrics_needs_the_metrics_key_when_one_is_set() {
    let mut s = settings();
    s.access.metrics_key = Some("scrape-me".into());
    let app = TestApp::with(s, std::time::Duration::from_secs(3600));
    let r = app.get("/metrics").await;
    r.problem(StatusCode::UNAUTHORIZED);
    assert_eq!(r.header("www-authenticate"), Some("Bearer"));
    let wrong = app
        .request_as("scrape-you", Method::GET, "/metrics", None)
        .await;
    assert_eq!(wrong.status, StatusCode::UNAUTHORIZED);
    let ok = app
        .request_as("scrape-me", Method::GET, "/metrics", None)
        .await;
    assert_eq!(ok.status, StatusCode::OK, "{}", ok.text());
    assert_eq!(app.get("/healthz").await.status, StatusCode::OK);
}

/// `r` with every occurrence of `id` replaced by `ID`.
fn without_id(r: &crate::helpers::TestResponse, id: &str) -> (StatusCode, Option<String>, Value) {
    let text = r.text().replace(id, "ID");
    (
        r.status,
        r.content_type.clone(),
        serde_json::from_str(&text).expect("json"),
    )
}

#[tokio::test]
async fn another_tenant_cannot_use_a_session_nor_tell_it_from_a_missing_one() {
    let app = app_with_keys();
    let id = app.create_as(KEY_A).await;
    let r = app
        .request_as(
            KEY_A,
            Method::POST,
            &format!("/v1/sessions/{id}/observations"),
            Some(&observation(1, 0)),
        )
        .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let before = app
        .request_as(KEY_A, Method::GET, &format!("/v1/sessions/{id}"), None)
        .await
        .json();
    let missing = "7d444840-9dc0-41f2-a3b6-5ab5a8fbd9a9";

    let requests: [(Method, &str, Option<Value>); 5] = [
        (Method::GET, "", None),
        (Method::GET, "/events", None),
        (Method::DELETE, "", None),
        (Method::POST, "/observations", Some(observation(2, 1))),
        (Method::POST, "/plan", Some(probe("dp"))),
    ];
    for (method, suffix, body) in requests {
        let theirs = app
            .request_as(
                KEY_B,
                method.clone(),
                &format!("/v1/sessions/{id}{suffix}"),
                body.as_ref(),
            )
            .await;
        let nobody = app
            .request_as(
                KEY_B,
                method.clone(),
                &format!("/v1/sessions/{missing}{suffix}"),
                body.as_ref(),
            )
            .await;
        theirs.problem(StatusCode::NOT_FOUND);
        assert_eq!(
            without_id(&theirs, &id),
            without_id(&nobody, missing),
            "{method} {suffix}"
        );
        assert_eq!(
            theirs.headers.len(),
            nobody.headers.len(),
            "{method} {suffix}"
        );
    }
    let after = app
        .request_as(KEY_A, Method::GET, &format!("/v1/sessions/{id}"), None)
        .await;
    assert_eq!(after.status, StatusCode::OK, "tenant b deleted a's session");
    assert_eq!(
        crate::helpers::state_of(after.json()),
        crate::helpers::state_of(before),
        "tenant b changed a's session"
    );
}
