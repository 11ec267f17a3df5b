//! A mapping's Jacobian dq/dpsi against the simulator's own, by finite differences.
//!
//! The Jacobian-transpose PD (Eq. 9) turns joint torques into motor torques through the
//! mapping's Jacobian, so a network that estimates the joint angles well can still mislead the
//! PD if its slopes are off. This check measures the slopes in MuJoCo, as one would on a rig:
//! at poses over the joint range, a stiff servo holds the motors at psi +- h along each motor
//! in turn (as the dataset sweep holds them, [`crate::mapping::dataset`]), the closed loops
//! settle, and the joint angles MuJoCo settles to give
//! `J_sim = [dq_1 dq_2] [dpsi_1 dpsi_2]^-1`, with the *measured* motor-angle differences (the
//! servo's small error under the foot's weight cancels). Each mapping's Jacobian at the
//! measured centre is compared with it: the relative error `|J - J_sim|_F / |J_sim|_F`.
//!
//! The poses' actuator angles come from the robot's exact inverse map (the harness's, not a
//! controller's knowledge), on a [`POSES_PER_AXIS`]-square grid over the joint range less
//! [`RANGE_MARGIN`] at each end, so no pose rests on a stop.

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use crate::mapping::Mapping;
use crate::mapping::dataset::{DatasetSettings, Servo};
use crate::plant::{Plant, PlantError};

/// Poses per joint axis (a square grid).
pub const POSES_PER_AXIS: usize = 7;
/// The fraction of each joint's range left out at either end.
pub const RANGE_MARGIN: f64 = 0.1;
/// The finite-difference step on each motor, rad.
pub const STEP_RAD: f64 = 0.01;
/// The largest RMS over the poses of the relative Jacobian error a mapping may have: 5 %, a
/// 5 % error in the Jacobian-transpose PD's torque mapping on average.
pub const BOUND_RMS: f64 = 0.05;
/// The largest relative error at any one pose: 25 %. A smooth network fits the joint angles
/// far better than their slopes: today's network, 0.27 mrad RMS in Fig. 3, has 2.9 % RMS and
/// 13.5 % at its worst pose (the G1-class robot's: 2.9 % and 13.1 %), while the exact map
/// agrees with the simulator to 1e-4 %; a PD with the gain margin of the tuned ones
/// tolerates a quarter more or less loop gain at one pose, and a network of another robot is
/// off by far more (see the tests).
pub const BOUND_MAX: f64 = 0.25;

/// Steps the servo holds each point before reading (the loops settle to ~1e-9 rad).
const SETTLE_STEPS: usize = 300;

/// One mapping's errors against the simulator's Jacobian.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianErrors {
    /// The mapping's name.
    pub mapping: String,
    /// RMS over the poses of the relative error.
    pub rel_rms: f64,
    /// The largest relative error.
    pub rel_max: f64,
    /// The joint pose (pitch, roll) of the largest, rad.
    pub worst_pose_rad: [f64; 2],
    /// Whether `rel_rms` is within [`BOUND_RMS`] and `rel_max` within [`BOUND_MAX`].
    pub passes: bool,
}

/// The whole check.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianCheck {
    /// Poses measured.
    pub poses: usize,
    /// Poses of the grid the exact inverse map could not reach (left out).
    pub unreachable: usize,
    /// The finite-difference step, rad.
    pub step_rad: f64,
    /// The bound on the RMS of the relative error.
    pub bound_rms: f64,
    /// The bound on its largest value.
    pub bound_max: f64,
    /// Per mapping, in the order given.
    pub mappings: Vec<JacobianErrors>,
}

impl JacobianCheck {
    /// Whether every mapping passes.
    pub fn passes(&self) -> bool {
        self.mappings.iter().all(|m| m.passes)
    }
}

/// Holds the motors at `target` with `servo` and returns the measured motor angles and the
/// true joint angles once settled.
fn hold(
    plant: &mut Plant,
    servo: &Servo,
    setpoint: &mut Vector2<f64>,
    target: Vector2<f64>,
) -> Result<(Vector2<f64>, Vector2<f64>), PlantError> {
    servo.hold(plant, setpoint, target)?;
    Ok((plant.measure().psi, plant.joint_truth().q))
}

/// Runs the check of the module docs on `plant` for each of `mappings`.
///
/// # Errors
/// A failing simulation.
pub fn check(plant: &mut Plant, mappings: &[&dyn Mapping]) -> Result<JacobianCheck, PlantError> {
    let geometry = plant.geometry()?;
    plant.reset();
    let mut setpoint = plant.measure().psi;
    // The dataset sweep's servo, held longer: a slope needs a closer settle than a value.
    let servo = Servo {
        settle_steps: SETTLE_STEPS,
        ..Servo::of(&DatasetSettings::default())
    };
    let n = POSES_PER_AXIS;
    let at = |i: usize| RANGE_MARGIN + (1.0 - 2.0 * RANGE_MARGIN) * i as f64 / (n - 1) as f64;
    let mut errors = vec![Vec::new(); mappings.len()];
    let mut unreachable = 0;
    for i in 0..n {
        for jj in 0..n {
            // A boustrophedon, so consecutive poses are neighbours.
            let j = if i % 2 == 0 { jj } else { n - 1 - jj };
            let pose = geometry.joint_at_fraction(at(i), at(j));
            let Ok(psi) = geometry.inverse(pose) else {
                unreachable += 1;
                continue;
            };
            let (centre, q) = hold(plant, &servo, &mut setpoint, psi)?;
            let mut dpsi = Matrix2::zeros();
            let mut dq = Matrix2::zeros();
            for k in 0..2 {
                let mut e = Vector2::zeros();
                e[k] = STEP_RAD;
                let (psi_plus, q_plus) = hold(plant, &servo, &mut setpoint, psi + e)?;
                let (psi_minus, q_minus) = hold(plant, &servo, &mut setpoint, psi - e)?;
                dpsi.set_column(k, &(psi_plus - psi_minus));
                dq.set_column(k, &(q_plus - q_minus));
            }
            let Some(inv) = dpsi.try_inverse() else {
                unreachable += 1;
                continue;
            };
            let j_sim = dq * inv;
            for (m, mapping) in mappings.iter().enumerate() {
                let rel = match mapping.joint_and_jacobian(centre) {
                    Ok((_, j)) => (j - j_sim).norm() / j_sim.norm(),
                    Err(_) => f64::INFINITY,
                };
                errors[m].push((rel, [q[0], q[1]]));
            }
        }
    }
    let mappings = mappings
        .iter()
        .zip(errors)
        .map(|(mapping, e)| {
            let rel_rms =
                (e.iter().map(|(r, _)| r * r).sum::<f64>() / e.len().max(1) as f64).sqrt();
            let (rel_max, worst) =
                e.iter()
                    .copied()
                    .fold((0.0_f64, [f64::NAN; 2]), |acc, (r, p)| {
                        if r > acc.0 || r.is_nan() { (r, p) } else { acc }
                    });
            JacobianErrors {
                mapping: mapping.name().to_string(),
                rel_rms,
                rel_max,
                worst_pose_rad: worst,
                passes: !e.is_empty() && rel_rms <= BOUND_RMS && rel_max <= BOUND_MAX,
            }
        })
        .collect();
    Ok(JacobianCheck {
        poses: n * n - unreachable,
        unreachable,
        step_rad: STEP_RAD,
        bound_rms: BOUND_RMS,
        bound_max: BOUND_MAX,
        mappings,
    })
}
