//! Exact kinematics of the 2-RSU parallel ankle, read from the compiled MuJoCo model.
//!
//! For leg i (left, right): crank pivot a_i on axis n_i, crank radius rho_i, crank zero
//! direction u_i and w_i = n_i x u_i, so the crank tip is
//! b_i(psi) = a_i + e_i n_i + rho_i (cos psi u_i + sin psi w_i). The foot ball point c_i(q)
//! follows the foot on the universal joint,
//! c_i(p, r) = O_p + Rot(n_p, p) [ (O_r - O_p) + Rot(n_r, r) (c_i0 - O_r) ].
//! The rod of length l_i closes the loop: |c_i - b_i|^2 = l_i^2, which with d = c_i - a_i - e_i n_i
//! is A cos psi + B sin psi = C, A = d.u_i, B = d.w_i, C = (|d|^2 + rho_i^2 - l_i^2) / (2 rho_i).
//!
//! - Inverse map (joint -> actuator), closed form:
//!   psi_i = atan2(B, A) + s_i acos(C / sqrt(A^2 + B^2)), the sign s_i fixed by the assembled
//!   pose (psi = 0 at q = 0); reachable only where |C| <= sqrt(A^2 + B^2).
//! - Its Jacobian: differentiating the rod condition, with rod vector s_i = c_i - b_i and crank
//!   vector rbar_i = b_i - a_i, dpsi_i/dq_k = (s_i . dc_i/dq_k) / (s_i . (n_i x rbar_i)); it is
//!   singular where a crank reaches dead centre (s_i . (n_i x rbar_i) -> 0).
//! - Forward map (actuator -> joint): Newton-Raphson on the inverse map,
//!   q_{k+1} = q_k - J_ik(q_k)^{-1} (IK(q_k) - psi) (the paper's reference \[2\]).
//!
//! Every geometric value comes from the compiled model at qpos0 (joint anchors and axes, site
//! and body positions), never from a second copy of the numbers.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix2, Rotation3, Unit, Vector2, Vector3};

use crate::plant::manifest::RobotNames;
use crate::types::OutsideWorkspace;

/// Errors in reading the geometry or evaluating the kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// The model lacks a joint or site the kinematics needs.
    #[error("the model has no {kind} named '{name}' (its {kind}s: {known})")]
    Missing {
        /// "joint" or "site".
        kind: &'static str,
        /// The name looked for.
        name: String,
        /// The names of that kind the model has, comma-separated.
        known: String,
    },
    /// The loop is not closed at qpos0, so the rod length is ill-defined.
    #[error(
        "the {leg} loop is not closed at qpos0: rod end and foot ball point are {gap_m:.3e} m apart (assemble the model closed at qpos0)"
    )]
    NotAssembled {
        /// "left" or "right".
        leg: &'static str,
        /// Distance between the rod end and the foot ball point at qpos0, metres.
        gap_m: f64,
    },
    /// A joint's range is written upside down (lower above upper): every angle would be out
    /// of it.
    #[error(
        "the model's {joint} joint's range [{lower}, {upper}] rad is upside down (lower above upper): write it lower first"
    )]
    InvertedRange {
        /// The joint's name.
        joint: String,
        /// The range's first number, rad.
        lower: f64,
        /// Its second, rad.
        upper: f64,
    },
    /// The joint angles put a foot ball point out of its rod's reach.
    #[error(
        "joint angles (pitch {pitch:.4}, roll {roll:.4}) rad cannot be assembled: the {leg} rod cannot reach"
    )]
    Unreachable {
        /// Pitch in radians.
        pitch: f64,
        /// Roll in radians.
        roll: f64,
        /// "left" or "right".
        leg: &'static str,
    },
    /// Newton-Raphson did not converge (outside the workspace or at a singularity).
    #[error(transparent)]
    Outside(#[from] OutsideWorkspace),
}

const LEGS: [&str; 2] = ["left", "right"];

/// One crank-rod leg.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// Crank pivot a_i (shank frame, m).
    pub pivot: Vector3<f64>,
    /// Crank axis n_i (unit).
    pub axis: Vector3<f64>,
    /// Crank zero direction u_i (unit, perpendicular to n_i).
    pub zero_dir: Vector3<f64>,
    /// Offset of the crank tip along the axis, e_i (m).
    pub axial_offset: f64,
    /// Crank radius rho_i (m).
    pub crank_radius: f64,
    /// Rod length l_i (m).
    pub rod_length: f64,
    /// Foot ball point at q = 0, c_i0 (m).
    pub foot_ball: Vector3<f64>,
    /// +1 or -1: which of the two assembly branches the model is built in.
    pub branch: f64,
}

/// The whole mechanism's geometry, from the compiled model.
#[derive(Debug, Clone, PartialEq)]
pub struct AnkleGeometry {
    /// Pitch hinge anchor O_p and axis n_p.
    pub pitch_anchor: Vector3<f64>,
    /// Pitch axis (unit).
    pub pitch_axis: Vector3<f64>,
    /// Roll hinge anchor O_r at q = 0.
    pub roll_anchor: Vector3<f64>,
    /// Roll axis at q = 0 (unit).
    pub roll_axis: Vector3<f64>,
    /// Legs, (left, right).
    pub legs: [Leg; 2],
    /// Joint ranges from the model: rows (pitch, roll), columns (lower, upper), rad.
    pub joint_range: [[f64; 2]; 2],
}

fn object_id(model: &MjModel, kind: MjtObjBase, name: &str) -> Result<usize, KinematicsError> {
    model
        .name_to_id(kind, name)
        .ok_or_else(|| KinematicsError::Missing {
            kind: if kind == MjtObjBase::mjOBJ_JOINT {
                "joint"
            } else {
                "site"
            },
            name: name.to_string(),
            known: crate::plant::model_check::names_of(model, kind),
        })
}

fn joint_id(model: &MjModel, name: &str) -> Result<usize, KinematicsError> {
    object_id(model, MjtObjBase::mjOBJ_JOINT, name)
}

fn site_id(model: &MjModel, name: &str) -> Result<usize, KinematicsError> {
    object_id(model, MjtObjBase::mjOBJ_SITE, name)
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// The foot's pose at some q: its pitch and roll rotations, the roll anchor and roll axis
/// they carry.
struct FootPose {
    pitch: Rotation3<f64>,
    roll: Rotation3<f64>,
    roll_anchor: Vector3<f64>,
    roll_axis: Vector3<f64>,
}

impl AnkleGeometry {
    /// Reads the geometry from a compiled model of the default robot (today's ankle's names,
    /// [`RobotNames::default`]) at qpos0. A plant knows its own robot's:
    /// [`crate::plant::Plant::geometry`].
    ///
    /// # Errors
    /// As [`AnkleGeometry::from_model_named`].
    pub fn from_model(model: &MjModel) -> Result<Self, KinematicsError> {
        Self::from_model_named(model, &RobotNames::default())
    }

    /// Reads the geometry from a compiled model at qpos0, its objects named by `names`.
    ///
    /// # Errors
    /// [`KinematicsError::Missing`] for a missing joint or site,
    /// [`KinematicsError::NotAssembled`] when a loop is open at qpos0.
    pub fn from_model_named(model: &MjModel, names: &RobotNames) -> Result<Self, KinematicsError> {
        let mut data = MjData::new(model);
        data.forward();
        let anchor = |id: usize| v3(&data.xanchor()[id]);
        let axis = |id: usize| v3(&data.xaxis()[id]).normalize();
        let site = |id: usize| v3(&data.site_xpos()[id]);

        let pitch = joint_id(model, &names.joints[0])?;
        let roll = joint_id(model, &names.joints[1])?;
        let mut legs = Vec::with_capacity(2);
        for i in 0..2 {
            let motor = joint_id(model, &names.motors[i])?;
            let ball = joint_id(model, &names.rod_balls[i])?;
            let rod_end = site(site_id(model, &names.rod_ends[i])?);
            let foot_ball = site(site_id(model, &names.foot_balls[i])?);
            let pivot = anchor(motor);
            let n = axis(motor);
            let tip = anchor(ball);
            let rbar = tip - pivot;
            let axial_offset = rbar.dot(&n);
            let radial = rbar - axial_offset * n;
            let crank_radius = radial.norm();
            let rod_length = (rod_end - tip).norm();
            let gap_m = (rod_end - foot_ball).norm();
            if gap_m > 1e-9 {
                return Err(KinematicsError::NotAssembled {
                    leg: LEGS[i],
                    gap_m,
                });
            }
            legs.push(Leg {
                pivot,
                axis: n,
                zero_dir: radial / crank_radius,
                axial_offset,
                crank_radius,
                rod_length,
                foot_ball,
                branch: 1.0,
            });
        }
        let range = model.jnt_range();
        for (joint, id) in [(&names.joints[0], pitch), (&names.joints[1], roll)] {
            let [lower, upper] = range[id];
            if lower > upper {
                return Err(KinematicsError::InvertedRange {
                    joint: joint.clone(),
                    lower,
                    upper,
                });
            }
        }
        let mut geometry = Self {
            pitch_anchor: anchor(pitch),
            pitch_axis: axis(pitch),
            roll_anchor: anchor(roll),
            roll_axis: axis(roll),
            legs: [legs[0].clone(), legs[1].clone()],
            joint_range: [range[pitch], range[roll]],
        };
        // Fix each leg's assembly branch: psi = 0 at q = 0 (the model is closed at qpos0).
        for i in 0..2 {
            let c = geometry.foot_ball(i, Vector2::zeros());
            let (base, half) = geometry.legs[i]
                .branch_angles(c)
                .expect("an assembled loop is reachable at q = 0");
            geometry.legs[i].branch = if wrap(base + half).abs() <= wrap(base - half).abs() {
                1.0
            } else {
                -1.0
            };
        }
        Ok(geometry)
    }

    fn foot_rotations(&self, q: Vector2<f64>) -> (Rotation3<f64>, Rotation3<f64>) {
        let rp = Rotation3::from_axis_angle(&Unit::new_unchecked(self.pitch_axis), q[0]);
        let rr = Rotation3::from_axis_angle(&Unit::new_unchecked(self.roll_axis), q[1]);
        (rp, rr)
    }

    /// Foot ball point c_i at joint angles q.
    pub fn foot_ball(&self, leg: usize, q: Vector2<f64>) -> Vector3<f64> {
        self.foot_point(self.legs[leg].foot_ball, q)
    }

    /// Where a point fixed to the foot (at `p0` when q = 0, shank frame) is at joint angles q.
    pub fn foot_point(&self, p0: Vector3<f64>, q: Vector2<f64>) -> Vector3<f64> {
        self.foot_point_rotated(p0, self.foot_rotations(q))
    }

    /// [`AnkleGeometry::foot_point`] with the foot's rotations already computed.
    fn foot_point_rotated(
        &self,
        p0: Vector3<f64>,
        (rp, rr): (Rotation3<f64>, Rotation3<f64>),
    ) -> Vector3<f64> {
        self.pitch_anchor
            + rp * ((self.roll_anchor - self.pitch_anchor) + rr * (p0 - self.roll_anchor))
    }

    /// Foot ball point and its derivatives dc/dpitch, dc/droll, at the foot pose `pose`.
    fn foot_ball_with_derivatives(
        &self,
        leg: usize,
        pose: &FootPose,
    ) -> (Vector3<f64>, [Vector3<f64>; 2]) {
        let c0 = self.legs[leg].foot_ball;
        let c = pose.roll_anchor + pose.pitch * (pose.roll * (c0 - self.roll_anchor));
        let dc_dp = self.pitch_axis.cross(&(c - self.pitch_anchor));
        let dc_dr = pose.roll_axis.cross(&(c - pose.roll_anchor));
        (c, [dc_dp, dc_dr])
    }

    /// The foot's rotations at q and where they put the roll axis: shared by both legs.
    fn foot_pose(&self, q: Vector2<f64>) -> FootPose {
        let (pitch, roll) = self.foot_rotations(q);
        FootPose {
            roll_anchor: self.pitch_anchor + pitch * (self.roll_anchor - self.pitch_anchor),
            roll_axis: pitch * self.roll_axis,
            pitch,
            roll,
        }
    }

    /// Crank tip b_i at actuator angle psi_i.
    pub fn crank_tip(&self, leg: usize, psi: f64) -> Vector3<f64> {
        let l = &self.legs[leg];
        let w = l.axis.cross(&l.zero_dir);
        l.pivot
            + l.axial_offset * l.axis
            + l.crank_radius * (psi.cos() * l.zero_dir + psi.sin() * w)
    }

    /// Inverse map psi = IK(q), closed form.
    ///
    /// # Errors
    /// [`KinematicsError::Unreachable`] where a rod cannot reach its foot point.
    pub fn inverse(&self, q: Vector2<f64>) -> Result<Vector2<f64>, KinematicsError> {
        let rotations = self.foot_rotations(q);
        let mut psi = Vector2::zeros();
        for i in 0..2 {
            let c = self.foot_point_rotated(self.legs[i].foot_ball, rotations);
            psi[i] = self.leg_angle(i, q, c)?;
        }
        Ok(psi)
    }

    fn leg_angle(
        &self,
        i: usize,
        q: Vector2<f64>,
        c: Vector3<f64>,
    ) -> Result<f64, KinematicsError> {
        let leg = &self.legs[i];
        let (base, half) = leg.branch_angles(c).ok_or(KinematicsError::Unreachable {
            pitch: q[0],
            roll: q[1],
            leg: LEGS[i],
        })?;
        Ok(wrap(base + leg.branch * half))
    }

    /// Inverse map and its Jacobian J_ik = dpsi/dq (rows: left, right; columns: pitch, roll).
    ///
    /// # Errors
    /// [`KinematicsError::Unreachable`] as for [`AnkleGeometry::inverse`].
    pub fn inverse_with_jacobian(
        &self,
        q: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), KinematicsError> {
        let mut psi = Vector2::zeros();
        let mut jac = Matrix2::zeros();
        let pose = self.foot_pose(q);
        for i in 0..2 {
            let (c, dc) = self.foot_ball_with_derivatives(i, &pose);
            psi[i] = self.leg_angle(i, q, c)?;
            let leg = &self.legs[i];
            let b = self.crank_tip(i, psi[i]);
            let s = c - b;
            let rbar = b - leg.pivot;
            let denom = s.dot(&leg.axis.cross(&rbar));
            for k in 0..2 {
                jac[(i, k)] = s.dot(&dc[k]) / denom;
            }
        }
        Ok((psi, jac))
    }

    /// Forward map q = f(psi) by Newton-Raphson from `guess`.
    ///
    /// Converges to machine precision in a handful of iterations inside the workspace.
    ///
    /// # Errors
    /// [`OutsideWorkspace`] when the iteration leaves the assemblable set, meets a singular
    /// Jacobian, or does not converge.
    pub fn forward(
        &self,
        psi: Vector2<f64>,
        guess: Vector2<f64>,
    ) -> Result<Vector2<f64>, OutsideWorkspace> {
        let outside = OutsideWorkspace {
            left: psi[0],
            right: psi[1],
        };
        if !(psi[0].is_finite() && psi[1].is_finite()) {
            return Err(outside);
        }
        let mut q = guess;
        for _ in 0..60 {
            let (psi_q, jac) = self.inverse_with_jacobian(q).map_err(|_| outside)?;
            let residual = psi_q - psi;
            let residual = Vector2::new(wrap(residual[0]), wrap(residual[1]));
            let step = jac.try_inverse().ok_or(outside)? * residual;
            // Damp steps that would jump across the workspace: the map is smooth but the
            // closed-form inverse has no solution beyond the dead centres.
            let norm = step.norm();
            let step = if norm > 0.2 {
                step * (0.2 / norm)
            } else {
                step
            };
            q -= step;
            if !(q[0].is_finite() && q[1].is_finite()) || q.abs().max() > 3.0 {
                return Err(outside);
            }
            if norm < 1e-14 {
                return Ok(q);
            }
        }
        // Accept a solution within a few ulps: Newton stalls at rounding level.
        let psi_q = self.inverse(q).map_err(|_| outside)?;
        if (psi_q - psi).abs().max() < 1e-12 {
            Ok(q)
        } else {
            Err(outside)
        }
    }

    /// Whether q lies within the model's joint ranges, `margin` (rad) inside each bound.
    pub fn within_joint_range(&self, q: Vector2<f64>, margin: f64) -> bool {
        (0..2).all(|k| {
            q[k] >= self.joint_range[k][0] + margin && q[k] <= self.joint_range[k][1] - margin
        })
    }

    /// Actuator angle ranges over the joint-range rectangle: rows (left, right), columns
    /// (min, max). Sampled on a dense grid of the rectangle (the extremes lie on its edges).
    pub fn actuator_range(&self) -> [[f64; 2]; 2] {
        let mut range = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        let n = 60;
        for a in 0..=n {
            for b in 0..=n {
                let q = self.joint_at_fraction(a as f64 / n as f64, b as f64 / n as f64);
                if let Ok(psi) = self.inverse(q) {
                    for i in 0..2 {
                        range[i][0] = range[i][0].min(psi[i]);
                        range[i][1] = range[i][1].max(psi[i]);
                    }
                }
            }
        }
        range
    }

    /// The joint-range point at fractions (fp, fr) in [0, 1] of the pitch and roll ranges.
    pub fn joint_at_fraction(&self, fp: f64, fr: f64) -> Vector2<f64> {
        let [p, r] = self.joint_range;
        Vector2::new(p[0] + fp * (p[1] - p[0]), r[0] + fr * (r[1] - r[0]))
    }
}

impl Leg {
    /// atan2(B, A) and acos(C / sqrt(A^2 + B^2)) for foot point c, or None if unreachable.
    fn branch_angles(&self, c: Vector3<f64>) -> Option<(f64, f64)> {
        let w = self.axis.cross(&self.zero_dir);
        let d = c - self.pivot - self.axial_offset * self.axis;
        let a = d.dot(&self.zero_dir);
        let b = d.dot(&w);
        let rho = self.crank_radius;
        let cc = (d.norm_squared() + rho * rho - self.rod_length * self.rod_length) / (2.0 * rho);
        let r = a.hypot(b);
        let ratio = cc / r;
        if ratio.is_nan() || ratio.abs() > 1.0 {
            return None;
        }
        Some((b.atan2(a), ratio.acos()))
    }
}

/// Wraps an angle to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * ((a + std::f64::consts::PI) / t).floor();
    if w <= -std::f64::consts::PI { w + t } else { w }
}

/// The bundled model's geometry, for unit tests here and in [`crate::mapping`].
#[cfg(test)]
pub(crate) fn bundled_geometry() -> AnkleGeometry {
    let model = MjModel::from_xml(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/ankle_fourbar.xml"
    ))
    .expect("the bundled model loads");
    AnkleGeometry::from_model(&model).expect("geometry")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> AnkleGeometry {
        bundled_geometry()
    }

    #[test]
    fn geometry_matches_the_documented_dimensions() {
        let g = geometry();
        // Model comments: crank 43 mm, rods 184 / 124 mm.
        assert!((g.legs[0].crank_radius - 0.043).abs() < 1e-12);
        assert!((g.legs[1].crank_radius - 0.043).abs() < 1e-12);
        assert!((g.legs[0].rod_length - 0.184).abs() < 1e-12);
        assert!((g.legs[1].rod_length - 0.124).abs() < 1e-12);
        assert!(g.inverse(Vector2::zeros()).unwrap().abs().max() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let g = geometry();
        for &(p, r) in &[(0.0, 0.0), (0.3, -0.2), (-0.7, 0.3), (0.45, 0.3)] {
            let q = Vector2::new(p, r);
            let (_, jac) = g.inverse_with_jacobian(q).unwrap();
            let h = 1e-6;
            for k in 0..2 {
                let mut dq = Vector2::zeros();
                dq[k] = h;
                let fd = (g.inverse(q + dq).unwrap() - g.inverse(q - dq).unwrap()) / (2.0 * h);
                for i in 0..2 {
                    // Central differences: truncation ~h^2 * psi''' ~ 1e-12, rounding ~1e-10.
                    assert!((jac[(i, k)] - fd[i]).abs() < 1e-8, "q={q:?} i={i} k={k}");
                }
            }
        }
    }

    #[test]
    fn wrap_is_in_range() {
        for a in [
            -10.0,
            -std::f64::consts::PI,
            0.0,
            3.0,
            std::f64::consts::PI,
            7.0,
        ] {
            let w = wrap(a);
            assert!(w > -std::f64::consts::PI - 1e-15 && w <= std::f64::consts::PI + 1e-15);
            let turns = (a - w) / std::f64::consts::TAU;
            assert!((turns - turns.round()).abs() < 1e-12);
        }
    }
}
