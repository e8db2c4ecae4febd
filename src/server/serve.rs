//! The accept loop: HTTP/1.1 connections served by hyper directly, with graceful
//! shutdown.
//!
//! Why not `axum::serve`: it serves each connection with hyper-util's protocol-sniffing
//! `auto` builder, whose per-connection task also carries HTTP/2's state. Coax
//! speaks HTTP/1.1 only (SPEC §6), and a fleet may hold one idle keep-alive
//! connection per robot, so the smaller task is worth its thirty lines: measured with
//! `loadtests/memory-split.py` (docs in `loadtests/README.md`).

use std::future::Future;
use std::io;
use std::time::Duration;

use axum::body::Body;
use axum::extract::Request;
use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::watch;
use tower::ServiceExt;

/// Serves `router` on `listener` until `shutdown` completes; then stops accepting,
/// lets every connection finish the request it is serving (idle ones close at once)
/// and returns when the last one has.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> io::Result<()> {
    // `stop` tells the connections to shut down; `done` counts them: its sender
    // closes when every connection task has dropped its receiver.
    let (stop_tx, stop_rx) = watch::channel(());
    let (done_tx, done_rx) = watch::channel(());
    let mut shutdown = std::pin::pin!(shutdown);
    // No timer: like `axum::serve`, idle keep-alive connections stay open until
    // the client closes them (hyper's header-read timeout would close them after
    // 30 s idle, racing clients whose pools keep them for longer).
    let http = hyper::server::conn::http1::Builder::new();
    loop {
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(e) => {
                    // Out of file descriptors and the like: retrying at once would
                    // spin; this is what `axum::serve` does too.
                    tracing::error!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let service = TowerToHyperService::new(
            router
                .clone()
                .map_request(|req: Request<Incoming>| req.map(Body::new)),
        );
        let connection = http.serve_connection(TokioIo::new(stream), service);
        let mut stop = stop_rx.clone();
        let done = done_rx.clone();
        tokio::spawn(async move {
            let mut connection = std::pin::pin!(connection);
            tokio::select! {
                result = connection.as_mut() => {
                    if let Err(e) = result {
                        tracing::trace!(error = %e, "connection ended");
                    }
                }
                _ = stop.changed() => {
                    connection.as_mut().graceful_shutdown();
                    if let Err(e) = connection.await {
                        tracing::trace!(error = %e, "connection ended");
                    }
                }
            }
            drop(done);
        });
    }
    drop(listener);
    drop(stop_rx);
    // Every connection's `stop.changed()` completes: the value changed.
    stop_tx.send_replace(());
    drop(done_rx);
    done_tx.closed().await;
    Ok(())
}
