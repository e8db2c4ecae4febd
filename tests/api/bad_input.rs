//! Every class of bad input: a 4xx problem document naming the field, and the
//! session (or the set of sessions) exactly as it was.

use axum::http::{Method, StatusCode};
use serde_json::{json, Value};

use crate::helpers::{config, observation, settings, TestApp};

/// A session with one observation applied, so that "unchanged" is not trivial.
async fn app_with_session() -> (TestApp, String) {
    let mut s = settings();
    s.max_body_bytes = 16 * 1024;
    s.limits.max_batch = 3;
    let app = TestApp::with(s, std::time::Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let r = app.observe(&id, &observation(1, 0)).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    (app, id)
}

/// Sends `body` as an observation; asserts `status`, that `field` is named (when
/// given) and that the session did not change.
async fn refuses_observation(body: &[u8], status: StatusCode, field: Option<&str>) {
    let (app, id) = app_with_session().await;
    let before = app.session(&id).await;
    let r = app.observe_raw(&id, body.to_vec()).await;
    let p = r.problem(status);
    if let Some(field) = field {
        assert!(
            r.fields().iter().any(|f| f == field),
            "expected field {field} in {p}"
        );
    }
    assert_eq!(app.session(&id).await, before, "the session changed");
}

fn with(mut value: Value, pointer: &str, new: Value) -> Vec<u8> {
    *value.pointer_mut(pointer).expect("pointer") = new;
    value.to_string().into_bytes()
}

#[tokio::test]
async fn malformed_json_is_400() {
    refuses_observation(br#"{"step": 2, "state": "#, StatusCode::BAD_REQUEST, None).await;
    refuses_observation(b"{} trailing", StatusCode::BAD_REQUEST, None).await;
}

#[tokio::test]
async fn a_nan_literal_is_400_naming_the_field() {
    let body = br#"{"step": 2, "state": {"vehicles": []}, "robot_action": NaN, "human_action": 0}"#;
    refuses_observation(body, StatusCode::BAD_REQUEST, Some("robot_action")).await;
}

#[tokio::test]
async fn a_number_out_of_range_is_422_naming_the_field() {
    let body = String::from_utf8(with(observation(2, 0), "/human_action", json!(0)))
        .expect("utf8")
        .replace("\"human_action\":0", "\"human_action\":1e999");
    refuses_observation(
        body.as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("human_action"),
    )
    .await;
}

#[tokio::test]
async fn an_action_past_the_physical_limit_is_422() {
    let body = with(observation(2, 0), "/human_action", json!(1e300));
    refuses_observation(
        &body,
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("human_action"),
    )
    .await;
}

#[tokio::test]
async fn a_string_where_a_number_goes_is_422_naming_the_field() {
    let body = with(observation(2, 0), "/state/vehicles/1/v", json!("fast"));
    refuses_observation(
        &body,
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("state.vehicles[1].v"),
    )
    .await;
}

#[tokio::test]
async fn a_negative_step_is_422_naming_the_field() {
    let body = with(observation(2, 0), "/step", json!(-1));
    refuses_observation(&body, StatusCode::UNPROCESSABLE_ENTITY, Some("step")).await;
}

#[tokio::test]
async fn an_unknown_field_is_422_naming_it() {
    let mut o = observation(2, 0);
    o["colour"] = json!("red");
    refuses_observation(
        o.to_string().as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("colour"),
    )
    .await;
    let mut o = observation(2, 0);
    o["state"]["vehicles"][0]["speed"] = json!(3);
    refuses_observation(
        o.to_string().as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("state.vehicles[0].speed"),
    )
    .await;
}

#[tokio::test]
async fn an_unknown_field_inside_a_batch_is_named_with_its_index() {
    let mut o = observation(3, 0);
    o["extra"] = json!(1);
    let body = json!({"observations": [observation(2, 1), o]});
    refuses_observation(
        body.to_string().as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("observations[1].extra"),
    )
    .await;
}

#[tokio::test]
async fn a_missing_field_is_422_naming_it() {
    let mut o = observation(2, 0);
    o.as_object_mut().expect("object").remove("robot_action");
    refuses_observation(
        o.to_string().as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("robot_action"),
    )
    .await;
}

#[tokio::test]
async fn a_state_without_exactly_one_robot_and_one_human_is_422() {
    let two_robots = with(observation(2, 0), "/state/vehicles/1/role", json!("robot"));
    refuses_observation(
        &two_robots,
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("state.vehicles"),
    )
    .await;
    let no_human = with(
        observation(2, 0),
        "/state/vehicles/1/role",
        json!("background"),
    );
    refuses_observation(
        &no_human,
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("state.vehicles"),
    )
    .await;
}

#[tokio::test]
async fn a_batch_over_the_limit_is_422_naming_observations() {
    let batch: Vec<Value> = (2..=5).map(|k| observation(k, k)).collect();
    let body = json!({ "observations": batch });
    refuses_observation(
        body.to_string().as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("observations"),
    )
    .await;
}

#[tokio::test]
async fn an_empty_batch_is_422_naming_observations() {
    refuses_observation(
        br#"{"observations": []}"#,
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("observations"),
    )
    .await;
}

#[tokio::test]
async fn a_bad_observation_anywhere_in_a_batch_applies_none_of_it() {
    let bad = with(observation(3, 0), "/state/vehicles/0/v", json!(-1.0));
    let bad: Value = serde_json::from_slice(&bad).expect("json");
    let body = json!({"observations": [observation(2, 1), bad]});
    refuses_observation(
        body.to_string().as_bytes(),
        StatusCode::UNPROCESSABLE_ENTITY,
        Some("observations[1].state.vehicles[0].v"),
    )
    .await;
}

#[tokio::test]
async fn a_body_over_the_size_limit_is_413() {
    let padding = " ".repeat(32 * 1024);
    let body = format!("{{{padding}}}");
    refuses_observation(body.as_bytes(), StatusCode::PAYLOAD_TOO_LARGE, None).await;
}

#[tokio::test]
async fn a_body_declared_over_the_size_limit_is_413_before_it_is_read() {
    let (app, id) = app_with_session().await;
    let before = app.session(&id).await;
    let body = format!("{{{}}}", " ".repeat(32 * 1024));
    let length = body.len().to_string();
    let r = app
        .request_with(
            Method::POST,
            &format!("/v1/sessions/{id}/observations"),
            &[
                ("content-type", "application/json"),
                ("content-length", &length),
            ],
            body,
        )
        .await;
    r.problem(StatusCode::PAYLOAD_TOO_LARGE);
    assert_eq!(app.session(&id).await, before);
}

#[tokio::test]
async fn a_content_type_other_than_json_is_415() {
    let (app, id) = app_with_session().await;
    let before = app.session(&id).await;
    let uri = format!("/v1/sessions/{id}/observations");
    let body = observation(2, 0).to_string();
    for ct in [Some("text/plain"), None] {
        app.request(Method::POST, &uri, ct, body.clone())
            .await
            .problem(StatusCode::UNSUPPORTED_MEDIA_TYPE);
    }
    let r = app
        .request(
            Method::POST,
            &uri,
            Some("application/json; charset=utf-8"),
            body,
        )
        .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_ne!(
        app.session(&id).await,
        before,
        "a JSON type with parameters is JSON"
    );
}

/// Sends `config` to `POST /v1/sessions`; asserts a 422 naming `field` and that
/// no session was created.
async fn refuses_config(config: Value, field: &str) {
    let app = TestApp::new();
    let r = app.post("/v1/sessions", &config).await;
    let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        r.fields().iter().any(|f| f == field),
        "expected field {field} in {p}"
    );
    use coax::server::SessionStore;
    assert_eq!(app.store.live_sessions(), 0);
}

#[tokio::test]
async fn a_grid_with_count_0_is_422_naming_the_count() {
    let c = json!({"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 0}]});
    refuses_config(c, "parameters[0].count").await;
    let mut c = config();
    c["human"] = json!({"actions": {"min": -1, "max": 1, "count": 0}});
    refuses_config(c, "human.actions.count").await;
}

#[tokio::test]
async fn a_grid_with_min_above_max_is_422_naming_the_grid() {
    let c = json!({"parameters": [{"name": "desired_velocity", "min": 30, "max": 10, "count": 3}]});
    refuses_config(c, "parameters[0]").await;
    let mut c = config();
    c["robot"] = json!({"actions": {"min": 2, "max": -3, "count": 9}});
    refuses_config(c, "robot.actions").await;
}

#[tokio::test]
async fn a_hypothesis_space_over_the_limit_is_422_naming_parameters() {
    let c = json!({"parameters": [
        {"name": "desired_velocity", "min": 10, "max": 30, "count": 100},
        {"name": "time_gap", "min": 0.5, "max": 3, "count": 100}
    ]});
    refuses_config(c, "parameters").await;
}

#[tokio::test]
async fn a_string_where_a_count_goes_is_422_naming_the_field() {
    let mut c = config();
    c["human"] = json!({"actions": {"min": -1, "max": 1, "count": "many"}});
    refuses_config(c, "human.actions.count").await;
}

#[tokio::test]
async fn a_config_without_parameters_is_422_naming_them() {
    refuses_config(json!({"dt": 0.1}), "parameters").await;
}

#[tokio::test]
async fn a_misspelt_setting_is_422_rather_than_silently_defaulted() {
    let mut c = config();
    c["human"] = json!({"rationalty": 2.0});
    refuses_config(c, "human.rationalty").await;
}
