//! Properties of `docs/model.md` §3–4 that must hold for every input within the limits,
//! checked on random inputs with `proptest`:
//! - JSD is symmetric, zero on equal beliefs and at most ln 2;
//! - a belief stays a probability vector (finite, ≥ 0, summing to 1 within 1e-12)
//!   under any finite observation within the limits and any mixing ε ∈ [0, 1);
//! - an observation that every hypothesis explains equally (all log-likelihoods
//!   equal) leaves the belief as it was, apart from the mixing:
//!   `b' = (1 − ε)·b + ε/|Φ|` per entry, within 1e-12 relative for |log p| ≤ 100 and
//!   within 1e-12 + 1e-15·|log p| relative in general (the rounding of `ln b + log p`);
//! - with ε > 0 no hypothesis ever drops below ε/|Φ| (exactly, not approximately);
//! - the many-hypothesis fast path (`HumanModel::log_likelihoods_into`) equals the
//!   definition (`HumanModel::log_likelihood`, one hypothesis at a time with libm's
//!   `exp`) within 1e-12 relative to the larger of the result and the utilities
//!   β·|r| it is computed from (the scale of their rounding), on lists of hypotheses
//!   and on joint grids, and the beliefs they update to agree as closely as those
//!   log-likelihoods allow.

use std::sync::Arc;

use coax::model::{
    jsd, Axis, Belief, FeatureWeights, Grid, HumanModel, HumanParams, HypothesisSpace, IdmParams,
    LikelihoodScratch, ModelFamily, Observation, Param, ResponseContext, Role, Session,
    SessionConfig, SpeedBand, State, Vehicle,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// `|got − want| ≤ 1e-12·max(1, |want|, scale)`: a log-likelihood computed from
/// utilities of up to `scale` nats, whose rounding it carries.
fn close_log_at(got: f64, want: f64, scale: f64) -> bool {
    (got - want).abs() <= 1e-12 * want.abs().max(scale).max(1.0)
}

/// `|got − want| ≤ 1e-12·max(got, want) + 1e-300` (probabilities; the absolute part
/// only matters for entries at the edge of underflow).
fn close_prob(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-12 * got.abs().max(want.abs()) + 1e-300
}

fn is_probability_vector(b: &[f64]) -> bool {
    let sum: f64 = b.iter().sum();
    b.iter().all(|p| p.is_finite() && *p >= 0.0) && (sum - 1.0).abs() <= 1e-12
}

/// Non-negative weights with a positive sum, some of them zero.
fn weights(n: std::ops::RangeInclusive<usize>) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(prop_oneof![1 => Just(0.0), 4 => 1e-6..1.0f64], n)
        .prop_filter("positive sum", |w| w.iter().sum::<f64>() > 0.0)
}

fn belief(n: std::ops::RangeInclusive<usize>) -> impl Strategy<Value = Belief> {
    weights(n).prop_map(|w| Belief::from_weights(&w).unwrap())
}

fn equal_beliefs() -> impl Strategy<Value = (Belief, Belief)> {
    (1usize..40).prop_flat_map(|n| (belief(n..=n), belief(n..=n)))
}

fn vehicle(role: Role) -> impl Strategy<Value = Vehicle> {
    (0i64..2, -200.0..200.0f64, 0.0..40.0f64, 0.0..10.0f64).prop_map(move |(lane, x, v, length)| {
        Vehicle {
            role,
            lane,
            x,
            v,
            length,
        }
    })
}

/// A robot, a human and up to four background vehicles, anywhere (overlaps included).
fn state() -> impl Strategy<Value = State> {
    (
        vehicle(Role::Robot),
        vehicle(Role::Human),
        prop::collection::vec(vehicle(Role::Background), 0..5),
    )
        .prop_map(|(r, h, bg)| {
            let mut vehicles = vec![h, r];
            vehicles.extend(bg);
            State::new(vehicles).unwrap()
        })
}

fn feature_weights() -> impl Strategy<Value = FeatureWeights> {
    (
        0.0..5.0f64,
        0.0..5.0f64,
        0.0..5.0f64,
        0.0..5.0f64,
        0.0..5.0f64,
    )
        .prop_map(
            |(speed, accel, headway, safety, following)| FeatureWeights {
                speed,
                accel,
                headway,
                safety,
                following,
            },
        )
}

fn family() -> impl Strategy<Value = ModelFamily> {
    prop_oneof![Just(ModelFamily::Features), Just(ModelFamily::Idm)]
}

/// One family or both, either way round (`docs/model.md` §3.5).
fn families() -> impl Strategy<Value = Vec<ModelFamily>> {
    prop_oneof![
        Just(vec![ModelFamily::Features]),
        Just(vec![ModelFamily::Idm]),
        Just(ModelFamily::ALL.to_vec()),
        Just(vec![ModelFamily::Idm, ModelFamily::Features]),
    ]
}

/// Human parameters valid for both families (`docs/model.md` §3: v0, a_max, b > 0), of
/// either.
fn params() -> impl Strategy<Value = HumanParams> {
    (
        family(),
        (0.1..40.0f64, 0.0..300.0f64, 0.0..10.0f64, 0.0..4.0f64),
        (0.1..5.0f64, 0.1..5.0f64, 1.0..8.0f64, 0.0..15.0f64),
    )
        .prop_map(
            |(
                family,
                (desired_velocity, desired_headway, min_gap, time_gap),
                (a_max, b, delta, b_max),
            )| {
                HumanParams {
                    family,
                    desired_velocity,
                    desired_headway,
                    min_gap,
                    time_gap,
                    a_max,
                    b,
                    delta,
                    b_max,
                    rationality: 1.0,
                }
            },
        )
}

fn model() -> impl Strategy<Value = HumanModel> {
    (
        (families(), feature_weights()),
        params(),
        0.05..10.0f64,
        -10.0..0.0f64,
        0.0..10.0f64,
        1usize..=101,
    )
        .prop_map(
            |((families, weights), params, rationality, min, width, count)| HumanModel {
                params: HumanParams {
                    family: families[0],
                    rationality,
                    ..params
                },
                families,
                weights,
                actions: Grid::new(min, min + width, count).unwrap(),
            },
        )
}

/// A session config with one or two estimated parameters and any mixing ε ∈ [0, 1).
fn session_config() -> impl Strategy<Value = Arc<SessionConfig>> {
    (
        model(),
        (1usize..=12, 1usize..=12, any::<bool>()),
        (0.01..1.0f64, prop_oneof![Just(0.0), 0.0..0.999f64]),
        weights(1..=144),
    )
        .prop_map(|(human, (n1, n2, joint), (dt, mixing), prior)| {
            let mut axes = vec![Axis {
                param: Param::DesiredVelocity,
                grid: Grid::new(0.5, 36.0, n1).unwrap(),
            }];
            if joint {
                axes.push(Axis {
                    param: Param::TimeGap,
                    grid: Grid::new(0.5, 3.0, n2).unwrap(),
                });
            }
            let space = HypothesisSpace::new(axes, human.families.clone());
            // Reuse the random weights as a prior, cycled to |Φ|, kept positive somewhere.
            let mut w: Vec<f64> = prior.iter().cycle().take(space.len()).copied().collect();
            w[0] += 1e-3;
            Arc::new(SessionConfig {
                dt,
                space,
                human,
                robot_actions: Grid::new(-3.0, 2.0, 9).unwrap(),
                robot_speed: SpeedBand::default(),
                background: IdmParams::default(),
                prior: Belief::from_weights(&w).unwrap(),
                mixing,
                evidence: coax::model::EvidenceCounting::Independent,
                level: 0.9,
                fit: coax::model::FitSettings::DEFAULT,
            })
        })
}

/// A robot or human acceleration within the default limit |a| ≤ 100 m/s².
fn action() -> impl Strategy<Value = f64> {
    -100.0..100.0f64
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn jsd_is_symmetric_non_negative_and_at_most_ln_2((a, b) in equal_beliefs()) {
        let ab = jsd(a.probs(), b.probs());
        let ba = jsd(b.probs(), a.probs());
        prop_assert!(ab.is_finite());
        prop_assert!((ab - ba).abs() <= 1e-15, "{ab} vs {ba}");
        prop_assert!(ab >= -1e-15, "{ab}");
        prop_assert!(ab <= std::f64::consts::LN_2 + 1e-12, "{ab}");
    }

    #[test]
    fn jsd_of_a_belief_with_itself_is_zero(b in belief(1..=60)) {
        prop_assert_eq!(jsd(b.probs(), b.probs()), 0.0);
    }

    #[test]
    fn a_belief_stays_a_probability_vector_under_any_observations(
        config in session_config(),
        observations in prop::collection::vec((state(), action(), action()), 1..6),
    ) {
        let mut session = Session::new(Arc::clone(&config));
        for (step, (state, robot_action, human_action)) in observations.into_iter().enumerate() {
            let o = Observation { step: step as u64 + 1, state, robot_action, human_action };
            let outcome = session.observe(&[o]).expect("a finite observation is possible");
            let b = session.belief().probs();
            prop_assert!(is_probability_vector(b), "{b:?}");
            let d = outcome.jsd_step;
            let range = -1e-15..=std::f64::consts::LN_2 + 1e-12;
            prop_assert!(range.contains(&d), "jsd_step {d}");
        }
    }

    #[test]
    fn equal_likelihoods_leave_the_belief_unchanged_but_for_mixing(
        b in belief(1..=200),
        log_lik in -100.0..100.0f64,
        mixing in prop_oneof![Just(0.0), 0.0..0.999f64],
    ) {
        let mut updated = b.clone();
        updated.update(&vec![log_lik; b.len()], mixing).unwrap();
        let floor = mixing / b.len() as f64;
        for (&got, &before) in updated.probs().iter().zip(b.probs()) {
            let want = (1.0 - mixing) * before + floor;
            prop_assert!(close_prob(got, want), "{got} vs {want}");
        }
    }

    #[test]
    fn an_observation_identical_hypotheses_explain_equally_changes_nothing_but_mixing(
        config in session_config(),
        (state, robot_action, human_action) in (state(), action(), action()),
    ) {
        // Every hypothesis sets `desired_velocity` to the same value: Φ is |Φ| copies
        // of one human, so every hypothesis gives the observation the same likelihood.
        let n = config.space.len();
        let mut same = (*config).clone();
        same.space = HypothesisSpace::new(
            vec![Axis {
                param: Param::DesiredVelocity,
                grid: Grid::new(21.0, 21.0, n).unwrap(),
            }],
            vec![same.human.families[0]],
        );
        let same = Arc::new(same);
        let mut log_lik = Vec::new();
        same.log_likelihoods(&same.hypotheses(), &state, robot_action, human_action, &mut log_lik);
        prop_assert!(log_lik.iter().all(|l| l.to_bits() == log_lik[0].to_bits()));
        let mut session = Session::new(Arc::clone(&same));
        let o = Observation { step: 1, state, robot_action, human_action };
        session.observe(&[o]).unwrap();
        // The update adds log p to ln b before subtracting the largest sum, so its
        // rounding grows with |log p|: 1e-12 relative, plus 1e-15 per nat of |log p|
        // (here up to ~1e5 nats: β ≤ 10, |u| ≤ 100 m/s²).
        let tolerance = 1e-12 + 1e-15 * log_lik[0].abs();
        let floor = same.mixing / n as f64;
        for (&got, &before) in session.belief().probs().iter().zip(same.prior.probs()) {
            let want = (1.0 - same.mixing) * before + floor;
            prop_assert!(
                (got - want).abs() <= tolerance * want,
                "{got} vs {want}, log p = {}", log_lik[0]
            );
        }
    }

    #[test]
    fn with_mixing_no_hypothesis_drops_below_its_floor(
        b in belief(1..=100),
        mixing in 1e-6..0.999f64,
        updates in prop::collection::vec(
            prop::collection::vec(prop_oneof![4 => -1e4..0.0f64, 1 => Just(f64::NEG_INFINITY)], 100),
            1..20,
        ),
    ) {
        let mut b = b;
        let n = b.len();
        let floor = mixing / n as f64;
        for mut log_lik in updates {
            log_lik.resize(n, -1.0);
            // Never impossible: the most likely hypothesis keeps a finite likelihood.
            let best = b.map_index();
            log_lik[best] = log_lik[best].max(-1e4);
            b.update(&log_lik, mixing).unwrap();
            prop_assert!(b.probs().iter().all(|&p| p >= floor), "{:?} floor {floor}", b.probs());
            prop_assert!(is_probability_vector(b.probs()));
        }
    }

    #[test]
    fn the_fast_likelihoods_equal_the_definition(
        model in model(),
        pairs in prop::collection::vec((params(), 0.0..4.0f64), 1..20),
        (state, robot_action, human_action) in (state(), action(), action()),
        dt in 0.01..1.0f64,
    ) {
        // Neighbours that share `desired_velocity`, as in a joint grid, exercise the
        // fast path's reuse of the IDM free-road term.
        let hypotheses: Vec<HumanParams> = pairs
            .iter()
            .flat_map(|&(p, time_gap)| [p, HumanParams { time_gap, ..p }])
            .collect();
        fast_likelihoods_equal_the_definition(&model, &hypotheses, &state, robot_action, human_action, dt)?;
    }

    #[test]
    fn the_fast_likelihoods_equal_the_definition_on_joint_grids(
        model in model(),
        base in params(),
        (n1, n2, leader, speed_first) in (1usize..=12, 1usize..=12, 0usize..3, any::<bool>()),
        (state, robot_action, human_action) in (state(), action(), action()),
        dt in 0.01..1.0f64,
    ) {
        // V × a leader parameter, either way round: the grids whose `features`
        // utilities the fast path factors into a speed row times a leader row.
        let speed = Axis { param: Param::DesiredVelocity, grid: Grid::new(0.5, 36.0, n1).unwrap() };
        let (param, min, max) = [
            (Param::TimeGap, 0.0, 4.0),
            (Param::MinGap, 0.0, 10.0),
            (Param::DesiredHeadway, 0.0, 300.0),
        ][leader];
        let other = Axis { param, grid: Grid::new(min, max, n2).unwrap() };
        let axes = if speed_first { vec![speed, other] } else { vec![other, speed] };
        let hypotheses = HypothesisSpace::new(axes, model.families.clone()).all_params(&base);
        fast_likelihoods_equal_the_definition(&model, &hypotheses, &state, robot_action, human_action, dt)?;
    }

    #[test]
    fn session_likelihoods_reuse_their_scratch_without_changing_a_bit(
        config in session_config(),
        observations in prop::collection::vec((state(), action(), action()), 2..4),
    ) {
        let hypotheses = config.hypotheses();
        let mut scratch = LikelihoodScratch::default();
        for (state, robot_action, human_action) in observations {
            let (mut reused, mut fresh) = (Vec::new(), Vec::new());
            config.log_likelihoods_with(&hypotheses, &state, robot_action, human_action, &mut scratch, &mut reused);
            config.log_likelihoods(&hypotheses, &state, robot_action, human_action, &mut fresh);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&reused), bits(&fresh));
        }
    }
}

/// `HumanModel::log_likelihoods_into` against `HumanModel::log_likelihood` of every
/// hypothesis, and the beliefs they update a uniform prior to.
fn fast_likelihoods_equal_the_definition(
    model: &HumanModel,
    hypotheses: &[HumanParams],
    state: &State,
    robot_action: f64,
    human_action: f64,
    dt: f64,
) -> Result<(), TestCaseError> {
    let ctx = ResponseContext::new(state, robot_action, &IdmParams::default(), dt);
    let mut fast = Vec::new();
    model.log_likelihoods_into(
        &ctx,
        hypotheses,
        human_action,
        &mut LikelihoodScratch::default(),
        &mut fast,
    );
    let mut scratch = vec![0.0; model.actions.len()];
    let slow: Vec<f64> = hypotheses
        .iter()
        .map(|p| model.log_likelihood(&ctx, p, human_action, &mut scratch))
        .collect();
    prop_assert_eq!(fast.len(), slow.len());
    for (i, ((&f, &s), p)) in fast.iter().zip(&slow).zip(hypotheses).enumerate() {
        // log p is a difference of β·r(u) and a log-sum-exp of β·r(ũ_k): summed in
        // another order, the utilities round differently at their own scale.
        model.rewards_on_grid(&ctx, p, &mut scratch);
        let scale = scratch
            .iter()
            .chain(std::iter::once(&model.reward(&ctx, p, human_action)))
            .fold(0.0f64, |m, r| m.max((model.params.rationality * r).abs()));
        prop_assert!(
            close_log_at(f, s, scale),
            "hypothesis {i}: fast {f} vs definition {s}, utilities up to {scale:e} nats ({:e})",
            (f - s).abs() / scale.max(1.0)
        );
    }

    // Log-likelihoods off by at most δ move a posterior by at most e^{2δ} − 1 ≈ 2δ
    // relative (its own term and the normaliser).
    let delta = fast
        .iter()
        .zip(&slow)
        .fold(0.0f64, |m, (f, s)| m.max((f - s).abs()));
    let prior = Belief::uniform(hypotheses.len());
    let (mut b_fast, mut b_slow) = (prior.clone(), prior);
    b_fast.update(&fast, 0.0).unwrap();
    b_slow.update(&slow, 0.0).unwrap();
    for (&f, &s) in b_fast.probs().iter().zip(b_slow.probs()) {
        let close = (f - s).abs() <= (1e-12 + 2.5 * delta) * f.abs().max(s.abs()) + 1e-300;
        prop_assert!(
            close,
            "belief: fast {f} vs definition {s}, log-likelihoods within {delta:e}"
        );
    }
    Ok(())
}
