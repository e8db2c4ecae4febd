//! Input defects, each refused with a problem document naming the field and changing
//! nothing: duplicate objective features, unbounded error lists and echoes, the retry
//! fingerprint, and smaller ones.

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

#[tokio::test]
async fn a_long_target_is_414_and_large_headers_are_431_both_problem_documents() {
    use axum::body::Body;
    use axum::http::Method;

    let app = TestApp::new();
    let long = format!("/v1/sessions/{}", "a".repeat(9000));
    let r = app.get(&long).await;
    r.problem(StatusCode::URI_TOO_LONG);
    let big = "b".repeat(40_000);
    let r = app
        .request_with(
            Method::GET,
            "/healthz",
            &[("x-big", big.as_str())],
            Body::empty(),
        )
        .await;
    r.problem(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE);
    let names: Vec<String> = (0..150).map(|i| format!("x-h{i}")).collect();
    let many: Vec<(&str, &str)> = names.iter().map(|n| (n.as_str(), "1")).collect();
    let r = app
        .request_with(Method::GET, "/healthz", &many, Body::empty())
        .await;
    r.problem(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE);
}

#[tokio::test]
async fn two_authorization_headers_are_400() {
    use axum::body::Body;
    use axum::http::Method;

    let keys = crate::helpers::keys_file("a:key-a\nb:key-b\n");
    let mut s = crate::helpers::settings();
    s.access.api_keys_file = Some(keys);
    let app = TestApp::with(s, std::time::Duration::from_secs(3600));
    let r = app
        .request_with(
            Method::GET,
            "/v1/sessions/00000000-0000-4000-8000-000000000000",
            &[
                ("authorization", "Bearer key-a"),
                ("authorization", "Bearer key-b"),
            ],
            Body::empty(),
        )
        .await;
    let p = r.problem(StatusCode::BAD_REQUEST);
    assert_eq!(p["type"], "urn:coax:problem:bad-header");
    assert_eq!(r.fields(), ["header:authorization"]);
}

#[tokio::test]
async fn a_key_file_line_with_a_space_after_the_colon_is_usable() {
    use axum::http::Method;

    let keys = crate::helpers::keys_file("a: key-a\n");
    let mut s = crate::helpers::settings();
    s.access.api_keys_file = Some(keys);
    let app = TestApp::with(s, std::time::Duration::from_secs(3600));
    let r = app
        .request_as("key-a", Method::POST, "/v1/sessions", Some(&config()))
        .await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text());
}

#[tokio::test]
async fn only_the_canonical_uuid_spelling_names_a_session() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    assert_eq!(
        app.get(&format!("/v1/sessions/{id}")).await.status,
        StatusCode::OK
    );
    let simple = id.replace('-', "");
    for other in [
        id.to_uppercase(),
        format!("%7B{id}%7D"),
        format!("urn:uuid:{id}"),
        simple,
    ] {
        let r = app.get(&format!("/v1/sessions/{other}")).await;
        r.problem(StatusCode::NOT_FOUND);
    }
}

#[tokio::test]
async fn a_step_above_2_pow_53_is_422() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let r = app.observe(&id, &observation((1 << 53) + 1, 0)).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), ["step"]);
    assert_eq!(app.session(&id).await["steps"], 0);
    let r = app.observe(&id, &observation(1 << 53, 0)).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

#[tokio::test]
async fn numbers_outside_their_physical_range_are_422_naming_the_field() {
    let app = TestApp::new();
    let param = |min: f64, max: f64| json!([{"name": "desired_velocity", "min": min, "max": max, "count": 5}]);
    for (config, field) in [
        (
            json!({"parameters": param(10.0, 30.0), "robot": {"actions": {"min": -1e308, "max": 1e308, "count": 9}}}),
            "robot.actions.min",
        ),
        (
            json!({"parameters": param(0.0, 1e308)}),
            "parameters[0].max",
        ),
        (
            json!({"parameters": param(10.0, 30.0), "human": {"rationality": 1e308}}),
            "human.rationality",
        ),
        (
            json!({"parameters": param(10.0, 30.0), "human": {"weights": {"speed": 1e308}}}),
            "human.weights.speed",
        ),
        (
            json!({"parameters": param(10.0, 30.0), "background": {"delta": 1e6}}),
            "background.delta",
        ),
    ] {
        let r = app.post("/v1/sessions", &config).await;
        r.problem(StatusCode::UNPROCESSABLE_ENTITY);
        assert!(
            r.fields().contains(&field.to_string()),
            "{field}: {}",
            r.text()
        );
    }
    assert_eq!(app.store.live_sessions(), 0);

    let id = app.create_session(&config()).await;
    for (target, weight, field) in [
        (1e308, 1.0, "objective.robot_speed.target"),
        (30.0, 1e308, "objective.robot_speed.weight"),
    ] {
        let body = json!({"mode": "influence", "state": state(), "horizon": 2, "hold": 2,
            "objective": {"robot_speed": {"target": target, "weight": weight}}});
        let r = app.post(&format!("/v1/sessions/{id}/plan"), &body).await;
        r.problem(StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(r.fields(), [field], "{}", r.text());
    }
    let mut o = observation(1, 0);
    o["state"]["vehicles"][0]["x"] = json!(1e300);
    let r = app.observe(&id, &o).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), ["state.vehicles[0].x"]);
    assert_eq!(app.session(&id).await["steps"], 0);
}

#[tokio::test]
async fn a_lane_past_100_either_side_is_422_naming_it() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    // 10^8 would make a dashboard draw 10^8 lanes; past 2^53 its loop never ended.
    for lane in [
        json!(100_000_000),
        json!(-101),
        json!(9_007_199_254_740_993_i64),
    ] {
        let mut o = observation(1, 0);
        o["state"]["vehicles"][2]["lane"] = lane.clone();
        let r = app.observe(&id, &o).await;
        let p = r.problem(StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(r.fields(), ["state.vehicles[2].lane"], "{lane}: {p}");
    }
    assert_eq!(app.session(&id).await["steps"], 0);
    let mut plan = crate::plan::probe("dp");
    plan["state"]["vehicles"][1]["lane"] = json!(101);
    let r = app.post(&format!("/v1/sessions/{id}/plan"), &plan).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), ["state.vehicles[1].lane"]);
    for (step, lane) in [(1, 100), (2, -100)] {
        let mut o = observation(step, 0);
        o["state"]["vehicles"][2]["lane"] = json!(lane);
        assert_eq!(
            app.observe(&id, &o).await.status,
            StatusCode::OK,
            "lane {lane}"
        );
    }
}
