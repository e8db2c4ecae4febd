//! The probe objective of `docs/model.md` §5 (the paper's eq. 7) over a set of rollouts.

use super::request::Information;
use super::rollout::RolloutSet;
use crate::model::{entropy, jsd};

/// The information measure of a set of rollouts from the belief `prior` (the belief
/// the rollouts started from, in the rollouts' hypothesis order), nats:
///
/// ```text
/// jsd:     Σ_φ* b(φ*)·JSD(b, b_T^φ*)
/// entropy: Σ_φ* b(φ*)·(H(b) − H(b_T^φ*))
/// ```
///
/// Every φ* of one rollout branch shares its final belief, so the sum runs over
/// branches with the branch's total weight. `prior_entropy` is `H(prior)`.
pub fn information(
    set: &RolloutSet,
    prior: &[f64],
    prior_entropy: f64,
    measure: Information,
) -> f64 {
    set.branches()
        .iter()
        .map(|b| {
            let gain = match measure {
                Information::Jsd => jsd(prior, b.belief.probs()),
                Information::Entropy => prior_entropy - entropy(b.belief.probs()),
            };
            b.weight * gain
        })
        .sum()
}
