//! The hidden-layer activations: the paper's ReLU (Eq. 7) and tanh, a smooth alternative
//! whose Jacobian has no jumps.
//!
//! # Why tanh (and not SiLU)
//!
//! Both are smooth. tanh's derivative is a function of its output alone,
//! `d tanh(z)/dz = 1 - tanh(z)^2`, so the Jacobian tangents of the single-point path and the
//! deltas of the training backprop need only the activations already held, as ReLU's do
//! (`[h > 0]`); SiLU's derivative `s(z) (1 + z (1 - s(z)))` needs the pre-activation z and the
//! sigmoid as well. tanh is also bounded, so a hidden unit cannot overflow f32 whatever the
//! weights, and it is the classical choice for small regression networks of smooth maps.
//!
//! # The tanh kernel
//!
//! `f64::tanh` is a libm call that the compiler cannot vectorise: on 48 hidden units of a
//! 600-point MPPI batch it alone would cost more than the rest of the tick. [`Tanh::tanh_k`]
//! is written so that it vectorises across the points of a block:
//!
//! ```text
//! tanh(z) = (e - 1) / (e + 1),   e = exp(2 z) = 2^n exp(r),
//! n = round(2 z / ln 2),  r = 2 z - n ln 2 (ln 2 in two parts),  |r| <= ln 2 / 2,
//! ```
//!
//! with `exp(r)` a Taylor polynomial (degree 12 in f64, 7 in f32: truncation below 2e-16 and
//! 6e-9 relative), `n` found by the 1.5 * 2^52 (2^23) rounding trick and 2^n built in the
//! exponent bits, and z clamped to +-20 (+-9 in f32), beyond which tanh rounds to +-1. The
//! absolute error against `f64::tanh` is below 1e-15 (f32: 4e-7, a few units of f32 rounding;
//! the tests check both on a dense grid); near 0 it is absolute, not relative, which is what
//! matters for a unit whose output feeds weights of order 1. NaN passes through (the clamps
//! compare, and r stays NaN). Every multiply-add is fused exactly when the kernels' `madd` is
//! (the same `FUSED` switch), so the single-point and batch paths, which both call it, agree
//! bit for bit.

/// `a * b + c`, fused when `FUSED`: the kernels' `madd` for f64, kept here so this module
/// imports nothing from the kernels (which import it).
#[inline(always)]
fn madd64<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

/// As `madd64`, in f32.
#[inline(always)]
fn madd32<const FUSED: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

use serde::{Deserialize, Serialize};

/// The activation of a network's hidden layers (the `activation` key of the weights file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// `max(z, 0)`, the paper's (Eq. 7); the default, and what a file without the key holds.
    #[default]
    Relu,
    /// `tanh(z)`, smooth: `d/dz = 1 - tanh(z)^2`.
    Tanh,
}

impl Activation {
    /// Every activation, in the order reports list them.
    pub const ALL: [Self; 2] = [Self::Relu, Self::Tanh];

    /// The name in the weights file ("relu", "tanh").
    pub fn name(self) -> &'static str {
        match self {
            Self::Relu => "relu",
            Self::Tanh => "tanh",
        }
    }

    /// The name as reports print it ("ReLU", "tanh").
    pub fn label(self) -> &'static str {
        match self {
            Self::Relu => "ReLU",
            Self::Tanh => "tanh",
        }
    }

    /// Reads a name of [`Activation::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// What one folded layer applies to its sums: the hidden layers' [`Activation`], or nothing
/// (the linear output layer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LayerActivation {
    /// The output layer.
    Linear,
    /// ReLU hidden layer.
    Relu,
    /// tanh hidden layer.
    Tanh,
}

impl LayerActivation {
    pub(super) fn hidden(activation: Activation) -> Self {
        match activation {
            Activation::Relu => Self::Relu,
            Activation::Tanh => Self::Tanh,
        }
    }
}

/// The vectorisable tanh of the module docs, in the float type of a kernel.
pub(crate) trait Tanh: Copy {
    /// tanh(self), multiply-adds fused when `FUSED`.
    fn tanh_k<const FUSED: bool>(self) -> Self;
}

/// 1 / n! for n = 0..=12, the Taylor coefficients of exp.
const INV_FACTORIAL: [f64; 13] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
];

impl Tanh for f64 {
    #[inline(always)]
    fn tanh_k<const FUSED: bool>(self) -> Self {
        use crate::math::exp::{LN2_HI, LN2_LO, SHIFT as MAGIC};
        const CLAMP: f64 = 20.0;
        // `clamp` passes NaN on.
        let z = self.clamp(-CLAMP, CLAMP);
        let x = z + z;
        let shifted = madd64::<FUSED>(x, std::f64::consts::LOG2_E, MAGIC);
        let n = shifted - MAGIC;
        let r = madd64::<FUSED>(-n, LN2_LO, madd64::<FUSED>(-n, LN2_HI, x));
        let mut p = INV_FACTORIAL[12];
        for &c in INV_FACTORIAL[..12].iter().rev() {
            p = madd64::<FUSED>(p, r, c);
        }
        // The low bits of `shifted` hold n (|n| <= 58): 2^n from the exponent field.
        let k = shifted.to_bits().wrapping_sub(MAGIC.to_bits());
        let two_n = f64::from_bits(k.wrapping_add(1023).wrapping_shl(52));
        let e = p * two_n;
        (e - 1.0) / (e + 1.0)
    }
}

impl Tanh for f32 {
    #[inline(always)]
    fn tanh_k<const FUSED: bool>(self) -> Self {
        const CLAMP: f32 = 9.0;
        const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
        const LN2_HI: f32 = 0.693_145_75; // 16 significant bits of ln 2
        const LN2_LO: f32 = 1.428_606_8e-6; // ln 2 - LN2_HI
        // `clamp` passes NaN on.
        let z = self.clamp(-CLAMP, CLAMP);
        let x = z + z;
        let shifted = madd32::<FUSED>(x, std::f32::consts::LOG2_E, MAGIC);
        let n = shifted - MAGIC;
        let r = madd32::<FUSED>(-n, LN2_LO, madd32::<FUSED>(-n, LN2_HI, x));
        let mut p = INV_FACTORIAL[7] as f32;
        for &c in INV_FACTORIAL[..7].iter().rev() {
            p = madd32::<FUSED>(p, r, c as f32);
        }
        let k = shifted.to_bits().wrapping_sub(MAGIC.to_bits());
        let two_n = f32::from_bits(k.wrapping_add(127).wrapping_shl(23));
        let e = p * two_n;
        (e - 1.0) / (e + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::Mapping;
    use crate::mapping::network::tests::{random_points, random_weights};
    use crate::mapping::network::{BLOCK, BLOCK_F32, MappingNetwork, Precision};
    use nalgebra::{Matrix2, Vector2};

    fn tanh_network(architecture: &[usize], seed: u64) -> MappingNetwork {
        let mut w = random_weights(architecture, seed);
        w.activation = "tanh".to_owned();
        MappingNetwork::new(w).unwrap()
    }

    #[test]
    fn tanh_jacobian_matches_central_differences_everywhere() {
        let net = tanh_network(&[2, 32, 16, 2], 7);
        let step = 1e-5;
        for psi in random_points(300, 3) {
            let (q, jacobian) = net.forward_with_jacobian(psi);
            assert_eq!(q, net.forward(psi));
            let mut numeric = Matrix2::zeros();
            for c in 0..2 {
                let mut e = Vector2::zeros();
                e[c] = step;
                numeric.set_column(
                    c,
                    &((net.forward(psi + e) - net.forward(psi - e)) / (2.0 * step)),
                );
            }
            // No kinks, so every point counts: truncation |q'''| step^2 / 6 ~ 1e-10 with
            // third derivatives of order 10 rad/rad^3 (weights of order 1 over input stds of
            // 0.4), plus rounding eps |q| / step ~ 1e-11.
            let error = (jacobian - numeric).abs().max();
            assert!(error < 1e-8, "Jacobian error {error:e} at {psi:?}");
        }
    }

    #[test]
    fn tanh_jacobian_has_no_jumps() {
        // Along a fine line through the actuator box the tanh Jacobian changes by at most
        // |dJ/dpsi| * 1e-4 per step; a ReLU network's jumps by a unit's whole contribution.
        let net = tanh_network(&[2, 32, 16, 2], 7);
        let mut previous = net.forward_with_jacobian(Vector2::new(-0.9, -0.45)).1;
        for k in 1..=16_000 {
            let s = -0.9 + 1e-4 * f64::from(k);
            let jacobian = net.forward_with_jacobian(Vector2::new(s, 0.5 * s)).1;
            let change = (jacobian - previous).abs().max();
            assert!(change < 1e-2, "J jumps by {change:e} at {s}");
            previous = jacobian;
        }
    }

    #[test]
    fn tanh_batch_equals_single_bit_for_bit_and_f32_is_close() {
        for architecture in [
            &[2, 32, 16, 2][..],
            &[2, 5, 2],
            &[2, 128, 64, 2],
            &[2, 3, 7, 2],
        ] {
            let net = tanh_network(architecture, 5);
            assert_eq!(net.activation(), Activation::Tanh);
            let points = random_points(3 * BLOCK.max(BLOCK_F32) + 5, 6);
            let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
            let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
            let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
            net.forward_batch(&left, &right, &mut pitch, &mut roll);
            let (mut pitch32, mut roll32) = (vec![0.0; points.len()], vec![0.0; points.len()]);
            let f32_net = net.clone().with_batch_precision(Precision::F32);
            f32_net.joint_batch(&left, &right, &mut pitch32, &mut roll32);
            for (k, psi) in points.iter().enumerate() {
                let q = net.forward(*psi);
                assert_eq!(pitch[k].to_bits(), q[0].to_bits(), "{architecture:?} {k}");
                assert_eq!(roll[k].to_bits(), q[1].to_bits(), "{architecture:?} {k}");
                // f32 rounding through a few dozen operations (as for ReLU): 1e-5 rad.
                let error = (pitch32[k] - q[0]).abs().max((roll32[k] - q[1]).abs());
                assert!(
                    error < 1e-5,
                    "{architecture:?} point {k}: f32 error {error:e}"
                );
            }
        }
    }

    #[test]
    fn tanh_network_matches_the_equations_with_libm_tanh() {
        let net = tanh_network(&[2, 32, 16, 2], 9);
        let w = net.weights();
        for psi in random_points(100, 4) {
            let mut h: Vec<f64> = (0..2)
                .map(|i| (psi[i] - w.input_mean[i]) / w.input_std[i])
                .collect();
            for (l, layer) in w.layers.iter().enumerate() {
                h = layer
                    .weight
                    .iter()
                    .zip(&layer.bias)
                    .map(|(row, b)| b + row.iter().zip(&h).map(|(a, x)| a * x).sum::<f64>())
                    .map(|z| if l + 1 < w.layers.len() { z.tanh() } else { z })
                    .collect();
            }
            let q = net.forward(psi);
            for k in 0..2 {
                let reference = h[k] * w.output_std[k] + w.output_mean[k];
                // Folding, FMA and the 1e-15 tanh kernel: a few 1e-15 on outputs of order 1.
                assert!(
                    (q[k] - reference).abs() < 1e-12,
                    "{psi:?}: {q} vs {reference}"
                );
            }
        }
    }

    fn grid() -> impl Iterator<Item = f64> {
        // Dense around 0 where the cancellation in e - 1 is, and out past the clamps.
        (-300_000..=300_000).map(|k| f64::from(k) * 1e-4)
    }

    #[test]
    fn f64_tanh_is_within_1e15_of_libm() {
        for fused in [false, true] {
            let mut worst = 0.0_f64;
            for z in grid() {
                let t = if fused {
                    z.tanh_k::<true>()
                } else {
                    z.tanh_k::<false>()
                };
                worst = worst.max((t - z.tanh()).abs());
                assert!(t.abs() <= 1.0, "|tanh({z})| = {t} > 1");
            }
            // Polynomial truncation 2e-16 and a few roundings of e = 2^n exp(r) relative to e,
            // divided by e + 1 >= 1: a few 1e-16 absolute.
            assert!(worst < 1e-15, "fused {fused}: worst {worst:e}");
        }
    }

    #[test]
    fn f32_tanh_is_within_f32_rounding_of_libm() {
        let mut worst = 0.0_f64;
        for z in grid() {
            let t = (z as f32).tanh_k::<true>();
            worst = worst.max((f64::from(t) - f64::from(z as f32).tanh()).abs());
        }
        // f32 epsilon is 1.2e-7; a handful of roundings.
        assert!(worst < 4e-7, "worst {worst:e}");
    }

    #[test]
    fn tanh_is_odd_saturates_and_passes_nan() {
        assert_eq!(0.0_f64.tanh_k::<true>(), 0.0);
        assert_eq!(1e6_f64.tanh_k::<true>(), 1.0);
        assert_eq!((-1e6_f64).tanh_k::<true>(), -1.0);
        assert_eq!(f64::INFINITY.tanh_k::<false>(), 1.0);
        assert_eq!(1e6_f32.tanh_k::<true>(), 1.0);
        assert!(f64::NAN.tanh_k::<true>().is_nan());
        assert!(f32::NAN.tanh_k::<true>().is_nan());
        for z in [0.1_f64, 0.7, 3.0, 12.0] {
            let (a, b) = (z.tanh_k::<true>(), (-z).tanh_k::<true>());
            assert!((a + b).abs() < 1e-15, "{z}: {a} {b}");
        }
    }

    #[test]
    fn names_round_trip() {
        for a in Activation::ALL {
            assert_eq!(Activation::from_name(a.name()), Some(a));
            let json = serde_json::to_string(&a).unwrap();
            assert_eq!(json, format!("\"{}\"", a.name()));
        }
        assert_eq!(Activation::from_name("silu"), None);
    }
}
