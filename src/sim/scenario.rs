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
//! enforce_deadline = false     # optional: true enforces MPPI's wall-clock deadline offline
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
//! [[controller]]               # one table per controller, run side by side
//! kind = "mppi"                # a kind of the registry (crate::control::registry)
//! name = "mppi"                # optional, default the kind; unique in the file
//! temperature = 0.1            # that kind's settings (MppiSettings), defaults otherwise
//!
//! [[controller]]
//! kind = "pd"                  # PdSettings: kp, kd
//!
//! [plant]                      # optional: the robot as it really is (crate::plant::spec)
//! profile = "hardware"         # "ideal" (default) or "hardware", then any key overridden:
//! [plant.sensor]
//! delay_ticks = 2
//!
//! [[faults]]                   # optional, one table per fault (crate::plant::faults)
//! kind = "encoder_dropout"
//! motor = "left"
//! start_s = 1.5
//! duration_s = 0.05
//! ```
//!
//! Unknown keys and bad values are refused with a message that names the key.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;
use serde::Deserialize;

use crate::control::JointLimits;
use crate::control::registry::ControllerSpec;
use crate::plant::faults::FaultSpec;
use crate::plant::kinematics::AnkleGeometry;
use crate::plant::manifest::RobotGains;
use crate::plant::profile::PlantTable;
use crate::sim::reference::{Reference, ReferenceError, ReferenceSpec};

/// The shortest run a scenario may ask for, s: 100 ticks at 1 kHz.
pub const MIN_DURATION_S: f64 = 0.1;
/// The longest, s: ten minutes of simulated time.
pub const MAX_DURATION_S: f64 = 600.0;
/// The least of the run a reference's event must leave after it, s: 50 ticks at 1 kHz. The
/// metrics of the response (settling, overshoot, RMSE, the step's band) are measured from the
/// event to the end; an event inside the last tick was reported as settled in 0 ms with no
/// overshoot and no error. The fastest committed step settles in about 30 ms (MPPI's R table,
/// `src/control/mppi/settings.rs`), so 50 ms can show a response at all.
pub const MIN_AFTER_EVENT_S: f64 = 0.05;
/// The trace's memory per tick and controller, bytes (about 30 numbers).
const TRACE_BYTES_PER_TICK: f64 = 240.0;

/// Which actuator-joint mapping the controllers use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MappingKind {
    /// The 2-32-16-2 network of the paper (`assets/mapping_nn.json`).
    #[default]
    Network,
    /// The exact Newton-Raphson forward map (the paper's reference \[2\]).
    Exact,
}

/// A scenario as read from its file. Build it with [`Scenario::load`] or [`Scenario::parse`],
/// which check every key.
#[derive(Clone, PartialEq)]
pub struct Scenario {
    /// Short name; results go to `results/<name>/`.
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Seed of every random draw (MPPI's perturbations).
    pub seed: u64,
    /// The mapping every controller uses.
    pub mapping: MappingKind,
    /// The network weights file, for `mapping = "network"`.
    pub weights: Option<PathBuf>,
    /// The robot it runs on (`robot = "NAME|PATH"`, [`crate::plant::manifest`]); None: the
    /// command's `--robot` or `--model`, else today's ankle.
    pub robot: Option<String>,
    /// The controllers to run, in the file's order, names unique.
    pub controllers: Vec<ControllerSpec>,
    /// The joint reference.
    pub reference: ReferenceSpec,
    /// Joint limits for the controllers (and the violation metrics).
    pub limits: Option<JointLimits>,
    /// Enforce the controllers' wall-clock deadlines in an offline run too (MPPI's 0.85 ms
    /// timeout), as `run --realtime` does. Default false: offline every rollout is computed,
    /// so the traces do not depend on the machine's load.
    pub enforce_deadline: bool,
    /// The robot as it really is (`[plant]`: a profile, sensor, actuator, mechanism and
    /// disturbance effects, [`crate::plant::spec`]); the ideal plant by default.
    pub plant: PlantTable,
    /// The faults injected (`[[faults]]`, [`crate::plant::faults`]); none by default.
    pub faults: Vec<FaultSpec>,
}

impl std::fmt::Debug for Scenario {
    /// Every field in order, as `derive(Debug)` writes them, but `robot` only when set: a
    /// sweep's grid identity hashes this text (`Sweep::grid_hash`), so a scenario that names
    /// no robot keeps the identity it had before the key existed (the committed sweeps'
    /// files stay byte-identical), and the robot's model is in that identity by content.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("Scenario");
        d.field("name", &self.name)
            .field("description", &self.description)
            .field("duration_s", &self.duration_s)
            .field("seed", &self.seed)
            .field("mapping", &self.mapping)
            .field("weights", &self.weights);
        if let Some(robot) = &self.robot {
            d.field("robot", robot);
        }
        d.field("controllers", &self.controllers)
            .field("reference", &self.reference)
            .field("limits", &self.limits)
            .field("enforce_deadline", &self.enforce_deadline)
            .field("plant", &self.plant)
            .field("faults", &self.faults)
            .finish()
    }
}

/// The file's shape. The old `controllers = [...]` list with `[mppi]` / `[pd]` tables is read
/// only to refuse it with the new form.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    duration_s: f64,
    seed: u64,
    #[serde(default)]
    mapping: MappingKind,
    #[serde(default)]
    weights: Option<PathBuf>,
    #[serde(default)]
    robot: Option<String>,
    #[serde(default)]
    controller: Vec<toml::Table>,
    reference: ReferenceSpec,
    #[serde(default)]
    limits: Option<JointLimits>,
    #[serde(default)]
    enforce_deadline: bool,
    #[serde(default)]
    plant: toml::Table,
    #[serde(default)]
    faults: Vec<toml::Table>,
    controllers: Option<toml::Value>,
    mppi: Option<toml::Value>,
    pd: Option<toml::Value>,
}

/// What the refusal of the old controller keys shows.
const NEW_CONTROLLER_FORM: &str = "controllers are now listed as tables, one per controller, \
each with a `kind`, an optional unique `name` and that kind's settings, e.g.\n\
  [[controller]]\n  kind = \"mppi\"\n  temperature = 0.1\n\n  [[controller]]\n  kind = \"pd\"";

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
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        for (key, given) in [
            ("controllers", file.controllers.is_some()),
            ("[mppi]", file.mppi.is_some()),
            ("[pd]", file.pd.is_some()),
        ] {
            if given {
                return Err(invalid(format!(
                    "`{key}` is the old form: {NEW_CONTROLLER_FORM}"
                )));
            }
        }
        if file.controller.is_empty() {
            return Err(invalid(format!("no controller: {NEW_CONTROLLER_FORM}")));
        }
        let mut controllers: Vec<ControllerSpec> = Vec::new();
        for (i, table) in file.controller.into_iter().enumerate() {
            let spec = ControllerSpec::from_table(table)
                .map_err(|e| invalid(format!("controller {}: {e}", i + 1)))?;
            if controllers.iter().any(|c| c.name == spec.name) {
                return Err(invalid(format!(
                    "controller {}: the name '{}' is taken; give each controller a unique `name`",
                    i + 1,
                    spec.name
                )));
            }
            controllers.push(spec);
        }
        for stage in ["sensor", "actuator"] {
            if matches!(file.plant.get(stage), Some(toml::Value::Array(_))) {
                return Err(invalid(format!(
                    "[[plant.{stage}]] lists of effects are now one [plant.{stage}] table of \
                     named keys, e.g.\n  [plant.sensor]\n  offset_rad = [0.002, 0.0]\n  \
                     noise_rad = 0.0002\n(see src/plant/spec.rs for every key)"
                )));
            }
        }
        let plant = PlantTable::new(file.plant).map_err(|e| invalid(e.to_string()))?;
        let mut faults = Vec::new();
        for (i, table) in file.faults.into_iter().enumerate() {
            // The range check against the run needs a valid duration: that check comes below.
            let run = if file.duration_s.is_finite() {
                file.duration_s
            } else {
                MAX_DURATION_S
            };
            faults.push(
                FaultSpec::from_table(table, run)
                    .map_err(|e| invalid(format!("[[faults]] {}: {e}", i + 1)))?,
            );
        }
        let scenario = Scenario {
            name: file.name,
            description: file.description,
            duration_s: file.duration_s,
            seed: file.seed,
            mapping: file.mapping,
            weights: file.weights,
            robot: file.robot,
            controllers,
            reference: file.reference,
            limits: file.limits,
            enforce_deadline: file.enforce_deadline,
            plant,
            faults,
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
        if !(scenario.duration_s.is_finite()
            && (MIN_DURATION_S..=MAX_DURATION_S).contains(&scenario.duration_s))
        {
            return Err(invalid(format!(
                "duration_s = {} is out of range: it must be {MIN_DURATION_S} to {MAX_DURATION_S} s \
                 (shorter leaves no window for the metrics; longer keeps {:.0} MB of trace per \
                 controller in memory at 1 kHz)",
                scenario.duration_s,
                MAX_DURATION_S * 1000.0 * TRACE_BYTES_PER_TICK / 1e6
            )));
        }
        for (i, p) in scenario.plant.spec().disturbance.push.iter().enumerate() {
            if p.time_s >= scenario.duration_s {
                return Err(invalid(format!(
                    "[[plant.disturbance.push]] {}: time_s = {} is not inside the run (0 to {} \
                     s): the push would never happen (as a fault there is refused)",
                    i + 1,
                    p.time_s,
                    scenario.duration_s
                )));
            }
        }
        let reference = Reference::new(scenario.reference.clone())
            .map_err(|e: ReferenceError| invalid(e.to_string()))?;
        let event = reference.event_time();
        if event < 0.0 {
            return Err(invalid(format!(
                "the reference's event at t = {event} s ({}) is before the run starts (t = 0): \
                 the metrics are measured from the event, so they would count time the run does \
                 not have; give it a time >= 0",
                reference.event_key()
            )));
        }
        if event >= scenario.duration_s {
            return Err(invalid(format!(
                "the reference's event at t = {event} s is not inside the run (duration_s = {} s): \
                 nothing would happen in it",
                scenario.duration_s
            )));
        }
        // 1 ns of slack: 0.95 s in a 1 s run leaves 0.05 s, whatever the rounding.
        if event > scenario.duration_s - MIN_AFTER_EVENT_S + 1e-9 {
            return Err(invalid(format!(
                "the reference's event at t = {event} s ({}) leaves {:.4} s of the run \
                 (duration_s = {} s); it must leave at least {MIN_AFTER_EVENT_S} s (50 ticks): \
                 the settling time, overshoot and RMSE are measured after the event, and with \
                 less they report a response that was never seen",
                reference.event_key(),
                scenario.duration_s - event,
                scenario.duration_s
            )));
        }
        Ok((scenario, reference))
    }

    /// The controllers' names, comma-separated, for messages.
    pub fn controller_names(&self) -> String {
        let names: Vec<&str> = self.controllers.iter().map(|c| c.name.as_str()).collect();
        names.join(", ")
    }

    /// The scenario with the robot's own gains ([`RobotGains`], its manifest's `[gains]`) in
    /// every controller setting the scenario leaves at its kind's default
    /// ([`ControllerSpec::with_robot_gains`]); no gains: unchanged.
    ///
    /// # Errors
    /// A gain a controller's kind refuses, naming the controller.
    pub fn with_robot_gains(mut self, gains: &RobotGains) -> Result<Self, String> {
        if gains.is_empty() {
            return Ok(self);
        }
        for c in &mut self.controllers {
            *c = c.with_robot_gains(gains).map_err(|e| e.to_string())?;
        }
        Ok(self)
    }

    /// Sets one setting by its path: `controller.setting` (a controller's name in this
    /// scenario, then a key of its kind), checked by the controller's kind in the registry,
    /// or `plant.key...` (a key of the `[plant]` table, e.g. `plant.sensor.delay_ticks` or
    /// `plant.profile`), checked with the whole table, or `mapping` (`"network"` or
    /// `"exact"`): the same checks a scenario file and a sweep axis get.
    ///
    /// # Errors
    /// A path that names no controller (listing them) or a setting the kind refuses.
    pub fn set(&mut self, path: &str, value: toml::Value) -> Result<(), String> {
        if let Some(key) = path.strip_prefix("plant.") {
            return self.plant.set(key, value).map_err(|e| e.to_string());
        }
        if path == "mapping" {
            self.mapping = value.clone().try_into().map_err(|_| {
                format!("mapping = {value} is not a mapping (one of: network, exact)")
            })?;
            return Ok(());
        }
        let Some((name, key)) = path.split_once('.') else {
            return Err(format!(
                "setting path '{path}' must be controller.setting, e.g. mppi.temperature"
            ));
        };
        if key == "seed" {
            return Err(format!(
                "{path}: `seed` is not a controller setting: the scenario's top-level `seed` \
                 (`run --seed N`) seeds every controller"
            ));
        }
        let names = self.controller_names();
        let Some(c) = self.controllers.iter_mut().find(|c| c.name == name) else {
            return Err(format!(
                "setting path '{path}': scenario '{}' has no controller named '{name}' (its \
                 controllers: {names})",
                self.name
            ));
        };
        *c = c.with_setting(key, &value).map_err(|e| e.to_string())?;
        Ok(())
    }

    /// Checks that the reference can be followed at the control rate: a sine below half of it
    /// (the Nyquist frequency; `dt` is the plant's timestep).
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the frequency and the bound.
    pub fn check_rate(
        &self,
        reference: &Reference,
        dt: f64,
        path: &Path,
    ) -> Result<(), ScenarioError> {
        if let crate::sim::reference::ReferenceSpec::Sine { frequency_hz, .. } = reference.spec() {
            let nyquist = 0.5 / dt;
            if let Some(f) = frequency_hz.iter().find(|f| **f >= nyquist) {
                return Err(ScenarioError::Invalid {
                    path: path.to_path_buf(),
                    message: format!(
                        "the sine's frequency {f} Hz is not below half the control rate \
                         ({nyquist} Hz at a {} ms timestep): sampled at that rate it is another \
                         signal",
                        dt * 1e3
                    ),
                });
            }
        }
        Ok(())
    }

    /// Checks that the joint limits hold the pose the foot starts from (`start`, the plant's
    /// (pitch, roll) at rest before the run): limits that exclude it would have every
    /// limit-aware controller start in violation, and the violation metrics count it.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the joint, the start and the limit.
    pub fn check_start(&self, start: Vector2<f64>, path: &Path) -> Result<(), ScenarioError> {
        let Some(l) = &self.limits else {
            return Ok(());
        };
        for (k, joint) in ["pitch", "roll"].into_iter().enumerate() {
            let (lo, hi) = (l.lower()[k], l.upper()[k]);
            if start[k] < lo || start[k] > hi {
                return Err(ScenarioError::Invalid {
                    path: path.to_path_buf(),
                    message: format!(
                        "the limits exclude the start pose: the foot starts at {joint} = \
                         {:.4} rad, outside [{lo}, {hi}] rad; move the limit past the start",
                        start[k]
                    ),
                });
            }
        }
        Ok(())
    }

    /// Checks that the reference stays inside the ankle's joint range (and so can be reached)
    /// over the whole run, by its exact extremes ([`Reference::extrema`]): a 100 Hz sine, or a
    /// spline through knots 5 ms apart, is judged by its peaks, not by samples that miss them.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the time and the joint.
    pub fn check_reachable(
        &self,
        reference: &Reference,
        geometry: &AnkleGeometry,
        path: &Path,
    ) -> Result<(), ScenarioError> {
        let extrema = reference.extrema(0.0, self.duration_s);
        for (k, joint) in ["pitch", "roll"].into_iter().enumerate() {
            let [lo, hi] = geometry.joint_range[k];
            for (t, q) in extrema[k] {
                if q < lo || q > hi {
                    return Err(ScenarioError::Invalid {
                        path: path.to_path_buf(),
                        message: format!(
                            "the reference is unreachable: at t = {t:.4} s it asks {joint} = \
                             {q:.3} rad, outside the ankle's range [{lo:.3}, {hi:.3}] rad"
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}
