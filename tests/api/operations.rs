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

#[tokio::test]
async fn metrics_labels_come_from_closed_sets_whatever_the_requests() {
    use axum::body::Body;
    use axum::http::Method;

    let app = TestApp::new();
    // Distinct 20 KB methods on routes and paths that do not exist, with no key:
    // each used to become a series of its own, never freed.
    for n in 0..200 {
        let method =
            Method::from_bytes(format!("X{n}{}", "M".repeat(20_000)).as_bytes()).expect("a token");
        let path = format!("/no/such/{n}/{}", "p".repeat(1000));
        let r = app
            .request(method.clone(), &path, None, Body::empty())
            .await;
        assert_eq!(r.status, StatusCode::NOT_FOUND);
        let r = app
            .request(method, "/v1/sessions", None, Body::empty())
            .await;
        assert_eq!(r.status, StatusCode::METHOD_NOT_ALLOWED);
    }
    let text = app.get("/metrics").await.text();
    assert!(text.len() < 20_000, "/metrics is {} bytes", text.len());
    assert!(!text.contains("MMMM") && !text.contains("/no/such"));
    // The two label sets above; `/metrics` itself is counted once answered.
    let series = text
        .lines()
        .filter(|l| l.starts_with("coax_http_requests_total{"))
        .count();
    assert_eq!(series, 2, "{text}");
    for line in [
        r#"coax_http_requests_total{method="other",route="unmatched",status="404"} 200"#,
        r#"coax_http_requests_total{method="other",route="/v1/sessions",status="405"} 200"#,
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing `{line}` in\n{text}"
        );
    }
}

#[test]
fn every_documented_route_is_a_metrics_route_label() {
    let api = coax::server::openapi();
    for path in api.paths.paths.keys() {
        assert!(
            coax::server::METRIC_ROUTES.contains(&path.as_str()),
            "{path} is missing from metrics::ROUTES"
        );
    }
}
