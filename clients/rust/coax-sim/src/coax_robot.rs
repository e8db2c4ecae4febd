//! The robot that Coax drives: it reports every step to the server and follows the
//! plans the server returns.
//!
//! Each step the controller sends the observation of the step before it — the state
//! `s` the accelerations came from, the robot's `u_R` and the human's `u_H` (read
//! from the world after the step) — and then chooses the robot's command:
//! - `passive`: hold the cruise speed (a P-controller, [`HoldSpeed`]);
//! - `probe`: at every stage boundary (each `hold` steps) ask `POST …/plan` with
//!   `mode = probe` and hold the plan's first action for the stage (MPC);
//! - `influence`: the same with `mode = influence` and the manoeuvre's objective.
//!
//! The active approach alternates `passive_s` of passive observation with `probe_s`
//! of probing; the passive approach only observes. Both decide at the same moment
//! ([`Schedule`]) and then run the same manoeuvre from their own estimate.

use std::collections::BTreeMap;
use std::time::Instant;

use coax_client::{wire, Client};
use serde::{Deserialize, Serialize};
use tokio::runtime::Handle;

use crate::command::RobotCommand;
use crate::controller::{HoldSpeed, RobotController};
use crate::metrics::Notes;
use crate::scenario::{HUMAN_ID, ROBOT_ID};
use crate::vehicle::{Vehicle, VehicleClass};
use crate::world::World;

/// Belief snapshots are kept this often, s (the paper's figures: every 10 s).
pub const SNAPSHOT_EVERY_S: f64 = 10.0;

/// Weight of the `robot_gap` feature of the gap manoeuvre's plans, per m²: a gap 3 m
/// off its target weighs as much as a speed 1 m/s off the leader's (weight 1).
pub const GAP_WEIGHT: f64 = 0.1;

/// The gap counts as at its target within this much below it, m: the plans hold it
/// ≈ 1.3 m short (the speed term pulls toward the leader's speed).
pub const GAP_TOLERANCE_M: f64 = 2.5;

/// The belief heatmap's columns are this far apart, s (`belief_trace`).
pub const TRACE_EVERY_S: f64 = 1.0;

/// Active (probing) or passive (observe only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Approach {
    Active,
    Passive,
}

impl Approach {
    pub fn name(self) -> &'static str {
        match self {
            Approach::Active => "active",
            Approach::Passive => "passive",
        }
    }
}

/// When the robot probes and when it decides.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Passive observation per cycle, s (the paper: 5).
    pub passive_s: f64,
    /// Probing per cycle, s (the paper: 5).
    pub probe_s: f64,
    /// Planning stages K (the paper's MPC horizon is 5 s: K·hold·dt).
    pub horizon: u64,
    /// Steps per stage.
    pub hold: u64,
    /// Earliest decision, s.
    pub decide_min_s: f64,
    /// Latest decision, s: the manoeuvre starts here whatever the belief says.
    pub decide_max_s: f64,
    /// Converged when the MAP has not moved for this long, s…
    pub stable_s: f64,
    /// …and holds at least this much probability.
    pub stable_mass: f64,
    /// What the active robot does in its passive phases.
    pub passive_hold: PassiveHold,
}

/// The active robot's passive phases: keep the speed the last probe left it at (the
/// paper's "holds its speed"), or return to the cruise speed (probing "around" it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassiveHold {
    Current,
    Cruise,
}

/// A speed band the robot's own gathering actions keep to, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedBand {
    pub min: f64,
    pub max: f64,
}

impl SpeedBand {
    /// The acceleration nearest to `a` (m/s²) that keeps a robot at speed `v` (m/s)
    /// inside the band after a step of `dt` (s): `a` clamped to
    /// `[(min − v)/dt, (max − v)/dt]`. A robot inside the band stays inside by
    /// construction; one outside is brought back at most as hard as `a` would allow
    /// within [−3, 2] m/s².
    pub fn clamp(&self, a: f64, v: f64, dt: f64) -> f64 {
        let (lo, hi) = ((self.min - v) / dt, (self.max - v) / dt);
        if v > self.max {
            return hi.max(-3.0).min(a.min(0.0));
        }
        if v < self.min {
            return lo.min(2.0).max(a.max(0.0));
        }
        a.clamp(lo, hi)
    }

    /// Whether `v` (m/s) is in the band (with 1e-9 of slack).
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min - 1e-9 && v <= self.max + 1e-9
    }
}

/// A local rule for the robot's gathering actions instead of holding speed or
/// probing with the server (the study's `excite` and `random` policies).
pub trait GatherRule: Send {
    /// The acceleration (m/s²) for the step that starts at `t` (s), robot at `v`
    /// (m/s), before the band's clamp.
    fn accel(&mut self, t: f64, v: f64, dt: f64) -> f64;
}

/// How a robot departs from the paper's active or passive robot; the default is the
/// paper's robot itself.
#[derive(Default)]
pub struct Variant {
    /// Gathering actions from a local rule (the session only observes).
    pub gather: Option<Box<dyn GatherRule>>,
    /// Decide at this time, s, whatever the belief says (instead of the schedule's
    /// convergence rule).
    pub decide_at_s: Option<f64>,
    /// Decide from this value of the estimated parameter instead of the belief (the
    /// oracle: the truth). The manoeuvre's rule is the same.
    pub decide_from: Option<f64>,
    /// Run the manoeuvre whatever the estimate says.
    pub always_influence: bool,
    /// Clamp the robot's own gathering actions into this band (not the server's
    /// probe plans: those must keep to the band themselves).
    pub band: Option<SpeedBand>,
    /// Keep the belief at these times, s, in [`CoaxRobot::samples`].
    pub sample_at: Vec<f64>,
}

/// The manoeuvre that uses the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Manoeuvre {
    /// Scenario 1: if the estimated desired velocity is at least `cutoff`, wait until
    /// the widest gap of `target_lane` is alongside the human, then slow to
    /// `block_speed` in front of it until it changes lanes.
    Block {
        /// m/s (the paper: 23).
        cutoff: f64,
        /// m/s (the authors' code: 17).
        block_speed: f64,
        target_lane: i32,
        /// Start blocking when the gap's middle is within this distance of the
        /// human, m.
        alongside_m: f64,
    },
    /// Scenario 2: change into `target_lane` (when it is safe) and hold a gap of the
    /// target size ahead of the robot, sized from the belief (s0 + T·v + `margin_m`),
    /// until the human merges into it.
    ///
    /// The human merges when the gap's front is at least its headway s0 + v·T ahead
    /// of its front and the robot at least 2 m behind its rear, braking no harder
    /// than 4 m/s² for it ([`crate::lane_change::forced_merge`]): a gap of s0 + T·v
    /// plus its 5 m length plus that room lets it in, so `margin_m` (the authors'
    /// 15 m) must hold the length and the room (≈ 5 m behind a robot slower than
    /// the human). The robot does not drop back to the human: in the scenario's
    /// stream, slower than the human, the gap it holds drifts back to the human,
    /// who merges into it when it is alongside. It widens the gap only when the
    /// human does not take it: `widen_m` more after `wait_s` in which the gap was at
    /// its target and the human neither merged nor gained 1 m on the robot (the
    /// gap is then not drifting toward it, and the robot must drop back to it).
    /// A gap made far ahead of the human is still short of it when its lane ends
    /// (see the study's [`crate::study::policy::Excite`]).
    OpenGap {
        target_lane: i32,
        /// The belief's quantile used as the human's desired headway (e.g. 0.9).
        quantile: f64,
        /// Added to the bound, m (the authors added 15).
        margin_m: f64,
        /// Speed while still in the old lane, m/s: slow enough for the robot's own
        /// safety test to let it in behind a leader of the target lane.
        open_speed: f64,
        /// s (the paper job: 5).
        wait_s: f64,
        /// m (the paper job: 5).
        widen_m: f64,
    },
}

/// Everything the robot needs besides the server.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotPlan {
    pub schedule: Schedule,
    pub manoeuvre: Manoeuvre,
    /// Cruise speed while observing, m/s.
    pub cruise_speed: f64,
    /// λ of the plan requests.
    pub safety_weight: f64,
    /// How the decision reads the belief (default `point`, the paper's scenario-1
    /// rule).
    #[serde(default)]
    pub decision: DecisionRule,
    /// The estimate the influence plans assume (the plan request's `estimate`;
    /// default `map`).
    #[serde(default)]
    pub estimate: wire::EstimateKind,
}

/// How the decision reads the belief.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum DecisionRule {
    /// From the MAP: scenario 1 influences iff it is ≥ the cutoff (the paper's rule),
    /// scenario 2 sizes the gap from it.
    #[default]
    Point,
    /// From the whole belief: scenario 1 influences iff the expected gain beats the
    /// expected cost ([`block_pays`]), scenario 2 sizes the gap from the upper
    /// credible bound (the manoeuvre's `quantile`, as the authors did).
    Belief,
}

impl DecisionRule {
    pub const ALL: [DecisionRule; 2] = [DecisionRule::Point, DecisionRule::Belief];

    pub fn name(self) -> &'static str {
        match self {
            DecisionRule::Point => "point",
            DecisionRule::Belief => "belief",
        }
    }

    /// Parses `point` or `belief`.
    pub fn parse(text: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == text)
    }
}

/// Scenario 1's stakes for a `belief` decision, in m/s of speed:
///
/// ```text
/// gain = mean speed of target_lane's vehicles now − cruise   (≥ 0)
/// cost = 2·(cruise − block_speed)
/// ```
///
/// Without a block the robot drives on at `cruise` and the human behind it is held
/// there, so `gain` is the human's speed gain from moving into the faster lane, which
/// a block brings about when the human wants to drive faster (v0 ≥ the cutoff), and
/// `cost` is what a block of a human that does not want to go faster loses: the
/// robot's speed and the blocked human's, both held at `block_speed` instead of
/// `cruise`. Both read the cruise speed rather than the human's speed at the
/// decision, which the gathering policy moved (a probing robot at 26 m/s has its
/// human at ≈ 25, which left a gain of 0: measured, `active/belief` then blocked 11
/// of the 27 humans who wanted to pass). In the paper's scenario: gain = 24 − 20 =
/// 4, cost = 3 + 3 = 6.
pub fn block_stakes(world: &World, cruise: f64, block_speed: f64, target_lane: i32) -> Stakes {
    let lane: Vec<f64> = world
        .vehicles()
        .iter()
        .filter(|v| v.lane == target_lane)
        .map(|v| v.v)
        .collect();
    let lane_v = if lane.is_empty() {
        cruise
    } else {
        lane.iter().sum::<f64>() / lane.len() as f64
    };
    Stakes {
        gain: (lane_v - cruise).max(0.0),
        cost: 2.0 * (cruise - block_speed).max(0.0),
    }
}

/// What a right influence gains and a wrong one costs, m/s ([`block_stakes`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stakes {
    pub gain: f64,
    pub cost: f64,
}

/// The expected-cost rule: influence iff P·gain > (1 − P)·cost, P the belief's mass
/// on the values for which influencing is right. With the paper's stakes (4 and 6)
/// that is P > 0.6.
pub fn block_pays(p: f64, stakes: Stakes) -> bool {
    p * stakes.gain > (1.0 - p) * stakes.cost
}

/// The belief's mass on grid values ≥ `cutoff`.
pub fn mass_at_least(grid: &[f64], belief: &[f64], cutoff: f64) -> f64 {
    grid.iter()
        .zip(belief)
        .filter(|(g, _)| **g >= cutoff - 1e-9)
        .map(|(_, b)| b)
        .sum()
}

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Passive,
    Probe,
    /// Decided, waiting for the manoeuvre's moment (holding speed).
    Wait,
    Influence,
    /// Manoeuvre over (or not started: the estimate was below the cutoff).
    Cruise,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Passive => "passive",
            Mode::Probe => "probe",
            Mode::Wait => "wait",
            Mode::Influence => "influence",
            Mode::Cruise => "cruise",
        }
    }
}

/// What the robot knew when it decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// s.
    pub t: f64,
    pub map: f64,
    pub mean: f64,
    /// nats.
    pub entropy: f64,
    /// The belief quantile used by the manoeuvre (scenario 2), in the parameter's unit.
    pub bound: f64,
    /// Whether the manoeuvre is run (scenario 1: the estimate reached the cutoff).
    pub manoeuvre: bool,
    /// Scenario 2: the gap the robot opens ahead of itself, m.
    pub gap_target_m: Option<f64>,
    pub rule: DecisionRule,
    /// Scenario 1, `belief` rule: the belief's mass on v0 ≥ the cutoff and the
    /// stakes it was weighed against.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_influence: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stakes: Option<Stakes>,
    /// The belief it held over the first parameter's grid (not written to the
    /// paper's summary).
    #[serde(skip)]
    pub belief: Vec<f64>,
    /// The belief it held over Φ, in the order of [`CoaxRobot::hypotheses`] (not
    /// written to the paper's summary).
    #[serde(skip)]
    pub joint: Vec<f64>,
    /// The server's estimate then (not written to the paper's summary).
    #[serde(skip)]
    pub estimate: wire::Estimate,
    /// How far the robot's rear was ahead of the human's front then, m (not written
    /// to the paper's summary): where the gathering left the two.
    #[serde(skip)]
    pub robot_lead_m: Option<f64>,
}

/// A belief and estimates after one step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeliefSample {
    pub t: f64,
    /// The belief over the first parameter's grid: its marginal, the sum over the
    /// model families and the other parameters of each grid value's mass.
    pub belief: Vec<f64>,
    /// The belief over Φ, in the order of [`CoaxRobot::hypotheses`].
    #[serde(skip)]
    pub joint: Vec<f64>,
    pub map: f64,
    pub mean: f64,
    pub entropy: f64,
    /// Each listed model family's posterior mass.
    pub models: BTreeMap<String, f64>,
    /// The server's whole estimate (the study reads the model posterior from it).
    #[serde(skip)]
    pub estimate: wire::Estimate,
}

/// The Coax-driven robot (module docs).
pub struct CoaxRobot {
    client: Client,
    runtime: Handle,
    session: String,
    approach: Approach,
    plan: RobotPlan,
    /// The first estimated parameter's name and grid values.
    parameter: String,
    grid: Vec<f64>,
    /// Per hypothesis of Φ, the index of its first parameter's value in `grid`.
    first_index: Vec<usize>,
    /// Φ, in the order of every belief the server answers with.
    pub hypotheses: Vec<wire::Hypothesis>,
    /// Human standstill gap for the `time_gap` variant's headway, m.
    human_min_gap: f64,
    cruise: HoldSpeed,
    mode: Mode,
    step: u64,
    /// The state before the step in flight and the command applied in it.
    pending: Option<Vec<Vehicle>>,
    stage_action: f64,
    steps_left_in_stage: u64,
    map_since: (f64, f64),
    decision: Option<Decision>,
    /// The gap the manoeuvre holds now, m (the decision's target, widened).
    gap_target: Option<f64>,
    /// Since when the gap has been at its target without the human gaining on the
    /// robot, and the human's lead over the robot then (s, m).
    gap_wait: Option<(f64, f64)>,
    /// Everything recorded for the outputs.
    pub beliefs: Vec<BeliefSample>,
    /// (t, belief over the parameter's grid) every [`TRACE_EVERY_S`], for the
    /// heatmap (not in the summary).
    pub belief_trace: Vec<(f64, Vec<f64>)>,
    pub plan_latency_ms: Vec<f64>,
    /// (t, the robot's gap to its leader), s and m, after the decision.
    pub robot_gaps: Vec<(f64, f64)>,
    pub errors: Vec<String>,
    /// With several model families: the first observation after which one family
    /// held at least [`CONFIDENT_MASS`] of the belief.
    pub model_confident: Option<ModelReached>,
    /// The time of the first observation whose answer flagged the model's fit, s.
    pub first_fit_alarm_s: Option<f64>,
    /// The belief at [`Variant::sample_at`]'s times.
    pub samples: Vec<BeliefSample>,
    last: Option<BeliefSample>,
    variant: Variant,
}

/// A family's posterior mass that counts as having told the families apart.
pub const CONFIDENT_MASS: f64 = 0.9;

/// When one model family first reached [`CONFIDENT_MASS`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReached {
    pub model: String,
    /// s.
    pub t: f64,
}

impl CoaxRobot {
    /// Creates the session on the server. `human_min_gap` turns a `time_gap`
    /// estimate into a headway (s0 + T·v) for the gap manoeuvre.
    pub fn start(
        client: Client,
        runtime: Handle,
        config: &wire::SessionConfig,
        approach: Approach,
        plan: RobotPlan,
        human_min_gap: f64,
    ) -> Result<Self, coax_client::Error> {
        Self::start_with(
            client,
            runtime,
            config,
            approach,
            plan,
            human_min_gap,
            Variant::default(),
        )
    }

    /// [`CoaxRobot::start`] with a [`Variant`] of the robot.
    pub fn start_with(
        client: Client,
        runtime: Handle,
        config: &wire::SessionConfig,
        approach: Approach,
        plan: RobotPlan,
        human_min_gap: f64,
        variant: Variant,
    ) -> Result<Self, coax_client::Error> {
        let view = runtime.block_on(client.create_session(config))?;
        let p = &config.parameters[0];
        let grid: Vec<f64> = (0..p.count)
            .map(|k| {
                if p.count == 1 {
                    p.min
                } else {
                    p.min + k as f64 * (p.max - p.min) / (p.count - 1) as f64
                }
            })
            .collect();
        let parameter = serde_json::to_value(p.name)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let first_index = grid_indices(&view.hypotheses, &parameter, &grid);
        let sample = sample_of(
            0.0,
            &view.belief,
            &view.estimate,
            view.entropy,
            &parameter,
            &first_index,
            grid.len(),
        );
        let mut samples = Vec::new();
        if variant.sample_at.iter().any(|&s| s.abs() < 1e-9) {
            samples.push(sample.clone());
        }
        Ok(Self {
            client,
            runtime,
            session: view.id,
            approach,
            // Back to cruise gently: half the default gain.
            cruise: HoldSpeed {
                gain: 0.5,
                ..HoldSpeed::new(plan.cruise_speed)
            },
            plan,
            parameter,
            grid,
            first_index,
            hypotheses: view.hypotheses,
            human_min_gap,
            mode: Mode::Passive,
            step: 0,
            pending: None,
            stage_action: 0.0,
            steps_left_in_stage: 0,
            map_since: (0.0, f64::NAN),
            decision: None,
            gap_target: None,
            gap_wait: None,
            beliefs: vec![sample.clone()],
            belief_trace: vec![(sample.t, sample.belief.clone())],
            plan_latency_ms: Vec::new(),
            robot_gaps: Vec::new(),
            errors: Vec::new(),
            model_confident: None,
            first_fit_alarm_s: None,
            samples,
            last: Some(sample),
            variant,
        })
    }

    pub fn session_id(&self) -> &str {
        &self.session
    }

    pub fn decision(&self) -> Option<&Decision> {
        self.decision.as_ref()
    }

    /// Deletes the session.
    pub fn finish(self) -> Result<(), coax_client::Error> {
        self.runtime
            .block_on(self.client.delete_session(&self.session))
    }

    /// Sends the observation of the step just taken.
    fn report(&mut self, t: f64, world: &World) {
        let Some(before) = self.pending.take() else {
            return;
        };
        let (Some(robot), Some(human)) = (world.robot(), world.human()) else {
            return;
        };
        let observation = wire::Observation {
            step: self.step,
            state: traffic_state(&before),
            robot_action: robot.a,
            human_action: human.a,
        };
        self.step += 1;
        match self
            .runtime
            .block_on(self.client.observe(&self.session, &observation))
        {
            Ok(r) => {
                let s = sample_of(
                    t,
                    &r.belief,
                    &r.estimate,
                    r.entropy,
                    &self.parameter,
                    &self.first_index,
                    self.grid.len(),
                );
                if s.map != self.map_since.1 {
                    self.map_since = (t, s.map);
                }
                if self.first_fit_alarm_s.is_none() && r.estimate.fit.flagged {
                    self.first_fit_alarm_s = Some(t);
                }
                if self.model_confident.is_none() && s.models.len() > 1 {
                    if let Some((model, _)) =
                        s.models.iter().find(|(_, &mass)| mass >= CONFIDENT_MASS)
                    {
                        self.model_confident = Some(ModelReached {
                            model: model.clone(),
                            t,
                        });
                    }
                }
                let every = (SNAPSHOT_EVERY_S / world.dt()).round().max(1.0) as u64;
                if world.steps() % every == 0 {
                    self.beliefs.push(s.clone());
                }
                let every = (TRACE_EVERY_S / world.dt()).round().max(1.0) as u64;
                if world.steps() % every == 0 {
                    self.belief_trace.push((t, s.belief.clone()));
                }
                let half = 0.5 * world.dt();
                if self
                    .variant
                    .sample_at
                    .iter()
                    .any(|&at| (at - t).abs() < half)
                {
                    self.samples.push(s.clone());
                }
                self.last = Some(s);
            }
            Err(e) => self.errors.push(format!("t = {t:.1} s: observation: {e}")),
        }
    }

    /// The mode for time `t` before the decision.
    fn gathering_mode(&self, t: f64) -> Mode {
        let s = self.plan.schedule;
        let cycle = s.passive_s + s.probe_s;
        match self.approach {
            Approach::Passive => Mode::Passive,
            Approach::Active if t % cycle < s.passive_s - 1e-9 => Mode::Passive,
            Approach::Active => Mode::Probe,
        }
    }

    fn converged(&self, t: f64) -> bool {
        let s = self.plan.schedule;
        let Some(last) = &self.last else { return false };
        let k = self
            .grid
            .iter()
            .position(|g| (g - last.map).abs() < 1e-9)
            .unwrap_or(0);
        t - self.map_since.0 >= s.stable_s && last.belief[k] >= s.stable_mass
    }

    fn decide(&mut self, t: f64, world: &World) {
        let last = self.last.clone().expect("a belief exists from the start");
        let rule = self.plan.decision;
        let (mut p_influence, mut stakes) = (None, None);
        let (manoeuvre, bound, gap_target) = match self.plan.manoeuvre {
            Manoeuvre::Block {
                cutoff,
                block_speed,
                target_lane,
                ..
            } => match (self.variant.decide_from, rule) {
                (Some(value), _) => (value >= cutoff, value, None),
                (None, DecisionRule::Point) => (last.map >= cutoff, last.map, None),
                (None, DecisionRule::Belief) => {
                    let p = mass_at_least(&self.grid, &last.belief, cutoff);
                    let s = block_stakes(world, self.plan.cruise_speed, block_speed, target_lane);
                    p_influence = Some(p);
                    stakes = Some(s);
                    (block_pays(p, s), last.map, None)
                }
            },
            Manoeuvre::OpenGap {
                quantile, margin_m, ..
            } => {
                let bound = self.variant.decide_from.unwrap_or_else(|| match rule {
                    DecisionRule::Point => last.map,
                    DecisionRule::Belief => quantile_of(&self.grid, &last.belief, quantile),
                });
                // A time gap becomes a headway at the cruise speed: s0 + T·v.
                let v = self.plan.cruise_speed;
                let headway = if self.parameter == "time_gap" {
                    self.human_min_gap + bound * v
                } else {
                    bound
                };
                (true, bound, Some(headway + margin_m))
            }
        };
        let manoeuvre = manoeuvre || self.variant.always_influence;
        self.gap_target = gap_target;
        self.decision = Some(Decision {
            t,
            map: last.map,
            mean: last.mean,
            entropy: last.entropy,
            bound,
            manoeuvre,
            gap_target_m: gap_target,
            rule,
            p_influence,
            stakes,
            belief: last.belief,
            joint: last.joint,
            estimate: last.estimate,
            robot_lead_m: world
                .robot()
                .zip(world.human())
                .map(|(r, h)| r.x - r.length - h.x),
        });
        self.mode = if manoeuvre { Mode::Wait } else { Mode::Cruise };
    }

    /// Whether the manoeuvre's moment has come (scenario 1: the gap is alongside).
    fn manoeuvre_ready(&self, world: &World) -> bool {
        match self.plan.manoeuvre {
            Manoeuvre::Block {
                target_lane,
                alongside_m,
                ..
            } => match (world.widest_gap(target_lane), world.human()) {
                (Some(gap), Some(h)) => (gap.middle() - h.x).abs() <= alongside_m,
                _ => false,
            },
            Manoeuvre::OpenGap { .. } => true,
        }
    }

    fn plan_request(&self, world: &World, mode: wire::PlanMode) -> wire::PlanRequest {
        let s = self.plan.schedule;
        let (information, objective, estimate) = match mode {
            wire::PlanMode::Probe => (Some(wire::Information::Jsd), None, None),
            wire::PlanMode::Influence => (
                None,
                Some(self.influence_objective(world)),
                Some(self.plan.estimate),
            ),
        };
        wire::PlanRequest {
            mode,
            state: traffic_state(world.vehicles()),
            horizon: s.horizon,
            hold: s.hold,
            solver: wire::Solver::Dp,
            safety_weight: self.plan.safety_weight,
            information,
            objective,
            estimate,
            robot_speed: None,
        }
    }

    fn influence_objective(&self, world: &World) -> BTreeMap<wire::Feature, wire::FeatureTarget> {
        let target = |target: f64, weight: f64| wire::FeatureTarget { target, weight };
        let mut o = BTreeMap::new();
        match self.plan.manoeuvre {
            Manoeuvre::Block { block_speed, .. } => {
                o.insert(wire::Feature::RobotSpeed, target(block_speed, 1.0));
            }
            Manoeuvre::OpenGap {
                open_speed,
                target_lane,
                ..
            } => {
                // In the target lane, hold the gap at its target and the leader's
                // speed; before, slow down until the robot may change in.
                let in_lane = world.robot().is_some_and(|r| r.lane == target_lane);
                match (in_lane, world.leader_of(ROBOT_ID)) {
                    (true, Some(leader)) => {
                        let gap = self.gap_target.unwrap_or(0.0);
                        o.insert(wire::Feature::RobotGap, target(gap, GAP_WEIGHT));
                        o.insert(wire::Feature::RobotSpeed, target(leader.v, 1.0));
                    }
                    (true, None) => {
                        o.insert(
                            wire::Feature::RobotSpeed,
                            target(self.plan.cruise_speed, 1.0),
                        );
                    }
                    (false, _) => {
                        o.insert(wire::Feature::RobotSpeed, target(open_speed, 1.0));
                    }
                }
            }
        }
        o.insert(wire::Feature::RobotAccel, target(0.0, 0.1));
        o
    }

    /// The first action of a fresh plan, or [`Self::follow`]'s if planning failed.
    fn replan(&mut self, t: f64, world: &World, mode: wire::PlanMode) -> f64 {
        let request = self.plan_request(world, mode);
        let started = Instant::now();
        let answer = self
            .runtime
            .block_on(self.client.plan(&self.session, &request));
        self.plan_latency_ms
            .push(started.elapsed().as_secs_f64() * 1e3);
        match answer {
            Ok(plan) => plan.action,
            Err(e) => {
                // No plan (e.g. none is feasible): drive as the IDM driver of
                // `follow`, which brakes for the vehicle ahead, rather than merely
                // holding speed into it.
                self.errors.push(format!("t = {t:.1} s: plan: {e}"));
                self.follow(world)
            }
        }
    }

    /// Between plans after the decision the robot drives as an IDM driver toward
    /// the cruise speed, so that it never runs into a vehicle that has just merged
    /// in front of it. This is how the robot drives, so it uses the robot's IDM
    /// (`coax::model`, `docs/model.md` §2.4), not the world's [`crate::idm`]: only
    /// the world must stay independent of the robot's model. (For δ = 4 the two
    /// agree to a couple of ulp, not bit for bit: switching would move the paper
    /// runs' trajectories in their last digits.)
    fn follow(&self, world: &World) -> f64 {
        let Some(robot) = world.robot() else {
            return 0.0;
        };
        let idm = self.follow_idm();
        let lead = world.leader_of(ROBOT_ID).map(|l| (l.gap, l.v));
        idm.acceleration(robot.v, lead)
            .min(self.cruise.accel(robot.v).max(0.0))
    }

    /// The IDM the robot drives by between plans: the model's, toward the cruise speed.
    fn follow_idm(&self) -> coax::model::IdmParams {
        coax::model::IdmParams {
            v0: self.plan.cruise_speed,
            ..coax::model::IdmParams::default()
        }
    }

    /// Whether the robot may change into `lane` now: MOBIL's safety criterion applied
    /// to itself, i.e. driving as [`Self::follow`] behind its new leader it need not
    /// brake harder than the world's `safe_braking`. The world only checks that the
    /// gaps are not below the minimum, which a robot much faster than the target
    /// lane's traffic (after a random or excited gathering phase) can meet and still
    /// run into its new leader.
    fn may_change_into(&self, world: &World, lane: i32) -> bool {
        let Some(robot) = world.robot() else {
            return false;
        };
        let vehicles = world.vehicles();
        let lead = crate::road::leader_among(world.road(), vehicles, lane, robot.x, |j| {
            vehicles[j].lane == lane && vehicles[j].id != ROBOT_ID
        });
        let idm = self.follow_idm();
        idm.acceleration(robot.v, lead.map(|l| (l.gap, l.v)))
            >= -world.lane_changing().mobil.safe_braking
    }

    /// The gap manoeuvre's wait (see [`Manoeuvre::OpenGap`]): while the gap is at its
    /// target, the clock runs from the last time the human gained 1 m on the robot;
    /// after `wait_s` the target grows by `widen_m`.
    fn widen_if_untaken(&mut self, t: f64, world: &World, lane: i32, wait_s: f64, widen_m: f64) {
        let (Some(r), Some(h), Some(gap)) = (world.robot(), world.human(), self.gap_target) else {
            return;
        };
        let at_target = r.lane == lane
            && world
                .leader_of(ROBOT_ID)
                .is_some_and(|l| l.gap >= gap - GAP_TOLERANCE_M);
        if !at_target {
            return;
        }
        // The human's rear ahead of the robot's front, m.
        let lead = h.x - h.length - r.x;
        match self.gap_wait {
            Some((_, since)) if lead >= since + 1.0 => self.gap_wait = Some((t, lead)),
            Some((start, _)) if t - start >= wait_s - 1e-9 => {
                self.gap_target = Some(gap + widen_m);
                self.gap_wait = None;
            }
            Some(_) => {}
            None => self.gap_wait = Some((t, lead)),
        }
    }

    /// Whether a vehicle of `lane` is ahead of the robot.
    fn has_leader_in(world: &World, lane: i32) -> bool {
        let Some(robot) = world.robot() else {
            return false;
        };
        let vehicles = world.vehicles();
        crate::road::leader_among(world.road(), vehicles, lane, robot.x, |j| {
            vehicles[j].lane == lane && vehicles[j].id != ROBOT_ID
        })
        .is_some_and(|l| matches!(l.ahead, crate::road::Ahead::Vehicle(_)))
    }

    fn human_changed_lane(world: &World, lane: i32) -> bool {
        world.human().is_some_and(|h| h.lane == lane)
    }
}

impl RobotController for CoaxRobot {
    fn act(&mut self, t: f64, world: &World) -> RobotCommand {
        self.report(t, world);
        let schedule = self.plan.schedule;
        if self.decision.is_none() {
            let due = match self.variant.decide_at_s {
                Some(at) => t >= at - 1e-9,
                None => {
                    t >= schedule.decide_max_s - 1e-9
                        || (t >= schedule.decide_min_s - 1e-9 && self.converged(t))
                }
            };
            if due {
                self.decide(t, world);
            } else {
                let mode = self.gathering_mode(t);
                if mode != self.mode {
                    self.steps_left_in_stage = 0;
                }
                self.mode = mode;
            }
        }
        if self.mode == Mode::Wait && self.manoeuvre_ready(world) {
            self.mode = Mode::Influence;
            self.steps_left_in_stage = 0;
        }
        let mut change_lane = None;
        if self.mode == Mode::Influence {
            match self.plan.manoeuvre {
                Manoeuvre::Block { target_lane, .. } => {
                    if Self::human_changed_lane(world, target_lane) {
                        self.mode = Mode::Cruise;
                    }
                }
                Manoeuvre::OpenGap {
                    target_lane,
                    wait_s,
                    widen_m,
                    ..
                } => {
                    // Only behind a leader of the target lane: a robot ahead of the
                    // whole stream would hold no gap (it drops back in its lane
                    // until the stream's front has passed it).
                    if world.robot().is_some_and(|r| r.lane != target_lane)
                        && Self::has_leader_in(world, target_lane)
                        && self.may_change_into(world, target_lane)
                    {
                        change_lane = Some(target_lane);
                    }
                    if Self::human_changed_lane(world, target_lane) {
                        self.mode = Mode::Cruise;
                    } else {
                        self.widen_if_untaken(t, world, target_lane, wait_s, widen_m);
                    }
                }
            }
        }

        let robot_v = world.robot().map_or(0.0, |r| r.v);
        let hold_current =
            self.approach == Approach::Active && schedule.passive_hold == PassiveHold::Current;
        let gathering = self.decision.is_none();
        let accel = match self.variant.gather.as_mut() {
            Some(rule) if gathering && self.mode == Mode::Passive => {
                rule.accel(t, robot_v, world.dt())
            }
            _ => self.command(self.mode, hold_current, t, robot_v, world),
        };
        let accel = match self.variant.band {
            Some(band) if gathering => band.clamp(accel, robot_v, world.dt()),
            _ => accel,
        };
        if self.decision.is_some() {
            if let Some(leader) = world.leader_of(ROBOT_ID) {
                self.robot_gaps.push((t, leader.gap));
            }
        }
        self.pending = Some(world.vehicles().to_vec());
        RobotCommand { accel, change_lane }
    }

    fn notes(&self) -> Notes {
        Notes {
            entropy: self.last.as_ref().map(|s| s.entropy),
            map: self.last.as_ref().map(|s| s.map),
            mean: self.last.as_ref().map(|s| s.mean),
            mode: Some(self.mode.name().to_string()),
        }
    }
}

impl CoaxRobot {
    /// The acceleration of the paper's robot in `mode` at time `t`.
    fn command(
        &mut self,
        mode: Mode,
        hold_current: bool,
        t: f64,
        robot_v: f64,
        world: &World,
    ) -> f64 {
        let schedule = self.plan.schedule;
        match mode {
            Mode::Passive if hold_current => 0.0,
            Mode::Passive => self.cruise.accel(robot_v),
            Mode::Wait | Mode::Cruise => self.follow(world),
            Mode::Probe | Mode::Influence => {
                if self.steps_left_in_stage == 0 {
                    let kind = if self.mode == Mode::Probe {
                        wire::PlanMode::Probe
                    } else {
                        wire::PlanMode::Influence
                    };
                    self.stage_action = self.replan(t, world, kind);
                    self.steps_left_in_stage = schedule.hold;
                }
                self.steps_left_in_stage -= 1;
                self.stage_action
            }
        }
    }
}

/// The world's vehicles as the server's state.
pub fn traffic_state(vehicles: &[Vehicle]) -> wire::TrafficState {
    wire::TrafficState {
        vehicles: vehicles
            .iter()
            .map(|v| wire::VehicleState {
                id: match v.id {
                    ROBOT_ID => "robot".to_string(),
                    HUMAN_ID => "human".to_string(),
                    id => format!("bg{id}"),
                },
                role: match v.class {
                    VehicleClass::Robot => wire::VehicleRole::Robot,
                    VehicleClass::Human => wire::VehicleRole::Human,
                    VehicleClass::Background => wire::VehicleRole::Background,
                },
                lane: i64::from(v.lane),
                x: v.x,
                v: v.v,
                length: v.length,
            })
            .collect(),
    }
}

/// Per hypothesis, the index of the grid value nearest its value of `parameter`.
fn grid_indices(hypotheses: &[wire::Hypothesis], parameter: &str, grid: &[f64]) -> Vec<usize> {
    hypotheses
        .iter()
        .map(|h| {
            let v = h.values.get(parameter).copied().unwrap_or(f64::NAN);
            (0..grid.len())
                .min_by(|&a, &b| (grid[a] - v).abs().total_cmp(&(grid[b] - v).abs()))
                .unwrap_or(0)
        })
        .collect()
}

fn sample_of(
    t: f64,
    belief: &[f64],
    estimate: &wire::Estimate,
    entropy: f64,
    parameter: &str,
    first_index: &[usize],
    grid_len: usize,
) -> BeliefSample {
    // The first parameter's marginal: each hypothesis's mass to its grid value.
    let mut marginal = vec![0.0; grid_len];
    for (&k, b) in first_index.iter().zip(belief) {
        marginal[k] += b;
    }
    BeliefSample {
        t,
        belief: marginal,
        joint: belief.to_vec(),
        map: estimate.map.get(parameter).copied().unwrap_or(f64::NAN),
        mean: estimate.mean.get(parameter).copied().unwrap_or(f64::NAN),
        entropy,
        models: estimate.models.clone(),
        estimate: estimate.clone(),
    }
}

/// The smallest grid value whose cumulative probability reaches `q`.
pub fn quantile_of(grid: &[f64], belief: &[f64], q: f64) -> f64 {
    let mut cumulative = 0.0;
    for (g, b) in grid.iter().zip(belief) {
        cumulative += b;
        if cumulative >= q - 1e-12 {
            return *g;
        }
    }
    *grid.last().expect("a grid has a value")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_expected_cost_rule_influences_iff_p_gain_beats_the_rest_times_cost() {
        let stakes = Stakes {
            gain: 4.0,
            cost: 6.0,
        };
        // 0.7·4 = 2.8 > 0.3·6 = 1.8; 0.55·4 = 2.2 < 0.45·6 = 2.7; the paper's
        // stakes break even at P = 0.6.
        assert!(block_pays(0.7, stakes));
        assert!(!block_pays(0.55, stakes));
        assert!(!block_pays(0.6, stakes));
        assert!(block_pays(0.61, stakes));
        // A MAP at the cutoff holding 0.4 of the mass, the rest below: the point
        // rule influences, the belief rule does not (P = 0.4).
        let grid = [20.0, 21.0, 22.0, 23.0, 24.0];
        let belief = [0.2, 0.2, 0.2, 0.4, 0.0];
        assert!((mass_at_least(&grid, &belief, 23.0) - 0.4).abs() < 1e-12);
        assert!(!block_pays(mass_at_least(&grid, &belief, 23.0), stakes));
    }

    #[test]
    fn scenario_1s_stakes_are_the_fast_lanes_speed_gain_and_the_blocks_speed_loss() {
        let world = crate::scenario::ScenarioConfig::scenario1()
            .build()
            .unwrap();
        // Lane 1 at 24 m/s, the robot cruising at 20: gain 4; the robot and the
        // human held at 17 instead of 20: cost 3 + 3.
        let s = block_stakes(&world, 20.0, 17.0, 1);
        assert!((s.gain - 4.0).abs() < 1e-9, "{s:?}");
        assert!((s.cost - 6.0).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn the_stakes_do_not_depend_on_how_fast_the_gathering_left_the_human() {
        let scenario = crate::scenario::ScenarioConfig::scenario1();
        let before = block_stakes(&scenario.build().unwrap(), 20.0, 17.0, 1);
        // A probing robot sped the human up to 25 m/s, faster than the inner lane:
        // the gain of a block is still the inner lane over the cruise speed.
        let mut fast = scenario.clone();
        fast.human.v = 25.0;
        let world = fast.build().unwrap();
        assert_eq!(world.human().map(|h| h.v), Some(25.0));
        assert_eq!(block_stakes(&world, 20.0, 17.0, 1), before);
    }

    #[test]
    fn the_quantile_is_the_first_grid_value_reaching_the_mass() {
        let grid = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_of(&grid, &[0.1, 0.5, 0.3, 0.1], 0.9), 3.0);
        assert_eq!(quantile_of(&grid, &[0.1, 0.5, 0.3, 0.1], 0.5), 2.0);
        assert_eq!(quantile_of(&grid, &[0.0, 0.0, 0.0, 1.0], 0.9), 4.0);
    }
}
