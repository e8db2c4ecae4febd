//! One plan, start to end: [`PreparedPlan`] resolves the request's solver and builds
//! its [`PlanProblem`] once, refuses it before any work if the solver will not take
//! it or it is over the work budget, and then runs it: the solver's search, then the
//! exact re-evaluation of its candidates, keeping the best feasible one
//! (`docs/planner.md`, "Solvers").

use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::budget::{self, Phase, Sizes};
use super::config::PlannerConfig;
use super::evaluate::{evaluate_sequence, Evaluation};
use super::followed::Followed;
use super::plan_problem::PlanProblem;
use super::request::{PlanError, PlanInput};
use super::scratch::Workspace;
use super::solvers::{Search, Solvers};
use crate::model::HumanParams;

/// The plan a [`PreparedPlan::run`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Action indices on U^R.
    pub actions: Vec<u16>,
    /// The exact objective of `actions` (feasible).
    pub evaluation: Evaluation,
    /// Stage expansions of the search plus the stages of the exact re-evaluations.
    pub nodes: u64,
    /// The human the predicted states assume ([`PlanProblem::predicted`]).
    pub predicted: HumanParams,
    /// Time of the search, µs.
    pub search_micros: u64,
    /// Utility rows computed by the search.
    pub search_rows: u64,
    /// Utility rows computed by the exact re-evaluation.
    pub exact_rows: u64,
    /// Branch steps of the search and the re-evaluation.
    pub branch_steps: u64,
}

/// One plan, made ready once: its problem, the solver its request names and what that
/// solver's search follows, with the plan's worst-case work. [`PreparedPlan::check`]
/// and [`PreparedPlan::run`] both work on it, so the plan that runs is the one that
/// was checked, and nothing on the way builds a second problem or looks the solver up
/// again.
pub struct PreparedPlan<'a> {
    problem: PlanProblem<'a>,
    solver: &'a dyn Search,
    /// The hypotheses the search follows when not the exact ones ([`Search::follows`]).
    searched: Option<Followed>,
    /// [`PreparedPlan::worst_case_work`].
    work: f64,
    /// How long preparing took: part of the plan's time, even when the plan waited
    /// between preparing and running.
    preparation: Duration,
}

impl<'a> PreparedPlan<'a> {
    /// Resolves `input`'s solver among `solvers`, builds its problem, lets the solver
    /// prepare what its search follows, and counts the plan's worst-case work;
    /// refuses nothing.
    pub fn new(input: &PlanInput<'a>, config: &'a PlannerConfig, solvers: &'a Solvers) -> Self {
        let started = Instant::now();
        let solver = solvers.get(input.spec.solver);
        let problem = PlanProblem::new(input, config);
        let searched = solver.follows(&problem);
        let followed = searched.as_ref().unwrap_or(&problem.exact);
        let work = worst_case_work(&problem, solver, followed);
        Self {
            problem,
            solver,
            searched,
            work,
            preparation: started.elapsed(),
        }
    }

    /// The plan's input.
    pub fn input(&self) -> &PlanInput<'a> {
        &self.problem.input
    }

    /// How long [`PreparedPlan::new`] took.
    pub fn preparation(&self) -> Duration {
        self.preparation
    }

    /// The worst-case work of the plan ([`budget::work`]): the solver's search, then
    /// the exact re-evaluation of its candidates.
    pub fn worst_case_work(&self) -> f64 {
        self.work
    }

    /// Refuses, before any work, a plan the solver will not take (the more specific
    /// refusal, so first) or whose worst-case work is over `config.work_budget`.
    pub fn check(&self) -> Result<(), PlanError> {
        self.solver.refuse(&self.problem)?;
        budget::check(
            Sizes::of(&self.problem),
            self.work,
            self.problem.config.work_budget,
        )
    }

    /// Plans on `pool` (whose threads `ws.threads` has a scratch for each of): the
    /// candidates of the solver, re-evaluated exactly, the best feasible one by exact
    /// value (the first on ties).
    pub fn run(&self, pool: &rayon::ThreadPool, ws: &mut Workspace) -> Result<Outcome, PlanError> {
        let Self {
            problem,
            solver,
            searched,
            ..
        } = self;
        let started = Instant::now();
        let rows_at_start = ws.threads.rows_computed();
        let branch_steps_at_start = ws.threads.branch_steps();
        let exact = &problem.exact;
        ws.exact_root
            .reset_root(problem.input.state, &exact.prior, &exact.members);

        let followed = searched.as_ref().unwrap_or(exact);
        let found = solver.search(problem, followed, pool, ws);
        if found.candidates.is_empty() {
            return Err(problem.no_plan());
        }
        let search_micros = started.elapsed().as_micros() as u64;
        let rows_after_search = ws.threads.rows_computed();

        let (sc, objective) = (problem.scenario(exact), problem.objective(exact));
        let (root, threads) = (&ws.exact_root, &ws.threads);
        let evaluated: Vec<Evaluation> = pool.install(|| {
            found
                .candidates
                .par_iter()
                .map(|actions| {
                    evaluate_sequence(&sc, &objective, root, actions, &mut threads.current())
                })
                .collect()
        });
        let nodes = found.nodes + (found.candidates.len() * problem.input.spec.horizon) as u64;
        let mut best: Option<(usize, Evaluation)> = None;
        for (i, e) in evaluated.into_iter().enumerate() {
            if e.feasible && best.as_ref().is_none_or(|(_, b)| e.value > b.value) {
                best = Some((i, e));
            }
        }
        let (i, evaluation) = best.ok_or_else(|| problem.no_plan())?;
        let rows_after_exact = ws.threads.rows_computed();
        let mut candidates = found.candidates;
        Ok(Outcome {
            actions: candidates.swap_remove(i),
            evaluation,
            nodes,
            predicted: problem.predicted,
            search_micros,
            search_rows: rows_after_search - rows_at_start,
            exact_rows: rows_after_exact - rows_after_search,
            branch_steps: ws.threads.branch_steps() - branch_steps_at_start,
        })
    }
}

/// The worst-case work of `problem` searched by `solver` following `followed`
/// ([`budget::work`]): the search's phase, then the exact re-evaluation of its
/// candidates (K stages of `hold` steps each on the exact rollouts).
fn worst_case_work(problem: &PlanProblem, solver: &dyn Search, followed: &Followed) -> f64 {
    let input = &problem.input;
    let found = solver.work(problem, followed);
    let exact_steps = (found.candidates * input.spec.horizon * input.spec.hold) as f64;
    let phases = [
        found.search,
        Phase::of(&problem.exact, problem.is_probe(), exact_steps),
    ];
    budget::work(
        &phases,
        input.config.human.actions.len(),
        input.state.vehicles().len(),
    )
}
