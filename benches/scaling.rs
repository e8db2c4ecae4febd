//! Scaling of plan time and of the belief update's throughput: the measurements of
//! `docs/benchmarks.md`, "Scaling: the cost model", which `benches/cost_model.sh`
//! runs and tabulates.
//!
//! - `scaling_dp/{factor}/{value}`: probe plans with `dp`, one factor varied at a
//!   time around the reference instance of `benches/planner.rs` (|Φ| = 30, |U^R| = 9,
//!   K = 5, hold 10, 5 vehicles, 2 threads, after 5 s of passive observation).
//! - `scaling_exhaustive/{factor}/{value}`: the same with `exhaustive`, at sizes it
//!   finishes in well under a second (K = 3, |U^R| = 5 at the centre).
//! - `belief_scaling/{model}/{phi}`: one `likelihoods+update` of `benches/belief.rs`
//!   at |Φ| = 30·m (`desired_velocity` × `time_gap`).
//! - `exp_throughput/{scalar,Baseline,Avx2}`: `exp_taylor_3e16` over an array, one
//!   value at a time (no vector instructions) and at each vector width of this CPU.
//!
//! With `COAX_COST_MODEL_COUNTERS` set to a path, every case appends one JSON line
//! there before it is timed: its sizes, the planner's work estimate and counters, or
//! the exps one iteration stands for. Every timed iteration checks its answer against
//! the one computed before timing.

use std::hint::black_box;
use std::io::Write;
use std::sync::Arc;

mod common;

use coax::model::{Belief, Role, SessionConfig, State};
use coax::numerics::{exp_taylor_3e16, VectorKernel, VectorWidth};
use coax::planner::{
    Plan, PlanInput, PlanSpec, Planner, PlannerConfig, Solver, PER_BRANCH, PER_VEHICLE_PAIR,
};
use coax::wire;
use coax::Limits;
use common::{after_passive_observation, car};
use criterion::{
    criterion_group, criterion_main, BatchSize, BenchmarkGroup, BenchmarkId, Criterion,
    SamplingMode, Throughput,
};

/// Appends `line` (one JSON object) to the file `COAX_COST_MODEL_COUNTERS` names.
fn record(line: String) {
    if let Some(path) = std::env::var_os("COAX_COST_MODEL_COUNTERS") {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .expect("the counters file opens");
        writeln!(f, "{line}").expect("the counters file is writable");
    }
}

/// One planning instance's sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Instance {
    solver: Solver,
    hypotheses: u64,
    robot_actions: u64,
    horizon: usize,
    hold: usize,
    vehicles: usize,
    threads: usize,
}

/// The reference instance of `benches/planner.rs`, `probe_after_passive/2_threads`.
const REFERENCE: Instance = Instance {
    solver: Solver::Dp,
    hypotheses: 30,
    robot_actions: 9,
    horizon: 5,
    hold: 10,
    vehicles: 5,
    threads: 2,
};

/// `benches/planner.rs`'s configuration (`features`, desired_velocity 0…36) with
/// `hypotheses` grid values and `robot_actions` actions on −3…2 m/s².
fn planner_config(hypotheses: u64, robot_actions: u64) -> Arc<SessionConfig> {
    let parameters = vec![common::desired_velocities(0.0, hypotheses)];
    let robot = wire::RobotConfig {
        actions: wire::ActionGrid {
            min: -3.0,
            max: 2.0,
            count: robot_actions,
        },
        ..Default::default()
    };
    common::session_config(parameters, Default::default(), robot)
}

/// Scenario 1's following state of `benches/planner.rs` (5 vehicles) with its
/// background removed (2) or more background cars, 40 m apart, behind the inner-lane
/// ones and in lane 2.
fn planner_state(vehicles: usize) -> State {
    let mut cars = common::planner_cars();
    cars.truncate(if vehicles > 2 { 5 } else { 2 });
    for i in 0..vehicles.saturating_sub(5) {
        let (lane, x) = if i % 2 == 0 {
            (1, 20.0 - 40.0 * (i / 2) as f64)
        } else {
            (2, 180.0 - 40.0 * (i / 2) as f64)
        };
        cars.push(car(Role::Background, lane, x, 22.0));
    }
    assert_eq!(cars.len(), vehicles.max(2));
    State::new(cars).unwrap()
}

/// The work budget's formula (`budget::work` in `src/planner/budget.rs`) on the work `plan` did
/// rather than its worst case: |U^H| utilities per counted row, `c_v·V² + c_b` per
/// counted branch step.
fn counted(plan: &Plan, human_actions: usize, vehicles: usize) -> f64 {
    let per_branch_step = PER_VEHICLE_PAIR * (vehicles * vehicles) as f64 + PER_BRANCH;
    human_actions as f64 * (plan.search_rows + plan.exact_rows) as f64
        + per_branch_step * plan.branch_steps as f64
}

fn check(plan: &Plan, expected: &Plan) {
    assert_eq!(plan.actions, expected.actions);
    assert_eq!(plan.value.to_bits(), expected.value.to_bits());
}

fn bench_plan(
    group: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>,
    factor: &str,
    value: usize,
    i: Instance,
) {
    let config = planner_config(i.hypotheses, i.robot_actions);
    let (belief, state) = after_passive_observation(&config, planner_state(i.vehicles));
    let hypotheses = config.hypotheses();
    let spec = PlanSpec {
        horizon: i.horizon,
        hold: i.hold,
        solver: i.solver,
        ..common::reference_probe()
    };
    let input = PlanInput {
        config: &config,
        hypotheses: &hypotheses,
        belief: &belief,
        evidence_weight: 1.0,
        state: &state,
        spec: &spec,
    };
    let planner = Planner::new(PlannerConfig::from_limits(&Limits::default(), i.threads)).unwrap();
    let expected = planner.plan(&input).unwrap();
    let reference = Instance { threads: 2, ..i } == REFERENCE;
    if reference {
        // The plan docs/planner.md gives for the reference instance.
        assert_eq!(expected.actions, [2.0, 2.0, 0.125, 1.375, -0.5]);
    }
    record(format!(
        concat!(
            r#"{{"group":"{}","factor":"{}","value":{},"hypotheses":{},"robot_actions":{},"#,
            r#""horizon":{},"hold":{},"vehicles":{},"threads":{},"work":{:e},"nodes":{},"#,
            r#""search_rows":{},"exact_rows":{},"branch_steps":{},"counted":{:e}}}"#
        ),
        group_name(i.solver),
        factor,
        value,
        i.hypotheses,
        i.robot_actions,
        i.horizon,
        i.hold,
        i.vehicles,
        i.threads,
        planner.worst_case_work(&input),
        expected.nodes,
        expected.search_rows,
        expected.exact_rows,
        expected.branch_steps,
        counted(
            &expected,
            config.human.actions.len(),
            state.vehicles().len()
        ),
    ));
    group.bench_function(BenchmarkId::new(factor, value), |b| {
        b.iter(|| {
            let plan = planner.plan(black_box(&input)).unwrap();
            check(&plan, &expected);
            plan
        })
    });
}

fn group_name(solver: Solver) -> String {
    format!("scaling_{}", solver.name())
}

/// One factor at a time around `centre`, over `values` (which include the centre's).
fn sweep(c: &mut Criterion, centre: Instance) {
    let mut group = c.benchmark_group(group_name(centre.solver));
    // Plans take milliseconds to a second: the same iterations per sample, the fewest
    // samples criterion allows.
    group.sampling_mode(SamplingMode::Flat).sample_size(10);
    let dp = centre.solver == Solver::Dp;
    let with = |f: &dyn Fn(&mut Instance)| {
        let mut i = centre;
        f(&mut i);
        i
    };
    let horizons: &[usize] = if dp { &[2, 3, 5, 8] } else { &[2, 3, 4] };
    for &k in horizons {
        bench_plan(&mut group, "K", k, with(&|i| i.horizon = k));
    }
    let actions: &[u64] = if dp { &[5, 9, 17, 33] } else { &[3, 5, 9] };
    for &n in actions {
        bench_plan(
            &mut group,
            "U_R",
            n as usize,
            with(&|i| i.robot_actions = n),
        );
    }
    if dp {
        for hold in [5, 10, 20, 40] {
            bench_plan(&mut group, "hold", hold, with(&|i| i.hold = hold));
        }
        for phi in [10, 30, 100, 300] {
            bench_plan(
                &mut group,
                "Phi",
                phi as usize,
                with(&|i| i.hypotheses = phi),
            );
        }
        for v in [2, 5, 16, 48] {
            bench_plan(&mut group, "vehicles", v, with(&|i| i.vehicles = v));
        }
        for t in [1, 2] {
            bench_plan(&mut group, "threads", t, with(&|i| i.threads = t));
        }
    }
    group.finish();
}

fn planner_scaling(c: &mut Criterion) {
    sweep(c, REFERENCE);
    sweep(
        c,
        Instance {
            solver: Solver::Exhaustive,
            robot_actions: 5,
            horizon: 3,
            ..REFERENCE
        },
    );
}

/// `benches/belief.rs`'s grids: 30 desired velocities, times `time_gaps` values of
/// 0.5…3 s when more than one.
fn belief_config(model: wire::HumanModelName, time_gaps: u64) -> Arc<SessionConfig> {
    let v_min = if model == wire::HumanModelName::Idm {
        1.0
    } else {
        0.0
    };
    let mut parameters = vec![common::desired_velocities(v_min, 30)];
    if time_gaps > 1 {
        parameters.push(common::time_gaps(0.5, 3.0, time_gaps));
    }
    common::session_config(
        parameters,
        wire::HumanModels::One(model),
        Default::default(),
    )
}

fn belief_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("belief_scaling");
    let o = common::belief_observation(1);
    for (name, model) in [
        ("features", wire::HumanModelName::Features),
        ("idm", wire::HumanModelName::Idm),
    ] {
        for time_gaps in [1, 3, 10, 30] {
            let cfg = belief_config(model, time_gaps);
            let hypotheses = cfg.hypotheses();
            let n = hypotheses.len();
            let exps = n * cfg.human.actions.len();
            let mut log_lik = Vec::with_capacity(n);
            let mut expected = cfg.prior.clone();
            common::likelihoods_and_update(&cfg, &hypotheses, &o, &mut log_lik, &mut expected);
            record(format!(
                r#"{{"group":"belief_scaling","model":"{name}","phi":{n},"exps":{exps}}}"#
            ));
            group.throughput(Throughput::Elements(exps as u64));
            group.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter_batched_ref(
                    || cfg.prior.clone(),
                    |belief: &mut Belief| {
                        common::likelihoods_and_update(&cfg, &hypotheses, &o, &mut log_lik, belief);
                        assert_eq!(belief.probs(), expected.probs());
                    },
                    BatchSize::SmallInput,
                )
            });
        }
    }
    group.finish();
}

/// Values per `exp_throughput` iteration: input and output (64 KiB) stay in the L2
/// cache, so the loop measures the arithmetic, not memory.
const EXP_ARRAY: usize = 4096;

/// `out[i] = exp_taylor_3e16(xs[i])`, at the vector width it is run at.
struct ExpArray<'a> {
    xs: &'a [f64],
    out: &'a mut [f64],
}

impl VectorKernel for ExpArray<'_> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        for (o, &x) in self.out.iter_mut().zip(self.xs) {
            *o = exp_taylor_3e16(x);
        }
    }
}

fn exp_throughput(c: &mut Criterion) {
    // Spread over [−50, 0] (a golden-ratio sequence): the exponents of likelihood terms.
    let xs: Vec<f64> = (0..EXP_ARRAY)
        .map(|i| -50.0 * ((i as f64 * 0.618_033_988_749_895) % 1.0))
        .collect();
    let expected: Vec<f64> = xs.iter().map(|&x| exp_taylor_3e16(x)).collect();
    let mut out = vec![0.0; EXP_ARRAY];
    let mut group = c.benchmark_group("exp_throughput");
    group.throughput(Throughput::Elements(EXP_ARRAY as u64));
    record(format!(
        r#"{{"group":"exp_throughput","exps":{EXP_ARRAY},"widest":"{:?}"}}"#,
        VectorWidth::widest()
    ));
    group.bench_function("scalar", |b| {
        b.iter(|| {
            // `black_box` on each value keeps the compiler from vectorising the loop.
            for (o, &x) in out.iter_mut().zip(&xs) {
                *o = exp_taylor_3e16(black_box(x));
            }
        });
        assert_eq!(out, expected);
    });
    for width in VectorWidth::available() {
        group.bench_function(format!("{width:?}"), |b| {
            b.iter(|| {
                width.run(ExpArray {
                    xs: black_box(&xs),
                    out: &mut out,
                })
            });
            assert_eq!(out, expected);
        });
    }
    group.finish();
}

criterion_group!(benches, exp_throughput, belief_scaling, planner_scaling);
criterion_main!(benches);
