//! The robot manifest: which MJCF file is the ankle, and which of its joints, actuators,
//! sensors, equalities and sites play which part (`assets/robots/<name>/robot.toml`).
//!
//! Every stage of the pipeline finds the ankle's objects through a [`RobotNames`]: the plant
//! ([`crate::plant::Plant`]), the exact kinematics ([`crate::plant::kinematics`]), the model
//! variant and the renderer's rig. A plain MJCF path (`--model`) gets the default robot's
//! names ([`RobotManifest::bundled`], today's `assets/ankle_fourbar.xml`); a manifest
//! (`--robot NAME|PATH`, or a scenario's `robot = "..."`) brings its own.
//!
//! ```toml
//! name = "my_ankle"
//! model = "my_ankle.xml"                    # relative to this file
//! joints = ["ankle_pitch", "ankle_roll"]    # the passive hinges: (pitch, roll)
//! motors = ["motor_left", "motor_right"]    # the crank hinges: (left, right)
//! actuators = ["act_left", "act_right"]     # plain torque motors on them
//! loops = ["loop_left", "loop_right"]       # the <connect> equalities closing the rods
//! sensors = "joint_state"                   # or a [sensors] table of sensor names
//! [kinematics]                              # the exact map's points, (left, right)
//! rod_balls = ["rod_left_ball", "rod_right_ball"]   # ball joints at the crank tips
//! rod_ends = ["rod_end_left", "rod_end_right"]      # sites at the rods' lower ends
//! foot_balls = ["foot_ball_left", "foot_ball_right"] # sites of the ball points on the foot
//! [limits]                                  # optional: override the model's ranges
//! roll_rad = [-0.3, 0.3]
//! ```
//!
//! `sensors = "joint_state"` reads the motors' and joints' positions and velocities from the
//! state with the same one tick of latency as MuJoCo's sensors have (they are computed at the
//! start of a step: [`crate::plant::Plant::measure`]).

use std::path::{Component, Path, PathBuf};

use serde::Deserialize;

/// Where the committed robots live, one folder each with its `robot.toml`.
pub const ROBOTS_DIR: &str = "assets/robots";
/// The manifest's file name inside a robot's folder.
pub const MANIFEST_FILE: &str = "robot.toml";
/// The default robot's name: today's ankle, `assets/ankle_fourbar.xml`.
pub const DEFAULT_ROBOT: &str = "ankle_fourbar";
/// The default robot's manifest, where [`RobotManifest::bundled`] pretends it was read from.
pub const BUNDLED_MANIFEST_PATH: &str = "assets/robots/ankle_fourbar/robot.toml";
/// The default robot's manifest, compiled into the binary.
pub const BUNDLED_MANIFEST_TOML: &str =
    include_str!("../../assets/robots/ankle_fourbar/robot.toml");

/// Errors in reading a manifest.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The file cannot be read.
    #[error("cannot read the robot manifest {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// No such robot among the committed ones, and no such file.
    #[error(
        "no robot '{name}': neither a file of that name nor {ROBOTS_DIR}/{name}/{MANIFEST_FILE} \
         exists (robots here: {known})"
    )]
    Unknown {
        /// The name given.
        name: String,
        /// The robots under [`ROBOTS_DIR`], comma-separated.
        known: String,
    },
    /// Not TOML, an unknown key, a missing key or a value of the wrong shape.
    #[error("robot manifest {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
}

/// Which sensors give the controller's measurement and the evaluation's truth.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNames {
    /// `jointpos` sensors on the motor hinges (left, right).
    pub motor_pos: [String; 2],
    /// `jointvel` sensors on the motor hinges.
    pub motor_vel: [String; 2],
    /// `jointpos` sensors on the ankle hinges (pitch, roll): the truth, evaluation only.
    pub joint_pos: [String; 2],
    /// `jointvel` sensors on the ankle hinges.
    pub joint_vel: [String; 2],
}

/// Where the measurement comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sensors {
    /// The model's own sensors, by name.
    Named(SensorNames),
    /// The joints' positions and velocities, read from the state with the sensors' latency.
    JointState,
}

/// The names of the ankle's objects in its MJCF model. Pairs are (left, right) for the legs
/// and (pitch, roll) for the ankle joints.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotNames {
    /// The passive ankle hinges (pitch, roll).
    pub joints: [String; 2],
    /// The crank hinges the motors turn (left, right).
    pub motors: [String; 2],
    /// The torque motors on them.
    pub actuators: [String; 2],
    /// The `<connect>` equalities that close the loops.
    pub loops: [String; 2],
    /// The measurement's source.
    pub sensors: Sensors,
    /// The rods' ball joints at the crank tips.
    pub rod_balls: [String; 2],
    /// Sites at the rods' lower ends.
    pub rod_ends: [String; 2],
    /// Sites of the ball points on the foot.
    pub foot_balls: [String; 2],
}

impl Default for RobotNames {
    /// The default robot's names (`assets/robots/ankle_fourbar/robot.toml`).
    fn default() -> Self {
        RobotManifest::bundled().names
    }
}

/// Overrides of the model's joint ranges and torque limits (none: the model's own).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitOverrides {
    /// The pitch joint's range, rad (lower, upper).
    pub pitch_rad: Option<[f64; 2]>,
    /// The roll joint's range, rad.
    pub roll_rad: Option<[f64; 2]>,
    /// The left motor's torque limits (its actuator's `ctrlrange`), N m.
    pub torque_left_nm: Option<[f64; 2]>,
    /// The right motor's.
    pub torque_right_nm: Option<[f64; 2]>,
}

impl LimitOverrides {
    /// Whether nothing is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// The joint ranges (pitch, roll) overridden.
    pub fn joint_range(&self) -> [Option<[f64; 2]>; 2] {
        [self.pitch_rad, self.roll_rad]
    }

    /// The torque limits (left, right) overridden.
    pub fn torque(&self) -> [Option<[f64; 2]>; 2] {
        [self.torque_left_nm, self.torque_right_nm]
    }

    fn check(&self) -> Result<(), String> {
        let joints = [("pitch_rad", self.pitch_rad), ("roll_rad", self.roll_rad)];
        for (key, range) in joints {
            if let Some([lo, hi]) = range
                && !(lo.is_finite() && hi.is_finite() && lo < hi)
            {
                return Err(format!(
                    "limits.{key} = [{lo}, {hi}] must be finite, lower below upper (rad)"
                ));
            }
        }
        let torques = [
            ("torque_left_nm", self.torque_left_nm),
            ("torque_right_nm", self.torque_right_nm),
        ];
        for (key, range) in torques {
            if let Some([lo, hi]) = range
                && !(lo.is_finite() && hi.is_finite() && lo < 0.0 && hi > 0.0)
            {
                return Err(format!(
                    "limits.{key} = [{lo}, {hi}] must be finite with lower < 0 < upper (N m)"
                ));
            }
        }
        Ok(())
    }
}

/// A robot's own gains, for the controllers of a scenario that leave them at their kinds'
/// defaults (today's ankle's): what the project's tuning rule ([`crate::study::tuning`])
/// chose on this robot. `reproduce --robot NAME` runs the rule again and says whether it
/// still picks them. None: the kinds' defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotGains {
    /// The PD's joint gains (`kp`, `kd`, pairs for pitch and roll): the PD and every kind
    /// built on its law (`pd_clip`, `pd_ramp`, `pd_cbf`), and the MPC's fallback PD.
    pub pd: Option<JointGains>,
    /// MPPI's actuator PD (`kp`, `kd`, one for both motors).
    pub mppi: Option<ActuatorGains>,
}

/// A PD's joint gains, (pitch, roll).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointGains {
    /// Stiffness, N m/rad.
    pub kp: [f64; 2],
    /// Damping, N m s/rad.
    pub kd: [f64; 2],
}

/// An actuator PD's gains, the same for both motors.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorGains {
    /// Stiffness, N m/rad.
    pub kp: f64,
    /// Damping, N m s/rad.
    pub kd: f64,
}

impl RobotGains {
    /// Whether the robot has no gains of its own.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    fn check(&self) -> Result<(), String> {
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        if let Some(g) = &self.pd
            && !g.kp.iter().chain(&g.kd).all(|&x| ok(x))
        {
            return Err(format!(
                "gains.pd = {{ kp = {:?}, kd = {:?} }} must be finite and non-negative",
                g.kp, g.kd
            ));
        }
        if let Some(g) = &self.mppi
            && !(ok(g.kp) && ok(g.kd))
        {
            return Err(format!(
                "gains.mppi = {{ kp = {}, kd = {} }} must be finite and non-negative",
                g.kp, g.kd
            ));
        }
        Ok(())
    }
}

/// A robot: its name, its files and the names of its objects.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotManifest {
    /// Short name (letters, digits, `_`, `-`); its results go to `results/robots/<name>/`.
    pub name: String,
    /// One line for people.
    pub description: String,
    /// The manifest file (for the default robot outside a checkout: [`BUNDLED_MANIFEST_PATH`]).
    pub path: PathBuf,
    /// The MJCF model, resolved against the manifest's folder.
    pub model: PathBuf,
    /// The network's weights for `mapping = "network"` (default: `mapping_nn.json` beside
    /// the manifest): what `run` loads and `train` writes by default.
    pub network: PathBuf,
    /// The training data (default: `mapping_dataset.csv` beside the manifest): what
    /// `dataset` writes and `train` reads by default.
    pub dataset: PathBuf,
    /// The objects' names.
    pub names: RobotNames,
    /// The model's ranges and limits, overridden.
    pub limits: LimitOverrides,
    /// The robot's own gains (`[gains]`), for settings a scenario leaves at their defaults.
    pub gains: RobotGains,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    name: String,
    #[serde(default)]
    description: String,
    model: PathBuf,
    network: Option<PathBuf>,
    dataset: Option<PathBuf>,
    joints: [String; 2],
    motors: [String; 2],
    actuators: [String; 2],
    loops: [String; 2],
    #[serde(default)]
    sensors: Option<toml::Value>,
    kinematics: KinematicsFile,
    #[serde(default)]
    limits: LimitOverrides,
    #[serde(default)]
    gains: RobotGains,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KinematicsFile {
    rod_balls: [String; 2],
    rod_ends: [String; 2],
    foot_balls: [String; 2],
}

impl RobotManifest {
    /// The default robot, from the copy of its manifest compiled into the binary.
    pub fn bundled() -> Self {
        Self::parse(BUNDLED_MANIFEST_TOML, Path::new(BUNDLED_MANIFEST_PATH))
            .expect("the bundled manifest is valid")
    }

    /// Whether this is the default robot (today's ankle).
    pub fn is_default(&self) -> bool {
        self.name == DEFAULT_ROBOT
    }

    /// Reads a manifest file.
    ///
    /// # Errors
    /// [`ManifestError::Io`] for a file that cannot be read, [`ManifestError::Parse`] for
    /// one that is not a manifest.
    pub fn load(path: &Path) -> Result<Self, ManifestError> {
        if path == Path::new(BUNDLED_MANIFEST_PATH) && !path.exists() {
            return Ok(Self::bundled());
        }
        let text = std::fs::read_to_string(path).map_err(|source| ManifestError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses manifest text; `path` resolves its relative paths and names it in errors.
    ///
    /// # Errors
    /// [`ManifestError::Parse`].
    pub fn parse(text: &str, path: &Path) -> Result<Self, ManifestError> {
        let err = |message: String| ManifestError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let file: ManifestFile = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        let valid_name = !file.name.is_empty()
            && file
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_name {
            return Err(err(format!(
                "name = {:?} must be non-empty: letters, digits, `_`, `-`",
                file.name
            )));
        }
        let sensors = match file.sensors {
            None => Sensors::JointState,
            Some(toml::Value::String(s)) if s == "joint_state" => Sensors::JointState,
            Some(toml::Value::Table(t)) => Sensors::Named(
                t.try_into()
                    .map_err(|e: toml::de::Error| err(format!("[sensors]: {}", e.message())))?,
            ),
            Some(other) => {
                return Err(err(format!(
                    "sensors = {other} is neither \"joint_state\" nor a [sensors] table of \
                     motor_pos, motor_vel, joint_pos, joint_vel (sensor names, each a pair)"
                )));
            }
        };
        file.limits.check().map_err(err)?;
        file.gains.check().map_err(err)?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let beside =
            |p: Option<PathBuf>, default: &str| clean(&dir.join(p.unwrap_or(default.into())));
        Ok(Self {
            name: file.name,
            description: file.description,
            path: path.to_path_buf(),
            model: clean(&dir.join(file.model)),
            network: beside(file.network, "mapping_nn.json"),
            dataset: beside(file.dataset, "mapping_dataset.csv"),
            names: RobotNames {
                joints: file.joints,
                motors: file.motors,
                actuators: file.actuators,
                loops: file.loops,
                sensors,
                rod_balls: file.kinematics.rod_balls,
                rod_ends: file.kinematics.rod_ends,
                foot_balls: file.kinematics.foot_balls,
            },
            limits: file.limits,
            gains: file.gains,
        })
    }

    /// The manifest `robot` names: a manifest file, a robot's folder, or the name of a robot
    /// under [`ROBOTS_DIR`] (relative to the working directory; the default robot's is
    /// found outside a checkout too).
    ///
    /// # Errors
    /// [`ManifestError::Unknown`] naming the robots there are.
    pub fn find(robot: &str) -> Result<PathBuf, ManifestError> {
        let given = Path::new(robot);
        if given.is_file() {
            return Ok(given.to_path_buf());
        }
        if given.is_dir() {
            return Ok(given.join(MANIFEST_FILE));
        }
        let named = Path::new(ROBOTS_DIR).join(robot).join(MANIFEST_FILE);
        if named.is_file() || robot == DEFAULT_ROBOT {
            return Ok(named);
        }
        Err(ManifestError::Unknown {
            name: robot.to_string(),
            known: committed_robots().join(", "),
        })
    }

    /// The robot a path that `Plant::load` takes stands for: a manifest's, or the default
    /// robot's with `path` as its model.
    ///
    /// # Errors
    /// As [`RobotManifest::load`].
    pub fn of_model(path: &Path) -> Result<Self, ManifestError> {
        if is_manifest(path) {
            return Self::load(path);
        }
        let mut manifest = Self::bundled();
        manifest.model = path.to_path_buf();
        Ok(manifest)
    }

    /// [`RobotManifest::find`], then [`RobotManifest::load`].
    ///
    /// # Errors
    /// As those.
    pub fn resolve(robot: &str) -> Result<Self, ManifestError> {
        Self::load(&Self::find(robot)?)
    }
}

/// Whether `path` names a manifest (a `.toml` file) rather than an MJCF model.
pub fn is_manifest(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "toml")
}

/// The robots under [`ROBOTS_DIR`], sorted (the default one always among them).
pub fn committed_robots() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(ROBOTS_DIR)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().join(MANIFEST_FILE).is_file())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .collect();
    if !names.iter().any(|n| n == DEFAULT_ROBOT) {
        names.push(DEFAULT_ROBOT.to_string());
    }
    names.sort();
    names
}

/// `p` with its `.` and `name/..` pairs removed, lexically (`assets/robots/x/../../a.xml` is
/// `assets/a.xml`), so that the default robot's model is the path [`crate::plant::DEFAULT_MODEL`].
fn clean(p: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out.iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_manifest_is_todays_ankle() {
        let m = RobotManifest::bundled();
        assert_eq!(m.name, DEFAULT_ROBOT);
        assert_eq!(m.model, Path::new(crate::plant::DEFAULT_MODEL));
        assert_eq!(m.network, Path::new("assets/mapping_nn.json"));
        assert_eq!(m.dataset, Path::new("assets/mapping_dataset.csv"));
        assert_eq!(m.names.joints, ["ankle_pitch", "ankle_roll"]);
        assert!(matches!(m.names.sensors, Sensors::Named(_)));
        assert!(m.limits.is_empty());
        let on_disk =
            RobotManifest::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(BUNDLED_MANIFEST_PATH))
                .unwrap();
        assert_eq!(on_disk.names, m.names);
    }

    #[test]
    fn a_bad_manifest_is_refused_naming_the_key() {
        let base = BUNDLED_MANIFEST_TOML;
        let bad = base.replacen("joints = ", "joint = ", 1);
        let e = RobotManifest::parse(&bad, Path::new("x/robot.toml")).unwrap_err();
        assert!(e.to_string().contains("joint"), "{e}");
        let bad = format!("{base}\n[limits]\nroll_rad = [0.3, -0.3]\n");
        let e = RobotManifest::parse(&bad, Path::new("x/robot.toml")).unwrap_err();
        assert!(e.to_string().contains("limits.roll_rad"), "{e}");
        let bad = base.replacen("name = \"ankle_fourbar\"", "name = \"a b\"", 1);
        let e = RobotManifest::parse(&bad, Path::new("x/robot.toml")).unwrap_err();
        assert!(e.to_string().contains("letters, digits"), "{e}");
        let e = RobotManifest::find("no_such_robot").unwrap_err();
        assert!(e.to_string().contains("no robot 'no_such_robot'"), "{e}");
    }

    #[test]
    fn paths_are_cleaned_lexically() {
        assert_eq!(
            clean(Path::new("assets/robots/x/../../a.xml")),
            Path::new("assets/a.xml")
        );
        assert_eq!(clean(Path::new("./../a/./b")), Path::new("../a/b"));
    }
}
