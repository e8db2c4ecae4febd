//! The `features` family (`docs/model.md` §3.1): a weighted utility over the human's
//! next speed and gap, with the session's [`FeatureWeights`].
//!
//! Its utility is defined once, from the parts that do not depend on φ
//! ([`reward_parts`]); the reference ([`Features::reward`]), the action table's rows
//! and the likelihood kernel all call it, so their utilities are bit-identical. The
//! likelihood's fast path factors a grid over V and the leader parameters
//! ([`Factoring`]).

use super::interface::Family;
use crate::model::action_table::{gap_floor, ActionTable};
use crate::model::dynamics::ballistic;
use crate::model::human::{FeatureWeights, HumanModel, HumanParams, ResponseContext};
use crate::model::hypothesis::Param;
use crate::model::likelihood::{FactoredRows, Job, LikelihoodScratch, Peaks};
use crate::numerics::{
    dot_in_lanes, exp_shifted_by_max, exp_signed, exp_taylor_3e16, geometric_dot, ln_in_place,
    log_sum_exp_in_place, GaussianOnGrid,
};

/// The `features` family.
pub(in crate::model) struct Features;

impl Family for Features {
    const NAME: &'static str = "features";

    /// All but IDM's own `a_max` and `b`.
    fn estimates(param: Param) -> bool {
        !matches!(param, Param::AMax | Param::B)
    }

    /// β only (a Boltzmann model needs β > 0): the utility divides only by
    /// `max(g', 0.1)`.
    fn must_be_positive(param: Param) -> bool {
        param == Param::Rationality
    }

    /// [`reward`] on the human's next speed and gap.
    #[inline]
    fn reward(model: &HumanModel, ctx: &ResponseContext, p: &HumanParams, u: f64) -> f64 {
        let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
        let gap_next = ctx.leader.map(|l| l.rear_next - x_next);
        reward(&model.weights, p, u, v_next, gap_next)
    }

    #[inline(always)]
    fn table_rewards(
        table: &ActionTable,
        model: &HumanModel,
        _: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        table_rewards(table, &model.weights, p, out)
    }

    /// Whether the hypotheses are a grid over V and the leader parameters, and how: it
    /// does not read β.
    type Kept = Option<Factoring>;

    #[inline(always)]
    fn keep(job: &Job<'_>, _: &mut LikelihoodScratch) -> Option<Factoring> {
        Factoring::of(job.hypotheses)
    }

    /// The factored fast path when the hypotheses are a grid over V and the leader
    /// parameters and that pays, else term by term on the action table's rows.
    #[inline(always)]
    fn score(
        job: &Job<'_>,
        factoring: &Option<Factoring>,
        scratch: &mut LikelihoodScratch,
        out: &mut [f64],
    ) {
        scored(job, *factoring, scratch, out)
    }
}

/// [`Features::score`] of `job`, whose hypotheses factor as `factoring`
/// says ([`Factoring::of`] them).
#[inline(always)]
fn scored(
    job: &Job<'_>,
    factoring: Option<Factoring>,
    scratch: &mut LikelihoodScratch,
    out: &mut [f64],
) {
    let (model, ctx, u) = (job.model, job.ctx, job.u);
    let beta = job.beta;
    let w = &model.weights;
    let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
    let observed = ObservedAction {
        accel_cost: w.accel_cost(u),
        v_next,
        gap_next: ctx.leader.map(|l| l.rear_next - x_next),
    };
    match factoring {
        // Worth it when rows are shared (speeds + leaders < |Φ|) or the speed
        // rows come without exps (V alone).
        Some(f) if f.speeds + f.leaders < job.hypotheses.len() || f.leaders == 1 => {
            factored(job, w, &f, &observed, scratch, out)
        }
        _ => {
            for (l, p) in out.iter_mut().zip(job.hypotheses) {
                *l = beta * observed.reward(w, p)
                    - log_sum_exp(&scratch.table, w, p, &mut scratch.rewards, beta);
            }
        }
    }
}

/// The `features` utility (docs/model.md §3.1) from the human's next speed `v'` and,
/// with a leader, next gap `g'`:
///
/// ```text
/// r = − w_speed·(v' − V)² − w_accel·u²
///     − [leader]( w_headway·(g' − G)² + w_safety·max(0, s0_h + T_h·v' − g')²
///                 + w_following·((s0_h + T_h·v') / max(g', 0.1))² )
/// ```
#[inline]
fn reward(w: &FeatureWeights, p: &HumanParams, u: f64, v_next: f64, gap_next: Option<f64>) -> f64 {
    reward_parts(
        w,
        p,
        w.accel_cost(u),
        v_next,
        gap_next.map(|g| (g, gap_floor(g))),
    )
}

/// The `features` utility from its φ-independent parts: `accel_cost =
/// w_accel·u²`, the next speed `v'`, and with a leader `(g', max(g', 0.1))`.
///
/// The many-hypothesis fast paths compute those parts once per action and still
/// perform exactly the same floating-point operations per hypothesis.
#[inline(always)]
fn reward_parts(
    w: &FeatureWeights,
    p: &HumanParams,
    accel_cost: f64,
    v_next: f64,
    gap_next: Option<(f64, f64)>,
) -> f64 {
    let free = free_reward(w, p, accel_cost, v_next);
    match gap_next {
        Some((g, g_floor)) => free - leader_cost(w, p, v_next, g, g_floor),
        None => free,
    }
}

/// The terms of the `features` utility that do not need a leader:
/// `− w_speed·(v' − V)² − w_accel·u²`, with `accel_cost = w_accel·u²`.
#[inline(always)]
fn free_reward(w: &FeatureWeights, p: &HumanParams, accel_cost: f64, v_next: f64) -> f64 {
    let dv = v_next - p.desired_velocity;
    -w.speed * dv * dv - accel_cost
}

/// The leader terms of the `features` utility, as a cost:
/// `w_headway·(g' − G)² + w_safety·max(0, s0_h + T_h·v' − g')² + w_following·((s0_h + T_h·v') / g_floor)²`
/// with `g_floor = max(g', 0.1)`.
#[inline(always)]
fn leader_cost(w: &FeatureWeights, p: &HumanParams, v_next: f64, g: f64, g_floor: f64) -> f64 {
    let wanted = p.min_gap + p.time_gap * v_next;
    let dg = g - p.desired_headway;
    let short = (wanted - g).max(0.0);
    let follow = wanted / g_floor;
    w.headway * dg * dg + w.safety * short * short + w.following * follow * follow
}

/// The `features` utility `r_φ(ũ_k)` for every action of `table`, into `out`.
#[inline(always)]
fn table_rewards(table: &ActionTable, w: &FeatureWeights, p: &HumanParams, out: &mut [f64]) {
    rewards_less_leader_cost(table, w, p, out, |accel, v| free_reward(w, p, accel, v));
}

/// `b_L(ũ_k) = −w_accel·ũ_k² − [leader]·cost_L(ũ_k)` for every action, into `out`:
/// the part of the `features` utility without the speed term, the one that does not
/// involve V.
#[inline(always)]
fn leader_rewards(table: &ActionTable, w: &FeatureWeights, p: &HumanParams, out: &mut [f64]) {
    rewards_less_leader_cost(table, w, p, out, |accel, _| -accel);
}

/// `free(w_accel·ũ_k², v'_k) − [leader]·cost_L(ũ_k)` for every action, into `out`:
/// [`reward_parts`] with the branch on `[leader]` hoisted out of the loop, so that
/// the compiler vectorises it.
#[inline(always)]
fn rewards_less_leader_cost(
    table: &ActionTable,
    w: &FeatureWeights,
    p: &HumanParams,
    out: &mut [f64],
    free: impl Fn(f64, f64) -> f64,
) {
    if table.has_leader() {
        let rows = out
            .iter_mut()
            .zip(table.accel_costs())
            .zip(table.next_speeds())
            .zip(table.next_gaps().iter().zip(table.gap_floors()));
        for (((r, &accel), &v), (&g, &g_floor)) in rows {
            *r = free(accel, v) - leader_cost(w, p, v, g, g_floor);
        }
    } else {
        let rows = out
            .iter_mut()
            .zip(table.accel_costs())
            .zip(table.next_speeds());
        for ((r, &accel), &v) in rows {
            *r = free(accel, v);
        }
    }
}

/// `log Σ_k exp(β·r_φ(ũ_k))` of one `features` hypothesis, term by term.
#[inline(always)]
fn log_sum_exp(
    table: &ActionTable,
    w: &FeatureWeights,
    p: &HumanParams,
    rewards: &mut [f64],
    beta: f64,
) -> f64 {
    table_rewards(table, w, p, rewards);
    log_sum_exp_in_place(rewards, beta, exp_taylor_3e16)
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
pub(in crate::model) struct Factoring {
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
///
/// The steps: the leader rows ([`Kernel::leader_rows`]); the speed rows' Gaussian, if
/// they are one ([`Kernel::gaussian`]), and then the leader rows shaped by it and each
/// speed's peak ([`Kernel::shaped_leader_rows`], [`Kernel::speed_peaks`]); per speed,
/// the sums against every leader ([`Kernel::sums_from_end`] or [`Kernel::sums_by_dot`]);
/// the logarithms ([`Kernel::finish`]).
#[inline(always)]
fn factored(
    job: &Job<'_>,
    w: &FeatureWeights,
    f: &Factoring,
    observed: &ObservedAction,
    scratch: &mut LikelihoodScratch,
    out: &mut [f64],
) {
    let LikelihoodScratch {
        table,
        rewards,
        rows,
        shape,
        peaks,
        offsets,
        ..
    } = scratch;
    let k = Kernel::new(job, w, f, observed, table);
    k.leader_rows(rewards, rows);
    let gaussian = k.gaussian(shape);
    // A geometric sum costs more than a dot product, so the one-sided sums pay only
    // while a speed row would serve few leaders (measured: V alone gains, 30 × 30
    // does not).
    let one_sided = gaussian.as_ref().filter(|_| f.leaders <= 2);
    rows.shaped_leader.clear();
    peaks.clear();
    if let Some(g) = one_sided {
        k.shaped_leader_rows(g, rows);
        k.speed_peaks(g, peaks);
    }
    // Each hypothesis's sum goes to `out` and its offset to `offsets`; the logarithms
    // are taken together at the end.
    offsets.clear();
    offsets.resize(out.len(), 0.0);
    let mut sums = Sums { out, offsets };
    for i in 0..f.speeds {
        match (peaks.end_half(i, k.n), one_sided) {
            (Some(half), Some(g)) => {
                let peak = (peaks.d[i], peaks.q[i]);
                k.sums_from_end(i, g, half, peak, rows, &mut sums)
            }
            _ => k.sums_by_dot(i, gaussian.as_ref(), rows, &mut sums),
        }
    }
    k.finish(out, offsets, rewards);
}

/// What every step of [`factored`] reads: the job, its factoring and the context's
/// per-action values (`n` actions).
struct Kernel<'a, 'j> {
    job: &'a Job<'j>,
    w: &'a FeatureWeights,
    f: &'a Factoring,
    observed: &'a ObservedAction,
    table: &'a ActionTable,
    n: usize,
}

/// Where [`factored`]'s per-hypothesis sums and offsets go.
struct Sums<'a> {
    out: &'a mut [f64],
    offsets: &'a mut [f64],
}

impl Sums<'_> {
    #[inline(always)]
    fn put(&mut self, h: usize, offset: f64, sum: f64) {
        self.out[h] = sum;
        self.offsets[h] = offset;
    }
}

impl<'a, 'j> Kernel<'a, 'j> {
    #[inline(always)]
    fn new(
        job: &'a Job<'j>,
        w: &'a FeatureWeights,
        f: &'a Factoring,
        observed: &'a ObservedAction,
        table: &'a ActionTable,
    ) -> Self {
        let n = table.actions().len();
        Self {
            job,
            w,
            f,
            observed,
            table,
            n,
        }
    }

    /// `β·a_V` at next speed `v` for the speed of `p`.
    #[inline(always)]
    fn speed_term(&self, v: f64, p: &HumanParams) -> f64 {
        let dv = v - p.desired_velocity;
        self.job.beta * (-self.w.speed * dv * dv)
    }

    /// Every leader's row `B_L` (exponentiated, shifted by its maximum `m_L`) into
    /// `rows.leader`, and its `β·b_L(u) − m_L` into `rows.leader_offsets`; `rewards`
    /// is scratch.
    #[inline(always)]
    fn leader_rows(&self, rewards: &mut [f64], rows: &mut FactoredRows) {
        let beta = self.job.beta;
        let FactoredRows {
            leader: rows,
            leader_offsets: offsets,
            ..
        } = rows;
        rows.clear();
        offsets.clear();
        for j in 0..self.f.leaders {
            let p = &self.job.hypotheses[self.f.hypothesis(0, j)];
            leader_rewards(self.table, self.w, p, rewards);
            let start = rows.len();
            rows.extend(rewards.iter().map(|&b| beta * b));
            let m = exp_shifted_by_max(&mut rows[start..]);
            offsets.push(beta * self.observed.leader_reward(self.w, p) - m);
        }
    }

    /// The speed rows' Gaussian on the next speeds, when there is one: v'(ũ_k) =
    /// v + ũ_k·dt is a uniform grid unless the human stops within the step
    /// (ballistic), and then the speed term is a Gaussian on it, with no exp per point.
    #[inline(always)]
    fn gaussian<'s>(&self, shape: &'s mut Vec<f64>) -> Option<GaussianOnGrid<'s>> {
        let ctx = self.job.ctx;
        let uniform = self
            .table
            .actions()
            .first()
            .is_some_and(|&u0| ctx.v + u0 * ctx.dt >= 0.0);
        let c = self.job.beta * self.w.speed;
        uniform
            .then(|| GaussianOnGrid::new(c, self.table.next_speeds(), shape))
            .flatten()
    }

    /// Per leader, `G_k·B_L[k]` from the low end and `G_k·B_L[n−1−k]` from the high end.
    #[inline(always)]
    fn shaped_leader_rows(&self, g: &GaussianOnGrid<'_>, rows: &mut FactoredRows) {
        let shaped = &mut rows.shaped_leader;
        for b in rows.leader.chunks_exact(self.n) {
            shaped.extend(g.shape.iter().zip(b).map(|(g, b)| g * b));
            shaped.extend(g.shape.iter().zip(b.iter().rev()).map(|(g, b)| g * b));
        }
    }

    /// Each speed's peak on the grid of v', and for a peak at an end its ratio q toward
    /// the other end, q = exp(∓2c·d·δ) (see `GaussianOnGrid`): the exps in one
    /// vectorised pass rather than one libm call per speed.
    #[inline(always)]
    fn speed_peaks(&self, g: &GaussianOnGrid<'_>, peaks: &mut Peaks) {
        for i in 0..self.f.speeds {
            let v0 = self.job.hypotheses[self.f.hypothesis(i, 0)].desired_velocity;
            let (k, d) = g
                .nearest(v0, self.table.next_speeds())
                .unwrap_or((usize::MAX, f64::NAN));
            let rate = 2.0 * g.c * d * g.step;
            peaks.push(k, d, if k == 0 { -rate } else { rate });
        }
        for q in peaks.q.iter_mut() {
            *q = exp_signed(*q);
        }
    }

    /// Speed `i`'s sums against every leader as geometric sums over the shaped leader
    /// rows from the end its peak `(d, q)` is at (`half`: 0 the low end, n the high).
    #[inline(always)]
    fn sums_from_end(
        &self,
        i: usize,
        g: &GaussianOnGrid<'_>,
        half: usize,
        (d, q): (f64, f64),
        rows: &FactoredRows,
        sums: &mut Sums<'_>,
    ) {
        let (shaped, leader_offsets) = (&rows.shaped_leader, &rows.leader_offsets);
        let n = self.n;
        let p = &self.job.hypotheses[self.f.hypothesis(i, 0)];
        let speed_offset = self.speed_term(self.observed.v_next, p) - g.c * (-d * d);
        for (j, &leader_offset) in leader_offsets.iter().enumerate() {
            let gb = &shaped[2 * n * j + half..][..n];
            let sum = gb[0] + geometric_dot(q, &gb[1..]);
            sums.put(self.f.hypothesis(i, j), speed_offset + leader_offset, sum);
        }
    }

    /// Speed `i`'s row `A_V` (from the Gaussian when it fills one, else term by
    /// term), then its dot product with every leader row.
    #[inline(always)]
    fn sums_by_dot(
        &self,
        i: usize,
        gaussian: Option<&GaussianOnGrid<'_>>,
        rows: &mut FactoredRows,
        sums: &mut Sums<'_>,
    ) {
        let FactoredRows {
            speed: row,
            leader: leader_rows,
            leader_offsets,
            ..
        } = rows;
        let p = &self.job.hypotheses[self.f.hypothesis(i, 0)];
        let next_speeds = self.table.next_speeds();
        row.clear();
        row.resize(self.n, 0.0);
        let filled = gaussian.and_then(|g| g.fill_row(p.desired_velocity, next_speeds, row));
        let m = filled.unwrap_or_else(|| {
            for (a, &v) in row.iter_mut().zip(next_speeds) {
                *a = self.speed_term(v, p);
            }
            exp_shifted_by_max(row)
        });
        let speed_offset = self.speed_term(self.observed.v_next, p) - m;
        for (j, b) in leader_rows.chunks_exact(self.n).enumerate() {
            let sum = dot_in_lanes(row, b);
            sums.put(
                self.f.hypothesis(i, j),
                speed_offset + leader_offsets[j],
                sum,
            );
        }
    }

    /// `log p = offset − ln(sum)` for every hypothesis (`out` holds the sums), and term
    /// by term where the sum is too small to trust; `rewards` is scratch.
    #[inline(always)]
    fn finish(&self, out: &mut [f64], offsets: &[f64], rewards: &mut [f64]) {
        // Below ln 1e-250 the sum is recomputed: terms lost to underflow are < 1e-307
        // each, so above it they change the sum by less than 1e-50 relative.
        const LN_TRUSTED_SUM: f64 = -575.6;
        let beta = self.job.beta;
        ln_in_place(out);
        for (h, (l, &offset)) in out.iter_mut().zip(offsets).enumerate() {
            *l = if *l >= LN_TRUSTED_SUM {
                offset - *l
            } else {
                let p = &self.job.hypotheses[h];
                beta * self.observed.reward(self.w, p)
                    - log_sum_exp(self.table, self.w, p, rewards, beta)
            };
        }
    }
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
        reward_parts(w, p, self.accel_cost, self.v_next, gap)
    }

    /// `b_L(u)`: the utility without its speed term (see [`Factoring`]).
    #[inline(always)]
    fn leader_reward(&self, w: &FeatureWeights, p: &HumanParams) -> f64 {
        match self.gap_next {
            Some(g) => -self.accel_cost - leader_cost(w, p, self.v_next, g, gap_floor(g)),
            None => -self.accel_cost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_over_speed_and_leader_factor_either_way_round() {
        let hypothesis = |v0: f64, t: f64| HumanParams {
            desired_velocity: v0,
            time_gap: t,
            ..HumanParams::default()
        };
        // A list that is no grid (V and T_h change together), and a 6 × 5 V × T_h grid.
        let list: Vec<HumanParams> = (0..40)
            .map(|i| hypothesis(1.0 + i as f64, 0.5 + 0.05 * i as f64))
            .collect();
        let grid: Vec<HumanParams> = (0..30)
            .map(|i| hypothesis(5.0 * (i / 5) as f64, 0.5 + 0.5 * (i % 5) as f64))
            .collect();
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
}
