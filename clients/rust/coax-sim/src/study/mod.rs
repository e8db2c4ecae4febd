//! `coax-sim study`: does probing help? A seeded population of humans through every
//! policy, paired, summarised with confidence intervals.
//!
//! ```text
//! for human i in 0..N (drawn from (seed, i), population.rs):
//!     for policy p (policy.rs), for decision rule d (--decisions: point, belief):
//!         world  = the scenario with human i's parameters and its action noise
//!         robot  = the paper job's robot with p's gathering, deciding by d (same band, manoeuvre)
//!         run it against the server → one record: estimates at 5/10/20/30/50 s and at the
//!                                     decision, the decision, the outcome, safety
//! summary: per policy (and rule), each metric's mean with its 95 % CI; paired active − X under
//!          each rule and belief − point per policy (stats.rs)
//! ```
//!
//! The runs go in parallel over `jobs` threads against one server; their results are
//! put in (human, policy) order, so `study.json` depends on the seed alone: no run
//! time or latency is written into it.

pub mod interval;
pub mod measure;
pub mod policy;
pub mod population;
pub mod report;
pub mod session;
pub mod stats;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use coax_client::{wire, Client};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use tokio::runtime::Handle;

use crate::coax_robot::{CoaxRobot, DecisionRule};
use crate::paper::{Experiment, RunRecord};
use crate::run::run_with;
use crate::world::World;

use measure::RunResult;
use policy::Policy;
use population::Human;
use session::{Estimated, Model};

type Error = Box<dyn std::error::Error + Send + Sync>;

/// The study's two scenarios (the paper job's `velocity` and `headway`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// Scenario 1: estimate the desired speed, block a fast human into the faster lane.
    Velocity,
    /// Scenario 2: estimate the time gap, open a gap for the human to merge into.
    Headway,
}

impl Scenario {
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Velocity => "velocity",
            Scenario::Headway => "headway",
        }
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "velocity" => Ok(Scenario::Velocity),
            "headway" => Ok(Scenario::Headway),
            other => Err(format!(
                "unknown scenario {other:?} (known: velocity, headway)"
            )),
        }
    }

    /// The estimated parameter's name on the wire.
    pub fn parameter(self) -> &'static str {
        match self {
            Scenario::Velocity => "desired_velocity",
            Scenario::Headway => "time_gap",
        }
    }

    /// The paper job's decision rule: `point` in scenario 1 (the MAP against the
    /// cutoff), `belief` in scenario 2 (the gap from the upper credible bound).
    pub fn paper_rule(self) -> DecisionRule {
        match self {
            Scenario::Velocity => DecisionRule::Point,
            Scenario::Headway => DecisionRule::Belief,
        }
    }

    /// The models the paper job assumes (mismatched `features` in scenario 1, matched
    /// `idm` in scenario 2).
    pub fn default_models(self) -> Vec<Model> {
        match self {
            Scenario::Velocity => vec![Model::Features],
            Scenario::Headway => vec![Model::Idm],
        }
    }
}

/// The times the belief is read at, s.
pub const TIMES: [f64; 5] = [5.0, 10.0, 20.0, 30.0, 50.0];

/// What a study runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyConfig {
    pub scenario: Scenario,
    pub humans: usize,
    pub seed: u64,
    /// σ of the human's action noise, m/s².
    pub noise: f64,
    pub policies: Vec<Policy>,
    /// The decision rules each policy runs with (`oracle` and `always`, whose
    /// decision does not read the belief, run once, with the first).
    pub decisions: Vec<DecisionRule>,
    #[serde(serialize_with = "model_names")]
    pub models: Vec<Model>,
    /// The kind of drivers (`population.rs`).
    pub population: population::Kind,
    /// Nuisance parameters estimated jointly with the scenario's (`--estimate`).
    pub estimate: Vec<String>,
    /// `key.path=value` overrides of the session config (`--set belief.evidence=tempered`).
    pub session_sets: Vec<String>,
    /// Parallel runs.
    #[serde(skip)]
    pub jobs: usize,
}

/// One policy with one decision rule: a column of the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct Arm {
    pub policy: Policy,
    pub rule: DecisionRule,
}

impl StudyConfig {
    /// Every policy × decision rule, in order ([`StudyConfig::decisions`]).
    pub fn arms(&self) -> Vec<Arm> {
        let mut out = Vec::new();
        for &policy in &self.policies {
            for (k, &rule) in self.decisions.iter().enumerate() {
                if k == 0 || policy.reads_belief() {
                    out.push(Arm { policy, rule });
                }
            }
        }
        out
    }

    /// An arm's name in the report: the policy's, with `/rule` when the study
    /// runs several rules and the policy reads the belief (`active/belief`).
    pub fn label(&self, arm: Arm) -> String {
        if self.decisions.len() > 1 && arm.policy.reads_belief() {
            format!("{}/{}", arm.policy.name(), arm.rule.name())
        } else {
            arm.policy.name().to_string()
        }
    }
}

/// Parses `point,belief`; an unknown name is an error listing the known ones.
pub fn parse_decisions(text: &str) -> Result<Vec<DecisionRule>, String> {
    let known = || {
        DecisionRule::ALL
            .iter()
            .map(|d| d.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = Vec::new();
    for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let d = DecisionRule::parse(name)
            .ok_or_else(|| format!("unknown decision rule {name:?} (known: {})", known()))?;
        if !out.contains(&d) {
            out.push(d);
        }
    }
    if out.is_empty() {
        return Err(format!("no decision rules given (known: {})", known()));
    }
    Ok(out)
}

fn model_names<S: serde::Serializer>(models: &[Model], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(models.iter().map(|m| m.name()))
}

/// Everything every run of a study shares.
pub struct StudyPlan {
    pub config: StudyConfig,
    /// The paper job's experiment for the scenario, with the study's session.
    pub base: Experiment,
    pub session: wire::SessionConfig,
    /// The estimated parameters, the scenario's first, with their cells.
    pub estimated: Vec<Estimated>,
    /// The scenario's parameter's grid values.
    pub grid: Vec<f64>,
    /// The credible intervals' level: the session's.
    pub level: f64,
    pub population: Vec<Human>,
}

impl StudyPlan {
    pub fn new(config: StudyConfig) -> Result<Self, String> {
        if config.humans == 0 {
            return Err("--humans must be at least 1".into());
        }
        if !(config.noise.is_finite() && config.noise >= 0.0) {
            return Err(format!("--noise {}: must be ≥ 0", config.noise));
        }
        if config.decisions.is_empty() {
            return Err("--decisions: at least one rule".into());
        }
        if let Some(p) = config
            .policies
            .iter()
            .find(|p| !p.applies_to(config.scenario))
        {
            return Err(format!(
                "policy {} does not apply to {}",
                p.name(),
                config.scenario.name()
            ));
        }
        let band = policy::band(config.scenario);
        let (session, estimated) =
            session::session_config(config.scenario, &config.models, band, &config.estimate)?;
        let session = session::with_overrides(session, &config.session_sets)?;
        let mut base = session::base_experiment(config.scenario);
        base.session = session.clone();
        let grid = estimated[0].cells.values.clone();
        let level = session::level(&session);
        let steps = base.world.steps() as usize;
        let population = population::population(
            config.population,
            config.scenario,
            config.seed,
            config.humans,
            steps,
            config.noise,
        );
        Ok(Self {
            config,
            base,
            session,
            estimated,
            grid,
            level,
            population,
        })
    }

    /// Human `human`'s experiment and world: the scenario with its parameters and its
    /// noise. Every policy's run starts from exactly this (the paired design).
    pub fn prepare(&self, human: &Human) -> Result<(Experiment, World), Error> {
        let mut e = self.base.clone();
        let idm = &mut e.world.human.idm;
        idm.v0 = human.v0;
        idm.time_gap = human.time_gap;
        idm.a_max = human.a_max;
        idm.b = human.b;
        e.world.robot.headway = human.start_headway;
        let mut world = e.world.build()?;
        world.set_human_noise(human.noise.clone());
        if let Some(driver) = human.delayed_driver(&e.world.human.idm, world.dt()) {
            world.set_human_driver(driver);
        }
        Ok((e, world))
    }
}

/// One run: human × policy × decision rule.
pub fn run_one(
    client: &Client,
    runtime: &Handle,
    plan: &StudyPlan,
    human: &Human,
    arm: Arm,
) -> Result<RunResult, Error> {
    let policy = arm.policy;
    let (mut experiment, mut world) = plan.prepare(human)?;
    experiment.robot.decision = arm.rule;
    let truth = experiment.truth();
    let (approach, variant) = policy::variant(
        policy,
        plan.config.scenario,
        truth,
        &plan.session.robot.actions,
        experiment.robot.schedule.hold,
        plan.config.seed,
        human.index,
        &TIMES,
    );
    let mut robot = CoaxRobot::start_with(
        client.clone(),
        runtime.clone(),
        &plan.session,
        approach,
        experiment.robot.clone(),
        experiment.world.human.idm.min_gap,
        variant,
    )?;
    let lengths: Vec<f64> = world.vehicles().iter().map(|v| v.length).collect();
    let run = run_with(&mut world, &mut robot, experiment.world.steps(), |_, _| {});
    let samples = std::mem::take(&mut robot.samples);
    let hypotheses = std::mem::take(&mut robot.hypotheses);
    let record = RunRecord {
        approach,
        beliefs: std::mem::take(&mut robot.beliefs),
        belief_trace: Vec::new(),
        decision: robot.decision().cloned(),
        plan_latency_ms: Vec::new(),
        robot_gaps: std::mem::take(&mut robot.robot_gaps),
        errors: std::mem::take(&mut robot.errors),
        model_confident: robot.model_confident.take(),
        first_fit_alarm_s: robot.first_fit_alarm_s.take(),
        run,
    };
    robot.finish()?;
    Ok(measure::measure(
        plan,
        &experiment,
        human,
        arm,
        &plan.config.label(arm),
        &record,
        &samples,
        &hypotheses,
        &lengths,
    ))
}

/// Runs every human through every policy, `config.jobs` at a time; a progress bar
/// when `progress`. Results are in (human, policy) order.
pub fn run_all(
    client: &Client,
    runtime: &Handle,
    plan: &StudyPlan,
    progress: bool,
) -> Result<Vec<RunResult>, Error> {
    let arms = plan.config.arms();
    let jobs: Vec<(usize, Arm)> = (0..plan.population.len())
        .flat_map(|h| arms.iter().map(move |&a| (h, a)))
        .collect();
    let bar = if progress {
        let bar = ProgressBar::new(jobs.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} ({eta} left)")
                .expect("a valid template"),
        );
        bar
    } else {
        ProgressBar::hidden()
    };
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, Result<RunResult, String>)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..plan.config.jobs.max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(&(h, arm)) = jobs.get(k) else {
                    break;
                };
                let human = &plan.population[h];
                let result = run_one(client, runtime, plan, human, arm)
                    .map_err(|e| format!("human {h} {}: {e}", plan.config.label(arm)));
                bar.inc(1);
                results
                    .lock()
                    .expect("no worker panicked")
                    .push((k, result));
            });
        }
    });
    bar.finish_and_clear();
    let mut results = results.into_inner().expect("no worker panicked");
    results.sort_by_key(|(k, _)| *k);
    let mut out = Vec::with_capacity(results.len());
    for (_, r) in results {
        out.push(r?);
    }
    measure::set_regret(plan.config.scenario, &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_belief_reading_policy_runs_under_each_rule_and_the_oracle_once() {
        let config = StudyConfig {
            scenario: Scenario::Velocity,
            humans: 1,
            seed: 1,
            noise: 0.0,
            policies: vec![Policy::Active, Policy::Passive, Policy::Oracle],
            decisions: vec![DecisionRule::Point, DecisionRule::Belief],
            models: vec![Model::Features],
            population: population::Kind::Drawn,
            estimate: Vec::new(),
            session_sets: Vec::new(),
            jobs: 1,
        };
        let labels: Vec<String> = config.arms().into_iter().map(|a| config.label(a)).collect();
        assert_eq!(
            labels,
            [
                "active/point",
                "active/belief",
                "passive/point",
                "passive/belief",
                "oracle"
            ]
        );
        // One rule: the policies' own names, as before.
        let one = StudyConfig {
            decisions: vec![DecisionRule::Belief],
            ..config
        };
        let labels: Vec<String> = one.arms().into_iter().map(|a| one.label(a)).collect();
        assert_eq!(labels, ["active", "passive", "oracle"]);
        assert_eq!(
            parse_decisions("belief, point,belief").unwrap(),
            [DecisionRule::Belief, DecisionRule::Point]
        );
        assert!(parse_decisions("pont")
            .unwrap_err()
            .contains("known: point, belief"));
    }
}
