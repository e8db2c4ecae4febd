//! The φ-independent per-action values of one `(s, u_R)` and the utility rows over
//! them: the human's next speed and gap and the action cost are computed once per
//! state, then each hypothesis costs a few flops per action. Shared by the
//! likelihood's kernels and the planner's rollouts; the arithmetic is
//! [`super::human`]'s, operation for operation, so the rows are bit-for-bit
//! [`HumanModel::rewards_on_grid`]'s (tested below).

use super::dynamics::ballistic;
use super::human::{
    features_accel_cost, features_free_reward, features_leader_cost, gap_floor, idm_reward,
    idm_target,
};
use super::human::{FeatureWeights, HumanModel, HumanParams, ModelFamily, ResponseContext};

/// φ-independent per-action values of one `(s, u_R)`, one array per quantity so that
/// the loops over actions read contiguous memory and vectorise.
#[derive(Debug, Clone, Default)]
pub struct ActionTable {
    /// `ũ_k`, m/s².
    u: Vec<f64>,
    /// `w_accel·ũ_k²` (`features`).
    accel_cost: Vec<f64>,
    /// The human's next speed `v'(ũ_k)`, m/s.
    v_next: Vec<f64>,
    /// The human's next gap `g'(ũ_k)`, m (0 without a leader).
    gap_next: Vec<f64>,
    /// `max(g'(ũ_k), 0.1)`, m.
    gap_floor: Vec<f64>,
    has_leader: bool,
}

impl ActionTable {
    /// Fills the table for `human`'s U^H in context `ctx`; no allocation once the
    /// table has grown to |U^H|.
    pub fn fill(&mut self, human: &HumanModel, ctx: &ResponseContext) {
        self.u.clear();
        self.u.extend(human.actions.values());
        self.accel_cost.clear();
        self.v_next.clear();
        self.gap_next.clear();
        self.gap_floor.clear();
        self.has_leader = ctx.leader.is_some();
        for &u in &self.u {
            self.accel_cost.push(features_accel_cost(&human.weights, u));
            let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
            self.v_next.push(v_next);
            let g = ctx.leader.map_or(0.0, |l| l.rear_next - x_next);
            self.gap_next.push(g);
            self.gap_floor.push(gap_floor(g));
        }
    }

    /// U^H, m/s².
    #[inline(always)]
    pub fn actions(&self) -> &[f64] {
        &self.u
    }

    /// The human's next speed after each action, m/s.
    #[inline(always)]
    pub fn next_speeds(&self) -> &[f64] {
        &self.v_next
    }

    /// Whether the human has a leader in `s`.
    #[inline(always)]
    pub fn has_leader(&self) -> bool {
        self.has_leader
    }

    /// `r_φ` on U^H for the parameters `p`, into `out` (length |U^H|).
    #[inline]
    pub fn rewards(
        &self,
        human: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        match p.family {
            ModelFamily::Features => self.features_rewards(&human.weights, p, out),
            ModelFamily::Idm => self.idm_rewards(idm_target(ctx, p), out),
        }
    }

    /// The `features` utility `r_φ(ũ_k)` for every action, into `out`.
    #[inline(always)]
    pub fn features_rewards(&self, w: &FeatureWeights, p: &HumanParams, out: &mut [f64]) {
        self.rewards_less_leader_cost(w, p, out, |accel, v| features_free_reward(w, p, accel, v));
    }

    /// `b_L(ũ_k) = −w_accel·ũ_k² − [leader]·cost_L(ũ_k)` for every action, into `out`:
    /// the part of the `features` utility without the speed term, the one that does not
    /// involve V.
    #[inline(always)]
    pub fn features_leader_rewards(&self, w: &FeatureWeights, p: &HumanParams, out: &mut [f64]) {
        self.rewards_less_leader_cost(w, p, out, |accel, _| -accel);
    }

    /// The `idm` utility `−(ũ_k − a)²` for every action, into `out`.
    #[inline(always)]
    pub fn idm_rewards(&self, a: f64, out: &mut [f64]) {
        for (r, &u) in out.iter_mut().zip(&self.u) {
            *r = idm_reward(u, a);
        }
    }

    /// `free(w_accel·ũ_k², v'_k) − [leader]·cost_L(ũ_k)` for every action, into `out`:
    /// `features_reward_parts` with the branch on `[leader]` hoisted
    /// out of the loop, so that the compiler vectorises it.
    #[inline(always)]
    fn rewards_less_leader_cost(
        &self,
        w: &FeatureWeights,
        p: &HumanParams,
        out: &mut [f64],
        free: impl Fn(f64, f64) -> f64,
    ) {
        if self.has_leader {
            let rows = out
                .iter_mut()
                .zip(&self.accel_cost)
                .zip(&self.v_next)
                .zip(self.gap_next.iter().zip(&self.gap_floor));
            for (((r, &accel), &v), (&g, &g_floor)) in rows {
                *r = free(accel, v) - features_leader_cost(w, p, v, g, g_floor);
            }
        } else {
            let rows = out.iter_mut().zip(&self.accel_cost).zip(&self.v_next);
            for ((r, &accel), &v) in rows {
                *r = free(accel, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{Role, State, Vehicle};
    use super::super::grid::Grid;
    use super::super::idm::IdmParams;
    use super::*;

    #[test]
    fn rows_are_bit_for_bit_the_models() {
        let s = State::new(vec![
            Vehicle {
                role: Role::Robot,
                lane: 0,
                x: 41.3,
                v: 18.7,
                length: 5.0,
            },
            Vehicle {
                role: Role::Human,
                lane: 0,
                x: 0.0,
                v: 21.2,
                length: 4.5,
            },
        ])
        .unwrap();
        let lone = State::new(vec![
            Vehicle {
                role: Role::Robot,
                lane: 1,
                x: 41.3,
                v: 18.7,
                length: 5.0,
            },
            Vehicle {
                role: Role::Human,
                lane: 0,
                x: 0.0,
                v: 0.05,
                length: 4.5,
            },
        ])
        .unwrap();
        let w = FeatureWeights {
            speed: 1.3,
            accel: 0.7,
            headway: 0.05,
            safety: 2.0,
            following: 100.0,
        };
        let human = HumanModel {
            families: vec![ModelFamily::Features, ModelFamily::Idm],
            weights: w,
            params: HumanParams::default(),
            rationality: 1.0,
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        };
        for family in [ModelFamily::Features, ModelFamily::Idm] {
            for state in [&s, &lone] {
                let ctx = ResponseContext::new(state, 0.625, &IdmParams::default(), 0.1);
                let mut table = ActionTable::default();
                table.fill(&human, &ctx);
                for v0 in [0.0f64, 12.4, 23.6, 36.0] {
                    let p = HumanParams {
                        family,
                        desired_velocity: v0.max(0.5),
                        time_gap: 1.1,
                        ..Default::default()
                    };
                    let (mut a, mut b) = (vec![0.0; 25], vec![0.0; 25]);
                    table.rewards(&human, &ctx, &p, &mut a);
                    human.rewards_on_grid(&ctx, &p, &mut b);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&a), bits(&b));
                }
            }
        }
    }
}
