//! The binary's log: on stderr, per-request lines at INFO with method, route
//! template, status, latency and request id; no ANSI colour when not a terminal.

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::end_to_end::{free_port, Server, COAX};
use crate::helpers::config;

async fn wait_up(client: &reqwest::Client, base: &str) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match client.get(format!("{base}/healthz")).send().await {
            Ok(r) if r.status().is_success() => return,
            _ if Instant::now() < deadline => tokio::time::sleep(Duration::from_millis(50)).await,
            other => panic!("coax did not come up: {other:?}"),
        }
    }
}

/// Starts the binary with `format`, sends a create and a 404 with request ids,
/// stops it and returns its stderr (stdout must stay empty).
async fn stderr_of(format: &str) -> String {
    let port = free_port();
    let mut server = Server(
        Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env_remove("RUST_LOG")
            .args(["--log-format", format, "--log-level", "info"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start coax"),
    );
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    wait_up(&client, &base).await;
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
