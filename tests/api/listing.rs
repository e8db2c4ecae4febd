//! `GET /v1/sessions` (a tenant's sessions, newest first, paginated) and what the
//! session view and the observation answer carry: `created`, `expires_at`,
//! `hypotheses`.

use std::collections::HashSet;

use axum::http::{Method, StatusCode};
use serde_json::{json, Value};

use crate::helpers::{config, keys_file, observation, settings, TestApp};

const KEY_A: &str = "listing-key-of-tenant-a-01234";
const KEY_B: &str = "listing-key-of-tenant-b-56789";

fn app_with_keys() -> TestApp {
    let mut s = settings();
    s.access.api_keys_file = Some(keys_file(&format!("tenant-a:{KEY_A}\ntenant-b:{KEY_B}\n")));
    TestApp::with(s, std::time::Duration::from_secs(3600))
}

/// Every page of the listing at `uri` (with `limit`), as `key`.
async fn all_pages(app: &TestApp, key: &str, limit: usize) -> Vec<Value> {
    let mut out = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let uri = match &cursor {
            Some(c) => format!("/v1/sessions?limit={limit}&cursor={c}"),
            None => format!("/v1/sessions?limit={limit}"),
        };
        let r = app.request_as(key, Method::GET, &uri, None).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        let page = r.json();
        let sessions = page["sessions"].as_array().expect("sessions").clone();
        assert!(sessions.len() <= limit);
        out.extend(sessions);
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => {
                assert!(page["next_cursor"].is_null());
                return out;
            }
        }
    }
}

/// Now, in the type of [`parse_time`] (chrono's `clock` feature is off).
fn now() -> chrono::DateTime<chrono::Utc> {
    chrono::DateTime::from(std::time::SystemTime::now())
}

fn parse_time(text: &Value) -> chrono::DateTime<chrono::Utc> {
    let text = text
        .as_str()
        .unwrap_or_else(|| panic!("not a string: {text}"));
    assert!(text.ends_with('Z'), "UTC: {text}");
    chrono::DateTime::parse_from_rfc3339(text)
        .unwrap_or_else(|e| panic!("{text}: {e}"))
        .to_utc()
}

#[tokio::test]
async fn the_listing_pages_through_a_tenants_sessions_newest_first_and_only_its_own() {
    let app = app_with_keys();
    let mut mine = Vec::new();
    for i in 0..7 {
        mine.push(app.create_as(KEY_A).await);
        if i % 3 == 0 {
            app.create_as(KEY_B).await;
        }
    }
    let listed = all_pages(&app, KEY_A, 3).await;
    let ids: Vec<&str> = listed
        .iter()
        .map(|s| s["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids.len(), 7, "{listed:?}");
    assert_eq!(
        ids.iter().collect::<HashSet<_>>(),
        mine.iter()
            .map(String::as_str)
            .collect::<HashSet<_>>()
            .iter()
            .collect(),
        "exactly tenant a's sessions"
    );
    // Newest first: creation times never increase down the list.
    let created: Vec<_> = listed.iter().map(|s| parse_time(&s["created"])).collect();
    assert!(created.windows(2).all(|w| w[0] >= w[1]), "{created:?}");
    // Sessions created within one ms are ordered by id; otherwise the last one made
    // comes first.
    if created[0] > created[6] {
        assert_ne!(ids[6], mine[6]);
    }
    let b = all_pages(&app, KEY_B, 50).await;
    assert_eq!(b.len(), 3);
    assert!(b
        .iter()
        .all(|s| !mine.iter().any(|m| m == s["id"].as_str().unwrap())));
}

#[tokio::test]
async fn a_listed_session_has_its_steps_last_step_and_expiry() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let idle = app.create_session(&config()).await;
    assert_eq!(
        app.observe(&id, &observation(4, 1)).await.status,
        StatusCode::OK
    );
    let r = app.get("/v1/sessions").await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let page = r.json();
    assert!(page["next_cursor"].is_null());
    let sessions = page["sessions"].as_array().expect("sessions");
    let find = |id: &str| {
        sessions
            .iter()
            .find(|s| s["id"] == id)
            .unwrap_or_else(|| panic!("{id} not listed: {page}"))
            .clone()
    };
    let (used, fresh) = (find(&id), find(&idle));
    assert_eq!(used["steps"], 1);
    assert_eq!(used["last_step"], 4);
    assert_eq!(fresh["steps"], 0);
    assert!(fresh["last_step"].is_null());
    let mut keys: Vec<_> = used.as_object().unwrap().keys().cloned().collect();
    keys.sort();
    assert_eq!(keys, ["created", "expires_at", "id", "last_step", "steps"]);
    // The TTL is 3600 s: each expires an hour after its last use.
    for s in [&used, &fresh] {
        let left = parse_time(&s["expires_at"]) - now();
        assert!((3590..=3600).contains(&left.num_seconds()), "{s}");
        assert!(parse_time(&s["created"]) <= now());
    }
}

#[tokio::test]
async fn bad_listing_parameters_are_422_naming_each() {
    let app = TestApp::new();
    for (query, fields) in [
        ("limit=0", vec!["limit"]),
        ("limit=501", vec!["limit"]),
        ("limit=ten", vec!["limit"]),
        ("cursor=abc", vec!["cursor"]),
        ("cursor=12-not-a-uuid&limit=-1", vec!["cursor", "limit"]),
        ("limit=5&limit=6", vec!["limit"]),
        ("page=2", vec!["page"]),
    ] {
        let r = app.get(&format!("/v1/sessions?{query}")).await;
        r.problem(StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(r.fields(), fields, "{query}");
    }
    for query in ["", "?limit=1", "?limit=500"] {
        let r = app.get(&format!("/v1/sessions{query}")).await;
        assert_eq!(r.status, StatusCode::OK, "{query}: {}", r.text());
    }
}

#[tokio::test]
async fn a_cursor_from_another_page_never_repeats_a_session() {
    let app = TestApp::new();
    for _ in 0..5 {
        app.create_session(&config()).await;
    }
    let first = app.get("/v1/sessions?limit=2").await.json();
    let cursor = first["next_cursor"].as_str().expect("more").to_string();
    let second = app
        .get(&format!("/v1/sessions?limit=2&cursor={cursor}"))
        .await
        .json();
    // A session created (a ms) after the first page sorts before the cursor: not on
    // later pages.
    tokio::time::sleep(std::time::Duration::from_millis(2)).await;
    let newer = app.create_session(&config()).await;
    let rest = app
        .get(&format!("/v1/sessions?limit=50&cursor={cursor}"))
        .await
        .json();
    let ids = |p: &Value| -> Vec<String> {
        p["sessions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(ids(&rest).len(), 3);
    assert_eq!(ids(&rest)[..2], ids(&second)[..]);
    assert!(!ids(&rest).contains(&newer));
    assert!(ids(&first).iter().all(|id| !ids(&rest).contains(id)));
}

#[tokio::test]
async fn the_view_names_every_hypothesis_in_the_beliefs_order_with_created_and_expiry() {
    let app = TestApp::new();
    let body = json!({
        "parameters": [
            {"name": "desired_velocity", "min": 10, "max": 30, "count": 3},
            {"name": "min_gap", "min": 1, "max": 3, "count": 2}
        ],
        "human": {"model": ["features", "idm"]}
    });
    let r = app.post("/v1/sessions", &body).await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
    let created = r.json();
    let id = created["id"].as_str().unwrap().to_string();
    let view = app.get(&format!("/v1/sessions/{id}")).await.json();
    for v in [&created, &view] {
        let hypotheses = v["hypotheses"].as_array().expect("hypotheses");
        assert_eq!(hypotheses.len(), v["belief"].as_array().unwrap().len());
        assert_eq!(hypotheses.len(), 12);
        // Model-major, then row-major over the parameters (the last one fastest).
        let expected: Vec<Value> = ["features", "idm"]
            .iter()
            .flat_map(|m| {
                [10.0, 20.0, 30.0].iter().flat_map(move |dv| {
                    [1.0, 3.0].iter().map(move |g| {
                        json!({"model": m, "values": {"desired_velocity": dv, "min_gap": g}})
                    })
                })
            })
            .collect();
        assert_eq!(hypotheses, &expected);
        let left = parse_time(&v["expires_at"]) - parse_time(&v["created"]);
        assert!((3599..=3601).contains(&left.num_seconds()), "{v}");
    }
    assert_eq!(created["created"], view["created"]);
    // The MAP estimate is the hypothesis of the largest belief.
    let observed = app.observe(&id, &observation(1, 2)).await;
    assert_eq!(observed.status, StatusCode::OK, "{}", observed.text());
    let answer = observed.json();
    let left = parse_time(&answer["expires_at"]) - now();
    assert!((3590..=3600).contains(&left.num_seconds()), "{answer}");
    let view = app.session(&id).await;
    let belief: Vec<f64> = serde_json::from_value(view["belief"].clone()).unwrap();
    let best = (0..belief.len())
        .max_by(|&a, &b| belief[a].total_cmp(&belief[b]))
        .unwrap();
    assert_eq!(view["hypotheses"][best]["values"], view["estimate"]["map"]);
    assert_eq!(
        view["hypotheses"][best]["model"],
        view["estimate"]["map_model"]
    );
}
