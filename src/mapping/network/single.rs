//! The single-point kernel behind [`MappingNetwork::forward`] and
//! [`MappingNetwork::forward_with_jacobian`]: one point, vectorised over the units of a layer,
//! with the tangents of Eq. 8 carried beside the values. Each unit adds its bias and then its
//! inputs in index order through the same [`madd`] as the batch kernel of `kernels`, so the two
//! agree bit for bit.

use std::mem::MaybeUninit;

use nalgebra::{Matrix2, Vector2};

use super::MappingNetwork;
use super::activation::{LayerActivation, Tanh};
use super::kernels::{DenseLayer, Kernel, LANES, MAX_WIDTH, madd, relu};

impl MappingNetwork {
    pub(super) fn single<const JACOBIAN: bool>(
        &self,
        psi: Vector2<f64>,
    ) -> (Vector2<f64>, Matrix2<f64>) {
        match self.kernel {
            // SAFETY: as in `forward_batch`; AVX-512 implies AVX2 and FMA. One point has too
            // little work for 512-bit vectors to pay (measured slower), so both take AVX2.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 | Kernel::Avx2Fma => unsafe {
                single_avx2::<JACOBIAN>(&self.layers, psi)
            },
            Kernel::Portable => single::<false, JACOBIAN>(&self.layers, psi),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn single_avx2<const JACOBIAN: bool>(
    layers: &[DenseLayer],
    psi: Vector2<f64>,
) -> (Vector2<f64>, Matrix2<f64>) {
    single::<true, JACOBIAN>(layers, psi)
}

/// One point, vectorised over the units of a layer. With `JACOBIAN` the tangents
/// dh/dpsi_left and dh/dpsi_right are carried forward beside h: they go through the same W and
/// are zeroed where the ReLU is off (Eq. 8). Unit j adds its bias and then inputs 0, 1, ... in
/// order, exactly as in `units`, so the single and batch paths agree bit for bit.
#[inline(always)]
fn single<const FUSED: bool, const JACOBIAN: bool>(
    layers: &[DenseLayer],
    psi: Vector2<f64>,
) -> (Vector2<f64>, Matrix2<f64>) {
    // (h, dh/dpsi_left, dh/dpsi_right) of the layer read and of the layer written. Left
    // uninitialised: zeroing 6 KiB would cost as much as a small layer.
    let mut buffers = [[[MaybeUninit::<f64>::uninit(); MAX_WIDTH]; 3]; 2];
    let [a, b] = &mut buffers;
    let (mut src, mut dst) = (a, b);
    for (k, value) in [psi[0], psi[1], 1.0, 0.0, 0.0, 1.0].into_iter().enumerate() {
        src[k / 2][k % 2].write(value);
    }
    for layer in layers {
        // Every layer writes whole panels, at least as many entries as the next one reads.
        let panels = layer.bias_padded.len() / LANES;
        let mut c = 0;
        // With tangents one panel already has 6 accumulators; two would spill the 16 AVX2
        // registers (measured slower).
        while !JACOBIAN && c + 2 <= panels {
            panel_group::<FUSED, JACOBIAN, 2>(layer, c, src, dst);
            c += 2;
        }
        while c < panels {
            panel_group::<FUSED, JACOBIAN, 1>(layer, c, src, dst);
            c += 1;
        }
        std::mem::swap(&mut src, &mut dst);
    }
    // SAFETY: the output layer wrote at least its 2 units of row 0, and of rows 1 and 2 when
    // JACOBIAN.
    let read = |row: usize, k: usize| unsafe { src[row][k].assume_init() };
    let q = Vector2::new(read(0, 0), read(0, 1));
    let jacobian = if JACOBIAN {
        Matrix2::new(read(1, 0), read(2, 0), read(1, 1), read(2, 1))
    } else {
        Matrix2::zeros()
    };
    (q, jacobian)
}

/// Panels `c..c + P` (units `c * LANES..(c + P) * LANES`) of one layer for one point. The
/// P x LANES accumulators per quantity are independent chains in registers; two panels
/// (16 units, the paper's second hidden layer) hide most of the multiply-add latency.
#[inline(always)]
fn panel_group<const FUSED: bool, const JACOBIAN: bool, const P: usize>(
    layer: &DenseLayer,
    c: usize,
    src: &[[MaybeUninit<f64>; MAX_WIDTH]; 3],
    dst: &mut [[MaybeUninit<f64>; MAX_WIDTH]; 3],
) {
    let n = layer.inputs;
    let panels: [&[[f64; LANES]]; P] = std::array::from_fn(|p| {
        layer.weight_t[(c + p) * n * LANES..(c + p + 1) * n * LANES]
            .as_chunks::<LANES>()
            .0
    });
    let mut z: [[f64; LANES]; P] = std::array::from_fn(|p| {
        let start = (c + p) * LANES;
        std::array::from_fn(|k| layer.bias_padded[start + k])
    });
    let mut zl = [[0.0; LANES]; P];
    let mut zr = [[0.0; LANES]; P];
    for i in 0..n {
        // SAFETY: the previous layer (or the input setup) wrote entries 0..n of row 0, and of
        // rows 1 and 2 when JACOBIAN.
        let x = unsafe { src[0][i].assume_init() };
        let (xl, xr) = if JACOBIAN {
            unsafe { (src[1][i].assume_init(), src[2][i].assume_init()) }
        } else {
            (0.0, 0.0)
        };
        for p in 0..P {
            let w = &panels[p][i];
            for k in 0..LANES {
                z[p][k] = madd::<FUSED, f64>(w[k], x, z[p][k]);
                if JACOBIAN {
                    zl[p][k] = madd::<FUSED, f64>(w[k], xl, zl[p][k]);
                    zr[p][k] = madd::<FUSED, f64>(w[k], xr, zr[p][k]);
                }
            }
        }
    }
    for p in 0..P {
        let (h, tl, tr) = (&mut z[p], &mut zl[p], &mut zr[p]);
        match layer.activation {
            LayerActivation::Linear => {}
            LayerActivation::Relu => {
                for k in 0..LANES {
                    let on = h[k] > 0.0;
                    h[k] = relu(h[k]);
                    if JACOBIAN {
                        tl[k] = if on { tl[k] } else { 0.0 };
                        tr[k] = if on { tr[k] } else { 0.0 };
                    }
                }
            }
            LayerActivation::Tanh => {
                for k in 0..LANES {
                    h[k] = h[k].tanh_k::<FUSED>();
                    if JACOBIAN {
                        // d tanh(z)/dz = 1 - tanh(z)^2, from the value just computed.
                        let slope = 1.0 - h[k] * h[k];
                        tl[k] *= slope;
                        tr[k] *= slope;
                    }
                }
            }
        }
        let start = (c + p) * LANES;
        for k in 0..LANES {
            dst[0][start + k].write(h[k]);
            if JACOBIAN {
                dst[1][start + k].write(tl[k]);
                dst[2][start + k].write(tr[k]);
            }
        }
    }
}
