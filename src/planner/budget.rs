//! The work budget: a worst-case count of a plan's work, checked before planning so
//! that a request too big to answer in time is refused, naming its sizes
//! (docs/planner.md, "Work budget").

use super::followed::Followed;
use super::plan_problem::PlanProblem;
use super::request::{PlanError, PlanMode};

/// Work of one branch stepping one vehicle past another (each vehicle finds its
/// leader among the others), in units of one utility (and its exp): fitted to the
/// planner's counters and CPU time with `examples/plan_cost.rs`, like the next.
pub const PER_VEHICLE_PAIR: f64 = 0.8;

/// Work of one branch's step beside its utilities and vehicles (the human's
/// response context and action table, the grouping of its members), same unit.
pub const PER_BRANCH: f64 = 100.0;

/// One phase of a plan: `steps` rollout steps of one set of followed hypotheses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Rollout steps of the phase: `hold` per stage expansion.
    pub steps: f64,
    /// Members of positive weight: at most this many branches update a belief.
    pub updating: usize,
    /// Hypotheses of the beliefs' support with positive mass: the rows one belief
    /// update computes (0 when no belief is tracked).
    pub tracked: usize,
    /// `M`, the followed φ*: at most this many branches, each member one row.
    pub members: usize,
}

impl Phase {
    /// `steps` steps following `followed`, tracking its belief or not.
    pub fn of(followed: &Followed, tracks_belief: bool, steps: f64) -> Self {
        let (updating, tracked) = if tracks_belief {
            (
                followed.members.iter().filter(|m| m.weight > 0.0).count(),
                followed.prior.iter().filter(|&&p| p > 0.0).count(),
            )
        } else {
            (0, 0)
        };
        Self {
            steps,
            updating,
            tracked,
            members: followed.members.len(),
        }
    }

    /// The worst case of one step, every member its own branch:
    /// `|U^H|·(min(U, M)·T + M) + (c_v·V² + c_b)·M`.
    fn per_step(&self, human_actions: usize, vehicles: usize) -> f64 {
        let m = self.members as f64;
        let updating = self.updating.min(self.members) as f64;
        let v = vehicles as f64;
        let rows = updating * self.tracked as f64 + m;
        human_actions as f64 * rows + (PER_VEHICLE_PAIR * v * v + PER_BRANCH) * m
    }
}

/// The sizes of a request that its work grows with, for the refusal's message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    /// `h`: |Φ| for probe; for influence the hypotheses rolled out (no belief): 1
    /// for `map` and `mean`, the followed ones for `belief` and `robust`.
    pub hypotheses: usize,
    /// |U^H|.
    pub human_actions: usize,
    /// |U^R|.
    pub robot_actions: usize,
    /// K, stages.
    pub horizon: usize,
    /// Steps per stage.
    pub hold: usize,
    /// `V`, vehicles in the state.
    pub vehicles: usize,
}

impl Sizes {
    /// The sizes of `problem`'s request.
    pub fn of(problem: &PlanProblem) -> Self {
        let input = &problem.input;
        let cfg = input.config;
        Self {
            hypotheses: match input.spec.mode {
                PlanMode::Probe { .. } => input.hypotheses.len(),
                PlanMode::Influence { .. } => problem.exact.members.len(),
            },
            human_actions: cfg.human.actions.len(),
            robot_actions: cfg.robot_actions.len(),
            horizon: input.spec.horizon,
            hold: input.spec.hold,
            vehicles: input.state.vehicles().len(),
        }
    }
}

/// The worst-case work `W = Σ_phases steps·(|U^H|·(min(U, M)·T + M) + (c_v·V² +
/// c_b)·M)` of the search's phase and the exact re-evaluation's: each step
/// of each branch computes one utility row (|U^H| utilities) per member, and a
/// branch that carries belief mass one row (with its exps) per tracked hypothesis;
/// it steps its `V` vehicles (each finding its leader among the others); at worst
/// every member is its own branch. The constants are [`PER_VEHICLE_PAIR`] and
/// [`PER_BRANCH`].
pub fn work(phases: &[Phase], human_actions: usize, vehicles: usize) -> f64 {
    phases
        .iter()
        .map(|p| p.steps * p.per_step(human_actions, vehicles))
        .sum()
}

/// Refuses a request of `sizes` whose work `w` exceeds `budget`.
pub fn check(sizes: Sizes, w: f64, budget: f64) -> Result<(), PlanError> {
    let Sizes {
        hypotheses,
        human_actions,
        robot_actions,
        horizon,
        hold,
        vehicles,
    } = sizes;
    if w > budget {
        return Err(PlanError::OverBudget {
            work: w,
            budget,
            hypotheses,
            human_actions,
            robot_actions,
            horizon,
            hold,
            vehicles,
        });
    }
    Ok(())
}

/// `|U^R|^K`, saturating.
pub fn sequences(robot_actions: usize, horizon: usize) -> u64 {
    (robot_actions as u64)
        .checked_pow(horizon as u32)
        .unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phase(steps: f64, members: usize) -> Phase {
        Phase {
            steps,
            updating: members.min(8),
            tracked: members.min(12),
            members,
        }
    }

    #[test]
    fn vehicles_count_in_the_work() {
        let p = [phase(1980.0, 5)];
        let two = work(&p, 25, 2);
        let many = work(&p, 25, 64);
        // Measured (docs/planner.md): 64 vehicles took 13× the CPU time of 2.
        assert!((5.0..15.0).contains(&(many / two)), "{}", many / two);
    }

    #[test]
    fn each_member_counts_once_per_step_and_each_tracked_row_once_per_updating_branch() {
        let p = Phase {
            steps: 1.0,
            updating: 3,
            tracked: 10,
            members: 4,
        };
        let w = work(&[p], 2, 0);
        assert_eq!(w, 2.0 * (3.0 * 10.0 + 4.0) + PER_BRANCH * 4.0);
    }
}
