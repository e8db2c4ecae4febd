//! `x-request-id`: accepted when sane, else generated; echoed on every answer.

use axum::body::Body;
use axum::http::{Method, StatusCode};

use crate::helpers::{config, TestApp};

fn is_uuid(text: &str) -> bool {
    uuid::Uuid::parse_str(text).is_ok_and(|u| u.hyphenated().to_string() == text)
}

#[tokio::test]
async fn a_clients_request_id_is_echoed_on_successes_and_errors() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    for (method, uri, body, status) in [
        (
            Method::GET,
            format!("/v1/sessions/{id}"),
            "",
            StatusCode::OK,
        ),
        (
            Method::GET,
            "/v1/sessions/nope".to_string(),
            "",
            StatusCode::NOT_FOUND,
        ),
        (
            Method::POST,
            "/v1/sessions".to_string(),
            "{",
            StatusCode::BAD_REQUEST,
        ),
        (
            Method::POST,
            "/v1/sessions".to_string(),
            "{}",
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        (
            Method::PUT,
            "/v1/sessions".to_string(),
            "",
            StatusCode::METHOD_NOT_ALLOWED,
        ),
        (
            Method::GET,
            "/nowhere".to_string(),
            "",
            StatusCode::NOT_FOUND,
        ),
        (Method::GET, "/healthz".to_string(), "", StatusCode::OK),
    ] {
        let r = app
            .request_with(
                method.clone(),
                &uri,
                &[
                    ("x-request-id", "trace-42.abc_DEF"),
                    ("content-type", "application/json"),
                ],
                Body::from(body),
            )
            .await;
        assert_eq!(r.status, status, "{method} {uri}: {}", r.text());
        assert_eq!(
            r.header("x-request-id"),
            Some("trace-42.abc_DEF"),
            "{method} {uri}"
        );
    }
}

#[tokio::test]
async fn without_a_usable_request_id_the_server_makes_one() {
    let app = TestApp::new();
    let long = "x".repeat(129);
    let mut seen = Vec::new();
    for given in [
        None,
        Some(""),
        Some("has space"),
        Some(long.as_str()),
        Some("tab\there"),
    ] {
        let headers: Vec<(&str, &str)> =
            given.map(|g| vec![("x-request-id", g)]).unwrap_or_default();
        let r = app
            .request_with(Method::GET, "/v1/sessions/nope", &headers, Body::empty())
            .await;
        r.problem(StatusCode::NOT_FOUND);
        let id = r.header("x-request-id").expect("an id").to_string();
        assert!(is_uuid(&id), "{given:?} → {id}");
        seen.push(id);
    }
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 5, "a fresh id each time");
    // 128 visible characters are kept.
    let max = "y".repeat(128);
    let r = app
        .request_with(
            Method::GET,
            "/healthz",
            &[("x-request-id", &max)],
            Body::empty(),
        )
        .await;
    assert_eq!(r.header("x-request-id"), Some(max.as_str()));
}

#[tokio::test]
async fn a_refusal_before_routing_has_an_id_too() {
    let app = TestApp::new();
    let r = app
        .request_with(
            Method::GET,
            "/v1/sessions",
            &[("authorization", "Bearer a"), ("authorization", "Bearer b")],
            Body::empty(),
        )
        .await;
    r.problem(StatusCode::BAD_REQUEST);
    assert!(is_uuid(r.header("x-request-id").expect("id")));
}
