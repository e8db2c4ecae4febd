//! The binary's log: on stderr, per-request lines at INFO with method, route
//! template, status, latency and request id; no ANSI colour when not a terminal.

use std::io::Read;
use std::process::{Command, Stdio};

use serde_json::Value;

use crate::end_to_end::{free_port, wait_up, Server, COAX};
use crate::helpers::{config, keys_file};

/// Starts the binary with `format`, sends a create and a 404 with request ids,
/// stops it and returns its stderr (stdout must stay empty).
async fn stderr_of(format: &str) -> String {
    stderr_at(format, "info").await
}

/// Starts the binary with `args` (stdout and stderr piped) and waits until it
/// answers; its base URL.
async fn start(args: &[&str]) -> (Server, String) {
    let port = free_port();
    let server = Server(
        Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env_remove("RUST_LOG")
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start coax"),
    );
    let base = format!("http://127.0.0.1:{port}");
    wait_up(&reqwest::Client::new(), &base).await;
    (server, base)
}

/// Stops `server` with SIGTERM; its stderr (stdout must stay empty).
fn stop(mut server: Server) -> String {
    let _ = Command::new("kill")
        .args(["-TERM", &server.0.id().to_string()])
        .status();
    let _ = server.0.wait();
    let mut out = String::new();
    let mut err = String::new();
    server
        .0
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    server
        .0
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(out, "", "logs go to stderr");
    err
}

/// [`stderr_of`] at `--log-level level`.
async fn stderr_at(format: &str, level: &str) -> String {
    let (server, base) = start(&["--log-format", format, "--log-level", level]).await;
    let client = reqwest::Client::new();
    let r = client
        .post(format!("{base}/v1/sessions"))
        .header("x-request-id", "log-test-create")
        .json(&config())
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.expect("json")["id"]
        .as_str()
        .unwrap()
        .to_string();
    let r = client
        .get(format!("{base}/v1/sessions/{id}/nothing"))
        .header("x-request-id", "log-test-missing")
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), 404);
    stop(server)
}

/// The binary's own log, at TRACE, of requests with a right, another tenant's and a
/// wrong key: read from its stderr, so that no other test's subscriber is involved.
#[tokio::test]
async fn the_key_and_the_authorization_header_are_never_logged() {
    const KEY_A: &str = "log-key-of-tenant-a-0123456789";
    const KEY_B: &str = "log-key-of-tenant-b-9876543210";
    let keys = keys_file(&format!("tenant-a:{KEY_A}\ntenant-b:{KEY_B}\n"));
    let keys = keys.to_str().expect("utf-8 path");
    let (server, base) = start(&["--log-level", "trace", "--api-keys", keys]).await;
    let client = reqwest::Client::new();
    let r = client
        .post(format!("{base}/v1/sessions"))
        .bearer_auth(KEY_A)
        .json(&config())
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.expect("json")["id"]
        .as_str()
        .unwrap()
        .to_string();
    for (key, path) in [
        (KEY_A, format!("/v1/sessions/{id}")),
        (KEY_B, format!("/v1/sessions/{id}")),
        ("wrong-key-xyz", "/v1/sessions".to_string()),
    ] {
        client
            .get(format!("{base}{path}"))
            .bearer_auth(key)
            .send()
            .await
            .expect("get");
    }
    let logs = stop(server);
    assert!(logs.contains("request"), "no request was logged: {logs}");
    for secret in [KEY_A, KEY_B, "wrong-key-xyz", "Bearer", "authorization"] {
        assert!(!logs.contains(secret), "{secret} is in the logs:\n{logs}");
    }
}

#[tokio::test]
async fn text_logs_have_one_uncoloured_line_per_request_with_its_id() {
    let log = stderr_of("text").await;
    assert!(!log.contains('\u{1b}'), "ANSI codes in a pipe:\n{log}");
    let line = log
        .lines()
        .find(|l| l.contains("log-test-create") && l.contains("finished processing request"))
        .unwrap_or_else(|| panic!("no request line:\n{log}"));
    assert!(line.contains(" INFO "), "{line}");
    for part in [
        "method=POST",
        "route=\"/v1/sessions\"",
        "status=201",
        "latency=",
    ] {
        assert!(line.contains(part), "{part} in {line}");
    }
    let line = log
        .lines()
        .find(|l| l.contains("log-test-missing") && l.contains("finished processing request"))
        .unwrap_or_else(|| panic!("no line for the 404:\n{log}"));
    assert!(
        line.contains("status=404") && line.contains("route=\"unmatched\""),
        "{line}"
    );
}

#[tokio::test]
async fn json_logs_carry_the_request_fields() {
    let log = stderr_of("json").await;
    let lines: Vec<Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    let line = lines
        .iter()
        .find(|l| {
            l["span"]["request_id"] == "log-test-create"
                && l["fields"]["message"] == "finished processing request"
        })
        .unwrap_or_else(|| panic!("no request line:\n{log}"));
    assert_eq!(line["level"], "INFO");
    assert_eq!(line["span"]["method"], "POST");
    assert_eq!(line["span"]["route"], "/v1/sessions");
    assert_eq!(line["fields"]["status"], 201);
    assert!(line["fields"]["latency"].is_string(), "{line}");
}

#[tokio::test]
async fn the_log_level_drops_the_request_lines_below_it() {
    let log = stderr_at("text", "warn").await;
    assert!(
        log.contains(" WARN ") && log.contains("no API keys configured"),
        "{log}"
    );
    assert!(
        !log.contains(" INFO "),
        "INFO lines at --log-level warn:\n{log}"
    );
    assert!(!log.contains("finished processing request"), "{log}");
}
