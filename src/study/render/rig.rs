//! Puts the MuJoCo model in a logged pose without simulating: the motor hinges at psi, the
//! foot's hinges at q, and each rod's ball joint turned so that the rod points from its crank
//! tip to its foot ball point (a rod with two ball ends has no other state that shows: its
//! spin about its own axis is invisible on a capsule). Then `mj_forward` computes every
//! frame the renderer draws.
//!
//! And the projection of a 3D point into a rendered picture, from MuJoCo's own camera
//! (`mjvGLCamera`: position, forward, up, frustum), as `mjr_render` sets it up: a `glFrustum`
//! of half-width `0.5 * width/height * (top - bottom)` about `frustum_center` at
//! `frustum_near`, looking along `forward`.

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::trace::Pose;
use crate::plant::RobotNames;

/// The name of the visual-only marker on the toe (`assets/ankle_fourbar.xml`).
pub const TOE_MARKER: &str = "toe_marker";

/// Where the pose goes in `qpos`, and what orients the rods.
#[derive(Debug, Clone)]
pub struct Rig {
    motor_qpos: [usize; 2],
    joint_qpos: [usize; 2],
    rod_ball_qpos: [usize; 2],
    /// The rod bodies (their parent is the crank).
    rod_body: [usize; 2],
    /// The rods' axes in their own frames: towards the lower end site (unit).
    rod_axis: [Vector3<f64>; 2],
    foot_ball_site: [usize; 2],
}

fn find(model: &MjModel, kind: MjtObjBase, name: &str) -> Result<usize, String> {
    model
        .name_to_id(kind, name)
        .ok_or_else(|| format!("the model has no {kind:?} named '{name}'"))
}

impl Rig {
    /// Finds the joints, bodies and sites of the default robot's ankle in `model`.
    ///
    /// # Errors
    /// A message naming what the model lacks.
    pub fn new(model: &MjModel) -> Result<Self, String> {
        Self::named(model, &RobotNames::default())
    }

    /// Finds the joints, bodies and sites of the ankle in `model` by `names`.
    ///
    /// # Errors
    /// A message naming what the model lacks.
    pub fn named(model: &MjModel, names: &RobotNames) -> Result<Self, String> {
        let joint = |name: &str| find(model, MjtObjBase::mjOBJ_JOINT, name);
        let site = |name: &str| find(model, MjtObjBase::mjOBJ_SITE, name);
        let qpos = |id: usize| model.jnt_qposadr()[id] as usize;
        let mut rig = Self {
            motor_qpos: [0; 2],
            joint_qpos: [0; 2],
            rod_ball_qpos: [0; 2],
            rod_body: [0; 2],
            rod_axis: [Vector3::z(); 2],
            foot_ball_site: [0; 2],
        };
        for i in 0..2 {
            rig.motor_qpos[i] = qpos(joint(&names.motors[i])?);
            rig.joint_qpos[i] = qpos(joint(&names.joints[i])?);
            let ball = joint(&names.rod_balls[i])?;
            if model.jnt_type()[ball] != MjtJoint::mjJNT_BALL {
                return Err(format!("'{}' is not a ball joint", names.rod_balls[i]));
            }
            rig.rod_ball_qpos[i] = qpos(ball);
            rig.rod_body[i] = model.jnt_bodyid()[ball] as usize;
            let end = site(&names.rod_ends[i])?;
            if model.site_bodyid()[end] as usize != rig.rod_body[i] {
                return Err(format!("'{}' is not on the rod", names.rod_ends[i]));
            }
            let axis = Vector3::from(model.site_pos()[end]);
            rig.rod_axis[i] = axis
                .try_normalize(1e-9)
                .ok_or_else(|| format!("'{}' sits at its rod's origin", names.rod_ends[i]))?;
            rig.foot_ball_site[i] = site(&names.foot_balls[i])?;
        }
        Ok(rig)
    }

    /// Sets `data` to `pose` at rest and computes positions (`mj_forward`).
    pub fn set<M: ModelType>(&self, data: &mut MjData<M>, pose: &Pose) {
        {
            let qpos = data.qpos_mut();
            for i in 0..2 {
                qpos[self.motor_qpos[i]] = pose.psi[i];
                qpos[self.joint_qpos[i]] = pose.q[i];
                qpos[self.rod_ball_qpos[i]..self.rod_ball_qpos[i] + 4]
                    .copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
            }
        }
        data.qvel_mut().fill(0.0);
        data.kinematics();
        // With the balls at identity, the rod frame is the crank's: turn the rod's axis onto
        // the direction from its crank tip (the rod's origin) to its foot ball point.
        let mut quats = [[1.0, 0.0, 0.0, 0.0]; 2];
        for i in 0..2 {
            let b = self.rod_body[i];
            let frame = Matrix3::from_row_slice(&data.xmat()[b]);
            let tip = Vector3::from(data.xpos()[b]);
            let ball = Vector3::from(data.site_xpos()[self.foot_ball_site[i]]);
            let local = frame.transpose() * (ball - tip);
            let q = UnitQuaternion::rotation_between(&self.rod_axis[i], &local)
                .unwrap_or_else(UnitQuaternion::identity);
            quats[i] = [q.w, q.i, q.j, q.k];
        }
        let qpos = data.qpos_mut();
        for i in 0..2 {
            qpos[self.rod_ball_qpos[i]..self.rod_ball_qpos[i] + 4].copy_from_slice(&quats[i]);
        }
        data.forward();
    }
}

/// A point of the foot body at q = 0 (its world position in the assembled pose): the toe
/// marker's centre, for [`crate::plant::kinematics::AnkleGeometry::foot_point`].
///
/// # Errors
/// A message if the model has no such geom.
pub fn marker_at_rest(model: &MjModel) -> Result<(Vector3<f64>, f64), String> {
    let id = find(model, MjtObjBase::mjOBJ_GEOM, TOE_MARKER)?;
    let mut data = MjData::new(model);
    data.forward();
    Ok((
        Vector3::from(data.geom_xpos()[id]),
        model.geom_size()[id][0],
    ))
}

/// The camera a picture was drawn with, and the picture's size: projects world points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    pos: Vector3<f64>,
    forward: Vector3<f64>,
    up: Vector3<f64>,
    right: Vector3<f64>,
    center: f64,
    half_width: f64,
    bottom: f64,
    top: f64,
    near: f64,
    orthographic: bool,
    width: f64,
    height: f64,
}

impl Projection {
    /// From the scene's two cameras, averaged as `mjr_render` does for a mono picture, and the
    /// viewport size, px.
    pub fn new(cameras: &[MjvGLCamera; 2], width: u32, height: u32) -> Self {
        let cam = cameras[0].average_camera(&cameras[1]);
        let v = |a: [f32; 3]| Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
        let (forward, up) = (v(cam.forward), v(cam.up));
        let (w, h) = (f64::from(width), f64::from(height));
        let (bottom, top) = (f64::from(cam.frustum_bottom), f64::from(cam.frustum_top));
        let half_width = if cam.frustum_width != 0.0 {
            f64::from(cam.frustum_width)
        } else {
            0.5 * w / h * (top - bottom)
        };
        Self {
            pos: v(cam.pos),
            forward,
            up,
            right: forward.cross(&up),
            center: f64::from(cam.frustum_center),
            half_width,
            bottom,
            top,
            near: f64::from(cam.frustum_near),
            orthographic: cam.orthographic != 0,
            width: w,
            height: h,
        }
    }

    /// Where `p` lands in the picture: (column, row) in pixels from the top-left corner
    /// (pixel (i, j) covers [i, i+1) x [j, j+1)), and its depth along the view axis, m.
    /// `None` behind the camera.
    pub fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        let d = p - self.pos;
        let (x, y, z) = (d.dot(&self.right), d.dot(&self.up), d.dot(&self.forward));
        if !self.orthographic && z <= 0.0 {
            return None;
        }
        let scale = if self.orthographic {
            1.0
        } else {
            self.near / z
        };
        let ndc_x = (x * scale - self.center) / self.half_width;
        let ndc_y = (2.0 * y * scale - (self.top + self.bottom)) / (self.top - self.bottom);
        Some((
            0.5 * (ndc_x + 1.0) * self.width,
            0.5 * (1.0 - ndc_y) * self.height,
            z,
        ))
    }
}
