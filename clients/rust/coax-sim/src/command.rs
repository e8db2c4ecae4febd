//! What the robot is told to do for one step: the one thing a controller hands the
//! world.

/// The robot's action for one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotCommand {
    /// Acceleration over the step, m/s² (must be finite).
    pub accel: f64,
    /// Lane to move to at the end of the step; it happens only if safe
    /// (`World::request_lane_change` with the config's `robot_min_gap`).
    pub change_lane: Option<i32>,
}
