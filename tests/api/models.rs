//! Beliefs over several human models and the robot speed band (docs/model.md §1, §3,
//! §5) through the real router: what a client sends, sees and is refused.

use axum::http::StatusCode;
use serde_json::{json, Value};

use crate::helpers::{observation, TestApp};

fn config_with(model: Value) -> Value {
    json!({
        "parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 5}],
        "human": {"model": model}
    })
}

fn plan_body(robot_speed: Option<Value>) -> Value {
    let mut body = json!({
        "mode": "probe", "horizon": 3, "hold": 5,
        "state": {"vehicles": [
            {"id": "av", "role": "robot", "lane": 0, "x": 45, "v": 20},
            {"id": "h", "role": "human", "lane": 0, "x": 0, "v": 20}
        ]}
    });
    if let Some(band) = robot_speed {
        body["robot_speed"] = band;
    }
    body
}

/// Sends `config` to `POST /v1/sessions`; asserts a 422 naming `field`, and that no
/// session was created.
async fn refuses(config: Value, field: &str) {
    let app = TestApp::new();
    let r = app.post("/v1/sessions", &config).await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        r.fields().iter().any(|f| f == field),
        "expected {field} in {p}"
    );
    use coax::server::SessionStore;
    assert_eq!(app.store.live_sessions(), 0);
}

#[tokio::test]
async fn an_array_of_one_model_is_the_same_session_as_its_name() {
    let app = TestApp::new();
    for name in ["features", "idm"] {
        let by_name = app.create_session(&config_with(json!(name))).await;
        let by_array = app.create_session(&config_with(json!([name]))).await;
        for step in 1..=4 {
            let a = app.observe(&by_name, &observation(step, step)).await.json();
            let b = app
                .observe(&by_array, &observation(step, step))
                .await
                .json();
            for key in ["belief", "estimate", "entropy", "jsd_step"] {
                assert_eq!(a[key], b[key], "{name} step {step} {key}");
            }
        }
        let view = app.session(&by_array).await;
        assert_eq!(
            view["config"]["human"]["model"],
            json!([name]),
            "echoed as given"
        );
        assert_eq!(view["estimate"]["models"], json!({name: 1.0}));
        assert_eq!(view["estimate"]["map_model"], json!(name));
    }
}

#[tokio::test]
async fn a_session_over_two_models_reports_each_models_posterior() {
    let app = TestApp::new();
    let id = app
        .create_session(&config_with(json!(["features", "idm"])))
        .await;
    let view = app.session(&id).await;
    assert_eq!(view["belief"].as_array().unwrap().len(), 10, "|Φ| = 2 × 5");
    assert_eq!(
        view["estimate"]["models"],
        json!({"features": 0.5, "idm": 0.5})
    );
    let mut last = Value::Null;
    for step in 1..=5 {
        let r = app.observe(&id, &observation(step, step)).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        last = r.json();
    }
    let belief: Vec<f64> = serde_json::from_value(last["belief"].clone()).unwrap();
    let models = &last["estimate"]["models"];
    let features: f64 = belief[..5].iter().sum();
    let idm: f64 = belief[5..].iter().sum();
    assert!((models["features"].as_f64().unwrap() - features).abs() < 1e-15);
    assert!((models["idm"].as_f64().unwrap() - idm).abs() < 1e-15);
    let map = belief
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
        .unwrap()
        .0;
    assert_eq!(
        last["estimate"]["map_model"],
        if map < 5 { "features" } else { "idm" }
    );
    let r = app
        .post(&format!("/v1/sessions/{id}/plan"), &plan_body(None))
        .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

#[tokio::test]
async fn bad_model_lists_are_422s_naming_the_field() {
    refuses(config_with(json!([])), "human.model").await;
    refuses(config_with(json!(["idm", "idm"])), "human.model[1]").await;
    refuses(config_with(json!(["features", "mystery"])), "human.model").await;
    // `desired_headway` is not a field of the IDM; `a_max` not of `features`.
    for (model, name) in [
        (json!(["features", "idm"]), "desired_headway"),
        (json!(["idm", "features"]), "a_max"),
    ] {
        let c = json!({
            "parameters": [{"name": name, "min": 1, "max": 3, "count": 3}],
            "human": {"model": model}
        });
        refuses(c, "parameters[0].name").await;
    }
    // The IDM's own restriction holds when it is one of several.
    let c = json!({
        "parameters": [{"name": "desired_velocity", "min": 0, "max": 30, "count": 5}],
        "human": {"model": ["features", "idm"]}
    });
    refuses(c, "parameters[0].min").await;
}

#[tokio::test]
async fn a_speed_band_with_min_above_max_is_a_422_naming_the_field() {
    let mut c = config_with(json!("features"));
    c["robot"] = json!({"speed": {"min": 30, "max": 20}});
    refuses(c.clone(), "robot.speed.max").await;
    c["robot"] = json!({"speed": {"min": -1}});
    refuses(c, "robot.speed.min").await;

    let app = TestApp::new();
    let id = app.create_session(&config_with(json!("features"))).await;
    let before = app.session(&id).await;
    let r = app
        .post(
            &format!("/v1/sessions/{id}/plan"),
            &plan_body(Some(json!({"min": 25, "max": 15}))),
        )
        .await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert!(r.fields().iter().any(|f| f == "robot_speed.max"), "{p}");
    assert_eq!(app.session(&id).await, before);
}

#[tokio::test]
async fn plans_keep_the_robot_in_the_sessions_band_or_the_requests() {
    let app = TestApp::new();
    let mut c = config_with(json!(["features", "idm"]));
    c["robot"] = json!({"speed": {"min": 19, "max": 21}});
    let id = app.create_session(&c).await;
    let view = app.session(&id).await;
    assert_eq!(
        view["config"]["robot"]["speed"],
        json!({"min": 19.0, "max": 21.0})
    );
    let uri = format!("/v1/sessions/{id}/plan");
    for (band, lo, hi) in [
        (None, 19.0, 21.0),
        (Some(json!({"min": 20, "max": 20.5})), 20.0, 20.5),
    ] {
        let r = app.post(&uri, &plan_body(band)).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        for s in r.json()["predicted"].as_array().unwrap() {
            let v = s["vehicles"][0]["v"].as_f64().unwrap();
            assert!(
                (lo - 1e-9..=hi + 1e-9).contains(&v),
                "robot at {v} outside {lo}–{hi}"
            );
        }
    }
    // A band the robot cannot keep (only braking below its floor): 422, said why.
    let mut c = config_with(json!("features"));
    c["robot"] = json!({"actions": {"min": -3, "max": -2, "count": 2}, "speed": {"min": 19}});
    let id = app.create_session(&c).await;
    let r = app
        .post(&format!("/v1/sessions/{id}/plan"), &plan_body(None))
        .await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert!(p["detail"].as_str().unwrap().contains("speed band"), "{p}");
}

#[tokio::test]
async fn a_config_without_the_new_fields_keeps_its_old_meaning() {
    let app = TestApp::new();
    let id = app
        .create_session(
            &json!({"parameters": [{"name": "time_gap", "min": 1, "max": 2, "count": 3}]}),
        )
        .await;
    let view = app.session(&id).await;
    assert_eq!(view["config"]["human"]["model"], "features");
    assert_eq!(
        view["config"]["robot"]["speed"],
        json!({"min": 0.0, "max": null})
    );
}
