//! Confidence intervals of the study's summaries.
//!
//! - **Means** ([`mean_ci`]): Student's t interval
//!
//!   ```text
//!   x̄ ± t_{0.975, n−1} · s/√n,   s² = Σ(xᵢ − x̄)²/(n − 1)
//!   ```
//!
//!   with the quantile from the t distribution's CDF,
//!   `F(t) = 1 − ½·I_{ν/(ν+t²)}(ν/2, ½)` for t ≥ 0 (`I` the regularised incomplete
//!   beta function, evaluated by its continued fraction), inverted by bisection.
//!   n < 2 has no interval.
//! - **Proportions** ([`wilson`]): Wilson's score interval for k successes in n,
//!
//!   ```text
//!   (p̂ + z²/2n ± z·√(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n),   p̂ = k/n, z = Φ⁻¹(0.975)
//!   ```
//!
//!   which, unlike p̂ ± z·√(p̂(1−p̂)/n), stays inside [0, 1] and is not empty at k = 0
//!   or k = n (27/30 gives 0.744–0.965).
//! - **Paired differences** ([`paired`]): for every human i that both policies ran,
//!   dᵢ = xᵢ(A) − xᵢ(B), then the t interval of the dᵢ — also for 0/1 metrics, whose
//!   dᵢ ∈ {−1, 0, 1}. Pairing removes the between-human spread (v0 near the cutoff
//!   or not) that dominates unpaired intervals.

use serde::Serialize;

/// Φ⁻¹(0.975).
pub const Z95: f64 = 1.959_963_984_540_054;

/// A summarised metric: its mean, the 95 % interval (none when n is too small), and
/// the number of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub mean: Option<f64>,
    pub ci95: Option<[f64; 2]>,
    pub n: usize,
}

impl Interval {
    pub const EMPTY: Interval = Interval {
        mean: None,
        ci95: None,
        n: 0,
    };
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; |error| < 1e-14).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The continued fraction of the incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        let delta = d * c;
        h *= delta;
        if (delta - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function I_x(a, b), x ∈ [0, 1].
pub fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// The CDF of Student's t with `nu` degrees of freedom (module docs).
pub fn t_cdf(t: f64, nu: f64) -> f64 {
    let tail = 0.5 * inc_beta(0.5 * nu, 0.5, nu / (nu + t * t));
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The `p` quantile of Student's t with `nu` degrees of freedom, p ∈ (0, 1):
/// bisection of [`t_cdf`] to 1e-12.
pub fn t_quantile(p: f64, nu: f64) -> f64 {
    if p < 0.5 {
        return -t_quantile(1.0 - p, nu);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while t_cdf(hi, nu) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, nu) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The mean of the finite values of `xs` with its 95 % t interval (module docs).
pub fn mean_ci(xs: &[f64]) -> Interval {
    let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let n = xs.len();
    if n == 0 {
        return Interval::EMPTY;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Interval {
            mean: Some(mean),
            ci95: None,
            n,
        };
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = t_quantile(0.975, (n - 1) as f64) * (var / n as f64).sqrt();
    Interval {
        mean: Some(mean),
        ci95: Some([mean - half, mean + half]),
        n,
    }
}

/// Wilson's 95 % interval for `k` successes in `n` trials (module docs).
pub fn wilson(k: usize, n: usize) -> Interval {
    if n == 0 {
        return Interval::EMPTY;
    }
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let z2 = Z95 * Z95;
    let d = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / d;
    let half = Z95 * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt() / d;
    Interval {
        mean: Some(p),
        ci95: Some([(centre - half).max(0.0), (centre + half).min(1.0)]),
        n,
    }
}

/// A proportion: the values (each 0 or 1; non-finite ones skipped) with Wilson's
/// interval.
pub fn proportion(xs: &[f64]) -> Interval {
    let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let k = xs.iter().filter(|&&x| x > 0.5).count();
    wilson(k, xs.len())
}

/// The paired difference `a − b` over the indices where both are finite, with its t
/// interval (module docs).
pub fn paired(a: &[f64], b: &[f64]) -> Interval {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| x - y)
        .collect();
    mean_ci(&d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn t_quantiles_match_the_tables() {
        for (nu, q) in [
            (1.0, 12.706_204_736),
            (2.0, 4.302_652_730),
            (4.0, 2.776_445_105),
            (9.0, 2.262_157_163),
            (29.0, 2.045_229_642),
            (100.0, 1.983_971_519),
        ] {
            let t = t_quantile(0.975, nu);
            assert!(close(t, q, 1e-8), "ν = {nu}: {t} vs {q}");
        }
        assert!(close(t_quantile(0.025, 4.0), -2.776_445_105, 1e-8));
    }

    #[test]
    fn the_t_interval_of_a_small_known_sample() {
        // 1…5: mean 3, s = √2.5, s/√5 = 0.707107, t(0.975, 4) = 2.776445.
        let i = mean_ci(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(i.mean, Some(3.0));
        let [lo, hi] = i.ci95.unwrap();
        assert!(
            close(lo, 1.036_757, 1e-6) && close(hi, 4.963_243, 1e-6),
            "{lo} {hi}"
        );
        assert_eq!(i.n, 5);
        assert_eq!(mean_ci(&[2.0]).ci95, None);
        assert_eq!(mean_ci(&[f64::NAN]).n, 0);
        // No spread: the interval is the point.
        assert_eq!(mean_ci(&[1.0, 1.0, 1.0]).ci95, Some([1.0, 1.0]));
    }

    #[test]
    fn wilson_intervals_match_hand_computation() {
        let i = wilson(27, 30);
        let [lo, hi] = i.ci95.unwrap();
        assert!(
            close(lo, 0.743_789_174, 1e-8) && close(hi, 0.965_400_111, 1e-8),
            "{lo} {hi}"
        );
        let [lo, hi] = wilson(24, 30).ci95.unwrap();
        assert!(close(lo, 0.626_943_036, 1e-8) && close(hi, 0.904_948_928, 1e-8));
        let [lo, hi] = wilson(0, 10).ci95.unwrap();
        assert!(
            close(lo, 0.0, 1e-12) && close(hi, 0.277_532_800, 1e-8),
            "{lo} {hi}"
        );
        let [lo, hi] = wilson(10, 10).ci95.unwrap();
        assert!(
            close(lo, 0.722_467_200, 1e-8) && close(hi, 1.0, 1e-12),
            "{lo} {hi}"
        );
        assert_eq!(proportion(&[1.0, 0.0, 1.0, f64::NAN]).n, 3);
    }

    #[test]
    fn paired_differences_use_only_humans_both_policies_ran() {
        let a = [3.0, 5.0, f64::NAN, 4.0];
        let b = [1.0, 4.0, 2.0, 1.0];
        let i = paired(&a, &b);
        assert_eq!(i.n, 3);
        assert!(close(i.mean.unwrap(), 2.0, 1e-12));
        // Same values: the difference is exactly zero.
        assert_eq!(paired(&b, &b).ci95, Some([0.0, 0.0]));
    }
}
