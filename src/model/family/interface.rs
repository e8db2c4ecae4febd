//! What a model family provides: the [`Family`] trait, which each family's file
//! implements on a unit type and `family/mod.rs` dispatches to.

use crate::model::action_table::ActionTable;
use crate::model::human::{HumanModel, HumanParams, ResponseContext};
use crate::model::hypothesis::Param;
use crate::model::likelihood::{Job, LikelihoodScratch};

/// Everything family-specific about a hypothesis φ = (family, θ) (`docs/model.md` §3).
///
/// A family states its name, its parameters, its utility `r_φ(s, u_R, u)` and its
/// likelihood kernel ([`Family::keep`] and [`Family::score`]); the other forms of the
/// utility have defaults built from [`Family::reward`], correct but slower, that a
/// family overrides with faster ones which must give the same numbers (the utilities
/// bit for bit, the likelihoods within a few ulp of a kernel term by term on the
/// defaults: both are tested for every family). The loops over a job's hypotheses
/// and over its β are stated once, here.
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

    /// What the family's likelihood computes from a job's hypotheses without reading
    /// β (`features`' factoring, `idm`'s `a_φ` in `scratch.targets`): kept across the
    /// β of a grid with a `rationality` axis, whose other parameters repeat.
    type Kept;

    /// [`Family::Kept`] of `job`'s hypotheses; `scratch` is prepared for `job`'s
    /// context.
    fn keep(job: &Job<'_>, scratch: &mut LikelihoodScratch) -> Self::Kept;

    /// `log p(u | s, u_R, φ)` (`docs/model.md` §3.3) of each of `job`'s hypotheses
    /// (all of this family, of rationality `job.beta`) into `out`, from what
    /// [`Family::keep`] kept of them. It runs inside the likelihood's vector-width
    /// dispatch, so it must stay `#[inline(always)]` down to its loops.
    fn score(job: &Job<'_>, kept: &Self::Kept, scratch: &mut LikelihoodScratch, out: &mut [f64]);

    /// `log p(u | s, u_R, φ)` of each of `job`'s hypotheses (of one β) into `out`.
    #[inline(always)]
    fn log_likelihoods(job: &Job<'_>, scratch: &mut LikelihoodScratch, out: &mut [f64]) {
        let kept = Self::keep(job, scratch);
        Self::score(job, &kept, scratch, out)
    }

    /// [`Family::log_likelihoods`] of `job`'s hypotheses when their β differ: each
    /// scored with its own `p.rationality` (`job.beta` is the first's), bit for bit as
    /// in a single-β job of its β, one β's hypotheses at a time in their order, with
    /// [`Family::keep`] called again only when the hypotheses other than β change.
    /// The loop is here, not behind a closure: a closure's body is a function of its
    /// own, which the compiler need not inline into the vector-width dispatch.
    #[inline(always)]
    fn log_likelihoods_by_rationality(
        job: &Job<'_>,
        scratch: &mut LikelihoodScratch,
        out: &mut [f64],
    ) {
        let mut split = std::mem::take(&mut scratch.split);
        split.split(job.hypotheses);
        let mut kept = None;
        for g in 0..split.betas.len() {
            let (same, beta, hypotheses, group_out) = split.gather(g, job.hypotheses);
            let group = Job {
                beta,
                hypotheses,
                ..*job
            };
            if !same || kept.is_none() {
                kept = Some(Self::keep(&group, scratch));
            }
            if let Some(kept) = &kept {
                Self::score(&group, kept, scratch, group_out);
            }
            split.scatter(g, out);
        }
        scratch.split = split;
    }
}
