//! Processes: `redis-server` and `coax`, each killed when dropped; the serial
//! reference of a sequence of observations.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use coax::model::Session;
use coax::wire;
use coax::Limits;
use serde_json::Value;

pub const COAX: &str = env!("CARGO_BIN_EXE_coax");

/// A port that was free a moment ago.
pub fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    listener.local_addr().expect("addr").port()
}

/// The `redis-server` binary: `COAX_REDIS_SERVER`, else the first on `PATH`.
fn redis_server_binary() -> PathBuf {
    if let Some(path) = std::env::var_os("COAX_REDIS_SERVER") {
        return PathBuf::from(path);
    }
    std::env::var_os("PATH")
        .and_then(|paths| {
            std::env::split_paths(&paths)
                .map(|dir| dir.join("redis-server"))
                .find(|candidate| candidate.is_file())
        })
        .unwrap_or_else(|| {
            panic!(
                "redis-server is not on PATH and COAX_REDIS_SERVER is not set: the Redis \
                 store tests need a real Redis (apt-get install redis-server, or run \
                 .ci/redis.sh); they fail rather than skip"
            )
        })
}

/// A temporary directory, removed when dropped.
pub struct TempDir {
    pub path: PathBuf,
}

impl TempDir {
    pub fn new(name: &str) -> Self {
        let path = std::env::temp_dir().join(format!(
            "coax-{name}-{}-{}",
            std::process::id(),
            free_port()
        ));
        std::fs::create_dir_all(&path).expect("temp dir");
        Self { path }
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// A `redis-server` on a free loopback port, in its own temporary directory.
pub struct RedisServer {
    child: Option<Child>,
    pub port: u16,
    dir: PathBuf,
    options: RedisOptions,
}

/// How a test's `redis-server` is set up beyond the defaults.
#[derive(Debug, Clone, Default)]
pub struct RedisOptions {
    /// Write every change to the append-only file before answering
    /// (`appendfsync always`), so that a restart, even after `kill -9`, keeps every
    /// acknowledged write.
    pub persistent: bool,
    /// Serve TLS only (`--port 0 --tls-port`), with this certificate and key.
    pub tls: Option<crate::certs::ServerCert>,
    /// More configuration, as `redis-server` arguments (`--requirepass`, `--user`).
    pub args: Vec<String>,
}

impl RedisServer {
    /// A Redis that keeps nothing on disk.
    pub fn start() -> Self {
        Self::start_with(RedisOptions::default())
    }

    /// A Redis that keeps every acknowledged write across a restart
    /// ([`RedisOptions::persistent`]).
    pub fn start_persistent() -> Self {
        Self::start_with(RedisOptions {
            persistent: true,
            ..RedisOptions::default()
        })
    }

    pub fn start_with(options: RedisOptions) -> Self {
        let port = free_port();
        let dir = std::env::temp_dir().join(format!("coax-redis-{}-{port}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let mut server = Self {
            child: None,
            port,
            dir,
            options,
        };
        server.spawn();
        server
    }

    fn spawn(&mut self) {
        let mut cmd = Command::new(redis_server_binary());
        let port = self.port.to_string();
        match &self.options.tls {
            None => cmd.args(["--port", &port]),
            Some(tls) => cmd
                .args([
                    "--port",
                    "0",
                    "--tls-port",
                    &port,
                    "--tls-auth-clients",
                    "no",
                ])
                .arg("--tls-cert-file")
                .arg(&tls.cert)
                .arg("--tls-key-file")
                .arg(&tls.key),
        };
        cmd.args(["--bind", "127.0.0.1"])
            .args(["--save", ""])
            .arg("--dir")
            .arg(&self.dir);
        if self.options.persistent {
            cmd.args(["--appendonly", "yes", "--appendfsync", "always"]);
        } else {
            cmd.args(["--appendonly", "no"]);
        }
        cmd.args(&self.options.args);
        let child = cmd
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start redis-server");
        self.child = Some(child);
        let deadline = Instant::now() + Duration::from_secs(10);
        while !self.is_up() {
            assert!(Instant::now() < deadline, "redis-server did not come up");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Plain: answers `PING` (or asks for a password first). TLS: accepts
    /// connections (a plain `PING` would need a TLS client).
    fn is_up(&self) -> bool {
        let Ok(mut s) = TcpStream::connect(("127.0.0.1", self.port)) else {
            return false;
        };
        if self.options.tls.is_some() {
            return true;
        }
        let _ = s.set_read_timeout(Some(Duration::from_millis(500)));
        if s.write_all(b"PING\r\n").is_err() {
            return false;
        }
        let mut buf = [0u8; 16];
        matches!(s.read(&mut buf), Ok(n) if buf[..n].starts_with(b"+PONG") || buf[..n].starts_with(b"-NOAUTH"))
    }

    /// `redis://` (or `rediss://` when it serves TLS) on its port, database 0.
    pub fn url(&self) -> String {
        self.url_with_auth("")
    }

    /// [`RedisServer::url`] with `auth` (`:PASSWORD@` or `USER:PASSWORD@`) before
    /// the host.
    pub fn url_with_auth(&self, auth: &str) -> String {
        let scheme = if self.options.tls.is_some() {
            "rediss"
        } else {
            "redis"
        };
        format!("{scheme}://{auth}127.0.0.1:{}/0", self.port)
    }

    /// `kill -9`, and wait until it is gone.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// Starts it again on the same port and directory.
    pub fn restart(&mut self) {
        self.kill();
        self.spawn();
    }
}

impl Drop for RedisServer {
    fn drop(&mut self) {
        self.kill();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The `coax` binary serving on a free port over `store`.
pub struct CoaxServer {
    child: Option<Child>,
    pub base: String,
}

impl CoaxServer {
    pub async fn start(store: &str) -> Self {
        Self::start_with_env(store, &[]).await
    }

    /// [`CoaxServer::start`] with more environment variables (`COAX_REDIS_CA`).
    pub async fn start_with_env(store: &str, env: &[(&str, &str)]) -> Self {
        let port = free_port();
        let child = Command::new(COAX)
            .env("COAX_BIND", format!("127.0.0.1:{port}"))
            .env("COAX_STORE", store)
            .env("COAX_STORE_TIMEOUT_MS", "500")
            .env("RUST_LOG", "warn")
            .envs(env.iter().copied())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start coax");
        let server = Self {
            child: Some(child),
            base: format!("http://127.0.0.1:{port}"),
        };
        let client = reqwest::Client::new();
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            match client.get(format!("{}/healthz", server.base)).send().await {
                Ok(r) if r.status().is_success() => break,
                _ if Instant::now() < deadline => {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
                other => panic!("coax did not come up: {other:?}"),
            }
        }
        server
    }

    /// `kill -9`: no graceful shutdown, nothing flushed.
    pub fn kill_9(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for CoaxServer {
    fn drop(&mut self) {
        self.kill_9();
    }
}

/// The outage tests' set-up: a Redis that keeps its data across a restart, two
/// replicas on it, and a client whose requests give up after 5 s (a request to a
/// replica whose Redis is down must not hang the test).
pub async fn two_replicas_on_persistent_redis(
) -> (RedisServer, CoaxServer, CoaxServer, reqwest::Client) {
    let redis = RedisServer::start_persistent();
    let a = CoaxServer::start(&redis.url()).await;
    let b = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(5))
        .build()
        .expect("client");
    (redis, a, b, client)
}

#[path = "../common/fixtures.rs"]
mod fixtures;
pub use fixtures::{config, observation};

/// A fresh model session of `config`.
pub fn model_session(config: &Value) -> Session {
    let config: wire::SessionConfig = serde_json::from_value(config.clone()).expect("config");
    Session::new(config.validate(&Limits::default()).expect("valid"))
}

/// The session after applying `observations` one request each, in order: what a
/// server that loses and doubles nothing must hold.
pub fn serial(config: &Value, observations: &[Value]) -> Session {
    let mut session = model_session(config);
    for o in observations {
        let o: wire::Observation = serde_json::from_value(o.clone()).expect("observation");
        let o = o.validate("", &Limits::default()).expect("valid");
        session.observe(&[o]).expect("applies");
    }
    session
}

/// The belief of a JSON answer, as f64 bits.
pub fn belief_bits(view: &Value) -> Vec<u64> {
    view["belief"]
        .as_array()
        .expect("belief")
        .iter()
        .map(|p| p.as_f64().expect("number").to_bits())
        .collect()
}

pub fn bits(belief: &[f64]) -> Vec<u64> {
    belief.iter().map(|p| p.to_bits()).collect()
}

/// `POST /v1/sessions` on `base`; the id.
pub async fn create(client: &reqwest::Client, base: &str, config: &Value) -> String {
    let r = client
        .post(format!("{base}/v1/sessions"))
        .json(config)
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), reqwest::StatusCode::CREATED);
    r.json::<Value>().await.expect("json")["id"]
        .as_str()
        .expect("id")
        .to_string()
}

/// `GET /v1/sessions/{id}` on `base`, but for `expires_at`: every read renews it,
/// so two reads of one unchanged session differ there alone.
pub async fn view(client: &reqwest::Client, base: &str, id: &str) -> Value {
    let r = client
        .get(format!("{base}/v1/sessions/{id}"))
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), reqwest::StatusCode::OK);
    let mut view: Value = r.json().await.expect("json");
    let expires = view.as_object_mut().and_then(|o| o.remove("expires_at"));
    assert!(
        expires.is_some_and(|e| e.is_string()),
        "a view has expires_at"
    );
    view
}
