//! A Coax server inside this process, on a free loopback port and a runtime of its
//! own, spoken to over real HTTP like any other: `coax-sim`'s and the load tests'
//! embedded mode.

use std::net::SocketAddr;

use super::{Application, Settings};
use clap::Parser;
use tokio::runtime::Runtime;
use tokio::sync::oneshot;

/// A running embedded server; dropping it stops the server.
pub struct EmbeddedServer {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    runtime: Runtime,
}

impl EmbeddedServer {
    /// Starts the server with its default settings on `127.0.0.1:0`, on two worker
    /// threads.
    pub fn start() -> std::io::Result<Self> {
        Self::start_with(&[])
    }

    /// Like [`start`](Self::start), with more of `coax`'s command-line settings,
    /// e.g. `["--api-keys", "keys.txt"]` (for the clients' tests).
    pub fn start_with(args: &[&str]) -> std::io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("coax-embedded")
            .enable_all()
            .build()?;
        let base = ["coax", "--bind", "127.0.0.1:0"];
        let settings = Settings::try_parse_from(base.iter().chain(args))
            .map_err(std::io::Error::other)?
            .server;
        let app = runtime
            .block_on(Application::build(&settings))
            .map_err(std::io::Error::other)?;
        let addr = app.local_addr()?;
        let (stop, stopped) = oneshot::channel::<()>();
        runtime.spawn(app.run_until(async {
            let _ = stopped.await;
        }));
        Ok(Self {
            addr,
            stop: Some(stop),
            runtime,
        })
    }

    /// `http://127.0.0.1:PORT`.
    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// The runtime that also runs the clients' requests.
    pub fn runtime(&self) -> &Runtime {
        &self.runtime
    }
}

impl Drop for EmbeddedServer {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
    }
}
