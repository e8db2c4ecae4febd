//! The states a plan leads to when the human acts by one known φ: the `predicted`
//! of a [`super::Plan`].

use super::followed::Followed;
use super::request::PlanInput;
use super::rollout::{expand, RolloutSet, Scenario, StepScratch};
use crate::model::{HumanParams, State};

/// The state after each stage of `actions` (indices on U^R) from `input.state` when
/// the human acts by `params`.
pub fn predict(input: &PlanInput, params: &HumanParams, actions: &[u16]) -> Vec<State> {
    let followed = Followed::single(*params);
    let sc = Scenario {
        config: input.config,
        params: &followed.params,
        tracked: followed.tracked,
        track_belief: false,
        fast: false,
        influence: &[],
        hold: input.spec.hold,
        band: input.speed_band(),
        evidence_weight: input.evidence_weight,
    };
    let mut cur = RolloutSet::new();
    cur.reset_root(input.state, &followed.prior, &followed.members);
    let (mut next, mut tmp, mut step) =
        (RolloutSet::new(), RolloutSet::new(), StepScratch::default());
    let mut out = Vec::with_capacity(actions.len());
    for &a in actions {
        expand(&sc, a as usize, &cur, &mut next, &mut tmp, &mut step);
        std::mem::swap(&mut cur, &mut next);
        out.push(cur.branches()[0].state.clone());
    }
    out
}
