//! The batch evaluation of the network (module docs, Speed): the layers with the
//! normalisation folded in, the batch kernel in f64 and f32 over blocks of points, and the
//! run-time choice between its portable, AVX2-FMA and AVX-512 builds.
//!
//! The single-point kernel is in `single`; it shares [`madd`], `relu` and the folded
//! [`DenseLayer`]s with the batch kernel here, and adds in the same order.

use std::mem::MaybeUninit;

#[cfg(test)]
use nalgebra::Vector2;

#[cfg(test)]
use super::Precision;
use super::activation::{LayerActivation, Tanh};
use super::{MappingNetwork, NetworkWeights};

/// The widest layer a network may have; the batch and single-point scratch buffers are sized
/// for it, so it bounds the stack use (2 x `MAX_WIDTH` x [`BLOCK`] f64 for a batch call).
pub const MAX_WIDTH: usize = 128;

/// Points evaluated together by [`MappingNetwork::forward_batch`]: four AVX2 or two AVX-512
/// registers per unit. With two (AVX2) or four (AVX-512) units at a time that is eight
/// independent multiply-add chains, enough to hide the FMA latency; wider blocks measured
/// slower.
pub const BLOCK: usize = 16;

/// Points per block of [`MappingNetwork::forward_batch_f32`]: one AVX-512 (two AVX2)
/// registers per unit, four units at a time. Blocks of 32, or eight units, measured 8x
/// slower: LLVM then no longer unrolls the unit loop, and the accumulators go to memory.
pub const BLOCK_F32: usize = 16;

/// Units computed together by the single-point path: two AVX2 registers per quantity.
pub(super) const LANES: usize = 8;

/// A layer ready to evaluate, normalisation folded in.
#[derive(Debug, Clone)]
pub(crate) struct DenseLayer {
    pub(super) inputs: usize,
    pub(super) outputs: usize,
    /// Row-major `outputs x inputs`, for the batch path (one weight broadcast over points).
    weight: Vec<f64>,
    /// The transpose in panels of [`LANES`] units, for the single-point path (vectorised
    /// over units): entry `(c * inputs + i) * LANES + k` is weight[c * LANES + k][i], zero
    /// past the last unit.
    pub(super) weight_t: Vec<f64>,
    bias: Vec<f64>,
    /// `bias` padded with zeros to whole panels.
    pub(super) bias_padded: Vec<f64>,
    /// `weight` rounded to f32, for the f32 batch path ([`super::Precision::F32`]).
    pub(super) weight_f32: Vec<f32>,
    /// `bias` rounded to f32.
    pub(super) bias_f32: Vec<f32>,
    /// `weight_f32` transposed, `inputs x outputs` (one input's weights to every unit side
    /// by side), for the fused kernel ([`super::fused`]).
    pub(super) weight_f32_t: Vec<f32>,
    /// What the layer applies to its sums (ReLU or tanh hidden, linear output).
    pub(super) activation: LayerActivation,
}

impl MappingNetwork {
    /// Signs of every hidden pre-activation (z > 0), to find ReLU kinks in tests.
    #[cfg(test)]
    pub(super) fn activation_pattern(&self, psi: Vector2<f64>) -> Vec<bool> {
        let mut h = vec![psi[0], psi[1]];
        let mut pattern = Vec::new();
        for layer in &self.layers {
            let z: Vec<f64> = (0..layer.outputs)
                .map(|j| {
                    let row = &layer.weight[j * layer.inputs..(j + 1) * layer.inputs];
                    layer.bias[j] + row.iter().zip(&h).map(|(w, x)| w * x).sum::<f64>()
                })
                .collect();
            if layer.activation == LayerActivation::Relu {
                pattern.extend(z.iter().map(|&v| v > 0.0));
            }
            h = match layer.activation {
                LayerActivation::Linear => z,
                LayerActivation::Relu => z.into_iter().map(relu).collect(),
                LayerActivation::Tanh => z.into_iter().map(f64::tanh).collect(),
            };
        }
        pattern
    }
}

/// Folds the input and output normalisation into the first and last layers.
pub(super) fn fold(w: &NetworkWeights) -> Vec<DenseLayer> {
    let count = w.layers.len();
    let mut layers: Vec<DenseLayer> = w
        .layers
        .iter()
        .enumerate()
        .map(|(l, file)| DenseLayer {
            inputs: w.architecture[l],
            outputs: w.architecture[l + 1],
            weight: file.weight.iter().flatten().copied().collect(),
            weight_t: Vec::new(),
            bias: file.bias.clone(),
            bias_padded: Vec::new(),
            weight_f32: Vec::new(),
            bias_f32: Vec::new(),
            weight_f32_t: Vec::new(),
            activation: if l + 1 < count {
                LayerActivation::hidden(
                    super::format::activation_of(w).expect("validated before folding"),
                )
            } else {
                LayerActivation::Linear
            },
        })
        .collect();

    // z = W ((psi - m) / s) + b = (W diag(1/s)) psi + (b - W (m / s)).
    let first = &mut layers[0];
    for j in 0..first.outputs {
        for i in 0..2 {
            let w_ji = first.weight[j * 2 + i];
            first.bias[j] -= w_ji * w.input_mean[i] / w.input_std[i];
            first.weight[j * 2 + i] = w_ji / w.input_std[i];
        }
    }
    // q = s (W h + b) + m = (diag(s) W) h + (s b + m).
    let last = &mut layers[count - 1];
    for k in 0..2 {
        let s = w.output_std[k];
        for w_ki in &mut last.weight[k * last.inputs..(k + 1) * last.inputs] {
            *w_ki *= s;
        }
        last.bias[k] = s * last.bias[k] + w.output_mean[k];
    }

    for layer in &mut layers {
        let panels = layer.outputs.div_ceil(LANES);
        layer.weight_t = vec![0.0; panels * layer.inputs * LANES];
        layer.bias_padded = vec![0.0; panels * LANES];
        for j in 0..layer.outputs {
            let (c, k) = (j / LANES, j % LANES);
            for i in 0..layer.inputs {
                layer.weight_t[(c * layer.inputs + i) * LANES + k] =
                    layer.weight[j * layer.inputs + i];
            }
            layer.bias_padded[j] = layer.bias[j];
        }
        // Rounded from the folded f64 values, so the f32 network is the f64 one to within
        // f32 rounding.
        layer.weight_f32 = layer.weight.iter().map(|&w| w as f32).collect();
        layer.bias_f32 = layer.bias.iter().map(|&b| b as f32).collect();
        layer.weight_f32_t = (0..layer.inputs * layer.outputs)
            .map(|e| layer.weight_f32[(e % layer.outputs) * layer.inputs + e / layer.outputs])
            .collect();
    }
    layers
}

/// Which compiled variant of the kernels runs. All variants with FMA give identical bits
/// (same operations per unit, only the vector width differs); `Portable` rounds the product
/// and the sum separately.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kernel {
    /// Plain multiply then add, whatever the CPU.
    Portable,
    /// 256-bit vectors with fused multiply-add.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    /// 512-bit vectors for the batch path (twice the points per instruction); the
    /// single-point path stays on AVX2.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    pub(super) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") && has!("fma") {
                return if has!("avx512f") {
                    Self::Avx512
                } else {
                    Self::Avx2Fma
                };
            }
        }
        Self::Portable
    }
}

/// a * b + c, fused (one rounding) when `FUSED`. Without hardware FMA, `mul_add` would be a
/// slow library call, hence the switch rather than always fusing.
#[inline(always)]
pub(crate) fn madd<const FUSED: bool, T: Real>(a: T, b: T, c: T) -> T {
    if FUSED { a.fused(b, c) } else { a * b + c }
}

/// ReLU that passes NaN on (`f64::max` would turn NaN into 0 and hide a bad input).
#[inline(always)]
pub(super) fn relu<T: Real>(z: T) -> T {
    if z < T::ZERO { T::ZERO } else { z }
}

/// The float type a batch kernel computes in: f64 (bit-identical to the single-point path)
/// or f32 ([`super::Precision::F32`]). Inputs and outputs are f64 either way.
pub(crate) trait Real:
    Copy + Tanh + PartialOrd + std::ops::Mul<Output = Self> + std::ops::Add<Output = Self>
{
    const ZERO: Self;
    fn from_f64(x: f64) -> Self;
    fn to_f64(self) -> f64;
    /// `self * b + c` with one rounding.
    fn fused(self, b: Self, c: Self) -> Self;
    /// The layer's row-major weights in this type.
    fn weights(layer: &DenseLayer) -> &[Self];
    /// The layer's biases in this type.
    fn biases(layer: &DenseLayer) -> &[Self];
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn fused(self, b: Self, c: Self) -> Self {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn weights(layer: &DenseLayer) -> &[Self] {
        &layer.weight
    }
    #[inline(always)]
    fn biases(layer: &DenseLayer) -> &[Self] {
        &layer.bias
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn fused(self, b: Self, c: Self) -> Self {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn weights(layer: &DenseLayer) -> &[Self] {
        &layer.weight_f32
    }
    #[inline(always)]
    fn biases(layer: &DenseLayer) -> &[Self] {
        &layer.bias_f32
    }
}

// Two units at a time: 2 x BLOCK / 4 = 8 independent accumulators fill the 16 AVX2 registers
// with room for the loads.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn batch_avx2(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 2, BLOCK, f64>(layers, left, right, pitch, roll);
}

// Four units at a time: 4 x BLOCK / 8 = 8 accumulators, enough to cover the FMA latency
// with 512-bit vectors; there are 32 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn batch_avx512(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 4, BLOCK, f64>(layers, left, right, pitch, roll);
}

// f32: blocks of 16 points, four units at a time (one 512-bit or two 256-bit registers per
// unit); see `BLOCK_F32` for why not more. The scratch is half the size of the f64 one.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn batch_avx2_f32(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 4, BLOCK_F32, f32>(layers, left, right, pitch, roll);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn batch_avx512_f32(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 4, BLOCK_F32, f32>(layers, left, right, pitch, roll);
}

#[inline(always)]
pub(super) fn batch<const FUSED: bool, const UNITS: usize, const B: usize, T: Real>(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    // Left uninitialised: zeroing 2 x 16 KiB per call cost about a tenth of a 600-point batch
    // (measured). Every layer writes all the rows the next one reads.
    let mut a = [[MaybeUninit::<T>::uninit(); B]; MAX_WIDTH];
    let mut b = [[MaybeUninit::<T>::uninit(); B]; MAX_WIDTH];
    let whole = left.len() / B * B;
    for start in (0..whole).step_by(B) {
        for p in 0..B {
            a[0][p].write(T::from_f64(left[start + p]));
            a[1][p].write(T::from_f64(right[start + p]));
        }
        let out = block::<FUSED, UNITS, B, T>(layers, &mut a, &mut b);
        for p in 0..B {
            pitch[start + p] = out[0][p].to_f64();
            roll[start + p] = out[1][p].to_f64();
        }
    }
    let rest = left.len() - whole;
    if rest > 0 {
        // Pad the last partial block with zeros and keep only the real points.
        for p in 0..B {
            a[0][p].write(T::from_f64(if p < rest { left[whole + p] } else { 0.0 }));
            a[1][p].write(T::from_f64(if p < rest { right[whole + p] } else { 0.0 }));
        }
        let out = block::<FUSED, UNITS, B, T>(layers, &mut a, &mut b);
        for p in 0..rest {
            pitch[whole + p] = out[0][p].to_f64();
            roll[whole + p] = out[1][p].to_f64();
        }
    }
}

/// Scratch rows of a block: one row of `B` points per unit of the widest layer.
type BlockScratch<const B: usize, T> = [[MaybeUninit<T>; B]; MAX_WIDTH];

/// One block of points through every layer; `a[0..2]` holds the inputs, the result is the
/// two output rows.
#[inline(always)]
fn block<const FUSED: bool, const UNITS: usize, const B: usize, T: Real>(
    layers: &[DenseLayer],
    a: &mut BlockScratch<B, T>,
    b: &mut BlockScratch<B, T>,
) -> [[T; B]; 2] {
    let (mut src, mut dst) = (a, b);
    for layer in layers {
        // SAFETY: rows 0..inputs were written, by the input setup or by the previous layer
        // (which has `inputs` outputs, checked at construction); MaybeUninit<T> has T's
        // layout.
        let inputs: &[[T; B]] =
            unsafe { &*(&src[..layer.inputs] as *const [[MaybeUninit<T>; B]] as *const [[T; B]]) };
        let mut j = 0;
        while j + UNITS <= layer.outputs {
            units::<FUSED, UNITS, B, T>(layer, j, inputs, &mut dst[j..j + UNITS]);
            j += UNITS;
        }
        // The two-unit output layer must not fall back to one unit at a time: a lone unit
        // has too few independent accumulators.
        while j + 2 <= layer.outputs {
            units::<FUSED, 2, B, T>(layer, j, inputs, &mut dst[j..j + 2]);
            j += 2;
        }
        if j < layer.outputs {
            units::<FUSED, 1, B, T>(layer, j, inputs, &mut dst[j..j + 1]);
        }
        std::mem::swap(&mut src, &mut dst);
    }
    // SAFETY: the output layer wrote its two rows.
    unsafe {
        [
            src[0].map(|x| x.assume_init()),
            src[1].map(|x| x.assume_init()),
        ]
    }
}

/// Units `j..j + U` of a layer for a block of points. The U x B accumulators stay in
/// registers and are independent, which hides the multiply-add latency; each unit still adds
/// its bias and then inputs 0, 1, ... in order.
#[inline(always)]
fn units<const FUSED: bool, const U: usize, const B: usize, T: Real>(
    layer: &DenseLayer,
    j: usize,
    inputs: &[[T; B]],
    out: &mut [[MaybeUninit<T>; B]],
) {
    let n = inputs.len();
    let (weight, bias) = (T::weights(layer), T::biases(layer));
    let rows: [&[T]; U] = std::array::from_fn(|u| &weight[(j + u) * n..(j + u + 1) * n]);
    let mut acc: [[T; B]; U] = std::array::from_fn(|u| [bias[j + u]; B]);
    for (i, x) in inputs.iter().enumerate() {
        for u in 0..U {
            let w = rows[u][i];
            for p in 0..B {
                acc[u][p] = madd::<FUSED, T>(w, x[p], acc[u][p]);
            }
        }
    }
    for (o, a) in out.iter_mut().zip(acc) {
        let a = match layer.activation {
            LayerActivation::Linear => a,
            LayerActivation::Relu => a.map(relu),
            LayerActivation::Tanh => {
                // A plain loop: `map` with this body is not vectorised.
                let mut a = a;
                for z in &mut a {
                    *z = z.tanh_k::<FUSED>();
                }
                a
            }
        };
        for p in 0..B {
            o[p].write(a[p]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::Mapping;
    use crate::mapping::network::tests::{paper_network, random_points, random_weights};

    #[test]
    fn batch_equals_single_bit_for_bit() {
        for architecture in [&[2, 32, 16, 2][..], &[2, 5, 2], &[2, 2], &[2, 128, 3, 2]] {
            let net = MappingNetwork::new(random_weights(architecture, 5)).unwrap();
            // 3 whole blocks and a partial one.
            let points = random_points(3 * BLOCK + 5, 6);
            let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
            let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
            let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
            net.forward_batch(&left, &right, &mut pitch, &mut roll);
            for (k, psi) in points.iter().enumerate() {
                let q = net.forward(*psi);
                assert_eq!(
                    pitch[k].to_bits(),
                    q[0].to_bits(),
                    "{architecture:?} point {k}"
                );
                assert_eq!(
                    roll[k].to_bits(),
                    q[1].to_bits(),
                    "{architecture:?} point {k}"
                );
            }
        }
    }

    #[test]
    fn portable_kernels_agree_with_the_fused_ones() {
        let fused = paper_network();
        let mut portable = fused.clone();
        portable.kernel = Kernel::Portable;
        let points = random_points(2 * BLOCK + 3, 11);
        let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
        let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
        let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
        portable.forward_batch(&left, &right, &mut pitch, &mut roll);
        for (k, psi) in points.iter().enumerate() {
            let (q, jacobian) = portable.forward_with_jacobian(*psi);
            assert_eq!(
                [pitch[k], roll[k]],
                [q[0], q[1]],
                "batch == single, point {k}"
            );
            let (q_fused, jacobian_fused) = fused.forward_with_jacobian(*psi);
            // Separate rounding of product and sum: a few ulps of values of order 1.
            assert!((q - q_fused).abs().max() < 1e-13);
            assert!((jacobian - jacobian_fused).abs().max() < 1e-12);
        }
    }

    #[test]
    fn f32_batch_agrees_with_f64_single_point() {
        let mut kernels = vec![paper_network()];
        let mut portable = paper_network();
        portable.kernel = Kernel::Portable;
        kernels.push(portable);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            let mut avx2 = paper_network();
            avx2.kernel = Kernel::Avx2Fma;
            kernels.push(avx2);
        }
        for architecture in [&[2, 5, 2][..], &[2, 2], &[2, 128, 3, 2]] {
            kernels.push(MappingNetwork::new(random_weights(architecture, 12)).unwrap());
        }
        for net in kernels {
            // Whole blocks and a partial one.
            let points = random_points(5 * BLOCK_F32 + 7, 13);
            let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
            let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
            let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
            let f32_net = net.clone().with_batch_precision(Precision::F32);
            assert_eq!(f32_net.batch_precision(), Precision::F32);
            f32_net.joint_batch(&left, &right, &mut pitch, &mut roll);
            for (k, psi) in points.iter().enumerate() {
                let q = net.forward(*psi);
                // f32 has a relative rounding of 6e-8 per operation; through a few dozen
                // operations on values of order 1 (|q| < 1 rad, weights of order 1) that is a
                // few 1e-7 rad (3.2e-7 measured on the committed weights), so 1e-5 rad has a
                // 30x margin and is still 30x below the network's own error (~3e-4 rad).
                let error = (pitch[k] - q[0]).abs().max((roll[k] - q[1]).abs());
                assert!(
                    error < 1e-5,
                    "{:?} point {k}: error {error:e}",
                    net.architecture()
                );
            }
        }
    }
}
