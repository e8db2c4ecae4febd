//! A vectorisable natural logarithm beside libm's.

/// `ln x` for a positive normal `x`, branch-free and table-free so that loops over
/// it vectorise: musl's (fdlibm's) `log`, within 1 ulp.
///
/// Definition: `x = 2^k·(1 + f)` with `1 + f ∈ [√2/2, √2)`, `s = f/(2 + f)`, and
/// `ln(1 + f) = f − f²/2 + s·(f²/2 + R(s²))` with fdlibm's minimax `R` (error below
/// 2^−58.45); `ln x = k·ln 2 + ln(1 + f)`, ln 2 split in two for the product.
///
/// Requirements: `x` positive and normal (≥ 2^−1022, finite); [`ln_in_place`] sends
/// everything else to libm.
#[inline(always)]
pub fn ln_normal(x: f64) -> f64 {
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
    const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
    const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
    const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
    const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
    const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
    const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);
    // 2^52 as a double: or-ing a small integer into its mantissa and subtracting
    // it converts the integer exactly (vectorisable, unlike i64 → f64 on AVX2).
    const TWO52: u64 = 0x4330_0000_0000_0000;
    let bits = x.to_bits();
    // Shift the high word so that the exponent field rounds at √2/2 (musl's trick):
    // its exponent is then k + 1023 and its mantissa that of 1 + f.
    let high = (bits >> 32) + (0x3ff0_0000 - 0x3fe6_a09e);
    let biased_k = high >> 20;
    let m = (((high & 0x000f_ffff) + 0x3fe6_a09e) << 32) | (bits & 0xffff_ffff);
    let f = f64::from_bits(m) - 1.0;
    let k = f64::from_bits(TWO52 | biased_k) - (f64::from_bits(TWO52) + 1023.0);
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI
}

/// Replaces every `x` by `ln x`: [`ln_normal`] in one vectorisable pass, then libm's
/// `ln` for the inputs it does not take (zero, subnormal, negative, infinite, NaN).
#[inline(always)]
pub fn ln_in_place(x: &mut [f64]) {
    let normal = |x: f64| (f64::MIN_POSITIVE..=f64::MAX).contains(&x);
    let mut all_normal = true;
    for &v in x.iter() {
        all_normal &= normal(v);
    }
    if all_normal {
        for v in x.iter_mut() {
            *v = ln_normal(*v);
        }
    } else {
        for v in x.iter_mut() {
            *v = if normal(*v) { ln_normal(*v) } else { v.ln() };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_normal_is_within_one_ulp_of_libm() {
        let ulp = |x: f64| f64::from_bits(x.to_bits() + 1) - x;
        let mut x = f64::MIN_POSITIVE;
        while x < 1e308 {
            let near = [
                x,
                x * 1.000_000_1,
                x * std::f64::consts::SQRT_2,
                x * (std::f64::consts::SQRT_2 * (1.0 - 1e-15)),
                x * std::f64::consts::FRAC_1_SQRT_2,
            ];
            for y in near.into_iter().filter(|&y| y >= f64::MIN_POSITIVE) {
                let (fast, libm) = (ln_normal(y), y.ln());
                assert!(
                    (fast - libm).abs() <= ulp(libm.abs()),
                    "ln({y:e}): {fast:e} vs {libm:e}"
                );
            }
            x *= 1.618;
        }
        for y in [1.0, 1.0 + 1e-15, 1.0 - 1e-16, 2.0, 0.5, 1e-250, 7.25] {
            assert!(
                (ln_normal(y) - y.ln()).abs() <= ulp(y.ln().abs().max(1e-300)),
                "{y}"
            );
        }
        assert_eq!(ln_normal(1.0), 0.0);
        let mut v = vec![2.0, 0.0, 5e-324, -1.0, f64::INFINITY, f64::NAN, 1e-300];
        ln_in_place(&mut v);
        assert_eq!(v[0], 2f64.ln());
        assert_eq!(v[1], f64::NEG_INFINITY);
        assert_eq!(v[2], 5e-324f64.ln());
        assert!(v[3].is_nan() && v[5].is_nan());
        assert_eq!(v[4], f64::INFINITY);
        assert!((v[6] - 1e-300f64.ln()).abs() <= ulp(690.0));
    }
}
