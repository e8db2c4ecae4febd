//! `log Σ_k exp(β·r_k)`, the normaliser of the likelihood (docs/model.md §3.3), as
//!
//! ```text
//! log Σ_k exp(β·r_k) = m + ln Σ_k exp(β·r_k − m),   m = max_k β·r_k,
//! ```
//!
//! shifted by its maximum so that it never overflows and its largest term is 1 (the
//! sum is ≥ 1, so terms lost to underflow change no bit).
//!
//! [`log_sum_exp_reference`] is the definition: libm's `exp`, summed in order. The
//! fast path takes the `exp` of the caller's accuracy and sums in [`LANES`](super::LANES); it comes
//! in two memory layouts, which give the same number bit for bit for the same `exp`:
//! [`log_sum_exp_in_place`] writes the terms over `r` first (its exp loop then has no
//! dependency and vectorises, for a branch-free `exp`), and [`log_sum_exp_in_lanes`]
//! leaves `r` as it is (for an `exp` that does not vectorise, and for callers that
//! still need `r`).

use super::lanes::{max_scaled_in_lanes, sum_in_lanes, sum_of_in_lanes};

/// `log Σ_k exp(β·r_k)` with libm's `exp`, summed in order: the reference the fast
/// paths are tested against.
#[inline]
pub fn log_sum_exp_reference(r: &[f64], beta: f64) -> f64 {
    let m = r.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(beta * x));
    let sum: f64 = r.iter().map(|&x| (beta * x - m).exp()).sum();
    m + sum.ln()
}

/// `log Σ_k exp(β·r_k)` with `exp` (a fast `e^x` for `x ≤ 0`, called on `β·r_k − m`),
/// the sum in [`LANES`](super::LANES) interleaved partial sums; `r` is left as it is.
///
/// `m` is exactly the reference's; the sum is within a few ulp of the sequential one
/// plus `exp`'s own error.
#[inline(always)]
pub fn log_sum_exp_in_lanes(r: &[f64], beta: f64, exp: impl Fn(f64) -> f64) -> f64 {
    let m = max_scaled_in_lanes(r, beta);
    m + sum_of_in_lanes(r, |x| exp(beta * x - m)).ln()
}

/// [`log_sum_exp_in_lanes`], bit for bit, with the terms `exp(β·r_k − m)` written over
/// `r` before they are summed.
///
/// Three plain passes (maximum, terms, sum) rather than two: the middle one, all the
/// work, has no loop-carried dependency, so the compiler vectorises it (about 1.5×
/// faster than summing the exps as they come, measured with AVX2 and 25 terms).
#[inline(always)]
pub fn log_sum_exp_in_place(r: &mut [f64], beta: f64, exp: impl Fn(f64) -> f64) -> f64 {
    let (m, sum) = shifted_sum_exp_in_place(r, beta, exp);
    m + sum.ln()
}

/// The two parts of [`log_sum_exp_in_place`], `(m, Σ_k exp(β·r_k − m))`, the terms
/// written over `r`: for callers that take the logarithms of many sums in one
/// vectorised pass ([`super::ln_in_place`]).
#[inline(always)]
pub fn shifted_sum_exp_in_place(r: &mut [f64], beta: f64, exp: impl Fn(f64) -> f64) -> (f64, f64) {
    let m = max_scaled_in_lanes(r, beta);
    for x in r.iter_mut() {
        *x = exp(beta * *x - m);
    }
    (m, sum_in_lanes(r))
}

#[cfg(test)]
mod tests {
    use super::super::exp::{exp_table_1e11, exp_taylor_3e16};
    use super::*;

    fn rewards() -> Vec<f64> {
        (0..25)
            .map(|k| -((k as f64 - 9.3) * 0.37).powi(2) - 3.0)
            .collect()
    }

    #[test]
    fn both_layouts_give_the_same_bits() {
        let r = rewards();
        for beta in [0.5, 1.0, 3.0] {
            for n in [1, 3, 4, 13, 25] {
                let mut terms = r[..n].to_vec();
                let in_place = log_sum_exp_in_place(&mut terms, beta, exp_taylor_3e16);
                let kept = log_sum_exp_in_lanes(&r[..n], beta, exp_taylor_3e16);
                assert_eq!(in_place.to_bits(), kept.to_bits(), "{beta} {n}");
            }
        }
    }

    #[test]
    fn the_fast_paths_match_the_reference_to_their_exps_accuracy() {
        let r = rewards();
        for beta in [0.5, 1.0, 3.0] {
            for n in [1, 3, 4, 13, 25] {
                let b = log_sum_exp_reference(&r[..n], beta);
                let taylor = log_sum_exp_in_lanes(&r[..n], beta, exp_taylor_3e16);
                let table = log_sum_exp_in_lanes(&r[..n], beta, exp_table_1e11);
                assert!((taylor - b).abs() <= 1e-14 * b.abs().max(1.0), "{beta} {n}");
                assert!((table - b).abs() <= 1e-11 * b.abs().max(1.0), "{beta} {n}");
            }
        }
    }
}
