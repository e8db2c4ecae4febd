use axum::http::StatusCode;

use crate::helpers::{config, observation, TestApp};

#[tokio::test]
async fn healthz_and_readyz_answer_ok() {
    let app = TestApp::new();
    for path in ["/healthz", "/readyz"] {
        let r = app.get(path).await;
        assert_eq!(r.status, StatusCode::OK);
        assert_eq!(r.json()["status"], "ok");
    }
}

#[tokio::test]
async fn metrics_expose_requests_latencies_live_sessions_and_belief_updates() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    app.observe(
        &id,
        &serde_json::json!({"observations": [observation(1, 0), observation(2, 1)]}),
    )
    .await;
    app.get("/v1/sessions/not-a-uuid").await;
    let r = app.get("/metrics").await;
    assert_eq!(r.status, StatusCode::OK);
    assert!(r
        .content_type
        .as_deref()
        .is_some_and(|c| c.starts_with("text/plain")));
    let text = r.text();
    for line in [
        "# TYPE coax_http_requests_total counter",
        r#"coax_http_requests_total{method="POST",route="/v1/sessions",status="201"} 1"#,
        r#"coax_http_requests_total{method="POST",route="/v1/sessions/{id}/observations",status="200"} 1"#,
        r#"coax_http_requests_total{method="GET",route="/v1/sessions/{id}",status="404"} 1"#,
        "# TYPE coax_http_request_duration_seconds histogram",
        r#"coax_http_request_duration_seconds_bucket{method="POST",route="/v1/sessions",status="201",le="+Inf"} 1"#,
        r#"coax_http_request_duration_seconds_count{method="POST",route="/v1/sessions",status="201"} 1"#,
        "coax_sessions_live 1",
        "coax_belief_updates_total 2",
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing `{line}` in\n{text}"
        );
    }
}

#[tokio::test]
async fn the_docs_page_is_served_without_network() {
    let app = TestApp::new();
    let r = app.get("/docs/").await;
    assert_eq!(r.status, StatusCode::OK);
    assert!(r.text().contains("swagger"), "{}", r.text());
}
