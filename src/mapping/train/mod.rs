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
//! With `h_0 = x`, `z_l = W_l h_{l-1} + b_l`, `h_l = sigma(z_l)` (ReLU or tanh,
//! [`TrainSettings::activation`]) and the linear output `y = z_L`:
//!
//! ```text
//! delta_L     = (y - t) / |B|
//! dL/dW_l     = delta_l h_{l-1}^T,      dL/db_l = sum_p delta_l
//! delta_{l-1} = (W_l^T delta_l) * sigma'(z_{l-1})    ([z > 0] for ReLU, 1 - h^2 for tanh)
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
//! `N(0, 1 / fan_in)` for tanh layers and the linear output layer, biases 0. Dead-unit
//! revival applies to ReLU only: a tanh unit's gradient never vanishes for all samples. Every random draw (split,
//! initialisation, batch order) comes from one PCG-64 generator seeded with
//! [`TrainSettings::seed`], and every sum runs in a fixed order, so the same seed and data give
//! bit-identical weights on one machine (see [`crate::mapping::network`] on FMA across machines).
//!
//! # Modules
//!
//! | module | owns |
//! |---|---|
//! | `settings` | [`TrainSettings`], their defaults and checks, [`LearningRateSchedule`] |
//! | `data` | the split's normalisation and the normalised samples |
//! | `backprop` | the flat parameter vector, the forward pass and the gradient over a batch |
//! | `adam` | the epoch loop: Adam steps, validation, early stopping, dead-unit revival |
//!
//! All are private; what they define for users is re-exported here.

mod adam;
mod backprop;
mod data;
mod schedule;

use std::time::Instant;

use nalgebra::Vector2;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::mapping::network::{MappingNetwork, Metadata, NetworkError, SampleCounts};

pub use schedule::{LearningRateSchedule, TrainSettings};

use adam::Trainer;
use backprop::Shape;
use data::{Dataset, Scaling};

/// Fewest samples [`train`] accepts in the training split (at least this many are needed to
/// estimate a mean and a spread per coordinate with any meaning).
pub const MIN_TRAIN_SAMPLES: usize = 8;

/// The fewest samples [`train`] accepts with `validation_fraction` held out: the split must
/// leave [`MIN_TRAIN_SAMPLES`] for training and one for validation (9 at the default 0.15).
pub fn fewest_samples(validation_fraction: f64) -> usize {
    (MIN_TRAIN_SAMPLES + 1..)
        .find(|&n| {
            let validation = ((n as f64 * validation_fraction).round() as usize)
                .max(1)
                .min(n);
            n - validation >= MIN_TRAIN_SAMPLES
        })
        .expect("a fraction below 1 leaves enough of a large set")
}

/// One actuator-joint pair, in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Actuator angles (left, right).
    pub psi: Vector2<f64>,
    /// Joint angles (pitch, roll).
    pub q: Vector2<f64>,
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
    let shape = Shape::new(&architecture, settings.activation);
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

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
