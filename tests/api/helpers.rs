//! `TestApp`: the real router, called with `oneshot`, and request helpers.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::http::{header, HeaderMap, Method, Request, StatusCode};
use axum::Router;
use coax::server::{app_with, AppState, MemoryStore, ServerSettings, SessionStore};
use http_body_util::BodyExt;
use serde_json::Value;
use tower::ServiceExt;

pub struct TestApp {
    pub router: Router,
    pub state: AppState,
    pub store: Arc<MemoryStore>,
}

pub struct TestResponse {
    pub status: StatusCode,
    pub content_type: Option<String>,
    pub headers: HeaderMap,
    pub body: Vec<u8>,
}

impl TestResponse {
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }

    /// The value of header `name`, when present and text.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.get(name).and_then(|v| v.to_str().ok())
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// Asserts a problem document with `status` and returns it.
    pub fn problem(&self, status: StatusCode) -> Value {
        assert_eq!(self.status, status, "body: {}", self.text());
        assert_eq!(
            self.content_type.as_deref(),
            Some("application/problem+json"),
            "body: {}",
            self.text()
        );
        let p = self.json();
        assert_eq!(p["status"], status.as_u16());
        assert!(p["title"].is_string() && p["detail"].is_string(), "{p}");
        p
    }

    /// The fields a problem document names.
    pub fn fields(&self) -> Vec<String> {
        self.json()["errors"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|e| e["field"].as_str().unwrap_or_default().to_string())
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// Settings for tests: the defaults, with no environment taken into account.
pub fn settings() -> ServerSettings {
    let mut s = ServerSettings::defaults();
    s.max_body_bytes = 1024 * 1024;
    s.max_sessions = 10_000;
    s.session_ttl_secs = 3600;
    s
}

impl TestApp {
    pub fn new() -> Self {
        Self::with(settings(), Duration::from_secs(3600))
    }

    pub fn with(settings: ServerSettings, ttl: Duration) -> Self {
        Self::with_routes(settings, ttl, Router::new())
    }

    /// The service with `extra` routes of the test's own under its middleware.
    pub fn with_routes(settings: ServerSettings, ttl: Duration, extra: Router) -> Self {
        let store = Arc::new(MemoryStore::new(ttl, settings.max_sessions));
        let state = AppState::new(Arc::clone(&store) as Arc<dyn SessionStore>, &settings);
        Self {
            router: app_with(state.clone(), extra),
            state,
            store,
        }
    }

    pub async fn request(
        &self,
        method: Method,
        uri: &str,
        content_type: Option<&str>,
        body: impl Into<Body>,
    ) -> TestResponse {
        let headers: Vec<(&str, &str)> = content_type
            .map(|ct| vec![("content-type", ct)])
            .unwrap_or_default();
        self.request_with(method, uri, &headers, body).await
    }

    pub async fn request_with(
        &self,
        method: Method,
        uri: &str,
        headers: &[(&str, &str)],
        body: impl Into<Body>,
    ) -> TestResponse {
        let mut req = Request::builder().method(method).uri(uri);
        for (name, value) in headers {
            req = req.header(*name, *value);
        }
        let response = self
            .router
            .clone()
            .oneshot(req.body(body.into()).expect("request"))
            .await
            .expect("infallible");
        let status = response.status();
        let content_type = response
            .headers()
            .get(header::CONTENT_TYPE)
            .map(|v| v.to_str().expect("ascii").to_string());
        let headers = response.headers().clone();
        let body = response
            .into_body()
            .collect()
            .await
            .expect("body")
            .to_bytes()
            .to_vec();
        TestResponse {
            status,
            content_type,
            headers,
            body,
        }
    }

    pub async fn get(&self, uri: &str) -> TestResponse {
        self.request(Method::GET, uri, None, Body::empty()).await
    }

    pub async fn post_raw(&self, uri: &str, body: impl Into<Vec<u8>>) -> TestResponse {
        self.request(Method::POST, uri, Some("application/json"), body.into())
            .await
    }

    pub async fn post(&self, uri: &str, body: &Value) -> TestResponse {
        self.post_raw(uri, body.to_string()).await
    }

    /// Creates a session from `config` and returns its id.
    pub async fn create_session(&self, config: &Value) -> String {
        let r = self.post("/v1/sessions", config).await;
        assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
        r.json()["id"].as_str().expect("id").to_string()
    }

    /// The session as `GET` shows it, but for `expires_at`: every read renews it, so
    /// two reads of an unchanged session differ there alone ([`state_of`]).
    pub async fn session(&self, id: &str) -> Value {
        let r = self.get(&format!("/v1/sessions/{id}")).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        state_of(r.json())
    }

    pub async fn observe(&self, id: &str, body: &Value) -> TestResponse {
        self.post(&format!("/v1/sessions/{id}/observations"), body)
            .await
    }

    pub async fn observe_raw(&self, id: &str, body: impl Into<Vec<u8>>) -> TestResponse {
        self.post_raw(&format!("/v1/sessions/{id}/observations"), body)
            .await
    }
}

/// A session view without `expires_at`, which moves with every read: what
/// "the session did not change" compares.
pub fn state_of(mut view: Value) -> Value {
    let expires = view.as_object_mut().and_then(|o| o.remove("expires_at"));
    assert!(
        expires.as_ref().is_some_and(Value::is_string),
        "a view has expires_at: {view}"
    );
    view
}

#[path = "../common/fixtures.rs"]
mod fixtures;
pub use fixtures::{config, observation};

/// A keys file with `text`, in the temporary directory; each call a new file.
pub fn keys_file(text: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("coax-keys-{}-{n}.txt", std::process::id()));
    std::fs::write(&path, text).expect("write keys file");
    path
}

impl TestApp {
    /// `method uri` with `Authorization: Bearer key` and, when given, a JSON body.
    pub async fn request_as(
        &self,
        key: &str,
        method: Method,
        uri: &str,
        body: Option<&Value>,
    ) -> TestResponse {
        let auth = format!("Bearer {key}");
        let mut headers = vec![("authorization", auth.as_str())];
        let body = match body {
            Some(value) => {
                headers.push(("content-type", "application/json"));
                Body::from(value.to_string())
            }
            None => Body::empty(),
        };
        self.request_with(method, uri, &headers, body).await
    }

    /// Creates a session of [`config`] as the tenant of `key`; its id.
    pub async fn create_as(&self, key: &str) -> String {
        let r = self
            .request_as(key, Method::POST, "/v1/sessions", Some(&config()))
            .await;
        assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
        r.json()["id"].as_str().expect("id").to_string()
    }
}
