//! The training data as the optimiser sees it: the mean and standard deviation of the
//! training split, and the samples of a split normalised by them in struct-of-arrays layout.

use super::{Sample, TrainError};

/// Means and standard deviations of the training split.
#[derive(Debug, Clone, Copy)]
pub(super) struct Scaling {
    pub(super) input_mean: [f64; 2],
    pub(super) input_std: [f64; 2],
    pub(super) output_mean: [f64; 2],
    pub(super) output_std: [f64; 2],
}

impl Scaling {
    pub(super) fn of(samples: &[Sample], indices: &[usize]) -> Result<Self, TrainError> {
        let n = indices.len() as f64;
        let stats = |value: &dyn Fn(&Sample) -> f64, field: &'static str| {
            let mean = indices.iter().map(|&i| value(&samples[i])).sum::<f64>() / n;
            let var = indices
                .iter()
                .map(|&i| (value(&samples[i]) - mean).powi(2))
                .sum::<f64>()
                / n;
            let std = var.sqrt();
            // A spread at rounding level is no spread: normalising by it would amplify noise.
            if std > 1e-12 * mean.abs().max(1.0) {
                Ok((mean, std))
            } else {
                Err(TrainError::ConstantData { field })
            }
        };
        let (m0, s0) = stats(&|s| s.psi[0], "input[0] (left actuator)")?;
        let (m1, s1) = stats(&|s| s.psi[1], "input[1] (right actuator)")?;
        let (m2, s2) = stats(&|s| s.q[0], "output[0] (pitch)")?;
        let (m3, s3) = stats(&|s| s.q[1], "output[1] (roll)")?;
        Ok(Self {
            input_mean: [m0, m1],
            input_std: [s0, s1],
            output_mean: [m2, m3],
            output_std: [s2, s3],
        })
    }
}

/// Normalised samples in struct-of-arrays layout (`x[k][p]`, `t[k][p]`).
pub(super) struct Dataset {
    pub(super) x: [Vec<f64>; 2],
    pub(super) t: [Vec<f64>; 2],
}

impl Dataset {
    pub(super) fn new(samples: &[Sample], indices: &[usize], s: &Scaling) -> Self {
        let column = |f: &dyn Fn(&Sample) -> f64| -> Vec<f64> {
            indices.iter().map(|&i| f(&samples[i])).collect()
        };
        Self {
            x: [
                column(&|p| (p.psi[0] - s.input_mean[0]) / s.input_std[0]),
                column(&|p| (p.psi[1] - s.input_mean[1]) / s.input_std[1]),
            ],
            t: [
                column(&|p| (p.q[0] - s.output_mean[0]) / s.output_std[0]),
                column(&|p| (p.q[1] - s.output_mean[1]) / s.output_std[1]),
            ],
        }
    }

    pub(super) fn len(&self) -> usize {
        self.x[0].len()
    }
}
