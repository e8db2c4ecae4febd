use axum::body::Body;
use axum::http::{Method, StatusCode};
use serde_json::json;

use crate::helpers::{config, observation, settings, TestApp};

#[tokio::test]
async fn creating_a_session_answers_201_with_the_effective_config_and_a_uniform_belief() {
    let app = TestApp::new();
    let r = app.post("/v1/sessions", &config()).await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
    let view = r.json();
    let id = view["id"].as_str().expect("id");
    let uuid = uuid::Uuid::parse_str(id).expect("a UUID");
    assert_eq!(uuid.get_version_num(), 4);
    assert_eq!(view["belief"], json!([0.2, 0.2, 0.2, 0.2, 0.2]));
    assert_eq!(view["steps"], 0);
    assert_eq!(view["last_step"], json!(null));
    let c = &view["config"];
    assert_eq!(c["dt"], 0.1);
    assert_eq!(
        c["human"]["actions"],
        json!({"min": -4.0, "max": 2.0, "count": 25})
    );
    assert_eq!(c["human"]["weights"]["following"], 100.0);
    assert_eq!(c["robot"]["actions"]["count"], 9);
    assert_eq!(c["background"]["v0"], 25.0);
    assert_eq!(
        c["belief"],
        json!({"prior": "uniform", "mixing": 0.0, "evidence": "tempered",
               "level": 0.9, "fit_window": 50, "fit_alarm": 0.01})
    );
    assert_eq!(
        app.session(id).await,
        crate::helpers::state_of(view.clone())
    );
}

#[tokio::test]
async fn create_then_observe_then_get_shows_the_updated_belief() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let r = app.observe(&id, &observation(1, 0)).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let answer = r.json();
    assert_eq!(answer["step"], 1);
    assert_eq!(answer["applied"], 1);
    assert!(answer["jsd_step"].as_f64().expect("jsd") > 0.0);
    let belief = answer["belief"].as_array().expect("belief");
    let sum: f64 = belief.iter().map(|p| p.as_f64().expect("number")).sum();
    assert!((sum - 1.0).abs() < 1e-12);

    let view = app.session(&id).await;
    assert_eq!(view["steps"], 1);
    assert_eq!(view["last_step"], 1);
    assert_eq!(view["belief"], answer["belief"]);
    assert_eq!(view["estimate"], answer["estimate"]);
    assert_eq!(view["entropy"], answer["entropy"]);
    assert!(view["estimate"]["map"]["desired_velocity"].is_number());
}

#[tokio::test]
async fn a_deleted_session_is_404_for_get_observe_and_delete() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let path = format!("/v1/sessions/{id}");
    let r = app
        .request(Method::DELETE, &path, None, Body::empty())
        .await;
    assert_eq!(r.status, StatusCode::NO_CONTENT);
    app.get(&path).await.problem(StatusCode::NOT_FOUND);
    app.observe(&id, &observation(1, 0))
        .await
        .problem(StatusCode::NOT_FOUND);
    app.request(Method::DELETE, &path, None, Body::empty())
        .await
        .problem(StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn an_id_that_is_not_a_uuid_is_404() {
    let app = TestApp::new();
    app.get("/v1/sessions/not-a-uuid")
        .await
        .problem(StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn past_the_session_limit_creating_a_session_is_503() {
    let mut s = settings();
    s.max_sessions = 2;
    let app = TestApp::with(s, std::time::Duration::from_secs(3600));
    app.create_session(&config()).await;
    app.create_session(&config()).await;
    let p = app
        .post("/v1/sessions", &config())
        .await
        .problem(StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(p["type"], "urn:coax:problem:session-limit");
}

#[tokio::test]
async fn unknown_routes_and_methods_answer_problem_documents() {
    let app = TestApp::new();
    app.get("/v2/nothing").await.problem(StatusCode::NOT_FOUND);
    app.request(Method::PUT, "/v1/sessions", None, Body::empty())
        .await
        .problem(StatusCode::METHOD_NOT_ALLOWED);
}

/// A fleet creates thousands of sessions with one body: they hold one copy of the
/// configuration and its hypotheses between them, not one each (issue 28: 3.6 KiB
/// of a 4.4 KiB session at |Φ| 30), and a different body gets its own.
#[tokio::test]
async fn sessions_created_with_one_configuration_share_it() {
    use coax::server::SessionStore;
    let app = TestApp::new();
    let fleet =
        json!({"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]});
    let other =
        json!({"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 29}]});
    let mut records = Vec::new();
    for body in [&fleet, &fleet, &other] {
        let id = app.create_session(body).await;
        let record = app.store.get(id.parse().expect("a uuid")).await;
        records.push(record.expect("stored"));
    }
    let (a, b, c) = (&records[0], &records[1], &records[2]);
    assert!(std::sync::Arc::ptr_eq(&a.config, &b.config));
    assert!(std::sync::Arc::ptr_eq(
        a.session.config(),
        b.session.config()
    ));
    assert_eq!(
        a.session.hypotheses().as_ptr(),
        b.session.hypotheses().as_ptr()
    );
    assert!(!std::sync::Arc::ptr_eq(
        a.session.config(),
        c.session.config()
    ));
    assert_eq!(c.session.hypotheses().len(), 29);
    // Sharing changes nothing a client sees.
    let (view_a, view_b) = (
        app.session(&app.create_session(&fleet).await).await,
        app.session(&app.create_session(&fleet).await).await,
    );
    assert_eq!(view_a["config"], view_b["config"]);
    assert_eq!(view_a["belief"], view_b["belief"]);
}
