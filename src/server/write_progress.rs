//! [`WriteProgress`]: what a connection's socket tells the response it carries,
//! so that an event stream never queues more than it must for a reader that does
//! not read (docs/security.md, "Event streams").
//!
//! hyper flushes its connection (`poll_flush` of the socket) only once every byte
//! it buffered has been handed to the kernel: a flush counted after a frame was
//! given to hyper means that frame has left the process. The bytes the kernel
//! accepted tell a reader that reads slowly from one that stopped.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use tokio::sync::Notify;

/// The send buffer asked for on an event stream's socket, bytes (Linux doubles it
/// for its bookkeeping): small, since a stream's reader takes its events as they
/// come, and what a stalled reader holds in the kernel is this much.
pub(crate) const STREAM_SEND_BUFFER: usize = 32 * 1024;

/// One connection's writes (see the module documentation).
#[derive(Debug, Default)]
pub(crate) struct WriteProgress {
    /// Times hyper found its buffer empty and flushed the socket.
    flushes: AtomicU64,
    /// Bytes the socket accepted.
    written: AtomicU64,
    /// A response waits for the next flush.
    waiting: AtomicBool,
    flushed: Notify,
    /// The response asks for a small send buffer ([`STREAM_SEND_BUFFER`]).
    small_buffer: AtomicBool,
}

impl WriteProgress {
    /// The socket took `n` bytes.
    pub(crate) fn wrote(&self, n: usize) {
        self.written.fetch_add(n as u64, Ordering::Relaxed);
    }

    /// hyper's buffer is empty: everything given to it has been written.
    pub(crate) fn flushed(&self) {
        self.flushes.fetch_add(1, Ordering::SeqCst);
        if self.waiting.load(Ordering::SeqCst) {
            self.flushed.notify_waiters();
        }
    }

    pub(crate) fn flushes(&self) -> u64 {
        self.flushes.load(Ordering::SeqCst)
    }

    pub(crate) fn written(&self) -> u64 {
        self.written.load(Ordering::Relaxed)
    }

    /// Completes once [`Self::flushes`] is past `seen`. Cancel-safe.
    pub(crate) async fn flushed_since(&self, seen: u64) {
        loop {
            let notified = self.flushed.notified();
            let mut notified = std::pin::pin!(notified);
            notified.as_mut().enable();
            self.waiting.store(true, Ordering::SeqCst);
            if self.flushes() != seen {
                self.waiting.store(false, Ordering::SeqCst);
                return;
            }
            notified.await;
        }
    }

    /// Asks for the small send buffer, before the response's first byte.
    pub(crate) fn want_small_buffer(&self) {
        self.small_buffer.store(true, Ordering::Release);
    }

    pub(crate) fn wants_small_buffer(&self) -> bool {
        self.small_buffer.load(Ordering::Acquire)
    }
}
