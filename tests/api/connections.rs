//! The real `coax` binary against connections that never finish their request: the
//! header-read timeout, the idle keep-alive timeout, the connection cap and the
//! open-files limit. Loopback only, bounded in count and time.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::end_to_end::{free_port, Server, COAX};

/// Starts `coax` on a free loopback port with `env` and waits for `/healthz`.
async fn start(env: &[(&str, &str)], shell_prefix: Option<&str>) -> (Server, String) {
    let port = free_port();
    let mut command = match shell_prefix {
        // `exec` keeps the pid, so that the test can read the server's limits.
        Some(prefix) => {
            let mut c = Command::new("sh");
            c.args(["-c", &format!("{prefix}; exec \"$0\""), COAX]);
            c
        }
        None => Command::new(COAX),
    };
    command
        .env("COAX_BIND", format!("127.0.0.1:{port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    for (k, v) in env {
        command.env(k, v);
    }
    let server = Server(command.spawn().expect("start coax"));
    let addr = format!("127.0.0.1:{port}");
    let deadline = Instant::now() + Duration::from_secs(20);
    while get_healthz(&addr, Duration::from_secs(1)).await.is_err() {
        assert!(Instant::now() < deadline, "coax did not come up");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    (server, addr)
}

/// `GET /healthz` on a new connection; its answer's status line.
async fn get_healthz(addr: &str, within: Duration) -> Result<String, String> {
    tokio::time::timeout(within, async {
        let mut s = TcpStream::connect(addr).await.map_err(|e| e.to_string())?;
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: coax\r\nConnection: close\r\n\r\n")
            .await
            .map_err(|e| e.to_string())?;
        let mut answer = Vec::new();
        s.read_to_end(&mut answer)
            .await
            .map_err(|e| e.to_string())?;
        let text = String::from_utf8_lossy(&answer);
        Ok(text.lines().next().unwrap_or_default().to_string())
    })
    .await
    .map_err(|_| "no answer in time".to_string())?
}

/// Whether the server closes `s` within `within` (a read gives 0 bytes or fails).
async fn closed_within(s: &mut TcpStream, within: Duration) -> bool {
    let mut buf = [0u8; 1024];
    loop {
        match tokio::time::timeout(within, s.read(&mut buf)).await {
            Err(_) => return false,
            Ok(Ok(0) | Err(_)) => return true,
            Ok(Ok(_)) => {}
        }
    }
}

/// `(soft, hard)` "Max open files" of process `pid`.
fn open_files_limit(pid: u32) -> (String, String) {
    let limits = std::fs::read_to_string(format!("/proc/{pid}/limits")).expect("limits");
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max open files"))
        .expect("a line for open files");
    let mut fields = line["Max open files".len()..].split_whitespace();
    (
        fields.next().expect("soft").to_string(),
        fields.next().expect("hard").to_string(),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_new_client_is_served_while_600_half_open_connections_are_held() {
    // The test itself holds 600 sockets.
    coax::server::raise_fd_limit();
    // As in the attack: a soft limit of 512 open files. The server raises it.
    let (server, addr) = start(
        &[
            ("COAX_HEADER_READ_TIMEOUT_SECS", "2"),
            ("COAX_IDLE_TIMEOUT_SECS", "4"),
        ],
        Some("ulimit -S -n 512"),
    )
    .await;
    let (soft, hard) = open_files_limit(server.0.id());
    assert_eq!(
        soft, hard,
        "the soft open-files limit is raised to the hard one"
    );

    let mut held = Vec::new();
    for _ in 0..600 {
        let mut s = TcpStream::connect(&addr).await.expect("connect");
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: co")
            .await
            .expect("half a head");
        held.push(s);
    }
    let started = Instant::now();
    let answer = get_healthz(&addr, Duration::from_secs(2)).await;
    assert_eq!(
        answer.as_deref(),
        Ok("HTTP/1.1 200 OK"),
        "a new client while 600 half-open connections are held"
    );
    println!("served in {:?} beside 600 half-open", started.elapsed());

    // Each is closed once the header-read timeout (2 s) has passed.
    let deadline = Duration::from_secs(6);
    for s in &mut held {
        assert!(
            closed_within(s, deadline).await,
            "a half-open connection outlived the header-read timeout"
        );
    }
    assert!(started.elapsed() < Duration::from_secs(8));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_keep_alive_connection_is_closed_after_the_idle_timeout_not_before() {
    let (_server, addr) = start(
        &[
            ("COAX_HEADER_READ_TIMEOUT_SECS", "1"),
            ("COAX_IDLE_TIMEOUT_SECS", "3"),
        ],
        None,
    )
    .await;
    let mut s = TcpStream::connect(&addr).await.expect("connect");
    let mut buf = vec![0u8; 4096];
    for _ in 0..2 {
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: coax\r\n\r\n")
            .await
            .expect("send");
        let n = s.read(&mut buf).await.expect("answer");
        assert!(buf[..n].starts_with(b"HTTP/1.1 200"));
        // Idle past the header-read timeout, within the idle one: still open.
        tokio::time::sleep(Duration::from_millis(1800)).await;
    }
    let idle = Instant::now();
    assert!(
        closed_within(&mut s, Duration::from_secs(5)).await,
        "the idle connection is closed"
    );
    let after = idle.elapsed() + Duration::from_millis(1800);
    assert!(
        after >= Duration::from_millis(2500) && after < Duration::from_secs(6),
        "closed after {after:?} idle"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn past_the_connection_cap_new_connections_wait_until_one_closes() {
    let (_server, addr) = start(&[("COAX_MAX_CONNECTIONS", "8")], None).await;
    let mut held = Vec::new();
    for _ in 0..8 {
        let mut s = TcpStream::connect(&addr).await.expect("connect");
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: coax\r\n\r\n")
            .await
            .expect("send");
        let mut buf = vec![0u8; 4096];
        let n = s.read(&mut buf).await.expect("answer");
        assert!(buf[..n].starts_with(b"HTTP/1.1 200"));
        held.push(s);
    }
    let waiting = tokio::spawn({
        let addr = addr.clone();
        async move { get_healthz(&addr, Duration::from_secs(5)).await }
    });
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert!(!waiting.is_finished(), "a ninth connection is not served");
    drop(held.pop());
    let answer = waiting.await.expect("task");
    assert_eq!(answer.as_deref(), Ok("HTTP/1.1 200 OK"));
}
