//! The planner's reference instance (docs/planner.md): |Φ| = 30 (desired_velocity
//! 0…36), |U^H| = 25, |U^R| = 9, K = 5, hold = 10, dt = 0.1, scenario 1's following
//! state. Every iteration checks the answer against the one computed before timing.
//!
//! `models/…` set a belief over both families (`features` + `idm`, 30 speeds each,
//! 1…36 m/s) beside `features` alone on the same grid; `band/…` is the reference
//! instance with a speed band that is checked at every step and never binds.
//!
//! `probe_plan/two_families_x30…` are the pair of issue 25's speed criterion: both
//! families × 30 speeds, without and with 5 β values in the belief.
//!
//! The road state and the passive observation are `benches/common`'s.
//!
//! `cargo bench -j1 --bench planner -- --warm-up-time 1 --measurement-time 5`

use std::hint::black_box;
use std::sync::Arc;

mod common;

use coax::model::{Belief, SessionConfig, State};
use coax::planner::{
    EstimateKind, Feature, FeatureTerm, Plan, PlanInput, PlanMode, PlanSpec, Planner, PlannerConfig,
};
use coax::wire;
use coax::Limits;
use common::{after_passive_observation, planner_state};
use criterion::{criterion_group, criterion_main, Criterion};

fn config(joint: bool) -> Arc<SessionConfig> {
    config_of(joint, 0.0, wire::HumanModels::default())
}

fn config_of(joint: bool, v_min: f64, model: wire::HumanModels) -> Arc<SessionConfig> {
    let mut parameters = vec![common::desired_velocities(v_min, 30)];
    if joint {
        parameters.push(common::time_gaps(0.5, 3.4, 30));
    }
    common::session_config(parameters, model, Default::default())
}

fn probe() -> PlanSpec {
    common::reference_probe()
}

fn influence(estimate: EstimateKind) -> PlanSpec {
    PlanSpec {
        mode: PlanMode::Influence {
            objective: vec![
                FeatureTerm {
                    feature: Feature::RobotSpeed,
                    target: 17.0,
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
        ..probe()
    }
}

fn planner(threads: usize) -> Planner {
    Planner::new(PlannerConfig::from_limits(&Limits::default(), threads)).unwrap()
}

/// This process's user + system CPU time, in clock ticks (1/100 s on Linux), from
/// /proc/self/stat: under a loaded machine CPU time per plan is steadier than wall time.
fn cpu_ticks() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    Some(fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?)
}

fn check(plan: &Plan, expected: &Plan) {
    assert_eq!(plan.actions, expected.actions);
    assert_eq!(plan.value.to_bits(), expected.value.to_bits());
}

fn bench_case(
    c: &mut Criterion,
    name: &str,
    planner: &Planner,
    config: &SessionConfig,
    belief: &Belief,
    state: &State,
    spec: &PlanSpec,
) {
    let hypotheses = config.hypotheses();
    let input = PlanInput {
        config,
        hypotheses: &hypotheses,
        belief,
        evidence_weight: 1.0,
        state,
        spec,
    };
    let expected = planner.plan(&input).unwrap();
    eprintln!(
        "{name}: actions {:?} value {:.6} info_gain {:?} nodes {} search {} µs of {} µs, rows search {} exact {}",
        expected.actions,
        expected.value,
        expected.info_gain,
        expected.nodes,
        expected.search_micros,
        expected.micros,
        expected.search_rows,
        expected.exact_rows
    );
    let probs = belief.probs();
    let mut by_beta: Vec<(f64, f64)> = Vec::new();
    for (p, h) in probs.iter().zip(&hypotheses) {
        match by_beta.iter_mut().find(|(b, _)| *b == h.rationality) {
            Some((_, mass)) => *mass += p,
            None => by_beta.push((h.rationality, *p)),
        }
    }
    eprintln!(
        "{name}: belief support {} of {} (b > 1e-6: {}), mass per β {by_beta:.3?}",
        probs.iter().filter(|&&p| p > 0.0).count(),
        probs.len(),
        probs.iter().filter(|&&p| p > 1e-6).count(),
    );
    let runs = (2_000_000 / expected.micros.max(1)).clamp(2, 50);
    let started = (cpu_ticks(), std::time::Instant::now());
    for _ in 0..runs {
        check(&planner.plan(&input).unwrap(), &expected);
    }
    if let (Some(t0), Some(t1)) = (started.0, cpu_ticks()) {
        eprintln!(
            "{name}: CPU {:.1} ms per plan, wall {:.1} ms per plan (mean of {runs})",
            (t1 - t0) as f64 * 10.0 / runs as f64,
            started.1.elapsed().as_secs_f64() * 1e3 / runs as f64
        );
    }
    c.bench_function(name, |b| {
        b.iter(|| {
            let plan = planner.plan(black_box(&input)).unwrap();
            check(&plan, &expected);
            plan
        })
    });
}

fn reference(c: &mut Criterion) {
    let config = config(false);
    let (belief, state) = after_passive_observation(&config, planner_state());
    let uniform = config.prior.clone();
    let start = planner_state();
    let two = planner(2);
    let one = planner(1);
    bench_case(
        c,
        "probe_after_passive/2_threads",
        &two,
        &config,
        &belief,
        &state,
        &probe(),
    );
    bench_case(
        c,
        "probe_after_passive/1_thread",
        &one,
        &config,
        &belief,
        &state,
        &probe(),
    );
    bench_case(
        c,
        "probe_uniform_prior/2_threads",
        &two,
        &config,
        &uniform,
        &start,
        &probe(),
    );
    bench_case(
        c,
        "probe_uniform_prior/1_thread",
        &one,
        &config,
        &uniform,
        &start,
        &probe(),
    );
    // `map` rolls out one hypothesis; `belief` and `robust` every one carrying the
    // belief's mass (docs/model.md §5.5), here after 5 s of watching.
    influence_cases(
        c,
        "",
        &two,
        &config,
        &belief,
        &state,
        &[
            ("influence", EstimateKind::Map),
            ("influence_belief", EstimateKind::Belief),
            ("influence_robust", EstimateKind::Robust),
        ],
    );
    // The widest belief: from the uniform prior F holds every one of the 30.
    bench_case(
        c,
        "influence_belief_uniform_prior/2_threads",
        &two,
        &config,
        &uniform,
        &start,
        &influence(EstimateKind::Belief),
    );
}

fn models(c: &mut Criterion) {
    let (features, idm) = (wire::HumanModelName::Features, wire::HumanModelName::Idm);
    let two = planner(2);
    for (name, model) in [
        ("features", wire::HumanModels::One(features)),
        (
            "features+idm",
            wire::HumanModels::Several(vec![features, idm]),
        ),
    ] {
        let config = config_of(false, 1.0, model);
        let (belief, state) = after_passive_observation(&config, planner_state());
        let uniform = config.prior.clone();
        let start = planner_state();
        bench_case(
            c,
            &format!("models/{name}/probe_after_passive/2_threads"),
            &two,
            &config,
            &belief,
            &state,
            &probe(),
        );
        bench_case(
            c,
            &format!("models/{name}/probe_uniform_prior/2_threads"),
            &two,
            &config,
            &uniform,
            &start,
            &probe(),
        );
    }
}

fn band(c: &mut Criterion) {
    let config = config(false);
    let (belief, state) = after_passive_observation(&config, planner_state());
    let two = planner(2);
    let wide = PlanSpec {
        robot_speed: Some(coax::model::SpeedBand {
            min: 1.0,
            max: 60.0,
        }),
        ..probe()
    };
    let hypotheses = config.hypotheses();
    let input = |spec| PlanInput {
        config: &config,
        hypotheses: &hypotheses,
        belief: &belief,
        evidence_weight: 1.0,
        state: &state,
        spec,
    };
    let free = probe();
    check(
        &two.plan(&input(&wide)).unwrap(),
        &two.plan(&input(&free)).unwrap(),
    );
    for (name, spec) in [("none", &free), ("wide", &wide)] {
        bench_case(
            c,
            &format!("band/{name}/probe_after_passive/2_threads"),
            &two,
            &config,
            &belief,
            &state,
            spec,
        );
    }
}

/// Issue 25's speed criterion: the probe plan over both families × 30 speeds, without
/// and with β estimated on 5 values (|Φ| 60 and 300), after the same passive
/// observation, with the same request; the only difference is β in the belief. The
/// same pair from the uniform prior, where β has not been learned yet.
fn beta(c: &mut Criterion) {
    let two = planner(2);
    for (name, beta) in [
        ("two_families_x30", false),
        ("two_families_x30_x5_beta", true),
    ] {
        let config = common::two_families_config(beta);
        let (belief, state) = after_passive_observation(&config, planner_state());
        bench_case(
            c,
            &format!("probe_plan/{name}/after_passive/2_threads"),
            &two,
            &config,
            &belief,
            &state,
            &probe(),
        );
        // From the uniform prior β stays uncertain: every hypothesis carries mass.
        bench_case(
            c,
            &format!("probe_plan/{name}/uniform_prior/2_threads"),
            &two,
            &config,
            &config.prior,
            &planner_state(),
            &probe(),
        );
    }
}

/// Issue 28's |Φ| 1 500 plan: both families × 30 speeds × 5 time gaps 1…2 s × the 5 β
/// of [`common::rationality_grid`], after the same passive observation. (The issue's
/// 5 × a_max cannot be asked for with both families: a session refuses `a_max`, not a
/// field of `features`; β is the other axis both families estimate.)
fn nuisance(c: &mut Criterion) {
    let config = common::session_config(
        vec![
            common::desired_velocities(1.0, 30),
            common::time_gaps(1.0, 2.0, 5),
            common::rationality_grid(),
        ],
        wire::HumanModels::Several(common::TWO_FAMILIES.to_vec()),
        Default::default(),
    );
    let (belief, state) = after_passive_observation(&config, planner_state());
    bench_case(
        c,
        "probe_plan/two_families_x30_x5_time_gap_x5_beta/after_passive/2_threads",
        &planner(2),
        &config,
        &belief,
        &state,
        &probe(),
    );
}

/// Influence over the belief with F at its cap: from the uniform prior over both
/// families × 30 speeds × 5 β (|Φ| 300), every hypothesis carries mass, so `belief`
/// follows only the 64 of most mass (`planner/followed.rs`'s `MAX_BELIEF_HYPOTHESES`);
/// `map` beside it.
fn influence_at_cap(c: &mut Criterion) {
    let config = common::two_families_config(true);
    influence_cases(
        c,
        "/two_families_x30_x5_beta/uniform_prior",
        &planner(2),
        &config,
        &config.prior,
        &planner_state(),
        &[
            ("influence", EstimateKind::Map),
            ("influence_belief", EstimateKind::Belief),
        ],
    );
}

/// One influence case per (name, estimate), named `{name}{case}/2_threads`.
fn influence_cases(
    c: &mut Criterion,
    case: &str,
    planner: &Planner,
    config: &SessionConfig,
    belief: &Belief,
    state: &State,
    estimates: &[(&str, EstimateKind)],
) {
    for &(name, estimate) in estimates {
        bench_case(
            c,
            &format!("{name}{case}/2_threads"),
            planner,
            config,
            belief,
            state,
            &influence(estimate),
        );
    }
}

fn joint(c: &mut Criterion) {
    let config = config(true);
    let (belief, state) = after_passive_observation(&config, planner_state());
    let two = planner(2);
    bench_case(
        c,
        "joint_30x30_probe_after_passive/2_threads",
        &two,
        &config,
        &belief,
        &state,
        &probe(),
    );
}

criterion_group!(benches, reference);
criterion_group! {
    name = additions;
    config = Criterion::default().sample_size(20);
    targets = models, band, beta, nuisance, influence_at_cap
}
criterion_group! {
    name = slow;
    config = Criterion::default().sample_size(10);
    targets = joint
}
criterion_main!(benches, additions, slow);
