//! Reductions in [`LANES`] interleaved partial results: maxima, sums, dot products and
//! geometric sums whose loops have no loop-carried dependency on one accumulator, so
//! that the compiler vectorises them. Each fixes its summation pattern (the lanes,
//! then `(s₀ + s₁) + (s₂ + s₃)`, then the remainder in order), so a result does not
//! depend on the vector width it was compiled for.

use super::exp::exp_taylor_3e16;

/// Lanes of the partial maxima and sums: one AVX2 vector of `f64`.
pub const LANES: usize = 4;

/// `max_k β·x_k`, in [`LANES`] partial maxima then the remainder (the maximum does not
/// depend on the order). A NaN is skipped, as by `f64::max`.
#[inline(always)]
pub fn max_scaled_in_lanes(x: &[f64], beta: f64) -> f64 {
    let mut peaks = [f64::NEG_INFINITY; LANES];
    let mut chunks = x.chunks_exact(LANES);
    for c in &mut chunks {
        for (m, &xk) in peaks.iter_mut().zip(c) {
            // `max` without f64::max's NaN handling, which does not vectorise: a NaN
            // fails the comparison and is skipped all the same.
            let y = beta * xk;
            *m = if y > *m { y } else { *m };
        }
    }
    let mut m = peaks.iter().fold(f64::NEG_INFINITY, |m, &p| m.max(p));
    for &xk in chunks.remainder() {
        m = m.max(beta * xk);
    }
    m
}

/// `Σ_k f(t_k)` in [`LANES`] interleaved partial sums, then the remainder in order.
#[inline(always)]
pub(super) fn sum_of_in_lanes(t: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut sums = [0.0; LANES];
    let mut chunks = t.chunks_exact(LANES);
    for c in &mut chunks {
        for (s, &x) in sums.iter_mut().zip(c) {
            *s += f(x);
        }
    }
    let mut sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for &x in chunks.remainder() {
        sum += f(x);
    }
    sum
}

/// `Σ_k t_k` in [`LANES`] interleaved partial sums, then the remainder in order.
#[inline(always)]
pub fn sum_in_lanes(t: &[f64]) -> f64 {
    sum_of_in_lanes(t, |x| x)
}

/// `Σ_k a_k·b_k` in [`LANES`] interleaved partial sums, then the remainder in order.
#[inline(always)]
pub fn dot_in_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut sums = [0.0; LANES];
    let mut ca = a.chunks_exact(LANES);
    let mut cb = b.chunks_exact(LANES);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for ((s, &x), &y) in sums.iter_mut().zip(x).zip(y) {
            *s += x * y;
        }
    }
    let mut sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for (&x, &y) in ca.remainder().iter().zip(cb.remainder()) {
        sum += x * y;
    }
    sum
}

/// Replaces `x` by `exp(x_k − m)`, `m = max_k x_k` ([`exp_taylor_3e16`]), and
/// returns `m`: a row of exps whose largest term is 1.
#[inline(always)]
pub fn exp_shifted_by_max(x: &mut [f64]) -> f64 {
    let m = max_scaled_in_lanes(x, 1.0);
    for x in x.iter_mut() {
        *x = exp_taylor_3e16(*x - m);
    }
    m
}

/// `out[j−1] = q^j·g_{j−1}` for j = 1…|out|, the powers as in [`geometric_dot`].
#[inline(always)]
pub fn geometric_fill(q: f64, g: &[f64], out: &mut [f64]) {
    let q2 = q * q;
    let q4 = q2 * q2;
    let mut powers = [q, q2, q2 * q, q4];
    let g = &g[..out.len()];
    let offset = out.len() - out.len() % LANES;
    let (body, tail) = out.split_at_mut(offset);
    for (c, gc) in body.chunks_exact_mut(LANES).zip(g.chunks_exact(LANES)) {
        for ((o, p), &gj) in c.iter_mut().zip(&mut powers).zip(gc) {
            *o = *p * gj;
            *p *= q4;
        }
    }
    for ((o, p), &gj) in tail.iter_mut().zip(powers).zip(&g[offset..]) {
        *o = p * gj;
    }
}

/// `Σ_{j=1}^{|g|} q^j·g_{j−1}`, with the powers in [`LANES`] chains
/// (`q^{4b+i} = q^i·(q⁴)^b`) so that no long chain of multiplications serialises the
/// loop; each power is within ~b ulp.
#[inline(always)]
pub fn geometric_dot(q: f64, g: &[f64]) -> f64 {
    let q2 = q * q;
    let q4 = q2 * q2;
    let mut powers = [q, q2, q2 * q, q4];
    let mut sums = [0.0; LANES];
    let mut chunks = g.chunks_exact(LANES);
    for c in &mut chunks {
        for ((s, p), &gj) in sums.iter_mut().zip(&mut powers).zip(c) {
            *s += *p * gj;
            *p *= q4;
        }
    }
    let mut sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for (p, &gj) in powers.iter().zip(chunks.remainder()) {
        sum += p * gj;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reductions_in_lanes_agree_with_sequential_ones_to_rounding() {
        let x: Vec<f64> = (0..23)
            .map(|k| ((k * 37) % 11) as f64 * 0.37 - 2.0)
            .collect();
        let seq_max = x.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(1.5 * v));
        assert_eq!(max_scaled_in_lanes(&x, 1.5), seq_max);
        let seq: f64 = x.iter().sum();
        assert!((sum_in_lanes(&x) - seq).abs() <= 1e-13);
        let dot: f64 = x.iter().map(|v| v * v).sum();
        assert!((dot_in_lanes(&x, &x) - dot).abs() <= 1e-12);
        let q: f64 = 0.83;
        let g: Vec<f64> = (0..13).map(|j| 1.0 / (1 + j) as f64).collect();
        let want: f64 = g
            .iter()
            .enumerate()
            .map(|(j, gj)| q.powi(j as i32 + 1) * gj)
            .sum();
        assert!((geometric_dot(q, &g) - want).abs() <= 1e-14);
        let mut out = vec![0.0; 13];
        geometric_fill(q, &g, &mut out);
        for (j, o) in out.iter().enumerate() {
            assert!((o - q.powi(j as i32 + 1) * g[j]).abs() <= 1e-15, "{j}");
        }
    }

    #[test]
    fn a_nan_is_skipped_by_the_maximum() {
        let x = [1.0, f64::NAN, 3.0, -2.0, f64::NAN];
        assert_eq!(max_scaled_in_lanes(&x, 1.0), 3.0);
    }
}
