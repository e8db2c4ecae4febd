//! [`Fanout`]: events through Redis pub/sub, so that a stream held by one replica
//! sees the observations and plans every replica answers (`--store redis`).
//!
//! - Watching: a session is watched when some replica is subscribed to its channel
//!   (`PUBSUB NUMSUB`, asked before an event is built; a yes is kept until a
//!   publish reaches nobody, [`Fanout::watched`]). Only a watched session's events
//!   are built and published; an unwatched one's are only counted, so that a
//!   stream opened later, or a resume, still knows how many it missed.
//! - Publishing: each event is put on a queue bounded in events and in bytes
//!   ([`RELAY_QUEUE`], [`RELAY_QUEUE_BYTES`]) and sent by one relay task per
//!   process, in order, with [`PUBLISH`]: a script that numbers the event with
//!   `INCR coax:events:{id}:seq` (the store renews the counter with the session, the
//!   session's `end` deletes it) and publishes it on `coax:events:{id}`, atomically,
//!   so every replica sees the same numbers in the same order and `Last-Event-ID`
//!   means the same on all of them.
//!   The relay sends what has queued up as one pipeline (one round trip however
//!   many events). The route waits for its event's number before it answers
//!   ([`Published`]): otherwise a request answered by this replica could be
//!   numbered after one a client sent to another replica once it had the answer.
//!   A full queue drops the event, and so does a pipeline that fails; dropped
//!   events are counted into the session's number before the next pipeline, so
//!   that readers see them as a gap, `lagged` (see [`relay`]).
//! - Receiving: one pub/sub connection per process, subscribed to the channels of
//!   the sessions watched here (subscribed before the stream is answered, so it
//!   misses nothing after). A lost connection is reopened and resubscribed; events
//!   published meanwhile are a gap, reported as `lagged`. A number at or below
//!   the last one received (the counter went backwards: Redis lost it, a failover
//!   to a replica that lagged) starts a new epoch: the events are numbered on from
//!   the last one here ([`Epochs`]), never taken for duplicates.
//!
//! Pub/sub rather than a Redis stream (`XADD`/`XREAD`): the events are needed only
//! while someone watches, every replica keeps its own bounded buffer for resumes,
//! and pub/sub keeps nothing in Redis' memory.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Weak};
use std::time::Duration;

use ::redis::aio::{ConnectionManager, ConnectionManagerConfig, PubSubSink};
use ::redis::Script;
use futures_util::StreamExt;
use tokio::sync::{mpsc, oneshot};

use super::kind::Kind;
use super::published::Published;
use crate::server::store::{event_counter_key, SessionId, StoreError};

/// Events waiting for the relay, per process; past it an event is dropped.
pub(crate) const RELAY_QUEUE: usize = 4096;

/// Bytes of event data waiting for the relay or in its pipeline, per process; an
/// event that would take them past this is dropped (one alone is always sent).
pub(crate) const RELAY_QUEUE_BYTES: usize = 32 << 20;

/// Most sessions [`Fanout`] remembers as watched; past it the memory starts over
/// (each then costs one `PUBSUB NUMSUB` again).
const WATCHED_ENTRIES: usize = 65_536;

/// The most events the relay sends in one pipeline.
const RELAY_BATCH: usize = 256;

const CHANNEL_PREFIX: &str = "coax:events:";

fn channel_name(id: SessionId) -> String {
    format!("{CHANNEL_PREFIX}{id}")
}

fn seq_key(id: SessionId) -> String {
    event_counter_key(id)
}

/// Numbers and publishes one event. KEYS: the session's counter. ARGV: channel,
/// `kind \n data`, ttl ms, `1` if it is the session's last (`end`: the counter
/// goes with it). Publishes `seq \n kind \n data`; returns `{seq, how many
/// subscribers received it}`.
static PUBLISH: LazyLock<Script> = LazyLock::new(|| {
    Script::new(
        r"
local n = redis.call('INCR', KEYS[1])
if ARGV[4] == '1' then
  redis.call('DEL', KEYS[1])
else
  redis.call('PEXPIRE', KEYS[1], ARGV[3])
end
local receivers = redis.call('PUBLISH', ARGV[1], n .. '\n' .. ARGV[2])
return {n, receivers}
",
    )
});

/// Where received events go: the hub, as this module needs it (the two methods
/// below, nothing else of it).
pub(crate) trait Deliver: Send + Sync {
    /// An event numbered `seq` of session `id`.
    fn deliver(&self, id: SessionId, seq: u64, kind: Kind, data: Box<str>);
    /// The sessions watched here, to resubscribe after a lost connection.
    fn watched_ids(&self) -> Vec<SessionId>;
}

/// Per session, how many of its events were dropped before being numbered.
type Lost = Arc<parking_lot::Mutex<HashMap<SessionId, u64>>>;

/// Sessions known to be watched on some replica (see [`Fanout::watched`]).
type Watched = Arc<parking_lot::Mutex<HashSet<SessionId>>>;

struct Outgoing {
    id: SessionId,
    what: What,
    /// Fired once the event's pipeline has been answered (or has failed).
    numbered: oneshot::Sender<()>,
}

enum What {
    /// An event to number and publish, `kind \n data`; `last`: the session's `end`.
    Event { message: String, last: bool },
    /// This many events of an unwatched session, only counted.
    Count(u64),
}

impl What {
    fn bytes(&self) -> usize {
        match self {
            Self::Event { message, .. } => message.len(),
            Self::Count(_) => 0,
        }
    }
}

/// The Redis side of the event hub (see the module documentation).
pub(crate) struct Fanout {
    connection: ConnectionManager,
    queue: mpsc::Sender<Outgoing>,
    /// Taken by the relay task when the first event is sent.
    pending: parking_lot::Mutex<Option<mpsc::Receiver<Outgoing>>>,
    /// Events dropped per session, not numbered yet (see [`relay`]).
    lost: Lost,
    /// Bytes of event data queued or in the relay's pipeline.
    queued_bytes: Arc<AtomicUsize>,
    watched: Watched,
    pubsub: Arc<PubSub>,
    ttl: Duration,
    timeout: Duration,
}

/// The pub/sub connection, shared with its receiving task.
struct PubSub {
    client: ::redis::Client,
    /// The subscribing half, while connected.
    sink: tokio::sync::Mutex<Option<PubSubSink>>,
    hub: Weak<dyn Deliver>,
    epochs: parking_lot::Mutex<Epochs>,
    timeout: Duration,
}

/// Per subscribed session, the last number received from Redis and what is added
/// to it here: 0 until the counter goes backwards (see the module documentation).
#[derive(Default)]
struct Epochs(HashMap<SessionId, (u64, u64)>);

impl Epochs {
    /// The number here of an event Redis numbered `seq`.
    fn number(&mut self, id: SessionId, seq: u64) -> u64 {
        if self.0.len() >= WATCHED_ENTRIES && !self.0.contains_key(&id) {
            self.0.clear();
        }
        let (last, offset) = self.0.entry(id).or_insert((0, 0));
        if seq <= *last {
            // Went backwards: go on from the last number here.
            *offset = (*last + *offset + 1).saturating_sub(seq);
        }
        *last = seq;
        seq.saturating_add(*offset)
    }
}

impl Fanout {
    pub(crate) fn new(url: &str, ttl: Duration, timeout: Duration) -> Result<Self, StoreError> {
        let client = ::redis::Client::open(url)
            .map_err(|e| StoreError::Backend(format!("invalid Redis URL: {e}")))?;
        let config = ConnectionManagerConfig::new()
            .set_connection_timeout(Some(timeout))
            .set_response_timeout(Some(timeout))
            .set_number_of_retries(2);
        let connection = ConnectionManager::new_lazy_with_config(client.clone(), config)
            .map_err(|e| StoreError::Backend(format!("cannot set up Redis: {e}")))?;
        let (queue, pending) = mpsc::channel(RELAY_QUEUE);
        Ok(Self {
            connection,
            queue,
            pending: parking_lot::Mutex::new(Some(pending)),
            lost: Lost::default(),
            queued_bytes: Arc::default(),
            watched: Watched::default(),
            pubsub: Arc::new(PubSub {
                client,
                sink: tokio::sync::Mutex::default(),
                hub: Weak::<Nobody>::new(),
                epochs: parking_lot::Mutex::default(),
                timeout,
            }),
            ttl,
            timeout,
        })
    }

    pub(super) fn with_hub(mut self, hub: Weak<dyn Deliver>) -> Self {
        if let Some(pubsub) = Arc::get_mut(&mut self.pubsub) {
            pubsub.hub = hub;
        }
        self
    }

    /// Whether some replica (this one included) is subscribed to the events of
    /// `id`: remembered once seen, until a publish reaches nobody; asked of Redis
    /// (`PUBSUB NUMSUB`, one round trip) otherwise, so that a stream that another
    /// replica has answered is seen by the next request here. A Redis that does not
    /// answer: no (the events are then counted, and a reader sees them as a gap).
    pub(super) async fn watched(&self, id: SessionId) -> bool {
        if self.watched.lock().contains(&id) {
            return true;
        }
        let asked = tokio::time::timeout(
            self.timeout,
            ::redis::cmd("PUBSUB")
                .arg("NUMSUB")
                .arg(channel_name(id))
                .query_async::<(String, u64)>(&mut self.connection.clone()),
        )
        .await;
        let watched = matches!(asked, Ok(Ok((_, n))) if n > 0);
        if watched {
            remember(&self.watched, id);
        }
        watched
    }

    /// Queues an event for every replica; never waits (the caller may, on the
    /// [`Published`]). `last`: the session's `end`, after which its counter goes.
    pub(super) fn send(&self, id: SessionId, kind: Kind, data: &str, last: bool) -> Published {
        let message = format!("{}\n{data}", kind.name());
        self.queue_up(id, What::Event { message, last })
    }

    /// Counts `n` events of `id` that nobody watches (none is built or published),
    /// so that the session's numbering still counts them.
    pub(super) fn count(&self, id: SessionId, n: u64) -> Published {
        self.queue_up(id, What::Count(n))
    }

    fn queue_up(&self, id: SessionId, what: What) -> Published {
        if let Some(rx) = self.pending.lock().take() {
            tokio::spawn(relay(
                rx,
                Relay {
                    lost: Arc::clone(&self.lost),
                    queued_bytes: Arc::clone(&self.queued_bytes),
                    watched: Arc::clone(&self.watched),
                    connection: self.connection.clone(),
                    ttl_ms: self.ttl.as_millis().max(1) as u64,
                },
            ));
        }
        let events = match &what {
            What::Event { .. } => 1,
            What::Count(n) => *n,
        };
        let bytes = what.bytes();
        let queued = self.queued_bytes.fetch_add(bytes, Ordering::Relaxed);
        let (numbered, published) = oneshot::channel();
        let outgoing = Outgoing { id, what, numbered };
        if (queued > 0 && queued + bytes > RELAY_QUEUE_BYTES)
            || self.queue.try_send(outgoing).is_err()
        {
            self.queued_bytes.fetch_sub(bytes, Ordering::Relaxed);
            tracing::debug!(session = %id, "the event relay's queue is full: an event is dropped");
            *self.lost.lock().entry(id).or_default() += events;
            return Published::done();
        }
        Published::pending(published, self.timeout)
    }

    /// Subscribes to the events of `id`; returns how many the session has had.
    pub(super) async fn subscribe(&self, id: SessionId) -> Result<u64, StoreError> {
        let unavailable = |e: ::redis::RedisError| StoreError::Unavailable(e.to_string());
        self.pubsub.epochs.lock().0.remove(&id);
        let mut sink = self.pubsub.connected_sink().await?;
        tokio::time::timeout(self.timeout, sink.subscribe(channel_name(id)))
            .await
            .map_err(|_| StoreError::Unavailable("Redis did not confirm a subscription".into()))?
            .map_err(unavailable)?;
        let count: Option<u64> = tokio::time::timeout(
            self.timeout,
            ::redis::cmd("GET")
                .arg(seq_key(id))
                .query_async(&mut self.connection.clone()),
        )
        .await
        .map_err(|_| StoreError::Unavailable("Redis did not answer".into()))?
        .map_err(unavailable)?;
        remember(&self.watched, id);
        Ok(count.unwrap_or(0))
    }

    /// Stops receiving the events of `id` (its channel is gone).
    pub(super) fn unsubscribe(&self, id: SessionId) {
        self.watched.lock().remove(&id);
        self.pubsub.epochs.lock().0.remove(&id);
        let pubsub = Arc::clone(&self.pubsub);
        if let Ok(handle) = tokio::runtime::Handle::try_current() {
            handle.spawn(async move {
                let sink = pubsub.sink.lock().await.clone();
                if let Some(mut sink) = sink {
                    let _ = sink.unsubscribe(channel_name(id)).await;
                }
            });
        }
    }
}

impl PubSub {
    /// A new pub/sub connection, within the timeout.
    async fn connect(&self) -> Result<::redis::aio::PubSub, StoreError> {
        tokio::time::timeout(self.timeout, self.client.get_async_pubsub())
            .await
            .map_err(|_| StoreError::Unavailable("cannot reach Redis for pub/sub".into()))?
            .map_err(|e| StoreError::Unavailable(e.to_string()))
    }

    /// The subscribing half, connecting (and starting the receiving task) if there
    /// is none.
    async fn connected_sink(self: &Arc<Self>) -> Result<PubSubSink, StoreError> {
        let mut slot = self.sink.lock().await;
        if let Some(sink) = slot.as_ref() {
            return Ok(sink.clone());
        }
        let (sink, stream) = self.connect().await?.split();
        *slot = Some(sink.clone());
        tokio::spawn(Arc::clone(self).receive(stream));
        Ok(sink)
    }

    /// Delivers received events to the hub; when the connection is lost, connects
    /// anew and resubscribes the channels still watched (retrying every second).
    async fn receive(self: Arc<Self>, mut stream: ::redis::aio::PubSubStream) {
        loop {
            while let Some(msg) = stream.next().await {
                let Some(hub) = self.hub.upgrade() else {
                    return;
                };
                let Some(id) = msg
                    .get_channel_name()
                    .strip_prefix(CHANNEL_PREFIX)
                    .and_then(|id| SessionId::parse_str(id).ok())
                else {
                    continue;
                };
                let Some((seq, kind, data)) = parse(msg.get_payload_bytes()) else {
                    tracing::warn!(session = %id, "an event from Redis does not parse");
                    continue;
                };
                let seq = self.epochs.lock().number(id, seq);
                hub.deliver(id, seq, kind, data.into());
            }
            tracing::warn!("the Redis pub/sub connection of the event streams was lost");
            self.sink.lock().await.take();
            stream = loop {
                let Some(hub) = self.hub.upgrade() else {
                    return;
                };
                match self.reconnect(&*hub).await {
                    Ok(Some(stream)) => break stream,
                    // Another task connected meanwhile and receives now.
                    Ok(None) => return,
                    Err(e) => {
                        tracing::debug!(error = %e, "cannot reconnect the event streams yet");
                        drop(hub);
                        tokio::time::sleep(Duration::from_secs(1)).await;
                    }
                }
            };
        }
    }

    /// Connects and subscribes every channel watched here; `None` when another
    /// task has connected already (its sink is then used to resubscribe).
    async fn reconnect(
        &self,
        hub: &dyn Deliver,
    ) -> Result<Option<::redis::aio::PubSubStream>, StoreError> {
        let unavailable = |e: ::redis::RedisError| StoreError::Unavailable(e.to_string());
        let names: Vec<String> = hub.watched_ids().into_iter().map(channel_name).collect();
        let mut slot = self.sink.lock().await;
        if let Some(sink) = slot.as_ref() {
            if !names.is_empty() {
                sink.clone().subscribe(names).await.map_err(unavailable)?;
            }
            return Ok(None);
        }
        let (mut sink, stream) = self.connect().await?.split();
        if !names.is_empty() {
            tokio::time::timeout(self.timeout, sink.subscribe(names))
                .await
                .map_err(|_| StoreError::Unavailable("Redis did not confirm".into()))?
                .map_err(unavailable)?;
        }
        *slot = Some(sink);
        Ok(Some(stream))
    }
}

/// No hub yet (the fan-out is made before the hub that holds it).
struct Nobody;

impl Deliver for Nobody {
    fn deliver(&self, _: SessionId, _: u64, _: Kind, _: Box<str>) {}
    fn watched_ids(&self) -> Vec<SessionId> {
        Vec::new()
    }
}

/// What the relay task shares with its [`Fanout`].
struct Relay {
    lost: Lost,
    queued_bytes: Arc<AtomicUsize>,
    watched: Watched,
    connection: ConnectionManager,
    ttl_ms: u64,
}

/// Marks `id` watched (see [`Fanout::watched`]).
fn remember(watched: &Watched, id: SessionId) {
    let mut watched = watched.lock();
    if watched.len() >= WATCHED_ENTRIES {
        watched.clear();
    }
    watched.insert(id);
}

/// Sends queued events in order: what has queued up goes as one pipeline (the
/// script loaded first, so that its `EVALSHA`s never miss), then its senders are
/// told. An event that reached no subscriber marks its session unwatched.
///
/// An event dropped (by a full queue or a failed pipeline) is not numbered, so no
/// reader could tell it is missing: the relay counts them per session and, in
/// front of the next pipeline, raises each session's counter by that many, so that
/// readers see them as a gap (`lagged`). A pipeline that ran but whose answer was
/// lost is counted too: a gap that is not one, never a doubled event. Events only
/// counted (unwatched) go the same way: `INCRBY`.
async fn relay(mut rx: mpsc::Receiver<Outgoing>, relay: Relay) {
    let Relay {
        lost,
        queued_bytes,
        watched,
        connection,
        ttl_ms,
    } = relay;
    let mut batch = Vec::with_capacity(RELAY_BATCH);
    while rx.recv_many(&mut batch, RELAY_BATCH).await > 0 {
        let gaps = std::mem::take(&mut *lost.lock());
        let mut pipe = ::redis::pipe();
        pipe.load_script(&PUBLISH).ignore();
        let count = |pipe: &mut ::redis::Pipeline, id: SessionId, n: u64| {
            pipe.cmd("INCRBY").arg(seq_key(id)).arg(n).ignore();
            pipe.cmd("PEXPIRE").arg(seq_key(id)).arg(ttl_ms).ignore();
        };
        for (id, n) in &gaps {
            count(&mut pipe, *id, *n);
        }
        for Outgoing { id, what, .. } in &batch {
            match what {
                What::Event { message, last } => {
                    let mut invocation = PUBLISH.key(seq_key(*id));
                    invocation
                        .arg(channel_name(*id))
                        .arg(message)
                        .arg(ttl_ms)
                        .arg(if *last { "1" } else { "0" });
                    pipe.invoke_script(&invocation);
                }
                What::Count(n) => count(&mut pipe, *id, *n),
            }
        }
        let sent: Result<Vec<(u64, u64)>, _> = pipe.query_async(&mut connection.clone()).await;
        match sent {
            Ok(answers) => {
                let published = batch.iter().filter_map(|o| match o.what {
                    What::Event { last, .. } => Some((o.id, last)),
                    What::Count(_) => None,
                });
                let mut watched = watched.lock();
                for ((id, last), (_, receivers)) in published.zip(answers) {
                    if receivers == 0 || last {
                        watched.remove(&id);
                    }
                }
            }
            Err(e) => {
                tracing::debug!(error = %e, events = batch.len(), "cannot publish events");
                let mut lost = lost.lock();
                for (id, n) in gaps {
                    *lost.entry(id).or_default() += n;
                }
                for Outgoing { id, what, .. } in &batch {
                    *lost.entry(*id).or_default() += match what {
                        What::Event { .. } => 1,
                        What::Count(n) => *n,
                    };
                }
            }
        }
        for Outgoing { numbered, what, .. } in batch.drain(..) {
            queued_bytes.fetch_sub(what.bytes(), Ordering::Relaxed);
            let _ = numbered.send(());
        }
    }
}

/// `seq \n kind \n data`.
fn parse(payload: &[u8]) -> Option<(u64, Kind, &str)> {
    let text = std::str::from_utf8(payload).ok()?;
    let (seq, rest) = text.split_once('\n')?;
    let (kind, data) = rest.split_once('\n')?;
    Some((seq.parse().ok()?, Kind::parse(kind)?, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fan-out whose Redis is not there: nothing leaves the queue but by failing.
    fn unreachable() -> Fanout {
        Fanout::new(
            "redis://127.0.0.1:1/0",
            Duration::from_secs(60),
            Duration::from_millis(200),
        )
        .expect("fan-out")
    }

    #[tokio::test(flavor = "current_thread")]
    async fn the_relay_queue_is_bounded_in_bytes() {
        let fanout = unreachable();
        let id = SessionId::new_v4();
        // Each a little under half of the bound, with its `kind \n` prefix.
        let half = "x".repeat(RELAY_QUEUE_BYTES / 2 - 64);
        // No await in between: the relay task has not run, the queue holds all.
        let _first = fanout.send(id, Kind::Observation, &half, false);
        let _second = fanout.send(id, Kind::Observation, &half, false);
        assert_eq!(fanout.lost.lock().get(&id), None, "two halves fit");
        let _third = fanout.send(id, Kind::Observation, &"x".repeat(200), false);
        assert_eq!(
            fanout.lost.lock().get(&id),
            Some(&1),
            "past the bound: dropped"
        );
        // Counting takes no bytes.
        let _count = fanout.count(id, 5);
        assert_eq!(fanout.lost.lock().get(&id), Some(&1));
    }

    #[tokio::test(flavor = "current_thread")]
    async fn one_event_larger_than_the_bound_still_goes_when_the_queue_is_empty() {
        let fanout = unreachable();
        let id = SessionId::new_v4();
        let large = "x".repeat(RELAY_QUEUE_BYTES + 1);
        let _first = fanout.send(id, Kind::Observation, &large, false);
        assert_eq!(fanout.lost.lock().get(&id), None);
    }

    #[test]
    fn a_counter_that_went_backwards_numbers_on() {
        let mut epochs = Epochs::default();
        let id = SessionId::new_v4();
        assert_eq!(epochs.number(id, 7), 7);
        assert_eq!(epochs.number(id, 8), 8);
        // Restarted at 1: numbered on from 8.
        assert_eq!(epochs.number(id, 1), 9);
        assert_eq!(epochs.number(id, 2), 10);
        // A gap within the new epoch stays a gap.
        assert_eq!(epochs.number(id, 5), 13);
    }
}
