//! e^x for x <= 0 in plain multiplies and adds, so that a loop over it vectorises: MPPI's
//! weights exp(-(S_n - S_min) / lambda) of Eq. (4), 200 of them a tick at the paper setting.
//!
//! std's `f64::exp` is a call into the C library per value, which no loop vectorises (about
//! 5 ns each here). This is the textbook reduction: k = round(x / ln 2) by the 1.5 * 2^52
//! shift (no rounding instruction, so the portable build needs none), r = x - k ln 2 in two
//! parts (Cody and Waite; `k * LN2_HI` is exact), e^r by its Taylor series to degree 13 in
//! Horner form (truncation below 4e-18 relative for |r| <= ln 2 / 2) and 2^k put into the
//! exponent bits. Measured against `f64::exp` over [-708, 0]: at most 2 ulp (the test).
//! Below -708 it returns 0, where e^x < 3.3e-308 (a weight of 1e-308 against the best
//! rollout's 1 is nothing). No fused multiply-add: every CPU gets the same bits.
//!
//! Written by hand because no crate offers a runtime-dispatched, bit-reproducible vector exp
//! on stable Rust (`wide` fixes its instruction set at compile time, `sleef` needs portable
//! SIMD).

/// The 1.5 * 2^52 shift: adding it rounds a double below 2^51 to the nearest integer.
pub const SHIFT: f64 = 6_755_399_441_055_744.0;
/// ln 2 in two parts by their bits (fdlibm's 6.93147180369123816490e-01 and
/// 1.90821492927058770002e-10): the high part ends in 21 zero bits, so k * LN2_HI is exact
/// for |k| < 2^21. Shared by every reduction by powers of two here (`normal`'s ln, the
/// network's tanh).
pub const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
/// See [`LN2_HI`].
pub const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
/// Below this the result is 0: the clamp keeps k = round(x / ln 2) >= -1021, so that 2^k is
/// built from a normal exponent field (e^-708 is 3.3e-308, still normal; a weight that small
/// beside the best rollout's 1 is nothing).
const LOWEST: f64 = -708.0;

/// 1 / n! for n = 13 down to 2.
const TAYLOR: [f64; 12] = [
    1.0 / 6_227_020_800.0,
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
    1.0 / 2.0,
];

/// e^x for x <= 0 to 2 ulp, 0 below -708 (NaN stays NaN). Inline, branch-free: meant for the
/// body of a loop the compiler vectorises.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    let clamped = if x < LOWEST { LOWEST } else { x };
    let shifted = clamped * std::f64::consts::LOG2_E + SHIFT;
    let k = shifted - SHIFT;
    let r = clamped - k * LN2_HI - k * LN2_LO;
    let mut p = TAYLOR[0];
    for c in &TAYLOR[1..] {
        p = p * r + c;
    }
    p = (p * r + 1.0) * r + 1.0;
    // k sits in the low bits of `shifted` (two's complement); 2^k from its exponent field.
    let k_int = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let scale = f64::from_bits(k_int.wrapping_add(1023) << 52);
    if x < LOWEST { 0.0 } else { p * scale }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_two_ulp_of_std_on_the_whole_range() {
        let mut worst = 0;
        let n = 1_000_000;
        for i in 0..=n {
            // Dense near 0 (where MPPI's weights live) and spread over [-708, 0].
            let t = i as f64 / n as f64;
            for x in [-708.0 * t, -20.0 * t, -t * t] {
                worst = worst.max(ulps(exp_nonpositive(x), x.exp()));
            }
        }
        assert!(worst <= 2, "worst error {worst} ulp");
    }

    #[test]
    fn edge_values() {
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
        assert_eq!(exp_nonpositive(-708.5), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
        assert!(ulps(exp_nonpositive(-708.0), (-708.0f64).exp()) <= 2);
        assert!(ulps(exp_nonpositive(-1.0), std::f64::consts::E.recip()) <= 1);
    }
}
