//! Size limits on what one request may ask of the server. Every limit is a setting
//! (`coax --help`); the defaults are in docs/security.md.

/// Sizes past which input is refused with a 4xx naming the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest |Φ| of a session.
    pub max_hypotheses: usize,
    /// Most estimated parameters per session.
    pub max_parameters: usize,
    /// Largest action grid (U^H or U^R).
    pub max_actions: usize,
    /// Most vehicles in one state.
    pub max_vehicles: usize,
    /// Most observations in one batch.
    pub max_batch: usize,
    /// Largest |acceleration| accepted in an observation, m/s²: beyond it no
    /// vehicle is physical, and squares of it would overflow the utility.
    pub max_abs_action: f64,
    /// Most stages K of a plan.
    pub max_horizon: usize,
    /// Most steps a plan's stage may hold its action.
    pub max_hold: usize,
    /// Most sequences |U^R|^K the `exhaustive` solver enumerates.
    pub max_plan_sequences: u64,
    /// Largest worst-case planning work `W` (`planner::budget::work`, in utilities;
    /// docs/planner.md, "Work budget"). At the 1.7–8.1 ns of CPU per unit measured,
    /// the default is 68–324 s of one thread: past the request timeout on two threads
    /// even at the cheapest rate. It admits the joint 30×30 case (W ≈ 2.5·10⁹).
    pub max_plan_work: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_hypotheses: 4096,
            max_parameters: 4,
            max_actions: 101,
            max_vehicles: 64,
            max_batch: 1000,
            max_abs_action: 100.0,
            max_horizon: 20,
            max_hold: 100,
            max_plan_sequences: 200_000,
            max_plan_work: 4e10,
        }
    }
}
