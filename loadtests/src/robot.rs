//! One goose user is one robot: it creates a session, drives its [`World`] and posts
//! an observation per step, now and then asks for a plan and reads its belief, and
//! at the end checks that the server holds exactly the steps it acknowledged, then
//! deletes the session.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use coax_client::wire::{
    self, EstimateKind, Feature, FeatureTarget, Information, ObservationResponse, PlanMode,
    PlanRequest, PlanResponse, SessionConfig, SessionView, Solver,
};
use goose::metrics::GooseRequestMetric;
use goose::prelude::*;
use serde::Serialize;

use crate::stats::{Endpoint, Stats};
use crate::world::World;

/// How robots send their steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pacing {
    /// One step per `1/step_hz` of wall-clock time (10 Hz: simulated time is real time).
    Paced,
    /// Each robot sends its next step as soon as the last one is answered.
    Unpaced,
}

/// What every robot of the fleet does, from the command line.
#[derive(Debug, Clone, Serialize)]
pub struct FleetPlan {
    pub pacing: Pacing,
    /// Steps per second of wall-clock time per robot, when paced.
    pub step_hz: f64,
    /// Plans per second over the whole fleet.
    pub plans_per_s: f64,
    /// Share of plans that are `probe` (the rest `influence`), 0–1.
    pub probe_share: f64,
    /// Stages K of every plan.
    pub plan_horizon: u64,
    /// Steps each stage's action is held.
    pub plan_hold: u64,
    /// A robot reads its session every this many steps (0: only at the end).
    pub read_every: u64,
    /// Each robot reads its session's event stream.
    pub streams: bool,
    /// |Φ|: the desired_velocity grid's size.
    pub hypotheses: u64,
    /// Robots in the fleet: the steady window starts once each has its session.
    #[serde(skip)]
    pub users: u64,
    /// Sent as `Authorization: Bearer` on every request; never written to a report.
    #[serde(skip)]
    pub api_key: Option<String>,
}

impl FleetPlan {
    /// The session every robot creates: desired_velocity on 0–36 m/s in
    /// `hypotheses` values, every other field the server's default.
    pub fn session_config(&self) -> SessionConfig {
        SessionConfig {
            dt: crate::world::DT,
            parameters: vec![wire::ParameterGrid {
                name: wire::ParameterName::DesiredVelocity,
                min: 0.0,
                max: 36.0,
                count: self.hypotheses,
                scale: Default::default(),
            }],
            human: Default::default(),
            robot: Default::default(),
            background: Default::default(),
            belief: Default::default(),
        }
    }
}

/// The checks made inside the load; each non-zero failure count fails the run.
#[derive(Debug, Default)]
pub struct Checks {
    pub sessions_created: AtomicU64,
    pub create_failures: AtomicU64,
    /// Observations answered 200 with the step that was sent and `applied: 1`.
    pub observations_acked: AtomicU64,
    /// Observations answered 200 with another step, or not applied.
    pub wrong_acks: AtomicU64,
    /// The first wrong acknowledgement's body (truncated), to see what went wrong.
    pub first_wrong_ack: OnceLock<String>,
    /// Reads during the run whose `steps` was not what the robot had acknowledged.
    pub read_mismatches: AtomicU64,
    /// Sessions whose final step count was checked.
    pub sessions_checked: AtomicU64,
    /// Acknowledged steps that the server no longer holds.
    pub lost_updates: AtomicU64,
    /// Steps the server holds beyond what was sent.
    pub doubled_updates: AtomicU64,
    /// Paced steps that started more than one period late (the generator fell behind).
    pub late_steps: AtomicU64,
    pub plans: AtomicU64,
    /// Event streams answered 200 (`--streams`).
    pub streams_opened: AtomicU64,
    /// Event streams refused or broken before their session's `end`.
    pub stream_failures: AtomicU64,
    /// `observation` events read from the streams.
    pub stream_observations: AtomicU64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ChecksSummary {
    pub sessions_created: u64,
    pub create_failures: u64,
    pub observations_acked: u64,
    pub wrong_acks: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_wrong_ack: Option<String>,
    pub read_mismatches: u64,
    pub sessions_checked: u64,
    pub lost_updates: u64,
    pub doubled_updates: u64,
    pub late_steps: u64,
    pub plans: u64,
    pub streams_opened: u64,
    pub stream_failures: u64,
    pub stream_observations: u64,
}

impl Checks {
    pub fn summary(&self) -> ChecksSummary {
        let n = |a: &AtomicU64| a.load(Ordering::Relaxed);
        ChecksSummary {
            sessions_created: n(&self.sessions_created),
            create_failures: n(&self.create_failures),
            observations_acked: n(&self.observations_acked),
            wrong_acks: n(&self.wrong_acks),
            first_wrong_ack: self.first_wrong_ack.get().cloned(),
            read_mismatches: n(&self.read_mismatches),
            sessions_checked: n(&self.sessions_checked),
            lost_updates: n(&self.lost_updates),
            doubled_updates: n(&self.doubled_updates),
            late_steps: n(&self.late_steps),
            plans: n(&self.plans),
            streams_opened: n(&self.streams_opened),
            stream_failures: n(&self.stream_failures),
            stream_observations: n(&self.stream_observations),
        }
    }
}

impl ChecksSummary {
    /// Whether every check passed (late steps are reported, not failed on).
    pub fn passed(&self) -> bool {
        self.create_failures == 0
            && self.stream_failures == 0
            && self.wrong_acks == 0
            && self.read_mismatches == 0
            && self.lost_updates == 0
            && self.doubled_updates == 0
            && self.sessions_checked == self.sessions_created
    }
}

/// What all robots share.
pub struct Fleet {
    pub plan: FleetPlan,
    config: SessionConfig,
    started: Instant,
    ordinals: AtomicU64,
    /// Robots done with their `create` (successfully or not).
    created: AtomicU64,
    /// When the last robot had created its session: the steady window's start.
    all_created: OnceLock<Instant>,
    plans_taken: AtomicU64,
    /// When the first robot began its final check: the steady window's end.
    stopping: OnceLock<Instant>,
    pub stats: Stats,
    pub checks: Checks,
    /// The event streams' client (`--streams`): goose's own records whole requests.
    streams: reqwest::Client,
}

static FLEET: OnceLock<Arc<Fleet>> = OnceLock::new();

impl Fleet {
    /// Sets up the one fleet of this process; the attack starts now.
    pub fn install(plan: FleetPlan) -> Arc<Fleet> {
        let fleet = Arc::new(Fleet {
            config: plan.session_config(),
            plan,
            started: Instant::now(),
            ordinals: AtomicU64::new(0),
            created: AtomicU64::new(0),
            all_created: OnceLock::new(),
            plans_taken: AtomicU64::new(0),
            stopping: OnceLock::new(),
            stats: Stats::default(),
            checks: Checks::default(),
            streams: reqwest::Client::new(),
        });
        assert!(
            FLEET.set(Arc::clone(&fleet)).is_ok(),
            "one fleet per process"
        );
        fleet
    }

    fn get() -> &'static Fleet {
        FLEET.get().expect("Fleet::install runs before the attack")
    }

    /// The steady window: from the moment every robot has its session to the first
    /// final check (`None` when some robot never got as far as creating one).
    pub fn steady_window(&self) -> Option<(Instant, Instant)> {
        let from = *self.all_created.get()?;
        let to = self.stopping.get().copied().unwrap_or_else(Instant::now);
        Some((from, to.max(from)))
    }

    fn is_steady(&self) -> bool {
        self.all_created.get().is_some() && self.stopping.get().is_none()
    }

    fn created_one(&self) {
        if self.created.fetch_add(1, Ordering::Relaxed) + 1 == self.plan.users {
            let _ = self.all_created.set(Instant::now());
        }
    }

    /// Takes a plan ticket if the fleet-wide rate allows one now: tickets are issued
    /// at `plans_per_s` since the start, at most one second's worth banked.
    fn take_plan_ticket(&self) -> Option<u64> {
        if self.plan.plans_per_s <= 0.0 {
            return None;
        }
        let issued = (self.started.elapsed().as_secs_f64() * self.plan.plans_per_s) as u64;
        let floor = issued.saturating_sub(self.plan.plans_per_s.ceil() as u64);
        let mut taken = self.plans_taken.load(Ordering::Relaxed);
        loop {
            if taken >= issued {
                return None;
            }
            let next = taken.max(floor) + 1;
            match self.plans_taken.compare_exchange_weak(
                taken,
                next,
                Ordering::Relaxed,
                Ordering::Relaxed,
            ) {
                Ok(_) => return Some(next),
                Err(now) => taken = now,
            }
        }
    }
}

/// One robot's state between steps.
struct Robot {
    id: String,
    world: World,
    /// Observations answered 200 with the step sent.
    acked: u64,
    /// Observations whose fate is unknown (no answer, or 5xx): the server may or may
    /// not have applied them.
    uncertain: u64,
    next_step: u64,
    /// The action of the last plan, applied at the next step.
    planned_action: Option<f64>,
    /// When the next paced step is due.
    due: Instant,
}

/// goose's session data: the robot, taken out while a transaction awaits requests.
struct RobotSlot(Option<Robot>);

/// The goose scenario of one robot.
pub fn scenario() -> Scenario {
    scenario!("robot")
        .register_transaction(
            Transaction::new(Arc::new(|u| Box::pin(create(u))))
                .set_name("create")
                .set_on_start(),
        )
        .register_transaction(Transaction::new(Arc::new(|u| Box::pin(step(u)))).set_name("step"))
        .register_transaction(
            Transaction::new(Arc::new(|u| Box::pin(finish(u))))
                .set_name("finish")
                .set_on_stop(),
        )
}

/// A request's outcome.
struct Answer {
    status: Option<u16>,
    body: String,
    request: GooseRequestMetric,
}

impl Answer {
    fn json<T: serde::de::DeserializeOwned>(&self) -> Option<T> {
        serde_json::from_str(&self.body).ok()
    }
}

/// Sends one request through goose (which records it under `endpoint`'s name) and
/// times it to the end of its body.
async fn call<B: Serialize>(
    user: &mut GooseUser,
    endpoint: Endpoint,
    method: GooseMethod,
    path: &str,
    body: Option<&B>,
    expect: u16,
) -> Result<Answer, Box<TransactionError>> {
    let fleet = Fleet::get();
    let mut builder = user.get_request_builder(&method, path)?;
    if let Some(key) = &fleet.plan.api_key {
        builder = builder.bearer_auth(key);
    }
    if let Some(body) = body {
        builder = builder.json(body);
    }
    let request = GooseRequest::builder()
        .method(method)
        .path(path)
        .name(endpoint.name())
        .expect_status_code(expect)
        .set_request_builder(builder)
        .build();
    let steady = fleet.is_steady();
    let start = Instant::now();
    let goose = user.request(request).await?;
    let (status, body) = match goose.response {
        Ok(r) => {
            let status = r.status().as_u16();
            (Some(status), r.text().await.unwrap_or_default())
        }
        Err(_) => (None, String::new()),
    };
    let ok = status == Some(expect);
    fleet
        .stats
        .record(endpoint, status, ok, start.elapsed(), steady);
    Ok(Answer {
        status,
        body,
        request: goose.request,
    })
}

fn take_robot(user: &mut GooseUser) -> Option<Robot> {
    user.get_session_data_mut::<RobotSlot>()
        .and_then(|slot| slot.0.take())
}

fn put_robot(user: &mut GooseUser, robot: Robot) {
    user.set_session_data(RobotSlot(Some(robot)));
}

/// The golden ratio's fractional part: spreads robots' step phases evenly.
const PHASE_STEP: f64 = 0.618_033_988_749_895;

/// `POST /v1/sessions` (on start).
async fn create(user: &mut GooseUser) -> TransactionResult {
    let fleet = Fleet::get();
    let ordinal = fleet.ordinals.fetch_add(1, Ordering::Relaxed);
    let answer = call(
        user,
        Endpoint::Create,
        GooseMethod::Post,
        "/v1/sessions",
        Some(&fleet.config),
        201,
    )
    .await?;
    let Some(view) = answer
        .json::<SessionView>()
        .filter(|_| answer.status == Some(201))
    else {
        fleet.checks.create_failures.fetch_add(1, Ordering::Relaxed);
        user.set_session_data(RobotSlot(None));
        fleet.created_one();
        return Ok(());
    };
    fleet.created_one();
    fleet
        .checks
        .sessions_created
        .fetch_add(1, Ordering::Relaxed);
    if fleet.plan.streams {
        let url = format!("{}v1/sessions/{}/events", user.base_url, view.id);
        tokio::spawn(read_stream(fleet.streams.clone(), url));
    }
    let period = Duration::from_secs_f64(1.0 / fleet.plan.step_hz);
    let phase = (ordinal as f64 * PHASE_STEP).fract();
    put_robot(
        user,
        Robot {
            id: view.id,
            world: World::new(ordinal),
            acked: 0,
            uncertain: 0,
            next_step: 1,
            planned_action: None,
            due: Instant::now() + period.mul_f64(phase),
        },
    );
    Ok(())
}

/// Reads one event stream until its session's `end`, counting observation events.
async fn read_stream(client: reqwest::Client, url: String) {
    let checks = &Fleet::get().checks;
    let mut response = match client.get(&url).send().await {
        Ok(r) if r.status() == 200 => r,
        _ => {
            checks.stream_failures.fetch_add(1, Ordering::Relaxed);
            return;
        }
    };
    checks.streams_opened.fetch_add(1, Ordering::Relaxed);
    // The tail of the last chunk, so that a marker split across chunks counts once.
    let mut carry: Vec<u8> = Vec::new();
    const MARK: &[u8] = b"event: observation";
    const END: &[u8] = b"event: end";
    let mark = memchr::memmem::Finder::new(MARK);
    let end = memchr::memmem::Finder::new(END);
    let mut ended = false;
    loop {
        match response.chunk().await {
            Ok(Some(chunk)) => {
                carry.extend_from_slice(&chunk);
                let count = mark.find_iter(&carry).count();
                checks
                    .stream_observations
                    .fetch_add(count as u64, Ordering::Relaxed);
                ended |= end.find(&carry).is_some();
                let keep = carry.len().min(MARK.len() - 1);
                carry.drain(..carry.len() - keep);
            }
            Ok(None) if ended => return,
            Ok(None) | Err(_) => {
                checks.stream_failures.fetch_add(1, Ordering::Relaxed);
                return;
            }
        }
    }
}

/// One step: observe, maybe plan, maybe read.
async fn step(user: &mut GooseUser) -> TransactionResult {
    let fleet = Fleet::get();
    let Some(mut robot) = take_robot(user) else {
        // No session (its creation failed): idle until the run ends.
        tokio::time::sleep(Duration::from_millis(100)).await;
        return Ok(());
    };
    let result = drive(user, fleet, &mut robot).await;
    put_robot(user, robot);
    result
}

async fn drive(user: &mut GooseUser, fleet: &Fleet, robot: &mut Robot) -> TransactionResult {
    if fleet.plan.pacing == Pacing::Paced {
        let period = Duration::from_secs_f64(1.0 / fleet.plan.step_hz);
        tokio::time::sleep_until(robot.due.into()).await;
        let now = Instant::now();
        robot.due += period;
        if robot.due + period < now {
            // More than a period behind: count it, and do not burst to catch up.
            fleet.checks.late_steps.fetch_add(1, Ordering::Relaxed);
            robot.due = now + period;
        }
    }

    let action = robot
        .planned_action
        .take()
        .unwrap_or_else(|| robot.world.robot_default_action());
    let step = robot.next_step;
    robot.next_step += 1;
    let observation = robot.world.advance(step, action);
    let path = format!("/v1/sessions/{}/observations", robot.id);
    let mut answer = call(
        user,
        Endpoint::Observe,
        GooseMethod::Post,
        &path,
        Some(&observation),
        200,
    )
    .await?;
    match (answer.status, answer.json::<ObservationResponse>()) {
        (Some(200), Some(ack)) if ack.step == step && ack.applied == 1 => {
            robot.acked += 1;
            fleet
                .checks
                .observations_acked
                .fetch_add(1, Ordering::Relaxed);
        }
        (Some(200), _) => {
            fleet.checks.wrong_acks.fetch_add(1, Ordering::Relaxed);
            let _ = fleet.checks.first_wrong_ack.get_or_init(|| {
                // The end of the body: the belief's numbers come first and are long.
                let n = answer.body.chars().count();
                let tail: String = answer.body.chars().skip(n.saturating_sub(400)).collect();
                format!("step {step}: …{tail}")
            });
            robot.uncertain += 1;
            let _ = user.set_failure("wrong acknowledgement", &mut answer.request, None, None);
        }
        (None, _) | (Some(500..), _) => robot.uncertain += 1,
        _ => {}
    }

    if let Some(ticket) = fleet.take_plan_ticket() {
        plan(user, fleet, robot, ticket).await?;
    }

    let read_every = fleet.plan.read_every;
    if read_every > 0 && step % read_every == 0 {
        let path = format!("/v1/sessions/{}", robot.id);
        let answer = call::<()>(user, Endpoint::Read, GooseMethod::Get, &path, None, 200).await?;
        if let Some(view) = answer.json::<SessionView>() {
            if !(robot.acked..=robot.acked + robot.uncertain).contains(&view.steps) {
                fleet.checks.read_mismatches.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
    Ok(())
}

/// The plan every robot asks for: small (the fleet case), from the current state.
pub fn plan_request(plan: &FleetPlan, state: wire::TrafficState, probe: bool) -> PlanRequest {
    let influence = |f| {
        BTreeMap::from([(
            f,
            FeatureTarget {
                target: 18.0,
                weight: 1.0,
            },
        )])
    };
    PlanRequest {
        mode: if probe {
            PlanMode::Probe
        } else {
            PlanMode::Influence
        },
        state,
        horizon: plan.plan_horizon,
        hold: plan.plan_hold,
        solver: Solver::Dp,
        safety_weight: 1.0,
        information: probe.then_some(Information::Jsd),
        objective: (!probe).then(|| influence(Feature::HumanSpeed)),
        estimate: (!probe).then_some(EstimateKind::Map),
        robot_speed: None,
    }
}

/// Plan ticket `k` (from 1) is a probe when `k·share` crosses an integer, so that
/// any `n` consecutive tickets hold `n·share` probes, give or take one.
fn is_probe(ticket: u64, share: f64) -> bool {
    (ticket as f64 * share).floor() > ((ticket - 1) as f64 * share).floor()
}

async fn plan(
    user: &mut GooseUser,
    fleet: &Fleet,
    robot: &mut Robot,
    ticket: u64,
) -> TransactionResult {
    let probe = is_probe(ticket, fleet.plan.probe_share);
    let request = plan_request(&fleet.plan, robot.world.state(), probe);
    let path = format!("/v1/sessions/{}/plan", robot.id);
    let answer = call(
        user,
        Endpoint::Plan,
        GooseMethod::Post,
        &path,
        Some(&request),
        200,
    )
    .await?;
    fleet.checks.plans.fetch_add(1, Ordering::Relaxed);
    if let Some(plan) = answer.json::<PlanResponse>() {
        robot.planned_action = Some(plan.action);
    }
    Ok(())
}

/// On stop: the final check, then `DELETE`.
async fn finish(user: &mut GooseUser) -> TransactionResult {
    let fleet = Fleet::get();
    let _ = fleet.stopping.set(Instant::now());
    let Some(robot) = take_robot(user) else {
        return Ok(());
    };
    let path = format!("/v1/sessions/{}", robot.id);
    let answer = call::<()>(
        user,
        Endpoint::FinalRead,
        GooseMethod::Get,
        &path,
        None,
        200,
    )
    .await?;
    if let Some(view) = answer.json::<SessionView>() {
        fleet
            .checks
            .sessions_checked
            .fetch_add(1, Ordering::Relaxed);
        let held = view.steps;
        if held < robot.acked {
            fleet
                .checks
                .lost_updates
                .fetch_add(robot.acked - held, Ordering::Relaxed);
        } else if held > robot.acked + robot.uncertain {
            fleet
                .checks
                .doubled_updates
                .fetch_add(held - robot.acked - robot.uncertain, Ordering::Relaxed);
        }
    }
    call::<()>(
        user,
        Endpoint::Delete,
        GooseMethod::Delete,
        &path,
        None,
        204,
    )
    .await?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet_plan(probe_share: f64) -> FleetPlan {
        FleetPlan {
            pacing: Pacing::Paced,
            step_hz: 10.0,
            plans_per_s: 100.0,
            probe_share,
            plan_horizon: 3,
            plan_hold: 5,
            read_every: 50,
            streams: false,
            hypotheses: 30,
            users: 1,
            api_key: None,
        }
    }

    #[test]
    fn plan_tickets_are_probes_in_the_requested_share() {
        for share in [0.0, 0.25, 0.5, 0.9, 1.0] {
            let probes = (1..=1000).filter(|&k| is_probe(k, share)).count() as f64;
            assert!((probes - 1000.0 * share).abs() <= 1.0, "{share}: {probes}");
        }
    }

    #[test]
    fn plan_requests_carry_only_their_modes_fields_and_survive_the_wire() {
        let plan = fleet_plan(0.5);
        let state = World::new(3).state();
        let probe = plan_request(&plan, state.clone(), true);
        let influence = plan_request(&plan, state, false);
        assert_eq!((probe.horizon, probe.hold), (3, 5));
        assert!(probe.objective.is_none() && probe.estimate.is_none());
        assert_eq!(probe.information, Some(Information::Jsd));
        assert!(influence.information.is_none() && influence.objective.is_some());
        for request in [probe, influence] {
            let json = serde_json::to_string(&request).unwrap();
            assert_eq!(serde_json::from_str::<PlanRequest>(&json).unwrap(), request);
        }
    }

    #[test]
    fn the_session_config_is_a_thirty_value_desired_velocity_grid_with_defaults() {
        let config = fleet_plan(0.5).session_config();
        let json = serde_json::to_value(&config).unwrap();
        assert_eq!(json["parameters"][0]["name"], "desired_velocity");
        assert_eq!(json["parameters"][0]["count"], 30);
        let defaults: SessionConfig = serde_json::from_value(serde_json::json!({
            "parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]
        }))
        .unwrap();
        assert_eq!(config, defaults);
    }
}
