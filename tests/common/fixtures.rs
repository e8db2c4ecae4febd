//! Request bodies shared by the test binaries (`tests/api`, `tests/redis`) and
//! `examples/observe_load.rs`, which include this file with `#[path]`.

use serde_json::{json, Value};

/// A small valid session configuration: five hypotheses on `desired_velocity`.
pub fn config() -> Value {
    json!({"parameters": [{"name": "desired_velocity", "min": 10, "max": 30, "count": 5}]})
}

/// A valid observation at `step`; `k` varies the numbers.
pub fn observation(step: u64, k: u64) -> Value {
    let k = k as f64;
    json!({
        "step": step,
        "state": {"vehicles": [
            {"id": "robot", "role": "robot", "lane": 0, "x": 30.0 + k, "v": 20.0},
            {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 18.0 + 0.1 * k},
            {"id": "car", "role": "background", "lane": 1, "x": 10.0, "v": 25.0}
        ]},
        "robot_action": -0.5 + 0.1 * k,
        "human_action": 0.25 - 0.05 * k
    })
}
