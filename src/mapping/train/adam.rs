//! The training loop of the module docs: mini-batch Adam steps under the step-size schedule,
//! the validation RMSE after every epoch with early stopping on it, and the revival of dead
//! ReLU units; then the best parameters as a [`NetworkWeights`] value.

use rand::RngExt;
use rand::seq::SliceRandom;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

use super::backprop::{Shape, Workspace, forward, loss_and_gradient};
use super::data::{Dataset, Scaling};
use super::{LearningRateSchedule, StopReason, TrainError, TrainProgress, TrainSettings};
use crate::mapping::network::{Activation, LayerWeights, Metadata, NetworkWeights};

/// Fraction of `max_epochs` during which dead units are revived; the rest converges
/// undisturbed.
const REVIVE_FRACTION: f64 = 0.75;

/// Samples evaluated together when measuring the validation error.
const EVAL_CHUNK: usize = 512;

/// The best parameters seen and where they came from.
pub(super) struct Outcome {
    pub(super) params: Vec<f64>,
    pub(super) epochs: usize,
    pub(super) best_epoch: usize,
    pub(super) stop: StopReason,
    pub(super) revived: usize,
}

pub(super) struct Trainer<'a> {
    pub(super) shape: Shape,
    pub(super) settings: &'a TrainSettings,
    pub(super) train: Dataset,
    pub(super) validation: Dataset,
    pub(super) scaling: Scaling,
    pub(super) rng: Pcg64,
}

impl Trainer<'_> {
    pub(super) fn run(
        &mut self,
        params: Vec<f64>,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<Outcome, TrainError> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the features were just detected.
            return unsafe { self.run_fused(params, progress) };
        }
        self.run_with::<false>(params, progress)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn run_fused(
        &mut self,
        params: Vec<f64>,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<Outcome, TrainError> {
        self.run_with::<true>(params, progress)
    }

    #[inline(always)]
    fn run_with<const FUSED: bool>(
        &mut self,
        mut params: Vec<f64>,
        progress: &mut dyn FnMut(TrainProgress),
    ) -> Result<Outcome, TrainError> {
        let s = self.settings;
        let n = self.train.len();
        let mut batch = Workspace::new(&self.shape, s.batch_size.min(n));
        let mut eval = Workspace::new(&self.shape, EVAL_CHUNK);
        let mut grad = vec![0.0; self.shape.len];
        let mut adam_m = vec![0.0; self.shape.len];
        let mut adam_v = vec![0.0; self.shape.len];
        let mut order: Vec<usize> = (0..n).collect();
        let steps_per_epoch = n.div_ceil(s.batch_size);
        let total_steps = (s.max_epochs * steps_per_epoch) as f64;
        let (beta1, beta2, epsilon) = (0.9, 0.999, 1e-8);
        let mut step = 0usize;

        let mut best = params.clone();
        let hidden_units: usize = self.shape.widths[1..self.shape.layers()].iter().sum();
        let mut active = vec![true; hidden_units];
        let mut best_rmse = self.validation_rmse::<FUSED>(&params, &mut eval, &mut active);
        let revive_until = (s.max_epochs as f64 * REVIVE_FRACTION) as usize;
        let mut revived = 0;
        let mut best_epoch = 0;
        let mut stop = StopReason::MaxEpochs;
        let mut epochs = 0;
        let mut learning_rate = s.learning_rate;
        for epoch in 1..=s.max_epochs {
            epochs = epoch;
            order.shuffle(&mut self.rng);
            let mut loss_sum = 0.0;
            for start in (0..n).step_by(s.batch_size) {
                let end = (start + s.batch_size).min(n);
                let count = batch.load(&self.train, order[start..end].iter().copied());
                grad.fill(0.0);
                loss_sum +=
                    loss_and_gradient::<FUSED>(&self.shape, &params, &mut batch, count, &mut grad)
                        * count as f64;

                let fraction = step as f64 / total_steps;
                learning_rate = schedule(s, fraction);
                step += 1;
                let (c1, c2) = (
                    1.0 - f64::powi(beta1, step as i32),
                    1.0 - f64::powi(beta2, step as i32),
                );
                for (((p, g), m), v) in params
                    .iter_mut()
                    .zip(&grad)
                    .zip(&mut adam_m)
                    .zip(&mut adam_v)
                {
                    *m = beta1 * *m + (1.0 - beta1) * g;
                    *v = beta2 * *v + (1.0 - beta2) * g * g;
                    *p -= learning_rate * (*m / c1) / ((*v / c2).sqrt() + epsilon);
                }
            }
            let train_loss = loss_sum / n as f64;
            if !train_loss.is_finite() {
                return Err(TrainError::Diverged { epoch });
            }
            let rmse = self.validation_rmse::<FUSED>(&params, &mut eval, &mut active);
            if rmse < best_rmse {
                best_rmse = rmse;
                best.copy_from_slice(&params);
                best_epoch = epoch;
            }
            if s.revive_dead_units
                && self.shape.activation == Activation::Relu
                && epoch <= revive_until
            {
                revived += self.revive(&mut params, &active, [&mut adam_m, &mut adam_v]);
            }
            progress(TrainProgress {
                epoch,
                max_epochs: s.max_epochs,
                train_loss,
                validation_rmse: rmse,
                best_validation_rmse: best_rmse,
                learning_rate,
            });
            if epoch - best_epoch >= s.patience {
                stop = StopReason::EarlyStopping;
                break;
            }
        }

        Ok(Outcome {
            params: best,
            epochs,
            best_epoch,
            stop,
            revived,
        })
    }

    /// Validation RMSE over both joints in radians.
    #[inline(always)]
    fn validation_rmse<const FUSED: bool>(
        &self,
        params: &[f64],
        eval: &mut Workspace,
        active: &mut [bool],
    ) -> f64 {
        let n = self.validation.len();
        let std = self.scaling.output_std;
        let mut sum = 0.0;
        active.fill(false);
        for start in (0..n).step_by(eval.cols) {
            let end = (start + eval.cols).min(n);
            let count = eval.load(&self.validation, start..end);
            forward::<FUSED>(&self.shape, params, eval);
            let mut unit = 0;
            for l in 1..self.shape.layers() {
                for j in 0..self.shape.widths[l] {
                    let row = &eval.h[l][j * eval.cols..j * eval.cols + count];
                    active[unit] |= row.iter().any(|&h| h > 0.0);
                    unit += 1;
                }
            }
            let y = &eval.h[self.shape.layers()];
            for k in 0..2 {
                let row = &y[k * eval.cols..k * eval.cols + count];
                for (y, t) in row.iter().zip(&eval.target[k][..count]) {
                    let e = (y - t) * std[k];
                    sum += e * e;
                }
            }
        }
        (sum / (2 * n) as f64).sqrt()
    }

    /// Re-initialises every hidden unit that no validation sample switched on (a dead ReLU
    /// gets no gradient and would stay dead): new He-random input weights, a bias that puts
    /// its kink through the hidden image of a random training sample so that it is on for part
    /// of the data, and zero output weights so the network's function does not jump. Its Adam
    /// moments restart from zero. Returns the number of units revived.
    fn revive(&mut self, params: &mut [f64], active: &[bool], moments: [&mut [f64]; 2]) -> usize {
        let shape = &self.shape;
        let mut revived = 0;
        let mut unit = 0;
        let [adam_m, adam_v] = moments;
        for l in 0..shape.layers() - 1 {
            let (inputs, outputs, above) =
                (shape.widths[l], shape.widths[l + 1], shape.widths[l + 2]);
            for j in 0..outputs {
                unit += 1;
                if active[unit - 1] {
                    continue;
                }
                revived += 1;
                let p = self.rng.random_range(0..self.train.len());
                let h = hidden_of(shape, params, [self.train.x[0][p], self.train.x[1][p]], l);
                let scale = (2.0 / inputs as f64).sqrt();
                let row = shape.weight_at[l] + j * inputs;
                let mut z = 0.0;
                for (i, x) in h.iter().enumerate() {
                    let unit_normal: f64 = StandardNormal.sample(&mut self.rng);
                    params[row + i] = scale * unit_normal;
                    z += params[row + i] * x;
                }
                params[shape.bias_at[l] + j] = -z;
                let mut touched: Vec<usize> = (row..row + inputs).collect();
                touched.push(shape.bias_at[l] + j);
                for k in 0..above {
                    let w = shape.weight_at[l + 1] + k * outputs + j;
                    params[w] = 0.0;
                    touched.push(w);
                }
                for t in touched {
                    adam_m[t] = 0.0;
                    adam_v[t] = 0.0;
                }
            }
        }
        revived
    }

    pub(super) fn to_weights(&self, params: &[f64], metadata: Metadata) -> NetworkWeights {
        let shape = &self.shape;
        let layers = (0..shape.layers())
            .map(|l| {
                let (inputs, outputs) = (shape.widths[l], shape.widths[l + 1]);
                let w = &params[shape.weight_at[l]..shape.weight_at[l] + inputs * outputs];
                LayerWeights {
                    weight: w.chunks_exact(inputs).map(<[f64]>::to_vec).collect(),
                    bias: params[shape.bias_at[l]..shape.bias_at[l] + outputs].to_vec(),
                }
            })
            .collect();
        let s = self.scaling;
        NetworkWeights {
            architecture: shape.widths.clone(),
            activation: shape.activation.name().to_owned(),
            input_mean: s.input_mean.to_vec(),
            input_std: s.input_std.to_vec(),
            output_mean: s.output_mean.to_vec(),
            output_std: s.output_std.to_vec(),
            layers,
            metadata,
        }
    }
}

/// Activations `h_l` of one normalised input `x` (`h_0 = x`), by plain loops: used rarely.
fn hidden_of(shape: &Shape, params: &[f64], x: [f64; 2], l: usize) -> Vec<f64> {
    let mut h = x.to_vec();
    for m in 0..l {
        let (inputs, outputs) = (shape.widths[m], shape.widths[m + 1]);
        h = (0..outputs)
            .map(|j| {
                let row = &params[shape.weight_at[m] + j * inputs..][..inputs];
                let z = params[shape.bias_at[m] + j]
                    + row.iter().zip(&h).map(|(w, v)| w * v).sum::<f64>();
                match shape.activation {
                    Activation::Relu => z.max(0.0),
                    Activation::Tanh => z.tanh(),
                }
            })
            .collect();
    }
    h
}

fn schedule(s: &TrainSettings, fraction: f64) -> f64 {
    let (a, b) = (s.learning_rate, s.final_learning_rate);
    match s.schedule {
        LearningRateSchedule::Constant => a,
        LearningRateSchedule::Cosine => {
            b + 0.5 * (a - b) * (1.0 + (std::f64::consts::PI * fraction).cos())
        }
        LearningRateSchedule::Exponential => a * (b / a).powf(fraction),
    }
}
