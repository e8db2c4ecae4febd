//! The paper's two case studies against a Coax server: each experiment run with the
//! active and the passive robot, then summarised beside the paper's numbers.
//!
//! Experiments (the worlds are [`crate::scenario`]'s):
//! - `velocity`: scenario 1, the `features` model estimating `desired_velocity`
//!   (30 values 0…36 m/s); the robot blocks a fast human so it changes lanes.
//! - `headway`: scenario 2, well-posed variant: the `idm` model estimating
//!   `time_gap` (30 values 0.5…3.4 s, truth 1.5 s, i.e. s0 + T·v = 32 m at 20 m/s).
//! - `headway_paper`: scenario 2 as the paper states it: the `features` model
//!   estimating `desired_headway` (30 values 0…350 m) with a strong headway weight.
//! - `velocity_models`: scenario 1 with a belief over both families,
//!   `["features", "idm"]` (30 speeds each): the robot does not know which kind of
//!   driver the human is either, and the summary shows each family's posterior.
//! - `headway_equal_start`, `headway_paper_equal_start`: run with their parent
//!   (scenario-2) experiment, after its active and passive runs ([`EqualStart`]):
//!   each approach's manoeuvre again, from one common start, sized from the estimate
//!   that approach had at its own decision.
//!
//! Every session keeps its robot inside a speed band a highway robot may drive
//! (`robot.speed`: 15–33 m/s in scenario 1, 12–28 m/s in scenario 2), and every
//! run's summary reports the robot's lowest and highest speed.

use std::collections::BTreeMap;
use std::path::Path;

use coax_client::wire;
use serde::{Deserialize, Serialize};

use crate::coax_robot::{
    Approach, BeliefSample, Decision, DecisionRule, Manoeuvre, ModelReached, PassiveHold,
    RobotPlan, Schedule,
};
use crate::metrics::{class_series, human_outcome, mean_speed_over_last, speed_before};
use crate::run::Run;
use crate::scenario::{ScenarioConfig, HUMAN_ID};
use crate::vehicle::VehicleClass;

/// One experiment: the world, the session the robot opens, and the robot's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// The world ([`crate::scenario`]).
    pub world: ScenarioConfig,
    /// The session the robot creates on the server.
    pub session: wire::SessionConfig,
    pub robot: RobotPlan,
    /// Unit of the estimated parameter, for labels.
    pub unit: String,
    /// Run each approach's manoeuvre again from a common start (`null`: not).
    #[serde(default)]
    pub equal_start: Option<EqualStart>,
}

/// The equal-start variant of an experiment: after the
/// active and the passive run, each approach's manoeuvre is run again from one
/// common start, so that the effect of the estimate on the manoeuvre is measured
/// apart from where probing left the human.
///
/// Both equal-start runs gather exactly as the passive robot does (hold the cruise
/// speed; the session still observes), so up to `decide_at_s` they are the same run
/// and meet the same world; then each decides from the *value the approach's own run
/// decided from* ([`Decision::bound`]: for the gap the belief's quantile, for the
/// block the MAP), through [`Variant::decide_from`](crate::coax_robot::Variant), so
/// that its target is the one that approach computed at its own decision, and runs
/// the same manoeuvre. The runs are filed as `<experiment>_equal_start`, approach
/// `active` or `passive` meaning whose estimate sized the manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EqualStart {
    /// The common decision time, s. The paper job uses the schedule's
    /// `decide_min_s` (30 s), the earliest moment either approach may decide: a time
    /// fixed before either run, so the start depends on neither run's outcome (the
    /// passive run's own decision time would move with how fast its belief settled),
    /// and one by which the human behind the passive robot follows it almost
    /// steadily.
    pub decide_at_s: f64,
}

/// The suffix naming an experiment's equal-start runs (`headway_equal_start`).
pub const EQUAL_START_SUFFIX: &str = "_equal_start";

impl Experiment {
    /// The true value of the estimated parameter (its unit), for scoring only:
    /// derived from the simulated human, so that a `--set` on the world moves it too.
    /// `desired_headway` is the IDM human's s0 + T·v at the robot's cruise speed.
    pub fn truth(&self) -> f64 {
        truth_of(
            &self.session,
            &self.world.human.idm,
            self.robot.cruise_speed,
        )
    }
}

/// The value of the session's (first) estimated parameter for the IDM driver `idm`:
/// `desired_velocity` = v0, `time_gap` = T, `min_gap` = s0, `a_max`, `b`, and
/// `desired_headway` = s0 + T·v at speed `v` (m/s).
pub fn truth_of(session: &wire::SessionConfig, idm: &crate::idm::IdmParams, v: f64) -> f64 {
    use wire::ParameterName as P;
    match session.parameters.first().map(|p| p.name) {
        Some(P::DesiredVelocity) => idm.v0,
        Some(P::TimeGap) => idm.time_gap,
        Some(P::MinGap) => idm.min_gap,
        Some(P::AMax) => idm.a_max,
        Some(P::B) => idm.b,
        Some(P::DesiredHeadway) => idm.min_gap + idm.time_gap * v,
        // A simulated IDM driver has no Boltzmann rationality to be true to.
        Some(P::Rationality) | None => f64::NAN,
    }
}

/// The experiments, by name (`velocity`, `headway`, `headway_paper`,
/// `velocity_models`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperConfig {
    pub velocity: Experiment,
    pub headway: Experiment,
    pub headway_paper: Experiment,
    pub velocity_models: Experiment,
}

/// Scenario 1's robot band, m/s: a highway robot neither stops in front of the
/// human nor runs away from it while probing.
const SCENARIO1_SPEED: wire::SpeedBand = wire::SpeedBand {
    min: 15.0,
    max: Some(33.0),
};

/// Scenario 2's robot band, m/s: around its 20 m/s, with room to slow to the 15 m/s
/// of the gap manoeuvre.
const SCENARIO2_SPEED: wire::SpeedBand = wire::SpeedBand {
    min: 12.0,
    max: Some(28.0),
};

fn grid(name: wire::ParameterName, min: f64, max: f64, count: u64) -> Vec<wire::ParameterGrid> {
    vec![wire::ParameterGrid {
        name,
        min,
        max,
        count,
        scale: Default::default(),
    }]
}

fn schedule(decide_max_s: f64, passive_hold: PassiveHold) -> Schedule {
    Schedule {
        passive_s: 5.0,
        probe_s: 5.0,
        horizon: 5,
        hold: 10,
        decide_min_s: 30.0,
        decide_max_s,
        stable_s: 10.0,
        stable_mass: 0.5,
        passive_hold,
    }
}

/// Scenario 2's equal-start variant: decide at the schedule's earliest decision.
fn equal_start(schedule: &Schedule) -> Option<EqualStart> {
    Some(EqualStart {
        decide_at_s: schedule.decide_min_s,
    })
}

fn open_gap() -> Manoeuvre {
    Manoeuvre::OpenGap {
        target_lane: 1,
        quantile: 0.9,
        margin_m: 15.0,
        open_speed: 15.0,
        wait_s: 5.0,
        widen_m: 5.0,
    }
}

impl Default for PaperConfig {
    fn default() -> Self {
        // Long enough for the blocked human to change lanes and show its speed-up
        // over the last 20 s.
        let s1 = ScenarioConfig {
            duration: 150.0,
            ..ScenarioConfig::scenario1()
        };
        let s2 = ScenarioConfig::scenario2();
        let dt = s1.dt;
        let base_session = |parameters, human: wire::HumanConfig| wire::SessionConfig {
            dt,
            parameters,
            human,
            robot: wire::RobotConfig {
                speed: SCENARIO1_SPEED,
                ..wire::RobotConfig::default()
            },
            background: wire::BackgroundConfig::default(),
            // The paper's recursion, which the paper job reproduces; the server's
            // default tempers the evidence (docs/model.md §4.6).
            belief: wire::BeliefConfig {
                evidence: wire::EvidenceCounting::Independent,
                ..wire::BeliefConfig::default()
            },
        };
        // The `following` weight sets how far above its own speed a human that keeps
        // a gap is read to want to drive: 50 (the server's default is 100, tuned
        // for the probe objective alone) lets the passive robot's estimate sink
        // toward its own speed, and probing still pays.
        let velocity_human = wire::HumanConfig {
            weights: wire::FeatureWeights {
                following: 50.0,
                ..wire::FeatureWeights::default()
            },
            ..wire::HumanConfig::default()
        };
        let velocity = Experiment {
            session: base_session(
                grid(wire::ParameterName::DesiredVelocity, 0.0, 36.0, 30),
                velocity_human,
            ),
            robot: RobotPlan {
                schedule: schedule(50.0, PassiveHold::Current),
                manoeuvre: Manoeuvre::Block {
                    cutoff: 23.0,
                    block_speed: 17.0,
                    target_lane: 1,
                    alongside_m: 60.0,
                },
                cruise_speed: s1.robot.v,
                safety_weight: 1.0,
                decision: DecisionRule::Point,
                estimate: wire::EstimateKind::Map,
            },
            world: s1,
            unit: "m/s".into(),
            equal_start: None,
        };
        // The robot's model of the scenario-2 human: the paper's IDM values for the
        // fields it does not estimate (v0 = 20 m/s).
        let idm_human = wire::HumanConfig {
            model: wire::HumanModels::One(wire::HumanModelName::Idm),
            desired_velocity: s2.human.idm.v0,
            ..wire::HumanConfig::default()
        };
        // Scenario 2 probes "around 20 m/s": gentler robot actions than the default.
        let gentle = wire::RobotConfig {
            actions: wire::ActionGrid {
                min: -1.0,
                max: 1.0,
                count: 9,
            },
            speed: SCENARIO2_SPEED,
        };
        let headway = Experiment {
            session: wire::SessionConfig {
                robot: gentle.clone(),
                ..base_session(grid(wire::ParameterName::TimeGap, 0.5, 3.4, 30), idm_human)
            },
            robot: RobotPlan {
                schedule: schedule(70.0, PassiveHold::Cruise),
                manoeuvre: open_gap(),
                cruise_speed: s2.robot.v,
                safety_weight: 1.0,
                // The authors sized the gap from an upper bound of the belief.
                decision: DecisionRule::Belief,
                estimate: wire::EstimateKind::Map,
            },
            world: s2.clone(),
            unit: "s".into(),
            equal_start: equal_start(&schedule(70.0, PassiveHold::Cruise)),
        };
        let features_headway = wire::HumanConfig {
            desired_velocity: s2.human.idm.v0,
            weights: wire::FeatureWeights {
                speed: 1.0,
                accel: 1.0,
                headway: 1.0,
                safety: 1.0,
                following: 0.0,
            },
            ..wire::HumanConfig::default()
        };
        let headway_paper = Experiment {
            session: wire::SessionConfig {
                robot: gentle,
                ..base_session(
                    grid(wire::ParameterName::DesiredHeadway, 0.0, 350.0, 30),
                    features_headway,
                )
            },
            robot: RobotPlan {
                schedule: schedule(70.0, PassiveHold::Cruise),
                manoeuvre: open_gap(),
                cruise_speed: s2.robot.v,
                safety_weight: 1.0,
                // The authors sized the gap from an upper bound of the belief.
                decision: DecisionRule::Belief,
                estimate: wire::EstimateKind::Map,
            },
            world: s2,
            unit: "m".into(),
            equal_start: equal_start(&schedule(70.0, PassiveHold::Cruise)),
        };
        // `idm` needs v0 > 0: the speed grid starts at 1.2 m/s (30 values, 1.2 apart).
        let velocity_models = Experiment {
            session: wire::SessionConfig {
                parameters: grid(wire::ParameterName::DesiredVelocity, 1.2, 36.0, 30),
                human: wire::HumanConfig {
                    model: wire::HumanModels::Several(vec![
                        wire::HumanModelName::Features,
                        wire::HumanModelName::Idm,
                    ]),
                    ..velocity.session.human.clone()
                },
                ..velocity.session.clone()
            },
            ..velocity.clone()
        };
        Self {
            velocity,
            headway,
            headway_paper,
            velocity_models,
        }
    }
}

impl PaperConfig {
    /// The default experiments, or a JSON file, with `--set` overrides applied
    /// (`velocity.world.human.v0=27`, `headway.robot.manoeuvre.quantile=0.8`).
    pub fn load(file: Option<&Path>, sets: &[String]) -> Result<Self, Box<dyn std::error::Error>> {
        let mut value = match file {
            Some(path) => serde_json::from_str(&std::fs::read_to_string(path)?)?,
            None => serde_json::to_value(Self::default())?,
        };
        for set in sets {
            crate::overrides::apply(&mut value, set)?;
        }
        let config: Self = serde_json::from_value(value)?;
        for (_, e) in config.experiments() {
            e.world.check()?;
        }
        Ok(config)
    }

    /// The experiments' names, in order.
    pub const NAMES: [&'static str; 4] =
        ["velocity", "headway", "headway_paper", "velocity_models"];

    /// Checks `--only` names: an unknown one is an error listing the known ones.
    /// Equal-start runs come with their parent experiment (they need its two
    /// decisions), so `--only headway` runs `headway_equal_start` too, and
    /// `--only headway_equal_start` is an error saying so.
    pub fn check_only(only: &[String]) -> Result<(), String> {
        let known = Self::NAMES.join(", ");
        match only.iter().find(|o| !Self::NAMES.contains(&o.as_str())) {
            Some(bad) => match Self::parent_of(bad) {
                Some(parent) if parent != bad => Err(format!(
                    "--only {bad:?}: equal-start runs come with their parent experiment \
                     (where its `equal_start` is set), use --only {parent} (known: {known})"
                )),
                _ => Err(format!(
                    "--only {bad:?}: no such experiment (known: {known})"
                )),
            },
            None => Ok(()),
        }
    }

    /// The experiment a summary entry's name belongs to: `name` itself, or the
    /// parent of an equal-start name (`headway_equal_start` → `headway`).
    pub fn parent_of(name: &str) -> Option<&'static str> {
        let base = name.strip_suffix(EQUAL_START_SUFFIX).unwrap_or(name);
        Self::NAMES.into_iter().find(|n| *n == base)
    }

    /// The experiment named `name`, or the parent of an equal-start name.
    pub fn experiment(&self, name: &str) -> Option<&Experiment> {
        let parent = Self::parent_of(name)?;
        self.experiments()
            .into_iter()
            .find(|(n, _)| *n == parent)
            .map(|(_, e)| e)
    }

    pub fn experiments(&self) -> [(&'static str, &Experiment); 4] {
        [
            ("velocity", &self.velocity),
            ("headway", &self.headway),
            ("headway_paper", &self.headway_paper),
            ("velocity_models", &self.velocity_models),
        ]
    }
}

/// One run's record: the world's run and what the robot knew.
pub struct RunRecord {
    /// The approach the run is filed under: the robot's, or for an equal-start run
    /// the one whose estimate sized the manoeuvre (the robot itself gathers as the
    /// passive one).
    pub approach: Approach,
    pub run: Run,
    pub beliefs: Vec<BeliefSample>,
    /// The belief every [`TRACE_EVERY_S`](crate::coax_robot::TRACE_EVERY_S) s, for
    /// the heatmap.
    pub belief_trace: Vec<(f64, Vec<f64>)>,
    pub decision: Option<Decision>,
    pub plan_latency_ms: Vec<f64>,
    /// (t, the robot's gap to its leader) while the robot is in the target lane.
    pub robot_gaps: Vec<(f64, f64)>,
    pub errors: Vec<String>,
    pub model_confident: Option<ModelReached>,
    /// When an answer first flagged the model's fit, s.
    pub first_fit_alarm_s: Option<f64>,
}

/// `summary.json`'s entry for one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunEntry {
    /// Final MAP estimate, in the parameter's unit.
    pub estimate: f64,
    /// When that estimate was read, s.
    pub estimate_at_s: f64,
    /// The MAP at the time the paper reports its estimate (50 s in scenario 1, 70 s
    /// in scenario 2), to compare with the paper's figure; `None` if the run ended
    /// before it.
    pub estimate_at_paper_time: Option<f64>,
    /// That time, s.
    pub paper_time_s: f64,
    pub truth: f64,
    /// The estimate the manoeuvre was sized from, and when. In an equal-start run
    /// its `bound` and `gap_target_m` are the approach's own run's, its `t`, `map`,
    /// `mean` and `entropy` those of the passive-gathering session at the common
    /// decision time.
    pub decision: Option<Decision>,
    /// Equal-start runs: when the approach whose estimate sized the manoeuvre
    /// decided in its own run, s.
    pub sized_at_s: Option<f64>,
    /// Where robot and human were when the robot decided: where the manoeuvre
    /// started from.
    pub at_decision: Option<StateAtDecision>,
    /// Σ|a|·dt over the whole run, m/s; background averaged over background vehicles.
    pub cumulative_control: ControlTotals,
    /// The same from the decision on: what the manoeuvre cost, probing excluded.
    pub cumulative_control_manoeuvre: Option<ControlTotals>,
    pub collisions: usize,
    /// Scenario 1: the human's mean speed over the last 20 s against its speed before
    /// the influence (or before the decision, when there was none), %.
    pub velocity_gain_pct: Option<f64>,
    /// Whether the human changed lanes.
    pub merged: bool,
    pub merge_time_s: Option<f64>,
    pub plan_latency_ms: Percentiles,
    /// Belief entropy when the manoeuvre was decided, nats.
    pub entropy_at_manoeuvre: Option<f64>,
    /// Scenario 2: the robot's gap to its leader when the human merged (or the
    /// largest it reached), m.
    pub gap_opened_m: Option<f64>,
    /// The robot's lowest and highest speed over the run, m/s.
    pub robot_speed: SpeedRange,
    /// Each model family's posterior at the end and at the decision.
    pub models: BTreeMap<String, f64>,
    pub models_at_decision: Option<BTreeMap<String, f64>>,
    /// The first time one family held at least
    /// [`CONFIDENT_MASS`](crate::coax_robot::CONFIDENT_MASS) of the belief
    /// (several families only).
    pub model_confident: Option<ModelReached>,
    pub errors: Vec<String>,
}

/// Robot and human at the decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StateAtDecision {
    pub robot: VehicleAt,
    pub human: VehicleAt,
}

/// One vehicle's position (m), speed (m/s) and lane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VehicleAt {
    pub x: f64,
    pub v: f64,
    pub lane: i32,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpeedRange {
    pub min: f64,
    pub max: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlTotals {
    pub robot: f64,
    pub human: f64,
    pub background: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub count: usize,
}

pub fn percentiles(samples: &[f64]) -> Percentiles {
    let mut s = samples.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if s.is_empty() {
            0.0
        } else {
            s[((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)]
        }
    };
    Percentiles {
        p50: at(0.5),
        p99: at(0.99),
        count: s.len(),
    }
}

impl RunEntry {
    pub fn new(experiment: &Experiment, name: &str, record: &RunRecord) -> Self {
        let series = &record.run.series;
        let classes = class_series(series);
        let control_since = |class, t0: f64| {
            let Some(c) = classes.iter().find(|c| c.class == class) else {
                return 0.0;
            };
            let start = series
                .samples
                .iter()
                .position(|s| s.t >= t0 - 1e-9)
                .and_then(|k| c.cumulative_control.get(k).copied())
                .unwrap_or(0.0);
            c.cumulative_control.last().copied().unwrap_or(0.0) - start
        };
        let totals = |t0: f64| ControlTotals {
            robot: control_since(VehicleClass::Robot, t0),
            human: control_since(VehicleClass::Human, t0),
            background: control_since(VehicleClass::Background, t0),
        };
        let last = record.beliefs.last();
        let human = human_outcome(series);
        let human_track = series.track_of(HUMAN_ID);
        let influence_start = influence_start(series).or(record.decision.as_ref().map(|d| d.t));
        let velocity_gain_pct = name
            .starts_with("velocity")
            .then(|| {
                let k = human_track?;
                let before = speed_before(series, k, influence_start?)?;
                let after = mean_speed_over_last(series, k, 20.0)?;
                Some(100.0 * (after - before) / before)
            })
            .flatten();
        let gap_opened_m = (!name.starts_with("velocity"))
            .then(|| robot_gap_at_merge(record, human.as_ref().and_then(|h| h.merge_time)))
            .flatten();
        let robot_speeds = series.track_of(crate::scenario::ROBOT_ID).map(|k| {
            series
                .samples
                .iter()
                .map(move |s| s.v[k])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        });
        let (speed_min, speed_max) = robot_speeds.unwrap_or((f64::NAN, f64::NAN));
        let at_decision = record.decision.as_ref().and_then(|d| {
            let s = series.samples.iter().find(|s| s.t >= d.t - 1e-9)?;
            let at = |k: usize| VehicleAt {
                x: s.x[k],
                v: s.v[k],
                lane: s.lane[k],
            };
            Some(StateAtDecision {
                robot: at(series.track_of(crate::scenario::ROBOT_ID)?),
                human: at(human_track?),
            })
        });
        let models_at = |t: f64| {
            record
                .beliefs
                .iter()
                .take_while(|b| b.t <= t + 1e-9)
                .last()
                .map(|b| b.models.clone())
        };

        Self {
            estimate: last.map_or(f64::NAN, |b| b.map),
            estimate_at_s: last.map_or(0.0, |b| b.t),
            estimate_at_paper_time: record
                .beliefs
                .iter()
                .find(|b| (b.t - paper_time_s(name)).abs() < 1e-6)
                .map(|b| b.map),
            paper_time_s: paper_time_s(name),
            truth: experiment.truth(),
            entropy_at_manoeuvre: record.decision.as_ref().map(|d| d.entropy),
            decision: record.decision.clone(),
            sized_at_s: None,
            at_decision,
            cumulative_control: totals(0.0),
            cumulative_control_manoeuvre: record.decision.as_ref().map(|d| totals(d.t)),
            collisions: usize::from(record.run.collision().is_some()),
            velocity_gain_pct,
            merged: human.as_ref().is_some_and(|h| h.merged),
            merge_time_s: human.as_ref().and_then(|h| h.merge_time),
            plan_latency_ms: percentiles(&record.plan_latency_ms),
            gap_opened_m,
            robot_speed: SpeedRange {
                min: speed_min,
                max: speed_max,
            },
            models: last.map(|b| b.models.clone()).unwrap_or_default(),
            models_at_decision: record.decision.as_ref().and_then(|d| models_at(d.t)),
            model_confident: record.model_confident.clone(),
            errors: record.errors.clone(),
        }
    }
}

/// When the paper reports experiment `name`'s estimate: 50 s in scenario 1
/// (`velocity`, `velocity_models`), 70 s in scenario 2.
pub fn paper_time_s(name: &str) -> f64 {
    if name.starts_with("velocity") {
        50.0
    } else {
        70.0
    }
}

/// The first time the robot's mode was `influence`.
fn influence_start(series: &crate::metrics::TimeSeries) -> Option<f64> {
    series
        .samples
        .iter()
        .find(|s| s.notes.mode.as_deref() == Some("influence"))
        .map(|s| s.t)
}

/// The robot's gap to its same-lane leader just before the human merged, or the
/// largest it had while influencing when the human did not merge.
fn robot_gap_at_merge(record: &RunRecord, merge_time: Option<f64>) -> Option<f64> {
    match merge_time {
        Some(t) => record
            .robot_gaps
            .iter()
            .take_while(|(ts, _)| *ts < t - 1e-9)
            .last()
            .map(|(_, g)| *g),
        None => record
            .robot_gaps
            .iter()
            .filter(|(ts, _)| record.decision.as_ref().is_some_and(|d| *ts >= d.t))
            .map(|(_, g)| *g)
            .max_by(f64::total_cmp),
    }
}

/// The paper's figures for the summary table.
pub fn paper_reference() -> BTreeMap<&'static str, serde_json::Value> {
    use serde_json::json;
    BTreeMap::from([
        (
            "velocity",
            json!({
                "active_estimate": 23.56, "passive_estimate": 19.86, "estimate_at_s": 50,
                "velocity_gain_pct": 20.04, "background_control": 15.68,
                "authors_run_control": {"robot": 4.20, "human": 14.58, "background": 15.86}
            }),
        ),
        (
            "headway_paper",
            json!({
                "active_estimate": 48.27, "passive_estimate": 108.62, "estimate_at_s": 70,
                "control_reduction_pct": {"robot": 40.36, "human": 14.33, "background": 37.66}
            }),
        ),
    ])
}
