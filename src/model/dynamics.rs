//! Vehicles, leaders and the transition `s' = T(s, u_R, u_H)` (`docs/model.md` §2).

use super::idm::IdmParams;

/// What a vehicle is to the session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The autonomous vehicle whose actions the planner chooses; it acts `u_R`.
    Robot,
    /// The human driver whose parameters the session estimates; it acts `u_H`.
    Human,
    /// Any other vehicle: it drives by the session's background IDM
    /// (`docs/model.md` §2.4).
    Background,
}

/// One vehicle as a mass point on a lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// What the vehicle is to the session.
    pub role: Role,
    /// The lane number: a vehicle interacts only with vehicles of its own lane, and
    /// the model never changes it (lane changes are the client's business).
    pub lane: i64,
    /// Front-bumper position along the road, m.
    pub x: f64,
    /// Speed, m/s, ≥ 0.
    pub v: f64,
    /// Length, m.
    pub length: f64,
}

impl Vehicle {
    /// A vehicle's length when the client gives none, m.
    pub const DEFAULT_LENGTH: f64 = 5.0;
}

/// A traffic state with exactly one robot and one human.
///
/// Invariants (established by [`State::new`]): exactly one vehicle of role robot and
/// one of role human; every number finite; speeds ≥ 0; lengths ≥ 0.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    vehicles: Vec<Vehicle>,
    robot: usize,
    human: usize,
}

/// Why a list of vehicles is not a [`State`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The list holds this many robots instead of one.
    #[error("a state needs exactly one robot, found {0}")]
    RobotCount(usize),
    /// The list holds this many humans instead of one.
    #[error("a state needs exactly one human, found {0}")]
    HumanCount(usize),
}

impl State {
    /// The state of `vehicles`, in their order; refused unless exactly one is the
    /// robot and exactly one the human. The numbers are not checked here: the wire
    /// layer refuses non-finite positions and negative speeds or lengths.
    pub fn new(vehicles: Vec<Vehicle>) -> Result<Self, StateError> {
        let robots: Vec<usize> = indices_of(&vehicles, Role::Robot);
        let humans: Vec<usize> = indices_of(&vehicles, Role::Human);
        if robots.len() != 1 {
            return Err(StateError::RobotCount(robots.len()));
        }
        if humans.len() != 1 {
            return Err(StateError::HumanCount(humans.len()));
        }
        Ok(Self {
            vehicles,
            robot: robots[0],
            human: humans[0],
        })
    }

    /// Every vehicle, in the order given to [`State::new`] (a transition keeps it).
    pub fn vehicles(&self) -> &[Vehicle] {
        &self.vehicles
    }

    /// The robot's index in [`State::vehicles`].
    pub fn robot_index(&self) -> usize {
        self.robot
    }

    /// The human's index in [`State::vehicles`].
    pub fn human_index(&self) -> usize {
        self.human
    }

    /// The robot.
    pub fn robot(&self) -> &Vehicle {
        &self.vehicles[self.robot]
    }

    /// The human.
    pub fn human(&self) -> &Vehicle {
        &self.vehicles[self.human]
    }

    /// The leader of vehicle `i`: the vehicle `j ≠ i` in the same lane with the
    /// smallest `x_j > x_i`; among equal `x_j`, the one listed first.
    pub fn leader(&self, i: usize) -> Option<usize> {
        let me = &self.vehicles[i];
        let mut best: Option<usize> = None;
        for (j, other) in self.vehicles.iter().enumerate() {
            if j == i || other.lane != me.lane || other.x <= me.x {
                continue;
            }
            // Strict `<` keeps the first listed among equal positions.
            if best.is_none_or(|b| other.x < self.vehicles[b].x) {
                best = Some(j);
            }
        }
        best
    }

    /// Bumper-to-bumper gap `g_i = x_j − x_i − length_j` to leader `j`, m.
    pub fn gap_to(&self, i: usize, leader: usize) -> f64 {
        let (me, lead) = (&self.vehicles[i], &self.vehicles[leader]);
        lead.x - me.x - lead.length
    }

    /// The gap of vehicle `i` to its leader, or `None` without a leader.
    pub fn gap(&self, i: usize) -> Option<f64> {
        self.leader(i).map(|j| self.gap_to(i, j))
    }
}

fn indices_of(vehicles: &[Vehicle], role: Role) -> Vec<usize> {
    (0..vehicles.len())
        .filter(|&i| vehicles[i].role == role)
        .collect()
}

/// One ballistic step of length `dt` (s) with constant acceleration `a` (m/s²),
/// exact for constant `a` (`docs/model.md` §2.3):
/// - `v + a·dt ≥ 0`: `v' = v + a·dt`, `x' = x + v·dt + ½·a·dt²`;
/// - otherwise the vehicle stops inside the step: `v' = 0`, `x' = x + v²/(2·|a|)`.
///
/// Returns `(x', v')`.
#[inline]
pub fn ballistic(x: f64, v: f64, a: f64, dt: f64) -> (f64, f64) {
    let v_next = v + a * dt;
    if v_next >= 0.0 {
        (x + v * dt + 0.5 * a * dt * dt, v_next)
    } else {
        (x + v * v / (2.0 * a.abs()), 0.0)
    }
}

/// The IDM acceleration of every vehicle in `s` with `idm`, as background vehicles
/// use it (`docs/model.md` §2.4); the entries of the robot and the human are unused.
pub fn background_accelerations(s: &State, idm: &IdmParams, out: &mut Vec<f64>) {
    out.clear();
    out.extend((0..s.vehicles.len()).map(|i| {
        if s.vehicles[i].role == Role::Background {
            idm_acceleration_in(s, i, idm)
        } else {
            0.0
        }
    }));
}

/// The IDM acceleration of vehicle `i` in state `s` (`docs/model.md` §2.4).
pub fn idm_acceleration_in(s: &State, i: usize, idm: &IdmParams) -> f64 {
    let v = s.vehicles[i].v;
    let lead = s.leader(i).map(|j| (s.gap_to(i, j), s.vehicles[j].v));
    idm.acceleration(v, lead)
}

/// The transition `s' = T(s, u_R, u_H)` of `docs/model.md` §2.5: the robot steps with
/// `u_r`, the human with `u_h`, each background vehicle with its IDM acceleration computed
/// from `s` (leaders are taken before the step).
pub fn transition(s: &State, u_r: f64, u_h: f64, background: &IdmParams, dt: f64) -> State {
    let mut next = s.clone();
    let mut scratch = Vec::new();
    transition_into(s, u_r, u_h, background, dt, &mut scratch, &mut next);
    next
}

/// [`transition`] writing into `next` (same vehicle count as `s`) and reusing
/// `scratch`, so that hot loops allocate nothing.
pub fn transition_into(
    s: &State,
    u_r: f64,
    u_h: f64,
    background: &IdmParams,
    dt: f64,
    scratch: &mut Vec<f64>,
    next: &mut State,
) {
    background_accelerations(s, background, scratch);
    next.robot = s.robot;
    next.human = s.human;
    next.vehicles.clear();
    next.vehicles
        .extend(s.vehicles.iter().enumerate().map(|(i, veh)| {
            let a = match veh.role {
                Role::Robot => u_r,
                Role::Human => u_h,
                Role::Background => scratch[i],
            };
            let (x, v) = ballistic(veh.x, veh.v, a, dt);
            Vehicle { x, v, ..*veh }
        }));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(role: Role, lane: i64, x: f64, v: f64) -> Vehicle {
        Vehicle {
            role,
            lane,
            x,
            v,
            length: 5.0,
        }
    }

    #[test]
    fn ballistic_step_with_constant_acceleration_is_exact() {
        let (x, v) = ballistic(10.0, 20.0, 1.5, 0.1);
        assert!((x - (10.0 + 2.0 + 0.5 * 1.5 * 0.01)).abs() < 1e-12);
        assert!((v - 20.15).abs() < 1e-12);
    }

    #[test]
    fn a_vehicle_that_would_reverse_stops_inside_the_step() {
        // v = 1 m/s, a = −20 m/s²: stops after 0.05 s having covered v²/(2|a|) = 0.025 m.
        let (x, v) = ballistic(0.0, 1.0, -20.0, 0.1);
        assert_eq!(v, 0.0);
        assert!((x - 0.025).abs() < 1e-15);
    }

    #[test]
    fn the_leader_is_the_nearest_vehicle_ahead_in_the_same_lane() {
        let s = State::new(vec![
            car(Role::Robot, 0, 100.0, 20.0),
            car(Role::Human, 0, 0.0, 20.0),
            car(Role::Background, 1, 50.0, 20.0),
            car(Role::Background, 0, 60.0, 20.0),
            car(Role::Background, 0, 60.0, 20.0),
        ])
        .unwrap();
        assert_eq!(s.leader(1), Some(3), "equal x: the first listed");
        assert_eq!(s.gap(1), Some(55.0));
        assert_eq!(s.leader(0), None);
        assert_eq!(s.leader(2), None);
    }

    #[test]
    fn a_state_needs_one_robot_and_one_human() {
        let two_robots = vec![
            car(Role::Robot, 0, 100.0, 20.0),
            car(Role::Robot, 0, 0.0, 20.0),
        ];
        assert_eq!(State::new(two_robots), Err(StateError::RobotCount(2)));
        let no_human = vec![car(Role::Robot, 0, 100.0, 20.0)];
        assert_eq!(State::new(no_human), Err(StateError::HumanCount(0)));
    }

    #[test]
    fn transition_moves_background_vehicles_by_idm_from_the_old_state() {
        let idm = IdmParams::default();
        let s = State::new(vec![
            car(Role::Robot, 0, 100.0, 20.0),
            car(Role::Human, 0, 0.0, 20.0),
            car(Role::Background, 1, 50.0, 10.0),
        ])
        .unwrap();
        let next = transition(&s, 1.0, -1.0, &idm, 0.1);
        let a_bg = idm.acceleration(10.0, None);
        assert_eq!(next.vehicles()[0].v, 20.1);
        assert_eq!(next.vehicles()[1].v, 19.9);
        assert!((next.vehicles()[2].v - (10.0 + a_bg * 0.1)).abs() < 1e-12);
    }
}
