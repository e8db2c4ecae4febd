//! What one study run measured (one object of `study.json`'s `runs`), and the flat
//! metrics the summary is computed from.
//!
//! - **Estimates** at 5, 10, 20, 30, 50 s and at the decision: MAP and posterior mean,
//!   the absolute error of MAP and mean against the truth, the entropy (nats) and
//!   the model posterior.
//! - **Honesty**, at the same times, for every estimated parameter the human has a
//!   true value of (`interval.rs`, the grid as cells): the credible interval at the
//!   session's level, its width, whether it covers the truth, and the marginal's CDF
//!   at the truth (the PIT: uniform on [0, 1] if the belief is calibrated); beside
//!   them the server's own intervals and its model-fit test (`estimate.intervals`,
//!   `estimate.fit`) where the server sends them: a fit alarm is `fit.flagged`.
//! - **Decision**: when, whether it influences, and whether that was right. Scenario
//!   1: right iff it influences exactly the humans whose true v0 ≥ 23 m/s. Scenario
//!   2: right iff the gap it opens, s0 + T₀.₉·20 + 15 m, is at least the human's true
//!   desired headway s0 + T·20 m/s (the gap it merges into).
//! - **Outcome**. Scenario 1: whether the human changed lanes, its speed gain — its
//!   mean speed over the run's last 20 s minus its speed at the decision, m/s — and
//!   the paper's percentage gain. Scenario 2: the target gap beside the gap opened
//!   (the robot's gap to its leader just before the human merged) and the human's
//!   required headway. Both: Σ|a|·dt per vehicle class over the run and after the
//!   decision (m/s), and the robot's Σ|a|·dt until the decision (its effort while
//!   gathering).
//! - **Regret against `oracle`** (same human): scenario 1, the oracle's final mean
//!   human speed minus this run's (m/s: how much speed the human lost to the
//!   decision); scenario 2, this run's total Σ|a|·dt (robot + human + background
//!   mean) minus the oracle's (m/s: what the interaction cost beyond the ceiling).
//! - **Decision rule** (`point` or `belief`, `coax_robot::DecisionRule`) and, in
//!   scenario 1, the robot's cost: its speed loss, the cruise speed minus its mean
//!   speed from the decision to the end (m/s, the currency of the `belief` rule's
//!   stakes); its regret against the oracle is this run's loss minus the oracle's.
//! - **Where the gathering left the robot**: its rear's lead over the human's front at
//!   the decision, m.
//! - **Manoeuvre** (scenario 2): the robot's Σ|a|·dt from the decision to the
//!   human's merge (to the end without one), the time from the decision to the
//!   merge, and the least gap and time-to-collision of the watched pairs (below)
//!   from the merge to [`MERGE_WINDOW_S`] after it.
//! - **Safety**: collision; over every step, the smallest bumper-to-bumper gap and
//!   time-to-collision `gap / (v_follower − v_leader)` (closing pairs only) between
//!   consecutive vehicles of a lane where one of them is the robot or the human; the
//!   robot's least and greatest speed, over the run and until the decision.

use std::collections::BTreeMap;

use serde::Serialize;

use coax_client::wire;

use crate::coax_robot::{BeliefSample, DecisionRule, Manoeuvre};
use crate::metrics::{mean_speed_over_last, TimeSeries};
use crate::paper::{ControlTotals, Experiment, RunEntry, RunRecord};
use crate::scenario::{HUMAN_ID, ROBOT_ID};
use crate::vehicle::VehicleClass;

use super::interval::covers;
use super::policy::{band, Policy};
use super::population::Human;
use super::session::model_posterior;
use super::{Arm, Scenario, StudyPlan};

/// The merge's safety window: from the human's merge to this long after it, s.
pub const MERGE_WINDOW_S: f64 = 5.0;

/// Least and greatest of a quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MinMax {
    pub min: f64,
    pub max: f64,
}

/// The belief read at one time (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AtTime {
    /// s.
    pub t: f64,
    pub map: BTreeMap<String, f64>,
    pub mean: BTreeMap<String, f64>,
    /// Every estimated parameter's credible interval at the session's level.
    pub interval: BTreeMap<String, [f64; 2]>,
    /// Its width, in the parameter's unit.
    pub width: BTreeMap<String, f64>,
    /// Whether it holds the truth (parameters with a truth).
    pub covers: BTreeMap<String, bool>,
    /// The marginal CDF at the truth (parameters with a truth).
    pub pit: BTreeMap<String, f64>,
    /// |MAP − truth|.
    pub abs_error: BTreeMap<String, f64>,
    /// |mean − truth|.
    pub abs_error_mean: BTreeMap<String, f64>,
    /// Whether the scenario's parameter's interval holds its truth.
    pub covers_truth: bool,
    /// The server's own intervals (`estimate.intervals`), where it sends them.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub server_interval: BTreeMap<String, [f64; 2]>,
    /// The server's model-fit test (`estimate.fit`), where it sends one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<Fit>,
    /// The weight η the server gives an observation now (`estimate.evidence.weight`:
    /// 1 when independent), where it sends one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evidence_weight: Option<f64>,
    /// nats.
    pub entropy: f64,
    pub models: BTreeMap<String, f64>,
}

/// The server's model-fit test at one time (`estimate.fit`, WIRE25).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// Absent while the window holds fewer than the test needs.
    pub p_value: Option<f64>,
    /// p below the session's alarm threshold.
    pub flagged: bool,
    /// Observations in the window.
    pub observations: u64,
    /// Observed human actions outside the action grid's cells so far.
    pub out_of_grid: u64,
}

/// The server's intervals, fit test and evidence weight in `estimate`, read from its
/// JSON so that a server without them (before WIRE25) gives none.
fn server_honesty(
    estimate: &wire::Estimate,
) -> (BTreeMap<String, [f64; 2]>, Option<Fit>, Option<f64>) {
    let json = serde_json::to_value(estimate).unwrap_or_default();
    let intervals = json
        .get("intervals")
        .and_then(|v| v.as_object())
        .map(|m| {
            m.iter()
                .filter_map(|(name, i)| {
                    Some((
                        name.clone(),
                        [i.get("lower")?.as_f64()?, i.get("upper")?.as_f64()?],
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    let fit = json.get("fit").filter(|f| f.is_object()).map(|f| Fit {
        p_value: f.get("p_value").and_then(|p| p.as_f64()),
        flagged: f.get("flagged").and_then(|b| b.as_bool()).unwrap_or(false),
        observations: f.get("observations").and_then(|n| n.as_u64()).unwrap_or(0),
        out_of_grid: f.get("out_of_grid").and_then(|n| n.as_u64()).unwrap_or(0),
    });
    let weight = json.pointer("/evidence/weight").and_then(|w| w.as_f64());
    (intervals, fit, weight)
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecisionOut {
    /// s.
    pub time: f64,
    pub influence: bool,
    pub correct: bool,
    /// The value it decided from: the MAP (scenario 1), the 90th percentile
    /// (scenario 2), or the truth (oracle).
    pub value: f64,
    /// Scenario 2: the gap it opens, m.
    pub gap_target_m: Option<f64>,
    /// The robot's rear ahead of the human's front at the decision, m.
    pub robot_lead_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    pub merged: bool,
    pub merge_time_s: Option<f64>,
    /// Scenario 1: the human's mean speed over the last 20 s minus its speed at the
    /// decision, m/s.
    pub human_speed_gain: Option<f64>,
    /// Scenario 1: the paper's velocity gain, % (against the speed before the
    /// influence began, or at the decision without one).
    pub velocity_gain_pct: Option<f64>,
    /// The human's mean speed over the run's last 20 s, m/s.
    pub human_final_speed: Option<f64>,
    /// Scenario 2: the human's true desired headway s0 + T·20 m/s, m.
    pub gap_required_m: Option<f64>,
    /// Scenario 2: the gap the robot aimed for, m.
    pub gap_target_m: Option<f64>,
    /// Scenario 2: the robot's gap to its leader just before the human merged, m.
    pub gap_opened_m: Option<f64>,
    /// Σ|a|·dt over the run, m/s (background: mean per vehicle).
    pub control: ControlTotals,
    pub control_after_decision: Option<ControlTotals>,
    /// The robot's Σ|a|·dt until the decision, m/s.
    pub robot_effort_gathering: f64,
    /// Scenario 1: the cruise speed minus the robot's mean speed after the
    /// decision, m/s.
    pub robot_cost: Option<f64>,
    /// Scenario 2: the robot's Σ|a|·dt from the decision to the merge, m/s.
    pub robot_effort_manoeuvre: Option<f64>,
    /// Scenario 2: from the decision to the human's merge, s.
    pub time_to_merge_s: Option<f64>,
    /// Scenario 2: the watched pairs' least gap (m) and time-to-collision (s) in
    /// the merge's window ([`MERGE_WINDOW_S`]).
    pub merge_min_gap_m: Option<f64>,
    pub merge_min_ttc_s: Option<f64>,
}

/// One run (human × policy), as written to `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunResult {
    pub seed: u64,
    pub human: usize,
    pub policy: Policy,
    pub rule: DecisionRule,
    /// The run's column in the report ([`super::StudyConfig::label`]).
    pub arm: String,
    /// The estimated parameter's true value.
    pub truth: f64,
    pub collision: bool,
    /// What collided, when and where (the world's description), if anything did.
    pub collision_detail: Option<String>,
    pub robot_speed: MinMax,
    /// Until the decision (the whole run if none).
    pub robot_speed_gathering: MinMax,
    /// Whether the gathering speeds stayed in the scenario's band.
    pub in_band: bool,
    pub decision: Option<DecisionOut>,
    /// Keyed "5", "10", "20", "30", "50" and "decision".
    pub at: BTreeMap<String, AtTime>,
    pub outcome: Outcome,
    pub regret: Option<f64>,
    /// Scenario 1: the robot's cost minus the oracle's, m/s.
    pub regret_robot_cost: Option<f64>,
    pub min_gap_m: Option<f64>,
    pub min_ttc_s: Option<f64>,
    /// Whether some answer up to the decision flagged the model's fit (the study asks
    /// "did the interval hold the truth, or did Coax say its model does not fit?").
    pub fit_alarm_by_decision: Option<bool>,
    pub errors: Vec<String>,
}

/// The key of a time in `at`: "5", "10", …
pub fn time_key(t: f64) -> String {
    format!("{}", t.round() as i64)
}

fn at_time(
    plan: &StudyPlan,
    human: &Human,
    hypotheses: &[wire::Hypothesis],
    s: &BeliefSample,
    models: BTreeMap<String, f64>,
) -> AtTime {
    let name = plan.config.scenario.parameter().to_string();
    let truth = human.truth(&name).unwrap_or(f64::NAN);
    let one = |v: f64| BTreeMap::from([(name.clone(), v)]);
    let (server_interval, fit, evidence_weight) = server_honesty(&s.estimate);
    let mut a = AtTime {
        t: s.t,
        map: s.estimate.map.clone(),
        mean: s.estimate.mean.clone(),
        interval: BTreeMap::new(),
        width: BTreeMap::new(),
        covers: BTreeMap::new(),
        pit: BTreeMap::new(),
        abs_error: one((s.map - truth).abs()),
        abs_error_mean: one((s.mean - truth).abs()),
        covers_truth: false,
        server_interval,
        fit,
        evidence_weight,
        entropy: s.entropy,
        models,
    };
    for e in &plan.estimated {
        let marginal = e.cells.marginal(&s.joint, hypotheses, &e.name);
        let interval = e.cells.interval(&marginal, plan.level);
        a.interval.insert(e.name.clone(), interval);
        a.width.insert(e.name.clone(), interval[1] - interval[0]);
        if let Some(x) = human.truth(&e.name) {
            a.covers.insert(e.name.clone(), covers(interval, x));
            a.pit.insert(e.name.clone(), e.cells.cdf(&marginal, x));
        }
    }
    a.covers_truth = a.covers.get(&name).copied().unwrap_or(false);
    a
}

/// The smallest gap and time-to-collision of the robot's and the human's pairs
/// (module docs).
fn safety(series: &TimeSeries, lengths: &[f64]) -> (Option<f64>, Option<f64>) {
    safety_between(series, lengths, f64::NEG_INFINITY, f64::INFINITY)
}

/// The robot's Σ|a|·dt over the steps ending in (`from`, `to`], m/s.
pub fn robot_effort(series: &TimeSeries, from: f64, to: f64) -> f64 {
    let k = series.first_of(VehicleClass::Robot).unwrap_or(0);
    series
        .samples
        .windows(2)
        .filter(|w| w[1].t > from + 1e-9 && w[1].t <= to + 1e-9)
        .map(|w| w[1].a[k].abs() * (w[1].t - w[0].t))
        .sum()
}

/// `cruise` minus the robot's mean speed over the samples from `from` on, m/s.
pub fn robot_speed_loss(series: &TimeSeries, cruise: f64, from: f64) -> Option<f64> {
    let k = series.first_of(VehicleClass::Robot)?;
    let v: Vec<f64> = series
        .samples
        .iter()
        .filter(|s| s.t >= from - 1e-9)
        .map(|s| s.v[k])
        .collect();
    (!v.is_empty()).then(|| cruise - v.iter().sum::<f64>() / v.len() as f64)
}

/// [`safety`] over the samples with `from` ≤ t ≤ `to`.
pub fn safety_between(
    series: &TimeSeries,
    lengths: &[f64],
    from: f64,
    to: f64,
) -> (Option<f64>, Option<f64>) {
    let watched: Vec<bool> = series
        .tracks
        .iter()
        .map(|t| t.id == ROBOT_ID || t.id == HUMAN_ID)
        .collect();
    let (mut min_gap, mut min_ttc): (Option<f64>, Option<f64>) = (None, None);
    let mut order: Vec<usize> = (0..series.tracks.len()).collect();
    for s in series
        .samples
        .iter()
        .filter(|s| s.t >= from - 1e-9 && s.t <= to + 1e-9)
    {
        order.sort_by(|&a, &b| s.lane[a].cmp(&s.lane[b]).then(s.x[a].total_cmp(&s.x[b])));
        for w in order.windows(2) {
            let (f, l) = (w[0], w[1]);
            if s.lane[f] != s.lane[l] || !(watched[f] || watched[l]) {
                continue;
            }
            let gap = s.x[l] - lengths[l] - s.x[f];
            min_gap = Some(min_gap.map_or(gap, |m: f64| m.min(gap)));
            let closing = s.v[f] - s.v[l];
            if closing > 1e-9 {
                let ttc = gap.max(0.0) / closing;
                min_ttc = Some(min_ttc.map_or(ttc, |m: f64| m.min(ttc)));
            }
        }
    }
    (min_gap, min_ttc)
}

fn speed_range(series: &TimeSeries, until: f64) -> MinMax {
    let k = series.first_of(VehicleClass::Robot).unwrap_or(0);
    let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series.samples.iter().filter(|s| s.t <= until + 1e-9) {
        min = min.min(s.v[k]);
        max = max.max(s.v[k]);
    }
    MinMax { min, max }
}

/// Measures one run (module docs); `samples` are the beliefs at [`super::TIMES`]
/// over Φ = `hypotheses`, `lengths` the vehicles' lengths in the series' track
/// order. Regret is filled in later ([`set_regret`]).
#[allow(clippy::too_many_arguments)] // each is one part of the run measured
pub fn measure(
    plan: &StudyPlan,
    experiment: &Experiment,
    human: &Human,
    arm: Arm,
    label: &str,
    record: &RunRecord,
    samples: &[BeliefSample],
    hypotheses: &[wire::Hypothesis],
    lengths: &[f64],
) -> RunResult {
    let scenario = plan.config.scenario;
    let truth = experiment.truth();
    let series = &record.run.series;
    let entry = RunEntry::new(experiment, scenario.name(), record);
    let models = &plan.config.models;
    let mut at = BTreeMap::new();
    for s in samples {
        let m = model_posterior(models, &s.estimate);
        at.insert(time_key(s.t), at_time(plan, human, hypotheses, s, m));
    }
    let cruise = experiment.robot.cruise_speed;
    let required = experiment.world.human.idm.min_gap + human.time_gap * cruise;
    let decision = record.decision.as_ref().map(|d| {
        let correct = match experiment.robot.manoeuvre {
            Manoeuvre::Block { cutoff, .. } => d.manoeuvre == (truth >= cutoff),
            Manoeuvre::OpenGap { .. } => d.gap_target_m.is_some_and(|g| g >= required - 1e-9),
        };
        DecisionOut {
            time: d.t,
            influence: d.manoeuvre,
            correct,
            value: d.bound,
            gap_target_m: d.gap_target_m,
            robot_lead_m: d.robot_lead_m,
        }
    });
    if let Some(d) = &record.decision {
        let m = model_posterior(models, &d.estimate);
        let s = BeliefSample {
            t: d.t,
            belief: d.belief.clone(),
            joint: d.joint.clone(),
            map: d.map,
            mean: d.mean,
            entropy: d.entropy,
            models: d.estimate.models.clone(),
            estimate: d.estimate.clone(),
        };
        at.insert(
            "decision".to_string(),
            at_time(plan, human, hypotheses, &s, m),
        );
    }
    let human_track = series.track_of(HUMAN_ID);
    let final_speed = human_track.and_then(|k| mean_speed_over_last(series, k, 20.0));
    let decision_t = record.decision.as_ref().map(|d| d.t);
    let speed_at_decision = match (human_track, decision_t) {
        (Some(k), Some(t)) => series
            .samples
            .iter()
            .find(|s| s.t >= t - 1e-9)
            .map(|s| s.v[k]),
        _ => None,
    };
    let until = decision_t.unwrap_or(f64::INFINITY);
    let robot_effort_gathering = robot_effort(series, f64::NEG_INFINITY, until);
    let velocity = scenario == Scenario::Velocity;
    let end = series.samples.last().map_or(0.0, |s| s.t);
    let merge = entry.merge_time_s;
    let (merge_min_gap_m, merge_min_ttc_s) = match merge.filter(|_| !velocity) {
        Some(m) => safety_between(series, lengths, m, m + MERGE_WINDOW_S),
        None => (None, None),
    };
    let outcome = Outcome {
        merged: entry.merged,
        merge_time_s: entry.merge_time_s,
        human_speed_gain: velocity
            .then(|| Some(final_speed? - speed_at_decision?))
            .flatten(),
        velocity_gain_pct: entry.velocity_gain_pct,
        human_final_speed: final_speed,
        gap_required_m: (!velocity).then_some(required),
        gap_target_m: decision.as_ref().and_then(|d| d.gap_target_m),
        gap_opened_m: entry.gap_opened_m,
        control: entry.cumulative_control,
        control_after_decision: entry.cumulative_control_manoeuvre,
        robot_effort_gathering,
        robot_cost: decision_t
            .filter(|_| velocity)
            .and_then(|t| robot_speed_loss(series, cruise, t)),
        robot_effort_manoeuvre: decision_t
            .filter(|_| !velocity)
            .map(|t| robot_effort(series, t, merge.unwrap_or(end))),
        time_to_merge_s: decision_t
            .filter(|_| !velocity)
            .and_then(|t| Some(merge? - t)),
        merge_min_gap_m,
        merge_min_ttc_s,
    };
    let (min_gap_m, min_ttc_s) = safety(series, lengths);
    let gathering = speed_range(series, until);
    let b = band(scenario);
    RunResult {
        seed: human.seed,
        human: human.index,
        policy: arm.policy,
        rule: arm.rule,
        arm: label.to_string(),
        truth,
        collision: entry.collisions > 0,
        collision_detail: record.run.collision().map(|c| c.to_string()),
        robot_speed: speed_range(series, f64::INFINITY),
        robot_speed_gathering: gathering,
        in_band: b.contains(gathering.min) && b.contains(gathering.max),
        decision,
        at,
        outcome,
        regret: None,
        regret_robot_cost: None,
        min_gap_m,
        min_ttc_s,
        fit_alarm_by_decision: decision_t
            .map(|t| record.first_fit_alarm_s.is_some_and(|a| a <= t + 1e-9)),
        errors: record.errors.clone(),
    }
}

fn total_control(r: &RunResult) -> f64 {
    let c = &r.outcome.control;
    c.robot + c.human + c.background
}

/// Fills every run's regret against the oracle run of the same human (module docs);
/// none without an oracle.
pub fn set_regret(scenario: Scenario, runs: &mut [RunResult]) {
    let oracle: BTreeMap<usize, RunResult> = runs
        .iter()
        .filter(|r| r.policy == Policy::Oracle)
        .map(|r| (r.human, r.clone()))
        .collect();
    for r in runs.iter_mut() {
        let Some(o) = oracle.get(&r.human) else {
            continue;
        };
        r.regret = match scenario {
            Scenario::Velocity => o
                .outcome
                .human_final_speed
                .zip(r.outcome.human_final_speed)
                .map(|(o, x)| o - x),
            Scenario::Headway => Some(total_control(r) - total_control(o)),
        };
        r.regret_robot_cost = o
            .outcome
            .robot_cost
            .zip(r.outcome.robot_cost)
            .map(|(o, x)| x - o);
    }
}

/// Whether a metric is a proportion (Wilson) or a mean (t).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Proportion,
    Mean,
}

/// The metrics the summary reports, in the order the tables show them:
/// (name, kind, value; NaN where the run has none).
pub fn metrics(scenario: Scenario, r: &RunResult) -> Vec<(String, Kind, f64)> {
    use Kind::{Mean, Proportion};
    let b = |x: bool| if x { 1.0 } else { 0.0 };
    let o = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let d = r.decision.as_ref();
    let mut m: Vec<(String, Kind, f64)> = vec![
        (
            "decision_correct".into(),
            Proportion,
            o(d.map(|d| b(d.correct))),
        ),
        (
            "influenced".into(),
            Proportion,
            o(d.map(|d| b(d.influence))),
        ),
        ("decision_time_s".into(), Mean, o(d.map(|d| d.time))),
        (
            "robot_lead_at_decision_m".into(),
            Mean,
            o(d.and_then(|d| d.robot_lead_m)),
        ),
        ("regret".into(), Mean, o(r.regret)),
        (
            "fit_alarm_by_decision".into(),
            Proportion,
            o(r.fit_alarm_by_decision.map(b)),
        ),
        (
            "covered_or_flagged_at_decision".into(),
            Proportion,
            o(r.fit_alarm_by_decision
                .zip(r.at.get("decision"))
                .map(|(alarm, a)| b(alarm || a.covers_truth))),
        ),
    ];
    let mut keys: Vec<String> = super::TIMES.iter().map(|&t| time_key(t)).collect();
    keys.push("decision".into());
    for key in &keys {
        let a = r.at.get(key);
        let first = |m: Option<&BTreeMap<String, f64>>| m.and_then(|m| m.values().next().copied());
        m.push((
            format!("abs_error_map_at_{key}"),
            Mean,
            o(first(a.map(|a| &a.abs_error))),
        ));
        m.push((
            format!("abs_error_mean_at_{key}"),
            Mean,
            o(first(a.map(|a| &a.abs_error_mean))),
        ));
        m.push((format!("entropy_at_{key}"), Mean, o(a.map(|a| a.entropy))));
        m.push((
            format!("covers_truth_at_{key}"),
            Proportion,
            o(a.map(|a| b(a.covers_truth))),
        ));
        m.push((
            format!("interval_width_at_{key}"),
            Mean,
            o(a.and_then(|a| a.width.get(scenario.parameter()).copied())),
        ));
        m.push((
            format!("fit_flagged_at_{key}"),
            Proportion,
            o(a.and_then(|a| a.fit.as_ref()).map(|f| b(f.flagged))),
        ));
        m.push((
            format!("fit_p_value_at_{key}"),
            Mean,
            o(a.and_then(|a| a.fit.as_ref()).and_then(|f| f.p_value)),
        ));
        m.push((
            format!("evidence_weight_at_{key}"),
            Mean,
            o(a.and_then(|a| a.evidence_weight)),
        ));
        m.push((
            format!("pit_at_{key}"),
            Mean,
            o(a.and_then(|a| a.pit.get(scenario.parameter()).copied())),
        ));
        if let Some(a) = a {
            for (model, mass) in &a.models {
                m.push((format!("model_{model}_at_{key}"), Mean, *mass));
            }
        }
    }
    // The nuisance parameters' honesty at the decision.
    if let Some(a) = r.at.get("decision") {
        for (name, &covered) in a.covers.iter().filter(|(n, _)| *n != scenario.parameter()) {
            m.push((
                format!("covers_truth_{name}_at_decision"),
                Proportion,
                b(covered),
            ));
        }
        for (name, &w) in a.width.iter().filter(|(n, _)| *n != scenario.parameter()) {
            m.push((format!("interval_width_{name}_at_decision"), Mean, w));
        }
    }
    let out = &r.outcome;
    m.push(("merged".into(), Proportion, b(out.merged)));
    m.push(("merge_time_s".into(), Mean, o(out.merge_time_s)));
    match scenario {
        Scenario::Velocity => {
            m.push(("human_speed_gain".into(), Mean, o(out.human_speed_gain)));
            m.push(("velocity_gain_pct".into(), Mean, o(out.velocity_gain_pct)));
            m.push(("human_final_speed".into(), Mean, o(out.human_final_speed)));
            m.push(("robot_cost".into(), Mean, o(out.robot_cost)));
            m.push(("regret_robot_cost".into(), Mean, o(r.regret_robot_cost)));
        }
        Scenario::Headway => {
            m.push(("gap_target_m".into(), Mean, o(out.gap_target_m)));
            m.push(("gap_required_m".into(), Mean, o(out.gap_required_m)));
            m.push(("gap_opened_m".into(), Mean, o(out.gap_opened_m)));
            m.push((
                "robot_effort_manoeuvre".into(),
                Mean,
                o(out.robot_effort_manoeuvre),
            ));
            m.push(("time_to_merge_s".into(), Mean, o(out.time_to_merge_s)));
            m.push(("merge_min_gap_m".into(), Mean, o(out.merge_min_gap_m)));
            m.push(("merge_min_ttc_s".into(), Mean, o(out.merge_min_ttc_s)));
        }
    }
    let c = &out.control;
    m.push(("control_robot".into(), Mean, c.robot));
    m.push(("control_human".into(), Mean, c.human));
    m.push(("control_background".into(), Mean, c.background));
    m.push(("control_total".into(), Mean, total_control(r)));
    if let Some(c) = &out.control_after_decision {
        m.push(("control_after_decision_robot".into(), Mean, c.robot));
        m.push(("control_after_decision_human".into(), Mean, c.human));
        m.push((
            "control_after_decision_background".into(),
            Mean,
            c.background,
        ));
    }
    m.push((
        "robot_effort_gathering".into(),
        Mean,
        out.robot_effort_gathering,
    ));
    m.push(("collision".into(), Proportion, b(r.collision)));
    m.push(("min_gap_m".into(), Mean, o(r.min_gap_m)));
    m.push(("min_ttc_s".into(), Mean, o(r.min_ttc_s)));
    m.push(("robot_speed_min".into(), Mean, r.robot_speed.min));
    m.push(("robot_speed_max".into(), Mean, r.robot_speed.max));
    m.push((
        "robot_speed_gathering_min".into(),
        Mean,
        r.robot_speed_gathering.min,
    ));
    m.push((
        "robot_speed_gathering_max".into(),
        Mean,
        r.robot_speed_gathering.max,
    ));
    m.push(("in_band".into(), Proportion, b(r.in_band)));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{Sample, Track};

    /// A robot (track 0, lane 1) followed by a human (track 1, lane 1), both 5 m
    /// long, sampled every second.
    fn series(rows: &[(f64, [f64; 2], [f64; 2], f64)]) -> TimeSeries {
        TimeSeries {
            tracks: vec![
                Track {
                    id: ROBOT_ID,
                    class: VehicleClass::Robot,
                    label: "robot".into(),
                },
                Track {
                    id: HUMAN_ID,
                    class: VehicleClass::Human,
                    label: "human".into(),
                },
            ],
            samples: rows
                .iter()
                .map(|&(t, x, v, a)| Sample {
                    t,
                    notes: Default::default(),
                    x: x.to_vec(),
                    v: v.to_vec(),
                    a: vec![a, 0.0],
                    lane: vec![1, 1],
                })
                .collect(),
        }
    }

    #[test]
    fn the_manoeuvre_metrics_are_the_robots_effort_speed_loss_and_the_merges_least_gap_and_ttc() {
        // Robot at x 100, 118, 135, 150; human behind it at 80, 100, 119, 134.
        let s = series(&[
            (0.0, [100.0, 80.0], [20.0, 20.0], 0.0),
            (1.0, [118.0, 100.0], [18.0, 20.0], -2.0),
            (2.0, [135.0, 119.0], [17.0, 19.0], -1.0),
            (3.0, [150.0, 134.0], [15.0, 15.0], 2.0),
        ]);
        // Σ|a|·dt over (0, 3]: 2 + 1 + 2 = 5; over (1, 3]: 3.
        assert_eq!(robot_effort(&s, 0.0, 3.0), 5.0);
        assert_eq!(robot_effort(&s, 1.0, 3.0), 3.0);
        // Cruise 20 minus the mean of 18, 17, 15 (from t = 1): 20 − 50/3.
        let loss = robot_speed_loss(&s, 20.0, 1.0).unwrap();
        assert!((loss - (20.0 - 50.0 / 3.0)).abs() < 1e-12, "{loss}");
        // Gaps robot rear − human front: 15, 13, 11, 11; closing at 0, 2, 2, 0 m/s:
        // TTC 13/2 and 11/2. From t = 2: least gap 11, TTC 5.5.
        let lengths = [5.0, 5.0];
        assert_eq!(
            safety_between(&s, &lengths, 2.0, 7.0),
            (Some(11.0), Some(5.5))
        );
        assert_eq!(safety(&s, &lengths), (Some(11.0), Some(5.5)));
        assert_eq!(
            safety_between(&s, &lengths, 0.0, 1.0),
            (Some(13.0), Some(6.5))
        );
    }
}
