//! [`Search`]: the seam between the planner and its solvers. A solver is a type
//! implementing it in a file of its own ([`super::dp`], [`super::exhaustive`]), and
//! one arm of [`super::registry::search_for`] maps the request's [`Solver`] to it.
//!
//! [`Solver`]: super::request::Solver

use super::config::PlannerConfig;
use super::problem::Problem;
use super::request::{PlanError, PlanInput};
use super::scratch::Workspace;

/// What a search found: candidate plans (action indices on U^R), best first, for
/// the exact re-evaluation, and the stage expansions it made. No candidates: every
/// plan it examined is infeasible.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Found {
    pub candidates: Vec<Vec<u16>>,
    pub nodes: u64,
}

/// A solver: finds candidate plans for a [`Problem`] on the planner's pool.
pub trait Search: Sync {
    /// The candidates for `problem`, searched on `pool` with the buffers of `ws`
    /// (`ws.threads` holds one scratch per thread of `pool`). The search may stop
    /// early when a thread's scratch says the plan was abandoned
    /// ([`super::rollout::StepScratch::stopped`]); what it returns then is ignored.
    fn search(&self, problem: &Problem, pool: &rayon::ThreadPool, ws: &mut Workspace) -> Found;

    /// `E`, the worst-case stage expansions of a search over `horizon` stages of
    /// `robot_actions` actions: the factor of the work budget
    /// ([`super::budget::work`]) that depends on the solver.
    fn expansions(&self, robot_actions: usize, horizon: usize, config: &PlannerConfig) -> f64;

    /// Refuses, before any work, a request this solver will not take (checked before
    /// the work budget, as the more specific refusal). By default none is refused.
    fn refuse(&self, _input: &PlanInput, _config: &PlannerConfig) -> Result<(), PlanError> {
        Ok(())
    }
}
