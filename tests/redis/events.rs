//! The event stream on two replicas of one Redis: a stream held by one replica sees
//! what the other answers, with the same event numbers.

use std::time::Duration;

use serde_json::{json, Value};

use crate::helpers::{config, create, observation, CoaxServer, RedisServer};

/// An event stream read over HTTP.
pub(crate) struct Stream {
    response: reqwest::Response,
    buffer: String,
}

impl Stream {
    pub(crate) async fn open(
        client: &reqwest::Client,
        base: &str,
        id: &str,
        last: Option<u64>,
    ) -> Self {
        let mut request = client.get(format!("{base}/v1/sessions/{id}/events"));
        if let Some(last) = last {
            request = request.header("last-event-id", last.to_string());
        }
        let response = request.send().await.expect("stream");
        assert_eq!(response.status(), reqwest::StatusCode::OK);
        Self {
            response,
            buffer: String::new(),
        }
    }

    /// The next event as `(id, event, data)`, comments skipped; `None` at the end.
    pub(crate) async fn next(&mut self) -> Option<(Option<u64>, String, Value)> {
        loop {
            if let Some(end) = self.buffer.find("\n\n") {
                let block: String = self.buffer.drain(..end + 2).collect();
                let (mut id, mut event, mut data) = (None, None, String::new());
                for line in block.lines() {
                    if let Some(v) = line.strip_prefix("id:") {
                        id = v.trim().parse().ok();
                    } else if let Some(v) = line.strip_prefix("event:") {
                        event = Some(v.trim().to_string());
                    } else if let Some(v) = line.strip_prefix("data:") {
                        data.push_str(v.trim_start());
                    }
                }
                if let Some(event) = event {
                    return Some((id, event, serde_json::from_str(&data).expect("JSON")));
                }
                continue;
            }
            let chunk = tokio::time::timeout(Duration::from_secs(10), self.response.chunk())
                .await
                .expect("an event within 10 s")
                .expect("stream")?;
            self.buffer
                .push_str(std::str::from_utf8(&chunk).expect("utf-8"));
        }
    }
}

pub(crate) async fn post(client: &reqwest::Client, url: String, body: &Value) -> Value {
    let r = client.post(url).json(body).send().await.expect("post");
    assert!(r.status().is_success(), "{}", r.status());
    r.json().await.expect("json")
}

#[tokio::test]
async fn a_stream_on_one_replica_sees_what_the_other_answers_with_the_same_numbers() {
    let redis = RedisServer::start();
    let a = CoaxServer::start(&redis.url()).await;
    let b = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::new();
    let id = create(&client, &a.base, &config()).await;
    let mut on_b = Stream::open(&client, &b.base, &id, None).await;

    let obs = |base: &str| format!("{base}/v1/sessions/{id}/observations");
    let first = post(&client, obs(&a.base), &observation(1, 1)).await;
    post(&client, obs(&b.base), &observation(2, 2)).await;
    let plan =
        json!({"mode": "probe", "state": observation(3, 3)["state"], "horizon": 2, "hold": 5});
    let planned = post(&client, format!("{}/v1/sessions/{id}/plan", a.base), &plan).await;

    let (n, kind, data) = on_b.next().await.expect("event");
    assert_eq!((n, kind.as_str()), (Some(1), "observation"));
    assert_eq!(data["belief"], first["belief"]);
    let (n, _, data) = on_b.next().await.expect("event");
    assert_eq!((n, data["step"].clone()), (Some(2), json!(2)));
    let (n, kind, data) = on_b.next().await.expect("event");
    assert_eq!((n, kind.as_str()), (Some(3), "plan"));
    assert_eq!(data["actions"], planned["actions"]);

    // Resuming on the other replica: it kept nothing of events 2 and 3 (it watched
    // none), so `lagged` says how many; then both see event 4 under one number.
    let mut on_a = Stream::open(&client, &a.base, &id, Some(1)).await;
    let (n, kind, data) = on_a.next().await.expect("lagged");
    assert_eq!(
        (n, kind.as_str(), data),
        (None, "lagged", json!({"skipped": 2}))
    );
    post(&client, obs(&a.base), &observation(4, 4)).await;
    for stream in [&mut on_a, &mut on_b] {
        let (n, _, data) = stream.next().await.expect("event");
        assert_eq!((n, data["step"].clone()), (Some(4), json!(4)));
    }

    let r = client
        .delete(format!("{}/v1/sessions/{id}", b.base))
        .send()
        .await
        .expect("delete");
    assert_eq!(r.status(), reqwest::StatusCode::NO_CONTENT);
    for stream in [&mut on_a, &mut on_b] {
        let (n, kind, data) = stream.next().await.expect("end");
        assert_eq!(
            (n, kind.as_str(), data),
            (Some(5), "end", json!({"reason": "deleted"}))
        );
        assert!(stream.next().await.is_none(), "closed after end");
    }
}

/// Requests sent one after another, each to the other replica: their events are
/// numbered in the order they were answered, whichever replica answered them.
#[tokio::test]
async fn events_of_requests_sent_in_turn_to_two_replicas_are_numbered_in_that_order() {
    let redis = RedisServer::start();
    let a = CoaxServer::start(&redis.url()).await;
    let b = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::new();
    let id = create(&client, &a.base, &config()).await;
    let mut stream = Stream::open(&client, &a.base, &id, None).await;
    const STEPS: u64 = 60;
    for step in 1..=STEPS {
        let base = if step % 2 == 0 { &a.base } else { &b.base };
        let url = format!("{base}/v1/sessions/{id}/observations");
        post(&client, url, &observation(step, step % 5)).await;
    }
    for n in 1..=STEPS {
        let (seq, _, data) = stream.next().await.expect("event");
        assert_eq!((seq, data["step"].clone()), (Some(n), json!(n)));
    }
}
