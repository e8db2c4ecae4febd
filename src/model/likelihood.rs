//! The likelihood of one observed human action under every hypothesis at once: the
//! fast path of `docs/model.md` §3.3's
//!
//! ```text
//! log p(u | s, u_R, φ) = β·r_φ(s, u_R, u) − log Σ_{ũ ∈ U^H} exp(β·r_φ(s, u_R, ũ))
//! ```
//!
//! for all φ ∈ Φ, as one belief update (`docs/model.md` §4) needs it.
//!
//! [`HumanModel::log_likelihood`] is the definition, one hypothesis at a time; this
//! file computes the same numbers for a whole hypothesis set faster:
//! - everything of `r_φ(ũ)` that does not depend on φ — `ũ`, `w_accel·ũ²`, the human's
//!   next speed `v'(ũ)` and gap `g'(ũ)`, `max(g', 0.1)` — is computed once per action
//!   ([`ActionTable`]) instead of once per (φ, action), with the same floating-point
//!   operations, so on the term-by-term path every utility `r_φ(ũ)` is bit-identical
//!   to [`HumanModel::reward`]'s;
//! - for `features`, a hypothesis set that is a grid over V and the leader
//!   parameters factors: `exp(β·r)` is a speed row times a leader row, so a 30 × 30
//!   grid needs 60 rows of exps and 900 dot products instead of 900 rows
//!   (`Factoring`);
//! - for `idm`, `a_φ` depends on φ alone: one IDM evaluation per hypothesis, not one
//!   per action, its `powf` shared by neighbours with the same `v0`, and the whole
//!   log-sum-exp shared by neighbours with the same `a_φ` (all that brake at −b_max);
//! - a utility that is a Gaussian on a uniform grid — `idm`'s `−(ũ − a_φ)²`, and the
//!   `features` speed term `−w_speed·(v' − V)²` on the grid of next speeds — has its
//!   terms computed as powers of one `exp` ([`GaussianOnGrid`]);
//! - the exps and logarithms of one value per hypothesis (the `q` of a Gaussian, the
//!   log of a sum) are taken in one pass over all hypotheses, with the branch-free
//!   [`exp_taylor_3e16`] and [`ln_in_place`], so that they vectorise instead of being
//!   one libm call each;
//! - every `exp` is [`exp_taylor_3e16`] (within one ulp of libm's) and every sum is
//!   taken in four interleaved partial sums ([`crate::numerics`]). These change the
//!   log-sum-exp by a few units in the last place of the utilities it sums
//!   (`tests/model_properties.rs` checks ≤ 1e-12 relative to the larger of the result
//!   and β·|r| against [`HumanModel::log_likelihood`]);
//! - the kernels run at the CPU's widest vector width ([`VectorWidth`]); every width
//!   does the same IEEE operations in the same order, so they give bit-identical
//!   results;
//! - all buffers live in a reusable [`LikelihoodScratch`]: no allocation per call once
//!   it has grown to |U^H|.

use super::action_table::ActionTable;
use super::dynamics::ballistic;
use super::human::{
    features_accel_cost, features_leader_cost, features_reward_parts, gap_floor, idm_reward,
};
use super::human::{FeatureWeights, HumanModel, HumanParams, ModelFamily, ResponseContext};
use crate::numerics::{
    dot_in_lanes, exp_shifted_by_max, exp_signed, exp_taylor_3e16, geometric_dot, ln_in_place,
    log_sum_exp_in_place, GaussianOnGrid, VectorKernel, VectorWidth,
};

/// Reusable memory for [`HumanModel::log_likelihoods_into`]: the φ-independent
/// per-action values of one `(s, u_R)` and one row of utilities.
#[derive(Debug, Clone, Default)]
pub struct LikelihoodScratch {
    /// The per-action values of the context at hand.
    table: ActionTable,
    /// `r_φ(ũ_k)` of the hypothesis at hand.
    rewards: Vec<f64>,
    /// A factored `features` set's rows (see [`Factoring`]): one `A_V` at a time, and
    /// every `B_L` (|U^H| values each) with the observed action's `β·b_L(u) − m_L`;
    /// `G·B_L` from either end when the speed rows are Gaussian.
    speed_rows: Vec<f64>,
    leader_rows: Vec<f64>,
    shaped_leader_rows: Vec<f64>,
    leader_offsets: Vec<f64>,
    /// `G_j` of [`GaussianOnGrid`].
    shape: Vec<f64>,
    /// Per speed of a one-sided factored set: the peak's grid index, its `d`, its `q`.
    peak_at: Vec<usize>,
    peak_d: Vec<f64>,
    peak_q: Vec<f64>,
    /// Per hypothesis: what its log-sum-exp's logarithm is subtracted from.
    offsets: Vec<f64>,
    /// Per hypothesis: `idm`'s `a_φ`.
    targets: Vec<f64>,
}

impl LikelihoodScratch {
    /// Fills the per-action values of `model` in context `ctx`.
    fn prepare(&mut self, model: &HumanModel, ctx: &ResponseContext) {
        self.table.fill(model, ctx);
        self.rewards.clear();
        self.rewards.resize(model.actions.len(), 0.0);
    }
}

impl HumanModel {
    /// `log p(u | s, u_R, φ)` (`docs/model.md` §3.3) for every φ of `hypotheses`, in order,
    /// into `out`; equal to [`HumanModel::log_likelihood`] of each hypothesis within a few
    /// ulp (relative error ≤ 1e-12 is tested), computed with the φ-independent work done
    /// once (see the module documentation).
    ///
    /// Each maximal run of hypotheses of one family (one block per family in a
    /// session's model-major Φ) is one kernel call, at the widest vector width the
    /// CPU has.
    pub fn log_likelihoods_into(
        &self,
        ctx: &ResponseContext,
        hypotheses: &[HumanParams],
        u: f64,
        scratch: &mut LikelihoodScratch,
        out: &mut Vec<f64>,
    ) {
        out.clear();
        out.resize(hypotheses.len(), 0.0);
        scratch.prepare(self, ctx);
        let mut start = 0;
        while start < hypotheses.len() {
            let family = hypotheses[start].family;
            let end = start
                + hypotheses[start..]
                    .iter()
                    .position(|p| p.family != family)
                    .unwrap_or(hypotheses.len() - start);
            let job = Job {
                model: self,
                family,
                ctx,
                hypotheses: &hypotheses[start..end],
                u,
            };
            VectorWidth::run_widest(Kernel {
                job: &job,
                scratch,
                out: &mut out[start..end],
            });
            start = end;
        }
    }
}

/// One call's inputs: hypotheses of one family.
struct Job<'a> {
    model: &'a HumanModel,
    family: ModelFamily,
    ctx: &'a ResponseContext,
    hypotheses: &'a [HumanParams],
    u: f64,
}

/// [`kernel`] as a [`VectorKernel`], so that it runs at the widest vector width.
struct Kernel<'j, 's> {
    job: &'j Job<'j>,
    scratch: &'s mut LikelihoodScratch,
    out: &'s mut [f64],
}

impl VectorKernel for Kernel<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        kernel(self.job, self.scratch, self.out)
    }
}

/// The per-hypothesis loop of [`HumanModel::log_likelihoods_into`]; `scratch` has
/// been prepared for `job`'s context and `out` has one entry per hypothesis.
#[inline(always)]
fn kernel(job: &Job<'_>, scratch: &mut LikelihoodScratch, out: &mut [f64]) {
    let (model, ctx, u) = (job.model, job.ctx, job.u);
    let beta = model.rationality;
    match job.family {
        ModelFamily::Features => {
            let w = &model.weights;
            let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
            let observed = ObservedAction {
                accel_cost: features_accel_cost(w, u),
                v_next,
                gap_next: ctx.leader.map(|l| l.rear_next - x_next),
            };
            match Factoring::of(job.hypotheses) {
                // Worth it when rows are shared (speeds + leaders < |Φ|) or the speed
                // rows come without exps (V alone).
                Some(f) if f.speeds + f.leaders < job.hypotheses.len() || f.leaders == 1 => {
                    features_factored(job, w, &f, &observed, scratch, out)
                }
                _ => {
                    for (l, p) in out.iter_mut().zip(job.hypotheses) {
                        *l = beta * observed.reward(w, p)
                            - features_log_sum_exp(w, p, scratch, beta);
                    }
                }
            }
        }
        ModelFamily::Idm => idm_kernel(job, scratch, out),
    }
}

/// The `idm` likelihoods: `log p = β·(−(u − a_φ)²) − ln Σ_k exp(β·(−(ũ_k − a_φ)²))`.
///
/// `a_φ` depends on φ alone: one IDM evaluation per hypothesis, its `powf` shared by
/// neighbours with the same `(v0, δ)`. On a uniform U^H the sum is a Gaussian on a
/// grid ([`GaussianOnGrid`]), taken in passes over all hypotheses so that its exps
/// and logarithms vectorise: the peaks, then every `q`, then the geometric sums
/// (shared by neighbours with the same `a_φ`, all that brake at −b_max), then the
/// logarithms.
#[inline(always)]
fn idm_kernel(job: &Job<'_>, scratch: &mut LikelihoodScratch, out: &mut [f64]) {
    let (ctx, u, beta) = (job.ctx, job.u, job.model.rationality);
    let lead = ctx.leader.map(|l| (l.gap, l.v));
    let mut targets = std::mem::take(&mut scratch.targets);
    targets.clear();
    // The free-road term depends on (v0, δ) only: one `powf` per distinct pair in a
    // row (a grid whose later axis is not `desired_velocity`).
    let mut free: Option<((u64, u64), f64)> = None;
    for p in job.hypotheses {
        let idm = p.idm();
        let key = (idm.v0.to_bits(), idm.delta.to_bits());
        let free_term = match free {
            Some((k, f)) if k == key => f,
            _ => {
                let f = idm.free_term(ctx.v);
                free = Some((key, f));
                f
            }
        };
        // = idm_target(ctx, p), bit for bit.
        targets.push(idm.acceleration_with_free_term(free_term, ctx.v, lead));
    }
    let mut shape = std::mem::take(&mut scratch.shape);
    match GaussianOnGrid::new(beta, scratch.table.actions(), &mut shape) {
        Some(g) => idm_gaussian(&g, beta, u, &targets, scratch, out),
        None => {
            for (l, &a) in out.iter_mut().zip(&targets) {
                *l = beta * idm_reward(u, a) - idm_log_sum_exp(a, beta, scratch);
            }
        }
    }
    scratch.shape = shape;
    scratch.targets = targets;
}

/// `ln Σ_k exp(β·(−(ũ_k − a)²))` term by term.
#[inline(always)]
fn idm_log_sum_exp(a: f64, beta: f64, scratch: &mut LikelihoodScratch) -> f64 {
    scratch.table.idm_rewards(a, &mut scratch.rewards);
    log_sum_exp_in_place(&mut scratch.rewards, beta, exp_taylor_3e16)
}

/// [`idm_kernel`]'s passes over the hypotheses when U^H is a uniform grid `g`.
#[inline(always)]
fn idm_gaussian(
    g: &GaussianOnGrid<'_>,
    beta: f64,
    u: f64,
    targets: &[f64],
    scratch: &mut LikelihoodScratch,
    out: &mut [f64],
) {
    let n = scratch.table.actions().len();
    let mut peak_at = std::mem::take(&mut scratch.peak_at);
    let mut peak_d = std::mem::take(&mut scratch.peak_d);
    let mut peak_q = std::mem::take(&mut scratch.peak_q);
    let mut offsets = std::mem::take(&mut scratch.offsets);
    peak_at.clear();
    peak_d.clear();
    peak_q.clear();
    offsets.clear();
    for &a in targets {
        // A non-finite a_φ (k = usize::MAX) is summed term by term below.
        let (k, d) = g
            .nearest(a, scratch.table.actions())
            .unwrap_or((usize::MAX, 0.0));
        peak_at.push(k);
        peak_d.push(d);
        peak_q.push(-2.0 * g.c * d * g.step);
    }
    for q in &mut peak_q {
        *q = exp_signed(*q);
    }
    let mut last: Option<(u64, f64)> = None;
    for (h, &a) in targets.iter().enumerate() {
        let (k, d, q) = (peak_at[h], peak_d[h], peak_q[h]);
        offsets.push(beta * idm_reward(u, a) - g.c * (-d * d));
        out[h] = match last {
            Some((bits, sum)) if bits == a.to_bits() => sum,
            _ if k == usize::MAX => f64::NAN,
            _ => {
                let above = geometric_dot(q, &g.shape[1..n - k]);
                let below = geometric_dot(1.0 / q, &g.shape[1..=k]);
                let sum = 1.0 + above + below;
                last = Some((a.to_bits(), sum));
                sum
            }
        };
    }
    ln_in_place(out);
    for (h, (l, &offset)) in out.iter_mut().zip(&offsets).enumerate() {
        *l = if peak_at[h] == usize::MAX {
            let a = targets[h];
            beta * idm_reward(u, a) - idm_log_sum_exp(a, beta, scratch)
        } else {
            offset - *l
        };
    }
    scratch.peak_at = peak_at;
    scratch.peak_d = peak_d;
    scratch.peak_q = peak_q;
    scratch.offsets = offsets;
}

/// `log Σ_k exp(β·r_φ(ũ_k))` of one `features` hypothesis, term by term.
#[inline(always)]
fn features_log_sum_exp(
    w: &FeatureWeights,
    p: &HumanParams,
    scratch: &mut LikelihoodScratch,
    beta: f64,
) -> f64 {
    scratch.table.features_rewards(w, p, &mut scratch.rewards);
    log_sum_exp_in_place(&mut scratch.rewards, beta, exp_taylor_3e16)
}

/// How a `features` hypothesis set factors: Φ = speeds × leaders, row-major either
/// way round, where a *speed* is a value of V and a *leader* a triple (G, s0_h, T_h).
///
/// Why: the `features` utility is a sum `r = a_V(ũ) + b_L(ũ)` of a speed term
/// `a_V = −w_speed·(v' − V)²` and a term `b_L = −w_accel·ũ² − [leader]·cost_L(ũ)` that
/// does not involve V (`docs/model.md` §3.1), so `exp(β·r) = exp(β·a_V)·exp(β·b_L)` and
///
/// ```text
/// Σ_k exp(β·r_φ(ũ_k)) = e^{m_V + m_L} · Σ_k A_V[k]·B_L[k],
///     A_V[k] = exp(β·a_V(ũ_k) − m_V),  B_L[k] = exp(β·b_L(ũ_k) − m_L),
/// ```
///
/// with `m_V`, `m_L` the rows' maxima. On a V × T_h grid of 30 × 30 that is 60 rows
/// of exps instead of 900, and 900 dot products.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Factoring {
    speeds: usize,
    leaders: usize,
    /// V varies slowest (Φ = V × leader) rather than fastest.
    speed_major: bool,
}

impl Factoring {
    /// The factoring of `h`, if it is a row-major product of its speeds and leaders (every
    /// grid of `docs/model.md` §1 over V and the leader parameters is); a set that is not —
    /// any list of hypotheses is allowed here — takes the term-by-term path.
    fn of(h: &[HumanParams]) -> Option<Self> {
        let speed = |p: &HumanParams| p.desired_velocity.to_bits();
        let leader = |p: &HumanParams| {
            (
                p.desired_headway.to_bits(),
                p.min_gap.to_bits(),
                p.time_gap.to_bits(),
            )
        };
        let n = h.len();
        let first = h.first()?;
        // Is `h` blocks of m with `outer` constant within a block and `inner`
        // repeating the first block's? (Chunks, not `i % m`: no division per element.)
        fn blocks<O: PartialEq, I: PartialEq>(
            h: &[HumanParams],
            m: usize,
            outer: impl Fn(&HumanParams) -> O,
            inner: impl Fn(&HumanParams) -> I,
        ) -> bool {
            h.len() % m == 0
                && h.chunks_exact(m).all(|block| {
                    let o = outer(&block[0]);
                    block
                        .iter()
                        .zip(&h[..m])
                        .all(|(p, q)| outer(p) == o && inner(p) == inner(q))
                })
        }
        // Φ = V × leaders: V constant in blocks of m, the leaders repeating with period m.
        let m = h.iter().take_while(|p| speed(p) == speed(first)).count();
        if blocks(h, m, speed, leader) {
            return Some(Self {
                speeds: n / m,
                leaders: m,
                speed_major: true,
            });
        }
        // Φ = leaders × V.
        let m = h.iter().take_while(|p| leader(p) == leader(first)).count();
        if blocks(h, m, leader, speed) {
            return Some(Self {
                speeds: m,
                leaders: n / m,
                speed_major: false,
            });
        }
        None
    }

    /// The hypothesis of speed `i` and leader `j`.
    fn hypothesis(&self, i: usize, j: usize) -> usize {
        if self.speed_major {
            i * self.leaders + j
        } else {
            j * self.speeds + i
        }
    }
}

/// The log-likelihood of every hypothesis of a factored `features` set into `out`
/// (see [`Factoring`]), as
///
/// ```text
/// log p = (β·a_V(u) − m_V) + (β·b_L(u) − m_L) − ln Σ_k A_V[k]·B_L[k],
/// ```
///
/// each bracket a difference of like magnitudes, so that no large utility cancels
/// against the log-sum-exp. A hypothesis whose dot product is too small to trust
/// (the rows' peaks far apart, so that the terms that matter may have underflowed)
/// is computed term by term instead.
///
/// When the speed rows are Gaussians ([`GaussianOnGrid`]), serve at most two leaders,
/// and V lies past either end of the next speeds (most V of a grid: v' spans a few
/// tenths of a m/s), `A_V[k] = q^k·G_k` from that end, so the sum is
/// `Σ_k q^k·(G_k·B_L[k])` with `G·B_L` formed once per leader: no speed row is written.
#[inline(always)]
fn features_factored(
    job: &Job<'_>,
    w: &FeatureWeights,
    f: &Factoring,
    observed: &ObservedAction,
    scratch: &mut LikelihoodScratch,
    out: &mut [f64],
) {
    // Below ln 1e-250 the sum is recomputed: terms lost to underflow are < 1e-307
    // each, so above it they change the sum by less than 1e-50 relative.
    const LN_TRUSTED_SUM: f64 = -575.6;
    let beta = job.model.rationality;
    let n = scratch.table.actions().len();
    let mut row = std::mem::take(&mut scratch.speed_rows);
    let mut leader_rows = std::mem::take(&mut scratch.leader_rows);
    let mut shaped = std::mem::take(&mut scratch.shaped_leader_rows);
    let mut leader_offsets = std::mem::take(&mut scratch.leader_offsets);
    let mut shape = std::mem::take(&mut scratch.shape);
    let mut offsets = std::mem::take(&mut scratch.offsets);
    let mut peak_at = std::mem::take(&mut scratch.peak_at);
    let mut peak_d = std::mem::take(&mut scratch.peak_d);
    let mut peak_q = std::mem::take(&mut scratch.peak_q);
    let speed_term = |v: f64, p: &HumanParams| {
        let dv = v - p.desired_velocity;
        beta * (-w.speed * dv * dv)
    };

    leader_rows.clear();
    leader_offsets.clear();
    for j in 0..f.leaders {
        let p = &job.hypotheses[f.hypothesis(0, j)];
        scratch
            .table
            .features_leader_rewards(w, p, &mut scratch.rewards);
        let start = leader_rows.len();
        leader_rows.extend(scratch.rewards.iter().map(|&b| beta * b));
        let m = exp_shifted_by_max(&mut leader_rows[start..]);
        leader_offsets.push(beta * observed.leader_reward(w, p) - m);
    }

    // v'(ũ_k) = v + ũ_k·dt is a uniform grid unless the human stops within the step
    // (ballistic), and then the speed term is a Gaussian on it: no exp per point.
    let uniform = scratch
        .table
        .actions()
        .first()
        .is_some_and(|&u0| job.ctx.v + u0 * job.ctx.dt >= 0.0);
    let gaussian = uniform
        .then(|| GaussianOnGrid::new(beta * w.speed, scratch.table.next_speeds(), &mut shape))
        .flatten();
    // Per leader, G_k·B_L[k] from the low end and G_k·B_L[n−1−k] from the high end.
    // A geometric sum costs more than a dot product, so this pays only while a
    // speed row would serve few leaders (measured: V alone gains, 30 × 30 does not).
    let one_sided = gaussian.as_ref().filter(|_| f.leaders <= 2);
    shaped.clear();
    if let Some(g) = one_sided {
        for b in leader_rows.chunks_exact(n) {
            shaped.extend(g.shape.iter().zip(b).map(|(g, b)| g * b));
            shaped.extend(g.shape.iter().zip(b.iter().rev()).map(|(g, b)| g * b));
        }
    }

    // Each speed's peak on the grid of v', and for a peak at an end its ratio q toward
    // the other end, q = exp(∓2c·d·δ) (see `GaussianOnGrid`): the exps in one
    // vectorised pass rather than one libm call per speed.
    peak_at.clear();
    peak_d.clear();
    peak_q.clear();
    if let Some(g) = one_sided {
        for i in 0..f.speeds {
            let v0 = job.hypotheses[f.hypothesis(i, 0)].desired_velocity;
            let (k, d) = g
                .nearest(v0, scratch.table.next_speeds())
                .unwrap_or((usize::MAX, f64::NAN));
            peak_at.push(k);
            peak_d.push(d);
            let rate = 2.0 * g.c * d * g.step;
            peak_q.push(if k == 0 { -rate } else { rate });
        }
        for q in &mut peak_q {
            *q = exp_signed(*q);
        }
    }

    // Each hypothesis's sum goes to `out` and its offset to `offsets`; the logarithms
    // are taken together at the end.
    offsets.clear();
    offsets.resize(out.len(), 0.0);
    let mut finish = |h: usize, offset: f64, sum: f64| {
        out[h] = sum;
        offsets[h] = offset;
    };
    for i in 0..f.speeds {
        let p = &job.hypotheses[f.hypothesis(i, 0)];
        let v0 = p.desired_velocity;
        // Peak at an end: (the half of `shaped` that starts there, q toward the other).
        let from_end = match peak_at.get(i) {
            Some(0) => Some(0),
            Some(&k) if k == n - 1 => Some(n),
            _ => None,
        };
        if let (Some(half), Some(g)) = (from_end, one_sided) {
            let (d, q) = (peak_d[i], peak_q[i]);
            let speed_offset = speed_term(observed.v_next, p) - g.c * (-d * d);
            for j in 0..f.leaders {
                let gb = &shaped[2 * n * j + half..][..n];
                let sum = gb[0] + geometric_dot(q, &gb[1..]);
                finish(f.hypothesis(i, j), speed_offset + leader_offsets[j], sum);
            }
            continue;
        }
        row.clear();
        row.resize(n, 0.0);
        let filled = gaussian
            .as_ref()
            .and_then(|g| g.fill_row(v0, scratch.table.next_speeds(), &mut row));
        let m = filled.unwrap_or_else(|| {
            for (a, &v) in row.iter_mut().zip(scratch.table.next_speeds()) {
                *a = speed_term(v, p);
            }
            exp_shifted_by_max(&mut row)
        });
        let speed_offset = speed_term(observed.v_next, p) - m;
        for (j, b) in leader_rows.chunks_exact(n).enumerate() {
            let sum = dot_in_lanes(&row, b);
            finish(f.hypothesis(i, j), speed_offset + leader_offsets[j], sum);
        }
    }
    ln_in_place(out);
    for (h, (l, &offset)) in out.iter_mut().zip(&offsets).enumerate() {
        *l = if *l >= LN_TRUSTED_SUM {
            offset - *l
        } else {
            let p = &job.hypotheses[h];
            beta * observed.reward(w, p) - features_log_sum_exp(w, p, scratch, beta)
        };
    }
    scratch.speed_rows = row;
    scratch.leader_rows = leader_rows;
    scratch.shaped_leader_rows = shaped;
    scratch.leader_offsets = leader_offsets;
    scratch.shape = shape;
    scratch.offsets = offsets;
    scratch.peak_at = peak_at;
    scratch.peak_d = peak_d;
    scratch.peak_q = peak_q;
}

/// The observed action's own φ-independent values (`features`).
struct ObservedAction {
    accel_cost: f64,
    v_next: f64,
    gap_next: Option<f64>,
}

impl ObservedAction {
    #[inline(always)]
    fn reward(&self, w: &FeatureWeights, p: &HumanParams) -> f64 {
        let gap = self.gap_next.map(|g| (g, gap_floor(g)));
        features_reward_parts(w, p, self.accel_cost, self.v_next, gap)
    }

    /// `b_L(u)`: the utility without its speed term (see [`Factoring`]).
    #[inline(always)]
    fn leader_reward(&self, w: &FeatureWeights, p: &HumanParams) -> f64 {
        match self.gap_next {
            Some(g) => -self.accel_cost - features_leader_cost(w, p, self.v_next, g, gap_floor(g)),
            None => -self.accel_cost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{Role, State, Vehicle};
    use super::super::grid::Grid;
    use super::super::human::FeatureWeights;
    use super::super::idm::IdmParams;
    use super::*;

    fn context() -> ResponseContext {
        let car = |role, x| Vehicle {
            role,
            lane: 0,
            x,
            v: 20.0,
            length: 5.0,
        };
        let s = State::new(vec![car(Role::Robot, 40.0), car(Role::Human, 0.0)]).unwrap();
        ResponseContext::new(&s, 0.5, &IdmParams::default(), 0.1)
    }

    fn model() -> HumanModel {
        HumanModel {
            families: vec![ModelFamily::Features, ModelFamily::Idm],
            weights: FeatureWeights {
                speed: 1.0,
                accel: 1.0,
                headway: 0.3,
                safety: 1.0,
                following: 1.0,
            },
            params: HumanParams::default(),
            rationality: 1.7,
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        }
    }

    /// A list that is no grid, and a 6 × 5 grid over V × T_h (factored), of `family`.
    fn hypothesis_sets(family: ModelFamily) -> [Vec<HumanParams>; 2] {
        let list = (0..40)
            .map(|i| HumanParams {
                family,
                desired_velocity: 1.0 + i as f64,
                time_gap: 0.5 + 0.05 * i as f64,
                ..HumanParams::default()
            })
            .collect();
        let grid = (0..30)
            .map(|i| HumanParams {
                family,
                desired_velocity: 5.0 * (i / 5) as f64,
                time_gap: 0.5 + 0.5 * (i % 5) as f64,
                ..HumanParams::default()
            })
            .collect();
        [list, grid]
    }

    #[test]
    fn every_vector_width_gives_bit_identical_likelihoods() {
        let ctx = context();
        let model = model();
        for (family, hyps) in [ModelFamily::Features, ModelFamily::Idm]
            .into_iter()
            .flat_map(|f| hypothesis_sets(f).map(|h| (f, h)))
        {
            let job = Job {
                model: &model,
                family,
                ctx: &ctx,
                hypotheses: &hyps,
                u: 0.31,
            };
            let mut scratch = LikelihoodScratch::default();
            scratch.prepare(&model, &ctx);
            let mut baseline = vec![0.0; hyps.len()];
            kernel(&job, &mut scratch, &mut baseline);
            for width in VectorWidth::available() {
                let mut wide = vec![0.0; hyps.len()];
                width.run(Kernel {
                    job: &job,
                    scratch: &mut scratch,
                    out: &mut wide,
                });
                assert_eq!(bits(&wide), bits(&baseline), "{width:?}");
            }
        }
    }

    #[test]
    fn grids_over_speed_and_leader_factor_either_way_round() {
        let [list, grid] = hypothesis_sets(ModelFamily::Features);
        let f = Factoring::of(&grid).expect("V × T_h");
        assert_eq!((f.speeds, f.leaders, f.speed_major), (6, 5, true));
        assert_eq!(grid[f.hypothesis(2, 3)], grid[2 * 5 + 3]);
        // The same grid enumerated T_h × V.
        let transposed: Vec<HumanParams> = (0..30).map(|h| grid[(h % 6) * 5 + h / 6]).collect();
        let f = Factoring::of(&transposed).expect("T_h × V");
        assert_eq!((f.speeds, f.leaders, f.speed_major), (6, 5, false));
        assert_eq!(transposed[f.hypothesis(2, 3)], grid[2 * 5 + 3]);
        assert_eq!(Factoring::of(&list), None, "V and T_h change together");
    }

    #[test]
    fn several_families_are_each_scored_by_their_own_kernel() {
        let ctx = context();
        let model = model();
        let [_, features] = hypothesis_sets(ModelFamily::Features);
        let [_, idm] = hypothesis_sets(ModelFamily::Idm);
        let mut scratch = LikelihoodScratch::default();
        let (mut f, mut i, mut both) = (Vec::new(), Vec::new(), Vec::new());
        model.log_likelihoods_into(&ctx, &features, 0.31, &mut scratch, &mut f);
        model.log_likelihoods_into(&ctx, &idm, 0.31, &mut scratch, &mut i);
        let joined: Vec<HumanParams> = features.iter().chain(&idm).copied().collect();
        model.log_likelihoods_into(&ctx, &joined, 0.31, &mut scratch, &mut both);
        f.extend(&i);
        assert_eq!(bits(&both), bits(&f));
        assert_ne!(bits(&both[..30]), bits(&both[30..]), "the families differ");
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }
}
