//! `POST /v1/sessions/{id}/plan` through the real router.

use axum::http::StatusCode;
use serde_json::{json, Value};

use crate::helpers::{config, observation, TestApp};

pub fn state() -> Value {
    json!({"vehicles": [
        {"id": "robot", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0},
        {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 20.0},
        {"id": "car", "role": "background", "lane": 1, "x": 10.0, "v": 25.0}
    ]})
}

pub fn probe(solver: &str) -> Value {
    json!({"mode": "probe", "state": state(), "horizon": 3, "hold": 5, "solver": solver})
}

#[tokio::test]
async fn a_probe_plan_names_its_actions_and_leaves_the_session_unchanged() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    app.observe(&id, &observation(1, 1)).await;
    let before = app.session(&id).await;

    let r = app
        .post(&format!("/v1/sessions/{id}/plan"), &probe("dp"))
        .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let plan = r.json();
    let actions = plan["actions"].as_array().expect("actions");
    assert_eq!(actions.len(), 3);
    assert_eq!(plan["action"], actions[0]);
    assert!(plan["info_gain"].as_f64().expect("info_gain") >= 0.0);
    assert_eq!(plan["stats"]["solver"], "dp");
    let predicted = plan["predicted"].as_array().expect("predicted");
    assert_eq!(predicted.len(), 3);
    assert_eq!(predicted[0]["vehicles"][0]["id"], "robot");
    assert_eq!(predicted[0]["vehicles"][2]["id"], "car");

    assert_eq!(
        app.session(&id).await,
        before,
        "planning changed the session"
    );
}

#[tokio::test]
async fn dp_and_exhaustive_agree_on_a_small_probe() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let dp = app
        .post(&format!("/v1/sessions/{id}/plan"), &probe("dp"))
        .await
        .json();
    let ex = app
        .post(&format!("/v1/sessions/{id}/plan"), &probe("exhaustive"))
        .await
        .json();
    assert_eq!(ex["stats"]["solver"], "exhaustive");
    let (d, e) = (dp["value"].as_f64().unwrap(), ex["value"].as_f64().unwrap());
    assert!(d <= e + 1e-12, "dp {d} beat the exhaustive optimum {e}");
    assert!(d >= 0.99 * e, "dp {d} below 99 % of {e}");
}

#[tokio::test]
async fn an_influence_plan_steers_the_robot_toward_its_target_speed() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let body = json!({
        "mode": "influence", "state": state(), "horizon": 3, "hold": 5,
        "objective": {"robot_speed": {"target": 17.0, "weight": 1.0}}
    });
    let r = app.post(&format!("/v1/sessions/{id}/plan"), &body).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let plan = r.json();
    assert!(plan.get("info_gain").is_none());
    assert!(
        plan["action"].as_f64().unwrap() < 0.0,
        "slowing from 20 to 17 m/s brakes"
    );
}

#[tokio::test]
async fn influence_over_the_belief_and_robust_influence_answer_with_their_objective() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    app.observe(&id, &observation(1, 1)).await;
    let before = app.session(&id).await;
    let uri = format!("/v1/sessions/{id}/plan");
    for estimate in ["belief", "robust"] {
        for solver in ["dp", "exhaustive"] {
            let body = json!({
                "mode": "influence", "state": state(), "horizon": 2, "hold": 5,
                "solver": solver, "estimate": estimate,
                "objective": {"robot_speed": {"target": 17.0, "weight": 1.0}}
            });
            let r = app.post(&uri, &body).await;
            assert_eq!(
                r.status,
                StatusCode::OK,
                "{estimate} {solver}: {}",
                r.text()
            );
            let plan = r.json();
            assert_eq!(plan["actions"].as_array().expect("actions").len(), 2);
            assert!(plan["value"].as_f64().expect("value").is_finite());
            assert!(plan["safety_cost"].as_f64().expect("safety_cost") >= 0.0);
            assert_eq!(plan["predicted"].as_array().expect("predicted").len(), 2);
            assert!(plan.get("info_gain").is_none());
            assert_eq!(plan["stats"]["solver"], solver);
        }
    }
    assert_eq!(
        app.session(&id).await,
        before,
        "planning changed the session"
    );
    // A name not listed is 422; a value of another type is malformed JSON (400), as
    // for every enum field of the API. Both name the field.
    for (bad, status) in [
        (json!("worst"), StatusCode::UNPROCESSABLE_ENTITY),
        (json!("Belief"), StatusCode::UNPROCESSABLE_ENTITY),
        (json!(1), StatusCode::BAD_REQUEST),
    ] {
        let body = json!({
            "mode": "influence", "state": state(), "estimate": bad,
            "objective": {"robot_speed": {"target": 17.0, "weight": 1.0}}
        });
        let r = app.post(&uri, &body).await;
        r.problem(status);
        assert!(
            r.fields().iter().any(|f| f == "estimate"),
            "{bad}: fields {:?}",
            r.fields()
        );
    }
    let probe = json!({"mode": "probe", "state": state(), "estimate": "robust"});
    let r = app.post(&uri, &probe).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        r.fields().iter().any(|f| f == "estimate"),
        "{:?}",
        r.fields()
    );
}

#[tokio::test]
async fn invalid_plan_requests_name_the_field() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let uri = format!("/v1/sessions/{id}/plan");
    let cases = [
        (
            json!({"mode": "probe", "state": state(), "horizon": 0}),
            "horizon",
        ),
        (
            json!({"mode": "probe", "state": state(), "hold": 0}),
            "hold",
        ),
        (
            json!({"mode": "probe", "state": state(), "objective": {"robot_speed": {"target": 1, "weight": 1}}}),
            "objective",
        ),
        (json!({"mode": "influence", "state": state()}), "objective"),
        (
            json!({"mode": "probe", "state": {"vehicles": [{"id": "r", "role": "robot", "lane": 0, "x": 0, "v": 1}]}}),
            "state.vehicles",
        ),
        (json!({"mode": "dance", "state": state()}), "mode"),
    ];
    for (body, field) in cases {
        let r = app.post(&uri, &body).await;
        r.problem(StatusCode::UNPROCESSABLE_ENTITY);
        assert!(
            r.fields().iter().any(|f| f.starts_with(field)),
            "{body}: fields {:?} do not name {field}",
            r.fields()
        );
    }
}

#[tokio::test]
async fn an_exhaustive_plan_past_the_sequence_limit_is_refused_with_422() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    // 9^8 = 43 046 721 sequences, past the default limit of 200 000.
    let body =
        json!({"mode": "probe", "state": state(), "horizon": 8, "hold": 1, "solver": "exhaustive"});
    let r = app.post(&format!("/v1/sessions/{id}/plan"), &body).await;
    let problem = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), vec!["solver".to_string()]);
    assert!(problem["detail"].as_str().unwrap().contains("43046721"));
}

#[tokio::test]
async fn a_plan_for_an_unknown_session_is_404() {
    let app = TestApp::new();
    let r = app
        .post(
            "/v1/sessions/8a0f6f39-5f5e-4c57-9d3a-8a1b2c3d4e5f/plan",
            &probe("dp"),
        )
        .await;
    r.problem(StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn a_full_plan_queue_answers_503_with_retry_after_and_frees_its_slots() {
    let mut settings = crate::helpers::settings();
    settings.max_queued_plans = 2;
    let app = TestApp::with(settings, std::time::Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let url = format!("/v1/sessions/{id}/plan");

    // Two plans admitted and still running or queued: the third is refused at once.
    let held = std::sync::Arc::clone(&app.state.plan_slots)
        .try_acquire_many_owned(2)
        .expect("two free slots");
    let r = app.post(&url, &probe("dp")).await;
    let problem = r.problem(StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(problem["type"], "urn:coax:problem:planner-busy");
    assert_eq!(r.header("retry-after"), Some("1"));
    assert_eq!(problem["title"], "Planner busy");
    // The limit the client ran into, and that retrying later is the remedy.
    assert_eq!(
        problem["detail"],
        "the planner is busy with its limit of 2 queued plans; retry later"
    );
    let metrics = app.get("/metrics").await.text();
    assert!(metrics.contains("coax_plans_rejected_total 1"), "{metrics}");

    // Once they finish, plans are admitted again, and each gives its slot back.
    drop(held);
    for _ in 0..3 {
        let r = app.post(&url, &probe("dp")).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    }
    assert_eq!(app.state.plan_slots.available_permits(), 2);
}
