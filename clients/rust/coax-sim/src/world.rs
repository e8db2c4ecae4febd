//! The ground-truth world: a road ([`crate::road`]) with its vehicles
//! ([`crate::vehicle`]), stepped by the dynamics of `docs/model.md` §2.
//!
//! A step of length `dt` from the state `s` at time t:
//!
//! 1. every vehicle's acceleration is computed from `s`: the robot's comes from the
//!    [`RobotCommand`], every other vehicle's from its own IDM with its leader in `s`
//!    (a lane that ends is a stopped obstacle of length 0 at `x_end`) — or the
//!    human's from its [`DelayedDriver`] if one is set ([`World::set_human_driver`]) —
//!    the human's plus its action noise if one is set ([`World::set_human_noise`]);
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

use thiserror::Error;

use crate::collision::{self, Collision};
use crate::command::RobotCommand;
use crate::delayed_driver::DelayedDriver;
use crate::lane_change::{self, LaneChange, LaneChangeConfig, LaneChangeKind, LaneChangeRefused};
use crate::road::{follower_among, leader_among, LaneGap, Leader, Road};
use crate::vehicle::{ballistic, Vehicle, VehicleClass, VehicleId};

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
    /// The human's driving law instead of its IDM, if set ([`World::set_human_driver`]).
    human_driver: Option<DelayedDriver>,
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
            human_driver: None,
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

    /// Makes the human drive by `driver` instead of its IDM (its lane changes still
    /// weigh IDM accelerations with its IDM parameters, [`crate::lane_change`]).
    pub fn set_human_driver(&mut self, driver: DelayedDriver) {
        self.human_driver = Some(driver);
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

    /// The leader of vehicle `id` now (`docs/model.md` §2.2; a lane end in sight counts).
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
                    let lead = self.leader_at(i).map(|l| l.lead());
                    let a = match &mut self.human_driver {
                        Some(driver) if class == VehicleClass::Human => {
                            driver.acceleration(me.v, lead)
                        }
                        _ => me.idm.acceleration(me.v, lead),
                    };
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
mod tests {
    use super::*;
    use crate::collision::Obstacle;
    use crate::controller::{HoldSpeed, RobotController};
    use crate::idm::{IdmParams, Lead};
    use crate::road::tests::straight;
    use crate::road::LaneEnd;
    use crate::vehicle::tests::car;
    use crate::vehicle::DEFAULT_LENGTH;

    fn no_lane_changes() -> LaneChangeConfig {
        LaneChangeConfig {
            model: lane_change::LaneChangeModelKind::None,
            ..LaneChangeConfig::default()
        }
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
    fn running_past_the_end_of_a_lane_is_a_collision_with_the_lane_end() {
        let road = Road {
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
}
