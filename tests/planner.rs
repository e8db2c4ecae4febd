//! The planner of SPEC §5 against the independent probe vectors, a naive reference
//! implementation, enumeration and random sequences.

use std::sync::Arc;

use coax::limits::Limits;
use coax::model::{
    jsd, transition, Belief, HumanParams, ResponseContext, Role, Session, SessionConfig, State,
    Vehicle,
};
use coax::planner::{
    safety, FeatureTerm, InfluenceFeature, Information, Mode, PlanError, PlanInput, PlanSpec,
    Planner, PlannerConfig, Solver,
};
use coax::wire;
use serde::Deserialize;

const TOLERANCE: f64 = 1e-9;

#[derive(Deserialize)]
struct ProbeVectors {
    instances: Vec<ProbeInstance>,
}

#[derive(Deserialize)]
struct ProbeInstance {
    config: wire::SessionConfig,
    belief: Vec<f64>,
    state: wire::TrafficState,
    horizon: usize,
    hold: usize,
    info_gain_by_plan: std::collections::BTreeMap<String, f64>,
    best: ProbeBest,
}

#[derive(Deserialize)]
struct ProbeBest {
    actions: Vec<f64>,
    info_gain: f64,
}

fn load<T: for<'de> Deserialize<'de>>(name: &str) -> T {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn planner(threads: usize) -> Planner {
    Planner::new(PlannerConfig::from_limits(&Limits::default(), threads)).unwrap()
}

fn probe_spec(horizon: usize, hold: usize, solver: Solver, safety_weight: f64) -> PlanSpec {
    PlanSpec {
        mode: Mode::Probe {
            information: Information::Jsd,
        },
        horizon,
        hold,
        solver,
        safety_weight,
    }
}

/// An instance of the vectors as model types; the given belief is the prior.
fn vector_instance(inst: &ProbeInstance) -> (Arc<SessionConfig>, State) {
    let mut config = inst.config.clone();
    config.belief.prior = wire::Prior::Weights(inst.belief.clone());
    let config = config.validate(&Limits::default()).expect("valid config");
    let state = inst
        .state
        .validate("state", &Limits::default())
        .expect("valid state");
    (config, state)
}

fn action_index(config: &SessionConfig, u: f64) -> usize {
    (0..config.robot_actions.len())
        .find(|&k| (config.robot_actions.value(k) - u).abs() < 1e-9)
        .unwrap_or_else(|| panic!("{u} is not on U^R"))
}

#[test]
fn every_plan_of_the_probe_vectors_has_the_independent_info_gain() {
    let vectors: ProbeVectors = load("probe.json");
    assert_eq!(vectors.instances.len(), 5);
    let p = planner(2);
    for (i, inst) in vectors.instances.iter().enumerate() {
        let (config, state) = vector_instance(inst);
        let hyps = config.hypotheses();
        let spec = probe_spec(inst.horizon, inst.hold, Solver::Dp, 0.0);
        let input = PlanInput {
            config: &config,
            hypotheses: &hyps,
            belief: &config.prior,
            state: &state,
            spec: &spec,
        };
        for (plan, &want) in &inst.info_gain_by_plan {
            let actions: Vec<usize> = plan
                .split(',')
                .map(|u| action_index(&config, u.parse().unwrap()))
                .collect();
            let got = p.evaluate(&input, &actions);
            assert!(got.feasible, "instance {i} plan {plan}");
            let gain = got.info_gain.unwrap();
            assert!(
                (gain - want).abs() <= TOLERANCE,
                "instance {i} plan {plan}: got {gain:.17}, want {want:.17}"
            );
        }
    }
}

#[test]
fn both_solvers_return_the_best_plan_of_the_probe_vectors() {
    let vectors: ProbeVectors = load("probe.json");
    let p = planner(2);
    for (i, inst) in vectors.instances.iter().enumerate() {
        let (config, state) = vector_instance(inst);
        let hyps = config.hypotheses();
        for solver in [Solver::Dp, Solver::Exhaustive] {
            let spec = probe_spec(inst.horizon, inst.hold, solver, 0.0);
            let input = PlanInput {
                config: &config,
                hypotheses: &hyps,
                belief: &config.prior,
                state: &state,
                spec: &spec,
            };
            let plan = p.plan(&input).unwrap();
            assert_eq!(plan.actions, inst.best.actions, "instance {i} {solver:?}");
            let gain = plan.info_gain.unwrap();
            assert!(
                (gain - inst.best.info_gain).abs() <= TOLERANCE,
                "instance {i} {solver:?}: {gain} vs {}",
                inst.best.info_gain
            );
            assert_eq!(plan.predicted.len(), inst.horizon);
        }
    }
}
