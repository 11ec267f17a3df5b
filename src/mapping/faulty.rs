//! A mapping that fails on command: the injection of a scenario's `mapping_fail` fault
//! ([`crate::plant::faults`]). While its switch is on every call reports
//! [`OutsideWorkspace`] and the batch writes NaN, as a mapping that cannot evaluate does;
//! otherwise it is the mapping it wraps, bit for bit.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{Matrix2, Vector2};

use crate::mapping::{Mapping, OutsideWorkspace};

/// The wrapped mapping and its switch.
pub struct FaultyMapping {
    inner: Arc<dyn Mapping>,
    failing: Arc<AtomicBool>,
}

impl FaultyMapping {
    /// `inner`, failing while `failing` is set.
    pub fn new(inner: Arc<dyn Mapping>, failing: Arc<AtomicBool>) -> Self {
        Self { inner, failing }
    }

    #[inline]
    fn failing(&self) -> bool {
        self.failing.load(Ordering::Relaxed)
    }
}

impl Mapping for FaultyMapping {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        if self.failing() {
            return Err(OutsideWorkspace {
                left: psi[0],
                right: psi[1],
            });
        }
        self.inner.joint(psi)
    }

    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        if self.failing() {
            return Err(OutsideWorkspace {
                left: psi[0],
                right: psi[1],
            });
        }
        self.inner.joint_and_jacobian(psi)
    }

    fn joint_batch(&self, left: &[f64], right: &[f64], pitch: &mut [f64], roll: &mut [f64]) {
        if self.failing() {
            pitch.fill(f64::NAN);
            roll.fill(f64::NAN);
            return;
        }
        self.inner.joint_batch(left, right, pitch, roll);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::test_support::{A, LinearMapping};

    #[test]
    fn it_is_the_inner_mapping_until_switched_and_fails_everywhere_while_switched() {
        let switch = Arc::new(AtomicBool::new(false));
        let m = FaultyMapping::new(Arc::new(LinearMapping), Arc::clone(&switch));
        let psi = Vector2::new(0.1, -0.2);
        assert_eq!(m.joint(psi).unwrap(), A * psi);
        assert_eq!(m.joint_and_jacobian(psi).unwrap(), (A * psi, A));
        let (l, r) = ([0.1, 0.2], [0.0, -0.1]);
        let (mut p, mut q) = ([0.0; 2], [0.0; 2]);
        m.joint_batch(&l, &r, &mut p, &mut q);
        assert!(p.iter().chain(&q).all(|v| v.is_finite()));
        switch.store(true, Ordering::Relaxed);
        assert!(m.joint(psi).is_err());
        assert!(m.joint_and_jacobian(psi).is_err());
        m.joint_batch(&l, &r, &mut p, &mut q);
        assert!(p.iter().chain(&q).all(|v| v.is_nan()));
        switch.store(false, Ordering::Relaxed);
        assert!(m.joint(psi).is_ok());
    }
}
