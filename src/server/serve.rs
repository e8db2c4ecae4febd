//! The accept loop: HTTP/1.1 connections served by hyper directly, with graceful
//! shutdown, a cap on open connections and the connection timeouts.
//!
//! Why not `axum::serve`: it serves each connection with hyper-util's protocol-sniffing
//! `auto` builder, whose per-connection task also carries HTTP/2's state. Coax
//! speaks HTTP/1.1 only, and a fleet may hold one idle keep-alive
//! connection per robot, so the smaller task is worth its thirty lines: measured with
//! `loadtests/memory-split.py` (docs in `loadtests/README.md`).
//!
//! Connections (docs/security.md):
//! - at most [`ConnectionSettings::max_connections`] are open at once, a cap kept
//!   below the process's file-descriptor limit (whose soft value [`raise_fd_limit`]
//!   raises to the hard one at start-up); past it the server stops accepting, and
//!   new connections wait in the listen backlog until one closes;
//! - a request head must arrive within the header-read timeout, counted from the
//!   connection's accept or from the first byte of a later request: a client that
//!   opens connections and sends half a head ("slowloris") holds each for that long
//!   at most;
//! - an idle keep-alive connection (no request in progress, no byte of the next
//!   one) is closed after the idle timeout;
//! - each request carries its connection's [`WriteProgress`], which the socket
//!   keeps (bytes accepted, flushes): an event stream waits on it rather than
//!   queue events for a reader that does not read, and asks through it for a
//!   small send buffer.
//!
//! hyper's own `header_read_timeout` is not used: its timer starts whenever hyper
//! waits for a head, so on a keep-alive connection it also counts the idle time
//! before the next request, and one value cannot be both a short header timeout
//! and an idle timeout longer than the clients' pools keep connections.

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use axum::body::Body;
use axum::extract::Request;
use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use hyper_util::service::TowerToHyperService;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpListener;
use tokio::sync::{watch, Semaphore};
use tokio::time::{Instant, Sleep};
use tower::ServiceExt;

use super::write_progress::{WriteProgress, STREAM_SEND_BUFFER};

/// The most headers hyper parses (its default is 100): up to here the router
/// answers too many headers with a problem document (`MAX_HEADERS`).
pub(crate) const HYPER_MAX_HEADERS: usize = 200;

/// How connections are bounded.
#[derive(Debug, Clone, Copy)]
pub struct ConnectionSettings {
    /// Most connections open at once.
    pub max_connections: usize,
    /// Longest the head of a request may take to arrive.
    pub header_read_timeout: Duration,
    /// Longest a keep-alive connection may wait for its next request.
    pub idle_timeout: Duration,
    /// Longest shutdown waits for the connections to finish; then they are dropped.
    pub shutdown_timeout: Duration,
}

impl Default for ConnectionSettings {
    fn default() -> Self {
        Self {
            max_connections: 16_384,
            header_read_timeout: Duration::from_secs(10),
            idle_timeout: Duration::from_secs(120),
            shutdown_timeout: Duration::from_secs(5),
        }
    }
}

/// File descriptors kept free of connections below the limit: the listener, the
/// store's connections, logs, the runtime's own.
fn reserved_fds(limit: u64) -> u64 {
    (limit / 10).max(64)
}

/// Raises the soft limit of open files to the hard one and returns the limit then
/// in force (`None` where it cannot be read). With `rlimit`, a maintained wrapper of
/// `getrlimit`/`setrlimit`, rather than `unsafe` calls of our own.
pub fn raise_fd_limit() -> Option<u64> {
    match rlimit::increase_nofile_limit(u64::MAX) {
        Ok(limit) => Some(limit),
        Err(e) => {
            tracing::warn!(error = %e, "cannot raise the open-files limit");
            rlimit::getrlimit(rlimit::Resource::NOFILE)
                .ok()
                .map(|(soft, _)| soft)
        }
    }
}

/// `wanted` connections, lowered to stay below the open-files limit `fd_limit`.
pub(crate) fn connection_cap(wanted: usize, fd_limit: Option<u64>) -> usize {
    let Some(limit) = fd_limit else {
        return wanted.max(1);
    };
    let room = limit.saturating_sub(reserved_fds(limit)).max(1);
    wanted
        .min(usize::try_from(room).unwrap_or(usize::MAX))
        .max(1)
}

/// Serves `router` on `listener` until `shutdown` completes; then stops accepting,
/// lets every connection finish the request it is serving (idle ones close at once)
/// and returns when the last one has, or once the shutdown timeout has passed: a
/// connection still open then (a stream whose reader stopped reading, whose last
/// bytes can never be written) is dropped, so that no client can hold a deploy.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    settings: ConnectionSettings,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> io::Result<()> {
    // `stop` tells the connections to shut down; `done` counts them: its sender
    // closes when every connection task has dropped its receiver.
    let (stop_tx, stop_rx) = watch::channel(());
    let (done_tx, done_rx) = watch::channel(());
    // Past the shutdown timeout, `abort` tells the connections left to drop.
    let (abort_tx, abort_rx) = watch::channel(());
    let mut shutdown = std::pin::pin!(shutdown);
    let slots = Arc::new(Semaphore::new(
        settings.max_connections.clamp(1, Semaphore::MAX_PERMITS),
    ));
    let mut http = hyper::server::conn::http1::Builder::new();
    http.max_headers(HYPER_MAX_HEADERS);
    let mut at_cap_logged = false;
    loop {
        if slots.available_permits() == 0 && !at_cap_logged {
            tracing::warn!(
                limit = settings.max_connections,
                "connection limit reached: new connections wait until one closes"
            );
            at_cap_logged = true;
        }
        let slot = tokio::select! {
            slot = Arc::clone(&slots).acquire_owned() => match slot {
                Ok(slot) => slot,
                Err(_) => break,
            },
            () = &mut shutdown => break,
        };
        if slots.available_permits() > 0 {
            at_cap_logged = false;
        }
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
        let clock = Arc::new(Activity::default());
        let (begin, end) = (Arc::clone(&clock), Arc::clone(&clock));
        let progress = Arc::new(WriteProgress::default());
        let carried = Arc::clone(&progress);
        let service = TowerToHyperService::new(
            router
                .clone()
                .map_request(move |mut req: Request<Incoming>| {
                    begin.busy.store(true, Ordering::Release);
                    req.extensions_mut().insert(Arc::clone(&carried));
                    req.map(Body::new)
                })
                .map_response(move |response| {
                    end.busy.store(false, Ordering::Release);
                    end.answered.store(true, Ordering::Release);
                    response
                }),
        );
        let io = Watched::new(stream, clock, progress, settings);
        let connection = http.serve_connection(TokioIo::new(io), service);
        let mut stop = stop_rx.clone();
        let mut abort = abort_rx.clone();
        let done = done_rx.clone();
        tokio::spawn(async move {
            let _slot = slot;
            let mut connection = std::pin::pin!(connection);
            tokio::select! {
                result = connection.as_mut() => {
                    if let Err(e) = result {
                        tracing::trace!(error = %e, "connection ended");
                    }
                }
                _ = stop.changed() => {
                    connection.as_mut().graceful_shutdown();
                    tokio::select! {
                        result = connection => {
                            if let Err(e) = result {
                                tracing::trace!(error = %e, "connection ended");
                            }
                        }
                        _ = abort.changed() => {}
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
    drop(abort_rx);
    if tokio::time::timeout(settings.shutdown_timeout, done_tx.closed())
        .await
        .is_err()
    {
        tracing::warn!(
            timeout_secs = settings.shutdown_timeout.as_secs_f64(),
            "shutdown timeout: dropping the connections still open"
        );
        abort_tx.send_replace(());
        done_tx.closed().await;
    }
    Ok(())
}

/// What a connection's service tells its reader.
#[derive(Debug, Default)]
struct Activity {
    /// A request is being served: its head has been read, its answer not given.
    busy: AtomicBool,
    /// An answer was given since the reader last looked: the idle time starts.
    answered: AtomicBool,
}

/// What the reader waits for, and since when.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// The rest of a request head (from accept, or from its first byte).
    Head(Instant),
    /// The first byte of the next request, after an answer.
    Idle(Instant),
}

/// A connection's stream that fails its reads with `TimedOut` once the head or the
/// idle timeout has passed (hyper then closes the connection), and keeps the
/// [`WriteProgress`] of its writes.
struct Watched<T> {
    inner: T,
    activity: Arc<Activity>,
    progress: Arc<WriteProgress>,
    /// The small send buffer was set (once asked for, before the next write).
    small_buffer: bool,
    phase: Phase,
    settings: ConnectionSettings,
    timer: Pin<Box<Sleep>>,
}

/// A socket whose send buffer can be set.
trait SendBuffer {
    fn set_send_buffer(&self, bytes: usize) -> io::Result<()>;
}

impl SendBuffer for tokio::net::TcpStream {
    fn set_send_buffer(&self, bytes: usize) -> io::Result<()> {
        socket2::SockRef::from(self).set_send_buffer_size(bytes)
    }
}

impl<T> Watched<T> {
    fn new(
        inner: T,
        activity: Arc<Activity>,
        progress: Arc<WriteProgress>,
        settings: ConnectionSettings,
    ) -> Self {
        let now = Instant::now();
        Self {
            inner,
            activity,
            progress,
            small_buffer: false,
            phase: Phase::Head(now),
            settings,
            timer: Box::pin(tokio::time::sleep_until(now + settings.header_read_timeout)),
        }
    }

    fn deadline(&self) -> Instant {
        match self.phase {
            Phase::Head(since) => since + self.settings.header_read_timeout,
            Phase::Idle(since) => since + self.settings.idle_timeout,
        }
    }
}

impl<T: AsyncRead + Unpin> AsyncRead for Watched<T> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = &mut *self;
        if this.activity.answered.swap(false, Ordering::AcqRel) {
            this.phase = Phase::Idle(Instant::now());
        }
        let before = buf.filled().len();
        match Pin::new(&mut this.inner).poll_read(cx, buf) {
            Poll::Ready(Ok(())) => {
                if buf.filled().len() > before && matches!(this.phase, Phase::Idle(_)) {
                    this.phase = Phase::Head(Instant::now());
                }
                Poll::Ready(Ok(()))
            }
            Poll::Ready(Err(e)) => Poll::Ready(Err(e)),
            Poll::Pending => {
                // A request being served reads its body under the request timeout.
                if this.activity.busy.load(Ordering::Acquire) {
                    return Poll::Pending;
                }
                let deadline = this.deadline();
                if this.timer.deadline() != deadline {
                    this.timer.as_mut().reset(deadline);
                }
                match this.timer.as_mut().poll(cx) {
                    Poll::Ready(()) => {
                        let what = match this.phase {
                            Phase::Head(_) => "the request head took too long",
                            Phase::Idle(_) => "the connection was idle too long",
                        };
                        tracing::debug!("closing a connection: {what}");
                        Poll::Ready(Err(io::Error::new(io::ErrorKind::TimedOut, what)))
                    }
                    Poll::Pending => Poll::Pending,
                }
            }
        }
    }
}

impl<T: SendBuffer> Watched<T> {
    /// Sets the small send buffer once the response asked for it.
    fn fit_send_buffer(&mut self) {
        if !self.small_buffer && self.progress.wants_small_buffer() {
            self.small_buffer = true;
            if let Err(e) = self.inner.set_send_buffer(STREAM_SEND_BUFFER) {
                tracing::warn!(error = %e, "cannot set a stream's send buffer");
            }
        }
    }

    /// Counts the bytes a write took.
    fn count(&self, written: Poll<io::Result<usize>>) -> Poll<io::Result<usize>> {
        if let Poll::Ready(Ok(n)) = written {
            self.progress.wrote(n);
        }
        written
    }
}

impl<T: AsyncWrite + SendBuffer + Unpin> AsyncWrite for Watched<T> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        self.fit_send_buffer();
        let written = Pin::new(&mut self.inner).poll_write(cx, buf);
        self.count(written)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let flushed = Pin::new(&mut self.inner).poll_flush(cx);
        if let Poll::Ready(Ok(())) = flushed {
            self.progress.flushed();
        }
        flushed
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        self.fit_send_buffer();
        let written = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        self.count(written)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_connection_cap_stays_below_the_fd_limit() {
        assert_eq!(connection_cap(16_384, Some(512)), 448);
        assert_eq!(connection_cap(16_384, Some(1_048_576)), 16_384);
        assert_eq!(connection_cap(100, Some(512)), 100);
        assert_eq!(connection_cap(100, None), 100);
        assert_eq!(connection_cap(100, Some(10)), 1);
    }
}
