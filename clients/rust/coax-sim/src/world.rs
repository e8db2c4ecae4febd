//! The road, its vehicles and one step of the ground-truth dynamics (SPEC §2).
//!
//! A step of length `dt` from the state `s` at time t:
//!
//! 1. every vehicle's acceleration is computed from `s`: the robot's comes from the
//!    [`RobotCommand`], every other vehicle's from its own IDM with its leader in `s`
//!    (a lane that ends is a stopped obstacle of length 0 at `x_end`), the human's
//!    plus its action noise if one is set ([`World::set_human_noise`]);
//! 2. every vehicle moves ballistically ([`ballistic`]);
//! 3. collisions are looked for ([`crate::collision`]); one stops the world;
//! 4. at the boundary t + dt lane changes happen instantaneously, in this order: the
//!    robot's commanded change (only if safe), then every other vehicle in listing
//!    order (forced merges out of an ending lane, the human's discretionary choice),
//!    each seeing the changes made before it.
//!
//! So the state a controller sees before a step is exactly the state `s` the step's
//! accelerations come from: an observation `(s, u_R, u_H)` for the server is the
//! state before [`World::step`], the robot's `a` and the human's `a` after it.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::collision::{self, Collision};
use crate::controller::RobotCommand;
use crate::idm::{IdmParams, Lead};
use crate::lane_change::{self, LaneChangeConfig};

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

/// Why a world could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WorldError {
    #[error("dt must be finite and > 0, got {0}")]
    Dt(f64),
    #[error("a road needs at least one lane, got {0}")]
    Lanes(i32),
    #[error("the ending lane {0} is not a lane of the road")]
    LaneEndLane(i32),
    #[error("vehicle {id}: {what}")]
    Vehicle { id: VehicleId, what: String },
    #[error("vehicle id {0} is used twice")]
    DuplicateId(VehicleId),
    #[error("at most one {0} is allowed")]
    TooMany(&'static str),
    #[error("the initial state already has a collision: {0}")]
    InitialCollision(Collision),
}

/// Why a step did not happen.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StepError {
    /// The step ran into a collision; the world is stopped at the state after it.
    #[error("{0}")]
    Collision(Collision),
    /// The world stopped earlier at this collision and steps no more.
    #[error("the world stopped at an earlier collision: {0}")]
    Stopped(Collision),
    #[error("the robot's acceleration must be finite, got {0}")]
    NonFiniteAcceleration(f64),
}

/// Why a lane change was refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum LaneChangeRefused {
    #[error("no vehicle with id {0}")]
    NoSuchVehicle(VehicleId),
    #[error("lane {0} does not exist")]
    NoSuchLane(i32),
    #[error("lane {to} is not next to lane {from}")]
    NotAdjacent { from: i32, to: i32 },
    #[error("lane {0} has ended here")]
    LaneEnded(i32),
    #[error("the target lane overlaps another vehicle")]
    Overlap,
    #[error("gap ahead {gap:.2} m < {min:.2} m")]
    GapAhead { gap: f64, min: f64 },
    #[error("gap behind {gap:.2} m < {min:.2} m")]
    GapBehind { gap: f64, min: f64 },
}

/// Why a lane change happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LaneChangeKind {
    /// Requested from outside (the robot).
    Commanded,
    /// The driver's own choice (MOBIL or the scripted rule).
    Discretionary,
    /// Leaving a lane that ends.
    Forced,
}

/// A lane change that happened at time `t` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaneChange {
    pub t: f64,
    pub id: VehicleId,
    pub class: VehicleClass,
    pub from: i32,
    pub to: i32,
    pub kind: LaneChangeKind,
}

/// What one step did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Time before the step, s.
    pub t_before: f64,
    /// Time after the step, s.
    pub t: f64,
    /// The state the step's accelerations were computed from (the state before it).
    pub before: Vec<Vehicle>,
    /// Lane changes at the boundary `t`, in the order they happened.
    pub lane_changes: Vec<LaneChange>,
    /// The outcome of the robot's requested lane change, if it asked for one.
    pub robot_lane_change: Option<Result<(), LaneChangeRefused>>,
}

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

/// The ground-truth traffic world.
#[derive(Debug, Clone)]
pub struct World {
    road: Road,
    vehicles: Vec<Vehicle>,
    dt: f64,
    steps: u64,
    lane_changing: LaneChangeConfig,
    /// Time of each vehicle's last lane change, s.
    last_change: Vec<Option<f64>>,
    collision: Option<Collision>,
    /// Scratch: accelerations of the step in progress, m/s².
    accel: Vec<f64>,
    /// Action noise of the human, one value per step (m/s²): step k adds
    /// `human_noise[k]` to the human's IDM acceleration. Empty (the default): none.
    human_noise: Vec<f64>,
}

impl World {
    /// Builds a world at t = 0.
    ///
    /// Requirements: `dt > 0`; at least one lane; unique ids; at most one robot and one
    /// human; every vehicle on an existing lane, with finite `x`, `v ≥ 0`,
    /// `length ≥ 0` and valid IDM parameters; none past the end of its lane; no two
    /// vehicles of one lane overlapping.
    pub fn new(
        road: Road,
        vehicles: Vec<Vehicle>,
        dt: f64,
        lane_changing: LaneChangeConfig,
    ) -> Result<Self, WorldError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WorldError::Dt(dt));
        }
        if road.lanes < 1 {
            return Err(WorldError::Lanes(road.lanes));
        }
        if let Some(end) = &road.lane_end {
            if !road.has_lane(end.lane) {
                return Err(WorldError::LaneEndLane(end.lane));
            }
        }
        for (i, v) in vehicles.iter().enumerate() {
            let bad = |what: String| WorldError::Vehicle { id: v.id, what };
            if vehicles[..i].iter().any(|w| w.id == v.id) {
                return Err(WorldError::DuplicateId(v.id));
            }
            if !road.has_lane(v.lane) {
                return Err(bad(format!("lane {} does not exist", v.lane)));
            }
            if !(v.x.is_finite() && v.v.is_finite() && v.a.is_finite() && v.length.is_finite()) {
                return Err(bad("x, v, a and length must be finite".into()));
            }
            if v.v < 0.0 || v.length < 0.0 {
                return Err(bad("v and length must be ≥ 0".into()));
            }
            if let Err(field) = v.idm.check() {
                return Err(bad(format!("invalid IDM parameter {field}")));
            }
            if let Some(end) = road.end_of(v.lane) {
                if v.x > end.x_end {
                    return Err(bad(format!("x {} is past the lane end {}", v.x, end.x_end)));
                }
            }
        }
        for (class, name) in [
            (VehicleClass::Robot, "robot"),
            (VehicleClass::Human, "human"),
        ] {
            if vehicles.iter().filter(|v| v.class == class).count() > 1 {
                return Err(WorldError::TooMany(name));
            }
        }
        if let Some(c) = collision::find_overlap(&road, &vehicles, 0.0, 0) {
            return Err(WorldError::InitialCollision(c));
        }
        let n = vehicles.len();
        Ok(Self {
            road,
            vehicles,
            dt,
            steps: 0,
            lane_changing,
            last_change: vec![None; n],
            collision: None,
            accel: vec![0.0; n],
            human_noise: Vec::new(),
        })
    }

    /// Current time, s: steps·dt, rounded to the nanosecond so that 404 steps of 0.1 s
    /// read 40.4 rather than 40.400000000000006.
    pub fn t(&self) -> f64 {
        (self.steps as f64 * self.dt * 1e9).round() / 1e9
    }

    /// Step length, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn road(&self) -> &Road {
        &self.road
    }

    pub fn lane_changing(&self) -> &LaneChangeConfig {
        &self.lane_changing
    }

    /// Every vehicle, in listing order (the order never changes).
    pub fn vehicles(&self) -> &[Vehicle] {
        &self.vehicles
    }

    /// The vehicle with this id.
    pub fn vehicle(&self, id: VehicleId) -> Option<&Vehicle> {
        self.vehicles.iter().find(|v| v.id == id)
    }

    /// The robot, if the world has one.
    pub fn robot(&self) -> Option<&Vehicle> {
        self.vehicles
            .iter()
            .find(|v| v.class == VehicleClass::Robot)
    }

    /// The human, if the world has one.
    pub fn human(&self) -> Option<&Vehicle> {
        self.vehicles
            .iter()
            .find(|v| v.class == VehicleClass::Human)
    }

    /// Adds action noise to what the human applies: in step k (0-based) its
    /// acceleration is `max(a_IDM + noise[k], −b_max)`; steps past the end of `noise`
    /// are noise-free. The observation the robot reports carries the noisy action, as
    /// a real human's would.
    pub fn set_human_noise(&mut self, noise: Vec<f64>) {
        self.human_noise = noise;
    }

    /// The human's action noise per step, m/s² (empty: none).
    pub fn human_noise(&self) -> &[f64] {
        &self.human_noise
    }

    /// The collision that stopped the world, if any.
    pub fn collision(&self) -> Option<&Collision> {
        self.collision.as_ref()
    }

    fn index_of(&self, id: VehicleId) -> Option<usize> {
        self.vehicles.iter().position(|v| v.id == id)
    }

    /// The leader of vehicle `id` now (SPEC §2; a lane end in sight counts).
    pub fn leader_of(&self, id: VehicleId) -> Option<Leader> {
        let i = self.index_of(id)?;
        self.leader_at(i)
    }

    fn leader_at(&self, i: usize) -> Option<Leader> {
        let me = &self.vehicles[i];
        leader_among(&self.road, &self.vehicles, me.lane, me.x, |j| {
            j != i && self.vehicles[j].lane == me.lane
        })
    }

    /// The vehicle directly behind vehicle `id` in its lane now.
    pub fn follower_of(&self, id: VehicleId) -> Option<&Vehicle> {
        let i = self.index_of(id)?;
        let me = &self.vehicles[i];
        follower_among(&self.vehicles, me.x, |j| {
            j != i && self.vehicles[j].lane == me.lane
        })
        .map(|j| &self.vehicles[j])
    }

    /// The free stretches between consecutive vehicles of `lane`, front to back.
    pub fn gaps_in_lane(&self, lane: i32) -> Vec<LaneGap> {
        let mut in_lane: Vec<&Vehicle> = self.vehicles.iter().filter(|v| v.lane == lane).collect();
        in_lane.sort_by(|a, b| b.x.total_cmp(&a.x));
        in_lane
            .windows(2)
            .map(|pair| LaneGap {
                front: pair[0].id,
                rear: pair[1].id,
                x_front: pair[0].x - pair[0].length,
                x_rear: pair[1].x,
            })
            .collect()
    }

    /// The longest free stretch of `lane` between two vehicles (ties: the one further
    /// ahead), if the lane has two vehicles.
    pub fn widest_gap(&self, lane: i32) -> Option<LaneGap> {
        self.gaps_in_lane(lane).into_iter().reduce(|best, g| {
            if g.length() > best.length() {
                g
            } else {
                best
            }
        })
    }

    /// Gaps (m) that vehicle `id` would have ahead of and behind it in `lane` if it
    /// moved there now: `(ahead, behind)`, `None` where there is no vehicle. The gap
    /// ahead counts the lane's end if in sight.
    pub fn gaps_if_in(&self, id: VehicleId, lane: i32) -> Option<(Option<f64>, Option<f64>)> {
        let i = self.index_of(id)?;
        let me = &self.vehicles[i];
        let member = |j: usize| j != i && self.vehicles[j].lane == lane;
        let ahead = leader_among(&self.road, &self.vehicles, lane, me.x, member).map(|l| l.gap);
        let behind = follower_among(&self.vehicles, me.x, member)
            .map(|j| me.x - me.length - self.vehicles[j].x);
        Some((ahead, behind))
    }

    /// Moves vehicle `id` to `lane` at once if that is safe: `lane` exists, is next to
    /// the vehicle's lane and has not ended at its position, nothing in it overlaps the
    /// vehicle, and the gaps ahead and behind are both ≥ `min_gap` (m; the authors'
    /// code used 5 m for the robot). Moving to the vehicle's own lane is a no-op.
    pub fn request_lane_change(
        &mut self,
        id: VehicleId,
        lane: i32,
        min_gap: f64,
    ) -> Result<Option<LaneChange>, LaneChangeRefused> {
        let i = self
            .index_of(id)
            .ok_or(LaneChangeRefused::NoSuchVehicle(id))?;
        let from = self.vehicles[i].lane;
        if lane == from {
            return Ok(None);
        }
        lane_change::check_commanded(&self.road, &self.vehicles, i, lane, min_gap)?;
        Ok(Some(self.change_lane(i, lane, LaneChangeKind::Commanded)))
    }

    fn change_lane(&mut self, i: usize, lane: i32, kind: LaneChangeKind) -> LaneChange {
        let t = self.t();
        let v = &mut self.vehicles[i];
        let change = LaneChange {
            t,
            id: v.id,
            class: v.class,
            from: v.lane,
            to: lane,
            kind,
        };
        v.lane = lane;
        self.last_change[i] = Some(t);
        change
    }

    /// One step of `dt` (module docs): the robot accelerates by `command.accel`,
    /// everyone else by its IDM; then lane changes happen at the new boundary.
    ///
    /// A collision stops the world: this step returns it, and every later call returns
    /// [`StepError::Stopped`] without moving.
    pub fn step(&mut self, command: &RobotCommand) -> Result<StepReport, StepError> {
        if let Some(c) = &self.collision {
            return Err(StepError::Stopped(c.clone()));
        }
        if !command.accel.is_finite() {
            return Err(StepError::NonFiniteAcceleration(command.accel));
        }
        let t_before = self.t();
        let before = self.vehicles.clone();

        for i in 0..self.vehicles.len() {
            self.accel[i] = match self.vehicles[i].class {
                VehicleClass::Robot => command.accel,
                class => {
                    let me = &self.vehicles[i];
                    let a = me
                        .idm
                        .acceleration(me.v, self.leader_at(i).map(|l| l.lead()));
                    match self.human_noise.get(self.steps as usize) {
                        Some(e) if class == VehicleClass::Human => (a + e).max(-me.idm.b_max),
                        _ => a,
                    }
                }
            };
        }
        for (v, &a) in self.vehicles.iter_mut().zip(&self.accel) {
            let (x, speed) = ballistic(v.x, v.v, a, self.dt);
            v.x = x;
            v.v = speed;
            v.a = a;
        }
        self.steps += 1;
        let t = self.t();

        if let Some(c) = collision::find_in_step(&self.road, &before, &self.vehicles, t, self.steps)
        {
            self.collision = Some(c.clone());
            return Err(StepError::Collision(c));
        }

        let mut lane_changes = Vec::new();
        let mut robot_lane_change = None;
        if let (Some(lane), Some(robot)) = (command.change_lane, self.robot().map(|r| r.id)) {
            let min_gap = self.lane_changing.robot_min_gap;
            let outcome = self.request_lane_change(robot, lane, min_gap);
            if let Ok(Some(change)) = outcome {
                lane_changes.push(change);
            }
            robot_lane_change = Some(outcome.map(|_| ()));
        }
        for i in 0..self.vehicles.len() {
            if self.vehicles[i].class == VehicleClass::Robot {
                continue;
            }
            let since = self.last_change[i].map_or(f64::INFINITY, |last| t - last);
            if let Some((lane, kind)) =
                lane_change::decide(&self.lane_changing, &self.road, &self.vehicles, i, since)
            {
                lane_changes.push(self.change_lane(i, lane, kind));
            }
        }

        if let Some(c) = collision::find_overlap(&self.road, &self.vehicles, t, self.steps) {
            self.collision = Some(c.clone());
            return Err(StepError::Collision(c));
        }
        Ok(StepReport {
            t_before,
            t,
            before,
            lane_changes,
            robot_lane_change,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::controller::{HoldSpeed, RobotController};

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

    pub(crate) fn straight(lanes: i32) -> Road {
        Road {
            lanes,
            lane_end: None,
        }
    }

    fn no_lane_changes() -> LaneChangeConfig {
        LaneChangeConfig {
            model: lane_change::LaneChangeModelKind::None,
            ..LaneChangeConfig::default()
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

    #[test]
    fn a_platoon_of_idm_cars_at_equilibrium_stays_at_equilibrium() {
        // The leader drives at its own desired speed (free road, a = 0); every follower
        // (v0 = 30 m/s) sits at its equilibrium gap s_e(v), so every a is 0 and stays 0.
        let v = 22.0;
        let follower = IdmParams {
            v0: 30.0,
            ..IdmParams::default()
        };
        let s_e = follower.equilibrium_gap(v).unwrap();
        let mut vehicles = vec![Vehicle {
            idm: IdmParams { v0: v, ..follower },
            ..car(0, VehicleClass::Background, 0, 1000.0, v)
        }];
        for k in 1..8 {
            let x = vehicles[k - 1].x - DEFAULT_LENGTH - s_e;
            vehicles.push(Vehicle {
                idm: follower,
                ..car(k as u32, VehicleClass::Background, 0, x, v)
            });
        }
        let mut world = World::new(straight(1), vehicles, 0.1, no_lane_changes()).unwrap();
        let start: Vec<f64> = world.vehicles().iter().map(|v| v.x).collect();
        for _ in 0..600 {
            world.step(&RobotCommand::default()).unwrap();
        }
        for (k, veh) in world.vehicles().iter().enumerate() {
            assert!((veh.v - v).abs() < 1e-9, "vehicle {k} speed {}", veh.v);
            assert!(veh.a.abs() < 1e-9);
            assert!((veh.x - start[k] - v * 60.0).abs() < 1e-6);
        }
    }

    #[test]
    fn the_robot_accelerates_by_its_command_and_others_by_their_idm() {
        let vehicles = vec![
            car(0, VehicleClass::Robot, 0, 105.0, 20.0),
            car(1, VehicleClass::Human, 0, 0.0, 20.0),
        ];
        let mut world = World::new(straight(2), vehicles, 0.1, no_lane_changes()).unwrap();
        let human_a = IdmParams::default().acceleration(
            20.0,
            Some(Lead {
                gap: 100.0,
                v: 20.0,
            }),
        );
        let report = world
            .step(&RobotCommand {
                accel: -1.0,
                change_lane: None,
            })
            .unwrap();
        assert_eq!(report.before[0].x, 105.0);
        assert_eq!(world.robot().unwrap().a, -1.0);
        assert!((world.human().unwrap().a - human_a).abs() < 1e-12);
        assert!((world.t() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_robot_lane_change_succeeds_only_with_the_minimum_gap_both_ways() {
        let vehicles = vec![
            car(0, VehicleClass::Robot, 0, 100.0, 20.0),
            car(1, VehicleClass::Background, 1, 108.0, 20.0),
            car(2, VehicleClass::Background, 1, 90.0, 20.0),
        ];
        let mut world = World::new(straight(2), vehicles, 0.1, no_lane_changes()).unwrap();
        assert_eq!(world.gaps_if_in(0, 1), Some((Some(3.0), Some(5.0))));
        assert!(matches!(
            world.request_lane_change(0, 1, 5.0),
            Err(LaneChangeRefused::GapAhead { .. })
        ));
        assert!(matches!(
            world.request_lane_change(0, 3, 5.0),
            Err(LaneChangeRefused::NoSuchLane(3))
        ));
        let change = world.request_lane_change(0, 1, 3.0).unwrap().unwrap();
        assert_eq!((change.from, change.to), (0, 1));
        assert_eq!(world.robot().unwrap().lane, 1);
    }

    #[test]
    fn the_widest_gap_is_found_front_to_back() {
        let vehicles = vec![
            car(0, VehicleClass::Background, 1, 300.0, 20.0),
            car(1, VehicleClass::Background, 1, 250.0, 20.0),
            car(2, VehicleClass::Background, 1, 100.0, 20.0),
            car(3, VehicleClass::Background, 1, 60.0, 20.0),
        ];
        let world = World::new(straight(2), vehicles, 0.1, no_lane_changes()).unwrap();
        let widest = world.widest_gap(1).unwrap();
        assert_eq!((widest.front, widest.rear), (1, 2));
        assert_eq!(widest.length(), 145.0);
    }

    #[test]
    fn a_hold_speed_robot_in_an_empty_world_settles_at_its_target() {
        let vehicles = vec![car(0, VehicleClass::Robot, 0, 0.0, 15.0)];
        let mut world = World::new(straight(1), vehicles, 0.1, no_lane_changes()).unwrap();
        let mut hold = HoldSpeed::new(20.0);
        for _ in 0..300 {
            let cmd = hold.act(world.t(), &world);
            world.step(&cmd).unwrap();
        }
        assert!((world.robot().unwrap().v - 20.0).abs() < 1e-3);
    }
}
