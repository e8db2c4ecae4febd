//! The objective a plan maximises (`docs/model.md` §5), evaluated on a set of rollouts.

use super::probe;
use super::request::Information;
use super::rollout::RolloutSet;

/// The terms of a plan's objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms {
    /// The objective, `info_gain − λ·safety_cost` (probe) or the influence reward
    /// less `λ·safety_cost`.
    pub value: f64,
    /// Probe only, nats.
    pub info_gain: Option<f64>,
    /// m²·s.
    pub safety_cost: f64,
}

/// How a set of rollouts is scored.
#[derive(Debug, Clone, Copy)]
pub enum Objective<'a> {
    /// `info_gain − λ·safety_cost`; `prior` is the start belief in the rollouts'
    /// hypothesis order and `prior_entropy` its entropy.
    Probe {
        /// b, the start belief over the tracked hypotheses.
        prior: &'a [f64],
        /// H(b), nats.
        prior_entropy: f64,
        /// The information measure.
        information: Information,
        /// λ ≥ 0.
        safety_weight: f64,
    },
    /// `Σ_φ w(φ)·Σ_n r(s_n^φ) − λ·safety_cost` over the followed hypotheses (the one
    /// under φ̂ for `map` and `mean`, of weight 1).
    Influence {
        /// λ ≥ 0.
        safety_weight: f64,
        /// `robust`: the safety cost is the largest of the credible set's rollouts
        /// ([`super::rollout::Branch::credible`]) rather than their weighted mean.
        worst_case: bool,
    },
}

impl Objective<'_> {
    /// The objective's terms on the rollouts of `set` (a partial plan's so far, or a
    /// whole plan's).
    pub fn terms(&self, set: &RolloutSet) -> Terms {
        match *self {
            Objective::Probe {
                prior,
                prior_entropy,
                information,
                safety_weight,
            } => {
                let safety_cost = expected_safety(set);
                let info = probe::information(set, prior, prior_entropy, information);
                Terms {
                    value: info - safety_weight * safety_cost,
                    info_gain: Some(info),
                    safety_cost,
                }
            }
            Objective::Influence {
                safety_weight,
                worst_case,
            } => {
                let safety_cost = if worst_case {
                    worst_safety(set)
                } else {
                    expected_safety(set)
                };
                let reward: f64 = set.branches().iter().map(|b| b.weight * b.reward).sum();
                Terms {
                    value: reward - safety_weight * safety_cost,
                    info_gain: None,
                    safety_cost,
                }
            }
        }
    }

    /// [`Objective::terms`]' value alone: the score the searches rank by.
    pub fn value(&self, set: &RolloutSet) -> f64 {
        self.terms(set).value
    }
}

/// `Σ_φ w(φ)·safety_φ`, m²·s.
fn expected_safety(set: &RolloutSet) -> f64 {
    set.branches().iter().map(|b| b.weight * b.safety).sum()
}

/// `max_{φ in the credible set} safety_φ`, m²·s (0 without a credible member).
fn worst_safety(set: &RolloutSet) -> f64 {
    set.branches()
        .iter()
        .filter(|b| b.credible)
        .map(|b| b.safety)
        .fold(0.0, f64::max)
}
