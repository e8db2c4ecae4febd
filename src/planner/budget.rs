//! The work budget: a worst-case count of likelihood evaluations, checked before
//! planning so that a request too big to answer in time is refused, naming its sizes.

use super::request::{Mode, PlanError, PlanInput};

/// Work of one rollout step beside its utilities, in the same unit (one utility
/// and exp): the step's own bookkeeping, measured (docs/planner.md, "Work budget").
pub const STEP_OVERHEAD: f64 = 4e4;

/// Work of one vehicle pair in one branch's step (each vehicle finds its leader and
/// follows it by IDM), in the same unit; measured likewise.
pub const PER_VEHICLE_PAIR: f64 = 15.0;

/// The sizes of a request that its work grows with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    /// `h`: |Φ| for probe, 1 for influence (one rollout, no belief).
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
    pub fn of(input: &PlanInput) -> Self {
        let cfg = input.config;
        Self {
            hypotheses: match input.spec.mode {
                Mode::Probe { .. } => input.hypotheses.len(),
                Mode::Influence { .. } => 1,
            },
            human_actions: cfg.human.actions.len(),
            robot_actions: cfg.robot_actions.len(),
            horizon: input.spec.horizon,
            hold: input.spec.hold,
            vehicles: input.state.vehicles().len(),
        }
    }
}

/// The worst-case work `W = hold·E·(c₀ + h²·|U^H| + c_v·h·V²)`: every step of every
/// expansion (`E` of them, the solver's [`super::search::Search::expansions`])
/// evaluates |U^H| utilities and exps for each of `h` tracked hypotheses in each of
/// up to `h` rollout branches, steps the `V` vehicles of each branch (each finding
/// its leader among the others), and pays a fixed `c₀` ([`STEP_OVERHEAD`],
/// [`PER_VEHICLE_PAIR`]). `h = |Φ|` for probe and `1` for influence.
pub fn work(
    hypotheses: usize,
    human_actions: usize,
    hold: usize,
    expansions: f64,
    vehicles: usize,
) -> f64 {
    let h = hypotheses as f64;
    let v = vehicles as f64;
    let per_step = STEP_OVERHEAD + h * h * human_actions as f64 + PER_VEHICLE_PAIR * h * v * v;
    hold as f64 * expansions * per_step
}

/// Refuses a request of `sizes` whose work with `expansions` exceeds `budget`.
pub fn check(sizes: Sizes, expansions: f64, budget: f64) -> Result<(), PlanError> {
    let Sizes {
        hypotheses,
        human_actions,
        robot_actions,
        horizon,
        hold,
        vehicles,
    } = sizes;
    let w = work(hypotheses, human_actions, hold, expansions, vehicles);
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
    use super::super::config::PlannerConfig;
    use super::super::dp::Dp;
    use super::super::search::Search;
    use super::*;

    /// `dp`'s expansions with one partial plan per cell.
    fn dp_expansions(robot_actions: usize, horizon: usize) -> f64 {
        let config = PlannerConfig {
            per_cell: 1,
            ..PlannerConfig::default()
        };
        Dp.expansions(robot_actions, horizon, &config)
    }

    #[test]
    fn vehicles_count_in_the_work() {
        let e = dp_expansions(9, 3);
        let two = work(5, 25, 10, e, 2);
        let many = work(5, 25, 10, e, 64);
        // Measured: 64 vehicles took 17× as long as 2 (docs/planner.md).
        assert!(many / two > 8.0, "{}", many / two);
    }

    #[test]
    fn the_joint_reference_case_fits_the_default_budget() {
        let w = work(900, 25, 10, dp_expansions(9, 5), 3);
        assert!(w < crate::limits::Limits::default().max_plan_work, "{w:e}");
    }
}
