//! Collisions: two vehicles of one lane overlapping, or a vehicle running past the end
//! of its lane. A collision stops the world and is reported, never hidden.
//!
//! Vehicle i behind j in one lane (x_i ≤ x_j) collides with it when the gap
//! `g = x_j − length_j − x_i < 0`, or when both stand at the same x. Within a step a
//! fast follower could jump over its leader entirely, so each vehicle is also checked
//! against the leader it had before the step: `x'_i > x'_j − length_j` is a collision
//! whichever is ahead afterwards.

use std::fmt;

use crate::road::Road;
use crate::vehicle::{Vehicle, VehicleId};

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
    use crate::road::tests::straight;
    use crate::vehicle::tests::car;
    use crate::vehicle::VehicleClass;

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
    fn vehicles_in_different_lanes_never_collide() {
        let vehicles = vec![
            car(0, VehicleClass::Robot, 0, 10.0, 20.0),
            car(1, VehicleClass::Background, 1, 10.0, 20.0),
        ];
        assert_eq!(find_overlap(&straight(2), &vehicles, 0.0, 0), None);
    }
}
