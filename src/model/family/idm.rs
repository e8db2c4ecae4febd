//! The `idm` family (`docs/model.md` §3.2): an IDM driver with unknown parameters,
//! `r = −(u − a_φ)²`, a_φ the IDM acceleration of the human in `s` (the IDM itself is
//! [`crate::model::idm`], shared with the background vehicles).
//!
//! `a_φ` depends on φ alone, so the likelihood's fast path evaluates the IDM once per
//! hypothesis, not once per action, and sums the Gaussian `exp(β·r)` on a uniform
//! U^H as powers of one `exp` ([`GaussianOnGrid`]).

use super::interface::Family;
use crate::model::action_table::ActionTable;
use crate::model::human::{HumanModel, HumanParams, ResponseContext};
use crate::model::hypothesis::Param;
use crate::model::likelihood::{Job, LikelihoodScratch};
use crate::numerics::{
    exp_signed, exp_taylor_3e16, geometric_dot, ln_in_place, log_sum_exp_in_place, GaussianOnGrid,
};

/// The `idm` family.
pub(in crate::model) struct Idm;

impl Family for Idm {
    const NAME: &'static str = "idm";

    /// All but the desired headway G, which the IDM does not have.
    fn estimates(param: Param) -> bool {
        param != Param::DesiredHeadway
    }

    /// v0, a_max and b, which the IDM divides by, and β.
    fn must_be_positive(param: Param) -> bool {
        matches!(
            param,
            Param::DesiredVelocity | Param::AMax | Param::B | Param::Rationality
        )
    }

    #[inline]
    fn reward(_: &HumanModel, ctx: &ResponseContext, p: &HumanParams, u: f64) -> f64 {
        reward(u, target(ctx, p))
    }

    #[inline]
    fn rewards_on_grid(
        model: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        let a = target(ctx, p);
        for (k, r) in out.iter_mut().enumerate() {
            *r = reward(model.actions.value(k), a);
        }
    }

    #[inline(always)]
    fn table_rewards(
        table: &ActionTable,
        _: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        table_rewards(table, target(ctx, p), out)
    }

    /// `a_φ` of each hypothesis, in `scratch.targets`: it does not read β.
    type Kept = ();

    #[inline(always)]
    fn keep(job: &Job<'_>, scratch: &mut LikelihoodScratch) {
        fill_targets(job, &mut scratch.targets)
    }

    /// `log p = β·(−(u − a_φ)²) − ln Σ_k exp(β·(−(ũ_k − a_φ)²))`.
    ///
    /// `a_φ` depends on φ alone: one IDM evaluation per hypothesis, its `powf` shared by
    /// neighbours with the same `(v0, δ)`. On a uniform U^H the sum is a Gaussian on a
    /// grid ([`GaussianOnGrid`]), taken in passes over all hypotheses so that its exps
    /// and logarithms vectorise: the peaks, then every `q`, then the geometric sums
    /// (shared by neighbours with the same `a_φ`, all that brake at −b_max), then the
    /// logarithms.
    #[inline(always)]
    fn score(job: &Job<'_>, _: &(), scratch: &mut LikelihoodScratch, out: &mut [f64]) {
        let targets = std::mem::take(&mut scratch.targets);
        scored(job.beta, job.u, &targets, scratch, out);
        scratch.targets = targets;
    }
}

/// `a_φ` of each of `job`'s hypotheses, in order, into `targets`.
#[inline(always)]
fn fill_targets(job: &Job<'_>, targets: &mut Vec<f64>) {
    let ctx = job.ctx;
    let lead = ctx.leader.map(|l| (l.gap, l.v));
    targets.clear();
    // The free-road term depends on (v0, δ) only: one `powf` per distinct pair in a
    // row (a grid whose later axes are not `desired_velocity`).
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
        // = target(ctx, p), bit for bit.
        targets.push(idm.acceleration_with_free_term(free_term, ctx.v, lead));
    }
}

/// The log-likelihoods of hypotheses of rationality `beta` and IDM targets `targets`
/// into `out`.
#[inline(always)]
fn scored(beta: f64, u: f64, targets: &[f64], scratch: &mut LikelihoodScratch, out: &mut [f64]) {
    let mut shape = std::mem::take(&mut scratch.shape);
    match GaussianOnGrid::new(beta, scratch.table.actions(), &mut shape) {
        Some(g) => gaussian(&g, beta, u, targets, scratch, out),
        None => {
            for (l, &a) in out.iter_mut().zip(targets) {
                *l = beta * reward(u, a)
                    - log_sum_exp(&scratch.table, a, beta, &mut scratch.rewards);
            }
        }
    }
    scratch.shape = shape;
}

/// a_φ: the IDM acceleration of the human in `s` under `p`, m/s².
#[inline]
fn target(ctx: &ResponseContext, p: &HumanParams) -> f64 {
    p.idm()
        .acceleration(ctx.v, ctx.leader.map(|l| (l.gap, l.v)))
}

/// The `idm` utility `r = −(u − a_φ)²` for the target `a = a_φ`.
#[inline(always)]
fn reward(u: f64, a: f64) -> f64 {
    let d = u - a;
    -d * d
}

/// The `idm` utility `−(ũ_k − a)²` for every action of `table`, into `out`.
#[inline(always)]
fn table_rewards(table: &ActionTable, a: f64, out: &mut [f64]) {
    for (r, &u) in out.iter_mut().zip(table.actions()) {
        *r = reward(u, a);
    }
}

/// `ln Σ_k exp(β·(−(ũ_k − a)²))` term by term.
#[inline(always)]
fn log_sum_exp(table: &ActionTable, a: f64, beta: f64, rewards: &mut [f64]) -> f64 {
    table_rewards(table, a, rewards);
    log_sum_exp_in_place(rewards, beta, exp_taylor_3e16)
}

/// [`Idm::score`]'s passes over the hypotheses when U^H is a uniform grid `g`.
#[inline(always)]
fn gaussian(
    g: &GaussianOnGrid<'_>,
    beta: f64,
    u: f64,
    targets: &[f64],
    scratch: &mut LikelihoodScratch,
    out: &mut [f64],
) {
    let LikelihoodScratch {
        table,
        rewards,
        peaks,
        offsets,
        ..
    } = scratch;
    let n = table.actions().len();
    peaks.clear();
    offsets.clear();
    for &a in targets {
        // A non-finite a_φ (k = usize::MAX) is summed term by term below.
        let (k, d) = g.nearest(a, table.actions()).unwrap_or((usize::MAX, 0.0));
        peaks.push(k, d, -2.0 * g.c * d * g.step);
    }
    for q in &mut peaks.q {
        *q = exp_signed(*q);
    }
    let mut last: Option<(u64, f64)> = None;
    for (h, &a) in targets.iter().enumerate() {
        let (k, d, q) = (peaks.at[h], peaks.d[h], peaks.q[h]);
        offsets.push(beta * reward(u, a) - g.c * (-d * d));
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
    for (h, (l, &offset)) in out.iter_mut().zip(offsets.iter()).enumerate() {
        *l = if peaks.at[h] == usize::MAX {
            let a = targets[h];
            beta * reward(u, a) - log_sum_exp(table, a, beta, rewards)
        } else {
            offset - *l
        };
    }
}
