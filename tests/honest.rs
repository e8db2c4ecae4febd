//! Worked examples of docs/model.md §1.2 (log grids, cells), §4.4 (credible
//! intervals), §4.5 (the predictive residual and the fit test) and §4.6 (tempered
//! evidence), computed by independent numpy code (`tests/data/make_honest.py` →
//! `tests/data/honest.json`): every number must match to 1e-9 (p-values relatively).

use std::collections::BTreeMap;
use std::sync::Arc;

use coax::model::{interval, Evidence, FitSettings, Grid, Session};
use coax::wire::{Estimate, GridScale, Observation, SessionConfig};
use coax::Limits;
use serde::Deserialize;

const TOLERANCE: f64 = 1e-9;

#[derive(Deserialize)]
struct Vectors {
    intervals: Vec<IntervalCase>,
    fit: Vec<FitCase>,
    evidence: Vec<EvidenceCase>,
    sessions: Vec<SessionCase>,
}

#[derive(Deserialize)]
struct GridSpec {
    min: f64,
    max: f64,
    count: usize,
    scale: GridScale,
}

#[derive(Deserialize)]
struct IntervalCase {
    about: String,
    grid: GridSpec,
    marginal: Vec<f64>,
    level: f64,
    true_value: f64,
    expected: IntervalExpected,
}

#[derive(Deserialize)]
struct IntervalExpected {
    lower: f64,
    upper: f64,
    sd: f64,
    pit: f64,
}

#[derive(Deserialize)]
struct FitCase {
    about: String,
    residuals: Vec<f64>,
    expected: FitExpected,
}

#[derive(Deserialize)]
struct FitExpected {
    p_value: f64,
}

#[derive(Deserialize)]
struct EvidenceCase {
    about: String,
    residuals: Vec<f64>,
    expected: Vec<EvidenceExpected>,
}

#[derive(Deserialize)]
struct EvidenceExpected {
    correlation: f64,
    weight: f64,
}

#[derive(Deserialize)]
struct SessionCase {
    config: SessionConfig,
    steps: Vec<StepCase>,
}

#[derive(Deserialize)]
struct StepCase {
    observation: Observation,
    expected: StepExpected,
}

#[derive(Deserialize)]
struct StepExpected {
    belief: Vec<f64>,
    estimate: EstimateExpected,
    out_of_grid_warning: bool,
}

#[derive(Deserialize)]
struct EstimateExpected {
    map: BTreeMap<String, f64>,
    mean: BTreeMap<String, f64>,
    intervals: BTreeMap<String, IntervalBounds>,
    sd: BTreeMap<String, f64>,
    fit: FitSeen,
    evidence: EvidenceExpected,
}

#[derive(Deserialize)]
struct IntervalBounds {
    lower: f64,
    upper: f64,
}

#[derive(Deserialize)]
struct FitSeen {
    observations: u64,
    #[serde(default)]
    p_value: Option<f64>,
}

fn vectors() -> Vectors {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/honest.json");
    let text = std::fs::read_to_string(path).expect("tests/data/honest.json");
    serde_json::from_str(&text).expect("honest.json parses")
}

fn close(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= TOLERANCE * want.abs().max(1.0),
        "{what}: got {got:.17}, want {want:.17}"
    );
}

/// p-values span many decades: compared relatively.
fn close_p(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= 1e-9 * want.abs().max(1e-300),
        "{what}: got {got:e}, want {want:e}"
    );
}

fn grid(g: &GridSpec) -> Grid {
    match g.scale {
        GridScale::Linear => Grid::new(g.min, g.max, g.count).unwrap(),
        GridScale::Log => Grid::log_spaced(g.min, g.max, g.count).unwrap(),
    }
}

#[test]
fn credible_intervals_standard_deviations_and_pits_match_the_independent_vectors() {
    let v = vectors();
    assert!(v.intervals.len() >= 6);
    for c in &v.intervals {
        let g = grid(&c.grid);
        let i = interval::credible_interval(&g, &c.marginal, c.level);
        close(&format!("{}: lower", c.about), i.lower, c.expected.lower);
        close(&format!("{}: upper", c.about), i.upper, c.expected.upper);
        let sd = interval::standard_deviation(&g, &c.marginal);
        close(&format!("{}: sd", c.about), sd, c.expected.sd);
        let pit = interval::cdf_at(&g, &c.marginal, c.true_value);
        close(&format!("{}: pit", c.about), pit, c.expected.pit);
    }
}

#[test]
fn the_fit_test_p_values_match_the_independent_vectors() {
    let v = vectors();
    for c in &v.fit {
        let mut e = Evidence::default();
        for &z in &c.residuals {
            e.record(z, FitSettings::DEFAULT.window);
        }
        let fit = e.fit(&FitSettings::DEFAULT);
        close_p(
            &c.about,
            fit.p_value.expect("a p-value"),
            c.expected.p_value,
        );
    }
}

#[test]
fn the_evidence_weight_after_each_residual_matches_the_independent_vectors() {
    let v = vectors();
    for c in &v.evidence {
        let mut e = Evidence::default();
        for (t, (&z, want)) in c.residuals.iter().zip(&c.expected).enumerate() {
            e.record(z, 50);
            close(
                &format!("{} #{t}: ρ̂", c.about),
                e.correlation(),
                want.correlation,
            );
            let w = e.weight(coax::model::EvidenceCounting::Tempered);
            close(&format!("{} #{t}: η", c.about), w, want.weight);
        }
    }
}

/// Whole sessions through the model session and the wire estimate: the tempered
/// update, β in the belief on a log grid, the predictive residuals and the fit test.
#[test]
fn sessions_with_tempered_evidence_and_rationality_match_the_independent_vectors() {
    let limits = Limits::default();
    let v = vectors();
    assert_eq!(v.sessions.len(), 3);
    for (si, case) in v.sessions.iter().enumerate() {
        let config = case.config.validate(&limits).expect("valid config");
        let mut session = Session::new(Arc::clone(&config));
        for (k, step) in case.steps.iter().enumerate() {
            let at = |what: &str| format!("session {si} step {k}: {what}");
            let o = step
                .observation
                .validate("", &limits)
                .expect("valid observation");
            let outcome = session.observe(std::slice::from_ref(&o)).expect("applies");
            assert_eq!(
                !outcome.out_of_grid.is_empty(),
                step.expected.out_of_grid_warning,
                "{}",
                at("out of grid")
            );
            for (i, (&got, &want)) in session
                .belief()
                .probs()
                .iter()
                .zip(&step.expected.belief)
                .enumerate()
            {
                close(&at(&format!("belief[{i}]")), got, want);
            }
            let estimate = Estimate::of(&session);
            let want = &step.expected.estimate;
            for (name, w) in &want.map {
                close(&at(&format!("map.{name}")), estimate.map[name], *w);
            }
            for (name, w) in &want.mean {
                close(&at(&format!("mean.{name}")), estimate.mean[name], *w);
            }
            for (name, w) in &want.intervals {
                let got = estimate.intervals[name];
                close(&at(&format!("intervals.{name}.lower")), got.lower, w.lower);
                close(&at(&format!("intervals.{name}.upper")), got.upper, w.upper);
            }
            for (name, w) in &want.sd {
                close(&at(&format!("sd.{name}")), estimate.sd[name], *w);
            }
            assert_eq!(
                estimate.fit.observations,
                want.fit.observations,
                "{}",
                at("fit n")
            );
            match (estimate.fit.p_value, want.fit.p_value) {
                (Some(got), Some(w)) => close_p(&at("fit.p_value"), got, w),
                (None, None) => {}
                (got, w) => panic!("{}: {got:?} vs {w:?}", at("fit.p_value")),
            }
            close(
                &at("ρ̂"),
                estimate.evidence.correlation,
                want.evidence.correlation,
            );
            close(&at("η"), estimate.evidence.weight, want.evidence.weight);
        }
    }
}
