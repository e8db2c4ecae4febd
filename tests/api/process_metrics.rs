//! `/metrics` carries the process' own figures (CPU, resident memory, open files,
//! threads) and how many plans run and wait, each with values that track the
//! process as it changes.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::json;

use crate::end_to_end::{free_port, Server, COAX};
use crate::helpers::{settings, TestApp};
use crate::plan::state;

/// The value of the series `name` (no labels) in `text`.
fn value(text: &str, name: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
        .unwrap_or_else(|| panic!("no `{name}` in\n{text}"))
}

/// `GET /metrics` of the server at `base`, as text.
async fn scrape(client: &reqwest::Client, base: &str) -> String {
    let r = client
        .get(format!("{base}/metrics"))
        .send()
        .await
        .expect("scrape");
    assert_eq!(r.status(), reqwest::StatusCode::OK);
    r.text().await.expect("text")
}

/// Against the real binary, a process of its own: its figures are its own, and
/// no other test's files or threads come and go in it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_carry_cpu_memory_open_files_and_threads_of_the_process() {
    let port = free_port();
    let _server = Server(
        Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env("COAX_PLANNER_THREADS", "2")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start coax"),
    );
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    crate::end_to_end::wait_up(&client, &base).await;
    let text = scrape(&client, &base).await;
    for line in [
        "# TYPE process_cpu_seconds_total counter",
        "# TYPE process_resident_memory_bytes gauge",
        "# TYPE process_open_fds gauge",
        "# TYPE process_max_fds gauge",
        "# TYPE process_threads gauge",
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing `{line}` in\n{text}"
        );
    }
    // In clock ticks (10 ms): a process just started may show 0.
    let cpu = value(&text, "process_cpu_seconds_total");
    assert!((0.0..1e4).contains(&cpu), "cpu {cpu}");
    let rss = value(&text, "process_resident_memory_bytes");
    assert!(rss > 1e6 && rss < 4e9, "rss {rss}");
    let fds = value(&text, "process_open_fds");
    assert!(
        fds >= 3.0 && fds <= value(&text, "process_max_fds"),
        "fds {fds}"
    );
    // The main thread, tokio's workers and the planner's two at least.
    let threads = value(&text, "process_threads");
    assert!(threads >= 4.0, "threads {threads}");

    // Read at each scrape: 20 more open connections are 20 more open files.
    let connections: Vec<_> = (0..20)
        .map(|_| std::net::TcpStream::connect(("127.0.0.1", port)).expect("connect"))
        .collect();
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let now = scrape(&client, &base).await;
        if value(&now, "process_open_fds") >= fds + 20.0 {
            break;
        }
        assert!(Instant::now() < deadline, "the open files stayed at\n{now}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    drop(connections);

    // Work shows as CPU time: plans until the counter has grown.
    let id = create(&client, &base).await;
    let plan = json!({"mode": "probe", "state": state(), "horizon": 3, "hold": 10});
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let r = client
            .post(format!("{base}/v1/sessions/{id}/plan"))
            .json(&plan)
            .send()
            .await
            .expect("plan");
        assert_eq!(r.status(), reqwest::StatusCode::OK);
        let now = scrape(&client, &base).await;
        if value(&now, "process_cpu_seconds_total") > cpu {
            break;
        }
        assert!(Instant::now() < deadline, "the CPU time stayed at\n{now}");
    }
}

/// `POST /v1/sessions` of a 30-value session on `base`; the id.
async fn create(client: &reqwest::Client, base: &str) -> String {
    let r = client
        .post(format!("{base}/v1/sessions"))
        .json(&crate::helpers::config())
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), reqwest::StatusCode::CREATED);
    let body: serde_json::Value = r.json().await.expect("json");
    body["id"].as_str().expect("id").to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_the_plans_running_and_queued() {
    let mut s = settings();
    s.limits.max_plan_work = 1e14;
    s.max_queued_plans = 4;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let joint = json!({"parameters": [
        {"name": "desired_velocity", "min": 10, "max": 36, "count": 30},
        {"name": "desired_headway", "min": 5, "max": 100, "count": 30}
    ]});
    let id = app.create_session(&joint).await;
    let idle = app.get("/metrics").await.text();
    assert_eq!(value(&idle, "coax_plans_running"), 0.0);
    assert_eq!(value(&idle, "coax_plans_queued"), 0.0);
    assert_eq!(value(&idle, "coax_plans_admitted_max"), 4.0);

    // A plan of seconds, running; and a slot held as a plan admitted but not yet
    // started would hold it.
    let router = app.router.clone();
    let slow = json!({"mode": "probe", "state": state(), "horizon": 5, "hold": 40});
    let request = axum::http::Request::post(format!("/v1/sessions/{id}/plan"))
        .header("content-type", "application/json")
        .body(axum::body::Body::from(slow.to_string()))
        .expect("request");
    let plan = tokio::spawn(async move {
        use tower::ServiceExt;
        router.oneshot(request).await
    });
    let deadline = Instant::now() + Duration::from_secs(10);
    while app.state.planner.running() == 0 {
        assert!(Instant::now() < deadline, "the plan never started");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let queued = std::sync::Arc::clone(&app.state.plan_slots)
        .try_acquire_owned()
        .expect("a free slot");
    let busy = app.get("/metrics").await.text();
    assert_eq!(value(&busy, "coax_plans_running"), 1.0, "{busy}");
    assert_eq!(value(&busy, "coax_plans_queued"), 1.0, "{busy}");

    // The client goes away: the plan stops and is counted no more.
    plan.abort();
    let deadline = Instant::now() + Duration::from_secs(5);
    while app.state.planner.running() > 0 {
        assert!(Instant::now() < deadline, "the plan did not stop");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    drop(queued);
    // The stopped plan's slot is given back just after it stops.
    while app.state.plan_slots.available_permits() < 4 {
        assert!(Instant::now() < deadline, "the slot was not freed");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let after = app.get("/metrics").await.text();
    assert_eq!(value(&after, "coax_plans_running"), 0.0, "{after}");
    assert_eq!(value(&after, "coax_plans_queued"), 0.0, "{after}");
}
