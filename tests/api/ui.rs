//! `/ui`: the dashboard's page, scripts and style come out of the binary with
//! their content types, a strict Content-Security-Policy and validators, and name
//! nothing outside the server (the browser test in `tests/ui/` checks the page).

use std::collections::BTreeSet;
use std::time::Duration;

use axum::body::Body;
use axum::http::{Method, StatusCode};

use crate::helpers::{keys_file, settings, TestApp, TestResponse};

/// Every asset the page loads: `index.html`'s `src`/`href`, then each module's
/// `import … from "./x.js"`, followed to the end.
async fn every_asset(app: &TestApp) -> Vec<(String, TestResponse)> {
    let index = app.get("/ui/").await;
    assert_eq!(index.status, StatusCode::OK);
    let mut todo: Vec<String> = references(&index.text(), &["src=\"", "href=\""]);
    let mut seen = BTreeSet::new();
    let mut out = vec![("index.html".to_string(), index)];
    while let Some(name) = todo.pop() {
        if name.starts_with("data:") || name.starts_with('#') || !seen.insert(name.clone()) {
            continue;
        }
        let r = app.get(&format!("/ui/{name}")).await;
        assert_eq!(r.status, StatusCode::OK, "/ui/{name}: {}", r.text());
        if name.ends_with(".js") {
            todo.extend(references(&r.text(), &["from \"./"]));
        }
        out.push((name, r));
    }
    out
}

/// The quoted names after each of `prefixes` in `text`, without a leading `./`.
fn references(text: &str, prefixes: &[&str]) -> Vec<String> {
    let mut names = Vec::new();
    for prefix in prefixes {
        for (at, _) in text.match_indices(prefix) {
            let rest = &text[at + prefix.len()..];
            let end = rest.find('"').expect("a closing quote");
            names.push(rest[..end].trim_start_matches("./").to_string());
        }
    }
    names
}

#[tokio::test]
async fn the_dashboard_and_every_asset_it_loads_are_served_with_their_types() {
    let app = TestApp::new();
    let r = app.get("/ui").await;
    assert_eq!(r.status, StatusCode::PERMANENT_REDIRECT);
    assert_eq!(r.header("location"), Some("/ui/"));

    let assets = every_asset(&app).await;
    let names: BTreeSet<&str> = assets.iter().map(|(n, _)| n.as_str()).collect();
    for expected in [
        "index.html",
        "style.css",
        "app.js",
        "sse.js",
        "road.js",
        "charts.js",
    ] {
        assert!(names.contains(expected), "{expected} not loaded: {names:?}");
    }
    for (name, r) in &assets {
        let want = match name.rsplit('.').next() {
            Some("html") => "text/html; charset=utf-8",
            Some("js") => "text/javascript; charset=utf-8",
            Some("css") => "text/css; charset=utf-8",
            other => panic!("unexpected asset {name} ({other:?})"),
        };
        assert_eq!(r.content_type.as_deref(), Some(want), "{name}");
        assert_eq!(
            r.header("content-security-policy"),
            Some(coax::server::CONTENT_SECURITY_POLICY),
            "{name}"
        );
        assert_eq!(r.header("x-content-type-options"), Some("nosniff"));
        assert_eq!(r.header("cache-control"), Some("no-cache"));
        assert!(
            r.header("etag").is_some_and(|e| e.starts_with('"')),
            "{name}"
        );
    }
}

#[tokio::test]
async fn the_dashboard_needs_no_network() {
    let app = TestApp::new();
    let policy = coax::server::CONTENT_SECURITY_POLICY;
    // Only this origin, and no inline code: the page cannot load or send anything
    // elsewhere even if an asset named another host.
    for directive in [
        "default-src 'none'",
        "script-src 'self'",
        "connect-src 'self'",
    ] {
        assert!(policy.contains(directive), "{policy}");
    }
    assert!(!policy.contains("unsafe-inline") && !policy.contains("http"));
    for (name, r) in every_asset(&app).await {
        let text = r.text();
        let foreign: Vec<&str> = text
            .match_indices("//")
            .filter_map(|(at, _)| text[..at].rsplit([' ', '"', '\'', '(', '`']).next())
            .filter(|scheme| scheme.ends_with("http:") || scheme.ends_with("https:"))
            .collect();
        // The SVG namespace is a name, not a request.
        let svg_namespace = text.matches("http://www.w3.org/2000/svg").count();
        assert_eq!(foreign.len(), svg_namespace, "{name} names another host");
        assert!(
            !text.contains("<script>") && !text.contains(" style="),
            "{name}"
        );
    }
}

#[tokio::test]
async fn an_unchanged_asset_is_answered_304_and_an_unknown_one_404() {
    let app = TestApp::new();
    let first = app.get("/ui/app.js").await;
    let etag = first.header("etag").expect("an ETag").to_string();
    let again = app
        .request_with(
            Method::GET,
            "/ui/app.js",
            &[("if-none-match", etag.as_str())],
            Body::empty(),
        )
        .await;
    assert_eq!(again.status, StatusCode::NOT_MODIFIED);
    assert!(again.body.is_empty());
    assert_eq!(again.header("etag"), Some(etag.as_str()));
    let other = app
        .request_with(
            Method::GET,
            "/ui/app.js",
            &[("if-none-match", "\"0000\"")],
            Body::empty(),
        )
        .await;
    assert_eq!(other.status, StatusCode::OK);
    assert_eq!(other.body, first.body);

    for path in ["/ui/nope.js", "/ui/..%2Fsrc%2Flib.rs", "/ui/sub/app.js"] {
        app.get(path).await.problem(StatusCode::NOT_FOUND);
    }
}

#[tokio::test]
async fn the_dashboard_is_open_while_the_api_needs_a_key() {
    let mut s = settings();
    s.access.api_keys_file = Some(keys_file("tenant-a:key-a\n"));
    let app = TestApp::with(s, Duration::from_secs(3600));
    assert_eq!(app.get("/ui/").await.status, StatusCode::OK);
    assert_eq!(app.get("/ui/app.js").await.status, StatusCode::OK);
    app.get("/v1/sessions/00000000-0000-4000-8000-000000000000")
        .await
        .problem(StatusCode::UNAUTHORIZED);
}
