//! [`Search`]: the seam between the planner and its solvers. A solver is a type
//! implementing it in a file of its own under `solvers/` ([`super::dp`],
//! [`super::exhaustive`]), with an entry in [`super::ALL`]: the
//! request's [`Solver`] is one of their [`Search::name`]s, and
//! [`super::search_for`] finds the solver by it.
//!
//! [`Solver`]: super::name::Solver

use crate::planner::budget::Phase;
use crate::planner::config::PlannerConfig;
use crate::planner::plan_problem::PlanProblem;
use crate::planner::request::{PlanError, PlanInput};
use crate::planner::scratch::Workspace;

/// What a search found: candidate plans (action indices on U^R), best first, for
/// the exact re-evaluation, and the stage expansions it made. No candidates: every
/// plan it examined is infeasible.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Found {
    /// Candidate plans, action indices on U^R, best first.
    pub candidates: Vec<Vec<u16>>,
    /// Stage expansions made.
    pub nodes: u64,
}

/// [`Search::work`]: the search's phase and its number of candidates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchWork {
    /// The search's phase: its rollout steps and the hypotheses it follows.
    pub search: Phase,
    /// Candidates it returns for the exact re-evaluation.
    pub candidates: usize,
}

/// A solver: finds candidate plans for a [`PlanProblem`] on the planner's pool.
pub trait Search: Sync {
    /// The wire name a request gives it (`solver`), distinct among the listed
    /// solvers. A method rather than a constant, so that the list's trait objects
    /// carry it.
    fn name(&self) -> &'static str;

    /// The candidates for `problem`, searched on `pool` with the buffers of `ws`
    /// (`ws.threads` holds one scratch per thread of `pool`). The search may stop
    /// early when a thread's scratch says the plan was abandoned
    /// ([`crate::planner::rollout::StepScratch::stopped`]); what it returns then is ignored.
    fn search(&self, problem: &PlanProblem, pool: &rayon::ThreadPool, ws: &mut Workspace) -> Found;

    /// The worst-case work of searching `problem` (the work budget's part that
    /// depends on the solver, [`crate::planner::budget::work`]): its rollout steps and the
    /// hypotheses it follows, and how many candidates it returns for the exact
    /// re-evaluation.
    fn work(&self, problem: &PlanProblem) -> SearchWork;

    /// Refuses, before any work, a request this solver will not take (checked before
    /// the work budget, as the more specific refusal). By default none is refused.
    fn refuse(&self, _input: &PlanInput, _config: &PlannerConfig) -> Result<(), PlanError> {
        Ok(())
    }
}
