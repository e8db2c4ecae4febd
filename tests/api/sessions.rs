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
