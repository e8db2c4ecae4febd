//! What the planner is asked and what it answers (`docs/model.md` §5).

use super::solvers::name::Solver;
use crate::model::{Belief, HumanParams, Session, SessionConfig, SpeedBand, State};

/// The information measure of a probe plan.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Information {
    /// `Σ_φ* b(φ*)·JSD(b, b_T^φ*)`, nats (the paper's eq. 7).
    #[default]
    Jsd,
    /// `Σ_φ* b(φ*)·(H(b) − H(b_T^φ*))`, nats (expected entropy reduction).
    Entropy,
}

/// Which human an influence plan assumes (`docs/model.md` §5.5): one point estimate
/// φ̂, or the belief's most likely hypotheses, each rolled out on its own.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum EstimateKind {
    /// The grid values of the most likely hypothesis.
    #[default]
    Map,
    /// The belief-weighted mean of each estimated parameter (over all of Φ), acted
    /// on by the family of the most likely hypothesis.
    Mean,
    /// The expectation over the hypotheses carrying the belief's mass
    /// ([`super::followed::Followed::belief`]): tracking reward and safety cost.
    Belief,
    /// The tracking reward in expectation as for `Belief`, the safety cost the worst
    /// over the credible set at the session's level.
    Robust,
}

/// An influence feature of `docs/model.md` §5, read from a state `s_n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Feature {
    /// Robot speed, m/s.
    RobotSpeed,
    /// Human speed, m/s.
    HumanSpeed,
    /// The human's gap to its leader, m (no leader: the term is 0).
    HumanGap,
    /// The robot's gap to its leader, m (no leader: the term is 0).
    RobotGap,
    /// Robot position, m.
    RobotX,
    /// The robot's action in the step that led to `s_n`, m/s².
    RobotAccel,
}

/// One term `−weight·(feature − target)²` of the influence objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureTerm {
    /// The state feature this term scores.
    pub feature: Feature,
    /// In the feature's unit.
    pub target: f64,
    /// ≥ 0, per unit².
    pub weight: f64,
}

/// Probe or influence.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanMode {
    /// Learn about the human: maximise the information gain about φ less the safety
    /// cost (`docs/model.md` §5.1, the paper's eq. 7).
    Probe {
        /// The information measure maximised.
        information: Information,
    },
    /// Steer the human: maximise the feature objective less the safety cost, on one
    /// rollout under φ̂ or in expectation over the belief (`docs/model.md` §5.5, the
    /// paper's eq. 10). `objective` is non-empty.
    Influence {
        /// The terms `−weight·(feature − target)²`, summed over the plan's steps.
        objective: Vec<FeatureTerm>,
        /// Which human the plan assumes.
        estimate: EstimateKind,
    },
}

/// A validated plan request (built by `wire::PlanRequest::validate`).
///
/// Requirements: `horizon ≥ 1`, `hold ≥ 1`, `safety_weight` finite and ≥ 0, every
/// influence term finite with weight ≥ 0.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSpec {
    /// Probe or influence, with the mode's own settings.
    pub mode: PlanMode,
    /// K, stages.
    pub horizon: usize,
    /// Steps of the session's `dt` each stage's action is held for.
    pub hold: usize,
    /// The solver that searches the plans.
    pub solver: Solver,
    /// λ ≥ 0, the weight of the safety cost.
    pub safety_weight: f64,
    /// This plan's robot speed band; `None`: the session's.
    pub robot_speed: Option<SpeedBand>,
}

impl PlanSpec {
    /// The default number of stages K.
    pub const DEFAULT_HORIZON: usize = 5;
    /// The default steps of `dt` each stage's action is held for.
    pub const DEFAULT_HOLD: usize = 10;
    /// The default weight λ of the safety cost.
    pub const DEFAULT_SAFETY_WEIGHT: f64 = 1.0;
}

/// Everything one plan needs, borrowed from the session and the request. Planning
/// changes nothing of it.
#[derive(Debug, Clone, Copy)]
pub struct PlanInput<'a> {
    /// The session's configuration.
    pub config: &'a SessionConfig,
    /// The session's hypotheses, `config.hypotheses()`.
    pub hypotheses: &'a [HumanParams],
    /// The current belief b over Φ.
    pub belief: &'a Belief,
    /// η, the weight the session gives an observation's evidence
    /// (`docs/model.md` §4.6): the rollouts' updates use it, so that a probe plan is
    /// scored by what the belief will actually learn (1: the paper's recursion).
    pub evidence_weight: f64,
    /// The state s to plan from.
    pub state: &'a State,
    /// The validated request.
    pub spec: &'a PlanSpec,
}

impl<'a> PlanInput<'a> {
    /// `spec` from `state` on `session`'s belief.
    pub fn of(session: &'a Session, state: &'a State, spec: &'a PlanSpec) -> Self {
        Self {
            config: session.config(),
            hypotheses: session.hypotheses(),
            belief: session.belief(),
            evidence_weight: session.evidence_weight(),
            state,
            spec,
        }
    }

    /// The speed band this plan keeps to: the request's, else the session's.
    pub fn speed_band(&self) -> SpeedBand {
        self.spec.robot_speed.unwrap_or(self.config.robot_speed)
    }
}

/// A plan and its exact objective.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// u_0 … u_{K−1}, m/s², points of U^R.
    pub actions: Vec<f64>,
    /// The exact objective of `actions`: `info_gain − λ·safety_cost` (probe) or
    /// `Σ_n −Σ_f w_f (f(s_n) − target_f)² − λ·safety_cost` (influence).
    pub value: f64,
    /// Probe only: the information measure, nats.
    pub info_gain: Option<f64>,
    /// See [`super::safety`], m²·s.
    pub safety_cost: f64,
    /// The state after each stage (K states): under the MAP hypothesis for probe and
    /// for the `belief` and `robust` estimates, under φ̂ for `map` and `mean`.
    pub predicted: Vec<State>,
    /// The solver that found the plan.
    pub solver: Solver,
    /// Stage expansions (partial plans extended by one stage) during the search,
    /// plus the stages of the exact re-evaluations.
    pub nodes: u64,
    /// Wall-clock planning time, µs.
    pub micros: u64,
    /// Of which the search (before the exact re-evaluation and prediction), µs.
    pub search_micros: u64,
    /// Utility rows `r_φ(s_n, u_R, ·)` on U^H computed by the search: the unit of
    /// work (a row is |U^H| utilities, and |U^H| exps when its hypothesis is
    /// tracked).
    pub search_rows: u64,
    /// Utility rows computed by the exact re-evaluation of the search's candidates.
    pub exact_rows: u64,
    /// Rollout branches stepped (each steps every vehicle), search and re-evaluation.
    pub branch_steps: u64,
}

/// Why no plan is returned. Each variant is a client error (4xx): the request is
/// well-formed but too big, or has no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The plan was abandoned ([`super::Planner::plan_cancellable`]): its request
    /// timed out, its client went away, or the server is stopping.
    #[error("planning was stopped before it finished")]
    Cancelled,
    /// The worst-case work of the request exceeds the configured budget.
    #[error(
        "planning work {work:.3e} exceeds the budget {budget:.3e} \
         (|Φ| = {hypotheses}, |U^H| = {human_actions}, |U^R| = {robot_actions}, \
         K = {horizon}, hold = {hold}, vehicles = {vehicles})"
    )]
    OverBudget {
        /// The request's worst-case work, in units of one utility
        /// ([`super::budget::work`]).
        work: f64,
        /// The largest work accepted, same unit.
        budget: f64,
        /// |Φ| for probe; for influence the hypotheses rolled out (1 for `map` and
        /// `mean`).
        hypotheses: usize,
        /// |U^H|.
        human_actions: usize,
        /// |U^R|.
        robot_actions: usize,
        /// K, stages.
        horizon: usize,
        /// Steps per stage.
        hold: usize,
        /// Vehicles in the state.
        vehicles: usize,
    },
    /// `exhaustive` would enumerate more sequences than allowed.
    #[error("exhaustive planning would enumerate |U^R|^K = {sequences} sequences, more than the limit {limit}")]
    TooManySequences {
        /// |U^R|^K, saturating at `u64::MAX`.
        sequences: u64,
        /// The most sequences the exhaustive solver enumerates.
        limit: u64,
    },
    /// Every plan the solver examined leaves the robot speed band (or moves further
    /// outside it), or lets two vehicles overlap under a hypothesis of weight above
    /// the feasibility threshold.
    #[error(
        "no feasible plan: every examined plan takes the robot out of its speed band \
         [{band_min}, {band_max}] m/s or makes two vehicles overlap under a hypothesis \
         of weight above {threshold}"
    )]
    NoFeasiblePlan {
        /// The feasibility threshold on b(φ*).
        threshold: f64,
        /// The lower edge of the robot's speed band, m/s.
        band_min: f64,
        /// The upper edge, m/s; +∞ when the band has none.
        band_max: f64,
    },
}
