//! One plan, start to end, on a [`Workspace`]: the solver's search, then the exact
//! re-evaluation of its candidates, keeping the best feasible one
//! (`docs/planner.md`, "Solvers").

use std::time::Instant;

use rayon::prelude::*;

use super::budget::{self, Phase, Sizes};
use super::config::PlannerConfig;
use super::evaluate::{evaluate_sequence, Evaluation};
use super::plan_problem::PlanProblem;
use super::request::{PlanError, PlanInput};
use super::scratch::Workspace;
use super::solvers::search_for;
use crate::model::HumanParams;

/// The plan a [`run`] found.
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

/// Refuses, before any work, a request the solver will not take or whose worst-case
/// work ([`budget::work`]) is over `config.work_budget`.
pub fn check_size(input: &PlanInput, config: &PlannerConfig) -> Result<(), PlanError> {
    let solver = search_for(input.spec.solver);
    solver.refuse(input, config)?;
    budget::check(
        Sizes::of(input),
        worst_case_work(input, config),
        config.work_budget,
    )
}

/// The worst-case work of planning `input` ([`budget::work`]):
/// the solver's search, then the exact re-evaluation of its candidates (K stages of
/// `hold` steps each on the exact rollouts).
pub fn worst_case_work(input: &PlanInput, config: &PlannerConfig) -> f64 {
    let problem = PlanProblem::new(input, config);
    let found = search_for(input.spec.solver).work(&problem);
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

/// Plans from `input` on `pool` (whose threads `ws.threads` has a scratch for
/// each of): the candidates of the request's solver, re-evaluated exactly, the best
/// feasible one by exact value (the first on ties).
pub fn run(
    pool: &rayon::ThreadPool,
    config: &PlannerConfig,
    input: &PlanInput,
    ws: &mut Workspace,
) -> Result<Outcome, PlanError> {
    let started = Instant::now();
    let rows_at_start = ws.threads.rows_computed();
    let branch_steps_at_start = ws.threads.branch_steps();
    let problem = PlanProblem::new(input, config);
    let exact = &problem.exact;
    ws.exact_root
        .reset_root(input.state, &exact.prior, &exact.members);

    let found = search_for(input.spec.solver).search(&problem, pool, ws);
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
    let nodes = found.nodes + (found.candidates.len() * input.spec.horizon) as u64;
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
