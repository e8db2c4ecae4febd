//! The road and who is ahead of whom on it: lanes, the lane that ends, a driver's
//! leader (the vehicle or lane end it follows) and follower, and the free gaps of a
//! lane.

use serde::{Deserialize, Serialize};

use crate::idm::Lead;
use crate::vehicle::{Vehicle, VehicleId};

/// One lane that ends at `x_end`; vehicles in it see a stopped obstacle of length 0
/// there once it is within `sight_distance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaneEnd {
    /// The lane that ends.
    pub lane: i32,
    /// Where it ends, m along the road: a front bumper past it is a collision.
    pub x_end: f64,
    /// How far ahead a driver sees the end, m. IDM's braking term
    /// `v·Δv/(2√(a_max·b))` makes a stopped obstacle felt from ~10 s ahead; a finite
    /// sight distance keeps the lane end from perturbing a human being probed far
    /// upstream of it.
    pub sight_distance: f64,
}

/// A straight multi-lane road, optionally with one lane that ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Road {
    /// Number of lanes: lanes are 0..lanes.
    pub lanes: i32,
    /// The lane that ends, if any.
    pub lane_end: Option<LaneEnd>,
}

impl Road {
    /// Whether `lane` exists.
    pub fn has_lane(&self, lane: i32) -> bool {
        (0..self.lanes).contains(&lane)
    }

    /// The end of `lane`, if it ends.
    pub fn end_of(&self, lane: i32) -> Option<&LaneEnd> {
        self.lane_end.as_ref().filter(|end| end.lane == lane)
    }
}

/// What a vehicle follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ahead {
    /// Another vehicle.
    Vehicle(VehicleId),
    /// The end of the vehicle's lane (stopped, length 0).
    LaneEnd,
}

/// A vehicle's leader: what it follows, the bumper-to-bumper gap (m) and its speed (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leader {
    pub ahead: Ahead,
    /// g = x_leader − length_leader − x (for a lane end, x_end − x), m.
    pub gap: f64,
    /// The leader's speed, m/s (0 for a lane end).
    pub v: f64,
}

impl Leader {
    /// The IDM's view of this leader.
    pub fn lead(&self) -> Lead {
        Lead {
            gap: self.gap,
            v: self.v,
        }
    }
}

/// A free stretch between two consecutive vehicles of one lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneGap {
    /// The vehicle in front of the gap.
    pub front: VehicleId,
    /// The vehicle behind the gap.
    pub rear: VehicleId,
    /// Rear bumper of the front vehicle, m.
    pub x_front: f64,
    /// Front bumper of the rear vehicle, m.
    pub x_rear: f64,
}

impl LaneGap {
    /// Length of the free stretch, m.
    pub fn length(&self) -> f64 {
        self.x_front - self.x_rear
    }

    /// Middle of the free stretch, m.
    pub fn middle(&self) -> f64 {
        0.5 * (self.x_front + self.x_rear)
    }
}

/// The leader of a driver at position `x` (m) in `lane`, among the vehicles `j` for
/// which `member(j)` holds (the vehicles taken to be in `lane`, the driver itself
/// excluded): the one with the smallest `x_j > x`, ties to the first listed, or the
/// lane's end when it is in sight and nearer (ties to the vehicle).
pub fn leader_among(
    road: &Road,
    vehicles: &[Vehicle],
    lane: i32,
    x: f64,
    member: impl Fn(usize) -> bool,
) -> Option<Leader> {
    let mut best: Option<usize> = None;
    for (j, other) in vehicles.iter().enumerate() {
        if member(j) && other.x > x && best.is_none_or(|b| other.x < vehicles[b].x) {
            best = Some(j);
        }
    }
    let by_vehicle = best.map(|j| Leader {
        ahead: Ahead::Vehicle(vehicles[j].id),
        gap: vehicles[j].x - vehicles[j].length - x,
        v: vehicles[j].v,
    });
    let by_end = road
        .end_of(lane)
        .filter(|end| end.x_end - x <= end.sight_distance)
        .map(|end| Leader {
            ahead: Ahead::LaneEnd,
            gap: end.x_end - x,
            v: 0.0,
        });
    match (by_vehicle, by_end) {
        (Some(l), Some(e)) => Some(if e.gap < l.gap { e } else { l }),
        (l, e) => l.or(e),
    }
}

/// The follower of a driver at position `x` (m) among the vehicles `j` with
/// `member(j)`: the one with the largest `x_j < x`, ties to the first listed.
pub fn follower_among(
    vehicles: &[Vehicle],
    x: f64,
    member: impl Fn(usize) -> bool,
) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (j, other) in vehicles.iter().enumerate() {
        if member(j) && other.x < x && best.is_none_or(|b| other.x > vehicles[b].x) {
            best = Some(j);
        }
    }
    best
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::vehicle::tests::car;
    use crate::vehicle::VehicleClass;

    /// A road of `lanes` lanes, none of which ends.
    pub(crate) fn straight(lanes: i32) -> Road {
        Road {
            lanes,
            lane_end: None,
        }
    }

    #[test]
    fn the_leader_is_the_nearest_vehicle_ahead_in_the_same_lane_ties_to_the_first_listed() {
        let vehicles = vec![
            car(0, VehicleClass::Human, 0, 0.0, 20.0),
            car(1, VehicleClass::Background, 0, 50.0, 20.0),
            car(2, VehicleClass::Background, 0, 50.0, 18.0),
            car(3, VehicleClass::Background, 1, 10.0, 20.0),
            car(4, VehicleClass::Background, 0, 80.0, 20.0),
        ];
        let road = straight(2);
        let l = leader_among(&road, &vehicles, 0, 0.0, |j| {
            j != 0 && vehicles[j].lane == 0
        });
        let l = l.unwrap();
        assert_eq!(l.ahead, Ahead::Vehicle(1));
        assert_eq!(l.gap, 45.0);
    }

    #[test]
    fn a_lane_end_in_sight_is_a_stopped_leader_of_length_zero() {
        let road = Road {
            lanes: 2,
            lane_end: Some(LaneEnd {
                lane: 0,
                x_end: 300.0,
                sight_distance: 200.0,
            }),
        };
        let vehicles = vec![car(0, VehicleClass::Human, 0, 0.0, 20.0)];
        let member = |j: usize| j != 0;
        assert_eq!(leader_among(&road, &vehicles, 0, 0.0, member), None);
        let l = leader_among(&road, &vehicles, 0, 150.0, member).unwrap();
        assert_eq!((l.ahead, l.gap, l.v), (Ahead::LaneEnd, 150.0, 0.0));
        assert_eq!(leader_among(&road, &vehicles, 1, 150.0, member), None);
    }
}
