//! One vehicle of the world: what it is, where it is, how fast it goes, and how it
//! moves over one step ([`ballistic`]).

use serde::{Deserialize, Serialize};

use crate::idm::IdmParams;

/// A vehicle's identifier, unique within a world.
pub type VehicleId = u32;

/// What a vehicle is in the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VehicleClass {
    /// The autonomous vehicle: its acceleration and lane changes come from outside.
    Robot,
    /// The human driver being probed: IDM plus a lane-change model.
    Human,
    /// Other traffic: IDM, keeps its lane unless that lane ends.
    Background,
}

impl VehicleClass {
    /// Lower-case name, as in CSV headers and JSON.
    pub fn name(self) -> &'static str {
        match self {
            VehicleClass::Robot => "robot",
            VehicleClass::Human => "human",
            VehicleClass::Background => "background",
        }
    }
}

/// One vehicle as a mass point on a lane.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub id: VehicleId,
    pub class: VehicleClass,
    /// Lane index: 0 is the outer (right) lane, higher numbers are further in.
    pub lane: i32,
    /// Front-bumper position along the road, m.
    pub x: f64,
    /// Speed, m/s, ≥ 0.
    pub v: f64,
    /// Acceleration applied in the last step, m/s² (0 before the first step).
    pub a: f64,
    /// Length, m (default 5).
    pub length: f64,
    /// The driver's IDM. For the robot it is only a proxy used when other drivers
    /// judge how hard the robot would have to brake behind them (MOBIL's safety test).
    pub idm: IdmParams,
}

/// Default vehicle length, m.
pub const DEFAULT_LENGTH: f64 = 5.0;

/// Ballistic update over `dt` (s) with constant acceleration `a` (m/s²), exact for
/// constant `a` and never reversing:
///
/// ```text
/// v + a·dt ≥ 0:  v' = v + a·dt,  x' = x + v·dt + ½·a·dt²
/// otherwise the vehicle stops inside the step:  v' = 0,  x' = x + v²/(2·|a|)
/// ```
///
/// Returns `(x', v')`.
pub fn ballistic(x: f64, v: f64, a: f64, dt: f64) -> (f64, f64) {
    if v + a * dt >= 0.0 {
        (x + v * dt + 0.5 * a * dt * dt, v + a * dt)
    } else {
        (x + v * v / (2.0 * a.abs()), 0.0)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A vehicle of default length and IDM that has not accelerated yet (a = 0).
    pub(crate) fn car(id: VehicleId, class: VehicleClass, lane: i32, x: f64, v: f64) -> Vehicle {
        Vehicle {
            id,
            class,
            lane,
            x,
            v,
            a: 0.0,
            length: DEFAULT_LENGTH,
            idm: IdmParams::default(),
        }
    }

    #[test]
    fn a_ballistic_step_is_exact_for_constant_acceleration() {
        let (x, v) = ballistic(10.0, 20.0, 1.5, 0.1);
        assert!((v - 20.15).abs() < 1e-12);
        assert!((x - (10.0 + 2.0 + 0.5 * 1.5 * 0.01)).abs() < 1e-12);
    }

    #[test]
    fn a_vehicle_braking_past_zero_stops_inside_the_step() {
        // v = 0.5 m/s, a = −9 m/s²: v + a·dt = −0.4 < 0, so it stops after
        // v/|a| = 0.056 s, having moved v²/(2|a|) = 0.25/18 m, and never reverses.
        let (x, v) = ballistic(100.0, 0.5, -9.0, 0.1);
        assert_eq!(v, 0.0);
        assert!((x - (100.0 + 0.25 / 18.0)).abs() < 1e-12);
        // Exactly reaching zero at the end of the step takes the first branch.
        let (x, v) = ballistic(0.0, 0.9, -9.0, 0.1);
        assert!(v.abs() < 1e-12);
        assert!((x - 0.045).abs() < 1e-12);
    }
}
