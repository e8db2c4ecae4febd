//! Two fast `e^x` for `x ≤ 0`, named for how they compute it and how close they come:
//! measured against libm's `exp` over 2·10⁷ points of `[−708, 0]`, the Taylor one is
//! within 2.3·10⁻¹⁶ relative (one ulp) and the table one within 9.7·10⁻¹².
//! The likelihoods, the belief update and the planner use the first; only tests call
//! the second (the log-sum-exp tests run both).

/// Where [`exp_taylor_3e16`]'s range ends: below it (`e^x < 3.3·10⁻³⁰⁸`, past the
/// normal range) the result is 0, not libm's subnormal.
pub const EXP_TAYLOR_FLOOR: f64 = -708.0;

/// Below this [`exp_table_1e11`] gives 0 (libm: at most `e^−700 ≈ 9.9·10⁻³⁰⁵`).
#[cfg(test)]
const EXP_TABLE_FLOOR: f64 = -700.0;

/// `e^x` for `x ≤ 0` within 3·10⁻¹⁶ relative of libm, branch-free and table-free so
/// that loops over it vectorise.
///
/// Definition: `x = k·ln 2 + t`, `k = round(x / ln 2)`, `|t| ≤ ln 2 / 2`;
/// `e^x = 2^k · Σ_{n=0}^{13} tⁿ/n!`. The Taylor remainder is below
/// `(ln 2/2)^14/14! ≈ 4.5e-18`, so the result is within a few ulp of the exact value
/// (measured: within 2.3·10⁻¹⁶ of libm's `exp`); `exp(0)` is exactly 1.
///
/// Requirements: `x ≤ 0` or NaN. Below [`EXP_TAYLOR_FLOOR`] the result is 0, not a
/// subnormal: only ever used for terms of a sum that is at least 1, where such terms
/// do not change a bit, or where the caller checks the range. NaN gives NaN.
#[inline(always)]
pub fn exp_taylor_3e16(x: f64) -> f64 {
    // 1.5·2^52: adding it rounds to an integer, which lands in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    // ln 2 split so that k·LN2_HI is exact for |k| < 2^21 (fdlibm's constants).
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    let underflows = x < EXP_TAYLOR_FLOOR;
    let xc = if underflows { EXP_TAYLOR_FLOOR } else { x };
    let shifted = xc * std::f64::consts::LOG2_E + SHIFT;
    let kf = shifted - SHIFT;
    let k = (shifted.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    let t = (xc - kf * LN2_HI) - kf * LN2_LO;
    // Horner on 1/n!, n = 13 down to 0.
    let mut poly = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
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
        poly = poly * t + c;
    }
    // k ∈ [−1021, 0] here, so 2^k is a normal number.
    let scale = f64::from_bits(((k + 1023) as u64) << 52);
    if underflows {
        0.0
    } else {
        poly * scale
    }
}

/// `2^(j/8)`, j = 0…7.
#[cfg(test)]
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

/// `e^x` for `x ≤ 0` within 10⁻¹¹ relative; test-only.
///
/// Definition: `e^x = 2^n·2^(j/8)·e^r`, `k = 8n + j = round(8x/ln 2)`,
/// `|r| ≤ ln2/16`, with a degree-5 Taylor polynomial for `e^r` (truncation error
/// < 10⁻¹¹ relative; measured: 9.7·10⁻¹² against libm). Short dependency chains:
/// about twice libm's throughput, though the table lookup does not vectorise.
///
/// Requirements: `x ≤ 0`. Below −700 the result is 0.
#[cfg(test)]
#[inline(always)]
pub(super) fn exp_table_1e11(x: f64) -> f64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0; // 1.5·2^52: adding it rounds to an integer.
    if x < EXP_TABLE_FLOOR {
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

/// `e^x` of either sign through [`exp_taylor_3e16`], branch-free: `1/e^{−x}` for
/// positive `x` (one more rounding). Past ±708 it gives 0 or +∞ where libm still has
/// subnormals or finite values; for the ratios `q` of a
/// [`GaussianOnGrid`](super::GaussianOnGrid) it serves, those terms are negligible in
/// their sums. NaN gives NaN.
#[inline(always)]
pub fn exp_signed(x: f64) -> f64 {
    let e = exp_taylor_3e16(-x.abs());
    if x > 0.0 {
        1.0 / e
    } else {
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_taylor_exp_is_within_3e_16_of_libm() {
        let mut x = 0.0;
        while x > EXP_TAYLOR_FLOOR {
            let (fast, libm) = (exp_taylor_3e16(x), x.exp());
            assert!(
                ((fast - libm) / libm).abs() <= 3e-16,
                "exp({x}): {fast:e} vs {libm:e}"
            );
            x -= 0.013_7;
        }
        assert_eq!(exp_taylor_3e16(0.0), 1.0);
        assert_eq!(exp_taylor_3e16(-0.0), 1.0);
        assert_eq!(exp_taylor_3e16(-709.0), 0.0);
        assert_eq!(exp_taylor_3e16(f64::NEG_INFINITY), 0.0);
        assert!(exp_taylor_3e16(f64::NAN).is_nan());
    }

    #[test]
    fn the_table_exp_is_within_1e_11_of_libm() {
        let mut x = 0.0;
        while x > EXP_TABLE_FLOOR {
            let (a, b) = (exp_table_1e11(x), x.exp());
            assert!((a - b).abs() <= 1e-11 * b, "{x}: {a} vs {b}");
            x -= 0.013_7;
        }
        assert_eq!(exp_table_1e11(-800.0), 0.0);
    }

    #[test]
    fn the_signed_exp_inverts_for_positive_arguments() {
        for x in [0.0, 0.3, 5.0, 300.0] {
            assert_eq!(exp_signed(x), 1.0 / exp_taylor_3e16(-x));
            assert_eq!(exp_signed(-x), exp_taylor_3e16(-x));
        }
        assert!(exp_signed(f64::NAN).is_nan());
    }
}
