//! The real `coax` binary on a real port.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::helpers::{config, observation};

pub(crate) const COAX: &str = env!("CARGO_BIN_EXE_coax");

/// A port that was free a moment ago.
pub(crate) fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    listener.local_addr().expect("addr").port()
}

pub(crate) struct Server(pub(crate) Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits (up to 20 s) until the server at `base` answers `/healthz` with a success.
pub(crate) async fn wait_up(client: &reqwest::Client, base: &str) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match client.get(format!("{base}/healthz")).send().await {
            Ok(r) if r.status().is_success() => return,
            _ if Instant::now() < deadline => tokio::time::sleep(Duration::from_millis(50)).await,
            other => panic!("coax did not come up: {other:?}"),
        }
    }
}

/// Creates a session of `config` on the server at `base`; its id.
pub(crate) async fn create_session(client: &reqwest::Client, base: &str, config: &Value) -> String {
    let created: Value = client
        .post(format!("{base}/v1/sessions"))
        .json(config)
        .send()
        .await
        .expect("create")
        .json()
        .await
        .expect("json");
    created["id"].as_str().expect("id").to_string()
}

fn sigterm(child: &Child) {
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
}

#[tokio::test]
async fn the_binary_serves_create_observe_get_and_stops_on_sigterm() {
    let port = free_port();
    let mut server = Server(
        Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env("COAX_LOG_FORMAT", "json")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start coax"),
    );
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    wait_up(&client, &base).await;

    let created = client
        .post(format!("{base}/v1/sessions"))
        .json(&config())
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), reqwest::StatusCode::CREATED);
    let id = created.json::<Value>().await.expect("json")["id"]
        .as_str()
        .expect("id")
        .to_string();
    let observed = client
        .post(format!("{base}/v1/sessions/{id}/observations"))
        .json(&observation(1, 0))
        .send()
        .await
        .expect("observe");
    assert_eq!(observed.status(), reqwest::StatusCode::OK);
    let observed: Value = observed.json().await.expect("json");
    let view: Value = client
        .get(format!("{base}/v1/sessions/{id}"))
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(view["steps"], 1);
    assert_eq!(view["belief"], observed["belief"]);

    sigterm(&server.0);
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(status) = server.0.try_wait().expect("wait") {
            break status;
        }
        assert!(Instant::now() < deadline, "coax ignored SIGTERM");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(status.success(), "coax exited with {status}");
}

#[tokio::test]
async fn coax_healthcheck_exits_0_for_a_live_server_and_1_for_none() {
    let port = free_port();
    let _server = Server(
        Command::new(COAX)
            .env("COAX_BIND", format!("0.0.0.0:{port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start coax"),
    );
    let check = |bind: String| {
        Command::new(COAX)
            .env("COAX_BIND", bind)
            .args(["healthcheck", "--timeout-ms", "1000"])
            .stderr(Stdio::null())
            .status()
            .expect("run coax healthcheck")
    };
    let deadline = Instant::now() + Duration::from_secs(20);
    // 0.0.0.0 is reached on loopback.
    while !check(format!("0.0.0.0:{port}")).success() {
        assert!(
            Instant::now() < deadline,
            "coax healthcheck never succeeded"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let none = check(format!("127.0.0.1:{}", free_port()));
    assert_eq!(none.code(), Some(1));
}

#[test]
fn a_store_url_with_a_password_or_user_is_logged_without_it() {
    use coax::server::StoreSpec;
    let spec: StoreSpec = "redis://:hunter2@10.0.0.7:6379/0".parse().expect("valid");
    assert_eq!(spec.to_string(), "redis://***@10.0.0.7:6379/0");
    let spec: StoreSpec = "rediss://coax:p@ss@redis.example:6380/0"
        .parse()
        .expect("valid");
    assert_eq!(spec.to_string(), "rediss://***@redis.example:6380/0");
    assert_eq!(
        "rediss://redis.example:6380/0#insecure".parse::<StoreSpec>(),
        Err(coax::server::StoreSpecError::Insecure)
    );
    assert_eq!("memory".parse::<StoreSpec>(), Ok(StoreSpec::Memory));
    assert!("postgres://x".parse::<StoreSpec>().is_err());
}

#[test]
fn coax_openapi_prints_the_committed_document() {
    let out = Command::new(COAX)
        .arg("openapi")
        .output()
        .expect("run coax openapi");
    assert!(out.status.success());
    let printed: Value = serde_json::from_slice(&out.stdout).expect("json");
    let committed: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json"))
            .expect("read"),
    )
    .expect("json");
    assert!(
        printed == committed,
        "`coax openapi` differs from openapi/openapi.json"
    );
}
