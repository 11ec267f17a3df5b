//! Training of the actuator-to-joint mapping network (the paper's Sec. III-B) in Rust.
//!
//! # What is minimised
//!
//! The samples are shuffled and split into a training and a validation part. Inputs and
//! targets are normalised with the mean and (population) standard deviation of the training
//! part, `x = (psi - mu_in) / sigma_in`, `t = (q - mu_out) / sigma_out`, and the network `y(x)`
//! of [`crate::mapping::network`] is fitted to the mean squared error over a set B of samples
//!
//! ```text
//! L = 1 / (2 |B|) sum_{p in B} sum_{k in {pitch, roll}} (y_k(x_p) - t_kp)^2.
//! ```
//!
//! # Gradient (hand-written backpropagation)
//!
//! With `h_0 = x`, `z_l = W_l h_{l-1} + b_l`, `h_l = relu(z_l)` and the linear output
//! `y = z_L`:
//!
//! ```text
//! delta_L     = (y - t) / |B|
//! dL/dW_l     = delta_l h_{l-1}^T,      dL/db_l = sum_p delta_l
//! delta_{l-1} = (W_l^T delta_l) * [z_{l-1} > 0]
//! ```
//!
//! # Optimiser
//!
//! Mini-batch Adam (Kingma & Ba) with `b1 = 0.9`, `b2 = 0.999`, `eps = 1e-8`:
//!
//! ```text
//! m = b1 m + (1 - b1) g,   v = b2 v + (1 - b2) g^2,
//! theta -= alpha_t (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
//! ```
//!
//! with a step size `alpha_t` that decays over the run ([`LearningRateSchedule`]). After every
//! epoch the validation RMSE (in radians) is measured; the best weights are kept and training
//! stops after [`TrainSettings::patience`] epochs without improvement.
//!
//! A full-batch L-BFGS refinement after Adam was tried and dropped: on the synthetic ankle map
//! of the tests (22,500 samples) 500 iterations after 600 Adam epochs lowered the validation
//! RMSE by 1-2 %, while spending the same time on 600 more Adam epochs lowered it by 3-15 %;
//! on a ReLU network the curvature model keeps breaking at the kinks.
//!
//! Weights start from He initialisation, `W ~ N(0, 2 / fan_in)` for ReLU layers and
//! `N(0, 1 / fan_in)` for the linear output layer, biases 0. Every random draw (split,
//! initialisation, batch order) comes from one PCG-64 generator seeded with
//! [`TrainSettings::seed`], and every sum runs in a fixed order, so the same seed and data give
//! bit-identical weights on one machine (see [`crate::mapping::network`] on FMA across machines).

use std::time::Instant;

use nalgebra::Vector2;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::mapping::network::{
    ACTIVATION, LayerWeights, MAX_WIDTH, MappingNetwork, Metadata, NetworkError, NetworkWeights,
    SampleCounts, madd,
};

/// Fewest samples [`train`] accepts in the training split (at least this many are needed to
/// estimate a mean and a spread per coordinate with any meaning).
pub const MIN_TRAIN_SAMPLES: usize = 8;

/// Points per vector chunk in the training kernels; batch buffers are padded to a multiple.
const CHUNK: usize = 16;

/// Fraction of `max_epochs` during which dead units are revived; the rest converges
/// undisturbed.
const REVIVE_FRACTION: f64 = 0.75;

/// Samples evaluated together when measuring the validation error.
const EVAL_CHUNK: usize = 512;

/// One actuator-joint pair, in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Actuator angles (left, right).
    pub psi: Vector2<f64>,
    /// Joint angles (pitch, roll).
    pub q: Vector2<f64>,
}

/// How the Adam step size decays from [`TrainSettings::learning_rate`] to
/// [`TrainSettings::final_learning_rate`] over `max_epochs` (per mini-batch step, with `s` the
/// fraction of all planned steps done).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LearningRateSchedule {
    /// `alpha_t = learning_rate` throughout.
    Constant,
    /// `alpha_t = final + (initial - final) (1 + cos(pi s)) / 2`.
    Cosine,
    /// `alpha_t = initial (final / initial)^s`.
    Exponential,
}

/// Settings of [`train`]; every field has a default (serde fills missing ones).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainSettings {
    /// Hidden layer widths. Default `[32, 16]`, the paper's (Sec. III-B).
    pub hidden: Vec<usize>,
    /// Most epochs (passes over the training split). Default 1000.
    pub max_epochs: usize,
    /// Samples per Adam step. Default 64.
    pub batch_size: usize,
    /// Initial Adam step size alpha_0. Default 3e-3.
    pub learning_rate: f64,
    /// Adam step size at the end of the schedule. Default 1e-5.
    pub final_learning_rate: f64,
    /// Decay of the step size. Default [`LearningRateSchedule::Cosine`].
    pub schedule: LearningRateSchedule,
    /// Fraction of the samples held out for validation and early stopping, in (0, 1).
    /// Default 0.15.
    pub validation_fraction: f64,
    /// Epochs without a better validation RMSE before training stops. Default 300: generous,
    /// because under a decaying schedule the validation error is noisy while the step size is
    /// large and keeps falling until the end (a patience of 100 stopped runs a third of the
    /// way in at twice the final error).
    pub patience: usize,
    /// Re-initialise hidden units that died (off for every validation sample) during the
    /// first 3/4 of `max_epochs`; see the module docs. Default true.
    pub revive_dead_units: bool,
    /// Seed of every random draw. Default 0.
    pub seed: u64,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            hidden: vec![32, 16],
            max_epochs: 1000,
            batch_size: 64,
            learning_rate: 3e-3,
            final_learning_rate: 1e-5,
            schedule: LearningRateSchedule::Cosine,
            validation_fraction: 0.15,
            patience: 300,
            revive_dead_units: true,
            seed: 0,
        }
    }
}

impl TrainSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`TrainError::Setting`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), TrainError> {
        let fail = |field: &'static str, reason: String| Err(TrainError::Setting { field, reason });
        if let Some(&width) = self.hidden.iter().find(|&&n| n == 0 || n > MAX_WIDTH) {
            return fail(
                "hidden",
                format!("width {width} is outside 1..={MAX_WIDTH}"),
            );
        }
        if self.max_epochs == 0 {
            return fail("max_epochs", "must be at least 1".into());
        }
        if self.batch_size == 0 {
            return fail("batch_size", "must be at least 1".into());
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return fail(
                "learning_rate",
                format!("{} must be finite and > 0", self.learning_rate),
            );
        }
        if !(self.final_learning_rate.is_finite()
            && self.final_learning_rate > 0.0
            && self.final_learning_rate <= self.learning_rate)
        {
            return fail(
                "final_learning_rate",
                format!(
                    "{} must be > 0 and at most learning_rate ({})",
                    self.final_learning_rate, self.learning_rate
                ),
            );
        }
        if !(self.validation_fraction > 0.0 && self.validation_fraction < 1.0) {
            return fail(
                "validation_fraction",
                format!(
                    "{} must lie strictly between 0 and 1",
                    self.validation_fraction
                ),
            );
        }
        if self.patience == 0 {
            return fail("patience", "must be at least 1 epoch".into());
        }
        Ok(())
    }
}

/// Why [`train`] refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A setting is out of range.
    #[error("training setting {field}: {reason}")]
    Setting {
        /// The field of [`TrainSettings`].
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The split leaves too few samples on one side.
    #[error(
        "{samples} samples give {train} for training and {validation} for validation; \
         need at least {MIN_TRAIN_SAMPLES} and 1"
    )]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Training split size.
        train: usize,
        /// Validation split size.
        validation: usize,
    },
    /// A sample holds NaN or infinity.
    #[error("sample {index} is not finite: psi {psi:?}, q {q:?}")]
    NonFiniteSample {
        /// Position in the input slice.
        index: usize,
        /// Its actuator angles.
        psi: [f64; 2],
        /// Its joint angles.
        q: [f64; 2],
    },
    /// One coordinate is the same in every training sample, so it cannot be normalised.
    #[error("{field} is constant over the training samples (standard deviation 0)")]
    ConstantData {
        /// e.g. `input[0]` (left actuator) or `output[1]` (roll).
        field: &'static str,
    },
    /// The optimiser diverged (non-finite loss), e.g. with too large a learning rate.
    #[error("training diverged: non-finite loss at epoch {epoch}")]
    Diverged {
        /// Epoch (1-based) where it happened.
        epoch: usize,
    },
    /// The trained weights did not form a valid network (a bug, reported rather than hidden).
    #[error(transparent)]
    Network(#[from] NetworkError),
}

/// Reported after every epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainProgress {
    /// Epoch just finished, from 1.
    pub epoch: usize,
    /// [`TrainSettings::max_epochs`] (training may stop earlier).
    pub max_epochs: usize,
    /// Mean training loss L of the epoch's mini-batches, on normalised outputs.
    pub train_loss: f64,
    /// Validation RMSE over both joints, rad.
    pub validation_rmse: f64,
    /// Best validation RMSE so far, rad.
    pub best_validation_rmse: f64,
    /// Adam step size of the epoch's last step.
    pub learning_rate: f64,
}

/// Why the Adam phase ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// All `max_epochs` ran.
    MaxEpochs,
    /// `patience` epochs passed without a better validation RMSE.
    EarlyStopping,
}

/// Summary of a [`train`] run. Errors are those of the returned network (as folded for
/// evaluation), in radians, (pitch, roll).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Sample counts of the split.
    pub samples: SampleCounts,
    /// Adam epochs run.
    pub epochs: usize,
    /// Adam epoch of the best validation RMSE.
    pub best_epoch: usize,
    /// Why training stopped.
    pub stop: StopReason,
    /// Dead hidden units re-initialised during training.
    pub revived_units: usize,
    /// Training-split RMSE.
    pub train_rmse: [f64; 2],
    /// Validation-split RMSE.
    pub validation_rmse: [f64; 2],
    /// Validation-split largest absolute error.
    pub validation_max_error: [f64; 2],
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Fits a [`MappingNetwork`] to `samples` (module docs give the method).
///
/// `progress` is called after every epoch, e.g. to drive a progress bar.
///
/// # Errors
/// [`TrainError::Setting`] from [`TrainSettings::validate`], [`TrainError::NonFiniteSample`],
/// [`TrainError::TooFewSamples`], [`TrainError::ConstantData`], or [`TrainError::Diverged`].
pub fn train(
    samples: &[Sample],
    settings: &TrainSettings,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<(MappingNetwork, TrainReport), TrainError> {
    let started = Instant::now();
    settings.validate()?;
    if let Some(index) = samples
        .iter()
        .position(|s| !(s.psi.iter().chain(&s.q).all(|v| v.is_finite())))
    {
        let s = samples[index];
        return Err(TrainError::NonFiniteSample {
            index,
            psi: [s.psi[0], s.psi[1]],
            q: [s.q[0], s.q[1]],
        });
    }
    let validation = ((samples.len() as f64 * settings.validation_fraction).round() as usize)
        .max(1)
        .min(samples.len());
    let counts = SampleCounts {
        train: samples.len() - validation,
        validation,
    };
    if counts.train < MIN_TRAIN_SAMPLES {
        return Err(TrainError::TooFewSamples {
            samples: samples.len(),
            train: counts.train,
            validation: counts.validation,
        });
    }

    let mut rng = Pcg64::seed_from_u64(settings.seed);
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.shuffle(&mut rng);
    let (validation_idx, train_idx) = order.split_at(counts.validation);
    let scaling = Scaling::of(samples, train_idx)?;
    let train_set = Dataset::new(samples, train_idx, &scaling);
    let validation_set = Dataset::new(samples, validation_idx, &scaling);

    let mut architecture = vec![2];
    architecture.extend(&settings.hidden);
    architecture.push(2);
    let shape = Shape::new(&architecture);
    let params = shape.he_initialisation(&mut rng);

    let mut trainer = Trainer {
        shape,
        settings,
        train: train_set,
        validation: validation_set,
        scaling,
        rng,
    };
    let outcome = trainer.run(params, progress)?;

    let mut metadata = Metadata {
        seed: settings.seed,
        samples: counts,
        epochs: outcome.epochs,
        ..Metadata::default()
    };
    metadata.extra.insert(
        "trainer".into(),
        serde_json::json!({
            "crate": "ankle-mppi",
            "best_epoch": outcome.best_epoch,
            "stop": outcome.stop,
            "revived_units": outcome.revived,
            "settings": settings,
        }),
    );
    let weights = trainer.to_weights(&outcome.params, metadata);
    let provisional = MappingNetwork::new(weights)?;
    // The figures come from the network as it will be deployed (folded, possibly FMA).
    let train_errors = errors_at(&provisional, samples, train_idx);
    let validation_errors = errors_at(&provisional, samples, validation_idx);
    let seconds = started.elapsed().as_secs_f64();
    let mut weights = provisional.weights().clone();
    weights.metadata.validation_rmse = validation_errors.rmse;
    weights.metadata.validation_max_error = validation_errors.max;
    weights.metadata.training_seconds = seconds;
    let network = MappingNetwork::new(weights)?;
    let report = TrainReport {
        samples: counts,
        epochs: outcome.epochs,
        best_epoch: outcome.best_epoch,
        stop: outcome.stop,
        revived_units: outcome.revived,
        train_rmse: train_errors.rmse,
        validation_rmse: validation_errors.rmse,
        validation_max_error: validation_errors.max,
        seconds,
    };
    Ok((network, report))
}

/// RMSE and largest absolute error per joint, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Errors {
    /// Root mean squared error (pitch, roll).
    pub rmse: [f64; 2],
    /// Largest absolute error (pitch, roll).
    pub max: [f64; 2],
}

/// Errors of `network` on `samples`, e.g. a held-out test set.
pub fn evaluate(network: &MappingNetwork, samples: &[Sample]) -> Errors {
    let all: Vec<usize> = (0..samples.len()).collect();
    errors_at(network, samples, &all)
}

fn errors_at(network: &MappingNetwork, samples: &[Sample], indices: &[usize]) -> Errors {
    let mut sum = [0.0; 2];
    let mut max = [0.0_f64; 2];
    for &i in indices {
        let error = network.forward(samples[i].psi) - samples[i].q;
        for k in 0..2 {
            sum[k] += error[k] * error[k];
            max[k] = max[k].max(error[k].abs());
        }
    }
    let n = indices.len().max(1) as f64;
    Errors {
        rmse: sum.map(|s| (s / n).sqrt()),
        max,
    }
}

/// Means and standard deviations of the training split.
#[derive(Debug, Clone, Copy)]
struct Scaling {
    input_mean: [f64; 2],
    input_std: [f64; 2],
    output_mean: [f64; 2],
    output_std: [f64; 2],
}

impl Scaling {
    fn of(samples: &[Sample], indices: &[usize]) -> Result<Self, TrainError> {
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
struct Dataset {
    x: [Vec<f64>; 2],
    t: [Vec<f64>; 2],
}

impl Dataset {
    fn new(samples: &[Sample], indices: &[usize], s: &Scaling) -> Self {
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

    fn len(&self) -> usize {
        self.x[0].len()
    }
}

/// Where each layer's parameters sit in the flat parameter vector: `W_l` row-major
/// (outputs x inputs), then `b_l`.
#[derive(Debug, Clone)]
struct Shape {
    widths: Vec<usize>,
    weight_at: Vec<usize>,
    bias_at: Vec<usize>,
    len: usize,
}

impl Shape {
    fn new(widths: &[usize]) -> Self {
        let (mut weight_at, mut bias_at, mut len) = (Vec::new(), Vec::new(), 0);
        for pair in widths.windows(2) {
            weight_at.push(len);
            len += pair[0] * pair[1];
            bias_at.push(len);
            len += pair[1];
        }
        Self {
            widths: widths.to_vec(),
            weight_at,
            bias_at,
            len,
        }
    }

    fn layers(&self) -> usize {
        self.widths.len() - 1
    }

    fn he_initialisation(&self, rng: &mut Pcg64) -> Vec<f64> {
        let mut params = vec![0.0; self.len];
        for l in 0..self.layers() {
            let (inputs, outputs) = (self.widths[l], self.widths[l + 1]);
            let gain = if l + 1 < self.layers() { 2.0 } else { 1.0 };
            let scale = (gain / inputs as f64).sqrt();
            for w in &mut params[self.weight_at[l]..self.weight_at[l] + inputs * outputs] {
                let unit: f64 = StandardNormal.sample(rng);
                *w = scale * unit;
            }
        }
        params
    }
}

/// Per-batch buffers, allocated once: activations `h_l` and deltas, each `width x cols`
/// row-major with `cols` a multiple of [`CHUNK`].
struct Workspace {
    cols: usize,
    h: Vec<Vec<f64>>,
    delta: Vec<Vec<f64>>,
    target: [Vec<f64>; 2],
}

impl Workspace {
    fn new(shape: &Shape, cols: usize) -> Self {
        let cols = cols.div_ceil(CHUNK) * CHUNK;
        Self {
            cols,
            h: shape.widths.iter().map(|&n| vec![0.0; n * cols]).collect(),
            delta: shape.widths.iter().map(|&n| vec![0.0; n * cols]).collect(),
            target: [vec![0.0; cols], vec![0.0; cols]],
        }
    }

    /// Copies the samples of `set` at `indices` into the first columns of the input and
    /// target rows and zeroes the rest; returns how many were copied.
    fn load(&mut self, set: &Dataset, indices: impl Iterator<Item = usize>) -> usize {
        let cols = self.cols;
        let mut count = 0;
        for (p, i) in indices.enumerate() {
            self.h[0][p] = set.x[0][i];
            self.h[0][cols + p] = set.x[1][i];
            self.target[0][p] = set.t[0][i];
            self.target[1][p] = set.t[1][i];
            count = p + 1;
        }
        for p in count..cols {
            self.h[0][p] = 0.0;
            self.h[0][cols + p] = 0.0;
            self.target[0][p] = 0.0;
            self.target[1][p] = 0.0;
        }
        count
    }
}

/// The best parameters seen and where they came from.
struct Outcome {
    params: Vec<f64>,
    epochs: usize,
    best_epoch: usize,
    stop: StopReason,
    revived: usize,
}

struct Trainer<'a> {
    shape: Shape,
    settings: &'a TrainSettings,
    train: Dataset,
    validation: Dataset,
    scaling: Scaling,
    rng: Pcg64,
}

impl Trainer<'_> {
    fn run(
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
            if s.revive_dead_units && epoch <= revive_until {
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

    fn to_weights(&self, params: &[f64], metadata: Metadata) -> NetworkWeights {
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
            activation: ACTIVATION.to_owned(),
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
                z.max(0.0)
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

/// Forward pass over the loaded columns of `ws`: fills `ws.h[1..]`.
#[inline(always)]
fn forward<const FUSED: bool>(shape: &Shape, params: &[f64], ws: &mut Workspace) {
    let cols = ws.cols;
    for l in 0..shape.layers() {
        let (inputs, outputs) = (shape.widths[l], shape.widths[l + 1]);
        let w = &params[shape.weight_at[l]..shape.weight_at[l] + inputs * outputs];
        let b = &params[shape.bias_at[l]..shape.bias_at[l] + outputs];
        let relu = l + 1 < shape.layers();
        let (before, after) = ws.h.split_at_mut(l + 1);
        let (input, output) = (&before[l], &mut after[0]);
        for c in (0..cols).step_by(CHUNK) {
            for j in 0..outputs {
                let row = &w[j * inputs..(j + 1) * inputs];
                let mut acc = [b[j]; CHUNK];
                for (i, &wji) in row.iter().enumerate() {
                    let x = &input[i * cols + c..i * cols + c + CHUNK];
                    for k in 0..CHUNK {
                        acc[k] = madd::<FUSED, f64>(wji, x[k], acc[k]);
                    }
                }
                if relu {
                    acc = acc.map(|z| if z < 0.0 { 0.0 } else { z });
                }
                output[j * cols + c..j * cols + c + CHUNK].copy_from_slice(&acc);
            }
        }
    }
}

/// Loss L of the first `count` loaded columns (the module docs' equation); its gradient is
/// added to `grad`.
#[inline(always)]
fn loss_and_gradient<const FUSED: bool>(
    shape: &Shape,
    params: &[f64],
    ws: &mut Workspace,
    count: usize,
    grad: &mut [f64],
) -> f64 {
    forward::<FUSED>(shape, params, ws);
    let cols = ws.cols;
    let top = shape.layers();
    let scale = 1.0 / count as f64;
    let mut loss = 0.0;
    for k in 0..2 {
        for p in 0..cols {
            let d = if p < count {
                ws.h[top][k * cols + p] - ws.target[k][p]
            } else {
                0.0
            };
            loss += d * d;
            ws.delta[top][k * cols + p] = d * scale;
        }
    }

    for l in (0..top).rev() {
        let (inputs, outputs) = (shape.widths[l], shape.widths[l + 1]);
        let w_at = shape.weight_at[l];
        let b_at = shape.bias_at[l];
        let (delta_below, delta_above) = ws.delta.split_at_mut(l + 1);
        let delta = &delta_above[0];
        let input = &ws.h[l];
        // dL/dW_l = delta_l h_{l-1}^T and dL/db_l: sums over columns, in CHUNK lanes.
        for j in 0..outputs {
            let dj = &delta[j * cols..(j + 1) * cols];
            grad[b_at + j] += lane_sum::<FUSED>(dj, None);
            for i in 0..inputs {
                grad[w_at + j * inputs + i] +=
                    lane_sum::<FUSED>(dj, Some(&input[i * cols..(i + 1) * cols]));
            }
        }
        if l == 0 {
            break; // No delta is needed for the inputs.
        }
        // delta_{l-1} = (W_l^T delta_l) * [h_{l-1} > 0].
        let w = &params[w_at..w_at + inputs * outputs];
        let below = &mut delta_below[l];
        for c in (0..cols).step_by(CHUNK) {
            for i in 0..inputs {
                let mut acc = [0.0; CHUNK];
                for j in 0..outputs {
                    let wji = w[j * inputs + i];
                    let d = &delta[j * cols + c..j * cols + c + CHUNK];
                    for k in 0..CHUNK {
                        acc[k] = madd::<FUSED, f64>(wji, d[k], acc[k]);
                    }
                }
                let h = &input[i * cols + c..i * cols + c + CHUNK];
                for k in 0..CHUNK {
                    below[i * cols + c + k] = if h[k] > 0.0 { acc[k] } else { 0.0 };
                }
            }
        }
    }
    loss / (2 * count.max(1)) as f64
}

/// sum_p a[p] * b[p] (or sum_p a[p] without `b`) in CHUNK independent lanes, reduced in a
/// fixed order: vectorised and deterministic.
#[inline(always)]
fn lane_sum<const FUSED: bool>(a: &[f64], b: Option<&[f64]>) -> f64 {
    let mut acc = [0.0; CHUNK];
    match b {
        Some(b) => {
            for (x, y) in a.chunks_exact(CHUNK).zip(b.chunks_exact(CHUNK)) {
                for k in 0..CHUNK {
                    acc[k] = madd::<FUSED, f64>(x[k], y[k], acc[k]);
                }
            }
        }
        None => {
            for x in a.chunks_exact(CHUNK) {
                for k in 0..CHUNK {
                    acc[k] += x[k];
                }
            }
        }
    }
    acc.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth coupled map shaped like the ankle's (module docs of the crate give the real
    /// ranges): pitch follows the mean actuator angle through an asin-like curve, roll the
    /// difference through a saturating one, with cross terms, and both bend more toward the
    /// corners of the box.
    pub(crate) fn synthetic_ankle(psi: Vector2<f64>) -> Vector2<f64> {
        let (l, r) = (psi[0], psi[1]);
        let (s, d) = (0.5 * (l + r), 0.5 * (l - r));
        let pitch = (0.93 * s.sin() + 0.08 * d * d * (1.0 + s)).asin();
        let roll = (1.4 * d * (1.0 + 0.25 * s * s)).atan() * (1.0 - 0.12 * s) + 0.05 * s * d;
        Vector2::new(pitch, roll)
    }

    pub(crate) fn grid(n: usize) -> Vec<Sample> {
        let at = |k: usize| -0.85 + 1.5 * k as f64 / (n - 1) as f64;
        (0..n * n)
            .map(|k| {
                let psi = Vector2::new(at(k / n), at(k % n));
                Sample {
                    psi,
                    q: synthetic_ankle(psi),
                }
            })
            .collect()
    }

    pub(crate) fn random_samples(n: usize, seed: u64) -> Vec<Sample> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let psi =
                    Vector2::new(rng.random_range(-0.85..0.65), rng.random_range(-0.85..0.65));
                Sample {
                    psi,
                    q: synthetic_ankle(psi),
                }
            })
            .collect()
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let samples = random_samples(40, 1);
        let indices: Vec<usize> = (0..40).collect();
        let scaling = Scaling::of(&samples, &indices).unwrap();
        let set = Dataset::new(&samples, &indices, &scaling);
        let shape = Shape::new(&[2, 7, 5, 2]);
        let mut rng = Pcg64::seed_from_u64(2);
        let mut params = shape.he_initialisation(&mut rng);
        for b in 0..shape.layers() {
            for v in &mut params[shape.bias_at[b]..shape.bias_at[b] + shape.widths[b + 1]] {
                *v = 0.1 * rng.random_range(-1.0..1.0);
            }
        }
        let mut ws = Workspace::new(&shape, 40);
        let loss_at = |p: &[f64], ws: &mut Workspace, grad: &mut [f64]| {
            let count = ws.load(&set, 0..40);
            grad.fill(0.0);
            loss_and_gradient::<false>(&shape, p, ws, count, grad)
        };
        let mut grad = vec![0.0; shape.len];
        loss_at(&params, &mut ws, &mut grad);
        let mut scratch = vec![0.0; shape.len];
        let step = 1e-6;
        for k in 0..shape.len {
            let mut plus = params.clone();
            plus[k] += step;
            let mut minus = params.clone();
            minus[k] -= step;
            let numeric = (loss_at(&plus, &mut ws, &mut scratch)
                - loss_at(&minus, &mut ws, &mut scratch))
                / (2.0 * step);
            // Central differences: O(step^2) truncation plus rounding eps * L / step ~ 1e-10;
            // a ReLU kink crossed within +-step would show as a large outlier.
            assert!(
                (numeric - grad[k]).abs() < 1e-7 * (1.0 + grad[k].abs()),
                "parameter {k}: analytic {} numeric {numeric}",
                grad[k]
            );
        }
    }

    fn quick_settings() -> TrainSettings {
        TrainSettings {
            max_epochs: 400,
            ..TrainSettings::default()
        }
    }

    #[test]
    fn trained_network_meets_the_paper_accuracy_on_held_out_data() {
        let samples = grid(80);
        let mut reports = 0;
        let (network, report) = train(&samples, &quick_settings(), &mut |_| reports += 1).unwrap();
        assert!(reports >= 2);
        let held_out = evaluate(&network, &random_samples(5000, 99));
        eprintln!("{report:?}\nheld out {held_out:?}");
        // The paper's Sec. IV-A figures for its network on simulator data.
        for k in 0..2 {
            assert!(held_out.rmse[k] < 0.0036, "RMSE {:?}", held_out.rmse);
            assert!(held_out.max[k] < 0.0128, "max {:?}", held_out.max);
        }
        let metadata = network.metadata();
        assert_eq!(metadata.samples, report.samples);
        assert_eq!(metadata.validation_rmse, report.validation_rmse);
        assert_eq!(
            metadata.samples.train + metadata.samples.validation,
            samples.len()
        );
    }

    #[test]
    fn early_stopping_returns_the_best_validation_weights() {
        let samples = random_samples(800, 8);
        // A large constant step makes the validation error jump about, so patience 2 ends the
        // run long before max_epochs.
        let settings = TrainSettings {
            max_epochs: 200,
            learning_rate: 0.05,
            schedule: LearningRateSchedule::Constant,
            patience: 2,
            ..TrainSettings::default()
        };
        let mut history = Vec::new();
        let (network, report) = train(&samples, &settings, &mut |p| history.push(p)).unwrap();
        assert_eq!(report.stop, StopReason::EarlyStopping);
        assert_eq!(history.len(), report.epochs);
        assert!(report.epochs < settings.max_epochs);
        assert_eq!(report.epochs - report.best_epoch, settings.patience);
        assert!(history.iter().enumerate().all(|(k, p)| p.epoch == k + 1));
        let best = history[report.best_epoch - 1];
        assert_eq!(best.validation_rmse, best.best_validation_rmse);
        // The returned network is the best epoch's: its validation RMSE over both joints is
        // the one reported then, up to the rounding of the folded evaluation.
        let [pitch, roll] = network.metadata().validation_rmse;
        let combined = ((pitch * pitch + roll * roll) / 2.0).sqrt();
        assert!(
            (combined - best.validation_rmse).abs() < 1e-12,
            "{combined} vs {best:?}"
        );
    }

    #[test]
    fn same_seed_gives_identical_weights() {
        let samples = random_samples(600, 3);
        let settings = TrainSettings {
            max_epochs: 5,
            seed: 11,
            ..TrainSettings::default()
        };
        let (a, _) = train(&samples, &settings, &mut |_| {}).unwrap();
        let (b, _) = train(&samples, &settings, &mut |_| {}).unwrap();
        assert_eq!(a.weights().layers, b.weights().layers);
        assert_eq!(a.weights().input_mean, b.weights().input_mean);
        let other = TrainSettings {
            seed: 12,
            ..settings
        };
        let (c, _) = train(&samples, &other, &mut |_| {}).unwrap();
        assert_ne!(a.weights().layers, c.weights().layers);
    }

    #[test]
    fn bad_settings_name_the_field() {
        type Edit = fn(&mut TrainSettings);
        let cases: [(&str, Edit); 9] = [
            ("batch_size", |s| s.batch_size = 0),
            ("max_epochs", |s| s.max_epochs = 0),
            ("validation_fraction", |s| s.validation_fraction = 0.0),
            ("validation_fraction", |s| s.validation_fraction = 1.0),
            ("learning_rate", |s| s.learning_rate = f64::NAN),
            ("final_learning_rate", |s| s.final_learning_rate = 1.0),
            ("patience", |s| s.patience = 0),
            ("hidden", |s| s.hidden = vec![32, 0]),
            ("hidden", |s| s.hidden = vec![MAX_WIDTH + 1]),
        ];
        for (name, edit) in cases {
            let mut settings = TrainSettings::default();
            edit(&mut settings);
            let error = settings.validate().unwrap_err();
            assert!(
                matches!(error, TrainError::Setting { field, .. } if field == name),
                "{error:?}"
            );
            assert!(error.to_string().contains(name), "{error}");
        }
        assert!(TrainSettings::default().validate().is_ok());
    }

    #[test]
    fn settings_load_from_toml_with_defaults() {
        let settings: TrainSettings = toml::from_str("hidden = [8]\nseed = 4").unwrap();
        assert_eq!(settings.hidden, vec![8]);
        assert_eq!(settings.seed, 4);
        assert_eq!(settings.batch_size, TrainSettings::default().batch_size);
        assert!(toml::from_str::<TrainSettings>("batch = 3").is_err());
    }

    #[test]
    fn bad_samples_are_refused() {
        let mut samples = random_samples(50, 4);
        samples[17].q[1] = f64::NAN;
        let error = train(&samples, &TrainSettings::default(), &mut |_| {}).unwrap_err();
        assert!(
            matches!(error, TrainError::NonFiniteSample { index: 17, .. }),
            "{error:?}"
        );

        let error = train(&[], &TrainSettings::default(), &mut |_| {}).unwrap_err();
        assert!(
            matches!(error, TrainError::TooFewSamples { samples: 0, .. }),
            "{error:?}"
        );
        let error = train(
            &random_samples(5, 5),
            &TrainSettings::default(),
            &mut |_| {},
        )
        .unwrap_err();
        assert!(
            matches!(error, TrainError::TooFewSamples { samples: 5, .. }),
            "{error:?}"
        );

        let mut flat = random_samples(50, 6);
        flat.iter_mut().for_each(|s| s.psi[1] = 0.3);
        let error = train(&flat, &TrainSettings::default(), &mut |_| {}).unwrap_err();
        assert!(
            matches!(error, TrainError::ConstantData { .. }),
            "{error:?}"
        );
        assert!(error.to_string().contains("right actuator"), "{error}");

        let settings = TrainSettings {
            batch_size: 0,
            ..TrainSettings::default()
        };
        let error = train(&random_samples(50, 7), &settings, &mut |_| {}).unwrap_err();
        assert!(matches!(
            error,
            TrainError::Setting {
                field: "batch_size",
                ..
            }
        ));
    }
}
