//! `coax-sim study`: does probing help? A seeded population of humans through every
//! policy, paired, summarised with confidence intervals.
//!
//! ```text
//! for human i in 0..N (drawn from (seed, i), population.rs):
//!     for policy p (policy.rs):
//!         world  = the scenario with human i's parameters and its action noise
//!         robot  = the paper job's robot with p's gathering and decision (same band, rule, manoeuvre)
//!         run it against the server → one record: estimates at 5/10/20/30/50 s and at the
//!                                     decision, the decision, the outcome, safety
//! summary: per policy, each metric's mean with its 95 % CI; paired active − X (stats.rs)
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

use crate::coax_robot::CoaxRobot;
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

/// One run: human × policy.
pub fn run_one(
    client: &Client,
    runtime: &Handle,
    plan: &StudyPlan,
    human: &Human,
    policy: Policy,
) -> Result<RunResult, Error> {
    let (experiment, mut world) = plan.prepare(human)?;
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
        run,
    };
    robot.finish()?;
    Ok(measure::measure(
        plan,
        &experiment,
        human,
        policy,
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
    let jobs: Vec<(usize, Policy)> = (0..plan.population.len())
        .flat_map(|h| plan.config.policies.iter().map(move |&p| (h, p)))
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
                let Some(&(h, policy)) = jobs.get(k) else {
                    break;
                };
                let human = &plan.population[h];
                let result = run_one(client, runtime, plan, human, policy)
                    .map_err(|e| format!("human {h} {}: {e}", policy.name()));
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
