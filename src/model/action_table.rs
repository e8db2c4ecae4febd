//! The φ-independent per-action values of one `(s, u_R)`: the human's next speed and
//! gap and the action cost are computed once per state, then each hypothesis's
//! utility row over them (`ActionTable::rewards`, its family's) costs a few flops per
//! action. Shared by the likelihood's kernels and the planner's rollouts; the families
//! build their rows with the reference's arithmetic, operation for operation, so the
//! rows are bit-for-bit [`HumanModel::rewards_on_grid`]'s (tested below).

use super::dynamics::ballistic;
use super::human::{HumanModel, ResponseContext};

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
            self.accel_cost.push(human.weights.accel_cost(u));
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

    /// `w_accel·ũ_k²` of each action (`features`' action cost).
    #[inline(always)]
    pub(in crate::model) fn accel_costs(&self) -> &[f64] {
        &self.accel_cost
    }

    /// The human's next gap after each action, m (0 without a leader).
    #[inline(always)]
    pub(in crate::model) fn next_gaps(&self) -> &[f64] {
        &self.gap_next
    }

    /// `max(g', 0.1)` of each next gap, m.
    #[inline(always)]
    pub(in crate::model) fn gap_floors(&self) -> &[f64] {
        &self.gap_floor
    }
}

/// `max(g', 0.1)`, m: the gap the `features` utility's `following` term divides by,
/// kept off 0.
#[inline(always)]
pub(in crate::model) fn gap_floor(g: f64) -> f64 {
    g.max(0.1)
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{Role, State, Vehicle};
    use super::super::grid::Grid;
    use super::super::human::{FeatureWeights, HumanParams, ModelFamily};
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
            families: ModelFamily::ALL.to_vec(),
            weights: w,
            params: HumanParams::default(),
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        };
        for &family in ModelFamily::ALL {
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
