//! The planner of `docs/model.md` §5 against the independent probe vectors, a naive
//! reference implementation, enumeration and random sequences.

use std::sync::Arc;

use coax::model::{
    jsd, transition, Belief, HumanParams, ResponseContext, Role, SessionConfig, State,
};
use coax::planner::{
    overlaps, state_cost, EstimateKind, Feature, FeatureTerm, Information, PlanError, PlanInput,
    PlanMode, PlanSpec, Planner, PlannerConfig, Solver, DEFAULT_FEASIBILITY_THRESHOLD,
};
use coax::wire;
use coax::Limits;
use serde::Deserialize;

// The instances the benches time, so that the test of scenario 1 plans on exactly
// the belief `benches/planner.rs` measures.
#[path = "../benches/common/mod.rs"]
mod common;
use common::car;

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
        mode: PlanMode::Probe {
            information: Information::Jsd,
        },
        horizon,
        hold,
        solver,
        safety_weight,
        robot_speed: None,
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
            evidence_weight: 1.0,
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
                evidence_weight: 1.0,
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

/// A seeded SplitMix64, so that random instances are reproducible without a crate.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// A random instance small enough to enumerate: both models, one or two parameters,
/// background traffic in both lanes, a random belief.
struct Instance {
    config: Arc<SessionConfig>,
    hypotheses: Vec<HumanParams>,
    state: State,
    horizon: usize,
    hold: usize,
}

fn random_instance(seed: u64) -> Instance {
    let mut rng = Rng(seed);
    let idm = rng.below(2) == 0;
    let two = rng.below(2) == 0;
    let grid = |name, min, max, count| wire::ParameterGrid {
        name,
        min,
        max,
        count,
        scale: Default::default(),
    };
    let mut parameters = vec![grid(
        wire::ParameterName::DesiredVelocity,
        10.0,
        32.0,
        if two { 3 } else { 3 + rng.below(5) },
    )];
    if two {
        parameters.push(grid(wire::ParameterName::TimeGap, 0.8, 2.4, 3));
    }
    let mut human = wire::HumanConfig {
        rationality: rng.range(0.5, 3.0),
        actions: wire::ActionGrid {
            min: -4.0,
            max: 2.0,
            count: 7 + rng.below(7),
        },
        ..Default::default()
    };
    if idm {
        human.model = wire::HumanModels::One(wire::HumanModelName::Idm);
    }
    let robot_count = 3 + rng.below(2);
    let config = wire::SessionConfig {
        dt: 0.1,
        parameters,
        human,
        robot: wire::RobotConfig {
            actions: wire::ActionGrid {
                min: -3.0,
                max: 2.0,
                count: robot_count,
            },
            ..Default::default()
        },
        background: Default::default(),
        belief: wire::BeliefConfig {
            prior: wire::Prior::Named(wire::PriorName::Uniform),
            mixing: if rng.below(2) == 0 { 0.0 } else { 0.01 },
            ..Default::default()
        },
    };
    let mut config = config;
    let n: usize = config.parameters.iter().map(|p| p.count as usize).product();
    let weights: Vec<f64> = (0..n).map(|_| rng.unit().powi(3) + 1e-4).collect();
    config.belief.prior = wire::Prior::Weights(weights);
    let config = config.validate(&Limits::default()).expect("valid");
    let v = rng.range(15.0, 25.0);
    let gap = rng.range(15.0, 60.0);
    let state = State::new(vec![
        car(Role::Robot, 0, 100.0 + gap, rng.range(15.0, 25.0)),
        car(Role::Human, 0, 100.0, v),
        car(
            Role::Background,
            1,
            rng.range(60.0, 140.0),
            rng.range(18.0, 26.0),
        ),
        car(
            Role::Background,
            0,
            100.0 + gap + rng.range(20.0, 80.0),
            rng.range(15.0, 25.0),
        ),
    ])
    .unwrap();
    let hypotheses = config.hypotheses();
    let horizon = if robot_count == 3 { 4 } else { 3 };
    Instance {
        config,
        hypotheses,
        state,
        horizon,
        hold: 2 + rng.below(3) as usize,
    }
}

impl Instance {
    fn input<'a>(&'a self, spec: &'a PlanSpec) -> PlanInput<'a> {
        PlanInput {
            config: &self.config,
            hypotheses: &self.hypotheses,
            belief: &self.config.prior,
            evidence_weight: 1.0,
            state: &self.state,
            spec,
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn dp_reaches_99_percent_of_the_exhaustive_optimum_on_random_instances() {
    let p = planner(2);
    let mut ratios = Vec::new();
    for seed in 0..24 {
        let inst = random_instance(seed);
        let dp = probe_spec(inst.horizon, inst.hold, Solver::Dp, 0.0);
        let ex = probe_spec(inst.horizon, inst.hold, Solver::Exhaustive, 0.0);
        let a = p.plan(&inst.input(&dp)).unwrap();
        let b = p.plan(&inst.input(&ex)).unwrap();
        assert!(
            a.value <= b.value + 1e-12,
            "seed {seed}: dp beat exhaustive"
        );
        let ratio = if b.value > 0.0 {
            a.value / b.value
        } else {
            1.0
        };
        ratios.push(ratio);
        assert!(
            ratio >= 0.99,
            "seed {seed}: dp {} vs exhaustive {}",
            a.value,
            b.value
        );
    }
    let worst = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "dp/exhaustive over {} instances: worst {worst:.6}, median {:.6}",
        ratios.len(),
        median(&mut ratios)
    );
}

#[test]
fn dp_reaches_99_percent_of_the_exhaustive_optimum_for_influence() {
    let p = planner(2);
    let mut ratios = Vec::new();
    for seed in 100..120 {
        let inst = random_instance(seed);
        let estimate = if seed % 2 == 0 {
            EstimateKind::Map
        } else {
            EstimateKind::Mean
        };
        let spec = |solver| influence_spec(estimate, solver, &inst, 0.01);
        let (dp, ex) = (spec(Solver::Dp), spec(Solver::Exhaustive));
        let a = p.plan(&inst.input(&dp)).unwrap();
        let b = p.plan(&inst.input(&ex)).unwrap();
        assert!(a.value <= b.value + 1e-9, "seed {seed}");
        // Values are costs (≤ 0): the ratio of the optimum to dp's, 1 when equal.
        let ratio = if a.value < 0.0 {
            b.value / a.value
        } else {
            1.0
        };
        ratios.push(ratio);
        assert!(
            ratio >= 0.99,
            "seed {seed}: dp {} vs exhaustive {}",
            a.value,
            b.value
        );
    }
    let worst = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "influence dp/exhaustive over {} instances: worst {worst:.6}, median {:.6}",
        ratios.len(),
        median(&mut ratios)
    );
}

/// `docs/model.md` §5.1's probe objective computed the naive way: one rollout per φ*, the
/// model's `best_response`, `SessionConfig::log_likelihoods`, `Belief::update` and
/// `transition`. Returns (info_gain, safety_cost, feasible).
fn reference_probe(inst: &Instance, actions: &[f64], hold: usize) -> (f64, f64, bool) {
    let c = &inst.config;
    let prior = &c.prior;
    let mut scratch = vec![0.0; c.human.actions.len()];
    let mut ll = Vec::new();
    let (mut info, mut cost, mut feasible) = (0.0, 0.0, true);
    for (star, &w) in prior.probs().iter().enumerate() {
        if w == 0.0 {
            continue;
        }
        let mut b: Belief = prior.clone();
        let mut s = inst.state.clone();
        let mut safety_cost = 0.0;
        for &u in actions {
            for _ in 0..hold {
                let ctx = ResponseContext::new(&s, u, &c.background, c.dt);
                let u_h = c
                    .human
                    .best_response(&ctx, &inst.hypotheses[star], &mut scratch);
                c.log_likelihoods(&inst.hypotheses, &s, u, u_h, &mut ll);
                b.update(&ll, c.mixing).unwrap();
                s = transition(&s, u, u_h, &c.background, c.dt);
                safety_cost += state_cost(&s, &c.background) * c.dt;
                if w > DEFAULT_FEASIBILITY_THRESHOLD && overlaps(&s) {
                    feasible = false;
                }
            }
        }
        info += w * jsd(prior.probs(), b.probs());
        cost += w * safety_cost;
    }
    (info, cost, feasible)
}

#[test]
fn the_returned_value_equals_an_independent_re_evaluation_of_the_plan() {
    let p = planner(2);
    for seed in 200..210 {
        let inst = random_instance(seed);
        let spec = probe_spec(inst.horizon, inst.hold, Solver::Dp, 0.05);
        let plan = p.plan(&inst.input(&spec)).unwrap();
        let (info, cost, feasible) = reference_probe(&inst, &plan.actions, inst.hold);
        assert!(feasible, "seed {seed}");
        let value = info - 0.05 * cost;
        assert!(
            (plan.info_gain.unwrap() - info).abs() <= 1e-12,
            "seed {seed}"
        );
        assert!(
            (plan.safety_cost - cost).abs() <= 1e-9 * cost.max(1.0),
            "seed {seed}"
        );
        assert!(
            (plan.value - value).abs() <= 1e-9,
            "seed {seed}: {} vs {value}",
            plan.value
        );
    }
}

#[test]
fn the_exhaustive_optimum_is_never_beaten_by_random_sequences() {
    let p = planner(2);
    let mut rng = Rng(7);
    for seed in 300..306 {
        let inst = random_instance(seed);
        let spec = probe_spec(inst.horizon, inst.hold, Solver::Exhaustive, 0.02);
        let best = p.plan(&inst.input(&spec)).unwrap();
        let n = inst.config.robot_actions.len() as u64;
        for _ in 0..30 {
            let seq: Vec<usize> = (0..inst.horizon).map(|_| rng.below(n) as usize).collect();
            let e = p.evaluate(&inst.input(&spec), &seq);
            if e.feasible {
                assert!(
                    e.value <= best.value + 1e-12,
                    "seed {seed}: {seq:?} beats the optimum"
                );
            }
        }
    }
}

#[test]
fn dp_gives_the_same_answer_with_one_and_two_threads() {
    let (one, two) = (planner(1), planner(2));
    assert_eq!((one.threads(), two.threads()), (1, 2));
    for seed in 400..408 {
        let inst = random_instance(seed);
        let spec = probe_spec(inst.horizon, inst.hold, Solver::Dp, 0.1);
        let a = one.plan(&inst.input(&spec)).unwrap();
        let b = two.plan(&inst.input(&spec)).unwrap();
        assert_eq!(a.actions, b.actions, "seed {seed}");
        assert_eq!(a.value.to_bits(), b.value.to_bits(), "seed {seed}");
        assert_eq!(a.predicted, b.predicted, "seed {seed}");
        assert_eq!(a.nodes, b.nodes);
    }
}

/// The human 12 m behind the robot and 8 m/s faster: braking hard overlaps.
fn tailgating_instance() -> Instance {
    let mut inst = random_instance(1);
    inst.state = State::new(vec![
        car(Role::Robot, 0, 117.0, 15.0),
        car(Role::Human, 0, 100.0, 23.0),
    ])
    .unwrap();
    inst.horizon = 3;
    inst.hold = 10;
    inst
}

#[test]
fn infeasible_plans_are_never_returned() {
    let p = planner(2);
    let inst = tailgating_instance();
    let n = inst.config.robot_actions.len();
    let spec = probe_spec(inst.horizon, inst.hold, Solver::Exhaustive, 0.0);
    let braking = p.evaluate(&inst.input(&spec), &vec![0; inst.horizon]);
    assert!(
        !braking.feasible,
        "hard braking in front of a faster human overlaps"
    );
    for solver in [Solver::Dp, Solver::Exhaustive] {
        let spec = probe_spec(inst.horizon, inst.hold, solver, 0.0);
        let plan = p.plan(&inst.input(&spec)).unwrap();
        let idx: Vec<usize> = plan
            .actions
            .iter()
            .map(|&u| action_index(&inst.config, u))
            .collect();
        assert!(p.evaluate(&inst.input(&spec), &idx).feasible, "{solver:?}");
        assert!(idx.iter().all(|&i| i < n));
    }
    // Already overlapping and closing in: nothing is feasible.
    let mut crash = tailgating_instance();
    crash.state = State::new(vec![
        car(Role::Robot, 0, 103.0, 10.0),
        car(Role::Human, 0, 100.0, 25.0),
    ])
    .unwrap();
    for solver in [Solver::Dp, Solver::Exhaustive] {
        let spec = probe_spec(crash.horizon, crash.hold, solver, 0.0);
        assert!(matches!(
            p.plan(&crash.input(&spec)),
            Err(PlanError::NoFeasiblePlan { .. })
        ));
    }
}

#[test]
fn requests_over_the_work_budget_or_the_sequence_limit_are_refused() {
    let inst = random_instance(3);
    let config = PlannerConfig {
        work_budget: 1e3,
        max_sequences: 10,
        ..PlannerConfig::from_limits(&Limits::default(), 1)
    };
    let p = Planner::new(config).unwrap();
    let spec = probe_spec(inst.horizon, inst.hold, Solver::Dp, 0.0);
    match p.plan(&inst.input(&spec)) {
        Err(PlanError::OverBudget {
            hypotheses,
            horizon,
            ..
        }) => {
            assert_eq!(hypotheses, inst.hypotheses.len());
            assert_eq!(horizon, inst.horizon);
        }
        other => panic!("{other:?}"),
    }
    let p = Planner::new(PlannerConfig {
        max_sequences: 10,
        ..PlannerConfig::from_limits(&Limits::default(), 1)
    })
    .unwrap();
    let spec = probe_spec(inst.horizon, inst.hold, Solver::Exhaustive, 0.0);
    let e = p.plan(&inst.input(&spec)).unwrap_err();
    assert!(
        matches!(e, PlanError::TooManySequences { limit: 10, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("sequences"));
}

/// The work the planner counted (utility rows, branch steps), in the budget's units.
fn counted_work(plan: &coax::planner::Plan, human_actions: usize, vehicles: usize) -> f64 {
    use coax::planner::{PER_BRANCH, PER_VEHICLE_PAIR};
    let v = vehicles as f64;
    (plan.search_rows + plan.exact_rows) as f64 * human_actions as f64
        + plan.branch_steps as f64 * (PER_VEHICLE_PAIR * v * v + PER_BRANCH)
}

#[test]
fn the_work_estimate_is_never_below_the_work_the_planner_counts() {
    let p = planner(1);
    for seed in 0..12 {
        let inst = random_instance(seed);
        for solver in [Solver::Dp, Solver::Exhaustive] {
            let spec = probe_spec(inst.horizon, inst.hold, solver, 1.0);
            let input = inst.input(&spec);
            let plan = p.plan(&input).expect("a plan");
            let counted = counted_work(
                &plan,
                inst.config.human.actions.len(),
                inst.state.vehicles().len(),
            );
            let estimate = p.worst_case_work(&input);
            assert!(
                counted <= estimate && estimate <= 20.0 * counted,
                "seed {seed} {solver:?}: counted {counted:e}, estimate {estimate:e}"
            );
        }
    }
}

#[test]
fn the_joint_30_by_30_grid_with_a_uniform_belief_fits_the_default_work_budget() {
    let grid = |name, min, max| wire::ParameterGrid {
        name,
        min,
        max,
        count: 30,
        scale: Default::default(),
    };
    let config = wire::SessionConfig {
        dt: 0.1,
        parameters: vec![
            grid(wire::ParameterName::DesiredVelocity, 0.0, 36.0),
            grid(wire::ParameterName::TimeGap, 0.5, 3.4),
        ],
        human: Default::default(),
        robot: Default::default(),
        background: Default::default(),
        belief: Default::default(),
    }
    .validate(&Limits::default())
    .expect("valid");
    let hypotheses = config.hypotheses();
    let belief = Belief::uniform(hypotheses.len());
    let state = State::new(vec![
        car(Role::Robot, 0, 150.0, 20.0),
        car(Role::Human, 0, 100.0, 20.0),
        car(Role::Background, 1, 130.0, 22.0),
    ])
    .unwrap();
    let spec = probe_spec(5, 10, Solver::Dp, 1.0);
    let input = PlanInput {
        config: &config,
        hypotheses: &hypotheses,
        belief: &belief,
        evidence_weight: 1.0,
        state: &state,
        spec: &spec,
    };
    let w = planner(1).worst_case_work(&input);
    assert!(w < Limits::default().max_plan_work, "{w:e}");
}

/// Scenario 1's following state: the human 45 m behind the robot in the outer lane,
/// both at 20 m/s, inner-lane background traffic; the belief after 5 s of passive
/// observation (the robot holds 20 m/s) of an IDM human with v0 = 25, applied through
/// `Session::observe`, with the session's default human model.
fn scenario_one_after_passive_observation() -> (Arc<SessionConfig>, Belief, State) {
    let parameters = vec![wire::ParameterGrid {
        name: wire::ParameterName::DesiredVelocity,
        min: 0.0,
        max: 36.0,
        count: 30,
        scale: Default::default(),
    }];
    let config = common::session_config(parameters, Default::default(), Default::default());
    let (belief, state) = common::after_passive_observation(&config, common::planner_state());
    (config, belief, state)
}

#[test]
fn in_scenario_one_the_probe_plan_accelerates_away_and_gains_clearly_more_than_braking_or_holding()
{
    let (config, belief, state) = scenario_one_after_passive_observation();
    let map = belief.map_estimate(&config.space)[0];
    assert!((20.0..=24.0).contains(&map), "passive MAP {map}");
    let gap = state.gap(state.human_index()).unwrap();
    assert!((35.0..=55.0).contains(&gap), "gap {gap}");
    let hypotheses = config.hypotheses();
    let spec = probe_spec(5, 10, Solver::Dp, 1.0);
    let input = PlanInput {
        config: &config,
        hypotheses: &hypotheses,
        belief: &belief,
        evidence_weight: 1.0,
        state: &state,
        spec: &spec,
    };
    let p = planner(2);
    let plan = p.plan(&input).unwrap();
    assert!(
        plan.actions[0] > 0.0,
        "the first action opens the gap: {:?}",
        plan.actions
    );
    let end = plan.predicted.last().unwrap();
    let opened = end.gap(end.human_index()).unwrap();
    assert!(
        opened > gap + 10.0,
        "the robot accelerates away: gap {gap:.1} → {opened:.1} m under {:?}",
        plan.actions
    );
    let gain = plan.info_gain.unwrap();
    // U^R = −3…2 in steps of 0.625: index 0 brakes hardest; 0.125 m/s² (index 5)
    // is the closest to holding speed.
    let holding = action_index(&config, 0.125);
    let brake = p.evaluate(&input, &[0; 5]).info_gain.unwrap();
    let speed_kept = p.evaluate(&input, &[holding; 5]).info_gain.unwrap();
    println!(
        "probe {:?}: {gain:.5} nats; braking {brake:.5}; holding speed {speed_kept:.5}",
        plan.actions
    );
    assert!(gain >= 1.2 * brake, "probe {gain} vs braking {brake}");
    assert!(
        gain >= 1.2 * speed_kept,
        "probe {gain} vs holding speed {speed_kept}"
    );
}

#[test]
fn a_planner_can_be_shared_between_threads() {
    fn shared<T: Send + Sync>() {}
    shared::<Planner>();
}

// --- Influence over the whole belief (`estimate` `belief` and `robust`, docs/model.md §5.5).

fn influence_spec(
    estimate: EstimateKind,
    solver: Solver,
    inst: &Instance,
    lambda: f64,
) -> PlanSpec {
    PlanSpec {
        mode: PlanMode::Influence {
            objective: vec![
                FeatureTerm {
                    feature: Feature::HumanSpeed,
                    target: 24.0,
                    weight: 1.0,
                },
                FeatureTerm {
                    feature: Feature::RobotAccel,
                    target: 0.0,
                    weight: 0.1,
                },
            ],
            estimate,
        },
        horizon: inst.horizon,
        hold: inst.hold,
        solver,
        safety_weight: lambda,
        robot_speed: None,
    }
}

impl Instance {
    fn input_on<'a>(&'a self, belief: &'a Belief, spec: &'a PlanSpec) -> PlanInput<'a> {
        PlanInput {
            belief,
            ..self.input(spec)
        }
    }
}

/// A belief of mass 1 on hypothesis `j`, with `tail` spread over the others.
fn nearly_point_mass(n: usize, j: usize, tail: f64) -> Belief {
    let rest = if n > 1 { tail / (n - 1) as f64 } else { 0.0 };
    let probs = (0..n)
        .map(|i| if i == j { 1.0 - tail } else { rest })
        .collect();
    Belief::from_probs_unchecked(probs)
}

#[test]
fn belief_and_robust_on_a_point_mass_are_the_map_plan_bit_for_bit() {
    let p = planner(2);
    for seed in 400..406 {
        let inst = random_instance(seed);
        let n = inst.hypotheses.len();
        // Exactly a point mass, and one whose other hypotheses carry less than the
        // belief's tolerance (and each less than the feasibility threshold).
        for tail in [0.0, 1e-4] {
            let belief = nearly_point_mass(n, seed as usize % n, tail);
            for solver in [Solver::Dp, Solver::Exhaustive] {
                let map = influence_spec(EstimateKind::Map, solver, &inst, 0.05);
                let want = p.plan(&inst.input_on(&belief, &map)).unwrap();
                for estimate in [EstimateKind::Belief, EstimateKind::Robust] {
                    let spec = influence_spec(estimate, solver, &inst, 0.05);
                    let got = p.plan(&inst.input_on(&belief, &spec)).unwrap();
                    let at = format!("seed {seed} tail {tail} {solver:?} {estimate:?}");
                    assert_eq!(got.actions, want.actions, "{at}");
                    assert_eq!(got.value.to_bits(), want.value.to_bits(), "{at}");
                    assert_eq!(
                        got.safety_cost.to_bits(),
                        want.safety_cost.to_bits(),
                        "{at}"
                    );
                    assert_eq!(got.predicted, want.predicted, "{at}");
                }
            }
        }
    }
}

/// Each hypothesis's own tracking reward and safety cost of `actions`, and whether its
/// rollout is feasible: the `map` plan's exact evaluation on a point mass at it.
fn per_hypothesis(p: &Planner, inst: &Instance, actions: &[usize]) -> Vec<(f64, f64, bool)> {
    let spec = influence_spec(EstimateKind::Map, Solver::Exhaustive, inst, 0.0);
    (0..inst.hypotheses.len())
        .map(|j| {
            let belief = nearly_point_mass(inst.hypotheses.len(), j, 0.0);
            let e = p.evaluate(&inst.input_on(&belief, &spec), actions);
            (e.value, e.safety_cost, e.feasible)
        })
        .collect()
}

/// The hypotheses by mass, most likely first (ties to Φ's order).
fn by_mass(b: &Belief) -> Vec<usize> {
    let probs = b.probs();
    let mut order: Vec<usize> = (0..probs.len()).filter(|&j| probs[j] > 0.0).collect();
    order.sort_by(|&a, &c| probs[c].total_cmp(&probs[a]).then(a.cmp(&c)));
    order
}

/// docs/model.md §5.5 from the per-hypothesis evaluations: the followed set (mass
/// left out ≤ 10⁻³, at most 64), the credible set at `level`, and the objective's
/// (value, safety cost) of `belief` and of `robust`, or None when infeasible.
fn belief_objective(
    b: &Belief,
    each: &[(f64, f64, bool)],
    lambda: f64,
    level: f64,
) -> Option<((f64, f64), (f64, f64))> {
    let probs = b.probs();
    let order = by_mass(b);
    let total: f64 = order.iter().map(|&j| probs[j]).sum();
    let (mut followed, mut kept) = (Vec::new(), 0.0);
    for &j in order.iter().take(64) {
        followed.push(j);
        kept += probs[j];
        if total - kept <= 1e-3 {
            break;
        }
    }
    let mut mass = 0.0;
    let credible: Vec<usize> = order
        .iter()
        .copied()
        .take_while(|&j| {
            let inside = mass < level * total - 1e-12;
            mass += probs[j];
            inside
        })
        .collect();
    let guards = (0..probs.len()).filter(|&j| probs[j] > DEFAULT_FEASIBILITY_THRESHOLD);
    if guards.clone().any(|j| !each[j].2) {
        return None;
    }
    let reward: f64 = followed.iter().map(|&j| probs[j] / kept * each[j].0).sum();
    let expected: f64 = followed.iter().map(|&j| probs[j] / kept * each[j].1).sum();
    let worst = credible.iter().map(|&j| each[j].1).fold(0.0, f64::max);
    Some((
        (reward - lambda * expected, expected),
        (reward - lambda * worst, worst),
    ))
}

fn spread_belief(rng: &mut Rng, n: usize) -> Belief {
    let w: Vec<f64> = (0..n).map(|_| rng.unit().powi(4) + 1e-6).collect();
    Belief::from_weights(&w).unwrap()
}

#[test]
fn belief_and_robust_are_the_weighted_and_worst_case_objectives_of_each_hypothesis() {
    let p = planner(2);
    let mut rng = Rng(11);
    for seed in 410..416 {
        let inst = random_instance(seed);
        let belief = spread_belief(&mut rng, inst.hypotheses.len());
        let lambda = 0.05;
        for solver in [Solver::Dp, Solver::Exhaustive] {
            for (k, estimate) in [EstimateKind::Belief, EstimateKind::Robust]
                .into_iter()
                .enumerate()
            {
                let spec = influence_spec(estimate, solver, &inst, lambda);
                let plan = p.plan(&inst.input_on(&belief, &spec)).unwrap();
                let idx: Vec<usize> = plan
                    .actions
                    .iter()
                    .map(|&u| action_index(&inst.config, u))
                    .collect();
                let each = per_hypothesis(&p, &inst, &idx);
                let both = belief_objective(&belief, &each, lambda, inst.config.level)
                    .unwrap_or_else(|| panic!("seed {seed}: an infeasible plan returned"));
                let (value, cost) = if k == 0 { both.0 } else { both.1 };
                let at = format!("seed {seed} {solver:?} {estimate:?}");
                assert!(
                    (plan.value - value).abs() <= 1e-9,
                    "{at}: {} vs {value}",
                    plan.value
                );
                assert!((plan.safety_cost - cost).abs() <= 1e-9, "{at}");
                assert_eq!(plan.predicted.len(), inst.horizon);
            }
        }
    }
}

#[test]
fn the_exhaustive_belief_and_robust_plans_are_never_beaten_by_random_sequences() {
    let p = planner(2);
    let mut rng = Rng(12);
    for seed in 420..424 {
        let inst = random_instance(seed);
        let belief = spread_belief(&mut rng, inst.hypotheses.len());
        for estimate in [EstimateKind::Belief, EstimateKind::Robust] {
            let spec = influence_spec(estimate, Solver::Exhaustive, &inst, 0.05);
            let input = inst.input_on(&belief, &spec);
            let best = p.plan(&input).unwrap();
            let n = inst.config.robot_actions.len() as u64;
            for _ in 0..20 {
                let seq: Vec<usize> = (0..inst.horizon).map(|_| rng.below(n) as usize).collect();
                let e = p.evaluate(&input, &seq);
                assert!(
                    !e.feasible || e.value <= best.value + 1e-12,
                    "seed {seed} {estimate:?}: {seq:?} beats the optimum"
                );
            }
        }
    }
}

#[derive(Deserialize)]
struct InfluenceVectors {
    instances: Vec<InfluenceInstance>,
}

#[derive(Deserialize)]
struct InfluenceInstance {
    config: wire::SessionConfig,
    belief: Vec<f64>,
    state: wire::TrafficState,
    horizon: usize,
    hold: usize,
    safety_weight: f64,
    objective: serde_json::Value,
    plans: std::collections::BTreeMap<String, Option<InfluenceModes>>,
    best: InfluenceModes,
}

#[derive(Deserialize)]
struct InfluenceModes {
    belief: InfluenceTerms,
    robust: InfluenceTerms,
}

impl InfluenceModes {
    fn of(&self, estimate: EstimateKind) -> &InfluenceTerms {
        match estimate {
            EstimateKind::Robust => &self.robust,
            _ => &self.belief,
        }
    }
}

#[derive(Deserialize)]
struct InfluenceTerms {
    value: f64,
    safety_cost: f64,
    #[serde(default)]
    actions: Vec<f64>,
}

#[test]
fn every_plan_of_the_influence_vectors_has_the_independent_belief_and_robust_objective() {
    let vectors: InfluenceVectors = load("influence.json");
    assert_eq!(vectors.instances.len(), 3);
    let p = planner(2);
    for (i, inst) in vectors.instances.iter().enumerate() {
        let mut config = inst.config.clone();
        config.belief.prior = wire::Prior::Weights(inst.belief.clone());
        let config = config.validate(&Limits::default()).expect("valid config");
        let state = inst
            .state
            .validate("state", &Limits::default())
            .expect("valid state");
        let hyps = config.hypotheses();
        let request: wire::PlanRequest = serde_json::from_value(serde_json::json!({
            "mode": "influence", "state": inst.state, "horizon": inst.horizon,
            "hold": inst.hold, "solver": "exhaustive", "safety_weight": inst.safety_weight,
            "objective": inst.objective,
        }))
        .unwrap();
        for estimate in [EstimateKind::Belief, EstimateKind::Robust] {
            let (_, mut spec) = request.validate(&Limits::default()).expect("valid request");
            let PlanMode::Influence { estimate: e, .. } = &mut spec.mode else {
                unreachable!()
            };
            *e = estimate;
            let input = PlanInput {
                config: &config,
                hypotheses: &hyps,
                belief: &config.prior,
                evidence_weight: 1.0,
                state: &state,
                spec: &spec,
            };
            let close = |got: f64, want: f64| (got - want).abs() <= TOLERANCE * want.abs().max(1.0);
            for (plan, want) in &inst.plans {
                let actions: Vec<usize> = plan
                    .split(',')
                    .map(|u| action_index(&config, u.parse().unwrap()))
                    .collect();
                let got = p.evaluate(&input, &actions);
                let at = format!("instance {i} {estimate:?} plan {plan}");
                match want {
                    None => assert!(!got.feasible, "{at}: feasible"),
                    Some(want) => {
                        let want = want.of(estimate);
                        assert!(got.feasible, "{at}: infeasible");
                        assert!(
                            close(got.value, want.value),
                            "{at}: value {} vs {}",
                            got.value,
                            want.value
                        );
                        assert!(
                            close(got.safety_cost, want.safety_cost),
                            "{at}: safety {} vs {}",
                            got.safety_cost,
                            want.safety_cost
                        );
                    }
                }
            }
            let best = inst.best.of(estimate);
            let plan = p.plan(&input).unwrap();
            assert_eq!(plan.actions, best.actions, "instance {i} {estimate:?}");
            assert!(close(plan.value, best.value), "instance {i} {estimate:?}");
        }
    }
}

/// The facts of the issue's robust claim on one random instance: the credible set C,
/// the exhaustive `robust` and `map` plans' per-hypothesis (R_φ, safety_φ, feasible),
/// and the `map` plan's hypothesis.
struct RobustCase {
    belief: Belief,
    credible: Vec<usize>,
    map_index: usize,
    robust: Vec<(f64, f64, bool)>,
    map: Vec<(f64, f64, bool)>,
    lambda: f64,
}

// `random_instance` keeps the default level 0.9, which `robust_terms` assumes.
fn robust_case(p: &Planner, seed: u64, lambda: f64, tracking: f64) -> RobustCase {
    let inst = random_instance(seed);
    let mut rng = Rng(seed ^ 0x5eed);
    let belief = spread_belief(&mut rng, inst.hypotheses.len());
    let plan_of = |estimate| {
        let mut spec = influence_spec(estimate, Solver::Exhaustive, &inst, lambda);
        if let PlanMode::Influence { objective, .. } = &mut spec.mode {
            objective.iter_mut().for_each(|t| t.weight *= tracking);
        }
        let plan = p.plan(&inst.input_on(&belief, &spec)).unwrap();
        let idx: Vec<usize> = plan
            .actions
            .iter()
            .map(|&u| action_index(&inst.config, u))
            .collect();
        // R_φ with the request's own objective: λ = 0 evaluations of that objective.
        let spec0 = PlanSpec {
            safety_weight: 0.0,
            mode: PlanMode::Influence {
                objective: match &spec.mode {
                    PlanMode::Influence { objective, .. } => objective.clone(),
                    _ => unreachable!(),
                },
                estimate: EstimateKind::Map,
            },
            ..spec.clone()
        };
        (0..inst.hypotheses.len())
            .map(|j| {
                let b = nearly_point_mass(inst.hypotheses.len(), j, 0.0);
                let e = p.evaluate(&inst.input_on(&b, &spec0), &idx);
                (e.value, e.safety_cost, e.feasible)
            })
            .collect::<Vec<_>>()
    };
    let order = by_mass(&belief);
    let mut mass = 0.0;
    let credible = order
        .iter()
        .copied()
        .take_while(|&j| {
            let inside = mass < inst.config.level - 1e-12;
            mass += belief.probs()[j];
            inside
        })
        .collect();
    RobustCase {
        map_index: belief.map_index(),
        credible,
        robust: plan_of(EstimateKind::Robust),
        map: plan_of(EstimateKind::Map),
        belief,
        lambda,
    }
}

impl RobustCase {
    /// The issue's claim: safety_φ(U_robust) ≤ safety_MAP(U_map) for every φ in C.
    fn literal_claim_holds(&self) -> bool {
        let own = self.map[self.map_index].1;
        self.credible
            .iter()
            .all(|&j| self.robust[j].1 <= own + 1e-9)
    }

    /// (Σ_F w·R_φ(U), max_{φ∈C} safety_φ(U)) of the plan with per-hypothesis numbers
    /// `each`, None when it is infeasible under the `robust` rule (§5.3).
    fn robust_terms(&self, each: &[(f64, f64, bool)]) -> Option<(f64, f64)> {
        let (_, (value, worst)) = belief_objective(&self.belief, each, self.lambda, 0.9)?;
        Some((value + self.lambda * worst, worst))
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..Default::default() })]

    /// What `robust` guarantees (docs/model.md §5.5), checked on per-hypothesis
    /// evaluations of the two plans rather than on the robust objective itself: when
    /// the `map` plan U_m is feasible under the robust rule, the exhaustive robust plan
    /// U_r has a worst safety cost over C at most U_m's worst over C plus the tracking
    /// reward it gains, divided by λ; with no tracking reward, at most U_m's worst.
    #[test]
    fn the_robust_plans_worst_safety_over_the_credible_set_is_at_most_the_map_plans(
        seed in 500u64..100_000,
        lambda in 0.01f64..5.0,
        pure_safety in proptest::prelude::any::<bool>(),
    ) {
        let p = planner(1);
        let case = robust_case(&p, seed, lambda, if pure_safety { 0.0 } else { 1.0 });
        let (r_track, r_worst) = case.robust_terms(&case.robust).expect("robust plan feasible");
        if let Some((m_track, m_worst)) = case.robust_terms(&case.map) {
            let slack = (r_track - m_track) / lambda;
            proptest::prop_assert!(
                r_worst <= m_worst + slack + 1e-9 * m_worst.max(1.0),
                "seed {seed}: robust worst {r_worst} > map worst {m_worst} + {slack}"
            );
            if pure_safety {
                proptest::prop_assert!(r_worst <= m_worst + 1e-9 * m_worst.max(1.0));
            }
        }
    }
}

#[test]
fn the_issues_robust_claim_has_a_counterexample_where_the_bound_holds() {
    // The issue's claim — no hypothesis of C has a larger safety cost under the robust
    // plan than the map plan has under φ_MAP — searched for on random instances.
    let p = planner(2);
    let (mut found, mut failures) = (None, 0);
    for seed in 600..700 {
        let case = robust_case(&p, seed, 1.0, 1.0);
        if !case.literal_claim_holds() {
            failures += 1;
            found = found.or(Some((seed, case)));
        }
    }
    println!("the claim fails on {failures} of 100 instances");
    let (seed, case) = found.expect("the claim held on every instance tried");
    let own = case.map[case.map_index].1;
    let worst = case
        .credible
        .iter()
        .map(|&j| case.robust[j].1)
        .fold(0.0, f64::max);
    println!(
        "seed {seed}: |C| = {}, safety_MAP(U_map) = {own}, max_C safety(U_robust) = {worst}",
        case.credible.len()
    );
    assert!(worst > own);
    // … where the bound of docs/model.md §5.5 holds.
    let (r_track, r_worst) = case.robust_terms(&case.robust).expect("feasible");
    let (m_track, m_worst) = case.robust_terms(&case.map).expect("map plan feasible");
    assert!(r_worst <= m_worst + (r_track - m_track) / case.lambda + 1e-9 * m_worst.max(1.0));
    println!(
        "max_C safety(U_map) = {m_worst}, R̄(U_robust) − R̄(U_map) = {}",
        r_track - m_track
    );
}

#[test]
fn the_work_budget_counts_every_hypothesis_influence_over_the_belief_follows() {
    let p = planner(1);
    let mut rng = Rng(13);
    for seed in 430..436 {
        let inst = random_instance(seed);
        let belief = spread_belief(&mut rng, inst.hypotheses.len());
        let probs = belief.probs();
        // F ∪ C ∪ {b > threshold}, counted from docs/model.md §5.5.
        let each = vec![(0.0, 0.0, true); probs.len()];
        let order = by_mass(&belief);
        let followed = {
            let (mut kept, mut k) = (0.0, 0);
            for &j in order.iter().take(64) {
                kept += probs[j];
                k += 1;
                if 1.0 - kept <= 1e-3 {
                    break;
                }
            }
            k
        };
        let guards = probs
            .iter()
            .filter(|&&b| b > DEFAULT_FEASIBILITY_THRESHOLD)
            .count();
        let mut mass = 0.0;
        let credible = order
            .iter()
            .take_while(|&&j| {
                let inside = mass < inst.config.level - 1e-12;
                mass += probs[j];
                inside
            })
            .count();
        assert!(belief_objective(&belief, &each, 1.0, inst.config.level).is_some());
        for solver in [Solver::Dp, Solver::Exhaustive] {
            let map = influence_spec(EstimateKind::Map, solver, &inst, 1.0);
            let map_work = p.worst_case_work(&inst.input_on(&belief, &map));
            for (estimate, rolled_out) in [
                (EstimateKind::Belief, followed.max(guards)),
                (EstimateKind::Robust, followed.max(guards).max(credible)),
            ] {
                let spec = influence_spec(estimate, solver, &inst, 1.0);
                let input = inst.input_on(&belief, &spec);
                let plan = p.plan(&input).expect("a plan");
                let counted = counted_work(
                    &plan,
                    inst.config.human.actions.len(),
                    inst.state.vehicles().len(),
                );
                let estimate_work = p.worst_case_work(&input);
                let at = format!("seed {seed} {solver:?} {estimate:?}");
                assert!(
                    counted <= estimate_work && estimate_work <= 20.0 * counted,
                    "{at}: counted {counted:e}, estimate {estimate_work:e}"
                );
                // The one rollout's work, once per hypothesis rolled out.
                let ratio = estimate_work / map_work;
                assert!(
                    (ratio - rolled_out as f64).abs() < 1e-9 * ratio,
                    "{at}: {ratio} vs {rolled_out}"
                );
                let tight = Planner::new(PlannerConfig {
                    work_budget: map_work * 1.5,
                    ..PlannerConfig::from_limits(&Limits::default(), 1)
                })
                .unwrap();
                match tight.plan(&input) {
                    Err(PlanError::OverBudget { hypotheses, .. }) if rolled_out > 1 => {
                        assert_eq!(hypotheses, rolled_out, "{at}")
                    }
                    Ok(_) if rolled_out == 1 => {}
                    other => panic!("{at}: {other:?}"),
                }
            }
        }
    }
}

#[test]
fn dp_reaches_99_percent_of_the_exhaustive_optimum_for_belief_and_robust_influence() {
    let p = planner(2);
    let mut rng = Rng(14);
    let mut ratios = Vec::new();
    for seed in 440..452 {
        let inst = random_instance(seed);
        let belief = spread_belief(&mut rng, inst.hypotheses.len());
        for estimate in [EstimateKind::Belief, EstimateKind::Robust] {
            let plan = |solver| {
                let spec = influence_spec(estimate, solver, &inst, 0.01);
                p.plan(&inst.input_on(&belief, &spec)).unwrap()
            };
            let (a, b) = (plan(Solver::Dp), plan(Solver::Exhaustive));
            assert!(a.value <= b.value + 1e-9, "seed {seed} {estimate:?}");
            let ratio = if a.value < 0.0 {
                b.value / a.value
            } else {
                1.0
            };
            assert!(
                ratio >= 0.99,
                "seed {seed} {estimate:?}: dp {} vs {}",
                a.value,
                b.value
            );
            ratios.push(ratio);
        }
    }
    let worst = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "belief/robust influence dp/exhaustive over {} plans: worst {worst:.6}, median {:.6}",
        ratios.len(),
        median(&mut ratios)
    );
}
