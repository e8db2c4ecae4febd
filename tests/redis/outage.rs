//! Redis stopped and started again under load.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use reqwest::StatusCode;
use serde_json::Value;

use crate::helpers::{
    belief_bits, bits, config, create, observation, serial, two_replicas_on_persistent_redis, view,
};

const SESSIONS: usize = 4;
const STEPS: u64 = 40;

#[derive(Default)]
struct Seen {
    acknowledged: AtomicUsize,
    unavailable: AtomicUsize,
    /// 503s without `Retry-After` or without a problem document.
    malformed_503: AtomicUsize,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn redis_down_means_503s_then_full_recovery_with_no_acknowledged_session_lost() {
    let (mut redis, a, b, client) = two_replicas_on_persistent_redis().await;
    let mut ids = Vec::new();
    for _ in 0..SESSIONS {
        ids.push(create(&client, &a.base, &config()).await);
    }
    let bases = Arc::new([a.base.clone(), b.base.clone()]);
    let seen = Arc::new(Seen::default());

    // One client per session, steps in order, alternating replicas; a 503 (or a
    // failed connection) is retried with the same body until it is answered 200.
    let drivers: Vec<_> = ids
        .iter()
        .cloned()
        .map(|id| {
            let (client, bases, seen) = (client.clone(), Arc::clone(&bases), Arc::clone(&seen));
            tokio::spawn(async move {
                let deadline = Instant::now() + Duration::from_secs(90);
                for step in 1..=STEPS {
                    let body = observation(step, step % 5);
                    let mut attempt = 0;
                    loop {
                        assert!(Instant::now() < deadline, "no recovery");
                        let base = &bases[(step as usize + attempt) % 2];
                        attempt += 1;
                        let r = client
                            .post(format!("{base}/v1/sessions/{id}/observations"))
                            .json(&body)
                            .send()
                            .await;
                        let Ok(r) = r else {
                            tokio::time::sleep(Duration::from_millis(50)).await;
                            continue;
                        };
                        match r.status() {
                            StatusCode::OK => {
                                seen.acknowledged.fetch_add(1, Ordering::SeqCst);
                                break;
                            }
                            StatusCode::SERVICE_UNAVAILABLE => {
                                seen.unavailable.fetch_add(1, Ordering::SeqCst);
                                let has_retry_after = r.headers().contains_key("retry-after");
                                let is_problem = r
                                    .headers()
                                    .get("content-type")
                                    .is_some_and(|v| v == "application/problem+json");
                                if !(has_retry_after && is_problem) {
                                    seen.malformed_503.fetch_add(1, Ordering::SeqCst);
                                }
                                tokio::time::sleep(Duration::from_millis(50)).await;
                            }
                            other => panic!("step {step}: {other}: {:?}", r.text().await),
                        }
                    }
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            })
        })
        .collect();

    let deadline = Instant::now() + Duration::from_secs(30);
    while seen.acknowledged.load(Ordering::SeqCst) < SESSIONS * 5 {
        assert!(Instant::now() < deadline, "no progress before the outage");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    redis.kill();
    let acknowledged_before = seen.acknowledged.load(Ordering::SeqCst);

    // While Redis is down: not ready, still alive.
    let ready = client
        .get(format!("{}/readyz", a.base))
        .send()
        .await
        .expect("readyz");
    assert_eq!(ready.status(), StatusCode::SERVICE_UNAVAILABLE);
    let alive = client
        .get(format!("{}/healthz", b.base))
        .send()
        .await
        .expect("healthz");
    assert_eq!(alive.status(), StatusCode::OK);
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let during = seen.acknowledged.load(Ordering::SeqCst);
    assert!(
        during <= acknowledged_before + SESSIONS,
        "nothing is acknowledged while Redis is down (bar requests in flight)"
    );
    redis.restart();

    for d in drivers {
        d.await.expect("driver");
    }
    assert!(
        seen.unavailable.load(Ordering::SeqCst) > 0,
        "the outage was seen"
    );
    assert_eq!(
        seen.malformed_503.load(Ordering::SeqCst),
        0,
        "every 503 is a problem with Retry-After"
    );

    let sent: Vec<Value> = (1..=STEPS).map(|s| observation(s, s % 5)).collect();
    let reference = serial(&config(), &sent);
    for id in &ids {
        for base in bases.iter() {
            let got = view(&client, base, id).await;
            assert_eq!(
                got["steps"], STEPS,
                "no acknowledged observation lost or doubled"
            );
            assert_eq!(belief_bits(&got), bits(reference.belief().probs()));
        }
    }
    for base in bases.iter() {
        let ready = client
            .get(format!("{base}/readyz"))
            .send()
            .await
            .expect("readyz");
        assert_eq!(ready.status(), StatusCode::OK);
    }
}
