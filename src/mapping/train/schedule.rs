//! The settings of [`train`](super::train): their defaults, which are the paper's network and
//! the schedule the committed weights were trained with, and their checks.

use serde::{Deserialize, Serialize};

use super::TrainError;
use crate::mapping::network::{Activation, MAX_WIDTH};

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

/// Settings of [`train`](super::train); every field has a default (serde fills missing ones).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainSettings {
    /// Hidden layer widths. Default `[32, 16]`, the paper's (Sec. III-B).
    pub hidden: Vec<usize>,
    /// Hidden-layer activation. Default [`Activation::Relu`], the paper's.
    pub activation: Activation,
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
            activation: Activation::Relu,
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
