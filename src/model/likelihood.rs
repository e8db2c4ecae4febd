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
//!   instead of once per (φ, action), with the same floating-point operations, so every
//!   utility `r_φ(ũ)` is bit-identical to [`HumanModel::reward`]'s;
//! - for `idm`, `a_φ` depends on φ alone: one IDM evaluation per hypothesis, not one
//!   per action, its `powf` shared by neighbours with the same `v0`, and the whole
//!   log-sum-exp shared by neighbours with the same `a_φ` (all that brake at −b_max);
//! - `exp` is [`exp_nonpositive`], a branch-free polynomial that the compiler inlines
//!   and vectorises, within a few ulp of libm's `exp`; its terms are summed in four
//!   interleaved partial sums. Both change the log-sum-exp by a few units in the last
//!   place (relative error ≲ 1e-15; `tests/model_properties.rs` checks ≤ 1e-12
//!   against [`HumanModel::log_likelihood`]);
//! - the loops are compiled twice — baseline x86-64 and AVX2 — and AVX2 runs where
//!   the CPU has it; both do the same IEEE operations in the same order (no fused
//!   multiply-add), so they give bit-identical results;
//! - all buffers live in a reusable [`LikelihoodScratch`]: no allocation per call once
//!   it has grown to |U^H|.

use super::dynamics::ballistic;
use super::human::{features_free_reward, features_leader_cost, features_reward_parts};
use super::human::{FeatureWeights, ResponseContext};
use super::human::{HumanModel, HumanModelKind, HumanParams};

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
}

impl LikelihoodScratch {
    /// Fills the per-action values of `model` in context `ctx`.
    fn prepare(&mut self, model: &HumanModel, ctx: &ResponseContext) {
        let n = model.actions.len();
        self.u.clear();
        self.u.extend(model.actions.values());
        self.rewards.clear();
        self.rewards.resize(n, 0.0);
        if let HumanModelKind::Features(w) = &model.kind {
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
    pub fn log_likelihoods_into(
        &self,
        ctx: &ResponseContext,
        hypotheses: &[HumanParams],
        u: f64,
        scratch: &mut LikelihoodScratch,
        out: &mut Vec<f64>,
    ) {
        scratch.prepare(self, ctx);
        out.clear();
        out.resize(hypotheses.len(), 0.0);
        let job = Job {
            model: self,
            ctx,
            hypotheses,
            u,
        };
        dispatch(&job, scratch, out);
    }
}

/// One call's inputs, handed to the kernel of the widest vector unit the CPU has.
struct Job<'a> {
    model: &'a HumanModel,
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
    match &model.kind {
        HumanModelKind::Features(w) => {
            let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
            let observed = ObservedAction {
                accel_cost: w.accel * u * u,
                v_next,
                gap_next: ctx.leader.map(|l| l.rear_next - x_next),
            };
            for (l, p) in out.iter_mut().zip(job.hypotheses) {
                features_rewards_on_grid(w, p, scratch, ctx.leader.is_some());
                *l = beta * observed.reward(w, p) - log_sum_exp_fast(&mut scratch.rewards, beta);
            }
        }
        HumanModelKind::Idm => {
            // a_φ depends on φ alone, and often repeats between neighbours (every
            // hypothesis that brakes at −b_max): then so does the whole log-sum-exp.
            let mut last: Option<(f64, f64)> = None;
            // The free-road term depends on (v0, δ) only: one `powf` per distinct pair
            // in a row (a grid whose later axis is not `desired_velocity`).
            let mut free: Option<((u64, u64), f64)> = None;
            let lead = ctx.leader.map(|l| (l.gap, l.v));
            for (l, p) in out.iter_mut().zip(job.hypotheses) {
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
                let a = idm.acceleration_with_free_term(free_term, ctx.v, lead);
                let lse = match last {
                    Some((a_last, lse)) if a_last.to_bits() == a.to_bits() => lse,
                    _ => {
                        for (r, &ug) in scratch.rewards.iter_mut().zip(&scratch.u) {
                            let d = ug - a;
                            *r = -d * d;
                        }
                        let lse = log_sum_exp_fast(&mut scratch.rewards, beta);
                        last = Some((a, lse));
                        lse
                    }
                };
                *l = beta * (-(u - a) * (u - a)) - lse;
            }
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
        let gap = self.gap_next.map(|g| (g, g.max(0.1)));
        features_reward_parts(w, p, self.accel_cost, self.v_next, gap)
    }
}

/// `r_φ(ũ_k)` of the `features` family for every action, into `scratch.rewards`;
/// the loop bodies are `features_reward_parts` with the branch on `[leader]` hoisted
/// out, so that the compiler vectorises them.
#[inline(always)]
fn features_rewards_on_grid(
    w: &FeatureWeights,
    p: &HumanParams,
    scratch: &mut LikelihoodScratch,
    has_leader: bool,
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
            *r = features_free_reward(w, p, accel, v) - features_leader_cost(w, p, v, g, g_floor);
        }
    } else {
        let rows = rewards.iter_mut().zip(accel_cost.iter()).zip(v_next.iter());
        for ((r, &accel), &v) in rows {
            *r = features_free_reward(w, p, accel, v);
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

    fn models() -> Vec<HumanModel> {
        let weights = FeatureWeights {
            speed: 1.0,
            accel: 1.0,
            headway: 0.3,
            safety: 1.0,
            following: 1.0,
        };
        [HumanModelKind::Features(weights), HumanModelKind::Idm]
            .into_iter()
            .map(|kind| HumanModel {
                kind,
                params: HumanParams::default(),
                rationality: 1.7,
                actions: Grid::new(-4.0, 2.0, 25).unwrap(),
            })
            .collect()
    }

    fn hypotheses() -> Vec<HumanParams> {
        (0..40)
            .map(|i| HumanParams {
                desired_velocity: 1.0 + i as f64,
                time_gap: 0.5 + 0.05 * i as f64,
                ..HumanParams::default()
            })
            .collect()
    }

    #[test]
    fn every_vector_width_gives_bit_identical_likelihoods() {
        let ctx = context();
        let hyps = hypotheses();
        for model in models() {
            let job = Job {
                model: &model,
                ctx: &ctx,
                hypotheses: &hyps,
                u: 0.31,
            };
            let mut scratch = LikelihoodScratch::default();
            scratch.prepare(&model, &ctx);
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
}
