//! `GET /v1/sessions/{id}/events`: the events against the answers of the requests
//! that made them, a reader that falls behind, `Last-Event-ID`, the stream limits
//! and the memory bound, expiry and shutdown.

use std::time::Duration;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use tower::ServiceExt;

use crate::helpers::{config, keys_file, observation, settings, TestApp};
use crate::plan::probe;

/// One parsed Server-Sent Event.
#[derive(Debug, Clone, PartialEq)]
pub struct Sse {
    pub id: Option<u64>,
    pub event: String,
    pub data: Value,
}

/// An open event stream, read frame by frame.
pub struct Stream {
    body: Body,
    buffer: String,
    pub finished: bool,
}

impl Stream {
    /// The next event (comments skipped); `None` when the stream ended, panics
    /// after `wait` without one.
    pub async fn next_within(&mut self, wait: Duration) -> Option<Sse> {
        tokio::time::timeout(wait, self.next())
            .await
            .unwrap_or_else(|_| panic!("no event within {wait:?}; have {:?}", self.buffer))
    }

    pub async fn next(&mut self) -> Option<Sse> {
        loop {
            if let Some(end) = self.buffer.find("\n\n") {
                let block: String = self.buffer.drain(..end + 2).collect();
                if let Some(event) = parse(&block) {
                    return Some(event);
                }
                continue;
            }
            match self.body.frame().await {
                Some(Ok(frame)) => {
                    if let Ok(data) = frame.into_data() {
                        self.buffer
                            .push_str(std::str::from_utf8(&data).expect("utf-8"));
                    }
                }
                Some(Err(e)) => panic!("stream error: {e}"),
                None => {
                    self.finished = true;
                    return None;
                }
            }
        }
    }

    /// The next `n` events, within `wait` each.
    pub async fn take(&mut self, n: usize) -> Vec<Sse> {
        let mut out = Vec::new();
        for _ in 0..n {
            out.push(
                self.next_within(Duration::from_secs(5))
                    .await
                    .expect("an event"),
            );
        }
        out
    }
}

fn parse(block: &str) -> Option<Sse> {
    let (mut id, mut event, mut data) = (None, None, String::new());
    for line in block.lines() {
        if let Some(v) = line.strip_prefix("id:") {
            id = Some(v.trim().parse().expect("numeric id"));
        } else if let Some(v) = line.strip_prefix("event:") {
            event = Some(v.trim().to_string());
        } else if let Some(v) = line.strip_prefix("data:") {
            data.push_str(v.strip_prefix(' ').unwrap_or(v));
        }
    }
    Some(Sse {
        id,
        event: event?,
        data: serde_json::from_str(&data).expect("JSON data"),
    })
}

/// Opens the stream of `id` with `headers`; answers other than 200 come back as
/// the status and body.
pub async fn open(
    app: &TestApp,
    id: &str,
    headers: &[(&str, &str)],
) -> Result<Stream, (StatusCode, Value)> {
    let mut req = Request::builder()
        .method(Method::GET)
        .uri(format!("/v1/sessions/{id}/events"));
    for (name, value) in headers {
        req = req.header(*name, *value);
    }
    let response = app
        .router
        .clone()
        .oneshot(req.body(Body::empty()).expect("request"))
        .await
        .expect("infallible");
    let status = response.status();
    if status != StatusCode::OK {
        let body = response
            .into_body()
            .collect()
            .await
            .expect("body")
            .to_bytes();
        return Err((status, serde_json::from_slice(&body).expect("problem")));
    }
    let h = response.headers();
    assert_eq!(h["content-type"], "text/event-stream");
    assert_eq!(h["x-accel-buffering"], "no");
    assert_eq!(h["cache-control"], "no-cache");
    Ok(Stream {
        body: response.into_body(),
        buffer: String::new(),
        finished: false,
    })
}

async fn stream(app: &TestApp, id: &str) -> Stream {
    open(app, id, &[]).await.expect("a stream")
}

/// `state` with each vehicle's default length filled in, as the server echoes it.
fn with_lengths(state: &Value) -> Value {
    let mut state = state.clone();
    for v in state["vehicles"].as_array_mut().expect("vehicles") {
        v.as_object_mut()
            .expect("vehicle")
            .entry("length")
            .or_insert(json!(5.0));
    }
    state
}

fn batch(steps: std::ops::RangeInclusive<u64>) -> Value {
    json!({"observations": steps.map(|s| observation(s, s)).collect::<Vec<_>>()})
}

#[tokio::test]
async fn events_follow_the_answers_of_the_observations_and_plans_in_order() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    // Before the stream: not sent (nothing historical without Last-Event-ID).
    assert_eq!(
        app.observe(&id, &observation(1, 1)).await.status,
        StatusCode::OK
    );
    let mut s = stream(&app, &id).await;

    let single = app.observe(&id, &observation(2, 2)).await.json();
    let batched = app.observe(&id, &batch(3..=4)).await.json();
    // Refused (stale) and replayed (applied 0) requests publish nothing.
    assert_eq!(
        app.observe(&id, &observation(3, 3)).await.status,
        StatusCode::CONFLICT
    );
    assert_eq!(app.observe(&id, &batch(3..=4)).await.json()["applied"], 0);
    let plan_request = probe("dp");
    let plan = app
        .post(&format!("/v1/sessions/{id}/plan"), &plan_request)
        .await
        .json();
    let r = app
        .request(
            Method::DELETE,
            &format!("/v1/sessions/{id}"),
            None,
            Body::empty(),
        )
        .await;
    assert_eq!(r.status, StatusCode::NO_CONTENT);

    let events = s.take(5).await;
    let ids: Vec<_> = events.iter().map(|e| e.id).collect();
    assert_eq!(ids, [Some(1), Some(2), Some(3), Some(4), Some(5)]);
    let kinds: Vec<_> = events.iter().map(|e| e.event.as_str()).collect();
    assert_eq!(
        kinds,
        ["observation", "observation", "observation", "plan", "end"]
    );

    let sent = observation(2, 2);
    let first = &events[0].data;
    assert_eq!(first["step"], 2);
    assert_eq!(first["state"], with_lengths(&sent["state"]));
    assert_eq!(first["robot_action"], sent["robot_action"]);
    assert_eq!(first["human_action"], sent["human_action"]);
    for key in ["belief", "estimate", "entropy", "jsd_step"] {
        assert_eq!(first[key], single[key], "{key}");
    }
    // The batch: one event per observation, the last one's belief the answer's.
    assert_eq!(events[1].data["step"], 3);
    assert_eq!(
        events[1].data["state"],
        with_lengths(&observation(3, 3)["state"])
    );
    assert_eq!(events[2].data["step"], 4);
    for key in ["belief", "estimate", "entropy", "jsd_step"] {
        assert_eq!(events[2].data[key], batched[key], "{key}");
    }
    // The batch's first event is what observing step 3 alone gives.
    let other = app.create_session(&config()).await;
    for (step, k) in [(1, 1), (2, 2), (3, 3)] {
        app.observe(&other, &observation(step, k)).await;
    }
    let alone = app.session(&other).await;
    assert_eq!(events[1].data["belief"], alone["belief"]);
    assert_ne!(events[1].data["belief"], events[2].data["belief"]);

    let p = &events[3].data;
    assert_eq!(p["mode"], "probe");
    assert_eq!(p["state"], with_lengths(&plan_request["state"]));
    for key in [
        "actions",
        "action",
        "value",
        "info_gain",
        "safety_cost",
        "predicted",
    ] {
        assert_eq!(p[key], plan[key], "{key}");
    }
    assert_eq!(p["stats"]["solver"], "dp");
    assert_eq!(events[4].data, json!({"reason": "deleted"}));
    assert_eq!(
        s.next_within(Duration::from_secs(5)).await,
        None,
        "closes after end"
    );
    assert_eq!(app.state.events.channels(), 0, "an ended channel is freed");
}

#[tokio::test]
async fn a_reader_that_falls_behind_gets_lagged_and_never_slows_observations() {
    let mut s = settings();
    s.streams.event_buffer = 4;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let mut stream = stream(&app, &id).await;
    // Not read while 10 observations are answered.
    for step in 1..=10 {
        let r = tokio::time::timeout(
            Duration::from_secs(5),
            app.observe(&id, &observation(step, step)),
        )
        .await
        .expect("an observation does not wait for the reader");
        assert_eq!(r.status, StatusCode::OK);
    }
    let events = stream.take(5).await;
    assert_eq!(events[0].event, "lagged");
    assert_eq!(events[0].id, None);
    assert_eq!(events[0].data, json!({"skipped": 6}));
    let steps: Vec<_> = events[1..].iter().map(|e| e.data["step"].clone()).collect();
    assert_eq!(steps, [7, 8, 9, 10]);
    assert_eq!(events[4].id, Some(10));
}

#[tokio::test]
async fn last_event_id_resumes_after_that_event_within_the_buffer() {
    let mut s = settings();
    s.streams.event_buffer = 4;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let mut first = stream(&app, &id).await;
    for step in 1..=3 {
        app.observe(&id, &observation(step, step)).await;
    }
    assert_eq!(first.take(3).await[2].id, Some(3));
    drop(first);
    app.observe(&id, &observation(4, 4)).await;

    let mut resumed = open(&app, &id, &[("last-event-id", "2")])
        .await
        .expect("stream");
    let events = resumed.take(2).await;
    assert_eq!(
        events.iter().map(|e| e.id).collect::<Vec<_>>(),
        [Some(3), Some(4)]
    );
    app.observe(&id, &observation(5, 5)).await;
    assert_eq!(resumed.take(1).await[0].data["step"], 5);

    // Events 1 (and 0, never numbered) are no longer kept: `lagged`, then the rest.
    let mut late = open(&app, &id, &[("last-event-id", "0")])
        .await
        .expect("stream");
    let events = late.take(5).await;
    assert_eq!(events[0].event, "lagged");
    assert_eq!(events[0].data["skipped"], 1);
    assert_eq!(
        events[1..].iter().map(|e| e.id).collect::<Vec<_>>(),
        [Some(2), Some(3), Some(4), Some(5)]
    );
    // Ahead of anything this server numbered: how many were missed is not known.
    let mut ahead = open(&app, &id, &[("last-event-id", "99")])
        .await
        .expect("stream");
    assert_eq!(ahead.take(1).await[0].data, json!({"skipped": 0}));
    app.observe(&id, &observation(6, 6)).await;
    assert_eq!(ahead.take(1).await[0].id, Some(6));

    for bad in ["x", "-1", "1.5"] {
        let (status, problem) = open(&app, &id, &[("last-event-id", bad)])
            .await
            .err()
            .expect("refused");
        assert_eq!(status, StatusCode::BAD_REQUEST, "{bad}");
        assert_eq!(
            problem["errors"][0]["field"], "header:last-event-id",
            "{bad}"
        );
    }
}

#[tokio::test]
async fn the_stream_needs_the_key_of_the_owning_tenant() {
    let mut s = settings();
    s.access.api_keys_file = Some(keys_file("a:key-a-0123456789\nb:key-b-0123456789\n"));
    let app = TestApp::with(s, Duration::from_secs(3600));
    let r = app
        .request_as(
            "key-a-0123456789",
            Method::POST,
            "/v1/sessions",
            Some(&config()),
        )
        .await;
    let id = r.json()["id"].as_str().expect("id").to_string();
    let (status, _) = open(&app, &id, &[]).await.err().expect("no key");
    assert_eq!(status, StatusCode::UNAUTHORIZED);
    let (status, problem) = open(&app, &id, &[("authorization", "Bearer key-b-0123456789")])
        .await
        .err()
        .expect("another tenant");
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(problem["type"], "urn:coax:problem:session-not-found");
    let mut own = open(&app, &id, &[("authorization", "Bearer key-a-0123456789")])
        .await
        .expect("the owner's stream");
    app.request_as(
        "key-a-0123456789",
        Method::POST,
        &format!("/v1/sessions/{id}/observations"),
        Some(&observation(1, 1)),
    )
    .await;
    assert_eq!(own.take(1).await[0].event, "observation");
    let (status, _) = open(&app, "7d444840-9dc0-41f2-a3b6-5ab5a8fbd9a9", &[])
        .await
        .err()
        .expect("unknown");
    assert_eq!(status, StatusCode::UNAUTHORIZED, "the key is checked first");
}

#[tokio::test]
async fn streams_are_bounded_per_tenant_and_in_all_and_so_is_their_memory() {
    let mut s = settings();
    s.streams.max_streams = 40;
    s.streams.max_streams_per_tenant = 30;
    s.streams.event_buffer_bytes = 8 * 1024;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let mut ids = Vec::new();
    let mut streams = Vec::new();
    for _ in 0..30 {
        let id = app.create_session(&config()).await;
        streams.push(stream(&app, &id).await);
        ids.push(id);
    }
    let spare = app.create_session(&config()).await;
    let (status, problem) = open(&app, &spare, &[]).await.err().expect("over the limit");
    assert_eq!(status, StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(problem["type"], "urn:coax:problem:stream-limit");
    assert_eq!(app.state.events.streams(), 30);

    // Unread streams, 100 events each: each session keeps at most its byte bound.
    for id in &ids {
        let observations: Vec<Value> = (1..=100).map(|s| observation(s, s % 7)).collect();
        let r = app
            .observe(id, &json!({"observations": observations}))
            .await;
        assert_eq!(r.status, StatusCode::OK);
    }
    let first = streams[0].take(2).await;
    assert_eq!(first[0].event, "lagged", "the unread stream fell behind");
    let event_bytes = first[1].data.to_string().len();
    assert!(event_bytes > 100, "{event_bytes}");
    let held = app.state.events.buffered_bytes();
    assert!(
        held <= 30 * 8 * 1024,
        "{held} bytes held by 30 rings of 8 KiB"
    );
    assert!(
        held >= 30 * (8 * 1024 - event_bytes),
        "{held}: the rings are full"
    );

    // A closed stream gives its place back; its channel stays for a resume.
    drop(streams);
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(app.state.events.streams(), 0);
    let mut again = stream(&app, &spare).await;
    assert_eq!(app.state.events.channels(), 31);
    // Channels without readers are dropped once there are `--max-streams` of them.
    let mut extra = Vec::new();
    for _ in 0..12 {
        let id = app.create_session(&config()).await;
        extra.push(stream(&app, &id).await);
    }
    assert!(
        app.state.events.channels() <= 40,
        "{}",
        app.state.events.channels()
    );
    app.observe(&spare, &observation(1, 1)).await;
    assert_eq!(again.take(1).await[0].id, Some(1));
}

#[tokio::test]
async fn event_numbers_survive_the_eviction_of_a_channel_and_a_resume_says_lagged() {
    let mut s = settings();
    s.streams.max_streams = 2;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let watched = app.create_session(&config()).await;
    let mut first = stream(&app, &watched).await;
    app.observe(&watched, &batch(1..=4)).await;
    let ids: Vec<_> = first.take(4).await.iter().map(|e| e.id).collect();
    assert_eq!(ids, [Some(1), Some(2), Some(3), Some(4)]);
    drop(first);

    // Two other sessions' streams: the idle channel of `watched` is evicted.
    let (b, c) = (
        app.create_session(&config()).await,
        app.create_session(&config()).await,
    );
    let other = stream(&app, &b).await;
    let third = stream(&app, &c).await;
    assert!(app.state.events.channels() <= 2);
    // Steps 5-9 while nobody watches.
    app.observe(&watched, &batch(5..=9)).await;
    drop(third);
    tokio::time::sleep(Duration::from_millis(50)).await;

    // A new reader: the numbering goes on from 10 (it once restarted at 1).
    let mut again = stream(&app, &watched).await;
    app.observe(&watched, &batch(10..=14)).await;
    let events = again.take(5).await;
    let seen: Vec<_> = events
        .iter()
        .map(|e| (e.id, e.data["step"].clone()))
        .collect();
    let want: Vec<_> = (10..=14).map(|k| (Some(k), json!(k))).collect();
    assert_eq!(seen, want);
    drop(other);
    tokio::time::sleep(Duration::from_millis(50)).await;

    // A resume from event 4: the five events of steps 5-9 are gone, and it says so.
    let mut resumed = open(&app, &watched, &[("last-event-id", "4")])
        .await
        .expect("stream");
    let events = resumed.take(6).await;
    assert_eq!(
        (events[0].event.as_str(), &events[0].data),
        ("lagged", &json!({"skipped": 5}))
    );
    let seen: Vec<_> = events[1..]
        .iter()
        .map(|e| (e.id, e.data["step"].clone()))
        .collect();
    assert_eq!(seen, want);
}

#[tokio::test]
async fn an_expired_session_ends_its_stream_which_does_not_renew_it() {
    let mut s = settings();
    s.session_ttl_secs = 1;
    let app = TestApp::with(s, Duration::from_secs(1));
    let id = app.create_session(&config()).await;
    let mut stream = stream(&app, &id).await;
    let end = stream
        .next_within(Duration::from_secs(4))
        .await
        .expect("end");
    assert_eq!(
        (end.event.as_str(), end.data),
        ("end", json!({"reason": "expired"}))
    );
    assert_eq!(stream.next_within(Duration::from_secs(1)).await, None);
    assert_eq!(
        app.get(&format!("/v1/sessions/{id}")).await.status,
        StatusCode::NOT_FOUND
    );
}

#[tokio::test]
async fn streams_close_when_the_server_stops() {
    let app = TestApp::new();
    let id = app.create_session(&config()).await;
    let mut stream = stream(&app, &id).await;
    app.state.stopping.send_replace(true);
    assert_eq!(stream.next_within(Duration::from_secs(2)).await, None);
}

/// When each of 4 observation events, sent 60 ms apart, is read (from the first
/// observation's answer), with `--event-coalesce-ms` = `coalesce_ms`.
async fn arrivals(coalesce_ms: u64) -> Vec<Duration> {
    let mut s = settings();
    s.streams.event_coalesce_ms = coalesce_ms;
    let app = TestApp::with(s, Duration::from_secs(3600));
    let id = app.create_session(&config()).await;
    let mut stream = stream(&app, &id).await;
    let reader = tokio::spawn(async move {
        let mut at = Vec::new();
        for _ in 0..4 {
            let event = stream.next_within(Duration::from_secs(5)).await;
            at.push((
                tokio::time::Instant::now(),
                event.expect("an event").data["step"].clone(),
            ));
        }
        at
    });
    let mut start = None;
    for step in 1..=4 {
        let r = app.observe(&id, &observation(step, step)).await;
        assert_eq!(r.status, StatusCode::OK);
        start.get_or_insert_with(tokio::time::Instant::now);
        tokio::time::sleep(Duration::from_millis(60)).await;
    }
    let at = reader.await.expect("the reader");
    let steps: Vec<_> = at.iter().map(|(_, step)| step.clone()).collect();
    assert_eq!(steps, [1, 2, 3, 4]);
    let start = start.expect("observed");
    at.iter()
        .map(|(t, _)| t.saturating_duration_since(start))
        .collect()
}

#[tokio::test]
async fn a_stream_is_written_once_per_coalescing_window() {
    // 300 ms: the first event goes out at once; the next three (60–180 ms) come
    // within 300 ms of that write, so they wait for the window's end, together.
    let at = arrivals(300).await;
    assert!(
        at[0] < Duration::from_millis(200),
        "the first at once: {at:?}"
    );
    assert!(
        at[1] >= Duration::from_millis(200),
        "held for the window: {at:?}"
    );
    assert!(
        at[3] - at[1] < Duration::from_millis(90),
        "together: {at:?}"
    );
    assert!(at[3] < Duration::from_millis(300 + 1000), "{at:?}");
    // 0: each event as it comes, so they arrive as spread as the observations.
    let at = arrivals(0).await;
    assert!(at[3] - at[0] >= Duration::from_millis(150), "{at:?}");
    assert!(at[0] < Duration::from_millis(1000), "{at:?}");
}

/// The server's resident memory, KiB.
fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("status");
    let line = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .expect("VmRSS");
    line.split_whitespace()
        .nth(1)
        .expect("kB")
        .parse()
        .expect("number")
}

/// Bytes in the kernel's send queue of each socket of `port` to one of `peers`.
fn send_queues(port: u16, peers: &std::collections::HashSet<u16>) -> Vec<u64> {
    let table = std::fs::read_to_string("/proc/net/tcp").expect("/proc/net/tcp");
    let port_of = |address: &str| u16::from_str_radix(address.rsplit(':').next()?, 16).ok();
    table
        .lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split_whitespace().collect();
            let (local, remote) = (port_of(f.get(1)?)?, port_of(f.get(2)?)?);
            (local == port && peers.contains(&remote)).then(|| {
                u64::from_str_radix(f[4].split(':').next().unwrap_or("0"), 16).unwrap_or(0)
            })
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stream_whose_reader_stops_reading_holds_one_event_and_is_closed_when_stalled() {
    use crate::end_to_end::{free_port, Server, COAX};
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    let port = free_port();
    // The variable, not the flag: a server without the setting still starts.
    let server = Server(
        std::process::Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env("COAX_EVENT_STALL_SECS", "3")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start coax"),
    );
    let pid = server.0.id();
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    crate::end_to_end::wait_up(&client, &base).await;
    let id =
        crate::end_to_end::create_session(&client, &base, &crate::shutdown::large_config()).await;
    // Streams whose readers never read (plain sockets, default buffers).
    let n = 40;
    let mut streams = Vec::new();
    for _ in 0..n {
        let mut s = tokio::net::TcpStream::connect(("127.0.0.1", port))
            .await
            .expect("connect");
        s.write_all(
            format!("GET /v1/sessions/{id}/events HTTP/1.1\r\nHost: coax\r\n\r\n").as_bytes(),
        )
        .await
        .expect("send");
        streams.push(s);
    }
    let peers: std::collections::HashSet<u16> = streams
        .iter()
        .map(|s| s.local_addr().expect("address").port())
        .collect();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let before = rss_kib(pid);
    // 100 events of ~76 KB: 7.6 MB for each stream.
    for steps in [1..=50, 51..=100] {
        let batch: Vec<Value> = steps.map(|k| observation(k, k % 5)).collect();
        let r = client
            .post(format!("{base}/v1/sessions/{id}/observations"))
            .json(&json!({ "observations": batch }))
            .send()
            .await
            .expect("observe");
        assert_eq!(r.status(), reqwest::StatusCode::OK);
    }
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let grown = rss_kib(pid).saturating_sub(before);
    let queues = send_queues(port, &peers);
    println!("RSS +{} KiB per stream; send queues {queues:?}", grown / n);
    assert_eq!(queues.len(), n as usize, "every stream is open");
    let deepest = queues.iter().max().copied().unwrap_or(0);
    // 64 KiB of send buffer, and one segment past it (up to 64 KiB on loopback).
    assert!(
        deepest <= 256 * 1024,
        "{deepest} bytes queued in the kernel for one stream"
    );
    // RSS is printed, not asserted: most of it is the allocator keeping the
    // observations' own memory, the same with or without the bound (docs/security.md).

    // Nothing read for the stall timeout (3 s): the streams are closed, so a reader
    // that comes back drains what was sent and then finds the end. The wait leaves
    // the server 5 s past the timeout, for a loaded machine (a fresh-clone run beside
    // a release build missed a 2 s margin).
    tokio::time::sleep(Duration::from_secs(8)).await;
    let mut buf = vec![0; 1 << 16];
    for mut s in streams {
        let drained = tokio::time::timeout(Duration::from_secs(5), async {
            loop {
                match s.read(&mut buf).await {
                    Ok(0) | Err(_) => return,
                    Ok(_) => {}
                }
            }
        })
        .await;
        assert!(drained.is_ok(), "a stalled stream is still open");
    }
}
