//! The session store: expiry, concurrency, and the serialisable record.

use std::sync::Arc;
use std::time::Duration;

use axum::http::StatusCode;
use coax::model::Session;
use coax::server::{Record, SessionStore, StoredRecord, Tenant};
use coax::wire;
use coax::Limits;

use crate::helpers::{config, observation, settings, TestApp};

fn wire_observation(step: u64, k: u64) -> wire::Observation {
    serde_json::from_value(observation(step, k)).expect("observation")
}

fn record() -> Record {
    let config: wire::SessionConfig = serde_json::from_value(config()).expect("config");
    let model = config.validate(&Limits::default()).expect("valid");
    Record::new(
        std::sync::Arc::new(config),
        Session::new(model),
        Tenant::new("tenant-a"),
    )
}

#[tokio::test]
async fn an_idle_session_expires_after_the_ttl() {
    let app = TestApp::with(settings(), Duration::from_millis(150));
    let id = app.create_session(&config()).await;
    app.session(&id).await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    app.get(&format!("/v1/sessions/{id}"))
        .await
        .problem(StatusCode::NOT_FOUND);
    assert_eq!(app.store.live_sessions(), 0);
}

#[tokio::test]
async fn a_session_in_use_does_not_expire() {
    let app = TestApp::with(settings(), Duration::from_millis(1000));
    let id = app.create_session(&config()).await;
    for _ in 0..6 {
        tokio::time::sleep(Duration::from_millis(250)).await;
        app.session(&id).await;
    }
}

#[tokio::test]
async fn the_sweeper_frees_expired_sessions_nobody_asks_for() {
    let app = TestApp::with(settings(), Duration::from_millis(100));
    app.create_session(&config()).await;
    app.create_session(&config()).await;
    let sweeper = app.store.spawn_sweeper(Duration::from_millis(50));
    tokio::time::sleep(Duration::from_millis(700)).await;
    assert_eq!(app.store.sweep(), 0, "the sweeper already removed them");
    assert_eq!(app.store.live_sessions(), 0);
    sweeper.abort();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_updates_of_one_session_lose_none() {
    let app = TestApp::new();
    let store: Arc<dyn SessionStore> = app.state.store.clone();
    let id = store.create(record()).await.expect("created");
    let tasks: Vec<_> = (0..64)
        .map(|_| {
            let store = Arc::clone(&store);
            tokio::spawn(async move {
                store
                    .update(id, |r| {
                        let next = r.session.last_applied().map_or(1, |l| l.step + 1);
                        r.session.observe(&[wire_observation(next, 0)
                            .validate("", &Limits::default())
                            .expect("valid")])
                    })
                    .await
                    .expect("store")
                    .expect("applied")
            })
        })
        .collect();
    for t in tasks {
        t.await.expect("task");
    }
    let r = store.get(id).await.expect("live");
    assert_eq!(r.session.observations(), 64);
    assert_eq!(r.session.last_applied().map(|l| l.step), Some(64));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_observation_requests_to_one_session_lose_none() {
    let app = Arc::new(TestApp::new());
    let id = app.create_session(&config()).await;
    let tasks: Vec<_> = (1..=48)
        .map(|step| {
            let app = Arc::clone(&app);
            let id = id.clone();
            tokio::spawn(async move {
                let r = app.observe(&id, &observation(step, step)).await;
                match r.status {
                    StatusCode::OK => r.json()["applied"].as_u64().expect("applied"),
                    StatusCode::CONFLICT => 0,
                    other => panic!("{other}: {}", r.text()),
                }
            })
        })
        .collect();
    let mut applied = 0;
    for t in tasks {
        applied += t.await.expect("task");
    }
    assert!(applied >= 1);
    assert_eq!(app.session(&id).await["steps"], applied);
}

#[tokio::test]
async fn a_failed_update_leaves_the_record_as_it_was() {
    let app = TestApp::new();
    let store: Arc<dyn SessionStore> = app.state.store.clone();
    let id = store.create(record()).await.expect("created");
    let before = store.get(id).await.expect("live");
    let result = store
        .update(id, |r| {
            Arc::make_mut(&mut r.config).dt = 99.0;
            Err::<(), _>("refused")
        })
        .await
        .expect("store");
    assert_eq!(result, Err("refused"));
    assert_eq!(store.get(id).await.expect("live"), before);
}

#[tokio::test]
async fn a_record_survives_serialisation_and_restore() {
    let mut r = record();
    let limits = Limits::default();
    let batch: Vec<_> = (1..=3)
        .map(|k| wire_observation(k, k).validate("", &limits).expect("valid"))
        .collect();
    r.session.observe(&batch).expect("applied");
    let text = serde_json::to_string(&StoredRecord::from(&r)).expect("serialise");
    let stored: StoredRecord = serde_json::from_str(&text).expect("deserialise");
    let restored = stored.restore(&limits).expect("restore");
    assert_eq!(restored, r);
    let mut again = restored.clone();
    let retry = again.session.observe(&batch).expect("retry");
    assert_eq!(retry.applied, 0, "the retry rule survives a restore");
}

#[tokio::test]
async fn a_record_keeps_its_tenant_and_one_stored_without_a_tenant_is_the_open_one() {
    let limits = Limits::default();
    let r = record();
    let mut value = serde_json::to_value(StoredRecord::from(&r)).expect("serialise");
    assert_eq!(value["tenant"], "tenant-a");
    value.as_object_mut().expect("object").remove("tenant");
    let stored: StoredRecord = serde_json::from_value(value).expect("deserialise");
    assert_eq!(
        stored.restore(&limits).expect("restore").tenant,
        Tenant::open()
    );
}
