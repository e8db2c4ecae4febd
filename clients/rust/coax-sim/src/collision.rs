//! Collisions: two vehicles of one lane overlapping, or a vehicle running past the end
//! of its lane. A collision stops the world and is reported, never hidden.
//!
//! Vehicle i behind j in one lane (x_i ≤ x_j) collides with it when the gap
//! `g = x_j − length_j − x_i < 0`, or when both stand at the same x. Within a step a
//! fast follower could jump over its leader entirely, so each vehicle is also checked
//! against the leader it had before the step: `x'_i > x'_j − length_j` is a collision
//! whichever is ahead afterwards.

use std::fmt;

use crate::world::{Road, Vehicle, VehicleId};

/// What a vehicle ran into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Obstacle {
    /// Another vehicle of the same lane.
    Vehicle(VehicleId),
    /// The end of its lane at `x_end` (m).
    LaneEnd { lane: i32, x_end: f64 },
}

/// A collision at time `t` (s, the end of step `step`).
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    pub t: f64,
    pub step: u64,
    /// The vehicle that ran into the obstacle (the one behind).
    pub vehicle: VehicleId,
    pub obstacle: Obstacle,
    /// The lane it happened in.
    pub lane: i32,
    /// The bumper-to-bumper gap, m (< 0, or 0 for two vehicles at the same x).
    pub gap: f64,
}

impl fmt::Display for Collision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.obstacle {
            Obstacle::Vehicle(other) => write!(
                f,
                "collision at t = {:.1} s (step {}): vehicle {} ran into vehicle {} in lane {} (gap {:.2} m)",
                self.t, self.step, self.vehicle, other, self.lane, self.gap
            ),
            Obstacle::LaneEnd { lane, x_end } => write!(
                f,
                "collision at t = {:.1} s (step {}): vehicle {} ran past the end of lane {} at x = {:.1} m (by {:.2} m)",
                self.t, self.step, self.vehicle, lane, x_end, -self.gap
            ),
        }
    }
}

impl std::error::Error for Collision {}

/// The first pair of overlapping vehicles of one lane in `vehicles`, or a vehicle past
/// the end of its lane (the follower with the lowest listing index is reported first).
pub fn find_overlap(road: &Road, vehicles: &[Vehicle], t: f64, step: u64) -> Option<Collision> {
    for (i, me) in vehicles.iter().enumerate() {
        if let Some(c) = past_lane_end(road, me, t, step) {
            return Some(c);
        }
        for (j, other) in vehicles.iter().enumerate() {
            if i == j || other.lane != me.lane {
                continue;
            }
            // `me` is the one behind: strictly behind, or at the same x and listed later.
            let behind = me.x < other.x || (me.x == other.x && i > j);
            let gap = other.x - other.length - me.x;
            if behind && (gap < 0.0 || me.x == other.x) {
                return Some(Collision {
                    t,
                    step,
                    vehicle: me.id,
                    obstacle: Obstacle::Vehicle(other.id),
                    lane: me.lane,
                    gap,
                });
            }
        }
    }
    None
}

/// A collision made by one step from `before` to `after` (same vehicles, same order,
/// same lanes: lane changes come after this check): a vehicle that overlaps or passed
/// the leader it had before the step, then any overlap or lane-end overrun.
pub fn find_in_step(
    road: &Road,
    before: &[Vehicle],
    after: &[Vehicle],
    t: f64,
    step: u64,
) -> Option<Collision> {
    for (i, me) in before.iter().enumerate() {
        let mut ahead: Option<usize> = None;
        for (j, other) in before.iter().enumerate() {
            if j != i
                && other.lane == me.lane
                && other.x > me.x
                && ahead.is_none_or(|b| other.x < before[b].x)
            {
                ahead = Some(j);
            }
        }
        if let Some(j) = ahead {
            let gap = after[j].x - after[j].length - after[i].x;
            if gap < 0.0 {
                return Some(Collision {
                    t,
                    step,
                    vehicle: me.id,
                    obstacle: Obstacle::Vehicle(after[j].id),
                    lane: me.lane,
                    gap,
                });
            }
        }
    }
    find_overlap(road, after, t, step)
}

fn past_lane_end(road: &Road, me: &Vehicle, t: f64, step: u64) -> Option<Collision> {
    let end = road.end_of(me.lane)?;
    (me.x > end.x_end).then_some(Collision {
        t,
        step,
        vehicle: me.id,
        obstacle: Obstacle::LaneEnd {
            lane: end.lane,
            x_end: end.x_end,
        },
        lane: me.lane,
        gap: end.x_end - me.x,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::RobotCommand;
    use crate::lane_change::LaneChangeConfig;
    use crate::world::tests::{car, straight};
    use crate::world::{LaneEnd, StepError, VehicleClass, World};

    #[test]
    fn a_robot_driving_into_its_stopped_leader_is_a_reported_collision() {
        let vehicles = vec![
            car(0, VehicleClass::Robot, 0, 0.0, 20.0),
            car(1, VehicleClass::Background, 0, 30.0, 0.0),
        ];
        let mut world =
            World::new(straight(1), vehicles, 0.1, LaneChangeConfig::default()).unwrap();
        let full_speed = RobotCommand {
            accel: 0.0,
            change_lane: None,
        };
        let mut crash = None;
        for _ in 0..100 {
            match world.step(&full_speed) {
                Ok(_) => {}
                Err(StepError::Collision(c)) => {
                    crash = Some(c);
                    break;
                }
                Err(e) => panic!("{e}"),
            }
        }
        let crash = crash.expect("the robot must hit the stopped car");
        assert_eq!(crash.vehicle, 0);
        assert_eq!(crash.obstacle, Obstacle::Vehicle(1));
        assert!(crash.gap < 0.0);
        // Gap 25 m at 20 m/s: the overlap starts in the step ending at t = 1.3 s.
        assert!((crash.t - 1.3).abs() < 1e-9, "t = {}", crash.t);
        assert!(crash.to_string().contains("vehicle 0 ran into vehicle 1"));
        // The world stays stopped and keeps saying why.
        assert!(matches!(world.step(&full_speed), Err(StepError::Stopped(c)) if c == crash));
        assert_eq!(world.collision(), Some(&crash));
    }

    #[test]
    fn jumping_over_a_leader_within_one_step_is_still_a_collision() {
        let before = vec![
            car(0, VehicleClass::Robot, 0, 0.0, 100.0),
            car(1, VehicleClass::Background, 0, 6.0, 0.0),
        ];
        let mut after = before.clone();
        after[0].x = 15.0; // now 9 m ahead of the stopped car's front: no overlap left
        assert_eq!(find_overlap(&straight(1), &after, 0.1, 1), None);
        let c = find_in_step(&straight(1), &before, &after, 0.1, 1).unwrap();
        assert_eq!((c.vehicle, c.obstacle), (0, Obstacle::Vehicle(1)));
    }

    #[test]
    fn running_past_the_end_of_a_lane_is_a_collision_with_the_lane_end() {
        let road = crate::world::Road {
            lanes: 2,
            lane_end: Some(LaneEnd {
                lane: 0,
                x_end: 50.0,
                sight_distance: 500.0,
            }),
        };
        let vehicles = vec![car(0, VehicleClass::Robot, 0, 40.0, 20.0)];
        let mut world = World::new(road, vehicles, 0.1, LaneChangeConfig::default()).unwrap();
        let err = (0..20)
            .find_map(|_| world.step(&RobotCommand::default()).err())
            .unwrap();
        let StepError::Collision(c) = err else {
            panic!("{err}")
        };
        assert_eq!(
            c.obstacle,
            Obstacle::LaneEnd {
                lane: 0,
                x_end: 50.0
            }
        );
    }

    #[test]
    fn vehicles_in_different_lanes_never_collide() {
        let vehicles = vec![
            car(0, VehicleClass::Robot, 0, 10.0, 20.0),
            car(1, VehicleClass::Background, 1, 10.0, 20.0),
        ];
        assert_eq!(find_overlap(&straight(2), &vehicles, 0.0, 0), None);
    }
}
