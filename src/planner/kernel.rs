//! The utility rows `r_φ(s, u_R, ·)` on U^H for many hypotheses in one state: the
//! terms that do not depend on φ (the human's next speed and gap, the action cost)
//! are computed once per state, then each hypothesis costs a few flops per action.
//! The arithmetic is the model's own, operation for operation, so the rows are
//! bit-for-bit [`HumanModel::rewards_on_grid`]'s (tested below).

use crate::model::{ballistic, HumanModel, HumanModelKind, HumanParams, ResponseContext};

/// φ-independent per-action terms of one `(s, u_R)`.
#[derive(Debug, Default)]
pub struct ActionTable {
    u: Vec<f64>,
    /// `w_accel·u·u` (features).
    accel_cost: Vec<f64>,
    v_next: Vec<f64>,
    /// `g'` (features, with a leader).
    gap_next: Vec<f64>,
    /// `max(g', 0.1)`.
    gap_floor: Vec<f64>,
    has_leader: bool,
}

impl ActionTable {
    /// Fills the table for `ctx`.
    pub fn fill(&mut self, human: &HumanModel, ctx: &ResponseContext) {
        let n = human.actions.len();
        for v in [
            &mut self.u,
            &mut self.accel_cost,
            &mut self.v_next,
            &mut self.gap_next,
            &mut self.gap_floor,
        ] {
            v.resize(n, 0.0);
        }
        self.has_leader = ctx.leader.is_some();
        let w_accel = match &human.kind {
            HumanModelKind::Features(w) => w.accel,
            HumanModelKind::Idm => 0.0,
        };
        for k in 0..n {
            let u = human.actions.value(k);
            let (x_next, v_next) = ballistic(ctx.x, ctx.v, u, ctx.dt);
            let g = ctx.leader.map_or(0.0, |l| l.rear_next - x_next);
            self.u[k] = u;
            self.accel_cost[k] = w_accel * u * u;
            self.v_next[k] = v_next;
            self.gap_next[k] = g;
            self.gap_floor[k] = g.max(0.1);
        }
    }

    /// `r_φ` on U^H for the parameters `p`, into `out` (length |U^H|).
    pub fn rewards(
        &self,
        human: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        match &human.kind {
            HumanModelKind::Features(w) => {
                for k in 0..out.len() {
                    let v_next = self.v_next[k];
                    let dv = v_next - p.desired_velocity;
                    let mut r = -w.speed * dv * dv - self.accel_cost[k];
                    if self.has_leader {
                        let g = self.gap_next[k];
                        let wanted = p.min_gap + p.time_gap * v_next;
                        let dg = g - p.desired_headway;
                        let short = (wanted - g).max(0.0);
                        let follow = wanted / self.gap_floor[k];
                        r -= w.headway * dg * dg
                            + w.safety * short * short
                            + w.following * follow * follow;
                    }
                    out[k] = r;
                }
            }
            HumanModelKind::Idm => {
                let a = p
                    .idm()
                    .acceleration(ctx.v, ctx.leader.map(|l| (l.gap, l.v)));
                for (r, &u) in out.iter_mut().zip(&self.u) {
                    let d = u - a;
                    *r = -d * d;
                }
            }
        }
    }
}

/// `log Σ_k exp(β·r_k)` with an approximate exp (relative error < 1e-11), for the
/// search only: `m + ln Σ exp(β·r_k − m)`, `m = max β·r_k`.
#[inline]
pub fn log_sum_exp_scaled_fast(r: &[f64], beta: f64) -> f64 {
    let m = r.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(beta * x));
    let sum: f64 = r.iter().map(|&x| exp_nonpositive(beta * x - m)).sum();
    m + sum.ln()
}

/// `e^x` for `x ≤ 0` by `2^k·e^r`, `k = round(x/ln 2)`, `|r| ≤ ln2/2`, with a
/// degree-10 Taylor polynomial for `e^r` (truncation error < 3·10⁻¹³ relative).
#[inline]
fn exp_nonpositive(x: f64) -> f64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0; // 1.5·2^52: adding it rounds to an integer.
    if x < -700.0 {
        return 0.0;
    }
    let k = (x * std::f64::consts::LOG2_E + SHIFTER) - SHIFTER;
    let r = x - k * std::f64::consts::LN_2;
    let mut p = 1.0 / 3_628_800.0;
    for c in [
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
        p = p * r + c;
    }
    p * f64::from_bits(((k as i64 + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_fast_exp_is_accurate_to_1e_11() {
        let mut x = 0.0;
        while x > -700.0 {
            let (a, b) = (super::exp_nonpositive(x), x.exp());
            assert!((a - b).abs() <= 1e-11 * b, "{x}: {a} vs {b}");
            x -= 0.013_7;
        }
        assert_eq!(super::exp_nonpositive(-800.0), 0.0);
    }

    use super::*;
    use crate::model::{FeatureWeights, Grid, IdmParams, Role, State, Vehicle};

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
        for kind in [HumanModelKind::Features(w), HumanModelKind::Idm] {
            let human = HumanModel {
                kind,
                params: HumanParams::default(),
                rationality: 1.0,
                actions: Grid::new(-4.0, 2.0, 25).unwrap(),
            };
            for state in [&s, &lone] {
                let ctx = ResponseContext::new(state, 0.625, &IdmParams::default(), 0.1);
                let mut table = ActionTable::default();
                table.fill(&human, &ctx);
                for v0 in [0.0f64, 12.4, 23.6, 36.0] {
                    let p = HumanParams {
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
