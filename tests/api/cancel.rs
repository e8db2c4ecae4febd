//! Plans that outlive their request: a plan answered 503 at the
//! request timeout stops and frees its queue slot at once, and SIGTERM ends the
//! server within seconds while plans run.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use serde_json::{json, Value};

use crate::end_to_end::{free_port, Server, COAX};
use crate::helpers::{settings, TestApp};
use crate::plan::state;

/// A joint 30 × 30 session: a probe plan of K = 5 stages of 40 steps takes
/// seconds (the work budget is raised for it).
fn joint() -> Value {
    json!({"parameters": [
        {"name": "desired_velocity", "min": 10, "max": 36, "count": 30},
        {"name": "desired_headway", "min": 5, "max": 100, "count": 30}
    ]})
}

fn slow_plan() -> Value {
    json!({"mode": "probe", "state": state(), "horizon": 5, "hold": 40})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plan_past_the_timeout_stops_and_frees_its_slot_at_once() {
    let mut s = settings();
    s.limits.max_plan_work = 1e14;
    s.max_queued_plans = 1;
    let mut test = TestApp::with(s, Duration::from_secs(3600));
    let id = test.create_session(&joint()).await;
    let mut app_state = test.state.clone();
    app_state.request_timeout = Duration::from_millis(300);
    test.router = coax::server::app(app_state.clone());

    let started = Instant::now();
    let r = test
        .post(&format!("/v1/sessions/{id}/plan"), &slow_plan())
        .await;
    r.problem(StatusCode::SERVICE_UNAVAILABLE);
    // No `Retry-After`: the clients read a 503 without it on a plan as "it ran out
    // of time" and do not run it again (a refusal before planning carries one).
    assert_eq!(r.header("retry-after"), None);
    let answered = started.elapsed();
    assert!(
        answered < Duration::from_secs(2),
        "answered after {answered:?}"
    );
    // The planner stops within a rollout step: the one queue slot is free again.
    let deadline = Instant::now() + Duration::from_secs(2);
    while app_state.plan_slots.available_permits() < 1 {
        assert!(Instant::now() < deadline, "the slot was not freed");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let freed = started.elapsed();
    println!("answered 503 after {answered:?}, slot free after {freed:?}");
    assert!(
        freed < answered + Duration::from_millis(500),
        "slot freed {:?} after the answer",
        freed - answered
    );
    // So the next plan is admitted (and answered in time, small as it is).
    let small = json!({"mode": "probe", "state": state(), "horizon": 1, "hold": 1});
    let r = test.post(&format!("/v1/sessions/{id}/plan"), &small).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_ends_the_server_within_seconds_while_plans_run() {
    let port = free_port();
    let mut server = Server(
        Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env("COAX_MAX_PLAN_WORK", "1e14")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start coax"),
    );
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    crate::end_to_end::wait_up(&client, &base).await;
    let id = crate::end_to_end::create_session(&client, &base, &joint()).await;
    let plans: Vec<_> = (0..3)
        .map(|_| {
            let request = client
                .post(format!("{base}/v1/sessions/{id}/plan"))
                .json(&slow_plan())
                .send();
            tokio::spawn(request)
        })
        .collect();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let status = Command::new("kill")
        .args(["-TERM", &server.0.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let sent = Instant::now();
    let exited = loop {
        if let Some(status) = server.0.try_wait().expect("wait") {
            break status;
        }
        assert!(
            sent.elapsed() < Duration::from_secs(5),
            "coax still runs 5 s after SIGTERM"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    println!("exited {:?} after SIGTERM", sent.elapsed());
    assert!(exited.success(), "{exited}");
    for plan in plans {
        if let Ok(r) = plan.await.expect("task") {
            assert_eq!(r.status(), reqwest::StatusCode::SERVICE_UNAVAILABLE);
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plan_whose_client_went_away_stops_and_frees_its_slot() {
    use tokio::io::AsyncWriteExt;

    let mut s = settings();
    s.limits.max_plan_work = 1e14;
    s.max_queued_plans = 1;
    let test = TestApp::with(s, Duration::from_secs(3600));
    let id = test.create_session(&joint()).await;
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(coax::server::serve(
        listener,
        test.router.clone(),
        coax::server::ConnectionSettings::default(),
        async {
            let _ = stopped.await;
        },
    ));
    let body = slow_plan().to_string();
    let mut conn = tokio::net::TcpStream::connect(addr).await.expect("connect");
    conn.write_all(
        format!(
            "POST /v1/sessions/{id}/plan HTTP/1.1\r\nHost: coax\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )
        .as_bytes(),
    )
    .await
    .expect("send");
    let running = Instant::now() + Duration::from_secs(5);
    while test.state.plan_slots.available_permits() > 0 {
        assert!(Instant::now() < running, "the plan never started");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    let gone = Instant::now();
    drop(conn);
    while test.state.plan_slots.available_permits() < 1 {
        assert!(
            gone.elapsed() < Duration::from_secs(3),
            "the plan of a client that went away still holds its slot"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    println!("slot free {:?} after the client went away", gone.elapsed());
    stop.send(()).expect("server");
    server.await.expect("task").expect("served");
}
