//! Toy mappings shared by unit tests (the controllers', the faulty mapping's).

use nalgebra::{Matrix2, Vector2};

use crate::mapping::{Mapping, OutsideWorkspace};

/// q = A psi with A = [[0.5, 0.5], [0.7, -0.7]]: pitch from the sum of the actuators,
/// roll from their difference, like the real ankle near its neutral pose.
pub struct LinearMapping;

pub const A: Matrix2<f64> = Matrix2::new(0.5, 0.5, 0.7, -0.7);

impl Mapping for LinearMapping {
    fn name(&self) -> &str {
        "linear"
    }
    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        Ok(A * psi)
    }
    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        Ok((A * psi, A))
    }
}

/// A mildly nonlinear, coupled map: q = A psi + (0.1 sin(psi_l + psi_r), 0.2 s^3) with
/// s = psi_l - psi_r, defined only for |psi_l|, |psi_r| <= 1.5 rad (outside it reports
/// [`OutsideWorkspace`], so the batch writes NaN).
pub struct NonlinearMapping;

pub const WORKSPACE: f64 = 1.5;

impl Mapping for NonlinearMapping {
    fn name(&self) -> &str {
        "nonlinear"
    }
    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        self.joint_and_jacobian(psi).map(|(q, _)| q)
    }
    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        if psi.abs().max() > WORKSPACE {
            return Err(OutsideWorkspace {
                left: psi[0],
                right: psi[1],
            });
        }
        let (sum, diff) = (psi[0] + psi[1], psi[0] - psi[1]);
        let q = A * psi + Vector2::new(0.1 * sum.sin(), 0.2 * diff.powi(3));
        let c = 0.1 * sum.cos();
        let d = 0.6 * diff * diff;
        let jacobian = A + Matrix2::new(c, c, d, -d);
        Ok((q, jacobian))
    }
}
