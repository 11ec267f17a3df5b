//! The interface every actuation controller implements (the "actuation controller" box of the
//! paper's Fig. 1): measured actuator state in, actuator torque out.
//!
//! A controller sees what a real robot measures, the actuator angles and velocities
//! (psi, psi_dot), never the true joint angles; it reaches the joint space through a
//! [`Mapping`](crate::mapping::Mapping). Each control tick it returns a [`Command`] (the
//! torque and the intermediate signals worth logging) and a [`TickStatus`] (how the tick went).
//!
//! Torque saturation at the motor limit is the plant's job: controllers return the torque their
//! control law asks for, unclipped.

use nalgebra::Vector2;
use serde::Deserialize;

use crate::mapping::OutsideWorkspace;

/// What a real robot measures at one control tick: actuator angles and velocities,
/// ordered (left, right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Actuator angles psi in radians.
    pub psi: Vector2<f64>,
    /// Actuator velocities psi_dot in rad/s.
    pub psi_dot: Vector2<f64>,
}

/// The desired joint state (q^d, q_dot^d) at this tick, ordered (pitch, roll).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReference {
    /// Desired joint angles q^d in radians.
    pub q: Vector2<f64>,
    /// Desired joint velocities q_dot^d in rad/s.
    pub q_dot: Vector2<f64>,
}

/// Box joint limits lower <= q <= upper (the paper's underline-q, overline-q of Eq. 6),
/// ordered (pitch, roll).
///
/// Built only through [`JointLimits::new`] (or deserialised through the same checks), so
/// `lower < upper` holds and both are finite.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "JointLimitsSpec")]
pub struct JointLimits {
    lower: Vector2<f64>,
    upper: Vector2<f64>,
}

/// The serde shape of [`JointLimits`]: `lower = [pitch, roll]`, `upper = [pitch, roll]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointLimitsSpec {
    lower: [f64; 2],
    upper: [f64; 2],
}

impl TryFrom<JointLimitsSpec> for JointLimits {
    type Error = LimitsError;

    fn try_from(spec: JointLimitsSpec) -> Result<Self, Self::Error> {
        JointLimits::new(Vector2::from(spec.lower), Vector2::from(spec.upper))
    }
}

/// Why a pair of bounds is not a valid [`JointLimits`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LimitsError {
    /// A bound is NaN or infinite.
    #[error("{axis} joint limits must be finite, got lower {lower} and upper {upper} rad")]
    NotFinite {
        /// "pitch" or "roll".
        axis: &'static str,
        /// The lower bound given.
        lower: f64,
        /// The upper bound given.
        upper: f64,
    },
    /// The lower bound is not strictly below the upper bound.
    #[error("{axis} joint limits need lower < upper, got lower {lower} and upper {upper} rad")]
    Empty {
        /// "pitch" or "roll".
        axis: &'static str,
        /// The lower bound given.
        lower: f64,
        /// The upper bound given.
        upper: f64,
    },
}

const AXES: [&str; 2] = ["pitch", "roll"];

impl JointLimits {
    /// Limits `lower <= q <= upper` (radians, (pitch, roll)).
    ///
    /// # Errors
    /// [`LimitsError::NotFinite`] if a bound is NaN or infinite, [`LimitsError::Empty`] if
    /// `lower >= upper` on an axis; both name the axis.
    ///
    /// ```
    /// use ankle_mppi::controller::JointLimits;
    /// use nalgebra::Vector2;
    /// let limits = JointLimits::new(Vector2::new(-0.5, -0.3), Vector2::new(0.5, 0.3)).unwrap();
    /// assert!(limits.contains(Vector2::new(0.1, 0.0)));
    /// assert!((limits.violation(Vector2::new(0.7, 0.0)) - 0.2).abs() < 1e-12);
    /// assert!(JointLimits::new(Vector2::new(0.0, 0.3), Vector2::new(0.5, 0.3)).is_err());
    /// ```
    pub fn new(lower: Vector2<f64>, upper: Vector2<f64>) -> Result<Self, LimitsError> {
        for (i, axis) in AXES.into_iter().enumerate() {
            let (lo, up) = (lower[i], upper[i]);
            if !lo.is_finite() || !up.is_finite() {
                return Err(LimitsError::NotFinite {
                    axis,
                    lower: lo,
                    upper: up,
                });
            }
            if lo >= up {
                return Err(LimitsError::Empty {
                    axis,
                    lower: lo,
                    upper: up,
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The lower bounds (pitch, roll) in radians.
    pub fn lower(&self) -> Vector2<f64> {
        self.lower
    }

    /// The upper bounds (pitch, roll) in radians.
    pub fn upper(&self) -> Vector2<f64> {
        self.upper
    }

    /// Whether `lower <= q <= upper` on both axes. A NaN angle is never inside.
    #[inline]
    pub fn contains(&self, q: Vector2<f64>) -> bool {
        (0..2).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }

    /// The largest distance (radians) by which q lies outside the limits on either axis; 0
    /// inside. A NaN angle gives infinity: an unknown joint state counts as a violation.
    pub fn violation(&self, q: Vector2<f64>) -> f64 {
        let mut worst = 0.0_f64;
        for i in 0..2 {
            if q[i].is_nan() {
                return f64::INFINITY;
            }
            worst = worst.max(self.lower[i] - q[i]).max(q[i] - self.upper[i]);
        }
        worst
    }
}

/// What a controller asks of the actuators at one tick, with the signals worth logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Actuator torque tau in N m, (left, right), before the plant's saturation.
    pub torque: Vector2<f64>,
    /// Desired actuator angles psi^d in radians. NaN for a controller with no actuator-space
    /// reference (the Jacobian-transpose PD).
    pub psi_desired: Vector2<f64>,
    /// Desired actuator velocities psi_dot^d in rad/s. NaN as for `psi_desired`.
    pub psi_dot_desired: Vector2<f64>,
    /// The controller's estimate of the joint angles, q = f(psi) from the mapping at the
    /// measured psi; NaN if the mapping could not evaluate it.
    pub q_estimate: Vector2<f64>,
    /// The controller's estimate of the joint velocities, q_dot = J psi_dot; NaN as above.
    pub q_dot_estimate: Vector2<f64>,
}

/// How one control tick went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickStatus {
    /// Wall time of the tick in seconds, measured with [`std::time::Instant`] from the call to
    /// its return.
    pub compute_s: f64,
    /// The tick hit its deadline and stopped evaluating rollouts early (MPPI only).
    pub timed_out: bool,
    /// Rollouts whose cost was evaluated this tick (0 for controllers without rollouts).
    pub rollouts_evaluated: usize,
    /// Something that made this tick's command less than the control law intends, if any.
    pub fault: Option<TickFault>,
}

/// A degraded tick: the command is still finite, but reduced or held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TickFault {
    /// The mapping could not evaluate the measured actuator angles. The PD outputs zero torque;
    /// MPPI still optimises (its rollouts may reach the workspace) but has no joint estimate.
    OutsideWorkspace(OutsideWorkspace),
    /// Every evaluated MPPI rollout had a non-finite cost (it left the mapping's workspace), so
    /// the nominal input sequence was kept unchanged this tick.
    NoFiniteRollout,
}

/// An actuation controller: measured actuator state and a joint reference in, torque out.
pub trait Controller: Send {
    /// A short name for reports ("mppi", "pd").
    fn name(&self) -> &str;

    /// Start a new episode at the measured state: clear internal state and re-seed any random
    /// number generator, so that episodes are reproducible.
    fn reset(&mut self, m: &Measurement);

    /// One control tick. `limits` are the joint limits to respect this tick, if any
    /// (controllers that cannot respect limits ignore them).
    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus);
}

/// Toy mappings shared by the controllers' unit tests.
#[cfg(test)]
pub(crate) mod test_support {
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

    /// A double integrator per actuator, I psi_ddot = tau, stepped by semi-implicit Euler:
    /// the simplest plant a torque controller can be closed around.
    pub struct DoubleIntegrator {
        /// Reflected inertia in kg m^2 (the ankle motors' 0.03).
        pub inertia: f64,
        pub dt: f64,
        pub psi: Vector2<f64>,
        pub psi_dot: Vector2<f64>,
    }

    impl DoubleIntegrator {
        pub fn at_rest(psi: Vector2<f64>) -> Self {
            Self {
                inertia: 0.03,
                dt: 0.001,
                psi,
                psi_dot: Vector2::zeros(),
            }
        }
        pub fn measure(&self) -> super::Measurement {
            super::Measurement {
                psi: self.psi,
                psi_dot: self.psi_dot,
            }
        }
        pub fn step(&mut self, torque: Vector2<f64>) {
            self.psi_dot += torque / self.inertia * self.dt;
            self.psi += self.psi_dot * self.dt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(a: f64, b: f64) -> Vector2<f64> {
        Vector2::new(a, b)
    }

    #[test]
    fn limits_reject_bad_bounds_and_name_the_axis() {
        let err = JointLimits::new(v(0.0, f64::NAN), v(1.0, 1.0)).unwrap_err();
        assert!(matches!(err, LimitsError::NotFinite { axis: "roll", .. }));
        assert!(err.to_string().contains("roll"));
        let err = JointLimits::new(v(1.0, 0.0), v(1.0, 1.0)).unwrap_err();
        assert!(matches!(err, LimitsError::Empty { axis: "pitch", .. }));
        assert!(JointLimits::new(v(0.0, 0.0), v(f64::INFINITY, 1.0)).is_err());
    }

    #[test]
    fn limits_contain_and_measure_violation() {
        let l = JointLimits::new(v(-0.5, -0.3), v(0.5, 0.3)).unwrap();
        assert!(l.contains(v(0.5, -0.3)), "bounds are inclusive");
        assert_eq!(l.violation(v(0.2, 0.1)), 0.0);
        assert!(!l.contains(v(0.0, 0.31)));
        // 1e-12: the subtraction of two O(1) numbers.
        assert!(
            (l.violation(v(-0.6, 0.45)) - 0.15).abs() < 1e-12,
            "largest axis wins"
        );
        assert!(!l.contains(v(f64::NAN, 0.0)));
        assert_eq!(l.violation(v(0.0, f64::NAN)), f64::INFINITY);
    }

    #[test]
    fn limits_deserialise_through_the_checks() {
        let l: JointLimits = toml::from_str("lower = [-0.5, -0.3]\nupper = [0.5, 0.3]").unwrap();
        assert_eq!(l.upper(), v(0.5, 0.3));
        let bad = toml::from_str::<JointLimits>("lower = [0.5, -0.3]\nupper = [0.5, 0.3]");
        assert!(bad.unwrap_err().to_string().contains("pitch"));
        let unknown = toml::from_str::<JointLimits>("lower = [0, 0]\nupper = [1, 1]\nx = 1");
        assert!(unknown.is_err());
    }
}
