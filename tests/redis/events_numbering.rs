//! The numbering of a session's events with `--store redis`: the counter lives as
//! long as the session (not as its last event), goes with it, and a counter that
//! went backwards numbers on rather than having its events taken for duplicates;
//! a session that nobody watches publishes nothing, yet counts its events.

use std::time::Duration;

use serde_json::json;

use crate::events::{post, Stream};
use crate::helpers::{config, create, observation, CoaxServer, RedisServer};

async fn connection(redis: &RedisServer) -> redis::aio::MultiplexedConnection {
    redis::Client::open(redis.url())
        .expect("client")
        .get_multiplexed_async_connection()
        .await
        .expect("connection")
}

fn counter(id: &str) -> String {
    format!("coax:events:{id}:seq")
}

/// `PUBLISH` calls Redis has run so far (those of scripts included).
async fn publishes(redis: &RedisServer) -> u64 {
    let info: String = redis::cmd("INFO")
        .arg("commandstats")
        .query_async(&mut connection(redis).await)
        .await
        .expect("INFO");
    info.lines()
        .find_map(|l| l.strip_prefix("cmdstat_publish:calls="))
        .map_or(0, |rest| {
            rest.split(',').next().expect("calls").parse().expect("n")
        })
}

#[tokio::test]
async fn a_session_used_without_events_for_longer_than_the_ttl_keeps_its_numbering() {
    let redis = RedisServer::start();
    let a = CoaxServer::start_with_env(&redis.url(), &[("COAX_SESSION_TTL_SECS", "2")]).await;
    let client = reqwest::Client::new();
    let id = create(&client, &a.base, &config()).await;
    let mut stream = Stream::open(&client, &a.base, &id, None).await;
    let obs = format!("{}/v1/sessions/{id}/observations", a.base);
    post(&client, obs.clone(), &observation(1, 1)).await;
    let (n, _, _) = stream.next().await.expect("event");
    assert_eq!(n, Some(1));
    // Kept alive by reads, with no event, for longer than one TTL.
    for _ in 0..12 {
        tokio::time::sleep(Duration::from_millis(250)).await;
        let r = client
            .get(format!("{}/v1/sessions/{id}", a.base))
            .send()
            .await
            .expect("get");
        assert_eq!(r.status(), reqwest::StatusCode::OK);
    }
    post(&client, obs, &observation(2, 2)).await;
    let (n, kind, data) = stream.next().await.expect("event");
    assert_eq!((n, kind.as_str()), (Some(2), "observation"));
    assert_eq!(data["step"], json!(2));
}

#[tokio::test]
async fn the_event_counter_goes_with_its_session() {
    let redis = RedisServer::start();
    let a = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::new();
    let id = create(&client, &a.base, &config()).await;
    let obs = format!("{}/v1/sessions/{id}/observations", a.base);
    post(&client, obs, &observation(1, 1)).await;
    let mut conn = connection(&redis).await;
    let exists = |conn: &mut redis::aio::MultiplexedConnection| {
        let mut conn = conn.clone();
        let key = counter(&id);
        async move {
            redis::cmd("EXISTS")
                .arg(key)
                .query_async::<u64>(&mut conn)
                .await
                .expect("EXISTS")
        }
    };
    assert_eq!(exists(&mut conn).await, 1, "counted while nobody watches");
    let r = client
        .delete(format!("{}/v1/sessions/{id}", a.base))
        .send()
        .await
        .expect("delete");
    assert_eq!(r.status(), reqwest::StatusCode::NO_CONTENT);
    assert_eq!(exists(&mut conn).await, 0, "deleted with the session");
}

#[tokio::test]
async fn a_counter_that_went_backwards_numbers_on_instead_of_dropping_events() {
    let redis = RedisServer::start();
    let a = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::new();
    let id = create(&client, &a.base, &config()).await;
    let mut stream = Stream::open(&client, &a.base, &id, None).await;
    let obs = format!("{}/v1/sessions/{id}/observations", a.base);
    for step in 1..=2 {
        post(&client, obs.clone(), &observation(step, step)).await;
        let (n, _, _) = stream.next().await.expect("event");
        assert_eq!(n, Some(step));
    }
    // Redis loses the counter (a failover to a replica that lagged, say).
    let () = redis::cmd("DEL")
        .arg(counter(&id))
        .query_async(&mut connection(&redis).await)
        .await
        .expect("DEL");
    post(&client, obs, &observation(3, 3)).await;
    let (n, kind, data) = stream.next().await.expect("event");
    assert_eq!((n, kind.as_str()), (Some(3), "observation"));
    assert_eq!(data["step"], json!(3));
}

#[tokio::test]
async fn an_unwatched_session_publishes_nothing_and_a_later_stream_counts_what_it_missed() {
    let redis = RedisServer::start();
    let a = CoaxServer::start(&redis.url()).await;
    let b = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::new();
    let id = create(&client, &a.base, &config()).await;
    let obs = |base: &str| format!("{base}/v1/sessions/{id}/observations");
    for step in 1..=3 {
        post(&client, obs(&a.base), &observation(step, step)).await;
    }
    let batch = json!({"observations": [observation(4, 4), observation(5, 0)]});
    post(&client, obs(&b.base), &batch).await;
    let plan =
        json!({"mode": "probe", "state": observation(6, 1)["state"], "horizon": 2, "hold": 5});
    post(&client, format!("{}/v1/sessions/{id}/plan", a.base), &plan).await;
    assert_eq!(
        publishes(&redis).await,
        0,
        "nobody watches: nothing is published"
    );

    // A resume after event 2 on the other replica: events 3 to 6 were counted.
    let mut stream = Stream::open(&client, &b.base, &id, Some(2)).await;
    let (n, kind, data) = stream.next().await.expect("lagged");
    assert_eq!(
        (n, kind.as_str(), data),
        (None, "lagged", json!({"skipped": 4}))
    );
    // The first request after the stream opened, on the replica without it, is
    // published, under the next number.
    post(&client, obs(&a.base), &observation(7, 2)).await;
    let (n, kind, data) = stream.next().await.expect("event");
    assert_eq!((n, kind.as_str()), (Some(7), "observation"));
    assert_eq!(data["step"], json!(7));
    assert_eq!(publishes(&redis).await, 1);
}
