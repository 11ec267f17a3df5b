//! The signals that pass between the subsystems of the paper's Fig. 1, in the units of the
//! paper: what the robot measures ([`Measurement`]), what the controller is asked to track
//! ([`JointReference`]), the joint limits it must respect ([`JointLimits`]), and the one fault a
//! mapping reports ([`OutsideWorkspace`]). Imports nothing of ours; everything else imports it.
//!
//! Conventions everywhere: actuator vectors are ordered (left, right), joint vectors
//! (pitch, roll), all angles in radians.

use nalgebra::Vector2;
use serde::Deserialize;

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
    /// use ankle_mppi::control::JointLimits;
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

/// Actuator angles are outside the set of motor pairs that the linkage can assemble.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "actuator angles (left {left:.4}, right {right:.4}) rad are outside the reachable workspace"
)]
pub struct OutsideWorkspace {
    /// psi_left in radians.
    pub left: f64,
    /// psi_right in radians.
    pub right: f64,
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
