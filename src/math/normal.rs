//! Standard normals eight at a time: Box-Muller on a counter-based SplitMix64, with its own
//! vector ln, sin and cos, one source compiled for AVX-512, AVX2 and portable code.
//!
//! Pair i comes from two SplitMix64 outputs, `w1 = mix(c)` and `w2 = mix(c + GAMMA)` of its
//! counter c, and nothing else: a draw does not depend on where it sits in a slice, how
//! rollouts are split into chunks or threads, or which CPU computes it. A caller steps its
//! counters by `2 * GAMMA` (pair i of a stream at `base + 2 i GAMMA`), so every pair reads its
//! own two words of the SplitMix64 sequence. The uniforms need no int -> float conversion:
//! the top 52 bits of a word or-ed onto 1.0's exponent give a double m in [1, 2), and
//! `u2 = m2 - 1` lies in [0, 1) and `u1 = 2 - m1` in (0, 1] (both exact, multiples of 2^-52).
//! Then `r = sqrt(-2 ln u1)`, `theta = 2 pi u2`, and the pair is (r cos theta, r sin theta):
//! Box-Muller, as cuRAND's normal generators do it, which needs no rejection and so
//! vectorises, unlike a ziggurat.
//!
//! Tail cut: u1 >= 2^-52, so the radius is at most sqrt(104 ln 2) = 8.49; a true Gaussian
//! radius exceeds that with probability exp(-8.49^2 / 2) = 2^-52 = 2.2e-16 per pair (one
//! output beyond +-8.49 about 2e-17 per draw), far below anything MPPI could notice.
//!
//! ln, sin and cos are written here, as lane code without branches: ln splits the bits into
//! exponent k and a mantissa folded into [sqrt(1/2), sqrt(2)), then fdlibm's e_log.c series
//! in s = f / (2 + f) (its Lg1..Lg7). sin and cos reduce theta with u2's bits: the top two
//! bits of w2 + 2^61 are n = round(4 u2) mod 4, the 50 below them give phi = 2 pi (u2 - n/4)
//! in [-pi/4, pi/4) exactly but for the one rounding of the product by 2 pi; fdlibm's
//! __kernel_sin / __kernel_cos on phi, then the quadrant's rotation by a lane select and sign
//! bits. Measured against std (tests, 1e6 arguments each): ln within 1 ulp, the sin and cos
//! kernels within 1 ulp of std's on phi, cos and sin of theta within 6.9e-16, and every output
//! within 2.9e-15 of a scalar reference that calls std's ln, sin, cos and sqrt.
//!
//! Only plain `*`, `+`, `-`, `/`, `sqrt` (all correctly rounded) and bit operations, no fused
//! multiply-add (Rust never contracts `a * b + c`): the AVX-512, AVX2 and portable builds give
//! the same bits on every CPU (tested). The build is picked once per process at run time.
//! Written by hand because no crate offers a stable-Rust, runtime-dispatched, bit-reproducible
//! vector Box-Muller; the lane loops are left to LLVM's vectoriser (the AVX-512 loop is zmm
//! code throughout, `vpmullq` for SplitMix64's multiplies, no scalar arithmetic: checked in
//! the disassembly).
//!
//! Cost (the ignored test `timing_of_a_tick`): 600 pairs, the 1,200 normals of a tick of
//! independent draws (mirrored pairs, the default, draw 300), take about
//! 2.0 us on AVX-512, 3.0 us on AVX2 and 5.8 us portable (SSE2) on the 2-core Sapphire Rapids
//! development VM, where the ziggurat path (`noise::rollout_stream`, 200 streams x 6 draws)
//! takes 3.0 us (the fastest of several runs each; the host is shared). One f64 division and
//! one square root per pair keep the divider busy 17 + 19 cycles per zmm register there, 0.8
//! us for 600 pairs by themselves; the loop's other ~100 zmm instructions per eight pairs
//! (SplitMix64's shifts and `vpmullq` all on one port) make up the rest.

use std::sync::OnceLock;

use super::exp::{LN2_HI, LN2_LO};
use super::noise::{GAMMA, mix};

/// Pairs per block: one AVX-512 register of f64 (two AVX2 registers, four SSE2 ones).
const LANES: usize = 8;

/// The bits of 1.0: or-ed onto 52 mantissa bits, a double in [1, 2).
const ONE_BITS: u64 = 0x3FF0_0000_0000_0000;

/// fdlibm's e_log.c minimax coefficients Lg1..Lg7 (6.666666666666735130e-01 ...
/// 1.479819860511658591e-01), by their bits.
#[rustfmt::skip]
const LG: [f64; 7] = [
    f64::from_bits(0x3FE5_5555_5555_5593), f64::from_bits(0x3FD9_9999_9997_FA04),
    f64::from_bits(0x3FD2_4924_9422_9359), f64::from_bits(0x3FCC_71C5_1D8E_78AF),
    f64::from_bits(0x3FC7_4664_96CB_03DE), f64::from_bits(0x3FC3_9A09_D078_C69F),
    f64::from_bits(0x3FC2_F112_DF3E_5244),
];
/// The bits of sqrt(1/2) (rounded down), the bottom of ln's mantissa range.
const HALF_ROOT_BITS: u64 = 0x3FE6_A09E_667F_3BCD;
/// Added to a positive double's bits, this carries into the exponent exactly when the
/// mantissa is at least sqrt(1/2)'s: 1.0's bits minus those.
const FOLD: u64 = ONE_BITS - HALF_ROOT_BITS;
/// The 52 mantissa bits.
const MANTISSA: u64 = (1 << 52) - 1;
/// fdlibm's k_sin.c S1..S6 (-1.66666666666666324348e-01 ... 1.58969099521155010221e-10).
#[rustfmt::skip]
const S: [f64; 6] = [
    f64::from_bits(0xBFC5_5555_5555_5549), f64::from_bits(0x3F81_1111_1110_F8A6),
    f64::from_bits(0xBF2A_01A0_19C1_61D5), f64::from_bits(0x3EC7_1DE3_57B1_FE7D),
    f64::from_bits(0xBE5A_E5E6_8A2B_9CEB), f64::from_bits(0x3DE5_D93A_5ACF_D57C),
];
/// fdlibm's k_cos.c C1..C6 (4.16666666666666019037e-02 ... -1.13596475577881948265e-11).
#[rustfmt::skip]
const C: [f64; 6] = [
    f64::from_bits(0x3FA5_5555_5555_554C), f64::from_bits(0xBF56_C16C_16C1_5177),
    f64::from_bits(0x3EFA_01A0_19CB_1590), f64::from_bits(0xBE92_7E4F_809C_52AD),
    f64::from_bits(0x3E21_EE9E_BDB4_B1C4), f64::from_bits(0xBDA8_FAE9_BE88_38D4),
];
/// 2^52: a double with this exponent holds an integer below 2^52 in its mantissa bits.
const TWO52: f64 = 4_503_599_627_370_496.0;
/// The sign bit.
const SIGN: u64 = 1 << 63;

/// ln x for a positive normal x, no branches: x = 2^k z with z in [sqrt(1/2), sqrt(2)), then
/// fdlibm's ln(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2)), s = f / (2 + f), f = z - 1.
#[inline(always)]
fn ln(x: f64) -> f64 {
    // The exponent field of x.to_bits() + FOLD is k + 1023, its mantissa field z's bits
    // minus sqrt(1/2)'s.
    let folded = x.to_bits().wrapping_add(FOLD);
    let f = f64::from_bits((folded & MANTISSA) + HALF_ROOT_BITS) - 1.0;
    // k as a double without a conversion instruction: 2^52 + k + 1023 (exact), less 2^52 +
    // 1023 (exact).
    let k = f64::from_bits(TWO52.to_bits() | (folded >> 52)) - (TWO52 + 1023.0);
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG[1] + w * (LG[3] + w * LG[5]));
    let t2 = z * (LG[0] + w * (LG[2] + w * (LG[4] + w * LG[6])));
    s * (hfsq + (t2 + t1)) + k * LN2_LO - hfsq + f + k * LN2_HI
}

/// sin x for |x| <= pi/4 (fdlibm's __kernel_sin with no tail).
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5]);
    x + z * x * (S[0] + z * r)
}

/// cos x for |x| <= pi/4 (fdlibm's __kernel_cos with no tail, in the short form it uses
/// below 0.3: the compensated 1 - x^2/2 of its larger arguments costs three operations and,
/// on 4e6 arguments up to pi/4, gains nothing over the 1 ulp measured without it).
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]));
    1.0 - (0.5 * z - z * r)
}

/// theta = 2 pi u for u = (w >> 12) 2^-52 as n pi/2 + phi, n = round(4 u) (halves up):
/// returns phi = 2 pi (u - n/4) in [-pi/4, pi/4) and t = w + 2^61, whose top two bits are
/// n mod 4. The 50 bits of u below its top two, plus 1/8, make y = 1 + (u - n/4 + 1/8) in
/// [1, 1.25); y - 1.125 is exact, so phi has the one rounding of the product by 2 pi.
#[inline(always)]
fn reduce(w: u64) -> (f64, u64) {
    let t = w.wrapping_add(1 << 61);
    let y = f64::from_bits(((t >> 12) & ((1 << 50) - 1)) | ONE_BITS);
    ((y - 1.125) * std::f64::consts::TAU, t)
}

/// (cos 2 pi u, sin 2 pi u) for u = (w >> 12) 2^-52: the kernels at phi, rotated by the
/// quadrant n mod 4 (0: (c, s), 1: (-s, c), 2: (-c, -s), 3: (s, -c)) with a lane select for
/// the swap (odd n) and the sign bits of n mod 4 (cos: of n + 1) flipped in by xor.
#[inline(always)]
fn cos_sin_turn(w: u64) -> (f64, f64) {
    let (phi, t) = reduce(w);
    let (c, s) = (kernel_cos(phi).to_bits(), kernel_sin(phi).to_bits());
    let (cos, sin) = if t & (1 << 62) != 0 { (s, c) } else { (c, s) };
    (
        f64::from_bits(cos ^ (t.wrapping_add(1 << 62) & SIGN)),
        f64::from_bits(sin ^ (t & SIGN)),
    )
}

/// One block of pairs: lane loops that LLVM turns into vector code.
#[inline(always)]
fn block(counters: &[u64; LANES], first: &mut [f64; LANES], second: &mut [f64; LANES]) {
    for ((&c, a), b) in counters.iter().zip(first.iter_mut()).zip(second.iter_mut()) {
        let (w1, w2) = (mix(c), mix(c.wrapping_add(GAMMA)));
        let u1 = 2.0 - f64::from_bits((w1 >> 12) | ONE_BITS);
        let r = (-2.0 * ln(u1)).sqrt();
        let (cos, sin) = cos_sin_turn(w2);
        *a = r * cos;
        *b = r * sin;
    }
}

/// The whole slice in blocks, a short last block padded.
#[inline(always)]
fn pairs(counters: &[u64], first: &mut [f64], second: &mut [f64]) {
    let n = counters.len();
    assert!(
        first.len() == n && second.len() == n,
        "normal_pairs: {n} counters, {} and {} outputs",
        first.len(),
        second.len()
    );
    let (cs, c_rest) = counters.as_chunks::<LANES>();
    let (fs, f_rest) = first.as_chunks_mut::<LANES>();
    let (ss, s_rest) = second.as_chunks_mut::<LANES>();
    for ((c, f), s) in cs.iter().zip(fs.iter_mut()).zip(ss.iter_mut()) {
        block(c, f, s);
    }
    let rest = c_rest.len();
    if rest > 0 {
        let mut c = [0; LANES];
        c[..rest].copy_from_slice(c_rest);
        let (mut f, mut s) = ([0.0; LANES], [0.0; LANES]);
        block(&c, &mut f, &mut s);
        f_rest.copy_from_slice(&f[..rest]);
        s_rest.copy_from_slice(&s[..rest]);
    }
}

/// The AVX-512 build (zmm registers, `vpmullq`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq")]
fn pairs_avx512(counters: &[u64], first: &mut [f64], second: &mut [f64]) {
    pairs(counters, first, second);
}

/// The AVX2 build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pairs_avx2(counters: &[u64], first: &mut [f64], second: &mut [f64]) {
    pairs(counters, first, second);
}

/// The portable build (SSE2 on x86_64).
fn pairs_portable(counters: &[u64], first: &mut [f64], second: &mut [f64]) {
    pairs(counters, first, second);
}

/// A build: its name and its entry.
type Build = (&'static str, fn(&[u64], &mut [f64], &mut [f64]));

/// The best build this CPU runs, picked once per process.
fn build() -> Build {
    static BUILD: OnceLock<Build> = OnceLock::new();
    *BUILD.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx512f") && has!("avx512dq") {
                // SAFETY: this entry exists only where the CPU has AVX-512F and DQ.
                return ("avx512", |c, f, s| unsafe { pairs_avx512(c, f, s) });
            }
            if has!("avx2") {
                // SAFETY: this entry exists only where the CPU has AVX2.
                return ("avx2", |c, f, s| unsafe { pairs_avx2(c, f, s) });
            }
        }
        ("portable", pairs_portable)
    })
}

/// The name of the build `normal_pairs` runs on this CPU: "avx512", "avx2" or "portable".
pub fn selected_variant() -> &'static str {
    build().0
}

/// For each i: `w1 = mix(counters[i])`, `w2 = mix(counters[i].wrapping_add(GAMMA))` (two
/// SplitMix64 outputs), u1 in (0, 1] and u2 in [0, 1) from the top 52 bits of each,
/// r = sqrt(-2 ln u1), theta = 2 pi u2, `first[i] = r cos theta`, `second[i] = r sin theta`.
/// Bit-identical on every CPU; no allocation. Panics if the three lengths differ. Any length
/// (a remainder shorter than a block is handled).
pub fn normal_pairs(counters: &[u64], first: &mut [f64], second: &mut [f64]) {
    (build().1)(counters, first, second);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every build this CPU runs, called directly, the portable one first.
    fn builds() -> Vec<Build> {
        let mut out: Vec<Build> = vec![("portable", pairs_portable)];
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") {
                // SAFETY: listed only where the CPU has AVX2.
                out.push(("avx2", |c, f, s| unsafe { pairs_avx2(c, f, s) }));
            }
            if has!("avx512f") && has!("avx512dq") {
                // SAFETY: listed only where the CPU has AVX-512F and DQ.
                out.push(("avx512", |c, f, s| unsafe { pairs_avx512(c, f, s) }));
            }
        }
        out
    }

    /// A caller's counters: `n` pairs of the stream at `base`, steps of 2 GAMMA.
    fn stream(base: u64, n: usize) -> Vec<u64> {
        (0..n as u64)
            .map(|i| base.wrapping_add((2 * i).wrapping_mul(GAMMA)))
            .collect()
    }

    fn draw(counters: &[u64]) -> (Vec<f64>, Vec<f64>) {
        let (mut a, mut b) = (vec![0.0; counters.len()], vec![0.0; counters.len()]);
        normal_pairs(counters, &mut a, &mut b);
        (a, b)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The inverse of `mix`, to build counters with chosen outputs.
    fn unmix(mut z: u64) -> u64 {
        let unshift = |y: u64, s: u32| {
            let mut x = y;
            for _ in 0..64 / s {
                x = y ^ (x >> s);
            }
            x
        };
        let inverse = |a: u64| {
            let mut x = a; // Newton for a^-1 mod 2^64 (a odd): 3 correct bits -> 96.
            for _ in 0..5 {
                x = x.wrapping_mul(2u64.wrapping_sub(a.wrapping_mul(x)));
            }
            x
        };
        z = unshift(z, 31).wrapping_mul(inverse(0x94D0_49BB_1331_11EB));
        z = unshift(z, 27).wrapping_mul(inverse(0xBF58_476D_1CE4_E5B9));
        unshift(z, 30)
    }

    /// Counters at the edges: u1 = 1 (r = 0), u1 = 2^-52 (the largest radius), u2 = 0 and just
    /// below 1, and u2 at the quadrant boundaries' ties (4 u2 = 0.5, 1.5, 2.5, 3.5).
    fn edges() -> Vec<u64> {
        let mut out = [0, 0xFFF, u64::MAX, 0xFFFF_FFFF_FFFF_F000]
            .map(unmix)
            .to_vec();
        for top in [0, 1, u64::MAX >> 12, 1 << 49, 3 << 49, 5 << 49, 7 << 49] {
            out.push(unmix(top << 12).wrapping_sub(GAMMA));
        }
        out
    }

    /// Per element, with std's ln, sin, cos and sqrt and int -> float conversions.
    fn reference(c: u64) -> (f64, f64) {
        let ulp = 2f64.powi(-52);
        let u1 = 1.0 - (mix(c) >> 12) as f64 * ulp;
        let u2 = (mix(c.wrapping_add(GAMMA)) >> 12) as f64 * ulp;
        let r = (-2.0 * u1.ln()).sqrt();
        let theta = 2.0 * std::f64::consts::PI * u2;
        (r * theta.cos(), r * theta.sin())
    }

    /// Distance in ulps between two finite doubles of one sign (or zeros).
    fn ulps(a: f64, b: f64) -> u64 {
        assert!(a.is_finite() && b.is_finite() && (a == 0.0 || b == 0.0 || (a > 0.0) == (b > 0.0)));
        a.abs().to_bits().abs_diff(b.abs().to_bits())
    }

    #[test]
    fn every_build_equals_the_portable_one_bit_for_bit() {
        let mut inputs: Vec<Vec<u64>> = [0, 1, 7, 8, 9, 600, 601]
            .iter()
            .map(|&n| stream(0x1234_5678, n))
            .collect();
        inputs.push(edges());
        inputs.push((0..4096).map(|i| mix(i ^ 0xABCD)).collect());
        let list = builds();
        println!("builds: {:?}", list.iter().map(|b| b.0).collect::<Vec<_>>());
        for c in &inputs {
            let n = c.len();
            let mut want = (vec![0.0; n], vec![0.0; n]);
            pairs_portable(c, &mut want.0, &mut want.1);
            for (name, kernel) in &list {
                // Stale values must be overwritten.
                let mut got = (vec![f64::NAN; n], vec![f64::NAN; n]);
                kernel(c, &mut got.0, &mut got.1);
                assert_eq!(bits(&got.0), bits(&want.0), "{name}, first, {n} pairs");
                assert_eq!(bits(&got.1), bits(&want.1), "{name}, second, {n} pairs");
            }
        }
    }

    #[test]
    #[should_panic(expected = "normal_pairs")]
    fn unequal_lengths_panic() {
        normal_pairs(&[1, 2], &mut [0.0; 2], &mut [0.0; 3]);
    }

    #[test]
    fn agrees_with_a_scalar_reference() {
        let mut c = stream(99, 1 << 20);
        c.extend(edges());
        let (a, b) = draw(&c);
        let mut worst: f64 = 0.0;
        for (i, &c) in c.iter().enumerate() {
            let (ra, rb) = reference(c);
            worst = worst.max((a[i] - ra).abs()).max((b[i] - rb).abs());
        }
        // Mostly the reference's own rounding of theta = 2 pi u2 (up to 4.4e-16 rad) times r.
        println!("largest difference from the std reference: {worst:e}");
        assert!(worst < 1e-14, "{worst:e}");
    }

    #[test]
    fn the_edges_are_finite_and_the_radius_tops_out_at_8_49() {
        let (a, b) = draw(&edges());
        assert!(a.iter().chain(&b).all(|x| x.is_finite()));
        // u1 = 1: both zero; u1 = 2^-52: the cut, sqrt(104 ln 2); u2 = 0: theta = 0.
        assert!(a[..2].iter().chain(&b[..2]).all(|&x| x == 0.0));
        let top = (104.0 * std::f64::consts::LN_2).sqrt();
        assert!((top - 8.4904).abs() < 1e-4);
        for i in [2, 3] {
            assert!((a[i].hypot(b[i]) - top).abs() < 1e-14, "{} {}", a[i], b[i]);
        }
        assert!(a[4] > 0.0 && b[4] == 0.0);
        assert!(a.iter().chain(&b).all(|x| x.abs() <= top + 1e-14));
    }

    #[test]
    fn ln_sin_and_cos_are_within_an_ulp_of_std() {
        // 1e6 uniforms u1 as the generator makes them, and 2^14 of the smallest and powers of
        // two; 1e6 reduced angles phi from uniforms u2.
        let mut u: Vec<f64> = (0..1_000_000u64)
            .map(|i| 2.0 - f64::from_bits((mix(i) >> 12) | ONE_BITS))
            .collect();
        u.extend((1..1 << 14).map(|k| k as f64 * 2f64.powi(-52)));
        u.extend((0..=52).map(|k| 2f64.powi(-k)));
        let worst_ln = u.iter().map(|&x| ulps(ln(x), x.ln())).max().unwrap();
        let (mut worst_sin, mut worst_cos, mut worst_turn) = (0, 0, 0.0f64);
        for i in 0..1_000_000u64 {
            let w = mix(!i);
            let (phi, _) = reduce(w);
            assert!(phi.abs() <= std::f64::consts::FRAC_PI_4);
            worst_sin = worst_sin.max(ulps(kernel_sin(phi), phi.sin()));
            worst_cos = worst_cos.max(ulps(kernel_cos(phi), phi.cos()));
            let (c, s) = cos_sin_turn(w);
            let theta = 2.0 * std::f64::consts::PI * ((w >> 12) as f64 * 2f64.powi(-52));
            let err = (c - theta.cos()).abs().max((s - theta.sin()).abs());
            worst_turn = worst_turn.max(err);
        }
        println!(
            "ulps from std: ln {worst_ln}, sin {worst_sin}, cos {worst_cos}; \
             cos/sin of 2 pi u within {worst_turn:e} of std's"
        );
        assert!(worst_ln <= 1 && worst_sin <= 1 && worst_cos <= 1);
        assert!(worst_turn < 2e-15, "{worst_turn:e}");
    }

    /// 2^20 pairs of one stream, both outputs: 2^21 normals.
    fn sample() -> Vec<f64> {
        let (mut a, b) = draw(&stream(0x5EED, 1 << 20));
        a.extend(b);
        a
    }

    #[test]
    fn the_first_four_moments_are_the_normal_ones() {
        let z = sample();
        let n = z.len() as f64;
        let mean = z.iter().sum::<f64>() / n;
        let central = |p: i32| z.iter().map(|x| (x - mean).powi(p)).sum::<f64>() / n;
        let var = central(2);
        let skew = central(3) / var.powf(1.5);
        let kurt = central(4) / (var * var);
        // n = 2^21: standard errors sqrt(1/n) = 6.9e-4 (mean), sqrt(2/n) = 9.8e-4 (variance),
        // sqrt(6/n) = 1.7e-3 (skewness), sqrt(24/n) = 3.4e-3 (kurtosis); 5 of them.
        println!("mean {mean:e}, variance {var}, skewness {skew:e}, kurtosis {kurt}");
        assert!(mean.abs() < 5.0 * 6.9e-4, "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * 9.8e-4, "variance {var}");
        assert!(skew.abs() < 5.0 * 1.7e-3, "skewness {skew}");
        assert!((kurt - 3.0).abs() < 5.0 * 3.4e-3, "kurtosis {kurt}");
    }

    /// The standard normal CDF through Numerical Recipes' erfc (relative error < 1.2e-7).
    fn phi(z: f64) -> f64 {
        let x = -z / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.5 * x.abs());
        #[rustfmt::skip]
        let p = [-1.26551223, 1.00002368, 0.37409196, 0.09678418, -0.18628806, 0.27886807,
            -1.13520398, 1.48851587, -0.82215223, 0.17087277];
        let poly = p.iter().rev().fold(0.0, |acc, &c| acc * t + c);
        let erfc = t * (-x * x + poly).exp();
        0.5 * if x >= 0.0 { erfc } else { 2.0 - erfc }
    }

    #[test]
    fn both_outputs_pass_kolmogorov_smirnov() {
        assert!((phi(1.959964) - 0.975).abs() < 1e-7 && (phi(-3.0) - 1.349898e-3).abs() < 1e-8);
        let (a, b) = draw(&stream(0xC0FFEE, 1 << 20));
        for (name, mut z) in [("first", a), ("second", b)] {
            z.sort_by(f64::total_cmp);
            let n = z.len() as f64;
            let d = z
                .iter()
                .enumerate()
                .map(|(i, &x)| {
                    let p = phi(x);
                    (p - i as f64 / n).max((i + 1) as f64 / n - p)
                })
                .fold(0.0, f64::max);
            // The 0.1 % critical value, 1.949 / sqrt(n) = 1.9e-3 (Phi's error is 1e-7).
            println!("{name}: D = {d:e}");
            assert!(d < 1.949 / n.sqrt(), "{name}: D = {d}");
        }
    }

    fn correlation(x: &[f64], y: &[f64]) -> f64 {
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for (a, b) in x.iter().zip(y) {
            sxy += (a - mx) * (b - my);
            sxx += (a - mx) * (a - mx);
            syy += (b - my) * (b - my);
        }
        sxy / (sxx * syy).sqrt()
    }

    #[test]
    fn pairs_and_consecutive_counters_are_uncorrelated() {
        let (a, b) = draw(&stream(0xD1CE, 1 << 20));
        let sq = |v: &[f64]| v.iter().map(|x| x * x).collect::<Vec<_>>();
        let m = a.len() - 1;
        let cases = [
            ("first, second", correlation(&a, &b)),
            ("first^2, second^2", correlation(&sq(&a), &sq(&b))),
            ("first, next first", correlation(&a[..m], &a[1..])),
            ("second, next second", correlation(&b[..m], &b[1..])),
            ("second, next first", correlation(&b[..m], &a[1..])),
        ];
        // n = 2^20: a correlation's standard error is 1/sqrt(n) = 9.8e-4; 5 of them.
        for (name, r) in cases {
            println!("correlation of {name}: {r:e}");
            assert!(r.abs() < 5.0 * 9.8e-4, "{name}: {r}");
        }
    }

    #[test]
    fn tail_frequencies_are_the_normal_ones() {
        let z = sample();
        let n = z.len() as f64;
        // P(|z| > 3) = 2.6998e-3 and P(|z| > 4) = 6.3342e-5: 5662 and 133 expected of 2^21,
        // binomial standard errors 75 and 11.5; 5 of them.
        for (k, p) in [(3.0, 2.6998e-3), (4.0, 6.3342e-5)] {
            let count = z.iter().filter(|x| x.abs() > k).count() as f64;
            let se = (n * p * (1.0 - p)).sqrt();
            println!("|z| > {k}: {count}, expected {:.0} +- {se:.1}", n * p);
            assert!((count - n * p).abs() < 5.0 * se, "|z| > {k}: {count}");
        }
    }

    #[test]
    fn a_draw_depends_only_on_its_counter() {
        let c: Vec<u64> = (0..601).map(|i| mix(i + 17)).collect();
        let (a, b) = draw(&c);
        assert_eq!((bits(&a), bits(&b)), {
            let (a, b) = draw(&c);
            (bits(&a), bits(&b))
        });
        for (lo, hi) in [(0, 1), (3, 4), (1, 9), (5, 13), (7, 600), (593, 601)] {
            let (sa, sb) = draw(&c[lo..hi]);
            assert_eq!(bits(&sa), bits(&a[lo..hi]), "first, {lo}..{hi}");
            assert_eq!(bits(&sb), bits(&b[lo..hi]), "second, {lo}..{hi}");
        }
        // One counter alone, or at another place in a block.
        for i in [0, 6, 7, 8, 599, 600] {
            assert_eq!(bits(&draw(&c[i..=i]).0), bits(&a[i..=i]));
            let mut moved = c[..9].to_vec();
            moved[8 - i % 9] = c[i];
            assert_eq!(draw(&moved).1[8 - i % 9].to_bits(), b[i].to_bits());
        }
    }
}
