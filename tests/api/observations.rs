use axum::http::StatusCode;
use serde_json::{json, Value};

use crate::helpers::{config, observation, TestApp};

fn belief_bits(view: &Value) -> Vec<u64> {
    view["belief"]
        .as_array()
        .expect("belief")
        .iter()
        .map(|p| p.as_f64().expect("number").to_bits())
        .collect()
}

#[tokio::test]
async fn a_batch_gives_bit_for_bit_the_belief_of_the_same_observations_one_by_one() {
    let app = TestApp::new();
    let batched = app.create_session(&config()).await;
    let single = app.create_session(&config()).await;
    let observations: Vec<Value> = (1..=6).map(|k| observation(k * 2, k)).collect();

    let r = app
        .observe(&batched, &json!({ "observations": observations }))
        .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let batch_answer = r.json();
    assert_eq!(batch_answer["applied"], 6);
    assert_eq!(batch_answer["step"], 12);

    let mut last = Value::Null;
    for o in &observations {
        let r = app.observe(&single, o).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        last = r.json();
    }
    let (a, b) = (app.session(&batched).await, app.session(&single).await);
    assert_eq!(belief_bits(&a), belief_bits(&b));
    assert_eq!(a["steps"], 6);
    assert_eq!(b["steps"], 6);
    assert_eq!(a["estimate"], b["estimate"]);
    assert_eq!(
        batch_answer["jsd_step"].as_f64().map(f64::to_bits),
        last["jsd_step"].as_f64().map(f64::to_bits)
    );
}

#[tokio::test]
async fn a_retried_request_returns_the_same_answer_and_applies_nothing() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let first = app.observe(&id, &observation(3, 1)).await.json();
    let after_first = app.session(&id).await;
    let retry = app.observe(&id, &observation(3, 1)).await;
    assert_eq!(retry.status, StatusCode::OK, "{}", retry.text());
    let retry = retry.json();
    assert_eq!(retry["applied"], 0);
    for key in ["step", "belief", "estimate", "entropy", "jsd_step"] {
        assert_eq!(retry[key], first[key], "{key}");
    }
    assert_eq!(app.session(&id).await, after_first);
}

#[tokio::test]
async fn a_retried_batch_applies_nothing() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let batch = json!({"observations": [observation(1, 0), observation(2, 1)]});
    assert_eq!(app.observe(&id, &batch).await.json()["applied"], 2);
    let after = app.session(&id).await;
    assert_eq!(app.observe(&id, &batch).await.json()["applied"], 0);
    assert_eq!(app.session(&id).await, after);
}

#[tokio::test]
async fn an_older_step_is_409_and_changes_nothing() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    app.observe(&id, &observation(5, 0)).await;
    let before = app.session(&id).await;
    let r = app.observe(&id, &observation(4, 1)).await;
    let p = r.problem(StatusCode::CONFLICT);
    assert_eq!(r.fields(), ["step"], "{p}");
    assert_eq!(app.session(&id).await, before);
}

#[tokio::test]
async fn the_last_step_with_another_body_is_409_and_changes_nothing() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    app.observe(&id, &observation(5, 0)).await;
    let before = app.session(&id).await;
    let r = app.observe(&id, &observation(5, 1)).await;
    r.problem(StatusCode::CONFLICT);
    assert_eq!(r.fields(), ["step"]);
    assert_eq!(app.session(&id).await, before);
}

#[tokio::test]
async fn a_batch_whose_steps_do_not_increase_is_422_and_applies_none_of_it() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let before = app.session(&id).await;
    let batch = json!({"observations": [observation(1, 0), observation(3, 1), observation(3, 2)]});
    let r = app.observe(&id, &batch).await;
    r.problem(StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.fields(), ["observations[2].step"]);
    assert_eq!(app.session(&id).await, before);
}
