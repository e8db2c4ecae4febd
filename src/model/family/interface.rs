//! What a model family provides: the [`Family`] trait, which each family's file
//! implements on a unit type and `family/mod.rs` dispatches to.

use crate::model::action_table::ActionTable;
use crate::model::human::{HumanModel, HumanParams, ResponseContext};
use crate::model::hypothesis::Param;
use crate::model::likelihood::{Job, LikelihoodScratch};
use crate::numerics::{exp_taylor_3e16, log_sum_exp_in_place};

/// Everything family-specific about a hypothesis φ = (family, θ) (`docs/model.md` §3).
///
/// A family states its name, its parameters and its utility `r_φ(s, u_R, u)`; the
/// other forms of the utility have defaults built from [`Family::reward`], correct but
/// slower, that a family overrides with faster ones which must give the same numbers
/// (the utilities bit for bit, the likelihoods within a few ulp: both are tested for
/// every family).
pub(in crate::model) trait Family {
    /// The wire name (`human.model`, `docs/model.md` §3).
    const NAME: &'static str;

    /// Whether the family has this field, so that a session may estimate it (the
    /// table of `docs/model.md` §1.1).
    fn estimates(param: Param) -> bool;

    /// Whether the family needs this field strictly above 0 (one it divides by).
    fn must_be_positive(param: Param) -> bool;

    /// The utility `r_φ(s, u_R, u)` of the human parameters `p` of one hypothesis: the
    /// reference every other form agrees with.
    fn reward(model: &HumanModel, ctx: &ResponseContext, p: &HumanParams, u: f64) -> f64;

    /// `r_φ` at every point of U^H, into `out` (length |U^H|).
    #[inline]
    fn rewards_on_grid(
        model: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        for (k, r) in out.iter_mut().enumerate() {
            *r = Self::reward(model, ctx, p, model.actions.value(k));
        }
    }

    /// `r_φ` on U^H from the φ-independent per-action values of `table` (filled for
    /// `model` in `ctx`), bit for bit [`Family::rewards_on_grid`]: the planner's
    /// rollouts call it once per hypothesis and step.
    #[inline(always)]
    fn table_rewards(
        table: &ActionTable,
        model: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        let _ = table;
        Self::rewards_on_grid(model, ctx, p, out)
    }

    /// `log p(u | s, u_R, φ)` (`docs/model.md` §3.3) of each of `job`'s hypotheses
    /// (all of this family) into `out`; `scratch` is prepared for `job`'s context.
    /// The default goes term by term; it runs inside the likelihood's vector-width
    /// dispatch, so it must stay `#[inline(always)]` down to its loops.
    #[inline(always)]
    fn log_likelihoods(job: &Job<'_>, scratch: &mut LikelihoodScratch, out: &mut [f64]) {
        let (model, ctx, u) = (job.model, job.ctx, job.u);
        let beta = job.beta;
        for (l, p) in out.iter_mut().zip(job.hypotheses) {
            Self::table_rewards(&scratch.table, model, ctx, p, &mut scratch.rewards);
            let lse = log_sum_exp_in_place(&mut scratch.rewards, beta, exp_taylor_3e16);
            *l = beta * Self::reward(model, ctx, p, u) - lse;
        }
    }

    /// [`Family::log_likelihoods`] of `job`'s hypotheses when their β differ: each
    /// scored with its own `p.rationality` (`job.beta` is the first's), bit for bit as
    /// in a single-β job of its β. The default is one [`Family::log_likelihoods`] call
    /// per distinct β over that β's hypotheses in their order (a grid with a
    /// `rationality` axis leaves, for each β, a grid of the other axes, which the
    /// family's fast path still factors); a family overrides it to share across β
    /// what does not depend on β.
    #[inline(always)]
    fn log_likelihoods_by_rationality(
        job: &Job<'_>,
        scratch: &mut LikelihoodScratch,
        out: &mut [f64],
    ) {
        let mut split = std::mem::take(&mut scratch.split);
        split.split(job.hypotheses);
        for g in 0..split.betas.len() {
            let (_, beta, hypotheses, group_out) = split.gather(g, job.hypotheses);
            let group = Job {
                beta,
                hypotheses,
                ..*job
            };
            Self::log_likelihoods(&group, scratch, group_out);
            split.scatter(g, out);
        }
        scratch.split = split;
    }
}
