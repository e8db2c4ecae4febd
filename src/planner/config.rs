//! [`PlannerConfig`]: the planner's knobs that a user sets or that every solver
//! shares, each default stated once in [`PlannerConfig::from_limits`]. A solver's
//! own knobs are its own (`solvers/dp.rs`'s `Settings`).

use super::safety::DEFAULT_FEASIBILITY_THRESHOLD;
use crate::limits::Limits;

/// Settings of a [`super::Planner`]. Thresholds are on the start belief b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Threads of the planner's pool (≥ 1). Answers do not depend on it.
    pub threads: usize,
    /// Largest worst-case work ([`super::budget::work`]) accepted.
    pub work_budget: f64,
    /// Most sequences the exhaustive solver enumerates (its own setting, set here
    /// because a user sets it: `--max-plan-sequences`).
    pub max_sequences: u64,
    /// An overlap under a hypothesis with b(φ*) above this makes a plan infeasible.
    pub feasibility_threshold: f64,
}

impl PlannerConfig {
    /// The defaults with the sizes of `limits` and `threads` threads.
    pub fn from_limits(limits: &Limits, threads: usize) -> Self {
        Self {
            threads,
            work_budget: limits.max_plan_work,
            max_sequences: limits.max_plan_sequences,
            feasibility_threshold: DEFAULT_FEASIBILITY_THRESHOLD,
        }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self::from_limits(&Limits::default(), 2)
    }
}
