//! [`PlanProblem`]: what one plan (or one evaluation) works on, read from its
//! [`PlanInput`]: the exact rollouts to follow and how their result is scored.

use super::config::PlannerConfig;
use super::followed::Followed;
use super::objective::Objective;
use super::request::{EstimateKind, FeatureTerm, Information, PlanError, PlanInput, PlanMode};
use super::rollout::Scenario;
use crate::model::HumanParams;

// Test only: the problems built on this thread, so that a test can count a plan's.
#[cfg(test)]
thread_local! {
    pub(super) static BUILT: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// One plan's problem. Solvers may follow other hypotheses in their search (`dp`
/// prunes them) through [`PlanProblem::scenario`] and [`PlanProblem::objective`]; the plan
/// returned is always scored on [`PlanProblem::exact`].
pub struct PlanProblem<'a> {
    /// The request and the session it plans for.
    pub input: PlanInput<'a>,
    /// The planner's settings.
    pub config: &'a PlannerConfig,
    /// The exact rollouts: every φ* for probe ([`Followed::exact`]); for influence the
    /// one under φ̂ (`map`, `mean`) or the belief's ([`Followed::belief`]).
    pub exact: Followed,
    /// Probe only: the information measure.
    information: Option<Information>,
    /// Influence only: the objective's terms.
    influence: &'a [FeatureTerm],
    /// Influence `robust` only: the safety cost is the credible set's worst.
    worst_case: bool,
    /// The human the returned `predicted` states assume: the MAP hypothesis for
    /// probe, `belief` and `robust`, φ̂ for `map` and `mean`.
    pub predicted: HumanParams,
}

impl<'a> PlanProblem<'a> {
    /// The problem of `input`: for probe, the exact rollouts of every φ*
    /// ([`Followed::exact`]) and the MAP hypothesis for `predicted`; for influence,
    /// the one rollout under φ̂ (`map`, `mean`), or the belief's rollouts
    /// ([`Followed::belief`], `belief` and `robust`) with the MAP for `predicted`.
    pub fn new(input: &PlanInput<'a>, config: &'a PlannerConfig) -> Self {
        #[cfg(test)]
        BUILT.with(|n| n.set(n.get() + 1));
        let threshold = config.feasibility_threshold;
        let map = input.hypotheses[input.belief.map_index()];
        let (exact, information, influence, predicted) = match &input.spec.mode {
            PlanMode::Probe { information } => (
                Followed::exact(input, threshold),
                Some(*information),
                &[][..],
                map,
            ),
            PlanMode::Influence {
                objective,
                estimate,
            } => {
                let exact = match *estimate {
                    EstimateKind::Map | EstimateKind::Mean => {
                        Followed::single(estimate_params(input, *estimate))
                    }
                    EstimateKind::Belief => Followed::belief(input, threshold, None),
                    EstimateKind::Robust => {
                        Followed::belief(input, threshold, Some(input.config.level))
                    }
                };
                let predicted = match *estimate {
                    EstimateKind::Mean => exact.params[0],
                    _ => map,
                };
                (exact, None, &objective[..], predicted)
            }
        };
        let worst_case = matches!(
            input.spec.mode,
            PlanMode::Influence {
                estimate: EstimateKind::Robust,
                ..
            }
        );
        Self {
            input: *input,
            config,
            exact,
            information,
            influence,
            worst_case,
            predicted,
        }
    }

    /// Whether this is a probe plan (beliefs are tracked and scored).
    pub fn is_probe(&self) -> bool {
        self.information.is_some()
    }

    /// The rollouts of `followed` for this plan (exact likelihoods: `fast` off).
    pub fn scenario<'s>(&'s self, followed: &'s Followed) -> Scenario<'s> {
        Scenario {
            config: self.input.config,
            params: &followed.params,
            tracked: followed.tracked,
            track_belief: self.is_probe(),
            fast: false,
            influence: self.influence,
            hold: self.input.spec.hold,
            band: self.input.speed_band(),
            evidence_weight: self.input.evidence_weight,
        }
    }

    /// This plan's objective on the rollouts of `followed`.
    pub fn objective<'s>(&self, followed: &'s Followed) -> Objective<'s> {
        let safety_weight = self.input.spec.safety_weight;
        match self.information {
            Some(information) => Objective::Probe {
                prior: &followed.prior,
                prior_entropy: crate::model::entropy(&followed.prior),
                information,
                safety_weight,
            },
            None => Objective::Influence {
                safety_weight,
                worst_case: self.worst_case,
            },
        }
    }

    /// The refusal when no examined plan is feasible.
    pub fn no_plan(&self) -> PlanError {
        let band = self.input.speed_band();
        PlanError::NoFeasiblePlan {
            threshold: self.config.feasibility_threshold,
            band_min: band.min,
            band_max: band.max,
        }
    }
}

/// The human φ̂ a point-estimate influence plan assumes: the MAP hypothesis, or the
/// `mean` values acted on by the MAP hypothesis's family (`docs/model.md` §5).
fn estimate_params(input: &PlanInput, estimate: EstimateKind) -> HumanParams {
    let space = &input.config.space;
    let map = input.hypotheses[input.belief.map_index()];
    match estimate {
        EstimateKind::Map | EstimateKind::Belief | EstimateKind::Robust => map,
        EstimateKind::Mean => {
            let mut p = input.config.human.params;
            p.family = map.family;
            for (axis, value) in space.axes().iter().zip(input.belief.mean_estimate(space)) {
                axis.param.set(&mut p, value);
            }
            p
        }
    }
}
