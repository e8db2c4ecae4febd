//! Plan time against the work budget's estimate over a grid of sizes
//! (docs/planner.md, "Work budget"): for each size, a fresh session (uniform belief)
//! on a desired-velocity grid, probe plans with `dp` on one planner thread, for at
//! least 1 s of CPU. Prints the CPU time per plan (steadier than wall time on a
//! shared machine), the planner's work counters (utility rows of the search and of
//! the exact re-evaluation, branch steps) and ns of CPU time per unit of the
//! estimate.
//!
//! ```text
//! cargo run --release --example plan_cost
//! ```

use std::sync::Arc;

use coax::model::{Belief, Role, SessionConfig, State, Vehicle};
use coax::planner::{Information, PlanInput, PlanMode, PlanSpec, Planner, PlannerConfig, Solver};
use coax::Limits;
use serde_json::json;

/// (|Φ|, |U^H|, vehicles, K, hold).
const SIZES: [(usize, usize, usize, usize, usize); 16] = [
    (5, 25, 2, 3, 10),
    (5, 25, 64, 3, 10),
    (30, 25, 2, 3, 10),
    (30, 25, 64, 3, 10),
    (100, 25, 2, 3, 10),
    (100, 25, 64, 3, 10),
    (5, 25, 2, 5, 10),
    (5, 25, 64, 2, 20),
    (30, 9, 16, 4, 5),
    (30, 51, 2, 3, 10),
    (60, 25, 16, 2, 30),
    (100, 25, 8, 5, 5),
    (200, 25, 2, 2, 10),
    (200, 25, 48, 2, 5),
    (10, 25, 32, 6, 5),
    (30, 25, 5, 5, 10),
];

fn config(hypotheses: usize, human_actions: usize) -> Arc<SessionConfig> {
    let wire: coax::wire::SessionConfig = serde_json::from_value(json!({
        "parameters": [{"name": "desired_velocity", "min": 10, "max": 36, "count": hypotheses}],
        "human": {"actions": {"min": -4, "max": 2, "count": human_actions}}
    }))
    .expect("a valid session config");
    wire.validate(&Limits::default()).expect("within limits")
}

/// The robot 60 m ahead of the human in lane 0, both at 20 m/s; the other vehicles
/// in lanes 1 and 2, 40 m apart, at 22 m/s.
fn state(vehicles: usize) -> State {
    let car = |role, lane, x, v| Vehicle {
        role,
        lane,
        x,
        v,
        length: 5.0,
    };
    let mut cars = vec![
        car(Role::Robot, 0, 60.0, 20.0),
        car(Role::Human, 0, 0.0, 20.0),
    ];
    for i in 0..vehicles - 2 {
        let lane = 1 + (i % 2) as i64;
        cars.push(car(
            Role::Background,
            lane,
            -200.0 + 40.0 * (i / 2) as f64,
            22.0,
        ));
    }
    State::new(cars).expect("a valid state")
}

/// This process's user + system CPU time, s, from /proc/self/stat (clock ticks of
/// 1/100 s).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("Linux /proc");
    let after = &stat[stat.rfind(')').expect("comm") + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 =
        fields[11].parse::<u64>().expect("utime") + fields[12].parse::<u64>().expect("stime");
    ticks as f64 / 100.0
}

fn main() {
    let limits = Limits {
        max_plan_work: f64::INFINITY,
        ..Limits::default()
    };
    let planner_config = PlannerConfig::from_limits(&limits, 1);
    let planner = Planner::new(planner_config).expect("a planner pool");
    println!("| |Φ| | |U^H| | V | K | hold | CPU ms | search rows | exact rows | branch steps | W | ns/W |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (h, uh, v, k, hold) in SIZES {
        let config = config(h, uh);
        let hypotheses = config.hypotheses();
        let belief = Belief::uniform(hypotheses.len());
        let state = state(v);
        let spec = PlanSpec {
            mode: PlanMode::Probe {
                information: Information::Jsd,
            },
            horizon: k,
            hold,
            solver: Solver::Dp,
            safety_weight: 1.0,
            robot_speed: None,
        };
        let input = PlanInput {
            config: &config,
            hypotheses: &hypotheses,
            belief: &belief,
            evidence_weight: 1.0,
            state: &state,
            spec: &spec,
        };
        let estimate = planner.worst_case_work(&input);
        let p = planner.plan(&input).expect("a plan");
        let runs = (1_000_000 / p.micros.max(1)).clamp(3, 100);
        let start = cpu_seconds();
        for _ in 0..runs {
            assert_eq!(planner.plan(&input).expect("a plan").actions, p.actions);
        }
        let cpu = (cpu_seconds() - start) / runs as f64;
        println!(
            "| {h} | {uh} | {v} | {k} | {hold} | {:.1} | {} | {} | {} | {estimate:.3e} | {:.2} |",
            cpu * 1e3,
            p.search_rows,
            p.exact_rows,
            p.branch_steps,
            cpu * 1e9 / estimate,
        );
    }
}
