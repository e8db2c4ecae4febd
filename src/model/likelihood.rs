//! The likelihood of one observed human action under every hypothesis at once: the
//! fast path of SPEC §3's
//!
//! ```text
//! log p(u | s, u_R, φ) = β·r_φ(s, u_R, u) − log Σ_{ũ ∈ U^H} exp(β·r_φ(s, u_R, ũ))
//! ```
//!
//! for all φ ∈ Φ, as one belief update (SPEC §4) needs it.
//!
//! [`HumanModel::log_likelihood`] is the definition, one hypothesis at a time; this
//! file computes the same numbers for a whole hypothesis set faster:
//! - everything of `r_φ(ũ)` that does not depend on φ — `ũ`, `w_accel·ũ²`, the human's
//!   next speed `v'(ũ)` and gap `g'(ũ)`, `max(g', 0.1)` — is computed once per action
//!   instead of once per (φ, action), with the same floating-point operations, so on
//!   the term-by-term path every utility `r_φ(ũ)` is bit-identical to
//!   [`HumanModel::reward`]'s;
//! - for `features`, a hypothesis set that is a grid over V and the leader
//!   parameters factors: `exp(β·r)` is a speed row times a leader row, so a 30 × 30
//!   grid needs 60 rows of exps and 900 dot products instead of 900 rows
//!   (`Factoring`);
//! - for `idm`, `a_φ` depends on φ alone: one IDM evaluation per hypothesis, not one
//!   per action, its `powf` shared by neighbours with the same `v0`, and the whole
//!   log-sum-exp shared by neighbours with the same `a_φ` (all that brake at −b_max);
//! - a utility that is a Gaussian on a uniform grid — `idm`'s `−(ũ − a_φ)²`, and the
//!   `features` speed term `−w_speed·(v' − V)²` on the grid of next speeds — has its
//!   terms computed as powers of one `exp` (`GaussianOnGrid`);
//! - the exps and logarithms of one value per hypothesis (the `q` of a Gaussian, the
//!   log of a sum) are taken in one pass over all hypotheses, with the branch-free
//!   [`exp_nonpositive`] and [`ln_normal`], so that they vectorise instead of being
//!   one libm call each;
//! - `exp` is [`exp_nonpositive`], a branch-free polynomial that the compiler inlines
//!   and vectorises, within a few ulp of libm's `exp`; its terms are summed in four
//!   interleaved partial sums. These change the log-sum-exp by a few units in the
//!   last place of the utilities it sums (`tests/model_properties.rs` checks ≤ 1e-12
//!   relative to the larger of the result and β·|r| against
//!   [`HumanModel::log_likelihood`]);
//! - the loops are compiled twice — baseline x86-64 and AVX2 — and AVX2 runs where
//!   the CPU has it; both do the same IEEE operations in the same order (no fused
//!   multiply-add), so they give bit-identical results;
//! - all buffers live in a reusable [`LikelihoodScratch`]: no allocation per call once
//!   it has grown to |U^H|.

use super::dynamics::ballistic;
use super::human::{features_free_reward, features_leader_cost, features_reward_parts};
use super::human::{FeatureWeights, ResponseContext};
use super::human::{HumanModel, HumanParams, ModelFamily};

/// Reusable memory for [`HumanModel::log_likelihoods_into`]: the φ-independent
/// per-action values of one `(s, u_R)`, one array per quantity so that the loops over
/// actions read contiguous memory and vectorise, and one row of utilities.
#[derive(Debug, Clone, Default)]
pub struct LikelihoodScratch {
    /// `ũ_k`, m/s².
    u: Vec<f64>,
    /// `w_accel·ũ_k²` (`features`).
    accel_cost: Vec<f64>,
    /// The human's next speed `v'(ũ_k)`, m/s (`features`).
    v_next: Vec<f64>,
    /// The human's next gap `g'(ũ_k)`, m (`features`, with a leader).
    gap_next: Vec<f64>,
    /// `max(g'(ũ_k), 0.1)`, m (`features`, with a leader).
    gap_floor: Vec<f64>,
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
    /// Fills the per-action values of `model`'s `family` in context `ctx`.
    fn prepare(&mut self, model: &HumanModel, family: ModelFamily, ctx: &ResponseContext) {
        let n = model.actions.len();
        self.u.clear();
        self.u.extend(model.actions.values());
        self.rewards.clear();
        self.rewards.resize(n, 0.0);
        if family == ModelFamily::Features {
            let w = &model.weights;
            self.accel_cost.clear();
            self.v_next.clear();
            self.gap_next.clear();
            self.gap_floor.clear();
            for &u in &self.u {
                // The same operations, in the same order, as `features_reward`.
                self.accel_cost.push(w.accel * u * u);
                let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
                self.v_next.push(v_next);
                let g = ctx.leader.map_or(0.0, |l| l.rear_next - x_next);
                self.gap_next.push(g);
                self.gap_floor.push(g.max(0.1));
            }
        }
    }
}

impl HumanModel {
    /// `log p(u | s, u_R, φ)` (SPEC §3) for every φ of `hypotheses`, in order, into
    /// `out`; equal to [`HumanModel::log_likelihood`] of each hypothesis within a few
    /// ulp (relative error ≤ 1e-12 is tested), computed with the φ-independent work
    /// done once (see the module documentation).
    ///
    /// Each maximal run of hypotheses of one family (one block per family in a
    /// session's model-major Φ) is one kernel call.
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
        let mut start = 0;
        while start < hypotheses.len() {
            let family = hypotheses[start].family;
            let end = start
                + hypotheses[start..]
                    .iter()
                    .position(|p| p.family != family)
                    .unwrap_or(hypotheses.len() - start);
            scratch.prepare(self, family, ctx);
            let job = Job {
                model: self,
                family,
                ctx,
                hypotheses: &hypotheses[start..end],
                u,
            };
            dispatch(&job, scratch, &mut out[start..end]);
            start = end;
        }
    }
}

/// One call's inputs, handed to the kernel of the widest vector unit the CPU has:
/// hypotheses of one family.
struct Job<'a> {
    model: &'a HumanModel,
    family: ModelFamily,
    ctx: &'a ResponseContext,
    hypotheses: &'a [HumanParams],
    u: f64,
}

/// Runs [`kernel`] compiled for AVX2 when the CPU has it (detected once, then a
/// cached load), else for the baseline target (SSE2 on x86-64).
///
/// Both paths perform the same IEEE-754 operations in the same order — no fused
/// multiply-add, a fixed summation pattern — so the results are bit-identical whichever
/// runs; only the vector width differs. (An AVX-512F build measured no faster than
/// AVX2 on the 2-core Xeon of `docs/benchmarks.md`, and slower for `idm`.)
fn dispatch(job: &Job<'_>, scratch: &mut LikelihoodScratch, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, the only requirement of this function.
        return unsafe { x86::kernel_avx2(job, scratch, out) };
    }
    kernel(job, scratch, out)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{kernel, Job, LikelihoodScratch};

    /// [`kernel`] with AVX2 enabled.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn kernel_avx2(
        job: &Job<'_>,
        scratch: &mut LikelihoodScratch,
        out: &mut [f64],
    ) {
        kernel(job, scratch, out)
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
                accel_cost: w.accel * u * u,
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
                            - features_log_sum_exp(w, p, scratch, ctx.leader.is_some(), beta);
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
    match GaussianOnGrid::new(beta, &scratch.u, &mut shape) {
        Some(g) => idm_gaussian(&g, beta, u, &targets, scratch, out),
        None => {
            for (l, &a) in out.iter_mut().zip(&targets) {
                *l = beta * (-(u - a) * (u - a)) - idm_log_sum_exp(a, beta, scratch);
            }
        }
    }
    scratch.shape = shape;
    scratch.targets = targets;
}

/// `ln Σ_k exp(β·(−(ũ_k − a)²))` term by term.
#[inline(always)]
fn idm_log_sum_exp(a: f64, beta: f64, scratch: &mut LikelihoodScratch) -> f64 {
    for (r, &ug) in scratch.rewards.iter_mut().zip(&scratch.u) {
        let d = ug - a;
        *r = -d * d;
    }
    log_sum_exp_fast(&mut scratch.rewards, beta)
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
    let n = scratch.u.len();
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
        let (k, d) = g.nearest(a, &scratch.u).unwrap_or((usize::MAX, 0.0));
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
        offsets.push(beta * (-(u - a) * (u - a)) - g.c * (-d * d));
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
            beta * (-(u - a) * (u - a)) - idm_log_sum_exp(a, beta, scratch)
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
    has_leader: bool,
    beta: f64,
) -> f64 {
    features_rewards_on_grid(w, p, scratch, has_leader);
    log_sum_exp_fast(&mut scratch.rewards, beta)
}

/// How a `features` hypothesis set factors: Φ = speeds × leaders, row-major either
/// way round, where a *speed* is a value of V and a *leader* a triple (G, s0_h, T_h).
///
/// Why: the `features` utility is a sum `r = a_V(ũ) + b_L(ũ)` of a speed term
/// `a_V = −w_speed·(v' − V)²` and a term `b_L = −w_accel·ũ² − [leader]·cost_L(ũ)` that
/// does not involve V (SPEC §3), so `exp(β·r) = exp(β·a_V)·exp(β·b_L)` and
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
    /// The factoring of `h`, if it is a row-major product of its speeds and leaders
    /// (every grid of SPEC §1 over V and the leader parameters is); a set that is
    /// not — any list of hypotheses is allowed here — takes the term-by-term path.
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
    let has_leader = job.ctx.leader.is_some();
    let n = scratch.u.len();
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
        features_leader_rewards_on_grid(w, p, scratch, has_leader);
        let start = leader_rows.len();
        leader_rows.extend(scratch.rewards.iter().map(|&b| beta * b));
        let m = exp_shifted_by_max(&mut leader_rows[start..]);
        leader_offsets.push(beta * observed.leader_reward(w, p) - m);
    }

    // v'(ũ_k) = v + ũ_k·dt is a uniform grid unless the human stops within the step
    // (ballistic), and then the speed term is a Gaussian on it: no exp per point.
    let uniform = scratch
        .u
        .first()
        .is_some_and(|&u0| job.ctx.v + u0 * job.ctx.dt >= 0.0);
    let gaussian = uniform
        .then(|| GaussianOnGrid::new(beta * w.speed, &scratch.v_next, &mut shape))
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
                .nearest(v0, &scratch.v_next)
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
            .and_then(|g| g.fill_row(v0, &scratch.v_next, &mut row));
        let m = filled.unwrap_or_else(|| {
            for (a, &v) in row.iter_mut().zip(&scratch.v_next) {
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
            beta * observed.reward(w, p) - features_log_sum_exp(w, p, scratch, has_leader, beta)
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

/// `e^x` through [`exp_nonpositive`], branch-free: `1/e^{−x}` for positive `x` (one
/// more rounding). Past ±708 it gives 0 or +∞ where libm still has subnormals or
/// finite values; for the ratios `q` of [`GaussianOnGrid`] it serves, those terms are
/// negligible in their sums (≥ 1 for `idm`; a `features` sum below 1e-250 is
/// recomputed term by term). NaN gives NaN.
#[inline(always)]
fn exp_signed(x: f64) -> f64 {
    let e = exp_nonpositive(-x.abs());
    if x > 0.0 {
        1.0 / e
    } else {
        e
    }
}

/// Replaces `x` by `exp(x_k − m)`, `m = max_k x_k`, and returns `m`.
#[inline(always)]
fn exp_shifted_by_max(x: &mut [f64]) -> f64 {
    let m = scaled_max(x, 1.0, |x| x);
    for x in x.iter_mut() {
        *x = exp_nonpositive(*x - m);
    }
    m
}

/// `Σ_k exp(−c·(x_k − μ)²)` over a uniform grid `x_k = x_0 + k·δ` (the `idm`
/// utility `r = −(ũ − a_φ)²` on U^H, with c = β), with one `exp` per μ instead of
/// one per point.
///
/// With `k*` the grid point nearest μ and `d = x_{k*} − μ`, the term `j` points
/// above or below `k*`, relative to the one at `k*`, is
///
/// ```text
/// exp(−c·((d ± jδ)² − d²)) = q_±^j · G_j,   q_± = exp(∓2c·d·δ),   G_j = exp(−c·δ²·j²),
/// ```
///
/// so the sum is `exp(−c·d²) · (1 + Σ_{j≥1} q_+^j·G_j + Σ_{j≥1} q_−^j·G_j)`: `G` is
/// computed once per call and `q^j` by multiplication. On a side that extends past
/// the peak every factor is ≤ 1; on the other `q^j ≤ exp(c·δ²·j)`, which
/// [`GaussianOnGrid::new`] keeps far from overflow (else the caller takes the
/// term-by-term path). The grid's own rounding (`x_k` is not exactly `x_0 + k·δ`)
/// moves a term by ~1e-16·2c·|x_k − μ| relative, within the rounding of utilities of
/// that size.
struct GaussianOnGrid<'a> {
    c: f64,
    /// δ, the grid's spacing.
    step: f64,
    shape: &'a [f64],
}

impl<'a> GaussianOnGrid<'a> {
    /// `shape` receives `G_j`; `None` when the grid is too coarse for `c` (the
    /// powers could overflow) or has fewer than two points.
    fn new(c: f64, x: &[f64], shape: &'a mut Vec<f64>) -> Option<Self> {
        let n = x.len();
        if n < 2 {
            return None;
        }
        let step = (x[n - 1] - x[0]) / (n - 1) as f64;
        let curvature = c * step * step;
        // q^j ≤ exp(c·δ²·j) ≤ e^300 on the growing side: no overflow, even times G_j.
        if !(step > 0.0 && curvature * n as f64 <= 300.0) {
            return None;
        }
        shape.clear();
        shape.extend((0..n).map(|j| exp_nonpositive(-curvature * (j * j) as f64)));
        Some(Self {
            c,
            step,
            shape: shape.as_slice(),
        })
    }

    /// `(k*, d)` for μ; `None` for a non-finite μ.
    #[inline(always)]
    fn nearest(&self, mu: f64, x: &[f64]) -> Option<(usize, f64)> {
        if !mu.is_finite() {
            return None;
        }
        let last = (x.len() - 1) as f64;
        let nearest = ((mu - x[0]) / self.step).round().clamp(0.0, last) as usize;
        Some((nearest, x[nearest] - mu))
    }

    /// `(k*, d, q_+)` for μ; `None` for a non-finite μ.
    #[inline(always)]
    fn peak(&self, mu: f64, x: &[f64]) -> Option<(usize, f64, f64)> {
        let (nearest, d) = self.nearest(mu, x)?;
        Some((nearest, d, (-2.0 * self.c * d * self.step).exp()))
    }
}

impl GaussianOnGrid<'_> {
    /// `row[k] = exp(−c·(x_k − μ)² − m)` with `m = −c·d²` the shift it returns (the
    /// largest term is 1); `None` for a non-finite μ.
    fn fill_row(&self, mu: f64, x: &[f64], row: &mut [f64]) -> Option<f64> {
        let (nearest, d, up) = self.peak(mu, x)?;
        row[nearest] = 1.0;
        geometric_fill(up, &self.shape[1..], &mut row[nearest + 1..]);
        let below = &mut row[..nearest];
        geometric_fill(1.0 / up, &self.shape[1..], below);
        below.reverse();
        Some(self.c * (-d * d))
    }
}

/// `out[j−1] = q^j·g_{j−1}` for j = 1…|out|, the powers as in [`geometric_dot`].
#[inline(always)]
fn geometric_fill(q: f64, g: &[f64], out: &mut [f64]) {
    let q2 = q * q;
    let q4 = q2 * q2;
    let mut powers = [q, q2, q2 * q, q4];
    let g = &g[..out.len()];
    let offset = out.len() - out.len() % LANES;
    let (body, tail) = out.split_at_mut(offset);
    for (c, gc) in body.chunks_exact_mut(LANES).zip(g.chunks_exact(LANES)) {
        for ((o, p), &gj) in c.iter_mut().zip(&mut powers).zip(gc) {
            *o = *p * gj;
            *p *= q4;
        }
    }
    for ((o, p), &gj) in tail.iter_mut().zip(powers).zip(&g[offset..]) {
        *o = p * gj;
    }
}

/// `Σ_{j=1}^{|g|} q^j·g_{j−1}`, with the powers in [`LANES`] chains
/// (`q^{4b+i} = q^i·(q⁴)^b`) so that no long chain of multiplications serialises the
/// loop; each power is within ~b ulp.
#[inline(always)]
fn geometric_dot(q: f64, g: &[f64]) -> f64 {
    let q2 = q * q;
    let q4 = q2 * q2;
    let mut powers = [q, q2, q2 * q, q4];
    let mut sums = [0.0; LANES];
    let mut chunks = g.chunks_exact(LANES);
    for c in &mut chunks {
        for ((s, p), &gj) in sums.iter_mut().zip(&mut powers).zip(c) {
            *s += *p * gj;
            *p *= q4;
        }
    }
    let mut sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for (p, &gj) in powers.iter().zip(chunks.remainder()) {
        sum += p * gj;
    }
    sum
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
        let gap = self.gap_next.map(|g| (g, g.max(0.1)));
        features_reward_parts(w, p, self.accel_cost, self.v_next, gap)
    }

    /// `b_L(u)`: the utility without its speed term (see [`Factoring`]).
    #[inline(always)]
    fn leader_reward(&self, w: &FeatureWeights, p: &HumanParams) -> f64 {
        match self.gap_next {
            Some(g) => -self.accel_cost - features_leader_cost(w, p, self.v_next, g, g.max(0.1)),
            None => -self.accel_cost,
        }
    }
}

/// `r_φ(ũ_k)` of the `features` family for every action, into `scratch.rewards`.
#[inline(always)]
fn features_rewards_on_grid(
    w: &FeatureWeights,
    p: &HumanParams,
    scratch: &mut LikelihoodScratch,
    has_leader: bool,
) {
    rewards_less_leader_cost(w, p, scratch, has_leader, |accel, v| {
        features_free_reward(w, p, accel, v)
    });
}

/// `b_L(ũ_k) = −w_accel·ũ_k² − [leader]·cost_L(ũ_k)` for every action, the part of
/// the `features` utility without V (see [`Factoring`]), into `scratch.rewards`.
#[inline(always)]
fn features_leader_rewards_on_grid(
    w: &FeatureWeights,
    p: &HumanParams,
    scratch: &mut LikelihoodScratch,
    has_leader: bool,
) {
    rewards_less_leader_cost(w, p, scratch, has_leader, |accel, _| -accel);
}

/// `free(w_accel·ũ_k², v'_k) − [leader]·cost_L(ũ_k)` for every action, into
/// `scratch.rewards`: `features_reward_parts` with the branch on `[leader]` hoisted
/// out of the loop, so that the compiler vectorises it.
#[inline(always)]
fn rewards_less_leader_cost(
    w: &FeatureWeights,
    p: &HumanParams,
    scratch: &mut LikelihoodScratch,
    has_leader: bool,
    free: impl Fn(f64, f64) -> f64,
) {
    let LikelihoodScratch {
        accel_cost,
        v_next,
        gap_next,
        gap_floor,
        rewards,
        ..
    } = scratch;
    if has_leader {
        let rows = rewards
            .iter_mut()
            .zip(accel_cost.iter())
            .zip(v_next.iter())
            .zip(gap_next.iter().zip(gap_floor.iter()));
        for (((r, &accel), &v), (&g, &g_floor)) in rows {
            *r = free(accel, v) - features_leader_cost(w, p, v, g, g_floor);
        }
    } else {
        let rows = rewards.iter_mut().zip(accel_cost.iter()).zip(v_next.iter());
        for ((r, &accel), &v) in rows {
            *r = free(accel, v);
        }
    }
}

/// Lanes of the partial maxima and sums of [`log_sum_exp_fast`].
const LANES: usize = 4;

/// `log Σ_k exp(β·r_k)` as `m + ln Σ exp(β·r_k − m)`, `m = max_k β·r_k` — the shift of
/// [`super::human::log_sum_exp_scaled`] — with [`exp_nonpositive`] and the sum taken
/// in [`LANES`] interleaved partial sums, then the remainder in order. `m` is exactly
/// the same; the sum (≥ 1, it holds `exp(0) = 1`) is within a few ulp of the
/// sequential libm one. Overwrites `r` with the terms `exp(β·r_k − m)`.
///
/// Three plain passes (maximum, terms, sum) rather than one: the middle one, all the
/// work, has no loop-carried dependency, so the compiler vectorises it.
#[inline(always)]
fn log_sum_exp_fast(r: &mut [f64], beta: f64) -> f64 {
    let m = scaled_max(r, beta, |x| x);
    for x in r.iter_mut() {
        *x = exp_nonpositive(beta * *x - m);
    }
    m + sum_in_lanes(r).ln()
}

/// `max_k β·reward(x_k)`, in [`LANES`] partial maxima then the remainder (the maximum
/// does not depend on the order).
#[inline(always)]
fn scaled_max(x: &[f64], beta: f64, reward: impl Fn(f64) -> f64) -> f64 {
    let mut peaks = [f64::NEG_INFINITY; LANES];
    let mut chunks = x.chunks_exact(LANES);
    for c in &mut chunks {
        for (m, &xk) in peaks.iter_mut().zip(c) {
            // `max` without f64::max's NaN handling: a NaN utility is skipped here as
            // there, and then makes the sum NaN as it does there.
            let y = beta * reward(xk);
            *m = if y > *m { y } else { *m };
        }
    }
    let mut m = peaks.iter().fold(f64::NEG_INFINITY, |m, &p| m.max(p));
    for &xk in chunks.remainder() {
        m = m.max(beta * reward(xk));
    }
    m
}

/// `Σ_k t_k` in [`LANES`] interleaved partial sums, then the remainder in order.
#[inline(always)]
fn sum_in_lanes(t: &[f64]) -> f64 {
    let mut sums = [0.0; LANES];
    let mut chunks = t.chunks_exact(LANES);
    for c in &mut chunks {
        for (s, &x) in sums.iter_mut().zip(c) {
            *s += x;
        }
    }
    let mut sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for &x in chunks.remainder() {
        sum += x;
    }
    sum
}

/// `Σ_k a_k·b_k` in [`LANES`] interleaved partial sums, then the remainder in order.
#[inline(always)]
fn dot_in_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut sums = [0.0; LANES];
    let mut ca = a.chunks_exact(LANES);
    let mut cb = b.chunks_exact(LANES);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for ((s, &x), &y) in sums.iter_mut().zip(x).zip(y) {
            *s += x * y;
        }
    }
    let mut sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for (&x, &y) in ca.remainder().iter().zip(cb.remainder()) {
        sum += x * y;
    }
    sum
}

/// `e^x` for `x ≤ 0`, branch-free and table-free so that loops over it vectorise.
///
/// Definition: `x = k·ln 2 + t`, `k = round(x / ln 2)`, `|t| ≤ ln 2 / 2`;
/// `e^x = 2^k · Σ_{n=0}^{13} tⁿ/n!`. The Taylor remainder is below
/// `(ln 2/2)^14/14! ≈ 4.5e-18`, so the result is within a few ulp of the exact value
/// (checked against libm's `exp` to 1e-15 relative in the tests); `exp(0)` is exactly 1.
///
/// Requirements: `x ≤ 0` or NaN. Below −708 (where `e^x < 3.3e-308`, past the normal
/// range) the result is 0, not a subnormal: only ever used for terms of a sum that is
/// at least 1, where such terms do not change a bit. NaN gives NaN.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    // 1.5·2^52: adding it rounds to an integer, which lands in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    // ln 2 split so that k·LN2_HI is exact for |k| < 2^21 (fdlibm's constants).
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const FLOOR: f64 = -708.0;
    let underflows = x < FLOOR;
    let xc = if underflows { FLOOR } else { x };
    let shifted = xc * std::f64::consts::LOG2_E + SHIFT;
    let kf = shifted - SHIFT;
    let k = (shifted.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    let t = (xc - kf * LN2_HI) - kf * LN2_LO;
    // Horner on 1/n!, n = 13 down to 0.
    let mut poly = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        poly = poly * t + c;
    }
    // k ∈ [−1021, 0] here, so 2^k is a normal number.
    let scale = f64::from_bits(((k + 1023) as u64) << 52);
    if underflows {
        0.0
    } else {
        poly * scale
    }
}

/// `ln x` for a positive normal `x`, branch-free and table-free so that loops over
/// it vectorise: musl's (fdlibm's) `log`, within 1 ulp.
///
/// Definition: `x = 2^k·(1 + f)` with `1 + f ∈ [√2/2, √2)`, `s = f/(2 + f)`, and
/// `ln(1 + f) = f − f²/2 + s·(f²/2 + R(s²))` with fdlibm's minimax `R` (error below
/// 2^−58.45); `ln x = k·ln 2 + ln(1 + f)`, ln 2 split in two for the product.
///
/// Requirements: `x` positive and normal (≥ 2^−1022, finite); [`ln_in_place`] sends
/// everything else to libm.
#[inline(always)]
pub fn ln_normal(x: f64) -> f64 {
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
    const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
    const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
    const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
    const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
    const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
    const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);
    // 2^52 as a double: or-ing a small integer into its mantissa and subtracting
    // it converts the integer exactly (vectorisable, unlike i64 → f64 on AVX2).
    const TWO52: u64 = 0x4330_0000_0000_0000;
    let bits = x.to_bits();
    // Shift the high word so that the exponent field rounds at √2/2 (musl's trick):
    // its exponent is then k + 1023 and its mantissa that of 1 + f.
    let high = (bits >> 32) + (0x3ff0_0000 - 0x3fe6_a09e);
    let biased_k = high >> 20;
    let m = (((high & 0x000f_ffff) + 0x3fe6_a09e) << 32) | (bits & 0xffff_ffff);
    let f = f64::from_bits(m) - 1.0;
    let k = f64::from_bits(TWO52 | biased_k) - (f64::from_bits(TWO52) + 1023.0);
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI
}

/// Replaces every `x` by `ln x`: [`ln_normal`] in one vectorisable pass, then libm's
/// `ln` for the inputs it does not take (zero, subnormal, negative, infinite, NaN).
#[inline(always)]
pub fn ln_in_place(x: &mut [f64]) {
    let normal = |x: f64| (f64::MIN_POSITIVE..=f64::MAX).contains(&x);
    let mut all_normal = true;
    for &v in x.iter() {
        all_normal &= normal(v);
    }
    if all_normal {
        for v in x.iter_mut() {
            *v = ln_normal(*v);
        }
    } else {
        for v in x.iter_mut() {
            *v = if normal(*v) { ln_normal(*v) } else { v.ln() };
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
            scratch.prepare(&model, family, &ctx);
            let mut baseline = vec![0.0; hyps.len()];
            kernel(&job, &mut scratch, &mut baseline);
            #[cfg(target_arch = "x86_64")]
            {
                let mut wide = vec![0.0; hyps.len()];
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2.
                    unsafe { x86::kernel_avx2(&job, &mut scratch, &mut wide) };
                    assert_eq!(bits(&wide), bits(&baseline), "avx2");
                }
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

    #[test]
    fn exp_nonpositive_matches_libm_to_a_few_ulp() {
        let mut x = 0.0;
        while x > -708.0 {
            let (fast, libm) = (exp_nonpositive(x), x.exp());
            assert!(
                ((fast - libm) / libm).abs() <= 1e-15,
                "exp({x}): {fast:e} vs {libm:e}"
            );
            x -= 0.013_7;
        }
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
        assert_eq!(exp_nonpositive(-709.0), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
    }

    #[test]
    fn ln_normal_is_within_one_ulp_of_libm() {
        let ulp = |x: f64| f64::from_bits(x.to_bits() + 1) - x;
        let mut x = f64::MIN_POSITIVE;
        while x < 1e308 {
            let near = [
                x,
                x * 1.000_000_1,
                x * std::f64::consts::SQRT_2,
                x * (std::f64::consts::SQRT_2 * (1.0 - 1e-15)),
                x * std::f64::consts::FRAC_1_SQRT_2,
            ];
            for y in near.into_iter().filter(|&y| y >= f64::MIN_POSITIVE) {
                let (fast, libm) = (ln_normal(y), y.ln());
                assert!(
                    (fast - libm).abs() <= ulp(libm.abs()),
                    "ln({y:e}): {fast:e} vs {libm:e}"
                );
            }
            x *= 1.618;
        }
        for y in [1.0, 1.0 + 1e-15, 1.0 - 1e-16, 2.0, 0.5, 1e-250, 7.25] {
            assert!(
                (ln_normal(y) - y.ln()).abs() <= ulp(y.ln().abs().max(1e-300)),
                "{y}"
            );
        }
        assert_eq!(ln_normal(1.0), 0.0);
        let mut v = vec![2.0, 0.0, 5e-324, -1.0, f64::INFINITY, f64::NAN, 1e-300];
        ln_in_place(&mut v);
        assert_eq!(v[0], 2f64.ln());
        assert_eq!(v[1], f64::NEG_INFINITY);
        assert_eq!(v[2], 5e-324f64.ln());
        assert!(v[3].is_nan() && v[5].is_nan());
        assert_eq!(v[4], f64::INFINITY);
        assert!((v[6] - 1e-300f64.ln()).abs() <= ulp(690.0));
    }
}
