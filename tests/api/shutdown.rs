//! `Application` on a real port (port 0): graceful shutdown.

use std::time::Duration;

use coax::server::Application;
use serde_json::{json, Value};

use crate::end_to_end::{free_port, Server, COAX};
use crate::helpers::{observation, settings};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_finishes_the_requests_in_flight() {
    let mut s = settings();
    s.bind = "127.0.0.1:0".parse().expect("address");
    let app = Application::build(&s).await.expect("bind");
    let base = format!("http://127.0.0.1:{}", app.port().expect("port"));
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(app.run_until(async {
        let _ = stopped.await;
    }));

    let client = reqwest::Client::new();
    // A batch heavy enough to still be running when shutdown begins.
    let config = json!({"parameters": [
        {"name": "desired_velocity", "min": 10, "max": 30, "count": 40},
        {"name": "time_gap", "min": 0.5, "max": 3, "count": 25}
    ]});
    let created: Value = client
        .post(format!("{base}/v1/sessions"))
        .json(&config)
        .send()
        .await
        .expect("create")
        .json()
        .await
        .expect("json");
    let id = created["id"].as_str().expect("id").to_string();
    let batch: Vec<Value> = (1..=400).map(|k| observation(k, k % 5)).collect();
    let request = client
        .post(format!("{base}/v1/sessions/{id}/observations"))
        .json(&json!({ "observations": batch }))
        .send();
    let in_flight = tokio::spawn(request);
    tokio::time::sleep(Duration::from_millis(200)).await;
    stop.send(()).expect("server is running");

    let response = in_flight.await.expect("task").expect("answered");
    assert_eq!(response.status(), reqwest::StatusCode::OK);
    let answer: Value = response.json().await.expect("json");
    assert_eq!(answer["applied"], 400);
    tokio::time::timeout(Duration::from_secs(10), server)
        .await
        .expect("shut down")
        .expect("task")
        .expect("served");
    assert!(
        client.get(format!("{base}/healthz")).send().await.is_err(),
        "the port is closed after shutdown"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_closes_idle_keep_alive_connections_at_once() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    let mut s = settings();
    s.bind = "127.0.0.1:0".parse().expect("address");
    let app = Application::build(&s).await.expect("bind");
    let addr = app.local_addr().expect("address");
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(app.run_until(async {
        let _ = stopped.await;
    }));

    // One request, then the connection stays open and idle, as a robot's would.
    let mut idle = tokio::net::TcpStream::connect(addr).await.expect("connect");
    idle.write_all(b"GET /healthz HTTP/1.1\r\nHost: coax\r\n\r\n")
        .await
        .expect("send");
    let mut buf = vec![0; 4096];
    let n = idle.read(&mut buf).await.expect("answer");
    assert!(
        buf[..n].starts_with(b"HTTP/1.1 200"),
        "{:?}",
        String::from_utf8_lossy(&buf[..n])
    );

    let started = std::time::Instant::now();
    stop.send(()).expect("server is running");
    tokio::time::timeout(Duration::from_secs(5), server)
        .await
        .expect("an idle connection does not hold shutdown")
        .expect("task")
        .expect("served");
    assert!(started.elapsed() < Duration::from_secs(5));
    let closed = tokio::time::timeout(Duration::from_secs(5), idle.read(&mut buf))
        .await
        .expect("the server closes the idle connection");
    assert!(matches!(closed, Ok(0) | Err(_)), "{closed:?}");
}

/// Streams opened with a tiny receive buffer that are never read: the server's
/// writes to them block, so their responses can never finish.
pub(crate) async fn stalled_streams(
    addr: std::net::SocketAddr,
    id: &str,
    n: usize,
) -> Vec<tokio::net::TcpStream> {
    use tokio::io::AsyncWriteExt;
    let mut streams = Vec::with_capacity(n);
    for _ in 0..n {
        let socket = tokio::net::TcpSocket::new_v4().expect("socket");
        socket.set_recv_buffer_size(4096).expect("SO_RCVBUF");
        let mut stream = socket.connect(addr).await.expect("connect");
        stream
            .write_all(
                format!("GET /v1/sessions/{id}/events HTTP/1.1\r\nHost: coax\r\n\r\n").as_bytes(),
            )
            .await
            .expect("send");
        streams.push(stream);
    }
    streams
}

/// A session of |Φ| = 64 × 64, whose events are ~76 KB each.
pub(crate) fn large_config() -> Value {
    json!({"parameters": [
        {"name": "desired_velocity", "min": 10, "max": 30, "count": 64},
        {"name": "time_gap", "min": 0.5, "max": 3, "count": 64}
    ]})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_ends_the_server_within_the_shutdown_timeout_while_streams_are_stalled() {
    let port = free_port();
    // The variable, not the flag: a server without the setting still starts.
    let mut server = Server(
        std::process::Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env("COAX_SHUTDOWN_TIMEOUT_SECS", "2")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start coax"),
    );
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    crate::end_to_end::wait_up(&client, &base).await;
    let id = crate::end_to_end::create_session(&client, &base, &large_config()).await;
    let addr = format!("127.0.0.1:{port}").parse().expect("address");
    let streams = stalled_streams(addr, &id, 20).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    // ~11 MB of events for each stream, more than its socket takes even with the
    // kernel's send buffer grown to its 4 MiB.
    for steps in [1..=50, 51..=100, 101..=150] {
        let batch: Vec<Value> = steps.map(|k| observation(k, k % 5)).collect();
        let r = client
            .post(format!("{base}/v1/sessions/{id}/observations"))
            .json(&json!({ "observations": batch }))
            .send()
            .await
            .expect("observe");
        assert_eq!(r.status(), reqwest::StatusCode::OK);
    }
    tokio::time::sleep(Duration::from_millis(500)).await;

    let status = std::process::Command::new("kill")
        .args(["-TERM", &server.0.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let sent = std::time::Instant::now();
    let exited = loop {
        if let Some(status) = server.0.try_wait().expect("wait") {
            break status;
        }
        assert!(
            sent.elapsed() < Duration::from_secs(4),
            "coax still runs 4 s after SIGTERM, with a shutdown timeout of 2 s"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    println!("exited {:?} after SIGTERM", sent.elapsed());
    assert!(exited.success(), "{exited}");
    assert!(
        sent.elapsed() >= Duration::from_millis(1900),
        "the streams had their 2 s"
    );
    drop(streams);
}
