//! The human's response under one hypothesis (`docs/model.md` §3.3): the likelihood
//! of an action and the best response, from the hypothesis's utility
//! ([`HumanModel::rewards_on_grid`], its family's). These are the reference
//! definitions the fast paths (the likelihood kernels, the planner's rollouts) are
//! tested against.

use super::human::{argmax_first, HumanModel, HumanParams, ResponseContext};
use crate::numerics::log_sum_exp_reference;

impl HumanModel {
    /// `log p(u | s, u_R, φ) = β·r_φ(u) − log Σ_{ũ ∈ U^H} exp(β·r_φ(ũ))` (`docs/model.md`
    /// §3.3), with the log-sum-exp shifted by its maximum so that it never overflows.
    /// `scratch` has length |U^H|.
    pub fn log_likelihood(
        &self,
        ctx: &ResponseContext,
        p: &HumanParams,
        u: f64,
        scratch: &mut [f64],
    ) -> f64 {
        self.rewards_on_grid(ctx, p, scratch);
        let beta = p.rationality;
        beta * self.reward(ctx, p, u) - log_sum_exp_reference(scratch, beta)
    }

    /// `Q(s, u_R, φ) = argmax_{ũ ∈ U^H} r_φ(ũ)`, ties to the lowest index; returns the
    /// action's index on U^H. `scratch` has length |U^H|.
    pub fn best_response_index(
        &self,
        ctx: &ResponseContext,
        p: &HumanParams,
        scratch: &mut [f64],
    ) -> usize {
        self.rewards_on_grid(ctx, p, scratch);
        argmax_first(scratch)
    }

    /// `Q(s, u_R, φ)` as an acceleration, m/s².
    pub fn best_response(
        &self,
        ctx: &ResponseContext,
        p: &HumanParams,
        scratch: &mut [f64],
    ) -> f64 {
        self.actions
            .value(self.best_response_index(ctx, p, scratch))
    }
}
