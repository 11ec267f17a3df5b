//! The MuJoCo model of the robot as it really is: the bundled (or given) MJCF with the
//! `[plant]` table's mechanism effects and torque bandwidth put in with MuJoCo's own model
//! editing (`mjSpec`), then compiled.
//!
//! | effect | what is edited |
//! |---|---|
//! | motor / ankle friction | the hinge's `frictionloss` (added to the model's) |
//! | motor / ankle damping, rotor inertia | the hinge's `damping`, `armature` (added) |
//! | backlash | a second hinge `play_<leg>` on each crank body, same anchor and axis as the motor, limited to +/- half the play with a stiff limit (solref 2 ms, like the loops) |
//! | payload | a sphere geom of that mass on the foot body |
//! | crank radius | the rod body's position and the crank-tip site and geom, along the crank |
//! | rod length | the rod-end site and the rod geom, along the rod |
//! | ball point | the foot-ball site |
//! | torque bandwidth | the motor actuators' `dyntype = filterexact`, time constant 1 / (2 pi f) |
//!
//! A geometry error opens the loops at qpos0, so the variant starts from an assembled pose
//! instead: the foot level (q = 0), each motor at the angle that closes its loop (the
//! closed-form inverse map of the perturbed geometry) and each rod pointed from its crank tip
//! to its ball point. A geometry that cannot close its loops there is refused
//! ([`PlantError::Assembly`]) before anything runs.

use std::path::PathBuf;
use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_editing::{MjSpec, MjtLimited, SpecItem};
use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};

use super::manifest::{RobotManifest, RobotNames};
use super::mujoco::{ModelSource, Plant, PlantError};
use crate::plant::kinematics::AnkleGeometry;
use crate::plant::robot::Robot;
use crate::plant::spec::{GeometrySpec, MechanismSpec, PlantSpec, PlantSpecError};

/// Constraint impedance of the stiff elements (dry friction, the ends of the play), as the
/// model's loop equalities have it: a constraint that gives ~nothing under load.
const STIFF_SOLIMP: [f64; 5] = [0.9999, 0.9999, 0.001, 0.5, 2.0];

/// Largest loop gap accepted at the assembled start pose, m.
const ASSEMBLY_TOLERANCE_M: f64 = 1e-6;

fn edit_error(path: &std::path::Path, e: impl std::fmt::Display) -> PlantError {
    PlantError::Load {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Plant {
    /// The variant for `spec` when it edits the model (mechanism effects or the torque
    /// bandwidth), else None: this plant is the one to run, unchanged.
    ///
    /// # Errors
    /// As for [`Plant::variant`].
    pub fn variant_for(&self, spec: &PlantSpec) -> Result<Option<Plant>, PlantError> {
        if spec.edits_model() {
            self.variant(spec).map(Some)
        } else {
            Ok(None)
        }
    }

    /// The robot's sensor and actuator stages and disturbances for `spec`, at this plant's
    /// timestep, the torque-speed limit's stall torque being each motor's upper limit.
    ///
    /// With `calibrate_zero` the encoders read zero where this plant's motors stand at its
    /// start pose (the foot level).
    ///
    /// # Errors
    /// [`PlantSpecError`] from the spec's check.
    pub fn robot(&self, spec: &PlantSpec, seed: u64) -> Result<Robot, PlantSpecError> {
        let limit = self.torque_limit();
        Ok(Robot::new(
            spec.clone(),
            seed,
            self.timestep(),
            [limit[0][1], limit[1][1]],
        )?
        .with_zero_at(self.start_motor_angles()))
    }

    /// The plant as the `[plant]` table's mechanism and torque bandwidth make it: the same
    /// model source with MuJoCo's own elements edited (see the module's table), compiled, and
    /// started from an assembled pose. The sensor and actuator stages and the disturbances
    /// are not in the model: they are the [`crate::plant::robot::Robot`]'s.
    ///
    /// # Errors
    /// [`PlantError::Load`] if MuJoCo refuses an edit, [`PlantError::Missing`] for a model
    /// without the bundled model's names, [`PlantError::Assembly`] for a geometry that does
    /// not close its loops.
    pub fn variant(&self, spec: &PlantSpec) -> Result<Plant, PlantError> {
        let path = self.path().to_path_buf();
        let mut mjs = spec_of(self.source(), &path)?;
        apply_limits(&mut mjs, self.manifest(), &path)?;
        let edit = Edit {
            model: self.model(),
            names: self.names(),
            path: &path,
        };
        let m = &spec.mechanism;
        add_friction(&mut mjs, &edit, m)?;
        let geometry = self.geometry()?;
        let perturbed = perturb_geometry(&mut mjs, &edit, &geometry, &m.geometry)?;
        add_backlash(&mut mjs, &edit, m)?;
        add_payload(&mut mjs, &edit, m)?;
        add_bandwidth(&mut mjs, &edit, spec)?;

        let compiled = mjs.compile().map_err(|e| edit_error(&path, e))?;
        let mut plant = Plant::from_compiled(
            Arc::new(compiled),
            path.clone(),
            self.source().clone(),
            self.manifest_arc(),
        )?;
        if !m.geometry.is_nominal() {
            let qpos = assembled_pose(&plant, &perturbed)?;
            plant.set_initial_qpos(qpos);
        }
        plant.reset();
        Ok(plant)
    }
}

/// What a variant's edits need of the base plant: its compiled model (to find bodies, axes
/// and the names it has), the robot's names, and the model file for messages.
struct Edit<'a> {
    model: &'a MjModel,
    names: &'a RobotNames,
    path: &'a std::path::Path,
}

impl Edit<'_> {
    /// A name the edit needs that the model lacks, listing those it has.
    fn missing(&self, kind: &'static str, name: &str) -> PlantError {
        PlantError::Missing {
            path: self.path.to_path_buf(),
            kind,
            name: name.to_string(),
            known: super::model_check::names_of(self.model, kind_of(kind)),
        }
    }

    /// The name of the body a joint moves.
    fn body_of_joint(&self, joint: &str) -> Result<String, PlantError> {
        let j = self
            .model
            .name_to_id(MjtObjBase::mjOBJ_JOINT, joint)
            .ok_or_else(|| self.missing("joint", joint))?;
        let b = self.model.jnt_bodyid()[j] as usize;
        self.model
            .id_to_name(MjtObjBase::mjOBJ_BODY, b)
            .map(str::to_string)
            .ok_or_else(|| self.missing("named body of joint", joint))
    }
}

/// Friction, damping, armature: added to the model's own, on the motor hinges and the ankle
/// joints.
fn add_friction(mjs: &mut MjSpec, edit: &Edit<'_>, m: &MechanismSpec) -> Result<(), PlantError> {
    let hinges = [
        (
            &edit.names.motors,
            m.motor_friction_nm,
            m.motor_damping_nms,
            Some(m.motor_armature_kgm2),
        ),
        (
            &edit.names.joints,
            m.joint_friction_nm,
            m.joint_damping_nms,
            None,
        ),
    ];
    for (joints, friction, damping, armature) in hinges {
        for i in 0..2 {
            let j = mjs
                .joint_mut(&joints[i])
                .ok_or_else(|| edit.missing("joint", &joints[i]))?;
            if friction.0[i] > 0.0 {
                j.set_frictionloss(j.frictionloss() + friction.0[i]);
                // Stiff dry friction: MuJoCo's default (solref 20 ms) lets a loaded joint
                // creep; 2 ms (the loops' time constant) holds it as real friction does.
                *j.solref_friction_mut() = [0.002, 1.0];
                *j.solimp_friction_mut() = STIFF_SOLIMP;
            }
            j.damping_mut()[0] += damping.0[i];
            if let Some(a) = armature {
                j.set_armature(j.armature() + a.0[i]);
            }
        }
    }
    Ok(())
}

/// Geometry: crank radius, rod length and ball points moved by the table's errors; returns
/// the perturbed geometry (the nominal one where nothing moves).
fn perturb_geometry(
    mjs: &mut MjSpec,
    edit: &Edit<'_>,
    geometry: &AnkleGeometry,
    g: &GeometrySpec,
) -> Result<AnkleGeometry, PlantError> {
    let mut perturbed = geometry.clone();
    for i in 0..2 {
        let leg = ["left", "right"][i];
        let (dr, dl) = (g.crank_radius_mm.0[i] * 1e-3, g.rod_length_mm.0[i] * 1e-3);
        let dball = Vector3::new(g.ball_x_mm.0[i], g.ball_y_mm.0[i], g.ball_z_mm.0[i]) * 1e-3;
        if dr == 0.0 && dl == 0.0 && dball == Vector3::zeros() {
            continue;
        }
        let nominal = &geometry.legs[i];
        let radius_scale = (nominal.crank_radius + dr) / nominal.crank_radius;
        let length_scale = (nominal.rod_length + dl) / nominal.rod_length;
        // The crank tip: the rod body's origin in the crank's frame, its radial part
        // scaled (the crank axis is the motor hinge's, through the crank body's origin).
        let rod_body = edit.body_of_joint(&edit.names.rod_balls[i])?;
        let b = mjs
            .body_mut(&rod_body)
            .ok_or_else(|| edit.missing("body", &rod_body))?;
        let p = *b.pos();
        *b.pos_mut() = scale_radial(
            p,
            model_motor_axis(edit.model, edit.names, i)?,
            radius_scale,
        );
        for (site, scale, radial) in [
            (format!("crank_tip_{leg}"), radius_scale, true),
            (edit.names.rod_ends[i].clone(), length_scale, false),
        ] {
            if let Some(s) = mjs.site_mut(&site) {
                let p = *s.pos();
                *s.pos_mut() = if radial {
                    scale_radial(p, model_motor_axis(edit.model, edit.names, i)?, scale)
                } else {
                    p.map(|x| x * scale)
                };
            } else if !radial {
                return Err(edit.missing("site", &site));
            }
        }
        for (geom, scale) in [
            (format!("crank_{leg}"), radius_scale),
            (format!("rod_{leg}"), length_scale),
        ] {
            if let Some(gm) = mjs.geom_mut(&geom) {
                let f = *gm.fromto();
                // fromto starts at the body origin: scale the far end.
                *gm.fromto_mut() = [f[0], f[1], f[2], f[3] * scale, f[4] * scale, f[5] * scale];
            }
        }
        let s = mjs
            .site_mut(&edit.names.foot_balls[i])
            .ok_or_else(|| edit.missing("site", &edit.names.foot_balls[i]))?;
        let p = *s.pos();
        *s.pos_mut() = [p[0] + dball.x, p[1] + dball.y, p[2] + dball.z];
        let l = &mut perturbed.legs[i];
        l.crank_radius += dr;
        l.rod_length += dl;
        l.foot_ball += dball;
    }
    Ok(perturbed)
}

/// Backlash: a limited second hinge on each crank, about the motor's axis.
fn add_backlash(mjs: &mut MjSpec, edit: &Edit<'_>, m: &MechanismSpec) -> Result<(), PlantError> {
    for i in 0..2 {
        let play = m.backlash_rad.0[i];
        if play == 0.0 {
            continue;
        }
        let crank = edit.body_of_joint(&edit.names.motors[i])?;
        let motor = edit
            .model
            .name_to_id(MjtObjBase::mjOBJ_JOINT, &edit.names.motors[i])
            .ok_or_else(|| edit.missing("joint", &edit.names.motors[i]))?;
        let (pos, axis) = (edit.model.jnt_pos()[motor], edit.model.jnt_axis()[motor]);
        let b = mjs
            .body_mut(&crank)
            .ok_or_else(|| edit.missing("body", &crank))?;
        let j = b.add_joint();
        j.set_name(&play_joint(i))
            .map_err(|e| edit_error(edit.path, e))?;
        j.set_type(MjtJoint::mjJNT_HINGE);
        *j.pos_mut() = pos;
        *j.axis_mut() = axis;
        *j.range_mut() = [-0.5 * play, 0.5 * play];
        j.set_limited(MjtLimited::mjLIMITED_TRUE);
        *j.solref_limit_mut() = [0.002, 1.0];
        *j.solimp_limit_mut() = STIFF_SOLIMP;
        j.damping_mut()[0] = 1e-3;
        j.set_armature(1e-5);
    }
    Ok(())
}

/// Payload on the foot: a small sphere of the payload's mass, with no contact.
fn add_payload(mjs: &mut MjSpec, edit: &Edit<'_>, m: &MechanismSpec) -> Result<(), PlantError> {
    if m.payload_kg > 0.0 {
        let foot = edit.body_of_joint(&edit.names.joints[1])?;
        let b = mjs
            .body_mut(&foot)
            .ok_or_else(|| edit.missing("body", &foot))?;
        let geom = b.add_geom();
        geom.set_name("payload")
            .map_err(|e| edit_error(edit.path, e))?;
        geom.set_type(MjtGeomBase::mjGEOM_SPHERE);
        *geom.size_mut() = [0.012, 0.0, 0.0];
        *geom.pos_mut() = m.payload_pos_m;
        geom.set_mass(m.payload_kg);
        geom.set_contype(0);
        geom.set_conaffinity(0);
        *geom.rgba_mut() = [0.8, 0.2, 0.2, 1.0];
    }
    Ok(())
}

/// Torque bandwidth: first-order actuator dynamics (MuJoCo's filterexact).
fn add_bandwidth(mjs: &mut MjSpec, edit: &Edit<'_>, spec: &PlantSpec) -> Result<(), PlantError> {
    if let Some(hz) = spec.actuator.bandwidth_hz {
        for name in &edit.names.actuators {
            let a = mjs
                .actuator_mut(name)
                .ok_or_else(|| edit.missing("actuator", name))?;
            a.set_dyntype(MjtDyn::mjDYN_FILTEREXACT);
            a.dynprm_mut()[0] = 1.0 / (2.0 * std::f64::consts::PI * hz);
        }
    }
    Ok(())
}

/// The MuJoCo object type of a [`PlantError::Missing`]'s kind.
fn kind_of(kind: &str) -> MjtObjBase {
    match kind {
        "joint" => MjtObjBase::mjOBJ_JOINT,
        "site" => MjtObjBase::mjOBJ_SITE,
        "actuator" => MjtObjBase::mjOBJ_ACTUATOR,
        _ => MjtObjBase::mjOBJ_BODY,
    }
}

/// MuJoCo's editable model of `source` (`path` names it in errors).
pub(super) fn spec_of(source: &ModelSource, path: &std::path::Path) -> Result<MjSpec, PlantError> {
    match source {
        ModelSource::File(p) => MjSpec::from_xml(p),
        ModelSource::Xml(text) => MjSpec::from_xml_string(text),
    }
    .map_err(|e| edit_error(path, e))
}

/// Writes the manifest's overrides of the joint ranges and torque limits into the model, as
/// if the MJCF had them.
pub(super) fn apply_limits(
    mjs: &mut MjSpec,
    manifest: &RobotManifest,
    path: &std::path::Path,
) -> Result<(), PlantError> {
    let (names, limits) = (&manifest.names, &manifest.limits);
    let missing = |kind: &'static str, name: &str| PlantError::Missing {
        path: path.to_path_buf(),
        kind,
        name: name.to_string(),
        known: "see the model".into(),
    };
    for (name, range) in names.joints.iter().zip(limits.joint_range()) {
        if let Some(r) = range {
            let j = mjs.joint_mut(name).ok_or_else(|| missing("joint", name))?;
            *j.range_mut() = r;
            j.set_limited(MjtLimited::mjLIMITED_TRUE);
        }
    }
    for (name, range) in names.actuators.iter().zip(limits.torque()) {
        if let Some(r) = range {
            let a = mjs
                .actuator_mut(name)
                .ok_or_else(|| missing("actuator", name))?;
            *a.ctrlrange_mut() = r;
            a.set_ctrllimited(MjtLimited::mjLIMITED_TRUE);
        }
    }
    Ok(())
}

/// The name of leg `i`'s backlash hinge.
pub fn play_joint(i: usize) -> String {
    format!("play_{}", ["left", "right"][i])
}

fn model_motor_axis(
    model: &MjModel,
    names: &RobotNames,
    i: usize,
) -> Result<Vector3<f64>, PlantError> {
    let id = model
        .name_to_id(MjtObjBase::mjOBJ_JOINT, &names.motors[i])
        .ok_or_else(|| PlantError::Missing {
            path: PathBuf::from("<model>"),
            kind: "joint",
            name: names.motors[i].clone(),
            known: super::model_check::names_of(model, MjtObjBase::mjOBJ_JOINT),
        })?;
    Ok(v3(&model.jnt_axis()[id]).normalize())
}

/// Scales the part of `p` perpendicular to `axis` by `s`.
fn scale_radial(p: [f64; 3], axis: Vector3<f64>, s: f64) -> [f64; 3] {
    let v = v3(&p);
    let along = v.dot(&axis) * axis;
    let out = along + (v - along) * s;
    [out.x, out.y, out.z]
}

/// The assembled start pose of a plant whose geometry is `geometry`: the foot at q = 0, the
/// motors at the inverse map's angles, the rods along crank tip to ball point.
fn assembled_pose(plant: &Plant, geometry: &AnkleGeometry) -> Result<Vec<f64>, PlantError> {
    let psi = geometry
        .inverse(Vector2::zeros())
        .map_err(|e| PlantError::Assembly {
            path: plant.path().to_path_buf(),
            reason: format!("{e} at the level foot (q = 0)"),
        })?;
    let model = plant.model();
    let names = plant.names();
    let mut data = MjData::new(model);
    data.reset();
    let joint = |name: &str| {
        model
            .name_to_id(MjtObjBase::mjOBJ_JOINT, name)
            .expect("checked")
    };
    for i in 0..2 {
        let adr = model.jnt_qposadr()[joint(&names.motors[i])] as usize;
        data.qpos_mut()[adr] = psi[i];
    }
    data.forward();
    for i in 0..2 {
        let ball = joint(&names.rod_balls[i]);
        let crank_body = model.jnt_bodyid()[joint(&names.motors[i])] as usize;
        let r = data.xmat()[crank_body];
        let r_crank = Matrix3::new(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]);
        let tip = v3(&data.xanchor()[ball]);
        let site = model
            .name_to_id(MjtObjBase::mjOBJ_SITE, &names.foot_balls[i])
            .expect("checked");
        let target = v3(&data.site_xpos()[site]);
        let rod_end = model
            .name_to_id(MjtObjBase::mjOBJ_SITE, &names.rod_ends[i])
            .expect("checked");
        // The rod's own direction (the rod-end site in the rod's frame), and where it must
        // point, in the rod body's default frame (its quaternion relative to the crank).
        let rod_local = v3(&model.site_pos()[rod_end]);
        let bq = model.body_quat()[model.jnt_bodyid()[ball] as usize];
        let default =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(bq[0], bq[1], bq[2], bq[3]));
        let want = default.inverse() * (r_crank.transpose() * (target - tip));
        let q = UnitQuaternion::rotation_between(&rod_local, &want).ok_or_else(|| {
            PlantError::Assembly {
                path: plant.path().to_path_buf(),
                reason: format!("leg {i}: the rod cannot be turned to its ball point"),
            }
        })?;
        let adr = model.jnt_qposadr()[ball] as usize;
        let qp = data.qpos_mut();
        qp[adr] = q.w;
        qp[adr + 1] = q.i;
        qp[adr + 2] = q.j;
        qp[adr + 3] = q.k;
    }
    data.forward();
    for i in 0..2 {
        let site = |n: &str| {
            v3(&data.site_xpos()[model
                .name_to_id(MjtObjBase::mjOBJ_SITE, n)
                .expect("checked")])
        };
        let gap = (site(&names.rod_ends[i]) - site(&names.foot_balls[i])).norm();
        if gap > ASSEMBLY_TOLERANCE_M {
            return Err(PlantError::Assembly {
                path: plant.path().to_path_buf(),
                reason: format!(
                    "the {} loop stays {:.3} mm open at the assembled pose",
                    ["left", "right"][i],
                    gap * 1e3
                ),
            });
        }
    }
    Ok(data.qpos().to_vec())
}
