//! The [`Planner`]: a dedicated, named rayon pool, the pooled [`Workspace`]s of the
//! plans in flight, and the entry points [`Planner::plan`] and
//! [`Planner::evaluate`].

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use super::config::PlannerConfig;
use super::evaluate::{evaluate, Evaluation};
use super::plan_problem::PlanProblem;
use super::predict::predict;
use super::request::{Plan, PlanError, PlanInput};
use super::run::PreparedPlan;
use super::scratch::Workspace;
use super::solvers::Solvers;

/// Why a [`Planner`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum PlannerBuildError {
    /// The operating system refused the pool's threads.
    #[error("the planner's thread pool did not start: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}

/// The planner: owns its thread pool and scratch; `plan` may be called from many
/// threads at once (each call takes its own workspace).
pub struct Planner {
    pool: rayon::ThreadPool,
    config: PlannerConfig,
    /// Every listed solver, made with `config`.
    solvers: Solvers,
    workspaces: Mutex<Vec<Workspace>>,
    /// Plans being computed now ([`Planner::running`]).
    running: AtomicUsize,
}

impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner")
            .field("config", &self.config)
            .finish()
    }
}

/// A workspace taken from the planner's pool for one plan, its threads watching
/// the plan's stop flag; given back (watching nothing) when dropped, also when the
/// plan panicked: every buffer is overwritten before it is read.
struct Lease<'p> {
    planner: &'p Planner,
    ws: Workspace,
}

impl Drop for Lease<'_> {
    fn drop(&mut self) {
        let mut ws = std::mem::take(&mut self.ws);
        ws.threads.watch(None);
        self.planner.workspaces().push(ws);
    }
}

/// Counts one plan in [`Planner::running`] while it lives, also through a panic.
struct Running<'p>(&'p AtomicUsize);

impl<'p> Running<'p> {
    fn count(running: &'p AtomicUsize) -> Self {
        running.fetch_add(1, Ordering::Relaxed);
        Self(running)
    }
}

impl Drop for Running<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

impl Planner {
    /// A planner with its own pool of `config.threads` threads (at least one) named
    /// `coax-planner-{i}`.
    pub fn new(config: PlannerConfig) -> Result<Self, PlannerBuildError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads.max(1))
            .thread_name(|i| format!("coax-planner-{i}"))
            .build()?;
        Ok(Self {
            pool,
            solvers: Solvers::new(&config),
            config,
            workspaces: Mutex::new(Vec::new()),
            running: AtomicUsize::new(0),
        })
    }

    /// The settings the planner was built with.
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// The threads of the planner's pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Plans running now (past their preparation and check). They share the pool's
    /// threads (rayon interleaves their work), so more plans than threads may run.
    pub fn running(&self) -> usize {
        self.running.load(Ordering::Relaxed)
    }

    /// The idle workspaces. The lock is held only to push or pop, never across a
    /// panic, but a poisoned one is taken over all the same.
    fn workspaces(&self) -> std::sync::MutexGuard<'_, Vec<Workspace>> {
        self.workspaces
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// A workspace for one plan, its threads watching `stop`.
    fn lease(&self, stop: &Arc<AtomicBool>) -> Lease<'_> {
        let mut ws = self.workspaces().pop().unwrap_or_default();
        ws.threads.ensure(self.threads());
        ws.threads.watch(Some(stop));
        Lease { planner: self, ws }
    }

    /// The worst-case work of planning `input` (docs/planner.md, "Work budget"); a
    /// request over [`PlannerConfig::work_budget`] is refused.
    pub fn worst_case_work(&self, input: &PlanInput) -> f64 {
        PreparedPlan::new(input, &self.config, &self.solvers).worst_case_work()
    }

    /// Plans from `input` (`docs/model.md` §5). The returned `value`/`info_gain` are
    /// the exact objective of the returned actions; infeasible plans are never
    /// returned.
    pub fn plan(&self, input: &PlanInput) -> Result<Plan, PlanError> {
        self.plan_cancellable(input, &Arc::new(AtomicBool::new(false)))
    }

    /// [`Planner::plan`], abandoned with [`PlanError::Cancelled`] soon after `stop`
    /// is set: every rollout step checks it, so the plan's threads are free again
    /// within one step of the rollouts (|Φ|²·|U^H| utilities at most).
    pub fn plan_cancellable(
        &self,
        input: &PlanInput,
        stop: &Arc<AtomicBool>,
    ) -> Result<Plan, PlanError> {
        let prepared = self.prepare(input);
        prepared.check()?;
        self.run(&prepared, stop)
    }

    /// `input` made ready to check and run ([`PreparedPlan::new`]).
    pub(super) fn prepare<'a>(&'a self, input: &PlanInput<'a>) -> PreparedPlan<'a> {
        PreparedPlan::new(input, &self.config, &self.solvers)
    }

    /// Runs a checked `prepared` ([`Planner::plan_cancellable`]'s second half).
    pub(super) fn run(
        &self,
        prepared: &PreparedPlan,
        stop: &Arc<AtomicBool>,
    ) -> Result<Plan, PlanError> {
        let started = Instant::now();
        let _running = Running::count(&self.running);
        let result = {
            let mut lease = self.lease(stop);
            prepared.run(&self.pool, &mut lease.ws)
        };
        if stop.load(Ordering::Relaxed) {
            return Err(PlanError::Cancelled);
        }
        let found = result?;
        let input = prepared.input();
        let grid = &input.config.robot_actions;
        Ok(Plan {
            actions: found
                .actions
                .iter()
                .map(|&a| grid.value(a as usize))
                .collect(),
            value: found.evaluation.value,
            info_gain: found.evaluation.info_gain,
            safety_cost: found.evaluation.safety_cost,
            predicted: predict(input, &found.predicted, &found.actions),
            solver: input.spec.solver,
            nodes: found.nodes,
            micros: (prepared.preparation() + started.elapsed()).as_micros() as u64,
            search_micros: found.search_micros,
            search_rows: found.search_rows,
            exact_rows: found.exact_rows,
            branch_steps: found.branch_steps,
        })
    }

    /// The exact objective of the plan with action indices `actions` (on U^R) from
    /// `input`, whatever `input.spec.solver` says.
    pub fn evaluate(&self, input: &PlanInput, actions: &[usize]) -> Evaluation {
        evaluate(&PlanProblem::new(input, &self.config), actions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::Limits;
    use crate::model::{HumanParams, Role, SessionConfig, State, Vehicle};
    use crate::planner::request::{
        EstimateKind, Feature, FeatureTerm, Information, PlanMode, PlanSpec,
    };
    use crate::planner::{plan_problem, solvers, HeldPlan, PlanOrder, Solver};
    use crate::wire;

    fn car(role: Role, x: f64, v: f64) -> Vehicle {
        Vehicle {
            role,
            lane: 0,
            x,
            v,
            length: 5.0,
        }
    }

    /// A session of 4 hypotheses, and a state of a robot ahead of the human.
    fn session() -> (Arc<SessionConfig>, Vec<HumanParams>, State) {
        let config = wire::SessionConfig {
            dt: 0.1,
            parameters: vec![wire::ParameterGrid {
                name: wire::ParameterName::DesiredVelocity,
                min: 15.0,
                max: 30.0,
                count: 4,
                scale: Default::default(),
            }],
            human: Default::default(),
            robot: Default::default(),
            background: Default::default(),
            belief: Default::default(),
        }
        .validate(&Limits::default())
        .expect("a valid session");
        let hypotheses = config.hypotheses();
        let state = State::new(vec![
            car(Role::Robot, 130.0, 20.0),
            car(Role::Human, 100.0, 20.0),
        ])
        .expect("a valid state");
        (config, hypotheses, state)
    }

    /// A two-stage plan of `mode` by `solver`.
    fn spec(mode: PlanMode, solver: Solver) -> PlanSpec {
        PlanSpec {
            mode,
            horizon: 2,
            hold: 2,
            solver,
            safety_weight: 0.1,
            robot_speed: None,
        }
    }

    fn probe() -> PlanMode {
        PlanMode::Probe {
            information: Information::Jsd,
        }
    }

    #[test]
    fn a_plan_builds_its_problem_and_resolves_its_solver_once() {
        let (config, hypotheses, state) = session();
        let planner = Planner::new(PlannerConfig::from_limits(&Limits::default(), 1)).unwrap();
        let influence = PlanMode::Influence {
            objective: vec![FeatureTerm {
                feature: Feature::HumanSpeed,
                target: 25.0,
                weight: 1.0,
            }],
            estimate: EstimateKind::Map,
        };
        for mode in [probe(), influence] {
            for solver in [Solver::Dp, Solver::Exhaustive] {
                let spec = spec(mode.clone(), solver);
                let input = PlanInput {
                    config: &config,
                    hypotheses: &hypotheses,
                    belief: &config.prior,
                    evidence_weight: 1.0,
                    state: &state,
                    spec: &spec,
                };
                let problems = plan_problem::BUILT.get();
                let lookups = solvers::RESOLVED.get();
                planner.plan(&input).expect("a plan");
                let what = format!("{solver:?}, {mode:?}");
                assert_eq!(plan_problem::BUILT.get() - problems, 1, "problems: {what}");
                assert_eq!(
                    solvers::RESOLVED.get() - lookups,
                    1,
                    "solver lookups: {what}"
                );
            }
        }
    }

    #[test]
    fn a_held_plan_is_prepared_once_and_runs_on_another_thread_unprepared() {
        let (config, _, state) = session();
        let planner =
            Arc::new(Planner::new(PlannerConfig::from_limits(&Limits::default(), 1)).unwrap());
        let session = crate::model::Session::new(config);
        let spec = spec(probe(), Solver::Dp);
        let direct = planner
            .plan(&PlanInput::of(&session, &state, &spec))
            .expect("a plan");
        let counts = || (plan_problem::BUILT.get(), solvers::RESOLVED.get());
        let before = counts();
        let held = HeldPlan::new(
            Arc::clone(&planner),
            PlanOrder {
                session,
                start: state,
                spec,
            },
        );
        held.check().expect("under the budget");
        let after = counts();
        assert_eq!((after.0 - before.0, after.1 - before.1), (1, 1));
        // The route's way: prepared and checked here, run on a blocking thread.
        let (plan, built_there) = std::thread::spawn(move || {
            let before = counts();
            let plan = held.run(&Arc::new(AtomicBool::new(false)));
            let after = counts();
            (plan, (after.0 - before.0, after.1 - before.1))
        })
        .join()
        .unwrap();
        assert_eq!(built_there, (0, 0), "run prepares nothing again");
        let plan = plan.expect("a plan");
        assert_eq!(
            (plan.actions, plan.value, plan.predicted),
            (direct.actions, direct.value, direct.predicted)
        );
    }

    #[test]
    fn a_plan_that_panics_leaves_the_next_plan_on_its_thread_working() {
        let (config, hypotheses, state) = session();
        let spec = spec(probe(), Solver::Dp);
        let input = PlanInput {
            config: &config,
            hypotheses: &hypotheses,
            belief: &config.prior,
            evidence_weight: 1.0,
            state: &state,
            spec: &spec,
        };
        // One thread: every plan runs on the same scratch.
        let planner = Planner::new(PlannerConfig::from_limits(&Limits::default(), 1)).unwrap();
        let before = planner.plan(&input).expect("a plan");

        planner
            .workspaces()
            .first_mut()
            .expect("a pooled workspace")
            .threads
            .lock(0)
            .panic_once = true;
        let panicked =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| planner.plan(&input)));
        assert!(panicked.is_err(), "the forced panic reaches the caller");
        let ws = planner.workspaces();
        assert_eq!(ws.len(), 1, "the workspace is given back");
        assert!(
            ws[0].threads.is_poisoned(0),
            "the panic poisoned the scratch"
        );
        drop(ws);

        let after = planner.plan(&input).expect("the next plan works");
        assert_eq!(after.actions, before.actions);
        assert_eq!(after.value.to_bits(), before.value.to_bits());
        assert_eq!(after.predicted, before.predicted);
    }
}
