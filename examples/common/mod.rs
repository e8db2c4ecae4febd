//! What the examples that drive the server in-process share: a router over the
//! memory store with the default settings, one request through it, and the
//! single-threaded runtime they run in.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::body::{to_bytes, Body};
use axum::http::{Method, Request, StatusCode};
use coax::server::{app, AppState, MemoryStore, ServerSettings, SessionStore};
use tower::ServiceExt;

/// The server's router with its default settings and an in-memory store.
pub fn router() -> axum::Router {
    let settings = ServerSettings::defaults();
    let store = Arc::new(MemoryStore::new(
        Duration::from_secs(settings.session_ttl_secs),
        settings.max_sessions,
    ));
    app(AppState::new(store as Arc<dyn SessionStore>, &settings))
}

/// One JSON request through `router`: its status and body.
pub async fn call(
    router: &axum::Router,
    method: Method,
    uri: &str,
    body: String,
) -> (StatusCode, Vec<u8>) {
    let request = Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(Body::from(body))
        .expect("request");
    let response = router.clone().oneshot(request).await.expect("infallible");
    let status = response.status();
    let bytes = to_bytes(response.into_body(), usize::MAX)
        .await
        .expect("body");
    (status, bytes.to_vec())
}

/// Runs `future` to its end on a current-thread runtime: no worker threads beside
/// the one being measured.
pub fn block_on<F: Future>(future: F) -> F::Output {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime")
        .block_on(future)
}
