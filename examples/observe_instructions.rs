//! HTTP observations in a loop, to count their instructions with valgrind: the fleet
//! load test's session (`desired_velocity` 0–36 m/s, |Φ| 30, every other field the
//! default) and its robot's observations (a lead car, the robot, the human, one lane,
//! IDM drivers), each `POST /v1/sessions/{id}/observations` sent through the real
//! router with `oneshot` (no TCP, no access log), the server's allocator included.
//!
//! ```text
//! valgrind --tool=callgrind target/release/examples/observe_instructions 200 400
//! ```
//!
//! Sends the first `N` of `TOTAL` observations (all `TOTAL` bodies are built either
//! way, so the difference of two runs is the requests alone). With `digest`, prints a
//! digest of the answers with `expires_at` left out, so that two versions can be
//! compared (not under valgrind: the digest costs more than a third of a request).

mod common;

use axum::http::{Method, StatusCode};
use common::call;

#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Step length, s (the session's default).
const DT: f64 = 0.1;
/// Every car's length, m (the wire's default).
const LENGTH: f64 = 5.0;

/// The fleet's drivers (loadtests/src/world.rs): IDM with desired speed `v0`.
fn idm(v0: f64, v: f64, lead: Option<(f64, f64)>) -> f64 {
    let (a_max, b, time_gap, min_gap, b_max) = (1.0, 1.67, 1.5, 2.0, 4.0 * 1.67);
    let free = 1.0 - (v / v0).powi(4);
    let a = match lead {
        None => a_max * free,
        Some((gap, _)) if gap <= 0.0 => -b_max,
        Some((gap, lead_v)) => {
            let desired = min_gap + v * time_gap + v * (v - lead_v) / (2.0 * (a_max * b).sqrt());
            let ratio = desired.max(0.0) / gap;
            a_max * (free - ratio * ratio)
        }
    };
    a.max(-b_max)
}

/// `(x, v)` of the lead, the robot and the human.
struct World {
    t: f64,
    cars: [(f64, f64); 3],
}

impl World {
    fn gap(&self, follower: usize) -> (f64, f64) {
        let (lead_x, lead_v) = self.cars[follower - 1];
        (lead_x - LENGTH - self.cars[follower].0, lead_v)
    }

    /// The body of the observation at `step`, then everyone acts for one step.
    fn advance(&mut self, step: u64) -> String {
        let robot_action = (idm(26.0, self.cars[1].1, Some(self.gap(1)))
            + 0.6 * (std::f64::consts::TAU * self.t / 8.0).sin())
        .clamp(-3.0, 2.0);
        let human_action = idm(16.0, self.cars[2].1, Some(self.gap(2))).clamp(-4.0, 2.0);
        let lead_action = idm(20.0, self.cars[0].1, None);
        let car = |id: &str, role: &str, (x, v): (f64, f64)| serde_json::json!({"id": id, "role": role, "lane": 0, "x": x, "v": v, "length": LENGTH});
        let body = serde_json::json!({
            "step": step,
            "state": {"vehicles": [
                car("lead", "background", self.cars[0]),
                car("robot", "robot", self.cars[1]),
                car("human", "human", self.cars[2]),
            ]},
            "robot_action": robot_action,
            "human_action": human_action,
        })
        .to_string();
        for (car, a) in self
            .cars
            .iter_mut()
            .zip([lead_action, robot_action, human_action])
        {
            let v = (car.1 + a * DT).max(0.0);
            car.0 += 0.5 * (car.1 + v) * DT;
            car.1 = v;
        }
        self.t += DT;
        body
    }
}

/// FNV-1a of `bytes` into `hash`, skipping the value of `"expires_at"`.
fn digest(hash: &mut u64, bytes: &[u8]) {
    let text = std::str::from_utf8(bytes).expect("utf-8");
    let mut rest = text;
    let key = "\"expires_at\":\"";
    let mut parts = Vec::new();
    while let Some(at) = rest.find(key) {
        parts.push(&rest[..at + key.len()]);
        let after = &rest[at + key.len()..];
        rest = &after[after.find('"').expect("closing quote")..];
    }
    parts.push(rest);
    for b in parts.iter().flat_map(|p| p.bytes()) {
        *hash = (*hash ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: observe_instructions N TOTAL [digest]";
    let (n, total, with_digest) = match &args[..] {
        [n, total] => (n, total, false),
        [n, total, d] if d == "digest" => (n, total, true),
        _ => panic!("{usage}"),
    };
    let n: u64 = n.parse().expect(usage);
    let total: u64 = total.parse().expect(usage);
    assert!(n <= total, "{usage}");
    let mut world = World {
        t: 0.0,
        cars: [(100.0, 20.0), (60.0, 20.0), (20.0, 20.0)],
    };
    let bodies: Vec<String> = (1..=total).map(|step| world.advance(step)).collect();

    common::block_on(async {
        let router = common::router();
        let config =
            r#"{"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]}"#;
        let (status, bytes) = call(&router, Method::POST, "/v1/sessions", config.into()).await;
        assert_eq!(status, StatusCode::CREATED, "create");
        let created: serde_json::Value = serde_json::from_slice(&bytes).expect("json");
        let uri = format!(
            "/v1/sessions/{}/observations",
            created["id"].as_str().expect("id")
        );
        let mut hash = 0xcbf2_9ce4_8422_2325;
        for body in bodies.into_iter().take(n as usize) {
            let (status, bytes) = call(&router, Method::POST, &uri, body).await;
            assert_eq!(
                status,
                StatusCode::OK,
                "{}",
                String::from_utf8_lossy(&bytes)
            );
            if with_digest {
                digest(&mut hash, &bytes);
            }
        }
        if with_digest {
            println!("{n} observations, answers' digest {hash:016x}");
        } else {
            println!("{n} observations");
        }
    });
}
