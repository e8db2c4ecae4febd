//! The utility rows `r_φ(s, u_R, ·)` on U^H for many hypotheses in one state: the
//! terms that do not depend on φ (the human's next speed and gap, the action cost)
//! are computed once per state, then each hypothesis costs a few flops per action.
//! The arithmetic is the model's own, operation for operation, so the rows are
//! bit-for-bit [`HumanModel::rewards_on_grid`]'s (tested below).

use crate::model::human::features_reward_parts;
use crate::model::{ballistic, HumanModel, HumanParams, ModelFamily, ResponseContext};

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
        // Read by the `features` rows only.
        let w_accel = human.weights.accel;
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
        match p.family {
            ModelFamily::Features => {
                let w = &human.weights;
                for (k, out) in out.iter_mut().enumerate() {
                    let gap = self
                        .has_leader
                        .then(|| (self.gap_next[k], self.gap_floor[k]));
                    *out = features_reward_parts(w, p, self.accel_cost[k], self.v_next[k], gap);
                }
            }
            ModelFamily::Idm => {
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
    // Four independent accumulators: the serial max/add chains, not the exps, bound
    // a single-accumulator loop.
    let mut mx = [f64::NEG_INFINITY; 4];
    let chunks = r.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for i in 0..4 {
            mx[i] = mx[i].max(beta * c[i]);
        }
    }
    let mut m = mx[0].max(mx[1]).max(mx[2].max(mx[3]));
    for &x in rest {
        m = m.max(beta * x);
    }
    let mut acc = [0.0; 4];
    let chunks = r.chunks_exact(4);
    for c in chunks {
        for i in 0..4 {
            acc[i] += exp_nonpositive(beta * c[i] - m);
        }
    }
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for &x in rest {
        sum += exp_nonpositive(beta * x - m);
    }
    m + sum.ln()
}

/// `2^(j/8)`, j = 0…7.
const EXP2_EIGHTHS: [f64; 8] = [
    1.0,
    1.090_507_732_665_257_7,
    1.189_207_115_002_721,
    1.296_839_554_651_009_6,
    std::f64::consts::SQRT_2,
    1.542_210_825_407_940_7,
    1.681_792_830_507_429,
    1.834_008_086_409_342_4,
];

/// `e^x` for `x ≤ 0` as `2^n·2^(j/8)·e^r`, `k = 8n + j = round(8x/ln 2)`,
/// `|r| ≤ ln2/16`, with a degree-5 Taylor polynomial for `e^r` (truncation error
/// < 10⁻¹¹ relative). Short dependency chains: about twice libm's throughput here.
#[inline]
fn exp_nonpositive(x: f64) -> f64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0; // 1.5·2^52: adding it rounds to an integer.
    if x < -700.0 {
        return 0.0;
    }
    let kf = (x * (8.0 * std::f64::consts::LOG2_E) + SHIFTER) - SHIFTER;
    let r = x - kf * (std::f64::consts::LN_2 / 8.0);
    let k = kf as i64;
    let r2 = r * r;
    // Estrin: (1 + r) + r²·((1/2 + r/6) + r²·(1/24 + r/120)).
    let p = (1.0 + r) + r2 * ((0.5 + r * (1.0 / 6.0)) + r2 * (1.0 / 24.0 + r * (1.0 / 120.0)));
    let scale = f64::from_bits((((k >> 3) + 1023) as u64) << 52);
    p * EXP2_EIGHTHS[(k & 7) as usize] * scale
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_fast_normaliser_matches_the_models_to_1e_11() {
        let r: Vec<f64> = (0..25)
            .map(|k| -((k as f64 - 9.3) * 0.37).powi(2) - 3.0)
            .collect();
        for beta in [0.5, 1.0, 3.0] {
            for n in [1, 3, 4, 13, 25] {
                let a = super::log_sum_exp_scaled_fast(&r[..n], beta);
                let b = crate::model::human::log_sum_exp_scaled(&r[..n], beta);
                assert!(
                    (a - b).abs() <= 1e-11 * b.abs().max(1.0),
                    "{beta} {n}: {a} vs {b}"
                );
            }
        }
    }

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
