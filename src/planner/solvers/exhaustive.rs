//! The `exhaustive` solver: every sequence of U^R^K, depth first, sharing each
//! prefix's rollouts with all its extensions; parallel over the first action.
//! An infeasible prefix prunes its subtree (every extension overlaps too). Ties go
//! to the lexicographically smallest sequence of action indices.

use rayon::prelude::*;

use super::search::{Found, Listed, Search, SearchWork};
use crate::planner::budget::{self, Phase};
use crate::planner::config::PlannerConfig;
use crate::planner::followed::Followed;
use crate::planner::objective::Objective;
use crate::planner::plan_problem::PlanProblem;
use crate::planner::request::PlanError;
use crate::planner::rollout::{expand, RolloutSet, Scenario, StepScratch};
use crate::planner::scratch::{ThreadScratches, Workspace};

/// The `exhaustive` solver, on the exact rollouts: its one candidate is the optimum.
#[derive(Debug, Clone, Copy)]
pub struct Exhaustive {
    /// Most sequences `|U^R|^K` it enumerates; a request for more is refused.
    max_sequences: u64,
}

impl Listed for Exhaustive {
    const NAME: &'static str = "exhaustive";

    /// Its limit is the one a user sets ([`PlannerConfig::max_sequences`]).
    fn new(config: &PlannerConfig) -> Self {
        Self {
            max_sequences: config.max_sequences,
        }
    }
}

impl Search for Exhaustive {
    /// Follows the exact rollouts (the default of [`Search::follows`]), from their
    /// root `ws.exact_root`.
    fn search(
        &self,
        problem: &PlanProblem,
        exact: &Followed,
        pool: &rayon::ThreadPool,
        ws: &Workspace,
    ) -> Found {
        let out = search(
            pool,
            &ws.threads,
            &ws.exact_root,
            &problem.scenario(exact),
            &problem.objective(exact),
            problem.input.spec.horizon,
        );
        Found {
            candidates: out.best.into_iter().map(|(_, s)| s).collect(),
            nodes: out.nodes,
        }
    }

    /// `hold·E` steps of the exact rollouts, `E = Σ_{k=1}^{K} |U^R|^k` (every
    /// prefix); its one candidate re-evaluated.
    fn work(&self, problem: &PlanProblem, exact: &Followed) -> SearchWork {
        let input = &problem.input;
        let e = expansions(input.config.robot_actions.len(), input.spec.horizon);
        SearchWork {
            search: Phase::of(exact, problem.is_probe(), input.spec.hold as f64 * e),
            candidates: 1,
        }
    }

    /// Refuses more than `max_sequences` sequences `|U^R|^K`.
    fn refuse(&self, problem: &PlanProblem) -> Result<(), PlanError> {
        let (input, limit) = (&problem.input, self.max_sequences);
        let sequences = budget::sequences(input.config.robot_actions.len(), input.spec.horizon);
        if sequences > limit {
            return Err(PlanError::TooManySequences { sequences, limit });
        }
        Ok(())
    }
}

/// `Σ_{k=1}^{K} |U^R|^k`: every prefix of every sequence.
pub fn expansions(robot_actions: usize, horizon: usize) -> f64 {
    let n = robot_actions as f64;
    (1..=horizon).map(|k| n.powi(k as i32)).sum()
}

/// The best sequence with its value (None: every sequence infeasible) and the
/// number of stage expansions.
pub struct Outcome {
    /// The best value and its action indices on U^R; `None` if none is feasible.
    pub best: Option<(f64, Vec<u16>)>,
    /// Stage expansions made.
    pub nodes: u64,
}

/// Enumerates every sequence of `horizon` actions from `root` (the exact root, reset
/// by the caller); `threads` holds the scratch of each of the pool's threads.
pub fn search(
    pool: &rayon::ThreadPool,
    threads: &ThreadScratches,
    root: &RolloutSet,
    sc: &Scenario,
    objective: &Objective,
    horizon: usize,
) -> Outcome {
    let n_actions = sc.robot_actions().len();
    let per_first: Vec<Outcome> = pool.install(|| {
        (0..n_actions)
            .into_par_iter()
            .map(|a0| {
                let mut guard = threads.current();
                let th = &mut *guard;
                if th.stack.len() < horizon {
                    th.stack.resize_with(horizon, RolloutSet::new);
                }
                let mut out = Outcome {
                    best: None,
                    nodes: 1,
                };
                let (first, rest) = th.stack[..horizon].split_first_mut().expect("horizon ≥ 1");
                expand(sc, a0, root, first, &mut th.tmp, &mut th.step);
                if first.infeasible {
                    return out;
                }
                if horizon == 1 {
                    out.best = Some((objective.value(first), first.actions.clone()));
                } else {
                    descend(
                        sc,
                        objective,
                        first,
                        rest,
                        &mut th.tmp,
                        &mut th.step,
                        &mut out,
                    );
                }
                out
            })
            .collect()
    });
    let mut total = Outcome {
        best: None,
        nodes: 0,
    };
    for o in per_first {
        total.nodes += o.nodes;
        if let Some((v, seq)) = o.best {
            if total.best.as_ref().is_none_or(|(bv, _)| v > *bv) {
                total.best = Some((v, seq));
            }
        }
    }
    total
}

fn descend(
    sc: &Scenario,
    objective: &Objective,
    parent: &RolloutSet,
    stack: &mut [RolloutSet],
    tmp: &mut RolloutSet,
    step: &mut StepScratch,
    out: &mut Outcome,
) {
    let (child, rest) = stack.split_first_mut().expect("stack holds the horizon");
    for a in 0..sc.robot_actions().len() {
        if step.stopped() {
            return;
        }
        expand(sc, a, parent, child, tmp, step);
        out.nodes += 1;
        if child.infeasible {
            continue;
        }
        if rest.is_empty() {
            let v = objective.value(child);
            if out.best.as_ref().is_none_or(|(bv, _)| v > *bv) {
                out.best = Some((v, child.actions.clone()));
            }
        } else {
            descend(sc, objective, child, rest, tmp, step, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_prefix_is_an_expansion() {
        // 3 + 9.
        assert_eq!(expansions(3, 2), 12.0);
    }
}
