//! The exact objective of a given plan: its rollouts from the start, scored.

use super::objective::Objective;
use super::plan_problem::PlanProblem;
use super::rollout::{expand, RolloutSet, Scenario};
use super::scratch::ThreadScratch;

/// The exact objective of one plan ([`super::Planner::evaluate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The objective: `info_gain − λ·safety_cost` (probe) or the influence reward
    /// less `λ·safety_cost`.
    pub value: f64,
    /// Probe only: the information measure, nats.
    pub info_gain: Option<f64>,
    /// The safety cost, m²·s.
    pub safety_cost: f64,
    /// False when some rollout overlaps under a hypothesis above the threshold.
    pub feasible: bool,
}

/// The exact objective of the plan with action indices `actions` (on U^R), on
/// `problem`'s exact rollouts, whatever solver its request names.
pub fn evaluate(problem: &PlanProblem, actions: &[usize]) -> Evaluation {
    let exact = &problem.exact;
    let mut root = RolloutSet::new();
    root.reset_root(problem.input.state, &exact.prior, &exact.members);
    let seq: Vec<u16> = actions.iter().map(|&a| a as u16).collect();
    evaluate_sequence(
        &problem.scenario(exact),
        &problem.objective(exact),
        &root,
        &seq,
        &mut ThreadScratch::default(),
    )
}

/// Rolls `actions` out from `root` and scores the result. An infeasible prefix ends
/// the rollout: every extension of it is infeasible too.
pub fn evaluate_sequence(
    sc: &Scenario,
    objective: &Objective,
    root: &RolloutSet,
    actions: &[u16],
    th: &mut ThreadScratch,
) -> Evaluation {
    #[cfg(test)]
    if std::mem::take(&mut th.panic_once) {
        panic!("a test forces a panic in the exact evaluation");
    }
    if th.stack.len() < 2 {
        th.stack.resize_with(2, RolloutSet::new);
    }
    let (a, b) = th.stack.split_at_mut(1);
    let (cur, next) = (&mut a[0], &mut b[0]);
    let mut feasible = true;
    for (k, &u) in actions.iter().enumerate() {
        if k == 0 {
            expand(sc, u as usize, root, cur, &mut th.tmp, &mut th.step);
        } else {
            expand(sc, u as usize, cur, next, &mut th.tmp, &mut th.step);
            std::mem::swap(cur, next);
        }
        if cur.infeasible {
            feasible = false;
            break;
        }
    }
    let terms = objective.terms(cur);
    Evaluation {
        value: terms.value,
        info_gain: terms.info_gain,
        safety_cost: terms.safety_cost,
        feasible,
    }
}
