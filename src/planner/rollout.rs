//! The rollout engine: the per-hypothesis rollouts of `docs/model.md` §5, stepped for
//! many φ* at once.
//!
//! For each φ* the rollout is: the human acts `u_H = Q(s_n, u_R, φ*)`, the belief is
//! updated with `(s_n, u_R, u_H)` (`docs/model.md` §4), then
//! `s_{n+1} = T(s_n, u_R, u_H)`. The state and belief of that rollout depend on φ*
//! only through the human's actions so far, so the φ* whose responses have coincided share one [`Branch`]; a branch splits
//! when its members respond differently. The results are bit-for-bit those of one
//! rollout per φ*, at the cost of one per distinct response history.
//!
//! Each member's response `Q` is the argmax of its utility row `r_φ(s_n, u_R, ·)`.
//! Every member group's belief update needs `log p(u_H | φ) = β·r_φ(u_H) − log Σ_ũ
//! exp(β·r_φ(ũ))` for every tracked φ (`S`). The search's pruned rollouts (`fast`)
//! take it from one utility row per tracked φ, whose normaliser does not depend on
//! `u_H`: |S|·|U^H| utilities and exps per branch step. The exact rollouts, which
//! track all of Φ, call the model's likelihood kernel once per group instead — the
//! very computation of an observed belief update (`docs/model.md` §4), whose fast
//! paths factor grids (60 rows of exps instead of 900 on a 30 × 30 `features` grid);
//! rows are then computed for the members alone. A hypothesis with belief exactly 0
//! stays at 0 (Bayes' rule), so its likelihood is not used.

use super::influence;
use super::request::FeatureTerm;
use super::safety;
use super::utility_rows::{row_log_sums, ActionTable, RowScratch};
use crate::model::human::argmax_first;
use crate::model::{
    ballistic, transition_into, Belief, Grid, HumanModel, HumanParams, LikelihoodScratch,
    ResponseContext, SessionConfig, SpeedBand, State,
};

/// What a rollout needs that does not change during one plan.
#[derive(Debug, Clone, Copy)]
pub struct Scenario<'a> {
    /// The session's configuration: dynamics, human model, U^R, ε.
    pub config: &'a SessionConfig,
    /// Hypothesis parameters in the rollouts' (compact) order: the first `tracked`
    /// are the support S of the beliefs; every member indexes into all of them.
    pub params: &'a [HumanParams],
    /// |S|: beliefs have this length.
    pub tracked: usize,
    /// Whether beliefs are updated (probe) or only states stepped (influence).
    pub track_belief: bool,
    /// Search only: likelihoods from the tracked hypotheses' utility rows
    /// ([`row_log_sums`]). Exact evaluations take them from the model's likelihood
    /// kernel, as an observed update does.
    pub fast: bool,
    /// The influence objective's terms (empty for probe).
    pub influence: &'a [FeatureTerm],
    /// Steps of the session's `dt` each stage's action is held for.
    pub hold: usize,
    /// Where the plan may take the robot (`docs/model.md` §5).
    pub band: SpeedBand,
    /// η of the rollouts' belief updates ([`super::PlanInput::evidence_weight`]).
    pub evidence_weight: f64,
}

impl Scenario<'_> {
    /// U^R, m/s².
    pub fn robot_actions(&self) -> &Grid {
        &self.config.robot_actions
    }
}

/// One hypothesis φ* whose rollout is followed, with its prior weight b(φ*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    /// Index into [`Scenario::params`].
    pub hyp: u32,
    /// The member's weight in the objective: b(φ*), or a representative's stratum
    /// mass ([`super::followed::Followed::pruned`]); 0 when followed for feasibility
    /// only.
    pub weight: f64,
    /// Whether an overlap in this member's rollout makes the plan infeasible.
    pub guard: bool,
    /// Whether the member is in the credible set whose worst safety cost a `robust`
    /// influence plan counts ([`Branch::credible`]).
    pub credible: bool,
    /// The member's last response, an index on U^H (scratch).
    q: u32,
}

impl Member {
    /// The member of hypothesis `hyp` (an index into [`Scenario::params`]) with weight
    /// `weight` that guards feasibility if `guard`.
    pub fn new(hyp: usize, weight: f64, guard: bool) -> Self {
        Self {
            hyp: hyp as u32,
            weight,
            guard,
            credible: false,
            q: 0,
        }
    }

    /// The same member, in the credible set.
    pub fn in_credible_set(self) -> Self {
        Self {
            credible: true,
            ..self
        }
    }
}

/// The rollout shared by the members whose responses have coincided.
#[derive(Debug, Clone)]
pub struct Branch {
    /// s_n.
    pub state: State,
    /// b_n over S (unused without belief tracking).
    pub belief: Belief,
    start: usize,
    end: usize,
    /// Σ b(φ*) over the members.
    pub weight: f64,
    guarded: bool,
    /// Some member is in the credible set ([`Member::credible`]).
    pub credible: bool,
    /// `Σ_n c(s_n)·dt` so far, m²·s ([`safety::state_cost`]).
    pub safety: f64,
    /// `Σ_n r(s_n)` of the influence objective so far.
    pub reward: f64,
}

/// A partial plan: its action indices and every branch of its rollouts. Buffers are
/// kept when a set is reused, so stepping allocates only while a set grows.
#[derive(Debug, Clone)]
pub struct RolloutSet {
    branches: Vec<Branch>,
    len: usize,
    members: Vec<Member>,
    /// Some rollout made a watched pair overlap under a member above the threshold.
    pub infeasible: bool,
    /// Action indices on U^R, one per stage so far.
    pub actions: Vec<u16>,
    /// Σ of the action indices: the robot's speed cell on a uniform grid.
    pub cell: usize,
    /// The search's score of this partial plan.
    pub score: f64,
}

impl RolloutSet {
    /// An empty set, to be [`RolloutSet::reset_root`] or filled by [`step`].
    pub fn new() -> Self {
        Self {
            branches: Vec::new(),
            len: 0,
            members: Vec::new(),
            infeasible: false,
            actions: Vec::new(),
            cell: 0,
            score: 0.0,
        }
    }

    /// The root of a plan: one branch in `state` with belief `belief` followed by
    /// `members`.
    pub fn reset_root(&mut self, state: &State, belief: &[f64], members: &[Member]) {
        self.len = 0;
        self.members.clear();
        self.members.extend_from_slice(members);
        self.infeasible = false;
        self.actions.clear();
        self.cell = 0;
        self.score = 0.0;
        let b = self.next_slot(state);
        b.state = state.clone();
        b.belief.assign_probs(belief);
        b.start = 0;
        b.end = members.len();
        b.weight = members.iter().map(|m| m.weight).sum();
        b.guarded = false;
        b.credible = members.iter().any(|m| m.credible);
        b.safety = 0.0;
        b.reward = 0.0;
    }

    /// The branches of the rollouts, each shared by the members whose responses
    /// have coincided.
    pub fn branches(&self) -> &[Branch] {
        &self.branches[..self.len]
    }

    fn next_slot(&mut self, template: &State) -> &mut Branch {
        if self.len == self.branches.len() {
            self.branches.push(Branch {
                state: template.clone(),
                belief: Belief::uniform(1),
                start: 0,
                end: 0,
                weight: 0.0,
                guarded: false,
                credible: false,
                safety: 0.0,
                reward: 0.0,
            });
        }
        self.len += 1;
        &mut self.branches[self.len - 1]
    }
}

impl Default for RolloutSet {
    fn default() -> Self {
        Self::new()
    }
}

/// Per-thread buffers of [`step`].
#[derive(Debug, Default)]
pub struct StepScratch {
    rows: Vec<f64>,
    lse: Vec<f64>,
    row_scratch: RowScratch,
    has_row: Vec<bool>,
    log_lik: Vec<f64>,
    transition: Vec<f64>,
    table: ActionTable,
    /// The exact rollouts' likelihood kernel: its buffers and its output over S.
    likelihood: LikelihoodScratch,
    kernel_log_lik: Vec<f64>,
    /// Utility rows computed so far, counting a kernel call as one row per tracked
    /// hypothesis (a machine-independent measure of work; an upper bound of the
    /// kernel's, whose factored paths take fewer exps).
    pub rows_computed: u64,
    /// Branch steps taken so far (each steps its `V` vehicles: the `V²` term of the
    /// work budget).
    pub branch_steps: u64,
    /// Each hypothesis's β, in [`Scenario::params`]' order, for [`row_log_sums`].
    betas: Vec<f64>,
    /// Set when the plan this thread works for is abandoned ([`Self::stopped`]).
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl StepScratch {
    /// Whether the plan was abandoned: the searches and [`expand`] stop at once,
    /// leaving what they were computing infeasible.
    pub fn stopped(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }

    fn ensure(&mut self, hypotheses: usize, actions: usize) {
        self.rows.resize(hypotheses * actions, 0.0);
        self.lse.resize(hypotheses, 0.0);
        self.has_row.resize(hypotheses, false);
        self.log_lik.resize(hypotheses, f64::NEG_INFINITY);
    }
}

/// Advances every branch of `src` by one step of robot action `u_r` (m/s²) into `dst`
/// (the rollout step of `docs/model.md` §5), accumulating safety cost and influence
/// reward and flagging infeasibility. `dst`'s previous content is discarded. Stops
/// early once `dst` is infeasible.
///
/// Per branch ([`step_branch`]): the tracked hypotheses' rows (search only,
/// [`tracked_rows`]), each member's response ([`respond`]), then per group of members
/// that responded alike its likelihoods ([`group_log_likelihoods`]) and its new branch
/// ([`emit_branch`]).
pub fn step(sc: &Scenario, u_r: f64, src: &RolloutSet, dst: &mut RolloutSet, ws: &mut StepScratch) {
    ws.ensure(sc.params.len(), sc.config.human.actions.len());
    ws.betas.clear();
    ws.betas.extend(sc.params.iter().map(|p| p.rationality));

    dst.len = 0;
    dst.members.clear();
    dst.infeasible = src.infeasible;
    dst.actions.clone_from(&src.actions);
    dst.cell = src.cell;
    dst.score = src.score;

    // The robot's speed depends on the plan alone: one check per step, on the state
    // every branch shares the robot of.
    if let Some(first) = src.branches().first() {
        let robot = first.state.robot();
        let (_, v_next) = ballistic(robot.x, robot.v, u_r, sc.config.dt);
        if !sc.band.allows(robot.v, v_next) {
            dst.infeasible = true;
            return;
        }
    }

    ws.branch_steps += src.branches().len() as u64;
    for b in src.branches() {
        if !step_branch(sc, u_r, b, &src.members[b.start..b.end], dst, ws) {
            dst.infeasible = true;
            return;
        }
    }
}

/// One branch `b` (with its `members`) of [`step`] into `dst`; false if it made the
/// set infeasible.
#[inline]
fn step_branch(
    sc: &Scenario,
    u_r: f64,
    b: &Branch,
    members: &[Member],
    dst: &mut RolloutSet,
    ws: &mut StepScratch,
) -> bool {
    let human = &sc.config.human;
    let ctx = ResponseContext::new(&b.state, u_r, &sc.config.background, sc.config.dt);
    let probs = b.belief.probs();
    ws.has_row.iter_mut().for_each(|h| *h = false);
    // A branch of zero weight (followed for feasibility only) adds nothing to the
    // objective: its belief is not updated, and its few rows skip the table.
    let update = sc.track_belief && b.weight > 0.0;
    let use_table = update || members.len() > 2;
    if use_table {
        ws.table.fill(human, &ctx);
    }
    if update && sc.fast {
        tracked_rows(sc, &ctx, probs, ws);
    }
    let (start, end) = respond(sc, &ctx, members, use_table, dst, ws);
    let mut g0 = start;
    while g0 < end {
        let q = dst.members[g0].q;
        let g1 = g0 + dst.members[g0..end].iter().take_while(|m| m.q == q).count();
        let u_h = human.actions.value(q as usize);
        if update {
            group_log_likelihoods(sc, &ctx, probs, q as usize, u_h, ws);
        }
        if !emit_branch(sc, u_r, b, (g0, g1), u_h, update, dst, ws) {
            return false;
        }
        g0 = g1;
    }
    true
}

/// `r_φ` on U^H from the step's action table ([`ActionTable::rewards`]), out of line:
/// inlined into the step's parts, the `features` loop compiles to 1–2 % more
/// instructions per plan (docs/benchmarks.md, "The planner's refactor, in
/// instructions"); one call per hypothesis and step is nothing beside its |U^H| loop.
#[inline(never)]
fn table_row(
    table: &ActionTable,
    human: &HumanModel,
    ctx: &ResponseContext,
    p: &HumanParams,
    row: &mut [f64],
) {
    table.rewards(human, ctx, p, row);
}

/// The search's rows (`fast`): every tracked hypothesis with mass gets its utility row
/// and its row's normaliser ([`row_log_sums`]).
#[inline]
fn tracked_rows(sc: &Scenario, ctx: &ResponseContext, probs: &[f64], ws: &mut StepScratch) {
    let (human, nu, nt) = (&sc.config.human, sc.config.human.actions.len(), sc.tracked);
    ws.rows_computed += probs.iter().filter(|&&p| p > 0.0).count() as u64;
    for (j, &p) in probs.iter().enumerate() {
        if p > 0.0 {
            let row = &mut ws.rows[j * nu..(j + 1) * nu];
            table_row(&ws.table, human, ctx, &sc.params[j], row);
            ws.has_row[j] = true;
        }
    }
    let rows = &ws.rows[..nt * nu];
    row_log_sums(
        rows,
        nu,
        &ws.has_row[..nt],
        &ws.betas[..nt],
        &mut ws.lse,
        &mut ws.row_scratch,
    );
}

/// Each of `members`' response `Q` (the argmax of its row, computed if not yet),
/// pushed to `dst.members` sorted by (response, hypothesis): their range there.
#[inline]
fn respond(
    sc: &Scenario,
    ctx: &ResponseContext,
    members: &[Member],
    use_table: bool,
    dst: &mut RolloutSet,
    ws: &mut StepScratch,
) -> (usize, usize) {
    let (human, nu) = (&sc.config.human, sc.config.human.actions.len());
    let start = dst.members.len();
    for m in members {
        let j = m.hyp as usize;
        let row = &mut ws.rows[j * nu..(j + 1) * nu];
        if !ws.has_row[j] {
            if use_table {
                table_row(&ws.table, human, ctx, &sc.params[j], row);
            } else {
                human.rewards_on_grid(ctx, &sc.params[j], row);
            }
            ws.has_row[j] = true;
            ws.rows_computed += 1;
        }
        let q = argmax_first(row) as u32;
        dst.members.push(Member { q, ..*m });
    }
    let end = dst.members.len();
    // Keys are unique (hyp), so the unstable sort is deterministic.
    dst.members[start..end].sort_unstable_by_key(|m| (m.q, m.hyp));
    (start, end)
}

/// `log p(u_H | φ)` of every tracked φ with mass (−∞ for the others) into
/// `ws.log_lik`, for the response `q` (`u_h`, m/s²): from the rows in the search, from
/// the model's likelihood kernel in an exact rollout.
#[inline]
fn group_log_likelihoods(
    sc: &Scenario,
    ctx: &ResponseContext,
    probs: &[f64],
    q: usize,
    u_h: f64,
    ws: &mut StepScratch,
) {
    let (nu, nt) = (sc.config.human.actions.len(), sc.tracked);
    if sc.fast {
        for (j, l) in ws.log_lik[..nt].iter_mut().enumerate() {
            *l = if probs[j] > 0.0 {
                sc.params[j].rationality * ws.rows[j * nu + q] - ws.lse[j]
            } else {
                f64::NEG_INFINITY
            };
        }
        return;
    }
    sc.config.human.log_likelihoods_into(
        ctx,
        &sc.params[..nt],
        u_h,
        &mut ws.likelihood,
        &mut ws.kernel_log_lik,
    );
    ws.rows_computed += nt as u64;
    let kernel = ws.kernel_log_lik.iter();
    for ((l, &k), &p) in ws.log_lik[..nt].iter_mut().zip(kernel).zip(probs) {
        *l = if p > 0.0 { k } else { f64::NEG_INFINITY };
    }
}

/// The new branch of `b`'s members `g0..g1` of `dst.members`, which all responded `u_h`:
/// its state, belief (updated with `ws.log_lik` if `update`), weight, safety cost and
/// influence reward. False if it overlaps a vehicle while guarded (infeasible).
#[allow(clippy::too_many_arguments)] // one group's facts: its branch, range and response
#[inline]
fn emit_branch(
    sc: &Scenario,
    u_r: f64,
    b: &Branch,
    (g0, g1): (usize, usize),
    u_h: f64,
    update: bool,
    dst: &mut RolloutSet,
    ws: &mut StepScratch,
) -> bool {
    let background = &sc.config.background;
    let group = &dst.members[g0..g1];
    let weight: f64 = group.iter().map(|m| m.weight).sum();
    let guarded = group.iter().any(|m| m.guard);
    let credible = group.iter().any(|m| m.credible);
    let dt = sc.config.dt;
    let slot = dst.next_slot(&b.state);
    let (state, scratch) = (&mut slot.state, &mut ws.transition);
    transition_into(&b.state, u_r, u_h, background, dt, scratch, state);
    slot.belief.assign_probs(b.belief.probs());
    if update {
        // An observation no tracked hypothesis allows leaves the belief as it was
        // (Belief::update's contract); it cannot happen for u_H = Q(φ*).
        let log_lik = &ws.log_lik[..sc.tracked];
        let _ = slot
            .belief
            .update_weighted(log_lik, sc.evidence_weight, sc.config.mixing);
    }
    slot.start = g0;
    slot.end = g1;
    slot.weight = weight;
    slot.guarded = guarded;
    slot.credible = credible;
    slot.safety = b.safety + safety::state_cost(&slot.state, background) * dt;
    slot.reward = b.reward + influence::step_reward(sc.influence, &slot.state, u_r);
    !(guarded && safety::overlaps(&slot.state))
}

/// Extends `parent` by one stage: robot action index `action` held for `hold` steps,
/// into `child`. `tmp` is a scratch set.
pub fn expand(
    sc: &Scenario,
    action: usize,
    parent: &RolloutSet,
    child: &mut RolloutSet,
    tmp: &mut RolloutSet,
    ws: &mut StepScratch,
) {
    let u_r = sc.robot_actions().value(action);
    step(sc, u_r, parent, child, ws);
    for _ in 1..sc.hold {
        if ws.stopped() {
            child.infeasible = true;
        }
        if child.infeasible {
            break;
        }
        step(sc, u_r, child, tmp, ws);
        std::mem::swap(child, tmp);
    }
    child.actions.push(action as u16);
    child.cell = parent.cell + action;
}
