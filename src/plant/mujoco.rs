//! The simulated plant: MuJoCo running a robot's model (`assets/ankle_fourbar.xml` by default,
//! or the model of a robot manifest, [`crate::plant::manifest`]) at its timestep (1 kHz).
//!
//! The plant reports two things apart: what a real robot measures (motor angles and
//! velocities, from the encoder sensors or the motor hinges' state) and the ground truth for
//! evaluation (the passive pitch and roll joints, and how far the closed loops have opened).
//! Controllers get only the first. What a model must be to load is checked in
//! [`crate::plant::model_check`].

use std::cell::RefCell;
use std::ffi::{CStr, c_char};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Once};

use mujoco_rs::prelude::*;
use nalgebra::Vector2;

use super::manifest::{RobotManifest, RobotNames};
use super::model_check::{Indices, Readout, check_inertia, check_timestep};
use crate::plant::kinematics::{AnkleGeometry, KinematicsError};
use crate::types::Measurement;

/// The bundled model, relative to the package root.
pub const DEFAULT_MODEL: &str = "assets/ankle_fourbar.xml";
/// The largest loop-closure gap (rod end to foot ball) a valid state may have, m. The
/// committed runs stay under 0.03 mm; a wound-up controller that holds both motors at their
/// limits with a joint pressed far into its soft stop strains the loops to 1.03 mm at most
/// (`results/sweep/literal/`); the diverging runs of `tests/plant.rs` open them by 70-130 mm.
/// At 10 mm the constraint solver has lost the mechanism.
pub const MAX_LOOP_GAP_M: f64 = 1e-2;
/// The largest ankle angle a valid state may have, rad: half a turn, where the mechanism
/// would have come apart. [`MAX_PAST_RANGE_RAD`] is the tighter bound for the bundled model's
/// ranges; this one holds whatever a model's ranges are.
pub const MAX_JOINT_RAD: f64 = std::f64::consts::PI;
/// How far past its range (the model's `range`) an ankle joint may be in a valid state, rad.
/// The joints' limits are soft: a controller that winds up presses a joint into its stop, and
/// the committed runs go 0.82 rad past the range at most (a wound-up literal MPPI, roll at
/// -1.167 rad, `results/sweep/literal/`: the worst of its 480 runs, measured on their
/// traces). A push of 100 N m on both joints, the most a scenario may give
/// ([`crate::plant::spec::MAX_PUSH_NM`]), presses the foot 0.62 rad past. Beyond 1 rad the
/// foot has been driven through its stop (a 200 N m push takes roll to -1.71 rad): the run is
/// no longer one of this ankle.
pub const MAX_PAST_RANGE_RAD: f64 = 1.0;

/// The bundled model's MJCF, compiled into the binary: [`Plant::load`] of [`DEFAULT_MODEL`]
/// uses it where no such file exists (a binary run outside a checkout).
pub const BUNDLED_MODEL_XML: &str = include_str!("../../assets/ankle_fourbar.xml");

/// Errors in loading or driving the plant.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The model file does not exist or cannot be read.
    #[error("cannot read the model file {path}")]
    Io {
        /// The path given.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// MuJoCo refused the file (not MJCF, or invalid MJCF).
    #[error("MuJoCo cannot load {path} as an MJCF model: {message}")]
    Load {
        /// The path given (`"<string>"` for an in-memory model).
        path: PathBuf,
        /// MuJoCo's own message.
        message: String,
    },
    /// MuJoCo warned while it read or compiled the model: it then compiles another model than
    /// the one written (a `mass="nan"` becomes the mass of the geom's density) and goes on.
    #[error(
        "MuJoCo warned while loading the model {path}: {warnings} (it then compiles another \
         model than the one written, e.g. a NaN mass is replaced by one from the geom's \
         density); fix the model"
    )]
    Warned {
        /// The model's path.
        path: PathBuf,
        /// MuJoCo's warnings, joined.
        warnings: String,
    },
    /// The model lacks an object the ankle needs.
    #[error(
        "the model {path} has no {kind} named '{name}' (its {kind}s: {known}); name the \
         model's own in the robot's manifest (docs/robots.md)"
    )]
    Missing {
        /// The model's path.
        path: PathBuf,
        /// "joint", "actuator", "sensor", "equality".
        kind: &'static str,
        /// The name looked for.
        name: String,
        /// The names of that kind the model has, comma-separated.
        known: String,
    },
    /// The robot's manifest cannot be read.
    #[error(transparent)]
    Manifest(#[from] crate::plant::manifest::ManifestError),
    /// An object has the right name but the wrong kind.
    #[error("in the model {path}, '{name}' {problem}")]
    Malformed {
        /// The model's path.
        path: PathBuf,
        /// The object's name.
        name: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A geometry error leaves a loop that cannot close.
    #[error("the plant {path} does not assemble with the given geometry errors: {reason}")]
    Assembly {
        /// The model's path.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The model's kinematics cannot be read (a loop open at qpos0, a missing site).
    #[error(transparent)]
    Kinematics(#[from] crate::plant::kinematics::KinematicsError),
    /// The run was stopped by SIGINT or SIGTERM ([`crate::sim::interrupt`]).
    #[error("interrupted by a signal at t = {time:.3} s")]
    Interrupted {
        /// Simulated time in seconds.
        time: f64,
    },
    /// The simulation left the states a valid run can have: MuJoCo's instability warnings
    /// (bad qpos, qvel or qacc: MuJoCo then resets the state and goes on, so without this
    /// check a diverged run would look normal), a non-finite state, a joint more than
    /// [`MAX_PAST_RANGE_RAD`] past its range or beyond [`MAX_JOINT_RAD`], or a loop-closure
    /// gap over [`MAX_LOOP_GAP_M`].
    #[error("the simulation diverged at tick {tick} (t = {time:.3} s): {cause}")]
    Diverged {
        /// Steps since the reset.
        tick: u64,
        /// Simulated time in seconds.
        time: f64,
        /// What was found.
        cause: String,
    },
    /// A controller returned a torque that is not finite; the loop stops before it reaches the
    /// motors (a controller's bug: every registry-built controller has a fallback,
    /// [`crate::control::guard`]).
    #[error(
        "controller '{controller}' returned a non-finite torque ({left}, {right}) N m at tick \
         {tick} (t = {time:.3} s); nothing non-finite is sent to the motors"
    )]
    NonFiniteCommand {
        /// The controller's name.
        controller: String,
        /// Ticks since the reset.
        tick: u64,
        /// Simulated time in seconds.
        time: f64,
        /// The torque asked of the left motor.
        left: f64,
        /// Of the right.
        right: f64,
    },
}

/// The passive joints' true state (evaluation only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// q = (ankle_pitch, ankle_roll), rad.
    pub q: Vector2<f64>,
    /// q_dot, rad/s.
    pub q_dot: Vector2<f64>,
}

/// Where a plant's model came from, so that a variant can be built from the same text.
#[derive(Debug, Clone)]
pub enum ModelSource {
    /// An MJCF file.
    File(PathBuf),
    /// MJCF text.
    Xml(String),
}

/// The MuJoCo plant.
pub struct Plant {
    model: Arc<MjModel>,
    data: MjData<Arc<MjModel>>,
    idx: Indices,
    torque_limit: [[f64; 2]; 2],
    /// The ankle joints' ranges, rows (pitch, roll), columns (lower, upper), rad.
    joint_range: [[f64; 2]; 2],
    path: PathBuf,
    source: ModelSource,
    /// The start pose when it is not qpos0 (a variant with geometry errors).
    initial_qpos: Option<Vec<f64>>,
    /// The robot: its manifest, whose names found [`Indices`].
    manifest: Arc<RobotManifest>,
    /// With `sensors = "joint_state"`: the state where MuJoCo would have computed its
    /// sensors (the start of the last step).
    latched: Latched,
}

/// The motors' and joints' positions and velocities, read from the state.
#[derive(Debug, Clone, Copy, Default)]
struct Latched {
    psi: Vector2<f64>,
    psi_dot: Vector2<f64>,
    q: Vector2<f64>,
    q_dot: Vector2<f64>,
}

impl std::fmt::Debug for Plant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plant")
            .field("path", &self.path)
            .field("time", &self.time())
            .finish()
    }
}

thread_local! {
    /// MuJoCo's warnings on this thread while [`mujoco_warnings_of`] runs (None otherwise).
    static MUJOCO_WARNINGS: RefCell<Option<Vec<String>>> = const { RefCell::new(None) };
}

/// MuJoCo's warning handler (`mju_user_warning`): while [`mujoco_warnings_of`] runs on this
/// thread it records the warning; otherwise it prints it to stderr, as MuJoCo's own handler
/// does (the run-time warnings, bad qacc and the like, are also counted in `MjData`, which
/// [`Plant::check_state`] reads).
extern "C" fn on_mujoco_warning(message: *const c_char) {
    let text = if message.is_null() {
        String::new()
    } else {
        // SAFETY: MuJoCo passes a NUL-terminated message that lives for the call.
        unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    };
    let recorded = MUJOCO_WARNINGS.with(|w| match w.try_borrow_mut() {
        Ok(mut list) => list.as_mut().map(|l| l.push(text.clone())).is_some(),
        Err(_) => false,
    });
    if !recorded {
        // Never panics (a panic could not unwind into MuJoCo).
        let _ = writeln!(std::io::stderr(), "WARNING: {text}");
    }
}

/// Runs `load` (a MuJoCo parse and compile) and returns what it returned with the warnings
/// MuJoCo gave meanwhile on this thread. MuJoCo reports a parse warning (a NaN in the XML,
/// for one) only through its warning handler, not in the load's error buffer: the handler is
/// installed once, on the first load.
fn mujoco_warnings_of<T>(load: impl FnOnce() -> T) -> (T, Vec<String>) {
    static HANDLER: Once = Once::new();
    HANDLER.call_once(|| {
        // SAFETY: a one-word store of a handler valid for the whole program into MuJoCo's
        // global, once; MuJoCo reads it only to report a warning.
        unsafe { mujoco_rs::mujoco_c::mju_user_warning = Some(on_mujoco_warning) };
    });
    MUJOCO_WARNINGS.with(|w| *w.borrow_mut() = Some(Vec::new()));
    let out = load();
    let warnings = MUJOCO_WARNINGS.with(|w| w.borrow_mut().take().unwrap_or_default());
    (out, warnings)
}

/// [`MjModel::from_xml_string`] (`path` names it in errors) or, with `file`, `MjModel::from_xml`
/// of the file, refusing a model MuJoCo warned about.
fn compile(xml: Option<&str>, path: &Path) -> Result<MjModel, PlantError> {
    let (model, warnings) = mujoco_warnings_of(|| match xml {
        Some(text) => MjModel::from_xml_string(text).map_err(|e| e.to_string()),
        None => MjModel::from_xml(path).map_err(|e| e.to_string()),
    });
    let model = model.map_err(|message| PlantError::Load {
        path: path.to_path_buf(),
        message,
    })?;
    if !warnings.is_empty() {
        return Err(PlantError::Warned {
            path: path.to_path_buf(),
            warnings: warnings.join("; "),
        });
    }
    Ok(model)
}

/// Compiles the model of `source` (`path` names it in errors), through MuJoCo's model
/// editing where the manifest overrides its limits.
fn compile_robot(
    source: &ModelSource,
    path: &Path,
    manifest: &RobotManifest,
) -> Result<MjModel, PlantError> {
    if manifest.limits.is_empty() {
        return match source {
            ModelSource::File(p) => compile(None, p),
            ModelSource::Xml(text) => compile(Some(text), path),
        };
    }
    let mut spec = super::variant::spec_of(source, path)?;
    super::variant::apply_limits(&mut spec, manifest, path)?;
    let (model, warnings) = mujoco_warnings_of(|| spec.compile().map_err(|e| e.to_string()));
    let model = model.map_err(|message| PlantError::Load {
        path: path.to_path_buf(),
        message,
    })?;
    if !warnings.is_empty() {
        return Err(PlantError::Warned {
            path: path.to_path_buf(),
            warnings: warnings.join("; "),
        });
    }
    Ok(model)
}

impl Plant {
    /// Loads a robot: a manifest (a `.toml` file, [`crate::plant::manifest`]) or an MJCF
    /// model, which then has the default robot's names. Checks that the model has every
    /// joint, actuator, sensor and equality the ankle needs, each of the right kind, and that
    /// its loops are closed at qpos0. [`DEFAULT_MODEL`] where no such file exists (the
    /// binary run from another folder) is the bundled model compiled into the binary
    /// ([`BUNDLED_MODEL_XML`]).
    ///
    /// # Errors
    /// [`PlantError::Io`] for a missing file, [`PlantError::Manifest`] for a manifest that
    /// cannot be read, [`PlantError::Load`] for a file MuJoCo refuses,
    /// [`PlantError::Missing`] / [`PlantError::Malformed`] for a model without the expected
    /// objects (or a motor without torque limits: a `ctrlrange` with lower < 0 < upper, or
    /// an actuator that is no plain torque motor), [`PlantError::Kinematics`] for a loop
    /// open at qpos0 (with the gap).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PlantError> {
        Self::load_robot(&RobotManifest::of_model(path.as_ref())?)
    }

    /// Loads the robot `manifest` describes (its model, with its names and limits).
    ///
    /// # Errors
    /// As for [`Plant::load`].
    pub fn load_robot(manifest: &RobotManifest) -> Result<Self, PlantError> {
        let path = manifest.model.clone();
        let source = if path == Path::new(DEFAULT_MODEL) && !path.exists() {
            // Outside a checkout: the copy compiled into the binary, under the same name.
            ModelSource::Xml(BUNDLED_MODEL_XML.to_string())
        } else {
            // Check readability first: MuJoCo's message for a missing file is less clear.
            std::fs::metadata(&path).map_err(|source| PlantError::Io {
                path: path.clone(),
                source,
            })?;
            ModelSource::File(path.clone())
        };
        Self::from_source(source, path, manifest)
    }

    /// Builds a plant from MJCF text (tests, embedded models) with the default robot's names.
    ///
    /// # Errors
    /// As for [`Plant::load`].
    pub fn from_xml_str(xml: &str) -> Result<Self, PlantError> {
        Self::from_xml_str_robot(xml, &RobotManifest::bundled())
    }

    /// Builds a plant from MJCF text with `manifest`'s names and limits (its model file is
    /// not read).
    ///
    /// # Errors
    /// As for [`Plant::load`].
    pub fn from_xml_str_robot(xml: &str, manifest: &RobotManifest) -> Result<Self, PlantError> {
        let source = ModelSource::Xml(xml.to_string());
        Self::from_source(source, PathBuf::from("<string>"), manifest)
    }

    fn from_source(
        source: ModelSource,
        path: PathBuf,
        manifest: &RobotManifest,
    ) -> Result<Self, PlantError> {
        let model = compile_robot(&source, &path, manifest)?;
        let plant = Self::from_compiled(Arc::new(model), path, source, Arc::new(manifest.clone()))?;
        // A loop open at qpos0 is refused here, with its gap, before anything runs.
        plant.geometry()?;
        Ok(plant)
    }

    pub(super) fn from_compiled(
        model: Arc<MjModel>,
        path: PathBuf,
        source: ModelSource,
        manifest: Arc<RobotManifest>,
    ) -> Result<Self, PlantError> {
        let idx = Indices::find(&model, &path, &manifest.names)?;
        check_timestep(&model, &path)?;
        check_inertia(&model, &path)?;
        let ctrl = model.actuator_ctrlrange();
        let torque_limit = [ctrl[idx.actuators[0]], ctrl[idx.actuators[1]]];
        let range = model.jnt_range();
        let joint_range = [range[idx.joints[0]], range[idx.joints[1]]];
        let mut data = MjData::new(Arc::clone(&model));
        data.forward();
        let mut plant = Self {
            model,
            data,
            idx,
            torque_limit,
            joint_range,
            path,
            source,
            initial_qpos: None,
            manifest,
            latched: Latched::default(),
        };
        plant.latch();
        Ok(plant)
    }

    /// With `sensors = "joint_state"`, reads the motors' and joints' state as MuJoCo's
    /// sensors would now (a no-op with named sensors).
    fn latch(&mut self) {
        if let Readout::State = self.idx.readout {
            let (p, v) = (self.data.qpos(), self.data.qvel());
            let (mq, jq) = (self.idx.motor_qpos, self.idx.joint_qpos);
            let (md, jd) = (self.idx.motor_dofs, self.idx.joint_dofs);
            self.latched = Latched {
                psi: Vector2::new(p[mq[0]], p[mq[1]]),
                psi_dot: Vector2::new(v[md[0]], v[md[1]]),
                q: Vector2::new(p[jq[0]], p[jq[1]]),
                q_dot: Vector2::new(v[jd[0]], v[jd[1]]),
            };
        }
    }

    /// The robot this plant runs: its manifest.
    pub fn manifest(&self) -> &RobotManifest {
        &self.manifest
    }

    /// A shared handle to the manifest (a variant keeps its plant's).
    pub fn manifest_arc(&self) -> Arc<RobotManifest> {
        Arc::clone(&self.manifest)
    }

    /// The names of the robot's objects in the model.
    pub fn names(&self) -> &RobotNames {
        &self.manifest.names
    }

    /// The exact kinematics of this plant's model at qpos0, read with its robot's names.
    ///
    /// # Errors
    /// [`KinematicsError`] for a missing joint or site or a loop open at qpos0.
    pub fn geometry(&self) -> Result<AnkleGeometry, KinematicsError> {
        AnkleGeometry::from_model_named(self.model(), self.names())
    }

    /// Where the model came from.
    pub fn source(&self) -> &ModelSource {
        &self.source
    }

    /// The motor angles at the start pose (qpos0, or a variant's assembled pose): what the
    /// encoders read after [`Plant::reset`] (a hinge's `jointpos` sensor is its qpos).
    pub fn start_motor_angles(&self) -> Vector2<f64> {
        let q = self.initial_qpos.as_deref().unwrap_or(self.model().qpos0());
        Vector2::new(q[self.idx.motor_qpos[0]], q[self.idx.motor_qpos[1]])
    }

    pub(super) fn set_initial_qpos(&mut self, qpos: Vec<f64>) {
        self.initial_qpos = Some(qpos);
    }

    /// The compiled model.
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// A shared handle to the compiled model.
    pub fn model_arc(&self) -> Arc<MjModel> {
        Arc::clone(&self.model)
    }

    /// Where the model was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The simulation timestep (s), 0.001 for the bundled model.
    pub fn timestep(&self) -> f64 {
        self.model().opt().timestep
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// Back to the start pose (qpos0, or a variant's assembled pose) at rest, t = 0, with no
    /// external torque.
    pub fn reset(&mut self) {
        self.data.reset();
        if let Some(q) = &self.initial_qpos {
            self.data.qpos_mut().copy_from_slice(q);
        }
        self.data.forward();
        self.latch();
    }

    /// The motors' true velocities (rad/s), for the actuator stage's torque-speed limit.
    pub fn motor_velocity(&self) -> Vector2<f64> {
        let v = self.data.qvel();
        Vector2::new(v[self.idx.motor_dofs[0]], v[self.idx.motor_dofs[1]])
    }

    /// Sets the external torque on the ankle's (pitch, roll) hinges for the next steps (MuJoCo
    /// `qfrc_applied`): a push or a disturbance.
    pub fn set_external_torque(&mut self, tau: Vector2<f64>) {
        let f = self.data.qfrc_applied_mut();
        f[self.idx.joint_dofs[0]] = tau[0];
        f[self.idx.joint_dofs[1]] = tau[1];
    }

    /// The torque each motor's actuator applies now (N m): the command after the saturation
    /// and, with a torque bandwidth, after its lag.
    pub fn actuator_force(&self) -> Vector2<f64> {
        let f = self.data.actuator_force();
        Vector2::new(f[self.idx.actuators[0]], f[self.idx.actuators[1]])
    }

    /// A joint's angle by name, straight from the state (qpos: a hinge's first coordinate),
    /// for tests of the mechanism (e.g. a backlash hinge); None for an unknown name.
    pub fn joint_qpos(&self, name: &str) -> Option<f64> {
        let id = self.model().name_to_id(MjtObjBase::mjOBJ_JOINT, name)?;
        Some(self.data.qpos()[self.model().jnt_qposadr()[id] as usize])
    }

    /// Motor torque limits (N m): rows (left, right), columns (lower, upper).
    pub fn torque_limit(&self) -> [[f64; 2]; 2] {
        self.torque_limit
    }

    /// The ankle angles a valid state may have (rad): rows (pitch, roll), columns (lower,
    /// upper), each joint's range widened by [`MAX_PAST_RANGE_RAD`] and within
    /// [`MAX_JOINT_RAD`]. What [`Plant::check_state`] holds a run to, and so the most any
    /// trace of a run can show.
    pub fn valid_joint_angles(&self) -> [[f64; 2]; 2] {
        self.joint_range.map(|[lo, hi]| {
            [
                (lo - MAX_PAST_RANGE_RAD).max(-MAX_JOINT_RAD),
                (hi + MAX_PAST_RANGE_RAD).min(MAX_JOINT_RAD),
            ]
        })
    }

    /// What the robot measures: motor angles and velocities from the encoder sensors.
    ///
    /// MuJoCo computes its sensors in the forward pass at the start of `mj_step`, before it
    /// integrates: after [`Plant::step`] they describe the state the step started from. Every
    /// reading (this one and [`Plant::joint_truth`]) is therefore one tick old, and the loop
    /// has one tick of measurement latency built in, as a sampled drive on a bus has; the
    /// sensor stage's `delay_ticks` adds to it (`tests/hardware.rs` measures it).
    pub fn measure(&self) -> Measurement {
        match &self.idx.readout {
            Readout::Sensors {
                motor_pos: p,
                motor_vel: v,
                ..
            } => {
                let (psi, psi_dot) = self.sensor_pairs(p, v);
                Measurement { psi, psi_dot }
            }
            Readout::State => Measurement {
                psi: self.latched.psi,
                psi_dot: self.latched.psi_dot,
            },
        }
    }

    /// Two sensor pairs' readings, (positions, velocities), from their sensordata addresses.
    fn sensor_pairs(&self, pos: &[usize; 2], vel: &[usize; 2]) -> (Vector2<f64>, Vector2<f64>) {
        let s = self.data.sensordata();
        (
            Vector2::new(s[pos[0]], s[pos[1]]),
            Vector2::new(s[vel[0]], s[vel[1]]),
        )
    }

    /// The true pitch and roll (evaluation only: never give this to a controller), with the
    /// measurement's latency.
    pub fn joint_truth(&self) -> JointState {
        match &self.idx.readout {
            Readout::Sensors {
                joint_pos: p,
                joint_vel: v,
                ..
            } => {
                let (q, q_dot) = self.sensor_pairs(p, v);
                JointState { q, q_dot }
            }
            Readout::State => JointState {
                q: self.latched.q,
                q_dot: self.latched.q_dot,
            },
        }
    }

    /// Sets the motor torques for the next step, saturated at the model's limits; returns the
    /// torques actually applied. A NaN torque is applied as zero.
    pub fn set_torque(&mut self, tau: Vector2<f64>) -> Vector2<f64> {
        let mut applied = Vector2::zeros();
        for i in 0..2 {
            let [lo, hi] = self.torque_limit[i];
            let t = if tau[i].is_nan() { 0.0 } else { tau[i] };
            applied[i] = t.clamp(lo, hi);
        }
        let ctrl = self.data.ctrl_mut();
        ctrl[self.idx.actuators[0]] = applied[0];
        ctrl[self.idx.actuators[1]] = applied[1];
        applied
    }

    /// Advances the simulation by one timestep.
    ///
    /// # Errors
    /// [`PlantError::Diverged`] if the state is no longer a valid one ([`Plant::check_state`]).
    pub fn step(&mut self) -> Result<(), PlantError> {
        // MuJoCo's sensors read the state the step starts from: so does the latch.
        self.latch();
        self.data.step();
        self.check_state()
    }

    /// Advances the simulation by one timestep in MuJoCo's two halves: `mj_step2` (actuation,
    /// acceleration, constraints, integration) on the state whose first half ran before,
    /// then `mj_step1` (positions, velocities, their sensors) on the new state, so that
    /// [`Plant::measure`] then reads the state the next step starts from, with no latency.
    /// The state evolves exactly as under [`Plant::step`] (`mj_step` = `mj_step1` +
    /// `mj_step2`); a run must use one of the two throughout, from [`Plant::reset`], which
    /// runs the whole forward pass.
    ///
    /// # Errors
    /// [`PlantError::Diverged`] if the state is no longer a valid one ([`Plant::check_state`]).
    pub fn step_fresh(&mut self) -> Result<(), PlantError> {
        self.data.step2();
        self.data.step1();
        self.latch();
        self.check_state()
    }

    /// Checks the state after a step: MuJoCo's bad-qpos, bad-qvel and bad-qacc warnings since
    /// the last reset, a non-finite position or velocity, an ankle joint more than
    /// [`MAX_PAST_RANGE_RAD`] past its range or beyond [`MAX_JOINT_RAD`] (the loop-closure
    /// gap: [`Plant::check_loop_gap`]).
    ///
    /// # Errors
    /// [`PlantError::Diverged`] naming the time and the first check that failed.
    pub fn check_state(&self) -> Result<(), PlantError> {
        let fail = |cause: String| {
            Err(PlantError::Diverged {
                tick: (self.time() / self.timestep()).round() as u64,
                time: self.time(),
                cause,
            })
        };
        let warnings = self.data.warning();
        for (kind, what) in [
            (MjtWarning::mjWARN_BADQPOS, "bad qpos"),
            (MjtWarning::mjWARN_BADQVEL, "bad qvel"),
            (MjtWarning::mjWARN_BADQACC, "bad qacc"),
        ] {
            let stat = &warnings[kind as usize];
            if stat.number > 0 {
                return fail(format!(
                    "MuJoCo's {what} warning (the simulation is unstable: a timestep too large \
                     or forces too strong; MuJoCo reset the state), {} time(s)",
                    stat.number
                ));
            }
        }
        if !self
            .data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .all(|v| v.is_finite())
        {
            return fail("a non-finite position or velocity".into());
        }
        let qpos = self.data.qpos();
        for (i, joint) in self.manifest.names.joints.iter().enumerate() {
            let q = qpos[self.idx.joint_qpos[i]];
            let [lo, hi] = self.joint_range[i];
            let past = (lo - q).max(q - hi);
            if past > MAX_PAST_RANGE_RAD {
                return fail(format!(
                    "the {joint} joint is at {q:.3} rad, {past:.3} rad past its range [{lo}, \
                     {hi}] rad (a valid state stays within {MAX_PAST_RANGE_RAD} rad of it): the \
                     foot has been driven through its stop"
                ));
            }
            if q.abs() > MAX_JOINT_RAD {
                return fail(format!(
                    "the {joint} joint is at {q:.3} rad, more than half a turn: the mechanism \
                     has come apart"
                ));
            }
        }
        Ok(())
    }

    /// Checks the loop-closure gap of the last step against [`MAX_LOOP_GAP_M`]. Separate from
    /// [`Plant::check_state`] because a pose set by hand ([`Plant::set_pose`]) may open the
    /// loops for the solver to close; an episode, which starts assembled, checks it every
    /// tick.
    ///
    /// # Errors
    /// [`PlantError::Diverged`] naming the gap.
    pub fn check_loop_gap(&self) -> Result<f64, PlantError> {
        let gap = self.loop_closure_error();
        if gap > MAX_LOOP_GAP_M {
            return Err(PlantError::Diverged {
                tick: (self.time() / self.timestep()).round() as u64,
                time: self.time(),
                cause: format!(
                    "the loop-closure gap is {:.2} mm (a valid state keeps it under {} mm)",
                    gap * 1e3,
                    MAX_LOOP_GAP_M * 1e3
                ),
            });
        }
        Ok(gap)
    }

    /// The loop-closure error: the largest gap (m) between a rod end and its foot ball point,
    /// from the equality rows of the constraint solver (`efc_pos`) at the last step.
    pub fn loop_closure_error(&self) -> f64 {
        let types = self.data.efc_type();
        let ids = self.data.efc_id();
        let pos = self.data.efc_pos();
        let mut gap2 = [0.0_f64; 2];
        for r in 0..types.len() {
            if types[r] == MjtConstraint::mjCNSTR_EQUALITY {
                for (k, &eq) in self.idx.loops.iter().enumerate() {
                    if ids[r] as usize == eq {
                        gap2[k] += pos[r] * pos[r];
                    }
                }
            }
        }
        gap2[0].max(gap2[1]).sqrt()
    }

    /// Puts the motors and the foot at a loop-consistent pose (joint angles q, motor angles
    /// psi from the exact inverse map) at rest, and recomputes positions. The rods' ball
    /// joints are left at qpos0: the caller then steps to let the solver settle them.
    pub fn set_pose(&mut self, psi: Vector2<f64>, q: Vector2<f64>) {
        let qpos = self.data.qpos_mut();
        for i in 0..2 {
            qpos[self.idx.motor_qpos[i]] = psi[i];
            qpos[self.idx.joint_qpos[i]] = q[i];
        }
        self.data.qvel_mut().fill(0.0);
        self.data.forward();
        self.latch();
    }
}
