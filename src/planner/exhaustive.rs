//! The `exhaustive` solver: every sequence of U^R^K, depth first, sharing each
//! prefix's rollouts with all its extensions; parallel over the first action.
//! An infeasible prefix prunes its subtree (every extension overlaps too). Ties go
//! to the lexicographically smallest sequence of action indices.

use std::sync::Mutex;

use rayon::prelude::*;

use super::objective::Objective;
use super::pool::ThreadScratch;
use super::rollout::{expand, RolloutSet, Scenario, StepScratch};

/// The best sequence with its value (None: every sequence infeasible) and the
/// number of stage expansions.
pub struct Outcome {
    pub best: Option<(f64, Vec<u16>)>,
    pub nodes: u64,
}

pub fn search(
    pool: &rayon::ThreadPool,
    threads: &[Mutex<ThreadScratch>],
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
                let t = rayon::current_thread_index().unwrap_or(0);
                let mut guard = threads[t].lock().expect("scratch lock");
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
