//! `RedisStore` through the `SessionStore` trait, against a real Redis.

use std::sync::Arc;
use std::time::Duration;

use coax::server::redis_codec::{decode, encode_state};
use coax::server::{
    ListPage, Record, RedisStore, SessionStore, SessionSummary, StoreError, StoredRecord, Tenant,
};
use coax::wire;
use coax::Limits;

use crate::helpers::{config, model_session, observation, RedisServer};

fn store(redis: &RedisServer, ttl: Duration, max_sessions: usize) -> Arc<dyn SessionStore> {
    Arc::new(
        RedisStore::new(
            &redis.url(),
            Limits::default(),
            ttl,
            max_sessions,
            Duration::from_millis(500),
        )
        .expect("store"),
    )
}

fn record() -> Record {
    let config: wire::SessionConfig = serde_json::from_value(config()).expect("config");
    Record::new(
        std::sync::Arc::new(config),
        model_session(&crate::helpers::config()),
        // Not the open tenant, so that every round trip also carries the owner.
        Tenant::new("team-a"),
    )
}

fn model_observation(step: u64, k: u64) -> coax::model::Observation {
    let o: wire::Observation = serde_json::from_value(observation(step, k)).expect("obs");
    o.validate("", &Limits::default()).expect("valid")
}

#[test]
fn the_stored_state_keeps_every_bit_of_the_belief() {
    let mut r = record();
    let batch: Vec<_> = (1..=7).map(|k| model_observation(k, k)).collect();
    r.session.observe(&batch).expect("applied");
    let stored = StoredRecord::from(&r);
    let config = serde_json::to_vec(&stored.config).expect("json");
    let back = decode(&config, &encode_state(&stored.state)).expect("decode");
    assert_eq!(back, stored);
    let restored = back.restore(&Limits::default()).expect("restore");
    assert_eq!(restored, r);
}

#[test]
fn a_corrupt_state_is_refused_not_misread() {
    let stored = StoredRecord::from(&record());
    let config = serde_json::to_vec(&stored.config).expect("json");
    let mut state = encode_state(&stored.state);
    state.pop();
    assert!(matches!(
        decode(&config, &state),
        Err(StoreError::Backend(_))
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_updates_from_two_stores_on_one_redis_lose_none() {
    let redis = RedisServer::start();
    let a = store(&redis, Duration::from_secs(60), 100);
    let b = store(&redis, Duration::from_secs(60), 100);
    let id = a.create(record()).await.expect("created");
    let tasks: Vec<_> = (0..48)
        .map(|i| {
            let store = Arc::clone(if i % 2 == 0 { &a } else { &b });
            tokio::spawn(async move {
                store
                    .update(id, |r| {
                        // A pure function of the record it is given: a retry after
                        // a conflict computes the step afresh.
                        let next = r.session.last_applied().map_or(1, |l| l.step + 1);
                        r.session.observe(&[model_observation(next, next % 5)])
                    })
                    .await
                    .expect("store")
                    .expect("applied")
            })
        })
        .collect();
    for t in tasks {
        t.await.expect("task");
    }
    let got = b.get(id).await.expect("live");
    assert_eq!(got.session.observations(), 48);
    let mut serial = record();
    serial.created = got.created;
    for step in 1..=48 {
        serial
            .session
            .observe(&[model_observation(step, step % 5)])
            .expect("applies");
    }
    assert_eq!(got, serial, "the same as applying every update in turn");
}

#[tokio::test]
async fn a_failed_update_writes_nothing() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_secs(60), 100);
    let id = s.create(record()).await.expect("created");
    let before = s.get(id).await.expect("live");
    let result = s
        .update(id, |r| {
            r.session.observe(&[model_observation(1, 0)])?;
            Err::<(), _>(coax::model::SessionError::ConflictingRetry { step: 1 })
        })
        .await
        .expect("store");
    assert!(result.is_err());
    assert_eq!(s.get(id).await.expect("live"), before);
}

#[tokio::test]
async fn the_session_limit_holds_and_deleted_or_expired_sessions_free_their_place() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_millis(400), 2);
    let first = s.create(record()).await.expect("1");
    s.create(record()).await.expect("2");
    assert_eq!(s.live_sessions(), 2);
    assert_eq!(s.create(record()).await, Err(StoreError::Full { limit: 2 }));
    s.delete(first).await.expect("deleted");
    assert_eq!(s.get(first).await, Err(StoreError::NotFound(first)));
    assert_eq!(s.delete(first).await, Err(StoreError::NotFound(first)));
    let third = s.create(record()).await.expect("a place was freed");
    tokio::time::sleep(Duration::from_millis(900)).await;
    assert_eq!(
        s.get(third).await,
        Err(StoreError::NotFound(third)),
        "expired"
    );
    s.create(record())
        .await
        .expect("expired sessions free their place");
}

#[tokio::test]
async fn a_session_in_use_does_not_expire() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_millis(600), 10);
    let id = s.create(record()).await.expect("created");
    for _ in 0..6 {
        tokio::time::sleep(Duration::from_millis(200)).await;
        s.get(id).await.expect("still live");
    }
}

#[tokio::test]
async fn an_unreachable_redis_is_unavailable_quickly_and_service_resumes() {
    let mut redis = RedisServer::start_persistent();
    let s = store(&redis, Duration::from_secs(60), 10);
    let original = record();
    let id = s.create(original.clone()).await.expect("created");
    redis.kill();
    let started = std::time::Instant::now();
    assert!(matches!(s.ping().await, Err(StoreError::Unavailable(_))));
    assert!(matches!(s.get(id).await, Err(StoreError::Unavailable(_))));
    assert!(
        started.elapsed() < Duration::from_secs(3),
        "bounded by the store timeout"
    );
    redis.restart();
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while s.ping().await.is_err() {
        assert!(std::time::Instant::now() < deadline, "no reconnect");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(s.get(id).await.expect("kept"), original);
}

/// A session written before several-model beliefs and the speed band existed: its
/// stored configuration has `human.model` as a single name and no `robot.speed`.
#[tokio::test]
async fn a_session_stored_before_models_and_speed_bands_loads_and_applies_as_before() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_secs(60), 10);
    let id = s.create(record()).await.expect("created");
    let mut old: serde_json::Value = serde_json::to_value(&*record().config).expect("json");
    old["robot"]
        .as_object_mut()
        .expect("robot")
        .remove("speed")
        .expect("the new field is written");
    assert_eq!(old["human"]["model"], "features");
    let client = redis::Client::open(redis.url()).expect("client");
    let mut conn = client
        .get_multiplexed_async_connection()
        .await
        .expect("connection");
    let () = redis::cmd("HSET")
        .arg(format!("coax:session:{id}"))
        .arg("c")
        .arg(old.to_string())
        .query_async(&mut conn)
        .await
        .expect("HSET");
    // A fresh store has no cached configuration: it parses the old one.
    let fresh = store(&redis, Duration::from_secs(60), 10);
    let loaded = fresh.get(id).await.expect("the old record loads");
    assert_eq!(loaded.session, record().session);
    fresh
        .update(id, |r| r.session.observe(&[model_observation(1, 0)]))
        .await
        .expect("store")
        .expect("applies");
    let mut expected = record();
    expected
        .session
        .observe(&[model_observation(1, 0)])
        .expect("applies");
    assert_eq!(
        fresh.get(id).await.expect("live").session.belief(),
        expected.session.belief()
    );
}

#[tokio::test]
async fn a_corrupt_version_field_is_a_backend_failure_not_a_retryable_outage() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_secs(60), 10);
    let id = s.create(record()).await.expect("created");
    let client = redis::Client::open(redis.url()).expect("url");
    let mut conn = client
        .get_multiplexed_async_connection()
        .await
        .expect("connect");
    let _: i64 = redis::cmd("HSET")
        .arg(format!("coax:session:{id}"))
        .arg("v")
        .arg("not-a-number")
        .query_async(&mut conn)
        .await
        .expect("corrupt the version");
    // A 500 (logged), not a 503 that tells the client to retry something that
    // stays corrupt.
    assert!(
        matches!(s.get(id).await, Err(StoreError::Backend(_))),
        "{:?}",
        s.get(id).await
    );
}

async fn config_set(redis: &RedisServer, name: &str, value: &str) {
    let client = redis::Client::open(redis.url()).expect("url");
    let mut conn = client
        .get_multiplexed_async_connection()
        .await
        .expect("connect");
    let _: String = redis::cmd("CONFIG")
        .arg("SET")
        .arg(name)
        .arg(value)
        .query_async(&mut conn)
        .await
        .expect("CONFIG SET");
}

async fn keys(redis: &RedisServer) -> (usize, usize) {
    let client = redis::Client::open(redis.url()).expect("url");
    let mut conn = client
        .get_multiplexed_async_connection()
        .await
        .expect("connect");
    let sessions: Vec<String> = redis::cmd("KEYS")
        .arg("coax:session:*")
        .query_async(&mut conn)
        .await
        .expect("KEYS");
    let indexed: usize = redis::cmd("ZCARD")
        .arg("coax:sessions")
        .query_async(&mut conn)
        .await
        .expect("ZCARD");
    (sessions.len(), indexed)
}

#[tokio::test]
async fn a_redis_out_of_memory_is_unavailable_and_half_writes_nothing() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_secs(60), 100_000);
    let id = s.create(record()).await.expect("created");
    config_set(&redis, "maxmemory-policy", "noeviction").await;
    // Just above what Redis uses now: the next few writes fill it.
    config_set(&redis, "maxmemory", "1").await;
    let refused = s.create(record()).await;
    assert!(
        matches!(refused, Err(StoreError::Unavailable(_))),
        "{refused:?}"
    );
    let observed = s
        .update(id, |r| {
            r.session.observe(&[model_observation(1, 0)]).map(|_| ())
        })
        .await;
    assert!(
        matches!(observed, Err(StoreError::Unavailable(_))),
        "{observed:?}"
    );
    // Nothing half-written: every indexed session exists and none has changed.
    assert_eq!(keys(&redis).await, (1, 1));
    assert_eq!(s.get(id).await.expect("readable").session.observations(), 0);
    // Deleting still works (it frees memory), and service resumes with room.
    config_set(&redis, "maxmemory", "0").await;
    s.create(record()).await.expect("room again");
    assert_eq!(keys(&redis).await, (2, 2));
}

#[tokio::test]
async fn an_evicting_redis_fails_readiness_and_start_up() {
    let redis = RedisServer::start();
    config_set(&redis, "maxmemory-policy", "allkeys-lru").await;
    let s = store(&redis, Duration::from_secs(60), 100);
    let e = s.ping().await.expect_err("an evicting Redis is not ready");
    assert!(e.to_string().contains("noeviction"), "{e}");
    let mut settings = coax::server::ServerSettings::defaults();
    settings.bind = "127.0.0.1:0".parse().expect("addr");
    settings.store = redis.url().parse().expect("url");
    let refused = coax::server::Application::build(&settings).await;
    let e = refused.err().expect("start-up is refused");
    assert!(
        e.to_string().contains("maxmemory-policy allkeys-lru"),
        "{e}"
    );
    config_set(&redis, "maxmemory-policy", "noeviction").await;
    s.ping().await.expect("ready");
}

#[tokio::test]
async fn the_per_tenant_limit_is_counted_in_redis_across_replicas() {
    let redis = RedisServer::start();
    let replica = |_: ()| {
        Arc::new(
            RedisStore::new(
                &redis.url(),
                Limits::default(),
                Duration::from_secs(60),
                100,
                Duration::from_millis(500),
            )
            .expect("store")
            .with_tenant_limit(Some(2)),
        ) as Arc<dyn SessionStore>
    };
    let (a, b) = (replica(()), replica(()));
    assert!(a.counts_tenant_sessions());
    let first = a.create(record()).await.expect("1");
    b.create(record())
        .await
        .expect("2, through the other replica");
    let refused = a.create(record()).await;
    assert!(
        matches!(refused, Err(StoreError::TenantFull { limit: 2, retry_after }) if (1..=60).contains(&retry_after)),
        "{refused:?}"
    );
    // Another tenant has its own count.
    let mut other = record();
    other.tenant = Tenant::new("team-b");
    a.create(other).await.expect("team-b");
    // A delete through B frees the place at once, for A too.
    b.delete(first).await.expect("deleted");
    a.create(record()).await.expect("a place was freed");
    // And the refusal is the API's 429 with Retry-After.
    let api: coax::server::ApiError = StoreError::TenantFull {
        limit: 2,
        retry_after: 7,
    }
    .into();
    assert_eq!(api.status(), axum::http::StatusCode::TOO_MANY_REQUESTS);
}

fn record_of(tenant: &str) -> Record {
    let mut r = record();
    r.tenant = Tenant::new(tenant);
    r
}

/// Every page of `tenant`'s listing, `limit` at a time.
async fn list_all(
    store: &Arc<dyn SessionStore>,
    tenant: &str,
    limit: usize,
) -> Vec<SessionSummary> {
    let tenant = Tenant::new(tenant);
    let mut out = Vec::new();
    let mut after = None;
    loop {
        let page = store
            .list(&tenant, ListPage { limit, after })
            .await
            .expect("listed");
        assert!(page.sessions.len() <= limit);
        after = page.sessions.last().map(SessionSummary::cursor);
        out.extend(page.sessions);
        if !page.more {
            return out;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_listing_pages_a_tenants_sessions_newest_first_across_stores() {
    let redis = RedisServer::start();
    let a = store(&redis, Duration::from_secs(60), 100);
    let b = store(&redis, Duration::from_secs(60), 100);
    let mut mine = Vec::new();
    for i in 0..9u64 {
        let mut r = record_of("team-a");
        // Three sessions share each creation ms: ties are ordered by id.
        r.created = std::time::UNIX_EPOCH + Duration::from_millis(1_800_000_000_000 + i / 3);
        let via = if i % 2 == 0 { &a } else { &b };
        mine.push((r.created, via.create(r).await.expect("created")));
        b.create(record_of("team-b")).await.expect("created");
    }
    let id = mine[4].1;
    a.update(id, |r| {
        r.session.observe(&[model_observation(6, 1)]).map(|_| ())
    })
    .await
    .expect("store")
    .expect("observed");
    mine.sort_by(|x, y| y.cmp(x));
    for limit in [1, 2, 4, 50] {
        let listed = list_all(&b, "team-a", limit).await;
        let ids: Vec<_> = listed.iter().map(|s| (s.created, s.id)).collect();
        assert_eq!(ids, mine, "limit {limit}");
    }
    let listed = list_all(&a, "team-a", 50).await;
    let observed = listed.iter().find(|s| s.id == id).expect("listed");
    assert_eq!((observed.steps, observed.last_step), (1, Some(6)));
    let idle = listed.iter().find(|s| s.id != id).expect("another");
    assert_eq!((idle.steps, idle.last_step), (0, None));
    let left = observed
        .expires
        .duration_since(std::time::SystemTime::now())
        .expect("in the future");
    assert!(
        left > Duration::from_secs(55) && left <= Duration::from_secs(60),
        "{left:?}"
    );
    assert_eq!(list_all(&a, "team-b", 4).await.len(), 9);
    assert!(list_all(&a, "team-c", 4).await.is_empty());
    // A deleted session leaves the listing at once, on every store.
    a.delete(id).await.expect("deleted");
    assert!(list_all(&b, "team-a", 3).await.iter().all(|s| s.id != id));
    assert_eq!(list_all(&b, "team-a", 3).await.len(), 8);
    // The creation time survives the store.
    let restored = b.get(mine[0].1).await.expect("found");
    assert_eq!(restored.created, mine[0].0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_expired_session_leaves_the_listing() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_millis(300), 100);
    s.create(record_of("team-a")).await.expect("created");
    assert_eq!(list_all(&s, "team-a", 10).await.len(), 1);
    tokio::time::sleep(Duration::from_millis(600)).await;
    let kept = s.create(record_of("team-a")).await.expect("created");
    let listed = list_all(&s, "team-a", 10).await;
    assert_eq!(listed.iter().map(|x| x.id).collect::<Vec<_>>(), [kept]);
}

/// What Redis runs while `list` runs (scripts' commands included, by `MONITOR`).
async fn commands_of_a_listing(
    redis: &RedisServer,
    store: &Arc<dyn SessionStore>,
    tenant: &str,
) -> (Vec<SessionSummary>, Vec<String>) {
    use futures_util::StreamExt;
    let client = redis::Client::open(redis.url()).expect("client");
    let mut monitor = client
        .get_async_monitor()
        .await
        .expect("monitor")
        .into_on_message::<String>();
    let listed = list_all(store, tenant, 50).await;
    let marker = "coax-test-listing-done";
    let _: String = redis::cmd("ECHO")
        .arg(marker)
        .query_async(&mut client.get_multiplexed_async_connection().await.expect("c"))
        .await
        .expect("ECHO");
    let mut seen = Vec::new();
    while let Some(line) = tokio::time::timeout(Duration::from_secs(5), monitor.next())
        .await
        .expect("MONITOR")
    {
        if line.contains(marker) {
            break;
        }
        seen.push(line);
    }
    (listed, seen)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_listing_reads_each_sessions_summary_not_its_belief() {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_secs(60), 100);
    let mut ids = Vec::new();
    for _ in 0..3 {
        ids.push(s.create(record_of("team-a")).await.expect("created"));
    }
    s.update(ids[1], |r| {
        r.session.observe(&[model_observation(4, 1)]).map(|_| ())
    })
    .await
    .expect("store")
    .expect("observed");
    let (listed, commands) = commands_of_a_listing(&redis, &s, "team-a").await;
    assert_eq!(listed.len(), 3);
    let observed = listed.iter().find(|x| x.id == ids[1]).expect("listed");
    assert_eq!((observed.steps, observed.last_step), (1, Some(4)));
    let reads: Vec<&String> = commands
        .iter()
        .filter(|c| c.contains("\"coax:session:"))
        .collect();
    assert!(
        reads.iter().any(|c| c.contains("\"HGET\"")),
        "MONITOR shows the listing's reads: {commands:?}"
    );
    assert!(
        reads.iter().all(|c| !c.ends_with("\"s\"")),
        "the listing read a whole state (belief included): {reads:?}"
    );
}

/// A Redis server, its store, a session of tenant a observed once (step 3), and a
/// connection to look at what it wrote.
async fn a_session_observed_once() -> (
    RedisServer,
    Arc<dyn SessionStore>,
    coax::server::SessionId,
    redis::aio::MultiplexedConnection,
) {
    let redis = RedisServer::start();
    let s = store(&redis, Duration::from_secs(60), 100);
    let id = s.create(record_of("team-a")).await.expect("created");
    s.update(id, |r| {
        r.session.observe(&[model_observation(3, 1)]).map(|_| ())
    })
    .await
    .expect("store")
    .expect("observed");
    let conn = redis::Client::open(redis.url())
        .expect("client")
        .get_multiplexed_async_connection()
        .await
        .expect("connection");
    (redis, s, id, conn)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_written_before_the_summary_field_lists_as_before() {
    let (redis, s, id, mut conn) = a_session_observed_once().await;
    // The previous version wrote no `h`.
    let removed: u64 = redis::cmd("HDEL")
        .arg(format!("coax:session:{id}"))
        .arg("h")
        .query_async(&mut conn)
        .await
        .expect("HDEL");
    assert_eq!(removed, 1);
    let listed = list_all(&s, "team-a", 10).await;
    assert_eq!(
        listed
            .iter()
            .map(|x| (x.id, x.steps, x.last_step))
            .collect::<Vec<_>>(),
        [(id, 1, Some(3))]
    );
    // Its next write adds the summary.
    s.update(id, |r| {
        r.session.observe(&[model_observation(4, 1)]).map(|_| ())
    })
    .await
    .expect("store")
    .expect("observed");
    let (listed, commands) = commands_of_a_listing(&redis, &s, "team-a").await;
    assert_eq!((listed[0].steps, listed[0].last_step), (2, Some(4)));
    assert!(
        commands.iter().all(|c| !c.ends_with("\"s\"")),
        "{commands:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_of_format_3_without_the_summary_lists_and_loads() {
    let (_redis, s, id, mut conn) = a_session_observed_once().await;
    let before = s.get(id).await.expect("live");
    let key = format!("coax:session:{id}");
    let (head, state): (Vec<u8>, Vec<u8>) = redis::cmd("HMGET")
        .arg(&key)
        .arg("h")
        .arg("s")
        .query_async(&mut conn)
        .await
        .expect("HMGET");
    // Format 3, as written before |Φ|, the residual state and `h`: the head with
    // its format byte, then the belief alone.
    let phi = u32::from_le_bytes(state[head.len()..head.len() + 4].try_into().expect("|Φ|"));
    let mut old = head.clone();
    old[0] = 3;
    old.extend_from_slice(&state[head.len() + 4..head.len() + 4 + 8 * phi as usize]);
    let () = redis::pipe()
        .cmd("HSET")
        .arg(&key)
        .arg("s")
        .arg(old)
        .ignore()
        .cmd("HDEL")
        .arg(&key)
        .arg("h")
        .ignore()
        .query_async(&mut conn)
        .await
        .expect("rewritten");
    let listed = list_all(&s, "team-a", 10).await;
    assert_eq!(
        listed
            .iter()
            .map(|x| (x.id, x.steps, x.last_step))
            .collect::<Vec<_>>(),
        [(id, 1, Some(3))]
    );
    let back = s.get(id).await.expect("loads");
    assert_eq!(back.session.belief(), before.session.belief());
    assert_eq!(back.session.observations(), 1);
    assert_eq!(back.session.last_applied(), before.session.last_applied());
}
