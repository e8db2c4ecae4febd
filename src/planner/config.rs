//! [`PlannerConfig`]: the planner's knobs, each default stated once in
//! [`PlannerConfig::from_limits`].

use super::safety::DEFAULT_FEASIBILITY_THRESHOLD;
use crate::limits::Limits;

/// Settings of a [`super::Planner`]. Thresholds are on the start belief b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Threads of the planner's pool (≥ 1). Answers do not depend on it.
    pub threads: usize,
    /// Largest worst-case work ([`super::budget::work`]) accepted.
    pub work_budget: f64,
    /// Most sequences the exhaustive solver enumerates.
    pub max_sequences: u64,
    /// An overlap under a hypothesis with b(φ*) above this makes a plan infeasible.
    pub feasibility_threshold: f64,
    /// `dp`'s objective follows the φ* with b(φ*) ≥ this only (capped at max b, so
    /// that the MAP is always followed); the others above the feasibility threshold
    /// are followed for feasibility only, so feasibility in the search is exact.
    pub search_follow_threshold: f64,
    /// At most this many followed φ* (representatives of equal-mass strata).
    pub search_max_followed: usize,
    /// `dp` tracks the belief over the hypotheses with b ≥ this only (renormalised).
    pub search_support_threshold: f64,
    /// At most this many tracked hypotheses (representatives of equal-mass strata).
    pub search_max_tracked: usize,
    /// Partial plans `dp` keeps per speed cell.
    pub per_cell: usize,
    /// Speed cells `dp` keeps per stage (the best by score).
    pub max_cells: usize,
    /// Final `dp` candidates re-evaluated exactly.
    pub candidates: usize,
    /// Children per parallel task.
    pub grain: usize,
}

impl PlannerConfig {
    /// The defaults with the sizes of `limits` and `threads` threads.
    pub fn from_limits(limits: &Limits, threads: usize) -> Self {
        Self {
            threads,
            work_budget: limits.max_plan_work,
            max_sequences: limits.max_plan_sequences,
            feasibility_threshold: DEFAULT_FEASIBILITY_THRESHOLD,
            search_follow_threshold: 1e-3,
            search_max_followed: 8,
            search_support_threshold: 1e-4,
            search_max_tracked: 12,
            per_cell: 1,
            max_cells: 12,
            candidates: 2,
            grain: 1,
        }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self::from_limits(&Limits::default(), 2)
    }
}
