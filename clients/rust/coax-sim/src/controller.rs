//! What drives the robot: a [`RobotController`] looks at the world before each step
//! and returns a [`RobotCommand`] (its own module, so that the world, which takes
//! commands, does not depend on the controllers that make them).
//!
//! A server-backed controller (Coax) implements the same trait: it reads the state
//! from [`World::vehicles`], asks the server, and may report what it believes through
//! [`RobotController::notes`] so the recorder writes it next to the trajectory.

use crate::command::RobotCommand;
use crate::metrics::Notes;
use crate::world::World;

/// Drives the robot, one step at a time.
pub trait RobotController {
    /// The command for the step that starts at time `t` (s) from `world`'s state.
    fn act(&mut self, t: f64, world: &World) -> RobotCommand;

    /// What the controller wants recorded with the state after the step (belief
    /// entropy, estimates, mode). Called once after every step.
    fn notes(&self) -> Notes {
        Notes::default()
    }
}

/// A controller from a closure `(t, world) -> command`, for quick scripted robots.
pub fn from_fn<F: FnMut(f64, &World) -> RobotCommand>(f: F) -> FromFn<F> {
    FromFn(f)
}

/// See [`from_fn`].
pub struct FromFn<F>(pub F);

impl<F: FnMut(f64, &World) -> RobotCommand> RobotController for FromFn<F> {
    fn act(&mut self, t: f64, world: &World) -> RobotCommand {
        (self.0)(t, world)
    }
}

/// Holds a target speed with a proportional controller, the passive robot:
///
/// ```text
/// a = clamp(k·(v_target − v), −3, 2)   m/s²
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldSpeed {
    /// Speed to hold, m/s.
    pub target: f64,
    /// Gain k, 1/s. With dt = 0.1 s any k < 20 is stable; 1 reaches the target
    /// within a few seconds without overshoot.
    pub gain: f64,
}

impl HoldSpeed {
    /// Least acceleration, m/s².
    pub const MIN_ACCEL: f64 = -3.0;
    /// Largest acceleration, m/s².
    pub const MAX_ACCEL: f64 = 2.0;

    /// Holds `target` (m/s) with gain 1/s.
    pub fn new(target: f64) -> Self {
        Self { target, gain: 1.0 }
    }

    /// The acceleration at speed `v` (m/s).
    pub fn accel(&self, v: f64) -> f64 {
        (self.gain * (self.target - v)).clamp(Self::MIN_ACCEL, Self::MAX_ACCEL)
    }
}

impl RobotController for HoldSpeed {
    fn act(&mut self, _t: f64, world: &World) -> RobotCommand {
        RobotCommand {
            accel: world.robot().map_or(0.0, |r| self.accel(r.v)),
            change_lane: None,
        }
    }

    fn notes(&self) -> Notes {
        Notes {
            mode: Some("hold".into()),
            ..Notes::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_speed_is_proportional_and_clamped_to_minus_3_and_2() {
        let hold = HoldSpeed::new(20.0);
        assert_eq!(hold.accel(19.5), 0.5);
        assert_eq!(hold.accel(10.0), 2.0);
        assert_eq!(hold.accel(30.0), -3.0);
        assert_eq!(hold.accel(20.0), 0.0);
    }
}
