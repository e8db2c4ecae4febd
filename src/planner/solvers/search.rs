//! [`Search`]: the seam between the planner and its solvers. A solver is a type
//! implementing it and [`Listed`] in a file of its own under `solvers/`
//! ([`super::dp`], [`super::exhaustive`]), carrying its own settings and buffers,
//! with an entry in [`super::ALL`]: the request's [`Solver`] is one of their
//! [`Listed::NAME`]s, and [`super::Solvers::get`] finds a planner's solver by it.
//!
//! [`Solver`]: super::name::Solver

use crate::planner::budget::Phase;
use crate::planner::config::PlannerConfig;
use crate::planner::followed::Followed;
use crate::planner::plan_problem::PlanProblem;
use crate::planner::request::PlanError;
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

/// A solver: finds candidate plans for a [`PlanProblem`] on the planner's pool. The
/// planner prepares each plan once ([`crate::planner::run::PreparedPlan`]): it asks
/// the solver what its search follows ([`Search::follows`]), then gives that to both
/// [`Search::work`] and [`Search::search`].
pub trait Search: Send + Sync {
    /// The hypotheses the search of `problem` follows, when they are not the exact
    /// rollouts ([`PlanProblem::exact`], the default).
    fn follows(&self, _problem: &PlanProblem) -> Option<Followed> {
        None
    }

    /// The candidates for `problem`, following `followed` ([`Search::follows`], or
    /// the exact rollouts), searched on `pool` with the buffers of `ws` (`ws.threads`
    /// holds one scratch per thread of `pool`; `ws.exact_root` is the root of the
    /// exact rollouts). The search may stop early when a thread's scratch says the
    /// plan was abandoned ([`crate::planner::rollout::StepScratch::stopped`]); what it
    /// returns then is ignored.
    fn search(
        &self,
        problem: &PlanProblem,
        followed: &Followed,
        pool: &rayon::ThreadPool,
        ws: &Workspace,
    ) -> Found;

    /// The worst-case work of searching `problem` following `followed` (the work
    /// budget's part that depends on the solver, [`crate::planner::budget::work`]):
    /// its rollout steps and the hypotheses it follows, and how many candidates it
    /// returns for the exact re-evaluation.
    fn work(&self, problem: &PlanProblem, followed: &Followed) -> SearchWork;

    /// Refuses, before any work, a problem this solver will not take (checked before
    /// the work budget, as the more specific refusal). By default none is refused.
    fn refuse(&self, _problem: &PlanProblem) -> Result<(), PlanError> {
        Ok(())
    }
}

/// A solver the list can name and make ([`super::ALL`]): a constant and a
/// constructor, which the trait objects of [`Search`] cannot carry.
pub trait Listed: Search + Sized + 'static {
    /// The wire name a request gives it (`solver`), distinct among the listed
    /// solvers.
    const NAME: &'static str;

    /// The solver of a planner built with `config`: its own settings (their defaults
    /// stated in its file), and those a user sets, read from `config`.
    fn new(config: &PlannerConfig) -> Self;
}
