//! Probe plans in a loop, to count their instructions with valgrind: the planner
//! bench's reference instance (|Φ| 30 `features`, K 5, hold 10, `dp`) from the uniform
//! prior or after 5 s of passive observation, on one planner thread, `n` times.
//!
//! ```text
//! valgrind --tool=callgrind target/release/examples/plan_instructions uniform 4
//! ```

#[path = "../benches/common/mod.rs"]
mod common;

use coax::planner::{PlanInput, Planner, PlannerConfig};
use coax::{wire, Limits};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: plan_instructions uniform|after_passive PLANS";
    let [from, n] = &args[..] else {
        panic!("{usage}")
    };
    let n: usize = n.parse().expect(usage);
    let config = common::session_config(
        vec![common::desired_velocities(0.0, 30)],
        wire::HumanModels::default(),
        Default::default(),
    );
    let (belief, state) = match from.as_str() {
        "uniform" => (config.prior.clone(), common::planner_state()),
        "after_passive" => common::after_passive_observation(&config, common::planner_state()),
        _ => panic!("{usage}"),
    };
    let spec = common::reference_probe();
    let hypotheses = config.hypotheses();
    let input = PlanInput {
        config: &config,
        hypotheses: &hypotheses,
        belief: &belief,
        evidence_weight: 1.0,
        state: &state,
        spec: &spec,
    };
    let planner = Planner::new(PlannerConfig::from_limits(&Limits::default(), 1)).unwrap();
    let mut check = 0.0;
    for _ in 0..n {
        check += planner.plan(&input).expect("a plan").value;
    }
    println!("{n} plans, Σ value = {check:e}");
}
