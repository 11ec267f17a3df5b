//! Scenario files (`scenarios/*.toml`): the paper's experiments of Sec. IV-B as data.
//!
//! A scenario names the reference, the joint limits, the controllers and their settings, the
//! mapping, the duration and the seed:
//!
//! ```toml
//! name = "step"
//! description = "0.2 rad step in pitch and roll (Fig. 4)"
//! duration_s = 10.0
//! seed = 1
//! mapping = "network"          # or "exact"
//! controllers = ["mppi", "pd"]
//!
//! [reference]
//! kind = "step"                # step | spline | sine
//! start = [0.0, 0.0]           # (pitch, roll), rad
//! target = [0.2, 0.2]
//! time_s = 8.0
//!
//! [limits]                     # optional: joint limits for the cost of Eq. (6)
//! lower = [-0.5, -0.5]
//! upper = [0.21, 0.21]
//!
//! [mppi]                       # optional: overrides of the MPPI settings
//! temperature = 0.1
//!
//! [pd]                         # optional: overrides of the PD gains
//! ```
//!
//! Unknown keys and bad values are refused with a message that names the key.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;
use serde::Deserialize;

use crate::control::JointLimits;
use crate::control::mppi::MppiSettings;
use crate::control::pd::PdSettings;
use crate::plant::kinematics::AnkleGeometry;
use crate::sim::reference::{Reference, ReferenceError, ReferenceSpec};

/// Which actuator-joint mapping the controllers use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MappingKind {
    /// The 2-32-16-2 network of the paper (`assets/mapping_nn.json`).
    #[default]
    Network,
    /// The exact Newton-Raphson forward map (the paper's reference [2]).
    Exact,
}

/// Which controllers run, side by side on the same plant and reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The MPPI actuation controller (Algorithm 1).
    Mppi,
    /// The Jacobian-transpose PD baseline (Eq. 9).
    Pd,
}

impl ControllerKind {
    /// The name used in file names and column names.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mppi => "mppi",
            Self::Pd => "pd",
        }
    }
}

fn default_controllers() -> Vec<ControllerKind> {
    vec![ControllerKind::Mppi, ControllerKind::Pd]
}

/// A scenario as read from its file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name; results go to `results/<name>/`.
    pub name: String,
    /// One line for people.
    #[serde(default)]
    pub description: String,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Seed of every random draw (MPPI's perturbations).
    pub seed: u64,
    /// The mapping both controllers use.
    #[serde(default)]
    pub mapping: MappingKind,
    /// The network weights file, for `mapping = "network"`.
    #[serde(default)]
    pub weights: Option<PathBuf>,
    /// The controllers to run.
    #[serde(default = "default_controllers")]
    pub controllers: Vec<ControllerKind>,
    /// The joint reference.
    pub reference: ReferenceSpec,
    /// Joint limits for the controllers (and the violation metrics).
    #[serde(default)]
    pub limits: Option<JointLimits>,
    /// MPPI settings (defaults: the paper's).
    #[serde(default)]
    pub mppi: MppiSettings,
    /// PD settings.
    #[serde(default)]
    pub pd: PdSettings,
}

/// Errors in a scenario file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("cannot read scenario {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, a missing key or a value of the wrong type.
    #[error("scenario {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// toml's message, which names the key and the line.
        message: String,
    },
    /// A value is out of range.
    #[error("scenario {path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
}

impl Scenario {
    /// Reads and checks a scenario file.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file and the key.
    pub fn load(path: impl AsRef<Path>) -> Result<(Self, Reference), ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks scenario text; `path` is for messages.
    ///
    /// # Errors
    /// As for [`Scenario::load`].
    pub fn parse(text: &str, path: &Path) -> Result<(Self, Reference), ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if scenario.name.is_empty()
            || !scenario
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(invalid(format!(
                "name '{}' must be non-empty letters, digits, '_' or '-' (it names the results folder)",
                scenario.name
            )));
        }
        if !(scenario.duration_s.is_finite() && scenario.duration_s > 0.0) {
            return Err(invalid(format!(
                "duration_s must be positive, got {}",
                scenario.duration_s
            )));
        }
        if scenario.controllers.is_empty() {
            return Err(invalid(
                "controllers must name at least one controller".into(),
            ));
        }
        scenario
            .mppi
            .validate()
            .map_err(|e| invalid(format!("mppi: {e}")))?;
        scenario
            .pd
            .validate()
            .map_err(|e| invalid(format!("pd: {e}")))?;
        let reference = Reference::new(scenario.reference.clone())
            .map_err(|e: ReferenceError| invalid(e.to_string()))?;
        Ok((scenario, reference))
    }

    /// Checks that the reference stays inside the ankle's joint range (and so can be reached),
    /// sampled every 10 ms of the run.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the time and the joint.
    pub fn check_reachable(
        &self,
        reference: &Reference,
        geometry: &AnkleGeometry,
        path: &Path,
    ) -> Result<(), ScenarioError> {
        let n = (self.duration_s / 0.01).ceil() as usize;
        for i in 0..=n {
            let t = (i as f64 * 0.01).min(self.duration_s);
            let q: Vector2<f64> = reference.at(t).0;
            for (k, joint) in ["pitch", "roll"].into_iter().enumerate() {
                let [lo, hi] = geometry.joint_range[k];
                if q[k] < lo || q[k] > hi {
                    return Err(ScenarioError::Invalid {
                        path: path.to_path_buf(),
                        message: format!(
                            "the reference is unreachable: at t = {t:.2} s it asks {joint} = {:.3} rad, outside the ankle's range [{lo:.3}, {hi:.3}] rad",
                            q[k]
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}
