//! The batch path's dispatch: which compiled kernel evaluates a batch on this CPU, in the
//! precision asked for (the fused kernel for the ReLU networks it fits, the layered ones
//! otherwise).

#[cfg(target_arch = "x86_64")]
use super::fused;
use super::kernels::{BLOCK, BLOCK_F32, Kernel, batch};
#[cfg(target_arch = "x86_64")]
use super::kernels::{batch_avx2, batch_avx2_f32, batch_avx512, batch_avx512_f32};
use super::{MappingNetwork, Precision};

impl MappingNetwork {
    /// The batch kernel of this CPU in `precision`; `caller` names the public method in the
    /// length check's panic.
    pub(super) fn batch_in(
        &self,
        precision: Precision,
        caller: &str,
        left: &[f64],
        right: &[f64],
        pitch: &mut [f64],
        roll: &mut [f64],
    ) {
        let n = left.len();
        assert!(
            right.len() == n && pitch.len() == n && roll.len() == n,
            "{caller}: slice lengths differ (left {n}, right {}, pitch {}, roll {})",
            right.len(),
            pitch.len(),
            roll.len()
        );
        let layers = &self.layers;
        match (self.kernel, precision) {
            // SAFETY: `Kernel::detect` chose these only where the CPU has the features.
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx512, Precision::F64) => unsafe {
                batch_avx512(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx512, Precision::F32) if fused::fits(layers) => unsafe {
                fused::batch_avx512(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx512, Precision::F32) => unsafe {
                batch_avx512_f32(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx2Fma, Precision::F64) => unsafe {
                batch_avx2(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx2Fma, Precision::F32) if fused::fits(layers) => unsafe {
                fused::batch_avx2(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx2Fma, Precision::F32) => unsafe {
                batch_avx2_f32(layers, left, right, pitch, roll)
            },
            (Kernel::Portable, Precision::F64) => {
                batch::<false, 2, BLOCK, f64>(layers, left, right, pitch, roll);
            }
            (Kernel::Portable, Precision::F32) => {
                batch::<false, 2, BLOCK_F32, f32>(layers, left, right, pitch, roll);
            }
        }
    }
}
