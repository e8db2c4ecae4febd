//! Belief-update benchmarks (`docs/model.md` §3–4), with the speed targets of
//! `docs/benchmarks.md`.
//!
//! One belief update is |Φ| likelihoods over |U^H| = 25 human actions followed by
//! `Belief::update`. Four cases: the `features` and `idm` human models, each with
//! |Φ| = 30 (`desired_velocity`) and |Φ| = 900 (30 × 30, `desired_velocity` ×
//! `time_gap`). Targets: ≤ 3 µs for |Φ| = 30 and ≤ 80 µs for |Φ| = 900. A fifth,
//! `features+idm`, is a belief over both families (docs/model.md §3, several
//! models): |Φ| = 60 and 1 800, to be set beside the two single-family updates.
//! `two_families_x30` and `two_families_x30_x5_beta` are issue 25's speed criterion:
//! both families × 30 speeds (|Φ| 60, the same session as `features+idm/phi=60`),
//! and the same with 5 β values 0.1…10 in the belief (|Φ| 300).
//!
//! The state is scenario 1's following state: the robot 100 m ahead of the human,
//! both at 20 m/s in lane 0, three background vehicles in lane 1.
//!
//! Each case is measured twice:
//! - `likelihoods+update`: `SessionConfig::log_likelihoods` then `Belief::update`,
//!   from the prior every iteration;
//! - `observe`: the whole `Session::observe` of one observation (step rule,
//!   fingerprint, likelihoods, update, `jsd_step`), on a fresh copy of the session.
//!
//! Every iteration checks its answer against one computed before timing starts, so a
//! fast wrong path fails the bench instead of winning it.

use std::hint::black_box;
use std::sync::Arc;

mod common;

use coax::model::{Belief, Session, SessionConfig};
use coax::wire;
use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BatchSize, BenchmarkGroup, BenchmarkId, Criterion,
};

fn bench_belief_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("belief_update");
    let (features, idm) = (wire::HumanModelName::Features, wire::HumanModelName::Idm);
    for (name, models) in [
        ("features", &[features][..]),
        ("idm", &[idm][..]),
        ("features+idm", &[features, idm][..]),
    ] {
        for joint in [false, true] {
            let cfg = common::belief_config(models, joint);
            let id = format!("{name}/phi={}", cfg.space.len());
            bench_case(&mut group, &id, &cfg);
        }
    }
    // Issue 25's speed criterion: both families × 30 speeds, without and with 5 β.
    for (name, beta) in [
        ("two_families_x30", false),
        ("two_families_x30_x5_beta", true),
    ] {
        let cfg = common::two_families_config(beta);
        let id = format!("{name}/phi={}", cfg.space.len());
        bench_case(&mut group, &id, &cfg);
    }
    group.finish();
}

/// `likelihoods+update/{id}` and `observe/{id}` of `cfg`'s session.
fn bench_case(group: &mut BenchmarkGroup<'_, WallTime>, id: &str, cfg: &Arc<SessionConfig>) {
    let n = cfg.space.len();
    let hypotheses = cfg.hypotheses();
    let o = common::belief_observation(1);

    // The answer, computed once outside the timed loops.
    let mut expected = cfg.prior.clone();
    let mut log_lik = Vec::with_capacity(n);
    common::likelihoods_and_update(cfg, &hypotheses, &o, &mut log_lik, &mut expected);
    let mut fresh = Session::new(Arc::clone(cfg));
    let expected_jsd = fresh.observe(std::slice::from_ref(&o)).unwrap().jsd_step;
    assert_eq!(fresh.belief(), &expected);

    group.bench_function(BenchmarkId::new("likelihoods+update", id), |b| {
        b.iter_batched_ref(
            || cfg.prior.clone(),
            |belief: &mut Belief| {
                common::likelihoods_and_update(cfg, &hypotheses, &o, &mut log_lik, belief);
                assert_eq!(belief.probs(), expected.probs());
            },
            BatchSize::SmallInput,
        )
    });

    let session = Session::new(Arc::clone(cfg));
    group.bench_function(BenchmarkId::new("observe", id), |b| {
        b.iter_batched_ref(
            || session.clone(),
            |s: &mut Session| {
                let outcome = s.observe(black_box(std::slice::from_ref(&o))).unwrap();
                assert_eq!(outcome.applied, 1);
                assert_eq!(outcome.jsd_step, expected_jsd);
                assert_eq!(s.belief().probs(), expected.probs());
            },
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench_belief_update);
criterion_main!(benches);
