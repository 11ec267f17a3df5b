//! What a model must be for the plant to run it, checked once when it is loaded: every
//! object the robot's manifest names present and of the right kind (a missing one is named
//! with the names the model has), the actuators plain torque motors, the joints with ranges,
//! a timestep the loop can run at, and bodies with mass. `Indices` is what the checks find:
//! where the plant reads and writes each object.

use std::path::Path;

use mujoco_rs::prelude::*;

use super::manifest::{RobotNames, Sensors};
use super::mujoco::PlantError;

/// Where the measurement is read.
#[derive(Debug, Clone)]
pub(super) enum Readout {
    /// From `sensordata`, at these addresses: motor angle and velocity, joint angle and
    /// velocity, each (left, right) or (pitch, roll).
    Sensors {
        motor_pos: [usize; 2],
        motor_vel: [usize; 2],
        joint_pos: [usize; 2],
        joint_vel: [usize; 2],
    },
    /// From the state (`qpos`, `qvel`), latched where MuJoCo computes its sensors.
    State,
}

/// Indices of everything the plant reads and writes, found by name once.
#[derive(Debug, Clone)]
pub(super) struct Indices {
    pub readout: Readout,
    pub actuators: [usize; 2],
    pub joints: [usize; 2],
    pub motor_qpos: [usize; 2],
    pub joint_qpos: [usize; 2],
    pub joint_dofs: [usize; 2],
    pub motor_dofs: [usize; 2],
    pub loops: [usize; 2],
}

/// The names of the model's objects of `kind`, comma-separated (what a refusal of a missing
/// name lists).
pub fn names_of(model: &MjModel, kind: MjtObjBase) -> String {
    let count = match kind {
        MjtObjBase::mjOBJ_JOINT => model.jnt_type().len(),
        MjtObjBase::mjOBJ_ACTUATOR => model.actuator_trnid().len(),
        MjtObjBase::mjOBJ_SENSOR => model.sensor_type().len(),
        MjtObjBase::mjOBJ_EQUALITY => model.eq_type().len(),
        MjtObjBase::mjOBJ_SITE => model.site_pos().len(),
        MjtObjBase::mjOBJ_BODY => model.body_mass().len(),
        _ => 0,
    };
    let names: Vec<&str> = (0..count)
        .filter_map(|id| model.id_to_name(kind, id))
        .filter(|n| !n.is_empty())
        .collect();
    if names.is_empty() {
        "none named".to_string()
    } else {
        names.join(", ")
    }
}

/// The shortest timestep a model may have, s: the loop runs at the model's rate, and a
/// run's trace is sized by its ticks (at 2 kHz a ten-minute run holds about 290 MB per
/// controller). A timestep of 0 made the tick count infinite (a capacity overflow).
pub const MIN_TIMESTEP_S: f64 = 0.0005;
/// The longest, s (10 Hz): a model 100 times too coarse still loads, and its run stops as
/// diverged, as the divergence tests need.
pub const MAX_TIMESTEP_S: f64 = 0.1;

/// The model's timestep must be finite and within [`MIN_TIMESTEP_S`]..=[`MAX_TIMESTEP_S`].
pub(super) fn check_timestep(model: &MjModel, path: &Path) -> Result<(), PlantError> {
    let dt = model.opt().timestep;
    if dt.is_finite() && (MIN_TIMESTEP_S..=MAX_TIMESTEP_S).contains(&dt) {
        return Ok(());
    }
    Err(PlantError::Malformed {
        path: path.to_path_buf(),
        name: "option".into(),
        problem: format!(
            "has timestep = {dt} s: it must be {MIN_TIMESTEP_S} to {MAX_TIMESTEP_S} s (the loop \
             runs at the model's rate; the committed model's is 0.001 s, 1 kHz)"
        ),
    })
}

/// Every body but the world must weigh something finite and positive, with finite,
/// non-negative principal inertias: what MuJoCo compiled, whatever the file wrote.
pub(super) fn check_inertia(model: &MjModel, path: &Path) -> Result<(), PlantError> {
    for b in 1..model.body_mass().len() {
        let (mass, inertia) = (model.body_mass()[b], model.body_inertia()[b]);
        if !(mass.is_finite() && mass > 0.0 && inertia.iter().all(|i| i.is_finite() && *i >= 0.0)) {
            let name = model
                .id_to_name(MjtObjBase::mjOBJ_BODY, b)
                .map_or_else(|| format!("body {b}"), str::to_string);
            return Err(PlantError::Malformed {
                path: path.to_path_buf(),
                name,
                problem: format!(
                    "is a body of mass {mass} kg and inertia {inertia:?} kg m^2: every body \
                     must have a finite mass > 0 and finite inertias >= 0"
                ),
            });
        }
    }
    Ok(())
}

/// Finds the model's objects by their names in the manifest, refusing what the plant cannot
/// run.
struct Finder<'a> {
    model: &'a MjModel,
    path: &'a Path,
}

impl Finder<'_> {
    fn missing(&self, kind: &'static str, obj: MjtObjBase, name: &str) -> PlantError {
        PlantError::Missing {
            path: self.path.to_path_buf(),
            kind,
            name: name.to_string(),
            known: names_of(self.model, obj),
        }
    }

    fn malformed(&self, name: &str, problem: String) -> PlantError {
        PlantError::Malformed {
            path: self.path.to_path_buf(),
            name: name.to_string(),
            problem,
        }
    }

    fn id(&self, kind: &'static str, obj: MjtObjBase, name: &str) -> Result<usize, PlantError> {
        self.model
            .name_to_id(obj, name)
            .ok_or_else(|| self.missing(kind, obj, name))
    }

    fn hinge(&self, name: &str) -> Result<usize, PlantError> {
        let id = self.id("joint", MjtObjBase::mjOBJ_JOINT, name)?;
        if self.model.jnt_type()[id] != MjtJoint::mjJNT_HINGE {
            return Err(self.malformed(name, "is not a hinge joint".into()));
        }
        Ok(id)
    }

    fn sensor(&self, name: &str, joint_id: usize, kind: MjtSensor) -> Result<usize, PlantError> {
        let id = self.id("sensor", MjtObjBase::mjOBJ_SENSOR, name)?;
        let m = self.model;
        if m.sensor_type()[id] != kind || m.sensor_objid()[id] as usize != joint_id {
            return Err(self.malformed(
                name,
                format!("is not a {kind:?} sensor on the expected joint"),
            ));
        }
        Ok(m.sensor_adr()[id] as usize)
    }

    /// An ankle joint with a range the right way up.
    fn ankle_joint(&self, name: &str) -> Result<usize, PlantError> {
        let j = self.hinge(name)?;
        let [lo, hi] = self.model.jnt_range()[j];
        if lo.is_finite() && hi.is_finite() && lo > hi {
            return Err(self.malformed(
                name,
                format!(
                    "has its range [{lo}, {hi}] rad upside down (lower above upper): write it \
                     lower first"
                ),
            ));
        }
        if !(self.model.jnt_limited()[j] && lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(self.malformed(
                name,
                "is a joint without a range: the reference's reachability and the divergence \
                 guard are read from it; give it range=\"LOWER UPPER\" in rad as \
                 assets/ankle_fourbar.xml does (or limits.pitch_rad / roll_rad in the robot's \
                 manifest)"
                    .into(),
            ));
        }
        Ok(j)
    }

    /// A plain torque motor on `motor` (joint id `m`): gear 1, gain 1, no bias, torque limits
    /// both ways.
    fn motor(&self, name: &str, joint: &str, m: usize) -> Result<usize, PlantError> {
        let model = self.model;
        let a = self.id("actuator", MjtObjBase::mjOBJ_ACTUATOR, name)?;
        if model.actuator_trntype()[a] != MjtTrn::mjTRN_JOINT
            || model.actuator_trnid()[a][0] as usize != m
        {
            return Err(self.malformed(
                name,
                format!("is an actuator that does not drive joint '{joint}'"),
            ));
        }
        // gear x ctrl is the torque on the crank: the controllers command it in N m.
        let gear = model.actuator_gear()[model.actuator_outadr()[a] as usize][0];
        if gear != 1.0 {
            return Err(self.malformed(
                name,
                format!(
                    "is a motor with gear=\"{gear}\": the controllers command the crank's \
                     torque in N m and MuJoCo applies gear x ctrl, so a gear other than +1 \
                     scales every torque (a negative one reverses it: the feedback turns \
                     positive); give it gear=\"1\" (a gearbox's ratio belongs in ctrlrange \
                     and the armature)"
                ),
            ));
        }
        let gain = model.actuator_gainprm()[a][0];
        let plain_gain = model.actuator_gaintype()[a] == MjtGain::mjGAIN_FIXED && gain == 1.0;
        let no_bias = model.actuator_biastype()[a] == MjtBias::mjBIAS_NONE
            || model.actuator_biasprm()[a].iter().all(|b| *b == 0.0);
        if !(plain_gain && no_bias) {
            return Err(self.malformed(
                name,
                format!(
                    "is not a plain torque motor (gain type {:?}, gain {gain}, bias type {:?}, \
                     bias {:?}): the controllers command a torque in N m, and a servo's gain \
                     and bias (a <position> or <velocity> actuator: force = kp (ctrl - q) - kv \
                     q_dot) would turn it into a set point; write it as <motor name=\"{name}\" \
                     joint=\"{joint}\" gear=\"1\" ctrlrange=\"-T T\"/> (for a <position \
                     kp=... forcerange=\"-T T\">: drop kp and kv, take ctrlrange from its \
                     forcerange; the servo's stiffness is the controller's job)",
                    model.actuator_gaintype()[a],
                    model.actuator_biastype()[a],
                    &model.actuator_biasprm()[a][..3],
                ),
            ));
        }
        // The motor's torque limits (N m): without `ctrlrange` MuJoCo leaves [0, 0] (and
        // does not limit), which `Plant::set_torque` would turn into no torque at all.
        let [lo, hi] = model.actuator_ctrlrange()[a];
        if !(model.actuator_ctrllimited()[a]
            && lo.is_finite()
            && hi.is_finite()
            && lo < 0.0
            && hi > 0.0)
        {
            let given = if model.actuator_ctrllimited()[a] {
                format!("its ctrlrange is [{lo}, {hi}] N m")
            } else {
                "it has no ctrlrange".to_string()
            };
            return Err(self.malformed(
                name,
                format!(
                    "is a motor without torque limits that push both ways ({given}): the \
                     plant saturates every torque at them (at 0 without a ctrlrange), so the \
                     controllers' torques would not reach the motor; give it \
                     ctrlrange=\"LOWER UPPER\" in N m with LOWER < 0 < UPPER, e.g. \
                     ctrlrange=\"-45 45\" as assets/ankle_fourbar.xml does"
                ),
            ));
        }
        Ok(a)
    }
}

impl Indices {
    /// Finds every object `names` names in `model` (`path` names the model in errors).
    pub(super) fn find(
        model: &MjModel,
        path: &Path,
        names: &RobotNames,
    ) -> Result<Self, PlantError> {
        let f = Finder { model, path };
        let mut idx = Self {
            readout: Readout::State,
            actuators: [0; 2],
            joints: [0; 2],
            motor_qpos: [0; 2],
            joint_qpos: [0; 2],
            joint_dofs: [0; 2],
            motor_dofs: [0; 2],
            loops: [0; 2],
        };
        let mut motors = [0; 2];
        for i in 0..2 {
            let m = f.hinge(&names.motors[i])?;
            let j = f.ankle_joint(&names.joints[i])?;
            motors[i] = m;
            idx.joints[i] = j;
            idx.motor_qpos[i] = model.jnt_qposadr()[m] as usize;
            idx.joint_qpos[i] = model.jnt_qposadr()[j] as usize;
            idx.motor_dofs[i] = model.jnt_dofadr()[m] as usize;
            idx.joint_dofs[i] = model.jnt_dofadr()[j] as usize;
            idx.actuators[i] = f.motor(&names.actuators[i], &names.motors[i], m)?;
            let e = f.id("equality", MjtObjBase::mjOBJ_EQUALITY, &names.loops[i])?;
            if model.eq_type()[e] != MjtEq::mjEQ_CONNECT {
                return Err(f.malformed(&names.loops[i], "is not an equality <connect>".into()));
            }
            idx.loops[i] = e;
        }
        if let Sensors::Named(s) = &names.sensors {
            let (pos, vel) = (MjtSensor::mjSENS_JOINTPOS, MjtSensor::mjSENS_JOINTVEL);
            let pair = |sensors: &[String; 2], joints: [usize; 2], kind| {
                Ok::<_, PlantError>([
                    f.sensor(&sensors[0], joints[0], kind)?,
                    f.sensor(&sensors[1], joints[1], kind)?,
                ])
            };
            idx.readout = Readout::Sensors {
                motor_pos: pair(&s.motor_pos, motors, pos)?,
                motor_vel: pair(&s.motor_vel, motors, vel)?,
                joint_pos: pair(&s.joint_pos, idx.joints, pos)?,
                joint_vel: pair(&s.joint_vel, idx.joints, vel)?,
            };
        }
        Ok(idx)
    }
}
