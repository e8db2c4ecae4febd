//! [`Hub`]: the event channels of the watched sessions and the count of open streams.
//!
//! A session is *watched* once a stream has been opened on it; from then until it
//! ends (deleted, expired) or its channel is evicted for another, each event of the
//! session is numbered and kept in the channel's ring, bounded by count and bytes.
//! A reader holds only a cursor into the ring ([`Subscription`]): publishing takes
//! the ring's lock for a push and never waits for a reader; a reader that falls
//! further behind than the ring reaches finds its events gone and is told how many
//! with `lagged`. Memory is bounded by the number of channels (at most
//! `--max-streams`, see [`Hub::open`]) times the ring's byte bound. An evicted
//! channel's numbering outlives it ([`Numbers`]), so that event numbers of a
//! session never restart.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Weak};

use parking_lot::{Mutex, RwLock};
use tokio::sync::watch;

pub(crate) use super::kind::Kind;
use super::numbers::{Numbers, Start};
use super::published::Published;
use super::redis::{Deliver, Fanout};
use super::settings::StreamSettings;
use crate::server::error::ApiError;
use crate::server::store::SessionId;
use crate::server::tenant::Tenant;
use crate::wire::{EndEvent, EndReason};

/// One numbered event: its JSON data is serialised once, whatever the readers.
#[derive(Debug)]
pub struct Event {
    pub seq: u64,
    pub kind: Kind,
    pub data: Box<str>,
}

/// The recent events of one session.
#[derive(Debug)]
struct Ring {
    events: VecDeque<Arc<Event>>,
    bytes: usize,
    /// The number the next event gets (events are numbered from 1).
    next_seq: u64,
    ended: bool,
}

/// One watched session.
#[derive(Debug)]
pub(crate) struct Channel {
    ring: Mutex<Ring>,
    /// The last number pushed: readers wait on its changes.
    latest: watch::Sender<u64>,
    /// With the Redis fan-out: subscribed, and the session's current number read.
    ready: tokio::sync::OnceCell<()>,
    /// Events numbered below this are not known here (see [`Start`]).
    known_from: u64,
}

impl Channel {
    fn new(start: Start) -> Self {
        Self {
            ring: Mutex::new(Ring {
                events: VecDeque::new(),
                bytes: 0,
                next_seq: start.next,
                ended: false,
            }),
            latest: watch::Sender::new(0),
            ready: tokio::sync::OnceCell::new(),
            known_from: start.known_from,
        }
    }

    /// Pushes an event numbered `seq` (`None`: the next number); one numbered below
    /// the next is a duplicate, ignored. Returns whether it was an `end`.
    fn push(&self, seq: Option<u64>, kind: Kind, data: Box<str>, bounds: &Bounds) -> bool {
        let mut ring = self.ring.lock();
        if ring.ended {
            return false;
        }
        let seq = seq.unwrap_or(ring.next_seq);
        if seq < ring.next_seq {
            return false;
        }
        ring.next_seq = seq + 1;
        ring.bytes += data.len();
        ring.events.push_back(Arc::new(Event { seq, kind, data }));
        while ring.events.len() > bounds.events
            || (ring.bytes > bounds.bytes && ring.events.len() > 1)
        {
            if let Some(old) = ring.events.pop_front() {
                ring.bytes -= old.data.len();
            }
        }
        let ended = kind == Kind::End;
        ring.ended = ended;
        drop(ring);
        self.latest.send_replace(seq);
        ended
    }

    /// Raises the next number to `next` (the Redis fan-out's count of the session's
    /// events so far).
    fn advance_to(&self, next: u64) {
        let mut ring = self.ring.lock();
        ring.next_seq = ring.next_seq.max(next);
    }

    fn readers(&self) -> usize {
        self.latest.receiver_count()
    }

    /// Bytes of event data held.
    fn bytes(&self) -> usize {
        self.ring.lock().bytes
    }
}

#[derive(Debug, Clone, Copy)]
struct Bounds {
    events: usize,
    bytes: usize,
}

/// Open streams, in all and per tenant.
#[derive(Debug, Default)]
struct Counts {
    total: usize,
    per_tenant: HashMap<Tenant, usize>,
}

/// The event channels of one server (see the module documentation).
pub struct Hub {
    channels: RwLock<HashMap<SessionId, Arc<Channel>>>,
    /// Without the Redis fan-out: the numbering of evicted channels. Taken while
    /// `channels` is held for writing, never the other way round.
    numbers: Mutex<Numbers>,
    counts: Mutex<Counts>,
    bounds: Bounds,
    max_streams: usize,
    max_streams_per_tenant: usize,
    /// How often an open stream checks that its session has not expired.
    expiry_check: std::time::Duration,
    /// The shortest time between two writes of a stream.
    coalesce: std::time::Duration,
    /// How long a stream's socket may accept nothing while an event waits.
    stall: std::time::Duration,
    /// With `--store redis`: events go through Redis, so that every replica's
    /// streams see them.
    fanout: Option<Fanout>,
}

impl std::fmt::Debug for Hub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hub")
            .field("channels", &self.channels.read().len())
            .field("fanout", &self.fanout.is_some())
            .finish_non_exhaustive()
    }
}

impl Hub {
    /// A hub with the bounds of `settings` for sessions that expire after `ttl`
    /// idle; `redis`: the URL of the shared store (and its call timeout), whose
    /// pub/sub carries the events between replicas.
    pub fn new(
        settings: &StreamSettings,
        ttl: std::time::Duration,
        redis: Option<(&str, std::time::Duration)>,
    ) -> Result<Arc<Self>, crate::server::store::StoreError> {
        let fanout = match redis {
            Some((url, timeout)) => Some(Fanout::new(url, ttl, timeout)?),
            None => None,
        };
        Ok(Arc::new_cyclic(|hub: &Weak<Hub>| {
            let hub: Weak<dyn Deliver> = hub.clone();
            let fanout = fanout.map(|f| f.with_hub(hub));
            Self {
                channels: RwLock::default(),
                numbers: Mutex::default(),
                counts: Mutex::default(),
                bounds: Bounds {
                    events: settings.buffer_events().max(1),
                    bytes: settings.buffer_bytes().max(1),
                },
                max_streams: settings.max_streams,
                max_streams_per_tenant: settings.max_streams_per_tenant,
                expiry_check: super::settings::expiry_check(ttl),
                coalesce: settings.coalesce(),
                stall: settings.stall(),
                fanout,
            }
        }))
    }

    /// Whether events of session `id` may have a reader: only then are they built.
    /// With the Redis fan-out, a reader may be on another replica: Redis is asked
    /// (see `redis::Fanout::watched`).
    pub async fn watched(&self, id: SessionId) -> bool {
        if self.channels.read().contains_key(&id) {
            return true;
        }
        match &self.fanout {
            Some(fanout) => fanout.watched(id).await,
            None => false,
        }
    }

    /// `n` events of session `id` that are not built, nobody watching: counted into
    /// the session's numbering, so that a later stream or resume sees them as a gap
    /// (with the Redis fan-out in Redis; in memory if its channel was evicted,
    /// [`Numbers`]).
    pub fn unbuilt(&self, id: SessionId, n: u64) -> Published {
        if n == 0 {
            return Published::done();
        }
        match &self.fanout {
            Some(fanout) => fanout.count(id, n),
            None => {
                self.numbers.lock().count(id, n);
                Published::done()
            }
        }
    }

    /// Publishes an event of session `id` with JSON `data`; never waits for a
    /// reader (the route waits on the [`Published`] for the event's number).
    pub fn publish(&self, id: SessionId, kind: Kind, data: String) -> Published {
        match &self.fanout {
            Some(fanout) => fanout.send(id, kind, &data, kind == Kind::End),
            None => {
                self.deliver(id, None, kind, data.into_boxed_str());
                Published::done()
            }
        }
    }

    /// Publishes what `make` builds as an event of session `id`, if it is watched
    /// ([`Hub::watched`]; only then is it built); if not, counts it
    /// ([`Hub::unbuilt`]).
    pub async fn publish_with<T: serde::Serialize>(
        &self,
        id: SessionId,
        kind: Kind,
        make: impl FnOnce() -> T,
    ) -> Published {
        if self.fanout.is_some() && !self.watched(id).await {
            return self.unbuilt(id, 1);
        }
        self.publish_built(id, kind, make)
    }

    /// Publishes `value` as an event of session `id` without asking Redis whether
    /// it is watched: the caller did ([`Hub::watched`]), or it is an `end` (which
    /// also deletes the session's event counter in Redis).
    pub fn publish_json(
        &self,
        id: SessionId,
        kind: Kind,
        value: &impl serde::Serialize,
    ) -> Published {
        self.publish_built(id, kind, || value)
    }

    /// Publishes what `make` builds: with the Redis fan-out always; in memory if
    /// `id` has a channel here, else (unbuilt) counts it for a later resume.
    fn publish_built<T: serde::Serialize>(
        &self,
        id: SessionId,
        kind: Kind,
        make: impl FnOnce() -> T,
    ) -> Published {
        // In memory and unwatched: counted if its channel was evicted, and looked
        // at again in case the channel was made meanwhile (which takes the count
        // under the same lock), so that no event goes unnumbered and uncounted.
        let here = || self.channels.read().contains_key(&id);
        if self.fanout.is_none() && !here() && (self.numbers.lock().count(id, 1) || !here()) {
            return Published::done();
        }
        match serde_json::to_string(&make()) {
            Ok(data) => self.publish(id, kind, data),
            Err(e) => {
                tracing::error!(error = %e, "cannot serialise an event");
                Published::done()
            }
        }
    }

    /// Session `id` is gone: its readers get `end` and their streams close.
    pub fn end(&self, id: SessionId, reason: EndReason) -> Published {
        self.numbers.lock().forget(id);
        self.publish_json(id, Kind::End, &EndEvent { reason })
    }

    /// Session `id` is gone as seen by this server alone (an expiry every replica
    /// notices by itself): `end` to this server's readers only.
    pub fn end_here(&self, id: SessionId, reason: EndReason) {
        if let Ok(data) = serde_json::to_string(&EndEvent { reason }) {
            self.deliver(id, None, Kind::End, data.into_boxed_str());
        }
    }

    /// Puts an event into the channel of `id`, if it is watched here; an `end`
    /// removes the channel.
    fn deliver(&self, id: SessionId, seq: Option<u64>, kind: Kind, data: Box<str>) {
        let Some(channel) = self.channels.read().get(&id).cloned() else {
            return;
        };
        if channel.push(seq, kind, data, &self.bounds) {
            self.remove(id, &channel);
        }
    }

    fn remove(&self, id: SessionId, channel: &Arc<Channel>) {
        let mut channels = self.channels.write();
        if channels.get(&id).is_some_and(|c| Arc::ptr_eq(c, channel)) {
            channels.remove(&id);
            drop(channels);
            if let Some(fanout) = &self.fanout {
                fanout.unsubscribe(id);
            }
        }
    }

    /// Opens a stream of session `id` for `tenant` (who must own it: the route
    /// checks), resuming after `last_event_id` when given. 429 past the stream
    /// limits; with the Redis fan-out, 503 when Redis cannot be reached.
    pub async fn open(
        self: &Arc<Self>,
        id: SessionId,
        tenant: &Tenant,
        last_event_id: Option<u64>,
    ) -> Result<Subscription, ApiError> {
        let permit = self.admit(tenant)?;
        let channel = self.channel(id);
        if let Some(fanout) = &self.fanout {
            if let Err(e) = channel
                .ready
                .get_or_try_init(|| async {
                    let count = fanout.subscribe(id).await?;
                    channel.advance_to(count + 1);
                    Ok::<_, crate::server::store::StoreError>(())
                })
                .await
            {
                self.remove(id, &channel);
                return Err(e.into());
            }
        }
        let rx = channel.latest.subscribe();
        let next = channel.ring.lock().next_seq;
        let (want, pending) = match last_event_id {
            None => (next, VecDeque::new()),
            // From a numbering this channel does not know (forgotten after an
            // eviction): how many events followed is not known.
            Some(last) if last.saturating_add(1) < channel.known_from => {
                (next, VecDeque::from([Out::Lagged(0)]))
            }
            // Events counted while the channel was evicted are not kept: `fill`
            // tells them as `lagged`.
            Some(last) if last < next => (last + 1, VecDeque::new()),
            // Ahead of anything numbered here: events numbered before this channel
            // existed (it was evicted and opened anew), so how many are gone is not
            // known.
            Some(_) => (next, VecDeque::from([Out::Lagged(0)])),
        };
        Ok(Subscription {
            channel,
            rx,
            want,
            pending,
            done: false,
            _permit: permit,
        })
    }

    /// The channel of `id`, made if need be; making one past `--max-streams`
    /// channels first drops those without readers (kept only for a resume), whose
    /// numbering [`Numbers`] keeps.
    fn channel(&self, id: SessionId) -> Arc<Channel> {
        if let Some(c) = self.channels.read().get(&id) {
            return Arc::clone(c);
        }
        let mut channels = self.channels.write();
        if let Some(c) = channels.get(&id) {
            return Arc::clone(c);
        }
        if channels.len() >= self.max_streams {
            let idle: Vec<SessionId> = channels
                .iter()
                .filter(|(_, c)| c.readers() == 0)
                .map(|(id, _)| *id)
                .collect();
            for idle in idle {
                let Some(evicted) = channels.remove(&idle) else {
                    continue;
                };
                match &self.fanout {
                    Some(fanout) => fanout.unsubscribe(idle),
                    None => {
                        let ring = evicted.ring.lock();
                        if !ring.ended {
                            let start = Start {
                                next: ring.next_seq,
                                known_from: evicted.known_from,
                            };
                            self.numbers.lock().keep(idle, start);
                        }
                    }
                }
            }
        }
        // With the Redis fan-out the numbering is Redis' (`advance_to`).
        let start = match self.fanout {
            Some(_) => Start::FIRST,
            None => self.numbers.lock().take(id),
        };
        let channel = Arc::new(Channel::new(start));
        channels.insert(id, Arc::clone(&channel));
        channel
    }

    /// A place for one more stream of `tenant`, under both limits.
    fn admit(self: &Arc<Self>, tenant: &Tenant) -> Result<Permit, ApiError> {
        let mut counts = self.counts.lock();
        if counts.total >= self.max_streams {
            return Err(ApiError::StreamLimit {
                limit: self.max_streams,
                per_tenant: false,
            });
        }
        let held = counts.per_tenant.get(tenant).copied().unwrap_or(0);
        if held >= self.max_streams_per_tenant {
            return Err(ApiError::StreamLimit {
                limit: self.max_streams_per_tenant,
                per_tenant: true,
            });
        }
        counts.total += 1;
        *counts.per_tenant.entry(tenant.clone()).or_default() += 1;
        Ok(Permit {
            hub: Arc::clone(self),
            tenant: tenant.clone(),
        })
    }

    /// How often an open stream checks that its session has not expired.
    pub fn expiry_check(&self) -> std::time::Duration {
        self.expiry_check
    }

    /// The shortest time between two writes of a stream (`--event-coalesce-ms`).
    pub fn coalesce(&self) -> std::time::Duration {
        self.coalesce
    }

    /// How long a stream's socket may accept nothing while an event waits for it
    /// (`--event-stall-secs`).
    pub fn stall(&self) -> std::time::Duration {
        self.stall
    }

    /// Open streams, all tenants.
    pub fn streams(&self) -> usize {
        self.counts.lock().total
    }

    /// Watched sessions (channels) held.
    pub fn channels(&self) -> usize {
        self.channels.read().len()
    }

    /// Bytes of event data held by every channel: at most `channels()` times
    /// `--event-buffer-bytes` (plus one event per channel, which is always kept).
    pub fn buffered_bytes(&self) -> usize {
        self.channels.read().values().map(|c| c.bytes()).sum()
    }
}

/// One stream's place under the limits; given back when the stream is dropped.
struct Permit {
    hub: Arc<Hub>,
    tenant: Tenant,
}

impl Drop for Permit {
    fn drop(&mut self) {
        let mut counts = self.hub.counts.lock();
        counts.total = counts.total.saturating_sub(1);
        if let Some(n) = counts.per_tenant.get_mut(&self.tenant) {
            *n -= 1;
            if *n == 0 {
                counts.per_tenant.remove(&self.tenant);
            }
        }
    }
}

/// What a reader is given next.
#[derive(Debug, Clone)]
pub enum Out {
    Event(Arc<Event>),
    /// This many events were dropped before the reader got them.
    Lagged(u64),
}

/// One reader's cursor into a channel.
pub struct Subscription {
    channel: Arc<Channel>,
    rx: watch::Receiver<u64>,
    /// The number of the next event this reader wants.
    want: u64,
    pending: VecDeque<Out>,
    /// The `end` was taken: nothing follows.
    done: bool,
    _permit: Permit,
}

impl Subscription {
    /// The next event if one is here already, without waiting.
    pub fn try_next(&mut self) -> Option<Out> {
        if self.pending.is_empty() && !self.done {
            self.rx.borrow_and_update();
            self.fill();
        }
        self.pending.pop_front()
    }

    /// Whether everything up to the `end` was taken: nothing follows.
    pub fn finished(&self) -> bool {
        self.done && self.pending.is_empty()
    }

    /// Completes once an event may have come since the last [`Self::try_next`].
    /// Cancel-safe.
    pub async fn changed(&mut self) {
        // The sender lives in the channel, which this holds: never an error.
        let _ = self.rx.changed().await;
    }

    /// Takes the next kept event from `want` on into `pending`, after a `lagged`
    /// for a gap before it. One at a time: a reader holds no event the ring has
    /// dropped but the one it is being given.
    fn fill(&mut self) {
        let ring = self.channel.ring.lock();
        // From the back: a reader that keeps up wants the newest one or two, and a
        // binary search would chase a pointer per step through the whole ring.
        let start = ring.events.len()
            - ring
                .events
                .iter()
                .rev()
                .take_while(|e| e.seq >= self.want)
                .count();
        if let Some(e) = ring.events.get(start) {
            if e.seq > self.want {
                self.pending.push_back(Out::Lagged(e.seq - self.want));
            }
            self.want = e.seq + 1;
            self.done |= e.kind == Kind::End;
            self.pending.push_back(Out::Event(Arc::clone(e)));
            return;
        }
        if !self.done && ring.next_seq > self.want {
            self.pending
                .push_back(Out::Lagged(ring.next_seq - self.want));
            self.want = ring.next_seq;
        }
        // Ended without an `end` this reader could still take.
        self.done |= ring.ended && self.pending.is_empty();
    }
}

impl Deliver for Hub {
    fn deliver(&self, id: SessionId, seq: u64, kind: Kind, data: Box<str>) {
        Hub::deliver(self, id, Some(seq), kind, data);
    }

    fn watched_ids(&self) -> Vec<SessionId> {
        self.channels.read().keys().copied().collect()
    }
}
