//! The [`Planner`]: a dedicated, named rayon pool, reusable scratch memory and the
//! entry point [`Planner::plan`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;

use super::budget;
use super::objective::{Objective, Terms};
use super::request::{
    Estimate, FeatureTerm, Information, Mode, Plan, PlanError, PlanInput, Solver,
};
use super::rollout::{expand, Member, RolloutSet, Scenario, StepScratch};
use super::safety::DEFAULT_FEASIBILITY_THRESHOLD;
use super::{dp, exhaustive};
use crate::limits::Limits;
use crate::model::{HumanParams, State};

/// Settings of a [`Planner`]. Thresholds are on the start belief b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Threads of the planner's pool (≥ 1). Answers do not depend on it.
    pub threads: usize,
    /// Largest worst-case work ([`budget::work`]) accepted.
    pub work_budget: f64,
    /// Most sequences the exhaustive solver enumerates.
    pub max_sequences: u64,
    /// An overlap under a hypothesis with b(φ*) above this makes a plan infeasible.
    pub feasibility_threshold: f64,
    /// `dp`'s objective follows the φ* with b(φ*) ≥ this only (capped at max b, so
    /// that the MAP is always followed); the others above the feasibility threshold
    /// are followed for feasibility only, so feasibility in the search is exact.
    pub search_follow_threshold: f64,
    /// At most this many followed φ* (representatives of equal-mass strata).
    pub search_max_followed: usize,
    /// `dp` tracks the belief over the hypotheses with b ≥ this only (renormalised).
    pub search_support_threshold: f64,
    /// At most this many tracked hypotheses (representatives of equal-mass strata).
    pub search_max_tracked: usize,
    /// Partial plans `dp` keeps per speed cell.
    pub per_cell: usize,
    /// Speed cells `dp` keeps per stage (the best by score).
    pub max_cells: usize,
    /// Final `dp` candidates re-evaluated exactly.
    pub candidates: usize,
    /// Children per parallel task.
    pub grain: usize,
}

impl PlannerConfig {
    /// The defaults with the sizes of `limits` and `threads` threads.
    pub fn from_limits(limits: &Limits, threads: usize) -> Self {
        Self {
            threads,
            work_budget: limits.max_plan_work,
            max_sequences: limits.max_plan_sequences,
            feasibility_threshold: DEFAULT_FEASIBILITY_THRESHOLD,
            search_follow_threshold: 1e-3,
            search_max_followed: 8,
            search_support_threshold: 1e-4,
            search_max_tracked: 12,
            per_cell: 1,
            max_cells: 12,
            candidates: 2,
            grain: 1,
        }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self::from_limits(&Limits::default(), 2)
    }
}

/// One pool thread's buffers.
#[derive(Debug, Default)]
pub struct ThreadScratch {
    pub step: StepScratch,
    pub tmp: RolloutSet,
    pub stack: Vec<RolloutSet>,
}

/// The buffers of one plan in flight, reused by the next.
#[derive(Debug, Default)]
struct Workspace {
    threads: Vec<Mutex<ThreadScratch>>,
    nodes: Vec<RolloutSet>,
    children: Vec<RolloutSet>,
    exact_root: RolloutSet,
}

/// The exact objective of one plan ([`Planner::evaluate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub value: f64,
    pub info_gain: Option<f64>,
    pub safety_cost: f64,
    /// False when some rollout overlaps under a hypothesis above the threshold.
    pub feasible: bool,
}

/// The planner: owns its thread pool and scratch; `plan` may be called from many
/// threads at once (each call takes its own workspace).
pub struct Planner {
    pool: rayon::ThreadPool,
    config: PlannerConfig,
    workspaces: Mutex<Vec<Workspace>>,
}

impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner")
            .field("config", &self.config)
            .finish()
    }
}

/// The largest total prior mass of φ* an exact evaluation leaves out (its least
/// likely ones); see [`Followed::exact`].
pub const EXACT_TAIL_MASS: f64 = 1e-12;

/// The hypotheses one search follows: parameters (the first `tracked` are the
/// beliefs' support), start belief over them and members, in a compact order.
struct Followed {
    params: Vec<HumanParams>,
    tracked: usize,
    prior: Vec<f64>,
    members: Vec<Member>,
}

/// At most `cap` representatives of the hypotheses `idx` (in Φ order): all of them
/// with their own weight if they fit, else one per stratum of equal belief mass (the
/// most likely of the stratum, carrying the stratum's mass).
fn representatives(idx: &[usize], probs: &[f64], cap: usize) -> Vec<(usize, f64)> {
    let cap = cap.max(1);
    if idx.len() <= cap {
        return idx.iter().map(|&j| (j, probs[j])).collect();
    }
    let total: f64 = idx.iter().map(|&j| probs[j]).sum();
    let width = total / cap as f64;
    let mut out: Vec<(usize, f64, usize, f64)> = Vec::with_capacity(cap); // (best, mass, stratum, best b)
    let mut cum = 0.0;
    for &j in idx {
        let b = probs[j];
        let stratum = (((cum + 0.5 * b) / width) as usize).min(cap - 1);
        cum += b;
        match out.last_mut() {
            Some(last) if last.2 == stratum => {
                last.1 += b;
                if b > last.3 {
                    last.0 = j;
                    last.3 = b;
                }
            }
            _ => out.push((j, b, stratum, b)),
        }
    }
    out.into_iter().map(|(j, mass, _, _)| (j, mass)).collect()
}

impl Followed {
    /// Every hypothesis tracked, every φ* with b(φ*) > 0 followed except the least
    /// likely ones whose total mass is at most [`EXACT_TAIL_MASS`]: the exact rollouts.
    /// Leaving out mass m changes `info_gain` by at most `m·ln 2` (JSD ≤ ln 2) and the
    /// safety cost by `m` times a rollout's: below 10⁻¹² nats, under any tolerance a
    /// client can check, and it makes the joint grids' long tails of ~10⁻³⁰⁰ weights free.
    fn exact(input: &PlanInput, threshold: f64) -> Self {
        let probs = input.belief.probs();
        let mut ascending: Vec<usize> = (0..probs.len()).filter(|&j| probs[j] > 0.0).collect();
        ascending.sort_by(|&a, &b| probs[a].total_cmp(&probs[b]).then(a.cmp(&b)));
        let mut tail = 0.0;
        let mut skip = vec![false; probs.len()];
        for &j in &ascending {
            if tail + probs[j] > EXACT_TAIL_MASS || probs[j] > threshold {
                break;
            }
            tail += probs[j];
            skip[j] = true;
        }
        Self {
            params: input.hypotheses.to_vec(),
            tracked: probs.len(),
            prior: probs.to_vec(),
            members: probs
                .iter()
                .enumerate()
                .filter(|&(j, &b)| b > 0.0 && !skip[j])
                .map(|(j, &b)| Member::new(j, b, b > threshold))
                .collect(),
        }
    }

    /// The pruned rollouts of `dp`'s search (see [`PlannerConfig`]): the support is
    /// `{b ≥ min(t_support, max b)}`, at most `max_tracked` representatives; the
    /// followed φ* are `{b ≥ min(t_follow, max b)}`, at most `max_followed`
    /// representatives; every other φ* with b above the feasibility threshold is
    /// followed with weight 0, for feasibility only.
    fn pruned(input: &PlanInput, config: &PlannerConfig) -> Self {
        let probs = input.belief.probs();
        let max_b = probs.iter().cloned().fold(0.0, f64::max);
        let above = |t: f64| -> Vec<usize> {
            let t = t.min(max_b);
            (0..probs.len())
                .filter(|&j| probs[j] > 0.0 && probs[j] >= t)
                .collect()
        };
        let tracked = representatives(
            &above(config.search_support_threshold),
            probs,
            config.search_max_tracked,
        );
        let mass: f64 = tracked.iter().map(|&(_, m)| m).sum();
        let mut params: Vec<HumanParams> =
            tracked.iter().map(|&(j, _)| input.hypotheses[j]).collect();
        let prior = tracked.iter().map(|&(_, m)| m / mass).collect();
        let followed = representatives(
            &above(config.search_follow_threshold),
            probs,
            config.search_max_followed,
        );
        let threshold = config.feasibility_threshold;
        let mut members = Vec::new();
        for &(j, m) in &followed {
            params.push(input.hypotheses[j]);
            members.push(Member::new(params.len() - 1, m, probs[j] > threshold));
        }
        for (j, &b) in probs.iter().enumerate() {
            if b > threshold && !followed.iter().any(|&(f, _)| f == j) {
                params.push(input.hypotheses[j]);
                members.push(Member::new(params.len() - 1, 0.0, true));
            }
        }
        Self {
            params,
            tracked: tracked.len(),
            prior,
            members,
        }
    }

    fn single(params: HumanParams) -> Self {
        Self {
            params: vec![params],
            tracked: 1,
            prior: vec![1.0],
            members: vec![Member::new(0, 1.0, true)],
        }
    }
}

impl Planner {
    /// A planner with its own pool of `config.threads` threads named
    /// `coax-planner-{i}`.
    pub fn new(config: PlannerConfig) -> Result<Self, rayon::ThreadPoolBuildError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads.max(1))
            .thread_name(|i| format!("coax-planner-{i}"))
            .build()?;
        Ok(Self {
            pool,
            config,
            workspaces: Mutex::new(Vec::new()),
        })
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    fn take_workspace(&self) -> Workspace {
        let mut ws = self
            .workspaces
            .lock()
            .expect("workspace lock")
            .pop()
            .unwrap_or_default();
        let n = self.threads();
        if ws.threads.len() < n {
            ws.threads.resize_with(n, Default::default);
        }
        ws
    }

    fn return_workspace(&self, ws: Workspace) {
        self.workspaces.lock().expect("workspace lock").push(ws);
    }

    /// Refuses requests over the work budget or, for `exhaustive`, the sequence limit.
    fn check_size(&self, input: &PlanInput) -> Result<(), PlanError> {
        let spec = input.spec;
        let cfg = input.config;
        let hypotheses = match spec.mode {
            Mode::Probe { .. } => input.hypotheses.len(),
            Mode::Influence { .. } => 1,
        };
        // The more specific refusal first: an enumeration past its limit would
        // also be over the work budget.
        if spec.solver == Solver::Exhaustive {
            let sequences = budget::sequences(cfg.robot_actions.len(), spec.horizon);
            if sequences > self.config.max_sequences {
                return Err(PlanError::TooManySequences {
                    sequences,
                    limit: self.config.max_sequences,
                });
            }
        }
        budget::check(
            spec.solver,
            hypotheses,
            cfg.human.actions.len(),
            cfg.robot_actions.len(),
            spec.horizon,
            spec.hold,
            self.config.per_cell,
            self.config.work_budget,
            input.state.vehicles().len(),
        )?;
        Ok(())
    }

    /// Plans from `input` (SPEC §5). The returned `value`/`info_gain` are the exact
    /// objective of the returned actions; infeasible plans are never returned.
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
        let started = Instant::now();
        self.check_size(input)?;
        let mut ws = self.take_workspace();
        for t in &ws.threads {
            t.lock().expect("scratch lock").step.stop = Some(Arc::clone(stop));
        }
        let result = self.plan_in(input, &mut ws);
        for t in &ws.threads {
            t.lock().expect("scratch lock").step.stop = None;
        }
        self.return_workspace(ws);
        if stop.load(Ordering::Relaxed) {
            return Err(PlanError::Cancelled);
        }
        let (actions, terms, nodes, followed_for_prediction, search_micros, rows) = result?;
        let grid = &input.config.robot_actions;
        let predicted = self.predict(input, &followed_for_prediction, &actions);
        Ok(Plan {
            actions: actions.iter().map(|&a| grid.value(a as usize)).collect(),
            value: terms.value,
            info_gain: terms.info_gain,
            safety_cost: terms.safety_cost,
            predicted,
            solver: input.spec.solver,
            nodes,
            micros: started.elapsed().as_micros() as u64,
            search_micros,
            search_rows: rows.0,
            exact_rows: rows.1,
        })
    }

    /// The human φ̂ an influence plan assumes: the MAP hypothesis, or the `mean`
    /// values acted on by the MAP hypothesis's family (SPEC §5).
    fn estimate_params(input: &PlanInput, estimate: Estimate) -> HumanParams {
        let space = &input.config.space;
        let map = input.hypotheses[input.belief.map_index()];
        match estimate {
            Estimate::Map => map,
            Estimate::Mean => {
                let mut p = input.config.human.params;
                p.family = map.family;
                for (axis, value) in space.axes().iter().zip(input.belief.mean_estimate(space)) {
                    axis.param.set(&mut p, value);
                }
                p
            }
        }
    }

    #[allow(clippy::type_complexity)]
    fn plan_in(
        &self,
        input: &PlanInput,
        ws: &mut Workspace,
    ) -> Result<(Vec<u16>, Terms, u64, HumanParams, u64, (u64, u64)), PlanError> {
        let started = Instant::now();
        let rows = |ws: &Workspace| -> u64 {
            ws.threads
                .iter()
                .map(|t| t.lock().expect("scratch lock").step.rows_computed)
                .sum()
        };
        let rows_at_start = rows(ws);
        let spec = input.spec;
        let band = input.speed_band();
        let no_plan = PlanError::NoFeasiblePlan {
            threshold: self.config.feasibility_threshold,
            band_min: band.min,
            band_max: band.max,
        };
        let (exact, pruned, safety_weight, information, influence, predicted_params) =
            match &spec.mode {
                Mode::Probe { information } => (
                    Followed::exact(input, self.config.feasibility_threshold),
                    (spec.solver == Solver::Dp).then(|| Followed::pruned(input, &self.config)),
                    spec.safety_weight,
                    Some(*information),
                    &[][..],
                    input.hypotheses[input.belief.map_index()],
                ),
                Mode::Influence {
                    objective,
                    estimate,
                } => {
                    let p = Self::estimate_params(input, *estimate);
                    (
                        Followed::single(p),
                        None,
                        spec.safety_weight,
                        None,
                        &objective[..],
                        p,
                    )
                }
            };
        let scenario = |f| make_scenario(input, f, information.is_some(), influence);
        let objective = |f| make_objective(f, information, safety_weight);
        let exact_sc = scenario(&exact);
        let exact_obj = objective(&exact);
        ws.exact_root
            .reset_root(input.state, &exact.prior, &exact.members);

        let (candidates, mut nodes) = match spec.solver {
            Solver::Dp => {
                let search = pruned.as_ref().unwrap_or(&exact);
                if ws.nodes.is_empty() {
                    ws.nodes.push(RolloutSet::new());
                }
                ws.nodes[0].reset_root(input.state, &search.prior, &search.members);
                let out = dp::search(
                    &self.pool,
                    &ws.threads,
                    &mut ws.nodes,
                    &mut ws.children,
                    &Scenario {
                        fast: pruned.is_some(),
                        ..scenario(search)
                    },
                    &objective(search),
                    dp::Settings {
                        horizon: spec.horizon,
                        per_cell: self.config.per_cell,
                        max_cells: self.config.max_cells,
                        candidates: self.config.candidates,
                        grain: self.config.grain,
                    },
                );
                (out.candidates, out.nodes)
            }
            Solver::Exhaustive => {
                let out = exhaustive::search(
                    &self.pool,
                    &ws.threads,
                    &ws.exact_root,
                    &exact_sc,
                    &exact_obj,
                    spec.horizon,
                );
                (out.best.into_iter().map(|(_, s)| s).collect(), out.nodes)
            }
        };
        if candidates.is_empty() {
            return Err(no_plan);
        }
        let search_micros = started.elapsed().as_micros() as u64;
        let rows_after_search = rows(ws);

        let root = &ws.exact_root;
        let threads = &ws.threads;
        let evaluated: Vec<(Terms, bool)> = self.pool.install(|| {
            candidates
                .par_iter()
                .map(|actions| {
                    let t = rayon::current_thread_index().unwrap_or(0);
                    let mut guard = threads[t].lock().expect("scratch lock");
                    evaluate_sequence(&exact_sc, &exact_obj, root, actions, &mut guard)
                })
                .collect()
        });
        nodes += (candidates.len() * spec.horizon) as u64;
        let mut best: Option<(usize, Terms)> = None;
        for (i, (terms, feasible)) in evaluated.into_iter().enumerate() {
            if feasible && best.as_ref().is_none_or(|(_, b)| terms.value > b.value) {
                best = Some((i, terms));
            }
        }
        let (i, terms) = best.ok_or(no_plan)?;
        let rows_after_exact = rows(ws);
        Ok((
            candidates[i].clone(),
            terms,
            nodes,
            predicted_params,
            search_micros,
            (
                rows_after_search - rows_at_start,
                rows_after_exact - rows_after_search,
            ),
        ))
    }

    /// The state after each stage of `actions` when the human acts by `params`.
    fn predict(&self, input: &PlanInput, params: &HumanParams, actions: &[u16]) -> Vec<State> {
        let followed = Followed::single(*params);
        let sc = Scenario {
            config: input.config,
            params: &followed.params,
            tracked: followed.tracked,
            track_belief: false,
            fast: false,
            influence: &[],
            hold: input.spec.hold,
            band: input.speed_band(),
        };
        let mut cur = RolloutSet::new();
        cur.reset_root(input.state, &followed.prior, &followed.members);
        let (mut next, mut tmp, mut step) =
            (RolloutSet::new(), RolloutSet::new(), StepScratch::default());
        let mut out = Vec::with_capacity(actions.len());
        for &a in actions {
            expand(&sc, a as usize, &cur, &mut next, &mut tmp, &mut step);
            std::mem::swap(&mut cur, &mut next);
            out.push(cur.branches()[0].state.clone());
        }
        out
    }

    /// The exact objective of the plan with action indices `actions` (on U^R) from
    /// `input`, whatever `input.spec.solver` says.
    pub fn evaluate(&self, input: &PlanInput, actions: &[usize]) -> Evaluation {
        let spec = input.spec;
        let (followed, information, influence) = match &spec.mode {
            Mode::Probe { information } => (
                Followed::exact(input, self.config.feasibility_threshold),
                Some(*information),
                &[][..],
            ),
            Mode::Influence {
                objective,
                estimate,
            } => (
                Followed::single(Self::estimate_params(input, *estimate)),
                None,
                &objective[..],
            ),
        };
        let sc = make_scenario(input, &followed, information.is_some(), influence);
        let obj = make_objective(&followed, information, spec.safety_weight);
        let mut root = RolloutSet::new();
        root.reset_root(input.state, &followed.prior, &followed.members);
        let seq: Vec<u16> = actions.iter().map(|&a| a as u16).collect();
        let (terms, feasible) =
            evaluate_sequence(&sc, &obj, &root, &seq, &mut ThreadScratch::default());
        Evaluation {
            value: terms.value,
            info_gain: terms.info_gain,
            safety_cost: terms.safety_cost,
            feasible,
        }
    }
}

/// Rolls `actions` out from `root` and scores the result; `(terms, feasible)`.
fn evaluate_sequence(
    sc: &Scenario,
    objective: &Objective,
    root: &RolloutSet,
    actions: &[u16],
    th: &mut ThreadScratch,
) -> (Terms, bool) {
    if th.stack.len() < 2 {
        th.stack.resize_with(2, RolloutSet::new);
    }
    let (a, b) = th.stack.split_at_mut(1);
    let (cur, next) = (&mut a[0], &mut b[0]);
    for (k, &u) in actions.iter().enumerate() {
        if k == 0 {
            expand(sc, u as usize, root, cur, &mut th.tmp, &mut th.step);
        } else {
            expand(sc, u as usize, cur, next, &mut th.tmp, &mut th.step);
            std::mem::swap(cur, next);
        }
        if cur.infeasible {
            return (objective.terms(cur), false);
        }
    }
    (objective.terms(cur), true)
}

fn make_scenario<'a>(
    input: &PlanInput<'a>,
    followed: &'a Followed,
    track_belief: bool,
    influence: &'a [FeatureTerm],
) -> Scenario<'a> {
    Scenario {
        config: input.config,
        params: &followed.params,
        tracked: followed.tracked,
        track_belief,
        fast: false,
        influence,
        hold: input.spec.hold,
        band: input.speed_band(),
    }
}

fn make_objective(
    followed: &Followed,
    information: Option<Information>,
    safety_weight: f64,
) -> Objective<'_> {
    match information {
        Some(information) => Objective::Probe {
            prior: &followed.prior,
            prior_entropy: crate::model::entropy(&followed.prior),
            information,
            safety_weight,
        },
        None => Objective::Influence { safety_weight },
    }
}
