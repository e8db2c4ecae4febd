//! SPEC §1–4 worked examples computed by independent code (`tests/data/belief.json`,
//! a copy of `shared/vectors/`): every belief, estimate, entropy and `jsd_step` must
//! match to 1e-9.

use std::sync::Arc;

use coax::limits::Limits;
use coax::model::{Belief, Session};
use coax::wire::{Observation, SessionConfig};
use serde::Deserialize;

const TOLERANCE: f64 = 1e-9;

#[derive(Deserialize)]
struct BeliefVectors {
    sessions: Vec<VectorSession>,
}

#[derive(Deserialize)]
struct VectorSession {
    config: SessionConfig,
    steps: Vec<VectorStep>,
}

#[derive(Deserialize)]
struct VectorStep {
    observation: Observation,
    expected: Expected,
}

#[derive(Deserialize)]
struct Expected {
    belief: Vec<f64>,
    estimate: ExpectedEstimate,
    entropy: f64,
    jsd_step: f64,
}

#[derive(Deserialize)]
struct ExpectedEstimate {
    map: std::collections::BTreeMap<String, f64>,
    mean: std::collections::BTreeMap<String, f64>,
}

fn load<T: for<'de> Deserialize<'de>>(name: &str) -> T {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn assert_close(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= TOLERANCE,
        "{what}: got {got:.17}, want {want:.17} (diff {:e})",
        got - want
    );
}

#[test]
fn beliefs_match_the_independent_vectors_after_every_observation() {
    let vectors: BeliefVectors = load("belief.json");
    let limits = Limits::default();
    assert_eq!(vectors.sessions.len(), 5);
    for (si, vs) in vectors.sessions.iter().enumerate() {
        let config = vs.config.validate(&limits).expect("vector config is valid");
        let names: Vec<&str> = config.space.axes().iter().map(|a| a.param.name()).collect();
        let mut session = Session::new(Arc::clone(&config));
        for (k, step) in vs.steps.iter().enumerate() {
            let o = step
                .observation
                .validate("", &limits)
                .expect("valid observation");
            let outcome = session.observe(&[o]).expect("applies");
            let ctx = format!("session {si} step {k}");
            let b: &Belief = session.belief();
            assert_eq!(b.len(), step.expected.belief.len(), "{ctx}");
            for (i, (&got, &want)) in b.probs().iter().zip(&step.expected.belief).enumerate() {
                assert_close(&format!("{ctx} belief[{i}]"), got, want);
            }
            assert_close(
                &format!("{ctx} entropy"),
                b.entropy(),
                step.expected.entropy,
            );
            assert_close(
                &format!("{ctx} jsd_step"),
                outcome.jsd_step,
                step.expected.jsd_step,
            );
            let map = b.map_estimate(&config.space);
            let mean = b.mean_estimate(&config.space);
            for (a, name) in names.iter().enumerate() {
                assert_close(
                    &format!("{ctx} map {name}"),
                    map[a],
                    step.expected.estimate.map[*name],
                );
                assert_close(
                    &format!("{ctx} mean {name}"),
                    mean[a],
                    step.expected.estimate.mean[*name],
                );
            }
        }
    }
}
