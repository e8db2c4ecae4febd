//! `Client::list_sessions`, `Client::sessions` and `Client::events` against the real
//! server (in-process, on a loopback port): pages chained by their cursor, the
//! events in order with `end` last, a resume with the last id after the client
//! dropped the stream, and an automatic reconnect after a proxy cut the connection
//! in the middle of an event: no event lost, none delivered twice.

use std::sync::{Arc, Mutex};

use coax::server::EmbeddedServer;
use coax_client::wire::{
    EndReason, Observation, SessionConfig, TrafficState, VehicleRole, VehicleState,
};
use coax_client::{Client, Event, EventData, EventStream};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

fn config() -> SessionConfig {
    serde_json::from_str(
        r#"{"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]}"#,
    )
    .unwrap()
}

fn vehicle(id: &str, role: VehicleRole, x: f64) -> VehicleState {
    serde_json::from_value(
        serde_json::json!({"id": id, "role": role, "lane": 0, "x": x, "v": 20.0}),
    )
    .unwrap()
}

fn observation(step: u64) -> Observation {
    let x = 2.0 * step as f64;
    Observation {
        step,
        state: TrafficState {
            vehicles: vec![
                vehicle("robot", VehicleRole::Robot, x + 105.0),
                vehicle("human", VehicleRole::Human, x),
            ],
        },
        robot_action: 0.0,
        human_action: 0.3,
    }
}

/// (event id, observation step) of each observation event.
fn steps(events: &[Event]) -> Vec<(u64, u64)> {
    events
        .iter()
        .filter_map(|e| match &e.data {
            EventData::Observation(o) => Some((e.id.unwrap(), o.step)),
            _ => None,
        })
        .collect()
}

/// Runs `test` against a fresh server, on the server's runtime (the embedded server
/// starts its own, so a test cannot start it from inside another).
fn with_server<F: std::future::Future<Output = ()>>(test: impl FnOnce(String) -> F) {
    let server = EmbeddedServer::start().unwrap();
    server.runtime().block_on(test(server.url()));
}

async fn take(stream: &mut EventStream, n: usize) -> Vec<Event> {
    let mut events = Vec::new();
    for _ in 0..n {
        let next = tokio::time::timeout(std::time::Duration::from_secs(10), stream.next());
        events.push(
            next.await
                .expect("an event within 10 s")
                .expect("not ended")
                .unwrap(),
        );
    }
    events
}

async fn rest(stream: &mut EventStream) -> Vec<Event> {
    let mut events = Vec::new();
    while let Some(event) = stream.next().await {
        events.push(event.unwrap());
    }
    events
}

#[test]
fn sessions_are_listed_page_by_page_newest_first_with_their_steps() {
    with_server(|url| async move {
        let client = Client::new(url.clone());
        let mut made = Vec::new();
        for _ in 0..5 {
            made.push(client.create_session(&config()).await.unwrap().id);
        }
        for step in 0..3 {
            client.observe(&made[2], &observation(step)).await.unwrap();
        }
        let first = client.list_sessions(Some(2), None).await.unwrap();
        assert_eq!(first.sessions.len(), 2);
        let cursor = first.next_cursor.expect("a second page");
        let second = client.list_sessions(Some(2), Some(&cursor)).await.unwrap();
        assert_eq!(second.sessions.len(), 2);
        let all = client.sessions(Some(2)).collect().await.unwrap();
        let ids: Vec<&str> = all.iter().map(|s| s.id.as_str()).collect();
        let mut sorted = made.clone();
        sorted.sort();
        let mut listed: Vec<String> = ids.iter().map(|s| s.to_string()).collect();
        listed.sort();
        assert_eq!(listed, sorted, "every session once");
        assert!(
            all.windows(2).all(|w| w[0].created >= w[1].created),
            "newest first"
        );
        assert_eq!(
            ids[..4],
            [&first.sessions[..], &second.sessions[..]]
                .concat()
                .iter()
                .map(|s| s.id.as_str())
                .collect::<Vec<_>>()[..]
        );
        let observed = all.iter().find(|s| s.id == made[2]).unwrap();
        assert_eq!((observed.steps, observed.last_step), (3, Some(2)));
        let bad = client.list_sessions(Some(0), None).await.unwrap_err();
        assert_eq!(bad.status().map(|s| s.as_u16()), Some(422));
    });
}

#[test]
fn the_stream_has_every_event_in_order_and_a_dropped_one_resumes_from_its_last_id() {
    with_server(|url| async move {
        let client = Client::new(url.clone());
        let id = client.create_session(&config()).await.unwrap().id;
        let mut stream = client.events(&id, None).await.unwrap();
        let answer = client.observe(&id, &observation(0)).await.unwrap();
        client
            .observe_batch(&id, vec![observation(1), observation(2)])
            .await
            .unwrap();
        let got = take(&mut stream, 2).await;
        assert_eq!(steps(&got), [(1, 0), (2, 1)]);
        let EventData::Observation(first) = &got[0].data else {
            unreachable!()
        };
        assert_eq!(first.belief, answer.belief);
        let last = stream.last_event_id();
        drop(stream);
        for step in 3..5 {
            client.observe(&id, &observation(step)).await.unwrap();
        }
        let mut resumed = client.events(&id, last).await.unwrap();
        let again = take(&mut resumed, 3).await;
        assert_eq!(steps(&again), [(3, 2), (4, 3), (5, 4)]);
        client.delete_session(&id).await.unwrap();
        let end = rest(&mut resumed).await;
        assert_eq!(end.len(), 1);
        assert!(matches!(&end[0].data, EventData::End(e) if e.reason == EndReason::Deleted));
        assert_eq!(resumed.last_event_id(), Some(6));
        assert_eq!(resumed.reconnects(), 0);
        let gone = client.events(&id, None).await.unwrap_err();
        assert_eq!(gone.status().map(|s| s.as_u16()), Some(404));
    });
}

/// A TCP proxy to `upstream` that cuts its first connection in the middle of the
/// third event it carries (ten bytes after the third `data:`), as a dropped network
/// would, and records each request's `last-event-id`.
async fn cutting_proxy(upstream: String) -> (String, Arc<Mutex<Vec<Option<String>>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let seen = Arc::new(Mutex::new(Vec::new()));
    let record = seen.clone();
    tokio::spawn(async move {
        let mut first = true;
        loop {
            let (mut client, _) = listener.accept().await.unwrap();
            let mut server = TcpStream::connect(&upstream).await.unwrap();
            let mut head = vec![0; 8192];
            let n = client.read(&mut head).await.unwrap();
            let text = String::from_utf8_lossy(&head[..n]).to_ascii_lowercase();
            let last = text.lines().find_map(|l| {
                l.strip_prefix("last-event-id:")
                    .map(|v| v.trim().to_string())
            });
            record.lock().unwrap().push(last);
            server.write_all(&head[..n]).await.unwrap();
            let cut = std::mem::take(&mut first);
            tokio::spawn(async move {
                let (mut from_client, mut to_client) = client.split();
                let (mut from_server, mut to_server) = server.split();
                let up = tokio::io::copy(&mut from_client, &mut to_server);
                let down = async {
                    let mut carried = Vec::new();
                    let mut buf = vec![0; 4096];
                    loop {
                        let n = from_server.read(&mut buf).await.unwrap_or(0);
                        if n == 0 {
                            return;
                        }
                        carried.extend_from_slice(&buf[..n]);
                        let third = carried
                            .windows(5)
                            .enumerate()
                            .filter(|(_, w)| w == b"data:")
                            .nth(2)
                            .map(|(at, _)| at + 10);
                        if let (true, Some(at)) = (cut, third.filter(|&at| at <= carried.len())) {
                            let start = carried.len() - n;
                            let _ = to_client.write_all(&carried[start..at]).await;
                            return;
                        }
                        if to_client.write_all(&buf[..n]).await.is_err() {
                            return;
                        }
                    }
                };
                tokio::select! { _ = up => {}, () = down => {} }
            });
        }
    });
    (url, seen)
}

#[test]
fn a_stream_cut_mid_event_reconnects_and_misses_or_repeats_nothing() {
    with_server(|url| async move {
        let client = Client::new(url.clone());
        let (proxy, seen) = cutting_proxy(url.trim_start_matches("http://").to_string()).await;
        let follower = Client::new(proxy);
        let id = client.create_session(&config()).await.unwrap().id;
        let mut stream = follower.events(&id, None).await.unwrap();
        for step in 0..6 {
            client.observe(&id, &observation(step)).await.unwrap();
        }
        let got = take(&mut stream, 6).await;
        assert_eq!(steps(&got), (0..6).map(|k| (k + 1, k)).collect::<Vec<_>>());
        assert_eq!(stream.reconnects(), 1);
        assert_eq!(*seen.lock().unwrap(), [None, Some("2".to_string())]);
        client.delete_session(&id).await.unwrap();
        let end = rest(&mut stream).await;
        assert!(matches!(
            &end[..],
            [Event {
                data: EventData::End(_),
                ..
            }]
        ));
    });
}
