//! The served OpenAPI document must equal the committed `openapi/openapi.json`.
//! Regenerate with `UPDATE_OPENAPI=1 cargo test -j1 --test api openapi`
//! (or `cargo run -- openapi > openapi/openapi.json`).

use axum::http::StatusCode;
use serde_json::Value;

use crate::helpers::TestApp;

const COMMITTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");

#[tokio::test]
async fn the_served_openapi_document_equals_the_committed_one() {
    let app = TestApp::new();
    let r = app.get("/openapi.json").await;
    assert_eq!(r.status, StatusCode::OK);
    let served = r.json();
    if std::env::var_os("UPDATE_OPENAPI").is_some() {
        // The same bytes as `coax openapi > openapi/openapi.json`.
        let text = coax::server::openapi().to_pretty_json().expect("json");
        std::fs::write(COMMITTED, text + "\n").expect("write openapi/openapi.json");
    }
    let committed: Value = serde_json::from_str(
        &std::fs::read_to_string(COMMITTED).expect("read openapi/openapi.json"),
    )
    .expect("committed document is JSON");
    assert!(
        served == committed,
        "openapi/openapi.json is stale: regenerate it with \
         `UPDATE_OPENAPI=1 cargo test --test api openapi`"
    );
}

#[tokio::test]
async fn the_document_is_openapi_3_1_with_every_route_of_spec_section_6() {
    let doc = TestApp::new().get("/openapi.json").await.json();
    assert!(doc["openapi"]
        .as_str()
        .is_some_and(|v| v.starts_with("3.1")));
    for (path, method) in [
        ("/v1/sessions", "post"),
        ("/v1/sessions/{id}", "get"),
        ("/v1/sessions/{id}", "delete"),
        ("/v1/sessions/{id}/observations", "post"),
        ("/healthz", "get"),
        ("/readyz", "get"),
        ("/metrics", "get"),
    ] {
        let op = &doc["paths"][path][method];
        assert!(op.is_object(), "{method} {path} is missing");
        let responses = op["responses"].as_object().expect("responses");
        for (status, response) in responses {
            if status.starts_with('4') || status.starts_with('5') {
                assert!(
                    response["content"]["application/problem+json"].is_object(),
                    "{method} {path} {status} has no problem body"
                );
            }
        }
    }
}
