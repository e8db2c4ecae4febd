//! `docs/model.md` §5.4's robot speed band: the independent vectors
//! (`tests/data/speed_band.json`, which plans of small instances the band allows, and the
//! best feasible probe), and the band's promises on both solvers and both modes.

use std::sync::Arc;

use coax::model::{transition, ModelFamily, SessionConfig, SpeedBand, State};
use coax::planner::{
    Feature, FeatureTerm, Information, PlanError, PlanInput, PlanMode, PlanSpec, Planner,
    PlannerConfig, Solver,
};
use coax::wire;
use coax::Limits;
use serde::Deserialize;

const TOLERANCE: f64 = 1e-9;

#[derive(Deserialize)]
struct BandVectors {
    instances: Vec<BandInstance>,
}

#[derive(Deserialize)]
struct BandInstance {
    config: wire::SessionConfig,
    state: wire::TrafficState,
    horizon: usize,
    hold: usize,
    feasible_by_plan: std::collections::BTreeMap<String, bool>,
    best: Best,
}

#[derive(Deserialize)]
struct Best {
    actions: Vec<f64>,
    info_gain: f64,
}

fn load() -> BandVectors {
    let path = format!("{}/tests/data/speed_band.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn planner() -> Planner {
    Planner::new(PlannerConfig::from_limits(&Limits::default(), 2)).unwrap()
}

fn probe(horizon: usize, hold: usize, solver: Solver, band: Option<SpeedBand>) -> PlanSpec {
    PlanSpec {
        mode: PlanMode::Probe {
            information: Information::Jsd,
        },
        horizon,
        hold,
        solver,
        safety_weight: 0.0,
        robot_speed: band,
    }
}

fn instance(inst: &BandInstance) -> (Arc<SessionConfig>, State) {
    let limits = Limits::default();
    let config = inst.config.validate(&limits).expect("valid config");
    let state = inst.state.validate("state", &limits).expect("valid state");
    (config, state)
}

fn index_of(config: &SessionConfig, u: f64) -> usize {
    (0..config.robot_actions.len())
        .find(|&k| (config.robot_actions.value(k) - u).abs() < 1e-9)
        .unwrap_or_else(|| panic!("{u} is not on U^R"))
}

/// The robot's speeds after every step of `actions` (each held `hold` steps).
fn robot_speeds(config: &SessionConfig, start: &State, actions: &[f64], hold: usize) -> Vec<f64> {
    let mut s = start.clone();
    let mut out = vec![s.robot().v];
    for &u in actions {
        for _ in 0..hold {
            s = transition(&s, u, 0.0, &config.background, config.dt);
            out.push(s.robot().v);
        }
    }
    out
}

#[test]
fn the_band_allows_exactly_the_plans_of_the_independent_vectors() {
    let vectors = load();
    assert_eq!(vectors.instances.len(), 3);
    let p = planner();
    for (i, inst) in vectors.instances.iter().enumerate() {
        let (config, state) = instance(inst);
        let hyps = config.hypotheses();
        let spec = probe(inst.horizon, inst.hold, Solver::Exhaustive, None);
        let input = PlanInput {
            config: &config,
            hypotheses: &hyps,
            belief: &config.prior,
            evidence_weight: 1.0,
            state: &state,
            spec: &spec,
        };
        for (plan, &want) in &inst.feasible_by_plan {
            let actions: Vec<usize> = plan
                .split(',')
                .map(|u| index_of(&config, u.parse().unwrap()))
                .collect();
            let got = p.evaluate(&input, &actions).feasible;
            assert_eq!(got, want, "instance {i} plan {plan}");
        }
    }
}

#[test]
fn both_solvers_return_the_best_feasible_probe_of_the_vectors() {
    let vectors = load();
    let p = planner();
    for (i, inst) in vectors.instances.iter().enumerate() {
        let (config, state) = instance(inst);
        let hyps = config.hypotheses();
        for solver in [Solver::Exhaustive, Solver::Dp] {
            let spec = probe(inst.horizon, inst.hold, solver, None);
            let input = PlanInput {
                config: &config,
                hypotheses: &hyps,
                belief: &config.prior,
                evidence_weight: 1.0,
                state: &state,
                spec: &spec,
            };
            let plan = p.plan(&input).unwrap();
            assert_eq!(plan.actions, inst.best.actions, "instance {i} {solver:?}");
            let gain = plan.info_gain.unwrap();
            assert!(
                (gain - inst.best.info_gain).abs() <= TOLERANCE,
                "instance {i} {solver:?}: got {gain:.17}, want {:.17}",
                inst.best.info_gain
            );
        }
    }
}

#[test]
fn a_plan_requests_band_overrides_the_sessions() {
    let vectors = load();
    let inst = &vectors.instances[0];
    let (config, state) = instance(inst);
    let hyps = config.hypotheses();
    let p = planner();
    // The session's band (15–22) refuses braking from 15.2 m/s; a plan's own band
    // without a floor allows it again, and the unconstrained optimum may differ.
    let open = probe(
        inst.horizon,
        inst.hold,
        Solver::Exhaustive,
        Some(SpeedBand::UNBOUNDED),
    );
    let input = PlanInput {
        config: &config,
        hypotheses: &hyps,
        belief: &config.prior,
        evidence_weight: 1.0,
        state: &state,
        spec: &open,
    };
    let brake = vec![index_of(&config, -3.0); inst.horizon];
    assert!(p.evaluate(&input, &brake).feasible);
    let banded = probe(inst.horizon, inst.hold, Solver::Exhaustive, None);
    let input = PlanInput {
        spec: &banded,
        ..input
    };
    assert!(!p.evaluate(&input, &brake).feasible);
}

/// Scenario 1's following state with the robot at `robot_v`, a `features` + `idm`
/// session over V with the band 15–33 m/s.
fn highway(robot_v: f64) -> (Arc<SessionConfig>, State) {
    let config: wire::SessionConfig = serde_json::from_value(serde_json::json!({
        "parameters": [{"name": "desired_velocity", "min": 10, "max": 36, "count": 14}],
        "human": {"model": ["features", "idm"], "actions": {"min": -4, "max": 2, "count": 13}},
        "robot": {"actions": {"min": -3, "max": 2, "count": 3}, "speed": {"min": 15, "max": 33}}
    }))
    .unwrap();
    let config = config.validate(&Limits::default()).unwrap();
    assert_eq!(
        config.space.families(),
        [ModelFamily::Features, ModelFamily::Idm]
    );
    let state: wire::TrafficState = serde_json::from_value(serde_json::json!({"vehicles": [
        {"id": "av", "role": "robot", "lane": 0, "x": 145, "v": robot_v},
        {"id": "h", "role": "human", "lane": 0, "x": 100, "v": 20}
    ]}))
    .unwrap();
    (config, state.validate("state", &Limits::default()).unwrap())
}

#[test]
fn no_solver_and_no_mode_takes_the_robot_out_of_its_band() {
    let p = planner();
    let influence = PlanSpec {
        mode: PlanMode::Influence {
            // Pulls the robot to a stop: only the band's floor holds it at 15 m/s.
            objective: vec![FeatureTerm {
                feature: Feature::RobotSpeed,
                target: 0.0,
                weight: 1.0,
            }],
            estimate: coax::planner::EstimateKind::Map,
        },
        ..probe(3, 10, Solver::Dp, None)
    };
    for robot_v in [15.5, 20.0, 32.5] {
        let (config, state) = highway(robot_v);
        let hyps = config.hypotheses();
        for solver in [Solver::Dp, Solver::Exhaustive] {
            for spec in [
                probe(3, 10, solver, None),
                PlanSpec {
                    solver,
                    ..influence.clone()
                },
            ] {
                let input = PlanInput {
                    config: &config,
                    hypotheses: &hyps,
                    belief: &config.prior,
                    evidence_weight: 1.0,
                    state: &state,
                    spec: &spec,
                };
                let plan = p.plan(&input).unwrap();
                let speeds = robot_speeds(&config, &state, &plan.actions, spec.hold);
                for v in &speeds {
                    assert!(
                        (15.0 - TOLERANCE..=33.0 + TOLERANCE).contains(v),
                        "v0 {robot_v} {solver:?}: {speeds:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_robot_outside_its_band_gets_a_plan_that_brings_it_back() {
    let p = planner();
    for (robot_v, back) in [(36.0, -1.0), (12.0, 1.0)] {
        let (config, state) = highway(robot_v);
        let hyps = config.hypotheses();
        for solver in [Solver::Dp, Solver::Exhaustive] {
            let spec = probe(3, 10, solver, None);
            let input = PlanInput {
                config: &config,
                hypotheses: &hyps,
                belief: &config.prior,
                evidence_weight: 1.0,
                state: &state,
                spec: &spec,
            };
            let plan = p.plan(&input).unwrap();
            let speeds = robot_speeds(&config, &state, &plan.actions, spec.hold);
            // U^R = {−3, −0.5, 2}: no action holds the speed, so every step moves
            // toward the band until it is inside.
            for w in speeds.windows(2) {
                let outside = w[0] > 33.0 || w[0] < 15.0;
                if outside {
                    assert_eq!(
                        (w[1] - w[0]).signum(),
                        back,
                        "{robot_v} {solver:?}: {speeds:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn when_the_band_allows_no_plan_the_answer_says_so() {
    let p = planner();
    // Above the band with only accelerations to choose from: nothing is feasible.
    let (config, state) = highway(36.0);
    let mut config = (*config).clone();
    config.robot_actions = coax::model::Grid::new(1.0, 2.0, 2).unwrap();
    let hyps = config.hypotheses();
    for solver in [Solver::Dp, Solver::Exhaustive] {
        let spec = probe(2, 5, solver, None);
        let input = PlanInput {
            config: &config,
            hypotheses: &hyps,
            belief: &config.prior,
            evidence_weight: 1.0,
            state: &state,
            spec: &spec,
        };
        match p.plan(&input) {
            Err(PlanError::NoFeasiblePlan {
                band_min, band_max, ..
            }) => assert_eq!((band_min, band_max), (15.0, 33.0)),
            other => panic!("{solver:?}: {other:?}"),
        }
    }
}
