//! CORS: off by default; with `--cors-origins`, preflights answered and allowed
//! origins given the `Access-Control-*` headers, others none.

use axum::body::Body;
use axum::http::{Method, StatusCode};

use crate::helpers::{config, keys_file, settings, TestApp};

const ORIGIN: &str = "https://ui.example.com";

fn preflight() -> Vec<(&'static str, &'static str)> {
    vec![
        ("origin", ORIGIN),
        ("access-control-request-method", "POST"),
        (
            "access-control-request-headers",
            "authorization, content-type",
        ),
    ]
}

#[tokio::test]
async fn without_cors_origins_there_are_no_cors_headers() {
    let app = TestApp::new();
    let r = app
        .request_with(Method::OPTIONS, "/v1/sessions", &preflight(), Body::empty())
        .await;
    r.problem(StatusCode::METHOD_NOT_ALLOWED);
    assert!(r.header("access-control-allow-origin").is_none());
    let r = app
        .request_with(
            Method::GET,
            "/v1/sessions",
            &[("origin", ORIGIN)],
            Body::empty(),
        )
        .await;
    assert_eq!(r.status, StatusCode::OK);
    assert!(r.header("access-control-allow-origin").is_none());
}

#[tokio::test]
async fn an_allowed_origin_gets_its_preflight_answered_even_with_api_keys() {
    let mut s = settings();
    s.cors_origins = vec![ORIGIN.into(), "http://localhost:3000".into()];
    s.access.api_keys_file = Some(keys_file("tenant-a:cors-test-key-0123456789\n"));
    let app = TestApp::with(s, std::time::Duration::from_secs(3600));
    let r = app
        .request_with(Method::OPTIONS, "/v1/sessions", &preflight(), Body::empty())
        .await;
    assert!(r.status.is_success(), "{}: {}", r.status, r.text());
    assert_eq!(r.header("access-control-allow-origin"), Some(ORIGIN));
    let methods = r.header("access-control-allow-methods").expect("methods");
    assert!(
        methods.contains("POST") && methods.contains("DELETE"),
        "{methods}"
    );
    let headers = r.header("access-control-allow-headers").expect("headers");
    assert!(headers.contains("authorization"), "{headers}");
    // The real request still needs its key; its answer carries the CORS headers.
    let r = app
        .request_with(
            Method::POST,
            "/v1/sessions",
            &[
                ("origin", ORIGIN),
                ("content-type", "application/json"),
                ("authorization", "Bearer cors-test-key-0123456789"),
            ],
            Body::from(config().to_string()),
        )
        .await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
    assert_eq!(r.header("access-control-allow-origin"), Some(ORIGIN));
    let exposed = r.header("access-control-expose-headers").expect("exposed");
    assert!(exposed.contains("x-request-id"), "{exposed}");
    // Another origin gets no allowance.
    let mut other = preflight();
    other[0] = ("origin", "https://evil.example.com");
    let r = app
        .request_with(Method::OPTIONS, "/v1/sessions", &other, Body::empty())
        .await;
    assert!(r.header("access-control-allow-origin").is_none());
}

#[test]
fn cors_origins_must_be_origins() {
    use coax::server::parse_cors_origin as parse_origin;
    for ok in [
        "*",
        "https://a.example",
        "http://localhost:3000",
        "http://[::1]:8080",
    ] {
        assert_eq!(parse_origin(ok).as_deref(), Ok(ok));
    }
    for bad in [
        "a.example",
        "https://a.example/",
        "https://a.example/ui",
        "ftp://a",
        "https://",
    ] {
        assert!(parse_origin(bad).is_err(), "{bad}");
    }
}
