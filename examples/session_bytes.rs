//! Heap bytes a live session holds, counted by a wrapping allocator (bytes asked for,
//! not the allocator's size classes): the fleet's session (`desired_velocity` 0–36 m/s,
//! |Φ| 30, every other field the default) after 3 observations, as memory-split.py
//! makes it.
//!
//! ```text
//! cargo run --release --example session_bytes [N]
//! ```
//!
//! First one session built step by step through the model (what each part adds), then
//! `N` (default 1000) sessions created and observed 3 times through the real router
//! with `oneshot` and a memory store: the live bytes and allocations per session,
//! everything the server keeps included (store slot, indexes).

use std::alloc::{GlobalAlloc, Layout, System};
use std::mem::size_of;
use std::sync::atomic::{AtomicIsize, Ordering};
use std::sync::Arc;

mod common;

use axum::http::{Method, StatusCode};
use coax::model::{Evidence, HumanParams, Observation, Role, Session, State, Vehicle};
use coax::server::Record;
use coax::{wire, Limits};

/// Counts live bytes and allocations; the work is the system allocator's.
struct Counting;

static BYTES: AtomicIsize = AtomicIsize::new(0);
static BLOCKS: AtomicIsize = AtomicIsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        BYTES.fetch_add(layout.size() as isize, Ordering::Relaxed);
        BLOCKS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        BYTES.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        BLOCKS.fetch_sub(1, Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        BYTES.fetch_add(
            new_size as isize - layout.size() as isize,
            Ordering::Relaxed,
        );
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn live() -> (isize, isize) {
    (
        BYTES.load(Ordering::Relaxed),
        BLOCKS.load(Ordering::Relaxed),
    )
}

/// Prints what was allocated since `since` under `what`, and returns the new mark.
fn step(what: &str, since: (isize, isize)) -> (isize, isize) {
    let now = live();
    println!(
        "  {what:<44} {:>6} B in {:>3} allocations",
        now.0 - since.0,
        now.1 - since.1
    );
    now
}

const CONFIG: &str =
    r#"{"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]}"#;

fn observation(step: u64) -> Observation {
    let car = |role, x| Vehicle {
        role,
        lane: 0,
        x,
        v: 20.0,
        length: Vehicle::DEFAULT_LENGTH,
    };
    Observation {
        step,
        state: State::new(vec![
            car(Role::Background, 100.0),
            car(Role::Robot, 60.0),
            car(Role::Human, 20.0),
        ])
        .expect("a state"),
        robot_action: 0.5,
        human_action: 0.1,
    }
}

/// One request that must succeed: its body.
async fn call(router: &axum::Router, method: Method, uri: &str, body: String) -> Vec<u8> {
    let (status, bytes) = common::call(router, method, uri, body).await;
    assert!(status == StatusCode::CREATED || status == StatusCode::OK);
    bytes
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(1000, |n| n.parse().expect("usage: session_bytes [N]"));
    println!(
        "size_of: Record {} B, Session {} B, Evidence {} B, HumanParams {} B",
        size_of::<Record>(),
        size_of::<Session>(),
        size_of::<Evidence>(),
        size_of::<HumanParams>()
    );

    println!("one session, step by step:");
    let observations: Vec<Observation> = (1..=3).map(observation).collect();
    // One session observed first, so that the per-thread likelihood scratch is not
    // counted as the session's.
    let warm = Session::new(
        serde_json::from_str::<wire::SessionConfig>(CONFIG)
            .expect("config")
            .validate(&Limits::default())
            .expect("valid"),
    );
    warm.clone().observe(&observations).expect("observed");
    drop(warm);
    let mark = live();
    let config: wire::SessionConfig = serde_json::from_str(CONFIG).expect("config");
    let wire = Arc::new(config);
    let mark = step("wire config (parsed, Arc)", mark);
    let model = wire.validate(&Limits::default()).expect("valid");
    let mark = step("model config (validated, Arc)", mark);
    let mut session = Session::new(Arc::clone(&model));
    let mark = step("Session::new (hypotheses, belief)", mark);
    for o in &observations {
        session.observe(std::slice::from_ref(o)).expect("observed");
    }
    let window = session.evidence().window.capacity();
    step(
        &format!("3 observations (residual window capacity {window})"),
        mark,
    );
    drop((session, model, wire));

    common::block_on(async {
        let router = common::router();
        // One session first, so that lazily built state is not counted per session.
        call(&router, Method::POST, "/v1/sessions", CONFIG.into()).await;
        let mut bodies = Vec::new();
        for step in 1..=3 {
            bodies.push(
                serde_json::json!({
                    "step": step,
                    "state": {"vehicles": [
                        {"id": "l", "role": "background", "lane": 0, "x": 100.0, "v": 20.0},
                        {"id": "r", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0},
                        {"id": "h", "role": "human", "lane": 0, "x": 20.0, "v": 20.0},
                    ]},
                    "robot_action": 0.5,
                    "human_action": 0.1,
                })
                .to_string(),
            );
        }
        let mut ids = Vec::with_capacity(n);
        let start = live();
        for _ in 0..n {
            let created = call(&router, Method::POST, "/v1/sessions", CONFIG.into()).await;
            let created: serde_json::Value = serde_json::from_slice(&created).expect("json");
            ids.push(format!(
                "/v1/sessions/{}/observations",
                created["id"].as_str().expect("id")
            ));
        }
        let created = live();
        for uri in &ids {
            for body in &bodies {
                call(&router, Method::POST, uri, body.clone()).await;
            }
        }
        let observed = live();
        // The ids' own strings are the example's, not the server's.
        let ids_bytes: usize =
            ids.iter().map(String::capacity).sum::<usize>() + ids.capacity() * size_of::<String>();
        let per = |a: isize, b: isize| (b - a) as f64 / n as f64;
        println!("{n} sessions through the router (memory store), per session:");
        println!(
            "  created:                {:>7.0} B in {:>5.1} allocations",
            per(start.0 + ids_bytes as isize, created.0),
            per(start.1 + 1 + n as isize, created.1)
        );
        println!(
            "  after 3 observations:   {:>7.0} B in {:>5.1} allocations",
            per(start.0 + ids_bytes as isize, observed.0),
            per(start.1 + 1 + n as isize, observed.1)
        );
    });
}
