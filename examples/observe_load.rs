//! A small load client for `POST /v1/sessions/{id}/observations` against a running
//! `coax` (see docs/redis.md):
//!
//! ```text
//! cargo run --release --example observe_load -- http://127.0.0.1:8080 [LATENCY_REQUESTS] [SESSIONS] [SECONDS]
//! ```
//!
//! 1. Round trip: one session, `LATENCY_REQUESTS` (default 2000) observations one
//!    after another; median, p99 and mean.
//! 2. Throughput: `SESSIONS` (default 64) sessions, one client task each, sending
//!    observations with increasing steps for `SECONDS` (default 10); requests per
//!    second, and the latency under that load.
//!
//! Every answer must be 200 with the step sent: a wrong answer stops the run.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

#[path = "../tests/common/fixtures.rs"]
#[allow(dead_code)]
mod fixtures;

/// The tests' observation at `step`, its numbers cycling with period 7.
fn observation(step: u64) -> String {
    fixtures::observation(step, step % 7).to_string()
}

async fn create(client: &reqwest::Client, base: &str) -> String {
    let config =
        json!({"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 30}]});
    let r = client
        .post(format!("{base}/v1/sessions"))
        .json(&config)
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), reqwest::StatusCode::CREATED, "create");
    r.json::<Value>().await.expect("json")["id"]
        .as_str()
        .expect("id")
        .to_string()
}

/// One observation; its round trip.
async fn observe(client: &reqwest::Client, url: &str, step: u64) -> Duration {
    let start = Instant::now();
    let r = client
        .post(url)
        .header("content-type", "application/json")
        .body(observation(step))
        .send()
        .await
        .expect("observe");
    let status = r.status();
    let body = r.bytes().await.expect("body");
    let elapsed = start.elapsed();
    assert_eq!(
        status,
        reqwest::StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&body)
    );
    let v: Value = serde_json::from_slice(&body).expect("json");
    assert_eq!(v["step"], step, "the answer is for the step sent");
    elapsed
}

fn percentile(sorted: &[Duration], q: f64) -> Duration {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i]
}

fn micros(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let base = args
        .first()
        .cloned()
        .unwrap_or_else(|| "http://127.0.0.1:8080".into());
    let arg = |i: usize, default: u64| args.get(i).map_or(default, |a| a.parse().expect("number"));
    let latency_requests = arg(1, 2000);
    let sessions = arg(2, 64);
    let seconds = arg(3, 10);
    let client = reqwest::Client::builder()
        .pool_max_idle_per_host(256)
        .build()
        .expect("client");

    let id = create(&client, &base).await;
    let url = format!("{base}/v1/sessions/{id}/observations");
    let mut times = Vec::with_capacity(latency_requests as usize);
    for step in 1..=latency_requests {
        times.push(observe(&client, &url, step).await);
    }
    times.sort();
    let mean = times.iter().sum::<Duration>() / times.len() as u32;
    println!(
        "round trip, 1 client, {latency_requests} requests: median {:.0} µs, p99 {:.0} µs, mean {:.0} µs",
        micros(percentile(&times, 0.5)),
        micros(percentile(&times, 0.99)),
        micros(mean)
    );

    let mut urls = Vec::new();
    for _ in 0..sessions {
        let id = create(&client, &base).await;
        urls.push(format!("{base}/v1/sessions/{id}/observations"));
    }
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let start = Instant::now();
    let tasks: Vec<_> = urls
        .into_iter()
        .map(|url| {
            let client = client.clone();
            tokio::spawn(async move {
                let mut times = Vec::new();
                let mut step = 0;
                while Instant::now() < deadline {
                    step += 1;
                    times.push(observe(&client, &url, step).await);
                }
                times
            })
        })
        .collect();
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.expect("task"));
    }
    let elapsed = start.elapsed();
    all.sort();
    println!(
        "throughput, {sessions} sessions × 1 client each, {seconds} s: {} requests, {:.0} req/s; latency median {:.0} µs, p99 {:.0} µs",
        all.len(),
        all.len() as f64 / elapsed.as_secs_f64(),
        micros(percentile(&all, 0.5)),
        micros(percentile(&all, 0.99))
    );
}
