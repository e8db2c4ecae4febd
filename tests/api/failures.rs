//! Failures of the machinery: a broken store, a request past the timeout.

use std::sync::Arc;
use std::time::Duration;

use axum::http::StatusCode;
use coax::server::{
    app, AppState, Record, SessionId, SessionStore, StoreError, StoreFuture, Update,
};

use crate::helpers::{config, observation, settings, TestApp};

const SECRET: &str = "redis://admin:hunter2@10.0.0.7";

/// A store whose backend is down.
struct BrokenStore;

impl SessionStore for BrokenStore {
    fn create(&self, _: Record) -> StoreFuture<'_, SessionId> {
        Box::pin(async { Err(StoreError::Backend(format!("{SECRET} refused"))) })
    }
    fn get(&self, _: SessionId) -> StoreFuture<'_, Record> {
        Box::pin(async { Err(StoreError::Backend(format!("{SECRET} refused"))) })
    }
    fn delete(&self, _: SessionId) -> StoreFuture<'_, ()> {
        Box::pin(async { Err(StoreError::Backend(format!("{SECRET} refused"))) })
    }
    fn update_with(&self, _: SessionId, _: Update) -> StoreFuture<'_, ()> {
        Box::pin(async { Err(StoreError::Backend(format!("{SECRET} refused"))) })
    }
    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async { Err(StoreError::Backend(format!("{SECRET} refused"))) })
    }
    fn live_sessions(&self) -> usize {
        0
    }
}

/// A store whose backend cannot be reached right now.
struct UnreachableStore;

impl SessionStore for UnreachableStore {
    fn create(&self, _: Record) -> StoreFuture<'_, SessionId> {
        Box::pin(async { Err(StoreError::Unavailable(format!("{SECRET}: refused"))) })
    }
    fn get(&self, _: SessionId) -> StoreFuture<'_, Record> {
        Box::pin(async { Err(StoreError::Unavailable(format!("{SECRET}: refused"))) })
    }
    fn delete(&self, _: SessionId) -> StoreFuture<'_, ()> {
        Box::pin(async { Err(StoreError::Unavailable(format!("{SECRET}: refused"))) })
    }
    fn update_with(&self, id: SessionId, _: Update) -> StoreFuture<'_, ()> {
        Box::pin(async move { Err(StoreError::Contended { id, attempts: 32 }) })
    }
    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async { Err(StoreError::Unavailable(format!("{SECRET}: refused"))) })
    }
    fn live_sessions(&self) -> usize {
        0
    }
}

#[tokio::test]
async fn an_unreachable_store_is_a_503_with_retry_after_that_says_nothing_internal() {
    let mut test = TestApp::new();
    let state = AppState::new(Arc::new(UnreachableStore), &settings());
    test.router = app(state.clone());
    test.state = state;
    let id = uuid::Uuid::new_v4();
    for r in [
        test.post("/v1/sessions", &config()).await,
        test.get(&format!("/v1/sessions/{id}")).await,
        test.get("/readyz").await,
    ] {
        let p = r.problem(StatusCode::SERVICE_UNAVAILABLE);
        assert!(
            !r.text().contains("hunter2") && !r.text().contains("redis"),
            "{p}"
        );
    }
    let p = test
        .observe(&id.to_string(), &observation(1, 0))
        .await
        .problem(StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(p["type"], "urn:coax:problem:session-contended");
    assert_eq!(test.get("/healthz").await.status, StatusCode::OK);

    let response = tower::ServiceExt::oneshot(
        test.router.clone(),
        axum::http::Request::get(format!("/v1/sessions/{id}"))
            .body(axum::body::Body::empty())
            .expect("request"),
    )
    .await
    .expect("infallible");
    assert_eq!(
        response.headers().get("retry-after").map(|v| v.as_bytes()),
        Some(&b"1"[..])
    );
}

fn broken_app() -> TestApp {
    let mut test = TestApp::new();
    let state = AppState::new(Arc::new(BrokenStore), &settings());
    test.router = app(state.clone());
    test.state = state;
    test
}

#[tokio::test]
async fn a_store_failure_is_a_500_that_says_nothing_internal() {
    let app = broken_app();
    let r = app.post("/v1/sessions", &config()).await;
    let p = r.problem(StatusCode::INTERNAL_SERVER_ERROR);
    assert!(
        !r.text().contains("hunter2") && !r.text().contains("redis"),
        "{p}"
    );
    let id = uuid::Uuid::new_v4();
    let r = app.get(&format!("/v1/sessions/{id}")).await;
    r.problem(StatusCode::INTERNAL_SERVER_ERROR);
    assert!(!r.text().contains("hunter2"));
}

#[tokio::test]
async fn readyz_is_503_when_the_store_does_not_answer() {
    let app = broken_app();
    let r = app.get("/readyz").await;
    r.problem(StatusCode::SERVICE_UNAVAILABLE);
    assert!(!r.text().contains("hunter2"));
    assert_eq!(app.get("/healthz").await.status, StatusCode::OK);
}

#[tokio::test]
async fn a_request_past_the_timeout_is_503_applies_nothing_and_a_retry_is_safe() {
    let mut test = TestApp::new();
    // |Φ|·|U^H| = 200·25 is past the inline-update threshold, so the update runs on
    // the blocking pool and the request can outlive its timeout.
    let heavy = serde_json::json!({"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 200}]});
    let id = test.create_session(&heavy).await;
    let mut state = test.state.clone();
    state.request_timeout = Duration::from_nanos(1);
    let fast = test.router.clone();
    test.router = app(state);
    let batch: Vec<_> = (1..=200).map(|k| observation(k, k % 7)).collect();
    let body = serde_json::json!({ "observations": batch });
    let p = test
        .observe(&id, &body)
        .await
        .problem(StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(p["type"], "about:blank");
    // Answered 503: the update never commits, not even later.
    test.router = fast;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert_eq!(test.session(&id).await["steps"], 0);
    let r = test.observe(&id, &body).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(r.json()["applied"], 200);
    assert_eq!(test.session(&id).await["steps"], 200);
}

/// A store whose every change is in flight for `lag` before it is applied, like a
/// write already sent to a remote store: dropping the caller does not undo it.
struct Laggy {
    inner: Arc<coax::server::MemoryStore>,
    lag: Duration,
}

impl Laggy {
    fn in_flight<T: Send + 'static>(
        &self,
        op: impl std::future::Future<Output = Result<T, StoreError>> + Send + 'static,
    ) -> StoreFuture<'_, T> {
        let lag = self.lag;
        let flight = tokio::spawn(async move {
            tokio::time::sleep(lag).await;
            op.await
        });
        Box::pin(async move { flight.await.expect("in flight") })
    }
}

impl SessionStore for Laggy {
    fn create(&self, record: Record) -> StoreFuture<'_, SessionId> {
        let inner = Arc::clone(&self.inner);
        self.in_flight(async move { inner.create(record).await })
    }
    fn get(&self, id: SessionId) -> StoreFuture<'_, Record> {
        self.inner.get(id)
    }
    fn delete(&self, id: SessionId) -> StoreFuture<'_, ()> {
        let inner = Arc::clone(&self.inner);
        self.in_flight(async move { inner.delete(id).await })
    }
    fn update_with(&self, id: SessionId, update: Update) -> StoreFuture<'_, ()> {
        let inner = Arc::clone(&self.inner);
        self.in_flight(async move { inner.update_with(id, update).await })
    }
    fn ping(&self) -> StoreFuture<'_, ()> {
        self.inner.ping()
    }
    fn live_sessions(&self) -> usize {
        self.inner.live_sessions()
    }
}

/// Either the change is answered 2xx and applied, or answered 503 and not, never
/// both: creates, observations and deletes against a store slower than the timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_change_answered_503_at_the_timeout_is_never_applied() {
    let inner = Arc::new(coax::server::MemoryStore::new(
        Duration::from_secs(3600),
        100,
    ));
    let laggy = Arc::new(Laggy {
        inner: Arc::clone(&inner),
        lag: Duration::from_millis(400),
    });
    let mut state = AppState::new(laggy as Arc<dyn SessionStore>, &settings());
    state.request_timeout = Duration::from_millis(100);
    let mut test = TestApp::new();
    test.router = app(state.clone());
    test.state = state;

    // Create: claimed at once, so it is answered with its result after the lag.
    let r = test.post("/v1/sessions", &config()).await;
    tokio::time::sleep(Duration::from_millis(800)).await;
    let live = inner.live_sessions();
    match r.status {
        StatusCode::CREATED => assert_eq!(live, 1),
        StatusCode::SERVICE_UNAVAILABLE => assert_eq!(live, 0),
        other => panic!("{other}: {}", r.text()),
    }
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
    let id = r.json()["id"].as_str().expect("id").to_string();

    // Observe: the update runs after the deadline, so it is 503 and never applied.
    let r = test.observe(&id, &observation(1, 0)).await;
    r.problem(StatusCode::SERVICE_UNAVAILABLE);
    tokio::time::sleep(Duration::from_millis(800)).await;
    let sid: SessionId = id.parse().expect("uuid");
    assert_eq!(
        inner.get(sid).await.expect("live").session.observations(),
        0
    );

    // Delete: claimed at once, answered with its result.
    let r = test
        .request(
            axum::http::Method::DELETE,
            &format!("/v1/sessions/{id}"),
            None,
            axum::body::Body::empty(),
        )
        .await;
    tokio::time::sleep(Duration::from_millis(800)).await;
    assert_eq!(r.status, StatusCode::NO_CONTENT, "{}", r.text());
    assert_eq!(inner.live_sessions(), 0);
}

/// A bug's panic in a handler is answered like any internal error: the 500 problem
/// document a store failure gets, with the request's id, the panic's message not
/// sent; and the server goes on answering.
#[tokio::test]
async fn a_panicking_handler_is_a_500_problem_document() {
    let extra = axum::Router::new().route(
        "/test/panic",
        axum::routing::get(|| async {
            if std::hint::black_box(true) {
                panic!("a bug at {SECRET}");
            }
        }),
    );
    let app = TestApp::with_routes(settings(), Duration::from_secs(3600), extra);
    let r = app
        .request_with(
            axum::http::Method::GET,
            "/test/panic",
            &[("x-request-id", "panic-1")],
            axum::body::Body::empty(),
        )
        .await;
    let p = r.problem(StatusCode::INTERNAL_SERVER_ERROR);
    assert!(
        !r.text().contains("hunter2") && !r.text().contains("bug"),
        "{p}"
    );
    assert_eq!(r.header("x-request-id"), Some("panic-1"));
    let store_failure = broken_app().post("/v1/sessions", &config()).await;
    assert_eq!(p, store_failure.json());
    assert_eq!(app.get("/healthz").await.status, StatusCode::OK);
}
