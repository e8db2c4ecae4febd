//! The human's utilities `r_φ(s, u_R, u)` of docs/model.md §3.1–3.2, each defined once,
//! from the parts that do not depend on φ: the reference ([`super::HumanModel::reward`])
//! and every fast path ([`super::ActionTable`]'s rows, the likelihood kernels) call
//! these, so that their utilities are bit-identical.

use super::human::{FeatureWeights, HumanParams, ResponseContext};

/// The `features` utility (docs/model.md §3.1) from the human's next speed `v'` and,
/// with a leader, next gap `g'`:
///
/// ```text
/// r = − w_speed·(v' − V)² − w_accel·u²
///     − [leader]( w_headway·(g' − G)² + w_safety·max(0, s0_h + T_h·v' − g')²
///                 + w_following·((s0_h + T_h·v') / max(g', 0.1))² )
/// ```
#[inline]
pub(crate) fn features_reward(
    w: &FeatureWeights,
    p: &HumanParams,
    u: f64,
    v_next: f64,
    gap_next: Option<f64>,
) -> f64 {
    features_reward_parts(
        w,
        p,
        features_accel_cost(w, u),
        v_next,
        gap_next.map(|g| (g, gap_floor(g))),
    )
}

/// `w_accel·u²`, the action cost of the `features` utility.
#[inline(always)]
pub(crate) fn features_accel_cost(w: &FeatureWeights, u: f64) -> f64 {
    w.accel * u * u
}

/// `max(g', 0.1)`, m: the gap the `following` term divides by, kept off 0.
#[inline(always)]
pub(crate) fn gap_floor(g: f64) -> f64 {
    g.max(0.1)
}

/// The `features` utility from its φ-independent parts: `accel_cost =
/// w_accel·u²`, the next speed `v'`, and with a leader `(g', max(g', 0.1))`.
///
/// The many-hypothesis fast paths compute those parts once per action and still
/// perform exactly the same floating-point operations per hypothesis.
#[inline(always)]
pub(crate) fn features_reward_parts(
    w: &FeatureWeights,
    p: &HumanParams,
    accel_cost: f64,
    v_next: f64,
    gap_next: Option<(f64, f64)>,
) -> f64 {
    let free = features_free_reward(w, p, accel_cost, v_next);
    match gap_next {
        Some((g, g_floor)) => free - features_leader_cost(w, p, v_next, g, g_floor),
        None => free,
    }
}

/// The terms of the `features` utility that do not need a leader:
/// `− w_speed·(v' − V)² − w_accel·u²`, with `accel_cost = w_accel·u²`.
#[inline(always)]
pub(crate) fn features_free_reward(
    w: &FeatureWeights,
    p: &HumanParams,
    accel_cost: f64,
    v_next: f64,
) -> f64 {
    let dv = v_next - p.desired_velocity;
    -w.speed * dv * dv - accel_cost
}

/// The leader terms of the `features` utility, as a cost:
/// `w_headway·(g' − G)² + w_safety·max(0, s0_h + T_h·v' − g')² + w_following·((s0_h + T_h·v') / g_floor)²`
/// with `g_floor = max(g', 0.1)`.
#[inline(always)]
pub(crate) fn features_leader_cost(
    w: &FeatureWeights,
    p: &HumanParams,
    v_next: f64,
    g: f64,
    g_floor: f64,
) -> f64 {
    let wanted = p.min_gap + p.time_gap * v_next;
    let dg = g - p.desired_headway;
    let short = (wanted - g).max(0.0);
    let follow = wanted / g_floor;
    w.headway * dg * dg + w.safety * short * short + w.following * follow * follow
}

/// a_φ of the `idm` family (docs/model.md §3.2): the IDM acceleration of the human in
/// `s` under `p`, m/s².
#[inline]
pub(crate) fn idm_target(ctx: &ResponseContext, p: &HumanParams) -> f64 {
    p.idm()
        .acceleration(ctx.v, ctx.leader.map(|l| (l.gap, l.v)))
}

/// The `idm` utility `r = −(u − a_φ)²` for the target `a = a_φ`.
#[inline(always)]
pub(crate) fn idm_reward(u: f64, a: f64) -> f64 {
    let d = u - a;
    -d * d
}
