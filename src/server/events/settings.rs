//! The event stream's bounds, as flags (docs/security.md lists them).

use std::time::Duration;

use clap::Args;

/// How many event streams may be open and how much each session keeps for them.
#[derive(Debug, Clone, Args)]
pub struct StreamSettings {
    /// Most event streams (`GET /v1/sessions/{id}/events`) open at once, all
    /// tenants; past it a new stream is answered 429.
    #[arg(long, env = "COAX_MAX_STREAMS", default_value_t = 1024)]
    pub max_streams: usize,
    /// Most event streams one tenant may hold open (without API keys: all clients
    /// together); past it a new stream is answered 429.
    #[arg(long, env = "COAX_MAX_STREAMS_PER_TENANT", default_value_t = 256)]
    pub max_streams_per_tenant: usize,
    /// Most recent events a watched session keeps, for readers that fall behind and
    /// for `Last-Event-ID`; older ones are dropped (a reader then gets `lagged`).
    #[arg(long, env = "COAX_EVENT_BUFFER", default_value_t = 256,
          value_parser = clap::value_parser!(u64).range(1..=65_536))]
    pub event_buffer: u64,
    /// Most bytes of event data a watched session keeps (the same buffer, bounded by
    /// size too, since an event carries a whole belief).
    #[arg(long, env = "COAX_EVENT_BUFFER_BYTES", default_value_t = 512 * 1024,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub event_buffer_bytes: u64,
    /// At most one write per stream per this many ms: an event that comes sooner
    /// after the stream's last write waits for the window's end, and goes out with
    /// the others of that window in one write (0: each as it comes).
    #[arg(long, env = "COAX_EVENT_COALESCE_MS", default_value_t = 20,
          value_parser = clap::value_parser!(u64).range(0..=1000))]
    pub event_coalesce_ms: u64,
    /// A stream whose socket accepts no byte for this many s while an event waits
    /// for it (its reader stopped reading) is closed.
    #[arg(long, env = "COAX_EVENT_STALL_SECS", default_value_t = 30,
          value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub event_stall_secs: u64,
}

/// A comment line on every idle stream this often, so that proxies and clients see
/// the connection alive and a reader that went away is noticed.
pub(crate) const KEEP_ALIVE: Duration = Duration::from_secs(15);

/// Most bytes of events a stream gives its connection before the connection has
/// written them: past it the stream waits, so a reader that does not read holds at
/// most this (or one larger event) in the process. Several small events of one
/// coalescing window still go out in one write.
pub(crate) const WRITE_BURST: usize = 64 * 1024;

/// How often an open stream checks that its session has not expired: a quarter of
/// the TTL, within [0.1 s, 5 s], so `end` (`expired`) follows the expiry by at most
/// that much. The check does not renew the session.
pub(crate) fn expiry_check(ttl: Duration) -> Duration {
    (ttl / 4).clamp(Duration::from_millis(100), Duration::from_secs(5))
}

impl StreamSettings {
    pub fn buffer_events(&self) -> usize {
        usize::try_from(self.event_buffer).unwrap_or(usize::MAX)
    }

    pub fn buffer_bytes(&self) -> usize {
        usize::try_from(self.event_buffer_bytes).unwrap_or(usize::MAX)
    }

    pub fn coalesce(&self) -> Duration {
        Duration::from_millis(self.event_coalesce_ms)
    }

    pub fn stall(&self) -> Duration {
        Duration::from_secs(self.event_stall_secs)
    }
}
