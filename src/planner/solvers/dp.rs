//! The `dp` solver: a forward dynamic program over the robot's speed lattice.
//!
//! Stage k's nodes are partial plans (u_0 … u_{k−1}), each carrying every branch of
//! its rollouts (states and projected beliefs). A node's *cell* is the sum of its
//! action indices: on a uniform action grid that is the robot's speed after k stages
//! (before clipping at 0), so stage k has at most `(|U^R| − 1)·k + 1` cells. Each
//! stage extends every kept node by every action (in parallel, `par_chunks` on the
//! planner's pool), scores the children by the objective of their partial rollouts,
//! and keeps the best `per_cell` feasible children of each cell. At the last stage
//! every feasible child competes; the best `candidates` by score are returned for
//! exact re-evaluation. Infeasible children are dropped at once.
//!
//! The objective is not additive over stages (the information gain is a function of
//! the final belief), so this is a heuristic DP: the kept partial plan of a cell is
//! the one whose rollouts so far score best.

use std::sync::{Mutex, MutexGuard, PoisonError};

use rayon::prelude::*;

use super::search::{Found, Listed, Search, SearchWork};
use crate::planner::budget::Phase;
use crate::planner::config::PlannerConfig;
use crate::planner::followed::{Followed, Pruning};
use crate::planner::objective::Objective;
use crate::planner::plan_problem::PlanProblem;
use crate::planner::rollout::{expand, RolloutSet, Scenario};
use crate::planner::scratch::{ThreadScratches, Workspace};

/// The `dp` solver, with its settings and its buffers. A probe search follows the
/// pruned hypotheses ([`Followed::pruned`]), their likelihoods from their utility
/// rows; an influence search, the one exact rollout.
#[derive(Debug, Default)]
pub struct Dp {
    settings: Settings,
    /// The buffers of the searches in flight, one set each, reused by the next.
    buffers: Mutex<Vec<Buffers>>,
}

/// `dp`'s knobs, each default stated once in [`Settings::DEFAULT`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Which hypotheses a probe search follows.
    pub pruning: Pruning,
    /// Partial plans kept per speed cell.
    pub per_cell: usize,
    /// At most this many cells survive a stage (the best by score): a beam over the
    /// lattice.
    pub max_cells: usize,
    /// Complete plans returned, best first, for the exact re-evaluation.
    pub candidates: usize,
    /// Children per `par_chunks` task.
    pub grain: usize,
}

impl Settings {
    /// The defaults (`docs/planner.md`, "Solvers").
    pub const DEFAULT: Self = Self {
        pruning: Pruning {
            follow_threshold: 1e-3,
            max_followed: 8,
            support_threshold: 1e-4,
            max_tracked: 12,
        },
        per_cell: 1,
        max_cells: 12,
        candidates: 2,
        grain: 1,
    };
}

impl Default for Settings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The reusable sets of one search.
#[derive(Debug, Default)]
struct Buffers {
    /// A stage's kept partial plans; `nodes[0]` is the root.
    nodes: Vec<RolloutSet>,
    /// A stage's children.
    children: Vec<RolloutSet>,
}

impl Dp {
    /// The idle buffers. Held only to push or pop; a lock poisoned elsewhere is
    /// taken over, as every buffer is overwritten before it is read.
    fn buffers(&self) -> MutexGuard<'_, Vec<Buffers>> {
        self.buffers.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Listed for Dp {
    const NAME: &'static str = "dp";

    /// The defaults: no flag sets `dp`'s knobs.
    fn new(_config: &PlannerConfig) -> Self {
        Self::default()
    }
}

impl Search for Dp {
    /// For a probe, the pruned hypotheses ([`Followed::pruned`]); for influence, the
    /// one exact rollout.
    fn follows(&self, problem: &PlanProblem) -> Option<Followed> {
        problem.is_probe().then(|| {
            let threshold = problem.config.feasibility_threshold;
            Followed::pruned(&problem.input, &self.settings.pruning, threshold)
        })
    }

    fn search(
        &self,
        problem: &PlanProblem,
        followed: &Followed,
        pool: &rayon::ThreadPool,
        ws: &Workspace,
    ) -> Found {
        // A search that panics drops its buffers; the next one allocates new ones.
        let mut buffers = self.buffers().pop().unwrap_or_default();
        if buffers.nodes.is_empty() {
            buffers.nodes.push(RolloutSet::new());
        }
        buffers.nodes[0].reset_root(problem.input.state, &followed.prior, &followed.members);
        let found = search(
            pool,
            &ws.threads,
            &mut buffers,
            &Scenario {
                // The pruned hypotheses' likelihoods come from their utility rows.
                fast: problem.is_probe(),
                ..problem.scenario(followed)
            },
            &problem.objective(followed),
            problem.input.spec.horizon,
            &self.settings,
        );
        self.buffers().push(buffers);
        found
    }

    /// `hold·E` steps following the hypotheses the search follows (pruned for a
    /// probe, the one rollout for influence); `candidates` re-evaluated.
    fn work(&self, problem: &PlanProblem, followed: &Followed) -> SearchWork {
        let input = &problem.input;
        let e = expansions(
            input.config.robot_actions.len(),
            input.spec.horizon,
            &self.settings,
        );
        let steps = (input.spec.hold as f64) * e;
        SearchWork {
            search: Phase::of(followed, problem.is_probe(), steps),
            candidates: self.settings.candidates.max(1),
        }
    }
}

/// `E = Σ_{k=0}^{K−1} |U^R|·min(w·((|U^R| − 1)·k + 1), w·c, |U^R|^k)`: the partial
/// plans kept at stage k — the cells of the speed lattice, at most `c` =
/// `max_cells` of them (the beam), times `w` = `per_cell` per cell — each extended
/// by every action.
pub fn expansions(robot_actions: usize, horizon: usize, settings: &Settings) -> f64 {
    let n = robot_actions as f64;
    let w = settings.per_cell.max(1) as f64;
    let beam = settings.max_cells.max(2) as f64;
    (0..horizon)
        .map(|k| {
            let cells = ((n - 1.0) * k as f64 + 1.0).min(beam);
            n * (w * cells).min(n.powi(k as i32))
        })
        .sum()
}

/// Runs the search of `horizon` stages from `buffers.nodes[0]` (the root), reusing
/// the sets of `buffers`; `threads` holds the scratch of each of the pool's threads.
fn search(
    pool: &rayon::ThreadPool,
    threads: &ThreadScratches,
    buffers: &mut Buffers,
    sc: &Scenario,
    objective: &Objective,
    horizon: usize,
    settings: &Settings,
) -> Found {
    let Buffers { nodes, children } = buffers;
    let n_actions = sc.robot_actions().len();
    let mut live = 1;
    let mut expanded = 0u64;
    for k in 0..horizon {
        let tasks = live * n_actions;
        if children.len() < tasks {
            children.resize_with(tasks, RolloutSet::new);
        }
        let parents = &nodes[..live];
        let grain = settings.grain.max(1);
        pool.install(|| {
            children[..tasks]
                .par_chunks_mut(grain)
                .enumerate()
                .for_each(|(c, chunk)| {
                    let mut guard = threads.current();
                    let th = &mut *guard;
                    for (i, child) in chunk.iter_mut().enumerate() {
                        if th.step.stopped() {
                            child.infeasible = true;
                            continue;
                        }
                        let task = c * grain + i;
                        let parent = &parents[task / n_actions];
                        expand(
                            sc,
                            task % n_actions,
                            parent,
                            child,
                            &mut th.tmp,
                            &mut th.step,
                        );
                        child.score = if child.infeasible {
                            f64::NEG_INFINITY
                        } else {
                            objective.value(child)
                        };
                    }
                });
        });
        expanded += tasks as u64;

        let mut order: Vec<usize> = (0..tasks).filter(|&i| !children[i].infeasible).collect();
        if k + 1 == horizon {
            order.sort_by(|&a, &b| {
                children[b]
                    .score
                    .total_cmp(&children[a].score)
                    .then(a.cmp(&b))
            });
            let candidates = order
                .iter()
                .take(settings.candidates.max(1))
                .map(|&i| children[i].actions.clone())
                .collect();
            return Found {
                candidates,
                nodes: expanded,
            };
        }
        order.sort_by(|&a, &b| {
            children[a]
                .cell
                .cmp(&children[b].cell)
                .then(children[b].score.total_cmp(&children[a].score))
                .then(a.cmp(&b))
        });
        let mut kept = Vec::with_capacity(order.len());
        let mut run = 0;
        for (pos, &i) in order.iter().enumerate() {
            if pos > 0 && children[order[pos - 1]].cell == children[i].cell {
                run += 1;
            } else {
                run = 0;
            }
            if run < settings.per_cell.max(1) {
                kept.push(i);
            }
        }
        // The beam: past `max_cells` cells, keep the best-scoring cell and cells
        // evenly spread over the occupied speed range (the partial score is myopic:
        // a plan that pays off late, like accelerating away, scores low early).
        let max_cells = settings.max_cells.max(2);
        let mut cells: Vec<(usize, f64)> = Vec::new();
        for &i in &kept {
            if cells.last().is_none_or(|&(c, _)| c != children[i].cell) {
                cells.push((children[i].cell, children[i].score));
            }
        }
        if cells.len() > max_cells {
            let best = (0..cells.len())
                .max_by(|&a, &b| cells[a].1.total_cmp(&cells[b].1).then(b.cmp(&a)))
                .expect("non-empty");
            let mut keep = vec![false; cells.len()];
            keep[best] = true;
            let spread = max_cells - 1;
            for t in 0..spread {
                keep[t * (cells.len() - 1) / (spread - 1).max(1)] = true;
            }
            let chosen: Vec<usize> = (0..cells.len())
                .filter(|&c| keep[c])
                .map(|c| cells[c].0)
                .collect();
            kept.retain(|&i| chosen.contains(&children[i].cell));
        }
        if nodes.len() < kept.len() {
            nodes.resize_with(kept.len(), RolloutSet::new);
        }
        for (j, &i) in kept.iter().enumerate() {
            std::mem::swap(&mut nodes[j], &mut children[i]);
        }
        live = kept.len();
        if live == 0 {
            return Found {
                candidates: Vec::new(),
                nodes: expanded,
            };
        }
    }
    Found {
        candidates: Vec::new(),
        nodes: expanded,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_lattice_has_414_expansions_within_the_beam() {
        let settings = Settings {
            per_cell: 1,
            max_cells: 12,
            ..Settings::DEFAULT
        };
        // 9·(1 + 9 + 12 + 12 + 12): stages 2–4 have 17, 25, 33 cells, the beam keeps 12.
        assert_eq!(expansions(9, 5, &settings), 414.0);
    }
}
