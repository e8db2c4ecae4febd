//! `rediss://`: Coax against a `redis-server` that serves TLS only, its certificate
//! signed by a CA made for the test, trusted through `COAX_REDIS_CA`.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use reqwest::StatusCode;

use crate::certs::server_cert;
use crate::helpers::{
    config, create, observation, view, CoaxServer, RedisOptions, RedisServer, TempDir, COAX,
};

fn tls_redis(dir: &TempDir, args: &[&str]) -> (RedisServer, String) {
    let cert = server_cert(&dir.path);
    let ca = cert.ca.display().to_string();
    let redis = RedisServer::start_with(RedisOptions {
        tls: Some(cert),
        args: args.iter().map(|a| a.to_string()).collect(),
        ..RedisOptions::default()
    });
    (redis, ca)
}

async fn status(client: &reqwest::Client, url: String) -> StatusCode {
    client.get(url).send().await.expect("request").status()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn coax_keeps_sessions_in_a_tls_redis_with_a_password() {
    let dir = TempDir::new("tls");
    let (redis, ca) = tls_redis(&dir, &["--requirepass", "s3cret"]);
    let url = redis.url_with_auth(":s3cret@");
    assert!(url.starts_with("rediss://"), "{url}");
    let client = reqwest::Client::new();

    let mut a = CoaxServer::start_with_env(&url, &[("COAX_REDIS_CA", &ca)]).await;
    assert_eq!(
        status(&client, format!("{}/readyz", a.base)).await,
        StatusCode::OK
    );
    let id = create(&client, &a.base, &config()).await;
    let r = client
        .post(format!("{}/v1/sessions/{id}/observations", a.base))
        .json(&observation(1, 2))
        .send()
        .await
        .expect("observe");
    assert_eq!(r.status(), StatusCode::OK);
    a.kill_9();

    // The session lives in Redis, not in the process that created it.
    let b = CoaxServer::start_with_env(&url, &[("COAX_REDIS_CA", &ca)]).await;
    let seen = view(&client, &b.base, &id).await;
    assert_eq!(seen["steps"], 1, "{seen}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tls_redis_whose_ca_is_not_trusted_is_unavailable() {
    let dir = TempDir::new("tls-untrusted");
    let (redis, _ca) = tls_redis(&dir, &[]);
    let client = reqwest::Client::new();
    // The built-in public roots do not hold the test's CA: the handshake fails, so the
    // certificate really is verified.
    let untrusted = CoaxServer::start(&redis.url()).await;
    assert_eq!(
        status(&client, format!("{}/readyz", untrusted.base)).await,
        StatusCode::SERVICE_UNAVAILABLE
    );
    let r = client
        .post(format!("{}/v1/sessions", untrusted.base))
        .json(&config())
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    // Plain Redis protocol to a TLS port: no answer Coax can use.
    let plain = CoaxServer::start(&format!("redis://127.0.0.1:{}/0", redis.port)).await;
    assert_eq!(
        status(&client, format!("{}/readyz", plain.base)).await,
        StatusCode::SERVICE_UNAVAILABLE
    );
}

/// `coax` with `env`: its exit code and its log (standard output and error), once
/// it has exited.
fn run_to_exit(env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut child = Command::new(COAX)
        .env("COAX_BIND", "127.0.0.1:0")
        .env("RUST_LOG", "info")
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start coax");
    let deadline = Instant::now() + Duration::from_secs(20);
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("coax did not exit");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    let log = [out.stdout, out.stderr].concat();
    (
        out.status.code(),
        String::from_utf8_lossy(&log).into_owned(),
    )
}

#[test]
fn a_redis_ca_that_cannot_be_used_stops_the_start_up() {
    let dir = TempDir::new("tls-bad-ca");
    let cert = server_cert(&dir.path);
    let ca = cert.ca.display().to_string();
    // A CA for a URL without TLS would be ignored: refused instead.
    let (code, err) = run_to_exit(&[
        ("COAX_STORE", "redis://127.0.0.1:1/0"),
        ("COAX_REDIS_CA", &ca),
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("not rediss://"), "{err}");

    let missing = dir.path.join("missing.crt").display().to_string();
    let (code, err) = run_to_exit(&[
        ("COAX_STORE", "rediss://127.0.0.1:1/0"),
        ("COAX_REDIS_CA", &missing),
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("cannot read the Redis CA"), "{err}");

    // A key is no certificate.
    let key = cert.key.display().to_string();
    let (code, err) = run_to_exit(&[
        ("COAX_STORE", "rediss://127.0.0.1:1/0"),
        ("COAX_REDIS_CA", &key),
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("holds no PEM certificate"), "{err}");
}
