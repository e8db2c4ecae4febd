//! The road states and the passive observation the benches share, stated once so
//! that `benches/scaling.rs` sweeps around exactly the instance `benches/planner.rs`
//! times and `benches/belief.rs` updates on (each bench is its own crate and takes
//! this module with `mod common;`; `tests/planner.rs` takes it by path, to plan on
//! the same belief).

// Each bench uses some of these.
#![allow(dead_code)]

use std::hint::black_box;
use std::sync::Arc;

use coax::model::dynamics::idm_acceleration_in;
use coax::model::{
    transition, Belief, HumanParams, IdmParams, Observation, Role, Session, SessionConfig,
};
use coax::model::{State, Vehicle};
use coax::planner::{Information, PlanMode, PlanSpec, Solver};
use coax::wire;
use coax::Limits;

/// A 5 m vehicle.
pub fn car(role: Role, lane: i64, x: f64, v: f64) -> Vehicle {
    Vehicle {
        role,
        lane,
        x,
        v,
        length: 5.0,
    }
}

/// The planner's reference state, scenario 1's following: the human 45 m behind the
/// robot, both at 20 m/s, three inner-lane background cars at 22 m/s.
pub fn planner_state() -> State {
    State::new(planner_cars()).unwrap()
}

/// [`planner_state`]'s vehicles, robot and human first.
pub fn planner_cars() -> Vec<Vehicle> {
    vec![
        car(Role::Robot, 0, 150.0, 20.0),
        car(Role::Human, 0, 100.0, 20.0),
        car(Role::Background, 1, 60.0, 22.0),
        car(Role::Background, 1, 130.0, 22.0),
        car(Role::Background, 1, 180.0, 22.0),
    ]
}

/// The belief update's state: the robot 100 m ahead of the human at 20 m/s in lane
/// 0, background traffic in lane 1.
pub fn belief_state() -> State {
    State::new(vec![
        car(Role::Robot, 0, 100.0, 20.0),
        car(Role::Human, 0, 0.0, 20.0),
        car(Role::Background, 1, -30.0, 22.0),
        car(Role::Background, 1, 40.0, 18.0),
        car(Role::Background, 1, 120.0, 25.0),
    ])
    .unwrap()
}

/// 5 s of passive observation from `start` (the robot holds its speed) of an IDM
/// human with v0 = 25: the session's belief and the state reached.
pub fn after_passive_observation(config: &Arc<SessionConfig>, start: State) -> (Belief, State) {
    let truth = IdmParams {
        v0: 25.0,
        ..Default::default()
    };
    let mut s = start;
    let mut session = Session::new(Arc::clone(config));
    for step in 0..50 {
        let a = idm_acceleration_in(&s, s.human_index(), &truth);
        let o = Observation {
            step,
            state: s.clone(),
            robot_action: 0.0,
            human_action: a,
        };
        session.observe(&[o]).unwrap();
        s = transition(&s, 0.0, a, &config.background, config.dt);
    }
    (session.belief().clone(), s)
}

/// The benches' desired velocities: `count` values from `min` to 36 m/s (the
/// authors' code's 0…36; `idm` needs v0 > 0, so its beliefs start at 1). The
/// planner's reference instance has 30 from 0.
pub fn desired_velocities(min: f64, count: u64) -> wire::ParameterGrid {
    wire::ParameterGrid {
        name: wire::ParameterName::DesiredVelocity,
        min,
        max: 36.0,
        count,
        scale: Default::default(),
    }
}

/// `count` time gaps from `min` to `max` s.
pub fn time_gaps(min: f64, max: f64, count: u64) -> wire::ParameterGrid {
    wire::ParameterGrid {
        name: wire::ParameterName::TimeGap,
        min,
        max,
        count,
        scale: Default::default(),
    }
}

/// The planner's reference probe plan (docs/planner.md): JSD, K = 5 stages held 10
/// steps each, `dp`, λ = 1, no speed band.
pub fn reference_probe() -> PlanSpec {
    PlanSpec {
        mode: PlanMode::Probe {
            information: Information::Jsd,
        },
        horizon: 5,
        hold: 10,
        solver: Solver::Dp,
        safety_weight: 1.0,
        robot_speed: None,
    }
}

/// A bench's session: 0.1 s steps over `parameters`, with the human `model` and the
/// robot's `robot`, every other field at its default.
pub fn session_config(
    parameters: Vec<wire::ParameterGrid>,
    model: wire::HumanModels,
    robot: wire::RobotConfig,
) -> Arc<SessionConfig> {
    wire::SessionConfig {
        dt: 0.1,
        parameters,
        human: wire::HumanConfig {
            model,
            ..Default::default()
        },
        robot,
        background: Default::default(),
        belief: Default::default(),
    }
    .validate(&Limits::default())
    .expect("a valid bench session")
}

/// The belief benches' session: 30 desired velocities (0…36 m/s as in the authors'
/// code; 1…36 m/s with `idm`, which needs v0 > 0), times 30 time gaps 0.5…3 s if
/// `joint`, of one model or several.
pub fn belief_config(models: &[wire::HumanModelName], joint: bool) -> Arc<SessionConfig> {
    belief_config_with(models, joint, None)
}

/// The two families, `features` then `idm`, of the benches that set a belief over
/// both beside one without β or with it.
pub const TWO_FAMILIES: [wire::HumanModelName; 2] =
    [wire::HumanModelName::Features, wire::HumanModelName::Idm];

/// The β axis of issue 25's speed criterion: 5 rationalities 0.1…10, log-spaced.
pub fn rationality_grid() -> wire::ParameterGrid {
    wire::ParameterGrid {
        name: wire::ParameterName::Rationality,
        min: 0.1,
        max: 10.0,
        count: 5,
        scale: wire::GridScale::Log,
    }
}

/// Both families over 30 desired velocities 1…36 m/s (|Φ| 60), times
/// [`rationality_grid`] if `beta` (|Φ| 300): the pair whose only difference is β
/// in the belief.
pub fn two_families_config(beta: bool) -> Arc<SessionConfig> {
    belief_config_with(&TWO_FAMILIES, false, beta.then(rationality_grid))
}

/// [`belief_config`] with `extra` as the last axis.
pub fn belief_config_with(
    models: &[wire::HumanModelName],
    joint: bool,
    extra: Option<wire::ParameterGrid>,
) -> Arc<SessionConfig> {
    let v_min = if models.contains(&wire::HumanModelName::Idm) {
        1.0
    } else {
        0.0
    };
    let mut parameters = vec![desired_velocities(v_min, 30)];
    if joint {
        parameters.push(time_gaps(0.5, 3.0, 30));
    }
    parameters.extend(extra);
    let model = match models {
        [one] => wire::HumanModels::One(*one),
        several => wire::HumanModels::Several(several.to_vec()),
    };
    session_config(parameters, model, Default::default())
}

/// The belief benches' observation: `u_R` = 0.5, `u_H` = 0.31 m/s² in
/// [`belief_state`], as step `step`.
pub fn belief_observation(step: u64) -> Observation {
    Observation {
        step,
        state: belief_state(),
        robot_action: 0.5,
        human_action: 0.31,
    }
}

/// The belief benches' `likelihoods+update` case, stated once for the benches that
/// time it and the example that counts its instructions: `cfg`'s log-likelihoods of
/// observation `o` under `hypotheses` (into `log_lik`), then `belief` updated with
/// them. The observation goes through `black_box`, so that a timed loop cannot hoist
/// the likelihoods out of it.
pub fn likelihoods_and_update(
    cfg: &SessionConfig,
    hypotheses: &[HumanParams],
    o: &Observation,
    log_lik: &mut Vec<f64>,
    belief: &mut Belief,
) {
    cfg.log_likelihoods(
        hypotheses,
        black_box(&o.state),
        black_box(o.robot_action),
        black_box(o.human_action),
        log_lik,
    );
    belief
        .update(log_lik, cfg.mixing)
        .expect("an observation the hypotheses allow");
}
