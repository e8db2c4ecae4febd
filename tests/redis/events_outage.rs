//! The event stream across replicas when Redis goes away and comes back: a stream
//! held by one replica keeps delivering what the other answers, and what it missed
//! while its pub/sub connection was down is reported as `lagged`, never lost
//! silently or doubled.

use std::time::{Duration, Instant};

use reqwest::StatusCode;
use serde_json::{json, Value};
use tokio::sync::mpsc;

use crate::events::Stream;
use crate::helpers::{config, create, observation, two_replicas_on_persistent_redis};

/// `observation(step)` to `base`, sent again while Redis is unavailable (503, or
/// no answer) until it is answered 200.
async fn observe(client: &reqwest::Client, base: &str, id: &str, step: u64) {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        assert!(Instant::now() < deadline, "step {step}: no recovery");
        let r = client
            .post(format!("{base}/v1/sessions/{id}/observations"))
            .json(&observation(step, step % 5))
            .send()
            .await;
        match r.map(|r| r.status()) {
            Ok(StatusCode::OK) => return,
            Ok(StatusCode::SERVICE_UNAVAILABLE) | Err(_) => {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            Ok(other) => panic!("step {step}: {other}"),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_a_redis_outage_a_stream_on_the_other_replica_resumes_and_reports_its_gap() {
    let (mut redis, a, b, client) = two_replicas_on_persistent_redis().await;
    let id = create(&client, &a.base, &config()).await;
    let mut on_b = Stream::open(&reqwest::Client::new(), &b.base, &id, None).await;
    observe(&client, &a.base, &id, 1).await;
    let (n, kind, _) = on_b.next().await.expect("event");
    assert_eq!((n, kind.as_str()), (Some(1), "observation"));

    // The reader runs on its own, so that the stream is read during the outage too.
    let (tx, mut events) = mpsc::unbounded_channel();
    let reader = tokio::spawn(async move {
        while let Some(event) = on_b.next().await {
            if tx.send(event).is_err() {
                return;
            }
        }
    });

    redis.kill();
    // B's pub/sub connection is gone; its reconnection is refused until Redis is
    // back, and retried.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    redis.restart();

    // Observations through A until B's stream delivers one of them, then three
    // more, each of which B must deliver.
    let mut seen = Vec::new();
    let mut step = 1;
    let mut last = None;
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        assert!(
            Instant::now() < deadline,
            "B's stream delivered nothing after the outage: {seen:?}"
        );
        step += 1;
        observe(&client, &a.base, &id, step).await;
        let wait = tokio::time::sleep(Duration::from_millis(300));
        tokio::pin!(wait);
        loop {
            tokio::select! {
                event = events.recv() => seen.push(event.expect("B's stream stays open")),
                () = &mut wait => break,
            }
        }
        let delivered = seen.iter().any(|(_, kind, _)| kind == "observation");
        match last {
            None if delivered => last = Some(step + 3),
            Some(last) if step >= last => break,
            _ => {}
        }
    }
    let last = last.expect("set before the loop ends");
    while seen.last().map(|(_, _, data)| data["step"].clone()) != Some(json!(last)) {
        let event = tokio::time::timeout(Duration::from_secs(10), events.recv())
            .await
            .unwrap_or_else(|_| panic!("event of step {last} on B; got {seen:?}"))
            .expect("B's stream stays open");
        seen.push(event);
    }
    reader.abort();

    // Every event number after 1 is delivered once, in order, or counted by a
    // `lagged` before the next delivered one; event n is step n.
    let mut next = 2;
    for (n, kind, data) in &seen {
        match kind.as_str() {
            "lagged" => {
                let skipped = data["skipped"].as_u64().expect("skipped");
                assert!(skipped > 0, "{seen:?}");
                next += skipped;
            }
            "observation" => {
                assert_eq!(*n, Some(next), "in order, none doubled: {seen:?}");
                assert_eq!(data["step"], json!(next), "{seen:?}");
                next += 1;
            }
            other => panic!("unexpected {other}: {seen:?}"),
        }
    }
    assert_eq!(next, last + 1, "every event accounted for: {seen:?}");
    // The last three were posted once B delivered again: none of them is missed.
    let tail: Vec<Value> = seen
        .iter()
        .rev()
        .take(3)
        .map(|e| e.2["step"].clone())
        .collect();
    assert_eq!(
        tail,
        [json!(last), json!(last - 1), json!(last - 2)],
        "{seen:?}"
    );
}
