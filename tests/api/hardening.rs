//! Issue 13's input defects, each refused with a problem document naming the
//! field and changing nothing: duplicate objective features (item 9), unbounded
//! error lists and echoes (item 8), the retry fingerprint (item 10), and the smaller
//! ones (item 11).

use axum::http::StatusCode;
use coax::server::SessionStore;
use serde_json::json;

use crate::helpers::{config, observation, TestApp};
use crate::plan::state;

#[tokio::test]
async fn a_feature_given_twice_in_an_objective_is_422_not_the_last_value() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let body = format!(
        r#"{{"mode": "influence", "state": {}, "horizon": 2, "hold": 2,
            "objective": {{"robot_speed": {{"target": 30, "weight": 1}},
                           "robot_speed": {{"target": 10, "weight": 1}}}}}}"#,
        state()
    );
    let r = app.post_raw(&format!("/v1/sessions/{id}/plan"), body).await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    let fields = r.fields();
    assert!(
        fields.len() == 1 && fields[0].starts_with("objective"),
        "{p}"
    );
    assert!(
        p.to_string().contains("duplicate field `robot_speed`"),
        "{p}"
    );
    // Once each is fine.
    let once = json!({"mode": "influence", "state": state(), "horizon": 2, "hold": 2,
        "objective": {"robot_speed": {"target": 30, "weight": 1}}});
    let r = app.post(&format!("/v1/sessions/{id}/plan"), &once).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

#[tokio::test]
async fn the_last_step_re_sent_with_other_vehicle_ids_is_a_conflict_not_a_retry() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let first = observation(1, 0);
    let r = app.observe(&id, &first).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let retry = app.observe(&id, &first).await;
    assert_eq!(retry.status, StatusCode::OK);
    assert_eq!(retry.json()["applied"], 0);

    let mut renamed = first.clone();
    renamed["state"]["vehicles"][2]["id"] = json!("another-car");
    let r = app.observe(&id, &renamed).await;
    let p = r.problem(StatusCode::CONFLICT);
    assert_eq!(p["type"], "urn:coax:problem:step-conflict");
    assert_eq!(r.fields(), ["step"]);
    // The same for a batch whose last observation's ids differ.
    let batch = json!({"observations": [observation(2, 1), observation(3, 2)]});
    assert_eq!(app.observe(&id, &batch).await.status, StatusCode::OK);
    let mut other = batch.clone();
    other["observations"][0]["state"]["vehicles"][0]["id"] = json!("robot-2");
    app.observe(&id, &other).await.problem(StatusCode::CONFLICT);
    assert_eq!(app.session(&id).await["steps"], 3);
}

#[tokio::test]
async fn a_body_of_a_million_errors_lists_100_and_counts_the_rest() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    // 1000 observations, each with a negative speed and length on all 3 vehicles:
    // 6000 invalid fields (the attack's 1 MiB body gave 27 993 and a 22 MB answer).
    let mut batch = Vec::new();
    for step in 1..=1000 {
        let mut o = observation(step, 0);
        for v in 0..3 {
            o["state"]["vehicles"][v]["v"] = json!(-1.0);
            o["state"]["vehicles"][v]["length"] = json!(-1.0);
        }
        batch.push(o);
    }
    let r = app.observe(&id, &json!({ "observations": batch })).await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert!(r.body.len() < 64 * 1024, "{} bytes", r.body.len());
    assert_eq!(p["errors"].as_array().expect("errors").len(), 100);
    let detail = p["detail"].as_str().expect("detail");
    assert!(detail.contains("6000 errors"), "{detail}");
    assert!(detail.contains("5900 more"), "{detail}");
    assert_eq!(app.session(&id).await["steps"], 0);
}

#[tokio::test]
async fn huge_names_are_not_echoed_back() {
    let app = TestApp::new();
    let huge = "n".repeat(1024 * 1024 - 1024);
    // An unknown field, and a parameter that does not exist, each a 1 MB name.
    for body in [
        format!(r#"{{"parameters": [], "{huge}": 1}}"#),
        format!(r#"{{"parameters": [{{"name": "{huge}", "min": 0, "max": 1, "count": 2}}]}}"#),
    ] {
        let r = app.post_raw("/v1/sessions", body).await;
        r.problem(StatusCode::UNPROCESSABLE_ENTITY);
        assert!(r.body.len() < 4096, "{} bytes echoed", r.body.len());
    }
    assert_eq!(app.store.live_sessions(), 0);
}

#[tokio::test]
async fn a_vehicle_id_over_64_bytes_is_422_naming_it() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let mut o = observation(1, 0);
    o["state"]["vehicles"][2]["id"] = json!("c".repeat(65));
    let r = app.observe(&id, &o).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), ["state.vehicles[2].id"]);
    assert_eq!(app.session(&id).await["steps"], 0);
    o["state"]["vehicles"][2]["id"] = json!("c".repeat(64));
    assert_eq!(app.observe(&id, &o).await.status, StatusCode::OK);
    // And in a plan's state, which every predicted state would echo.
    let mut plan = crate::plan::probe("dp");
    plan["state"]["vehicles"][0]["id"] = json!("r".repeat(1000));
    let r = app.post(&format!("/v1/sessions/{id}/plan"), &plan).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), ["state.vehicles[0].id"]);
    assert!(r.body.len() < 4096);
}
