//! Worked examples of docs/model.md §1–4 computed by independent code
//! (`tests/data/belief.json`, and `tests/data/models.json` for beliefs over several
//! model families): every belief, estimate, model posterior, entropy and `jsd_step`
//! must match to 1e-9.

use std::sync::Arc;

use coax::model::{Belief, Session};
use coax::wire::{Observation, SessionConfig};
use coax::Limits;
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
    /// `models.json` only.
    #[serde(default)]
    models: std::collections::BTreeMap<String, f64>,
    #[serde(default)]
    map_model: Option<String>,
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
    assert_eq!(vectors.sessions.len(), 5);
    check(&vectors);
}

#[test]
fn beliefs_over_several_models_match_the_independent_vectors() {
    let vectors: BeliefVectors = load("models.json");
    assert_eq!(vectors.sessions.len(), 2);
    check(&vectors);
}

/// Applies every session's observations in order and compares each answer, through
/// the server's own estimate (`map`, `mean`, `models`, `map_model`).
fn check(vectors: &BeliefVectors) {
    let limits = Limits::default();
    for (si, vs) in vectors.sessions.iter().enumerate() {
        // These vectors follow the paper's recursion (docs/model.md §4.1), which a
        // session asks for with `independent` evidence; the default tempers it (§4.6).
        let mut wire_config = vs.config.clone();
        wire_config.belief.evidence = coax::wire::EvidenceCounting::Independent;
        let config = wire_config
            .validate(&limits)
            .expect("vector config is valid");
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
            let estimate = coax::wire::Estimate::of(&session);
            let want = &step.expected.estimate;
            for name in &names {
                assert_close(
                    &format!("{ctx} map {name}"),
                    estimate.map[*name],
                    want.map[*name],
                );
                assert_close(
                    &format!("{ctx} mean {name}"),
                    estimate.mean[*name],
                    want.mean[*name],
                );
            }
            if let Some(map_model) = &want.map_model {
                let got = serde_json::to_value(estimate.map_model).unwrap();
                assert_eq!(got, serde_json::json!(map_model), "{ctx} map_model");
                assert_eq!(estimate.models.len(), want.models.len(), "{ctx} models");
                for (model, &mass) in &want.models {
                    assert_close(
                        &format!("{ctx} models.{model}"),
                        estimate.models[model],
                        mass,
                    );
                }
            }
        }
    }
}
