//! The fused f32 batch kernel of a 2-H1-H2-2 ReLU network (the paper's 2-32-16-2 among them),
//! for AVX-512 and AVX2: the batch the MPPI rollouts evaluate every tick.
//!
//! The layer-by-layer kernel (`kernels`) writes each hidden layer of a block of points to a
//! scratch buffer and reads it back for the next one, and broadcasts four weights per input it
//! loads: at the paper's network it is bound by loads, not by multiply-adds. Here the block's
//! points sit in the lanes of one register, and the second hidden layer's accumulators stay
//! in registers the whole time: for each unit j of the first hidden layer, h_j = relu(w1_j .
//! x + b1_j) is computed in a register and at once multiplied into every second-layer
//! accumulator (one fused multiply-add with a broadcast weight each), so no hidden value ever
//! goes to memory. A second hidden layer wider than the registers hold (16 accumulators on
//! AVX-512, 8 on AVX2) is done in chunks, the first layer recomputed per chunk (two
//! multiply-adds a unit, the cheap layer).
//!
//! Every value is computed by the same operations in the same order as the layer-by-layer
//! f32 kernel (bias, then input 0, 1, ... with one rounding each; ReLU as `z < 0 ? 0 : z`, so
//! NaN passes and -0 stays), so the two agree bit for bit (tested), and the committed results
//! do not move. Written with `std::arch` intrinsics: no crate offers a small fixed-shape
//! network kernel, and portable SIMD is not stable Rust.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::kernels::DenseLayer;

/// Whether the fused kernel serves `layers`: three layers 2 -> H1 -> H2 -> 2, ReLU on both
/// hidden layers and none on the output.
pub(super) fn fits(layers: &[DenseLayer]) -> bool {
    use super::activation::LayerActivation::{Linear, Relu};
    matches!(layers, [a, b, c]
        if a.inputs == 2 && a.outputs == b.inputs && b.outputs == c.inputs && c.outputs == 2
            && a.activation == Relu && b.activation == Relu && c.activation == Linear)
}

/// One chunk of `W` second-layer units (from unit `c0`) for one block: every first-layer unit
/// recomputed and multiplied into the `W` accumulators, which stay in registers (W is a
/// constant, so the unit loop unrolls); the chunk's outputs are added into `out`. A macro
/// over the register type: the AVX-512 and AVX2 builds are the same code.
macro_rules! fused_kernel {
    ($name:ident, $chunk:ident, $lanes:expr, $units:expr, $reg:ty, $features:literal,
     $set1:ident, $zero:ident, $fmadd:ident, $loadu:ident, $storeu:ident, $relu:ident,
     $load_f64:ident, $store_f64:ident) => {
        #[cfg(target_arch = "x86_64")]
        #[inline]
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments)]
        fn $chunk<const W: usize>(
            x0: $reg,
            x1: $reg,
            l1: &DenseLayer,
            l2: &DenseLayer,
            l3: &DenseLayer,
            c0: usize,
            out: &mut [$reg; 2],
        ) {
            let (h1, h2) = (l1.outputs, l2.outputs);
            let (w1, b1) = (&l1.weight_f32, &l1.bias_f32);
            let mut acc: [$reg; W] = [$zero(); W];
            for (k, a) in acc.iter_mut().enumerate() {
                *a = $set1(l2.bias_f32[c0 + k]);
            }
            // Lengths checked once, so that the unit loop carries no bounds checks (they
            // were a third of its instructions, on the ports the multiply-adds need).
            assert!(
                w1.len() == 2 * h1
                    && b1.len() == h1
                    && l2.weight_f32_t.len() == h1 * h2
                    && c0 + W <= h2
            );
            for ((w, &b), w2) in w1
                .chunks_exact(2)
                .zip(b1.iter())
                .zip(l2.weight_f32_t.chunks_exact(h2))
            {
                let z = $fmadd($set1(w[0]), x0, $set1(b));
                let h = $relu($fmadd($set1(w[1]), x1, z));
                // Unit j's weights into units c0..c0 + W, side by side.
                let w2: &[f32; W] = w2[c0..c0 + W].try_into().expect("W weights");
                for k in 0..W {
                    acc[k] = $fmadd($set1(w2[k]), h, acc[k]);
                }
            }
            let w3 = &l3.weight_f32;
            for k in 0..W {
                let h = $relu(acc[k]);
                out[0] = $fmadd($set1(w3[c0 + k]), h, out[0]);
                out[1] = $fmadd($set1(w3[h2 + c0 + k]), h, out[1]);
            }
        }

        /// The fused kernel: blocks of as many points as a register has lanes. Call it only
        /// where the CPU has the features, with `layers` that [`fits`] and four slices of one
        /// length.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        pub(super) fn $name(
            layers: &[DenseLayer],
            left: &[f64],
            right: &[f64],
            pitch: &mut [f64],
            roll: &mut [f64],
        ) {
            const L: usize = $lanes;
            const C: usize = $units;
            let (l1, l2, l3) = (&layers[0], &layers[1], &layers[2]);
            let h2 = l2.outputs;
            let n = left.len();
            let mut start = 0;
            while start < n {
                let real = (n - start).min(L);
                // The block's inputs, rounded to f32 as `x as f32` does (the same conversion
                // instruction, vectorised for a whole block); a partial block padded with
                // zeros.
                let (x0, x1) = if real == L {
                    (
                        $load_f64(&left[start..start + L]),
                        $load_f64(&right[start..start + L]),
                    )
                } else {
                    let (mut xl, mut xr) = ([0.0f32; L], [0.0f32; L]);
                    for p in 0..real {
                        xl[p] = left[start + p] as f32;
                        xr[p] = right[start + p] as f32;
                    }
                    // SAFETY: each array holds the L floats a register loads.
                    unsafe { ($loadu(xl.as_ptr()), $loadu(xr.as_ptr())) }
                };
                let mut out = [$set1(l3.bias_f32[0]), $set1(l3.bias_f32[1])];
                let mut c0 = 0;
                // Whole chunks, then what is left in halving steps (units in order either way).
                while c0 + C <= h2 {
                    $chunk::<C>(x0, x1, l1, l2, l3, c0, &mut out);
                    c0 += C;
                }
                while c0 + 4 <= h2 {
                    $chunk::<4>(x0, x1, l1, l2, l3, c0, &mut out);
                    c0 += 4;
                }
                while c0 < h2 {
                    $chunk::<1>(x0, x1, l1, l2, l3, c0, &mut out);
                    c0 += 1;
                }
                if real == L {
                    $store_f64(out[0], &mut pitch[start..start + L]);
                    $store_f64(out[1], &mut roll[start..start + L]);
                } else {
                    let (mut o0, mut o1) = ([0.0f32; L], [0.0f32; L]);
                    // SAFETY: each array has room for the L floats a register stores.
                    unsafe {
                        $storeu(o0.as_mut_ptr(), out[0]);
                        $storeu(o1.as_mut_ptr(), out[1]);
                    }
                    for p in 0..real {
                        pitch[start + p] = f64::from(o0[p]);
                        roll[start + p] = f64::from(o1[p]);
                    }
                }
                start += L;
            }
        }
    };
}

/// `z < 0 ? 0 : z`, lane by lane (the scalar `relu`: NaN passes, -0 stays), in one
/// instruction: `vmaxps` returns its second operand, here z, when either is NaN and when both
/// are zeros of either sign, so max(0, z) is that ReLU exactly (a compare and a blend were
/// three instructions on the ports the multiply-adds need).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
fn relu512(z: __m512) -> __m512 {
    _mm512_max_ps(_mm512_setzero_ps(), z)
}

/// `z < 0 ? 0 : z`, lane by lane, on AVX (`vmaxps` as above).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx")]
fn relu256(z: __m256) -> __m256 {
    _mm256_max_ps(_mm256_setzero_ps(), z)
}

/// 16 f64 as 16 f32 (`as f32`, vectorised).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
fn load16(src: &[f64]) -> __m512 {
    assert!(src.len() >= 16);
    // SAFETY: 16 f64 are there (asserted).
    let (a, b) = unsafe {
        (
            _mm512_loadu_pd(src.as_ptr()),
            _mm512_loadu_pd(src.as_ptr().add(8)),
        )
    };
    let (lo, hi) = (_mm512_cvtpd_ps(a), _mm512_cvtpd_ps(b));
    _mm512_castpd_ps(_mm512_insertf64x4::<1>(
        _mm512_castps_pd(_mm512_castps256_ps512(lo)),
        _mm256_castps_pd(hi),
    ))
}

/// 16 f32 into 16 f64 (exact).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
fn store16(v: __m512, dst: &mut [f64]) {
    assert!(dst.len() >= 16);
    let lo = _mm512_cvtps_pd(_mm512_castps512_ps256(v));
    let hi = _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(
        _mm512_castps_pd(v),
    )));
    // SAFETY: room for 16 f64 (asserted).
    unsafe {
        _mm512_storeu_pd(dst.as_mut_ptr(), lo);
        _mm512_storeu_pd(dst.as_mut_ptr().add(8), hi);
    }
}

/// 8 f64 as 8 f32 (`as f32`, vectorised).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx")]
fn load8(src: &[f64]) -> __m256 {
    assert!(src.len() >= 8);
    // SAFETY: 8 f64 are there (asserted).
    let (a, b) = unsafe {
        (
            _mm256_loadu_pd(src.as_ptr()),
            _mm256_loadu_pd(src.as_ptr().add(4)),
        )
    };
    _mm256_set_m128(_mm256_cvtpd_ps(b), _mm256_cvtpd_ps(a))
}

/// 8 f32 into 8 f64 (exact).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx")]
fn store8(v: __m256, dst: &mut [f64]) {
    assert!(dst.len() >= 8);
    let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
    let hi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v));
    // SAFETY: room for 8 f64 (asserted).
    unsafe {
        _mm256_storeu_pd(dst.as_mut_ptr(), lo);
        _mm256_storeu_pd(dst.as_mut_ptr().add(4), hi);
    }
}

// AVX-512: 16 points a block, 16 units a chunk (16 of the 32 registers accumulate; 32
// spilled, measured).
fused_kernel!(
    batch_avx512,
    chunk_avx512,
    16,
    16,
    __m512,
    "avx512f,avx2,fma",
    _mm512_set1_ps,
    _mm512_setzero_ps,
    _mm512_fmadd_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    relu512,
    load16,
    store16
);

// AVX2: 8 points a block, 8 units a chunk (of the 16 registers).
fused_kernel!(
    batch_avx2,
    chunk_avx2,
    8,
    8,
    __m256,
    "avx2,fma",
    _mm256_set1_ps,
    _mm256_setzero_ps,
    _mm256_fmadd_ps,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    relu256,
    load8,
    store8
);

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::mapping::network::MappingNetwork;
    use crate::mapping::network::kernels::{batch_avx2_f32, batch_avx512_f32, fold};
    use crate::mapping::network::tests::{paper_network, random_points, random_weights};

    /// The layered and the fused f32 kernels on `layers` at `n` points (a partial last block
    /// when `n` is not a multiple of 16), NaN and -0 inputs among them.
    fn both(layers: &[DenseLayer], n: usize) -> [(Vec<f64>, Vec<f64>); 4] {
        let pts = random_points(n, 11);
        let mut left: Vec<f64> = pts.iter().map(|p| p[0]).collect();
        let right: Vec<f64> = pts.iter().map(|p| p[1]).collect();
        if n > 3 {
            left[1] = f64::NAN;
            left[2] = -0.0;
        }
        let mut out: [(Vec<f64>, Vec<f64>); 4] =
            std::array::from_fn(|_| (vec![0.0; n], vec![0.0; n]));
        let [a, b, c, d] = &mut out;
        // SAFETY: each kernel only where the CPU has its features; the layers fit.
        unsafe {
            if std::arch::is_x86_feature_detected!("avx512f") {
                batch_avx512_f32(layers, &left, &right, &mut a.0, &mut a.1);
                batch_avx512(layers, &left, &right, &mut b.0, &mut b.1);
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                batch_avx2_f32(layers, &left, &right, &mut c.0, &mut c.1);
                batch_avx2(layers, &left, &right, &mut d.0, &mut d.1);
            }
        }
        out
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn the_fused_kernels_equal_the_layered_ones_bit_for_bit() {
        let paper = paper_network();
        // The paper's network, and shapes whose second layer is wider than a chunk or not a
        // multiple of it.
        let mut nets: Vec<(String, Vec<DenseLayer>)> =
            vec![("paper".into(), fold(paper.weights()))];
        for arch in [
            [2, 16, 8, 2],
            [2, 64, 32, 2],
            [2, 7, 19, 2],
            [2, 128, 64, 2],
        ] {
            let w = random_weights(&arch, 5);
            nets.push((format!("{arch:?}"), fold(&w)));
        }
        for (name, layers) in &nets {
            assert!(fits(layers), "{name}");
            for n in [600, 37, 1] {
                let [a, b, c, d] = both(layers, n);
                assert_eq!(bits(&a.0), bits(&b.0), "{name}, {n}: AVX-512 pitch");
                assert_eq!(bits(&a.1), bits(&b.1), "{name}, {n}: AVX-512 roll");
                assert_eq!(bits(&c.0), bits(&d.0), "{name}, {n}: AVX2 pitch");
                assert_eq!(bits(&c.1), bits(&d.1), "{name}, {n}: AVX2 roll");
                // NaN passes through each fused kernel this CPU ran (one that did not run left
                // its output at zero: an AMD EPYC of the CI pool has AVX2 but no AVX-512).
                if n > 3 && std::arch::is_x86_feature_detected!("avx512f") {
                    assert!(b.0[1].is_nan(), "{name}: NaN passes AVX-512");
                }
                if n > 3 && std::arch::is_x86_feature_detected!("avx2") {
                    assert!(d.0[1].is_nan(), "{name}: NaN passes AVX2");
                }
            }
        }
        // The network's own batch path takes the fused kernel for the paper's network.
        let net: MappingNetwork = paper
            .clone()
            .with_batch_precision(crate::mapping::network::Precision::F32);
        let [_, fused, _, _] = both(&fold(paper.weights()), 600);
        let pts = random_points(600, 11);
        let mut left: Vec<f64> = pts.iter().map(|p| p[0]).collect();
        left[1] = f64::NAN;
        left[2] = -0.0;
        let right: Vec<f64> = pts.iter().map(|p| p[1]).collect();
        let (mut p, mut r) = (vec![0.0; 600], vec![0.0; 600]);
        net.forward_batch_f32(&left, &right, &mut p, &mut r);
        if std::arch::is_x86_feature_detected!("avx512f") {
            assert_eq!(bits(&p), bits(&fused.0));
            assert_eq!(bits(&r), bits(&fused.1));
        }
    }

    #[test]
    fn only_two_hidden_relu_layers_with_two_inputs_and_outputs_fit() {
        assert!(!fits(&fold(&random_weights(&[2, 16, 2], 1))));
        assert!(!fits(&fold(&random_weights(&[2, 16, 8, 8, 2], 1))));
        assert!(fits(&fold(&random_weights(&[2, 16, 8, 2], 1))));
        // A tanh network goes through the layered kernel, never this ReLU one.
        let mut tanh = random_weights(&[2, 16, 8, 2], 1);
        tanh.activation = "tanh".into();
        assert!(!fits(&fold(&tanh)));
    }
}
