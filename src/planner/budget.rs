//! The work budget: a worst-case count of likelihood evaluations, checked before
//! planning so that a request too big to answer in time is refused, naming its sizes.

use super::request::{PlanError, Solver};

/// Stage expansions of a solver without pruning:
/// - `dp`: `E = Σ_{k=0}^{K−1} |U^R|·min(w·((|U^R| − 1)·k + 1), |U^R|^k)`, the cells of
///   the speed lattice at stage k (times `w` partial plans kept per cell) extended by
///   every action;
/// - `exhaustive`: `E = Σ_{k=1}^{K} |U^R|^k`, every prefix.
pub fn expansions(solver: Solver, robot_actions: usize, horizon: usize, per_cell: usize) -> f64 {
    let n = robot_actions as f64;
    match solver {
        Solver::Dp => (0..horizon)
            .map(|k| {
                let cells = (per_cell as f64) * ((n - 1.0) * k as f64 + 1.0);
                n * cells.min(n.powi(k as i32))
            })
            .sum(),
        Solver::Exhaustive => (1..=horizon).map(|k| n.powi(k as i32)).sum(),
    }
}

/// Work of one rollout step beside its utilities, in the same unit (one utility
/// and exp): the step's own bookkeeping, measured (docs/planner.md, "Work budget").
pub const STEP_OVERHEAD: f64 = 4e4;

/// Work of one vehicle pair in one branch's step (each vehicle finds its leader and
/// follows it by IDM), in the same unit; measured likewise.
pub const PER_VEHICLE_PAIR: f64 = 15.0;

/// The worst-case work `W = hold·E·(c₀ + h²·|U^H| + c_v·h·V²)`: every step of every
/// expansion evaluates |U^H| utilities and exps for each of `h` tracked hypotheses
/// in each of up to `h` rollout branches, steps the `V` vehicles of each branch
/// (each finding its leader among the others), and pays a fixed `c₀`
/// ([`STEP_OVERHEAD`], [`PER_VEHICLE_PAIR`]). `h = |Φ|` for probe and `1` for
/// influence (one rollout, no belief).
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

/// Refuses a request whose work exceeds `budget`.
#[allow(clippy::too_many_arguments)]
pub fn check(
    solver: Solver,
    hypotheses: usize,
    human_actions: usize,
    robot_actions: usize,
    horizon: usize,
    hold: usize,
    per_cell: usize,
    budget: f64,
    vehicles: usize,
) -> Result<(), PlanError> {
    let e = expansions(solver, robot_actions, horizon, per_cell);
    let w = work(hypotheses, human_actions, hold, e, vehicles);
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

    #[test]
    fn the_reference_lattice_has_765_expansions() {
        // 9·(1 + 9 + 17 + 25 + 33).
        assert_eq!(expansions(Solver::Dp, 9, 5, 1), 765.0);
        assert_eq!(expansions(Solver::Exhaustive, 3, 2, 1), 12.0);
    }

    #[test]
    fn vehicles_count_in_the_work() {
        let e = expansions(Solver::Dp, 9, 3, 1);
        let two = work(5, 25, 10, e, 2);
        let many = work(5, 25, 10, e, 64);
        // Measured: 64 vehicles took 17× as long as 2 (docs/planner.md).
        assert!(many / two > 8.0, "{}", many / two);
    }

    #[test]
    fn the_joint_reference_case_fits_the_default_budget() {
        let w = work(900, 25, 10, expansions(Solver::Dp, 9, 5, 1), 3);
        assert!(w < crate::limits::Limits::default().max_plan_work, "{w:e}");
    }
}
