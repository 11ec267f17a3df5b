//! The actuator-joint mapping q = f(psi) and its Jacobian J = dq/dpsi (the paper's Sec. III-B).
//!
//! Controllers only ever see actuator angles psi = (motor_left, motor_right); they reach the
//! joint space q = (ankle_pitch, ankle_roll) through a [`Mapping`]. Two implementations stand
//! behind it: the neural network of the paper and the exact Newton-Raphson forward map
//! (the paper's reference \[2\]).
//!
//! | module | owns |
//! |---|---|
//! | [`exact`] | the exact map behind the trait (ground truth) |
//! | [`faulty`] | a mapping that fails on command (the `mapping_fail` fault) |
//! | [`network`] | the 2-32-16-2 network: its file format, batch kernels (f64 and f32) and the trait |
//! | [`dataset`] | the training set sampled from the exact map |
//! | [`train`] | the seeded Adam training of the network |
//! | [`accuracy`] | Fig. 3: the test trajectories, each mapping against the simulator |
//! | [`jacobian_check`] | each mapping's Jacobian against the simulator's finite differences |
//!
//! Imports [`crate::types`], [`crate::plant`] (the dataset and the exact map need the model's
//! geometry) and [`crate::report`] (files).

pub mod accuracy;
pub mod dataset;
pub mod exact;
pub mod faulty;
pub mod jacobian_check;
pub mod network;
#[cfg(test)]
pub(crate) mod test_support;
pub mod train;

use nalgebra::{Matrix2, Vector2};

pub use crate::types::OutsideWorkspace;

/// A map from actuator angles to joint angles, with its Jacobian.
///
/// Implementations must be cheap to call and must not allocate: MPPI calls
/// [`Mapping::joint_batch`] on N x T rollout states every control tick.
pub trait Mapping: Send + Sync {
    /// A short name for reports ("network", "exact").
    fn name(&self) -> &str;

    /// Joint angles q = f(psi).
    ///
    /// # Errors
    /// [`OutsideWorkspace`] where the mapping knows psi cannot be assembled.
    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace>;

    /// Joint angles and the Jacobian J = dq/dpsi (rows: pitch, roll; columns: left, right).
    ///
    /// # Errors
    /// [`OutsideWorkspace`] as for [`Mapping::joint`].
    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace>;

    /// Joint angles of many actuator states at once, in struct-of-arrays layout (the MPPI use).
    /// Writes NaN for both joint angles of a state outside the workspace. All four slices have
    /// the same length.
    fn joint_batch(&self, left: &[f64], right: &[f64], pitch: &mut [f64], roll: &mut [f64]) {
        for i in 0..left.len() {
            match self.joint(Vector2::new(left[i], right[i])) {
                Ok(q) => {
                    pitch[i] = q[0];
                    roll[i] = q[1];
                }
                Err(_) => {
                    pitch[i] = f64::NAN;
                    roll[i] = f64::NAN;
                }
            }
        }
    }
}
