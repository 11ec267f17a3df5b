//! The exact forward map behind the [`Mapping`] interface: Newton-Raphson on the closed-form
//! inverse kinematics of [`crate::plant::kinematics`] (the paper's reference \[2\]). The ground
//! truth the network of [`crate::mapping::network`] is trained against.

use nalgebra::{Matrix2, Vector2};

use crate::mapping::{Mapping, OutsideWorkspace};
use crate::plant::kinematics::AnkleGeometry;

/// The exact forward map behind the [`Mapping`] interface (the paper's reference \[2\]).
///
/// Stateless: each call warm-starts Newton from the linear guess, so it can be shared between
/// threads and called on MPPI's batches in any order.
#[derive(Debug, Clone)]
pub struct ExactMapping {
    geometry: AnkleGeometry,
    inverse_at_zero: Matrix2<f64>,
}

impl ExactMapping {
    /// Wraps a geometry.
    pub fn new(geometry: AnkleGeometry) -> Self {
        let (_, jac) = geometry
            .inverse_with_jacobian(Vector2::zeros())
            .expect("q = 0 is the assembled pose");
        let inverse_at_zero = jac.try_inverse().unwrap_or_else(Matrix2::zeros);
        Self {
            geometry,
            inverse_at_zero,
        }
    }

    /// The underlying geometry.
    pub fn geometry(&self) -> &AnkleGeometry {
        &self.geometry
    }
}

impl Mapping for ExactMapping {
    fn name(&self) -> &str {
        "exact"
    }

    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        self.geometry.forward(psi, self.inverse_at_zero * psi)
    }

    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        let q = self.joint(psi)?;
        let outside = OutsideWorkspace {
            left: psi[0],
            right: psi[1],
        };
        let (_, jac_ik) = self
            .geometry
            .inverse_with_jacobian(q)
            .map_err(|_| outside)?;
        Ok((q, jac_ik.try_inverse().ok_or(outside)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::kinematics::bundled_geometry as geometry;

    #[test]
    fn forward_inverts_inverse_over_the_joint_range() {
        let g = geometry();
        let exact = ExactMapping::new(g.clone());
        let mut worst = 0.0_f64;
        let n = 40;
        for a in 0..=n {
            for b in 0..=n {
                let q = g.joint_at_fraction(a as f64 / n as f64, b as f64 / n as f64);
                let psi = g.inverse(q).unwrap();
                let back = exact.joint(psi).unwrap();
                worst = worst.max((back - q).abs().max());
            }
        }
        assert!(worst < 1e-9, "forward(inverse(q)) off by {worst} rad");
    }

    #[test]
    fn coupling_has_the_right_sign_and_shape() {
        let g = geometry();
        let exact = ExactMapping::new(g.clone());
        let d = 0.1;
        // Both motors the same way: mostly pitch.
        let same = exact.joint(Vector2::new(d, d)).unwrap();
        assert!(same[0].abs() > 5.0 * same[1].abs(), "{same:?}");
        // Opposite ways: mostly roll.
        let opposite = exact.joint(Vector2::new(d, -d)).unwrap();
        assert!(opposite[1].abs() > 5.0 * opposite[0].abs(), "{opposite:?}");
        // Left up, right down rolls the foot towards positive roll (left side up).
        assert!(opposite[1] > 0.0 && same[0] > 0.0);
    }

    #[test]
    fn the_map_is_really_nonlinear() {
        let g = geometry();
        let exact = ExactMapping::new(g.clone());
        let (_, j0) = exact.joint_and_jacobian(Vector2::zeros()).unwrap();
        let mut largest_change = 0.0_f64;
        for &(fp, fr) in &[(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)] {
            let q = g.joint_at_fraction(fp, fr);
            let psi = g.inverse(q).unwrap();
            let (_, j) = exact.joint_and_jacobian(psi).unwrap();
            largest_change = largest_change.max((j - j0).norm() / j0.norm());
        }
        assert!(
            largest_change > 0.2,
            "Jacobian changes by only {largest_change}"
        );
    }

    #[test]
    fn unreachable_actuator_angles_are_an_error() {
        let g = geometry();
        let exact = ExactMapping::new(g);
        // Beyond a crank's dead centre no foot pose matches.
        assert!(exact.joint(Vector2::new(2.5, -2.5)).is_err());
        assert!(exact.joint(Vector2::new(f64::NAN, 0.0)).is_err());
    }
}
