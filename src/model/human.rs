//! The human model the robot holds: utilities, likelihood and predicted response
//! (`docs/model.md` §3).

use strum::VariantArray;

use super::dynamics::{ballistic, State};
use super::grid::Grid;
use super::idm::IdmParams;

/// The human under one hypothesis φ = (family, θ): the model family that scores it and the
/// fields of the `human` object (`docs/model.md` §3.4), the estimated ones set by θ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanParams {
    /// The model family whose utility scores this hypothesis (`docs/model.md` §3.5).
    pub family: ModelFamily,
    /// V / IDM v0, m/s.
    pub desired_velocity: f64,
    /// G, m.
    pub desired_headway: f64,
    /// s0_h / IDM s0, m.
    pub min_gap: f64,
    /// T_h / IDM T, s.
    pub time_gap: f64,
    /// IDM a_max, m/s².
    pub a_max: f64,
    /// IDM b, m/s².
    pub b: f64,
    /// IDM δ.
    pub delta: f64,
    /// IDM b_max, m/s².
    pub b_max: f64,
    /// The Boltzmann rationality β > 0 of `docs/model.md` §3.3: estimable like the
    /// other fields, so each hypothesis carries its own.
    pub rationality: f64,
}

impl Default for HumanParams {
    /// [`HumanParams::DEFAULT`].
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl HumanParams {
    /// The human's defaults (`docs/model.md` §3.4): the paper's IDM driver
    /// ([`IdmParams::PAPER`]) for the shared fields, a desired headway G of 30 m, and
    /// the `features` family.
    pub const DEFAULT: Self = Self {
        family: ModelFamily::Features,
        desired_velocity: IdmParams::PAPER.v0,
        desired_headway: 30.0,
        min_gap: IdmParams::PAPER.min_gap,
        time_gap: IdmParams::PAPER.time_gap,
        a_max: IdmParams::PAPER.a_max,
        b: IdmParams::PAPER.b,
        delta: IdmParams::PAPER.delta,
        b_max: IdmParams::PAPER.b_max,
        rationality: HumanModel::DEFAULT_RATIONALITY,
    };

    /// These parameters as an IDM driver: v0 = V, T = T_h, s0 = s0_h.
    pub fn idm(&self) -> IdmParams {
        IdmParams {
            a_max: self.a_max,
            b: self.b,
            v0: self.desired_velocity,
            time_gap: self.time_gap,
            min_gap: self.min_gap,
            delta: self.delta,
            b_max: self.b_max,
        }
    }
}

/// Weights of the `features` utility's terms (all ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureWeights {
    /// `w_speed`, on `(v' − V)²`, per (m/s)².
    pub speed: f64,
    /// `w_accel`, on the action cost `u²`, per (m/s²)².
    pub accel: f64,
    /// `w_headway`, on `(g' − G)²`, per m² (with a leader only).
    pub headway: f64,
    /// `w_safety`, on `max(0, s0_h + T_h·v' − g')²`, per m² (with a leader only).
    pub safety: f64,
    /// `w_following`, on the dimensionless `((s0_h + T_h·v') / max(g', 0.1))²` (with a
    /// leader only): what makes the response depend on how close the leader is.
    pub following: f64,
}

impl FeatureWeights {
    /// The default weights: speed 1, accel 1, headway 0, safety 1, following 100.
    ///
    /// Calibrated on scenario 1's following state (`docs/planner.md`): the human 45 m
    /// behind the robot, both at 20 m/s, belief after 5 s of passive observation of an
    /// IDM human with v0 = 25 (it peaks at 22.3–23.6 m/s under these weights). With
    /// speed = accel = 1 the greedy response is `u ≈ 0.1·(V − v)`, so V shows in the
    /// human's action; `following` is what makes that depend on the robot
    /// (`docs/model.md` §3.1). At `following` = 1 (or 20) its pull at 40–60 m is too
    /// weak, and braking, which pushes every hypothesis against the action grid's edge
    /// differently, is the most informative plan; at 100 the follower's response is
    /// dominated by the gap when the robot stays close, so the probe plan is to
    /// accelerate away (5 s at +2 m/s²: info_gain 0.078 nats against 0.060 braking at
    /// −3 and 0.054 holding speed); past ~150 holding speed is as informative again.
    /// `safety` 1 only acts when the gap is below `s0_h + T_h·v'`; `headway` is off
    /// unless the desired headway is estimated.
    pub const DEFAULT: Self = Self {
        speed: 1.0,
        accel: 1.0,
        headway: 0.0,
        safety: 1.0,
        following: 100.0,
    };

    /// `w_accel·u²`, the action cost of the `features` utility: here, beside the
    /// weights, because the action table computes it once per action for the
    /// `features` rows.
    #[inline(always)]
    pub(crate) fn accel_cost(&self, u: f64) -> f64 {
        self.accel * u * u
    }
}

impl Default for FeatureWeights {
    /// [`FeatureWeights::DEFAULT`].
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A model family (`docs/model.md` §3): how a hypothesis scores the human's actions.
///
/// Only the list is here; what a family is — its wire name, parameters, utility and
/// likelihood — is its file under `family/`, and `family/mod.rs` maps each variant to
/// it (a variant without its line there does not compile).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, VariantArray)]
pub enum ModelFamily {
    /// The weighted utility over the next state, with the session's [`FeatureWeights`].
    Features,
    /// An IDM driver with unknown parameters: `r = −(u − a_φ)²`.
    Idm,
}

/// The human model of a session: the families it considers, the fixed parameters
/// (rationality β among them) and the action grid U^H.
#[derive(Debug, Clone, PartialEq)]
pub struct HumanModel {
    /// The listed model families, distinct and non-empty, in Φ's (model-major) order.
    pub families: Vec<ModelFamily>,
    /// The `features` family's weights (unused by `idm`).
    pub weights: FeatureWeights,
    /// The fields that are not estimated keep these values; `family` is the first
    /// listed one.
    pub params: HumanParams,
    /// U^H, m/s².
    pub actions: Grid,
}

/// What the human's utility needs of `(s, u_R)`, independent of φ and of the human's
/// action: the human's own kinematics and its leader's position after the step.
///
/// The leader is taken from `s` (`docs/model.md` §2.2); it moves by its own action (the
/// robot's `u_R`, or a background vehicle's IDM acceleration from `s`), which the human's
/// action cannot change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseContext {
    /// Step length, s.
    pub dt: f64,
    /// The human's position in `s`, m.
    pub x: f64,
    /// The human's speed in `s`, m/s.
    pub v: f64,
    /// The human's leader in `s`; `None` when it has none.
    pub leader: Option<LeaderContext>,
}

/// The human's leader in `s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderContext {
    /// Gap in `s`, m.
    pub gap: f64,
    /// Leader speed in `s`, m/s.
    pub v: f64,
    /// `x_j' − length_j` after the step, m: the human's gap in `s'` is this minus `x_h'`.
    pub rear_next: f64,
}

impl ResponseContext {
    /// The context of the human in `s` when the robot acts `u_r`; `background` gives
    /// the acceleration a background leader applies.
    pub fn new(s: &State, u_r: f64, background: &IdmParams, dt: f64) -> Self {
        let h = s.human_index();
        let human = s.human();
        let leader = s.leader(h).map(|j| {
            let lead = &s.vehicles()[j];
            let a = if j == s.robot_index() {
                u_r
            } else if j == h {
                unreachable!("a vehicle does not lead itself")
            } else {
                super::dynamics::idm_acceleration_in(s, j, background)
            };
            let (x_next, _) = ballistic(lead.x, lead.v, a, dt);
            LeaderContext {
                gap: s.gap_to(h, j),
                v: lead.v,
                rear_next: x_next - lead.length,
            }
        });
        Self {
            dt,
            x: human.x,
            v: human.v,
            leader,
        }
    }
}

impl HumanModel {
    /// The default Boltzmann rationality β.
    pub const DEFAULT_RATIONALITY: f64 = 1.0;
    /// The default action grid U^H: −4…2 m/s² in 25 steps of 0.25.
    pub const DEFAULT_ACTIONS: Grid = Grid::constant(-4.0, 2.0, 25);
}

/// The index of the first maximum.
#[inline]
pub fn argmax_first(values: &[f64]) -> usize {
    let mut best = 0;
    for (k, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] {
            best = k;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{Role, Vehicle};
    use super::*;

    fn weights(
        speed: f64,
        accel: f64,
        headway: f64,
        safety: f64,
        following: f64,
    ) -> FeatureWeights {
        FeatureWeights {
            speed,
            accel,
            headway,
            safety,
            following,
        }
    }

    /// A one-family model; `weights` for `features` (ignored by `idm`).
    fn model(family: ModelFamily, weights: FeatureWeights) -> HumanModel {
        HumanModel {
            families: vec![family],
            weights,
            params: HumanParams {
                family,
                ..HumanParams::default()
            },
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        }
    }

    /// Human at x = 0, v = 20 behind the robot at x = 30 (length 5), v = 20.
    fn following_state() -> State {
        State::new(vec![
            Vehicle {
                role: Role::Robot,
                lane: 0,
                x: 30.0,
                v: 20.0,
                length: 5.0,
            },
            Vehicle {
                role: Role::Human,
                lane: 0,
                x: 0.0,
                v: 20.0,
                length: 5.0,
            },
        ])
        .unwrap()
    }

    fn ctx(u_r: f64) -> ResponseContext {
        ResponseContext::new(&following_state(), u_r, &IdmParams::default(), 0.1)
    }

    #[test]
    fn the_context_moves_the_robot_leader_by_the_robot_action() {
        let c = ctx(1.0);
        let l = c.leader.unwrap();
        assert_eq!(l.gap, 25.0);
        // Robot: x' = 30 + 2 + 0.005 = 32.005; rear = 27.005.
        assert!((l.rear_next - 27.005).abs() < 1e-12);
    }

    #[test]
    fn each_features_term_matches_a_hand_computation() {
        let c = ctx(0.0);
        let p = HumanParams::default();
        let u = 1.0;
        // Human: v' = 20.1, x' = 2.005; robot x' = 32, rear 27; g' = 24.995.
        let (v1, g1) = (20.1, 24.995);
        let wanted: f64 = 2.0 + 1.5 * v1;
        let cases = [
            (weights(1.0, 0.0, 0.0, 0.0, 0.0), -(v1 - 25.0f64).powi(2)),
            (weights(0.0, 1.0, 0.0, 0.0, 0.0), -1.0),
            (weights(0.0, 0.0, 1.0, 0.0, 0.0), -(g1 - 30.0f64).powi(2)),
            (weights(0.0, 0.0, 0.0, 1.0, 0.0), -(wanted - g1).powi(2)),
            (weights(0.0, 0.0, 0.0, 0.0, 1.0), -(wanted / g1).powi(2)),
        ];
        for (w, expected) in cases {
            let m = model(ModelFamily::Features, w);
            let r = m.reward(&c, &p, u);
            assert!((r - expected).abs() < 1e-9, "{w:?}: {r} vs {expected}");
        }
    }

    #[test]
    fn without_a_leader_only_speed_and_accel_count() {
        let s = State::new(vec![
            Vehicle {
                role: Role::Robot,
                lane: 1,
                x: 30.0,
                v: 20.0,
                length: 5.0,
            },
            Vehicle {
                role: Role::Human,
                lane: 0,
                x: 0.0,
                v: 20.0,
                length: 5.0,
            },
        ])
        .unwrap();
        let c = ResponseContext::new(&s, 0.0, &IdmParams::default(), 0.1);
        let m = model(ModelFamily::Features, weights(1.0, 2.0, 5.0, 5.0, 5.0));
        let r = m.reward(&c, &HumanParams::default(), -1.0);
        assert!((r - (-(19.9f64 - 25.0).powi(2) - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn the_likelihood_is_a_softmax_over_the_action_grid() {
        let m = model(ModelFamily::Features, weights(1.0, 1.0, 0.0, 1.0, 1.0));
        let c = ctx(0.5);
        let p = HumanParams::default();
        let mut scratch = vec![0.0; 25];
        let total: f64 = (0..25)
            .map(|k| {
                m.log_likelihood(&c, &p, m.actions.value(k), &mut scratch)
                    .exp()
            })
            .sum();
        assert!((total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_idm_model_prefers_the_idm_acceleration() {
        let m = model(ModelFamily::Idm, weights(1.0, 1.0, 0.0, 1.0, 1.0));
        let c = ctx(0.0);
        let p = m.params;
        let a = p.idm().acceleration(20.0, Some((25.0, 20.0)));
        let mut scratch = vec![0.0; 25];
        let best = m.best_response(&c, &p, &mut scratch);
        assert!((best - a).abs() <= 0.125 + 1e-12, "grid step is 0.25");
        assert_eq!(m.reward(&c, &p, a), 0.0);
    }

    #[test]
    fn ties_in_the_best_response_go_to_the_lowest_index() {
        assert_eq!(argmax_first(&[1.0, 3.0, 3.0, 2.0]), 1);
    }
}
