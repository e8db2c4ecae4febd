//! A tiny car-following world per robot: a lead car, the robot behind it, and the
//! human behind the robot, all in one lane, each driven by the world's IDM
//! (`coax_sim::idm`, `docs/model.md` §2.4) with [`driver`]'s parameters.
//! The robot adds a slow sinusoidal perturbation (so its human has something to
//! react to) or applies the action of its last plan.

use coax::model::{HumanModel, SessionConfig, Vehicle};
use coax_client::wire::{Observation, TrafficState, VehicleRole, VehicleState};
use coax_sim::idm::{IdmParams, Lead};

/// Step length, s: the session's `dt` (its default).
pub const DT: f64 = SessionConfig::DEFAULT_DT;
/// Every car's length, m (the wire's default).
const LENGTH: f64 = Vehicle::DEFAULT_LENGTH;
/// The robot's action grid U^R (the server's default), m/s².
pub const ROBOT_ACTIONS: (f64, f64) = (
    SessionConfig::DEFAULT_ROBOT_ACTIONS.min(),
    SessionConfig::DEFAULT_ROBOT_ACTIONS.max(),
);
/// The human's action grid U^H (the server's default), m/s²: observed human
/// accelerations are kept inside it.
const HUMAN_ACTIONS: (f64, f64) = (
    HumanModel::DEFAULT_ACTIONS.min(),
    HumanModel::DEFAULT_ACTIONS.max(),
);

/// Every driver's IDM with desired speed `v0` (m/s): a = 1 m/s², b = 1.67 m/s²,
/// T = 1.5 s, s0 = 2 m, δ = 4, b_max = 4·b = 6.68 m/s². That b_max lies below the
/// floors of both action grids, so the IDM's braking clamp never changes an action
/// that the grids' clamp lets through.
fn driver(v0: f64) -> IdmParams {
    IdmParams {
        a_max: 1.0,
        b: 1.67,
        v0,
        time_gap: 1.5,
        min_gap: 2.0,
        delta: 4.0,
        b_max: 4.0 * 1.67,
    }
}

#[derive(Debug, Clone, Copy)]
struct Car {
    /// Front-bumper position, m.
    x: f64,
    /// Speed, m/s.
    v: f64,
}

impl Car {
    /// Semi-implicit Euler over one step with acceleration `a` (m/s²); speed ≥ 0.
    fn advance(&mut self, a: f64) {
        let v = (self.v + a * DT).max(0.0);
        self.x += 0.5 * (self.v + v) * DT;
        self.v = v;
    }

    fn gap_to(&self, lead: &Car) -> Lead {
        Lead {
            gap: lead.x - LENGTH - self.x,
            v: lead.v,
        }
    }
}

/// One robot's world.
#[derive(Debug, Clone)]
pub struct World {
    /// Simulated time, s.
    t: f64,
    lead: Car,
    robot: Car,
    human: Car,
    /// The lead's desired speed, m/s.
    lead_v0: f64,
    /// The robot's desired speed, m/s.
    robot_v0: f64,
    /// The human's true desired speed, m/s (what the session estimates).
    human_v0: f64,
    /// Phase of the robot's perturbation, rad.
    phase: f64,
}

impl World {
    /// A world whose parameters vary with `ordinal` (deterministic, no RNG): the
    /// human's desired speed cycles through 16–32 m/s.
    pub fn new(ordinal: u64) -> Self {
        let spread = |k: u64, n: u64| (ordinal.wrapping_mul(k) % n) as f64 / n as f64;
        Self {
            t: 0.0,
            lead: Car { x: 100.0, v: 20.0 },
            robot: Car { x: 60.0, v: 20.0 },
            human: Car { x: 20.0, v: 20.0 },
            lead_v0: 20.0 + 4.0 * spread(7, 13),
            robot_v0: 26.0,
            human_v0: 16.0 + 16.0 * spread(11, 17),
            phase: std::f64::consts::TAU * spread(5, 23),
        }
    }

    /// The state as the robot reports it.
    pub fn state(&self) -> TrafficState {
        let car = |id: &str, role, c: &Car| VehicleState {
            id: id.into(),
            role,
            lane: 0,
            x: c.x,
            v: c.v,
            length: LENGTH,
        };
        TrafficState {
            vehicles: vec![
                car("lead", VehicleRole::Background, &self.lead),
                car("robot", VehicleRole::Robot, &self.robot),
                car("human", VehicleRole::Human, &self.human),
            ],
        }
    }

    /// The robot's own action: follow the lead, plus a ±0.6 m/s² wave of period 8 s.
    pub fn robot_default_action(&self) -> f64 {
        let follow =
            driver(self.robot_v0).acceleration(self.robot.v, Some(self.robot.gap_to(&self.lead)));
        let wave = 0.6 * (std::f64::consts::TAU * self.t / 8.0 + self.phase).sin();
        (follow + wave).clamp(ROBOT_ACTIONS.0, ROBOT_ACTIONS.1)
    }

    /// Everyone acts for one step, the robot by `robot_action` (m/s², clamped to
    /// U^R); returns the observation `(s, u_R, u_H)` of that step, numbered `step`.
    pub fn advance(&mut self, step: u64, robot_action: f64) -> Observation {
        let robot_action = robot_action.clamp(ROBOT_ACTIONS.0, ROBOT_ACTIONS.1);
        let state = self.state();
        let lead_action = driver(self.lead_v0).acceleration(self.lead.v, None);
        let human_action = driver(self.human_v0)
            .acceleration(self.human.v, Some(self.human.gap_to(&self.robot)))
            .clamp(HUMAN_ACTIONS.0, HUMAN_ACTIONS.1);
        self.lead.advance(lead_action);
        self.robot.advance(robot_action);
        self.human.advance(human_action);
        self.t += DT;
        Observation {
            step,
            state,
            robot_action,
            human_action,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_drive_stays_collision_free_with_actions_inside_the_grids() {
        for ordinal in 0..50 {
            let mut world = World::new(ordinal);
            for step in 1..=6_000 {
                let u = world.robot_default_action();
                let obs = world.advance(step, u);
                assert!((-4.0..=2.0).contains(&obs.human_action));
                assert!((-3.0..=2.0).contains(&obs.robot_action));
                let gap_robot = world.robot.gap_to(&world.lead).gap;
                let gap_human = world.human.gap_to(&world.robot).gap;
                assert!(gap_robot > 0.0 && gap_human > 0.0, "crash at {step}");
            }
        }
    }

    #[test]
    fn at_equilibrium_behind_an_equal_speed_leader_the_idm_does_not_accelerate() {
        let (v, v0): (f64, f64) = (20.0, 25.0);
        let s_e = (2.0 + 1.5 * v) / (1.0 - (v / v0).powi(4)).sqrt();
        assert!(driver(v0).acceleration(v, Some(Lead { gap: s_e, v })).abs() < 1e-12);
        assert!(driver(v0).acceleration(v0, None).abs() < 1e-12);
    }
}
