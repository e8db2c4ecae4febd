//! Two `coax` processes on one Redis: concurrent clients lose and double nothing.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use reqwest::StatusCode;
use serde_json::Value;

use crate::helpers::{
    belief_bits, bits, config, create, observation, serial, view, CoaxServer, RedisServer,
};

const SESSIONS: usize = 3;
const TASKS: usize = 8;
const PER_TASK: usize = 50;

/// What became of one observation.
enum Fate {
    /// 200: applied (or, after a 503, answered as a replay of itself).
    Acknowledged,
    /// 409 on the first try: a later step got there first; not applied.
    Refused,
    /// 409 after a 503: the first try may or may not have been applied.
    Unknown,
}

async fn send(
    client: &reqwest::Client,
    bases: [&str; 2],
    first: usize,
    id: &str,
    body: &Value,
) -> Fate {
    let mut retried = false;
    for attempt in 0..40 {
        let base = bases[(first + attempt) % 2];
        let r = client
            .post(format!("{base}/v1/sessions/{id}/observations"))
            .json(body)
            .send()
            .await;
        match r.map(|r| r.status()) {
            Ok(StatusCode::OK) => return Fate::Acknowledged,
            Ok(StatusCode::CONFLICT) if retried => return Fate::Unknown,
            Ok(StatusCode::CONFLICT) => return Fate::Refused,
            Ok(StatusCode::SERVICE_UNAVAILABLE) | Err(_) => {
                retried = true;
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            Ok(other) => panic!("unexpected {other}"),
        }
    }
    panic!("no answer after 40 tries");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_replicas_on_one_redis_lose_and_double_no_acknowledged_observation() {
    let redis = RedisServer::start();
    let a = CoaxServer::start(&redis.url()).await;
    let b = CoaxServer::start(&redis.url()).await;
    let client = reqwest::Client::new();
    let mut ids = Vec::new();
    for i in 0..SESSIONS {
        let base = if i % 2 == 0 { &a.base } else { &b.base };
        ids.push(create(&client, base, &config()).await);
    }
    let ids = Arc::new(ids);
    let next_step: Arc<Vec<AtomicU64>> =
        Arc::new((0..SESSIONS).map(|_| AtomicU64::new(0)).collect());
    let bases = Arc::new([a.base.clone(), b.base.clone()]);

    let tasks: Vec<_> = (0..TASKS)
        .map(|t| {
            let (client, ids, next_step, bases) = (
                client.clone(),
                Arc::clone(&ids),
                Arc::clone(&next_step),
                Arc::clone(&bases),
            );
            tokio::spawn(async move {
                let mut fates = Vec::new();
                for j in 0..PER_TASK {
                    let s = (t + j) % SESSIONS;
                    let step = next_step[s].fetch_add(1, Ordering::SeqCst) + 1;
                    let body = observation(step, step % 7);
                    let fate = send(&client, [&bases[0], &bases[1]], t + j, &ids[s], &body).await;
                    fates.push((s, step, body, fate));
                }
                fates
            })
        })
        .collect();

    let mut acknowledged: Vec<BTreeMap<u64, Value>> = vec![BTreeMap::new(); SESSIONS];
    let mut unknown: Vec<Vec<(u64, Value)>> = vec![Vec::new(); SESSIONS];
    let mut refused = 0;
    for t in tasks {
        for (s, step, body, fate) in t.await.expect("task") {
            match fate {
                Fate::Acknowledged => {
                    acknowledged[s].insert(step, body);
                }
                Fate::Refused => refused += 1,
                Fate::Unknown => unknown[s].push((step, body)),
            }
        }
    }
    let total: usize = acknowledged.iter().map(BTreeMap::len).sum();
    let unsure: usize = unknown.iter().map(Vec::len).sum();
    assert_eq!(total + refused + unsure, TASKS * PER_TASK);
    assert!(total >= SESSIONS, "some observations got through: {total}");
    eprintln!("{total} acknowledged, {refused} refused as stale, {unsure} unknown");

    for (s, id) in ids.iter().enumerate() {
        let views = [
            view(&client, &bases[0], id).await,
            view(&client, &bases[1], id).await,
        ];
        assert_eq!(views[0], views[1], "both replicas show the same session");
        // An observation answered 503 and then 409 may or may not have been applied:
        // the session must match one choice of them (there are rarely any).
        assert!(unknown[s].len() <= 10, "too many unknown fates to check");
        let matches = (0u32..1 << unknown[s].len()).any(|choice| {
            let mut applied = acknowledged[s].clone();
            for (i, (step, body)) in unknown[s].iter().enumerate() {
                if choice & (1 << i) != 0 {
                    applied.insert(*step, body.clone());
                }
            }
            // Applied in step order: a step is applied only after every smaller one.
            let sent: Vec<Value> = applied.into_values().collect();
            let reference = serial(&config(), &sent);
            views[0]["steps"] == sent.len() as u64
                && belief_bits(&views[0]) == bits(reference.belief().probs())
        });
        assert!(
            matches,
            "session {s} is not the serial application of its acknowledged observations: {}",
            views[0]
        );
    }
}
