//! What the rollouts compute per state and hypothesis: the utility rows
//! `r_φ(s, u_R, ·)` on U^H ([`ActionTable`], the model's own, bit for bit) and, for
//! the search, their log-sum-exp with the cheaper exp.

pub use crate::model::ActionTable;
use crate::numerics::{exp_table_1e11, log_sum_exp_in_lanes};

/// `log Σ_k exp(β·r_k)` with an approximate exp (relative error < 1e-11,
/// [`exp_table_1e11`]), for the search only: `m + ln Σ exp(β·r_k − m)`,
/// `m = max β·r_k`. `r` is left as it is (the rollouts take its argmax afterwards).
#[inline]
pub fn log_sum_exp_scaled_fast(r: &[f64], beta: f64) -> f64 {
    log_sum_exp_in_lanes(r, beta, exp_table_1e11)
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
                let b = crate::numerics::log_sum_exp_reference(&r[..n], beta);
                assert!(
                    (a - b).abs() <= 1e-11 * b.abs().max(1.0),
                    "{beta} {n}: {a} vs {b}"
                );
            }
        }
    }
}
