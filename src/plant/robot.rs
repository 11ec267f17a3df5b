//! The robot interface between the plant and the controller: what a real robot puts between
//! the mechanism and the control law.
//!
//! ```text
//! MuJoCo -> sensor stage -> Measurement -> controller -> torque -> actuator stage -> MuJoCo
//! ```
//!
//! Each stage is an ordered list of effects configured in the scenario's `[plant]` table,
//! applied first to last:
//!
//! ```toml
//! [[plant.sensor]]
//! kind = "offset"              # a constant encoder offset (a calibration error)
//! psi_rad = [0.002, -0.001]    # added to the measured (left, right) actuator angles, rad
//!
//! [[plant.actuator]]
//! kind = "torque_scale"        # a torque-constant error
//! scale = [0.95, 1.05]         # applied torque = scale * commanded, (left, right)
//! ```
//!
//! No effect (the default) is the identity: the controller sees MuJoCo's encoder readings and
//! its torque reaches the motors unchanged, bit for bit. The motors' saturation stays the
//! plant's ([`crate::plant::Plant::set_torque`]), after the actuator stage.
//!
//! Effects that draw random numbers draw them from the robot's own stream, seeded by the
//! scenario's seed under a tag of its own ([`ROBOT_STREAM_TAG`]), so that they never share
//! draws with a controller and a controller's settings never change the robot's noise. A stage
//! allocates nothing per tick: its effects live in a `Vec` built once.
//!
//! The true state stays with the plant, for evaluation only: the episode logs what the
//! controller was shown and, beside it, the truth.

use nalgebra::Vector2;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use crate::math::noise::{SplitMix64, mix};
use crate::types::Measurement;

/// Mixed into the scenario's seed to start the robot's random stream (distinct from every
/// key of the controllers' streams, which start from `mix(seed)`).
pub const ROBOT_STREAM_TAG: u64 = 0x524F_424F_545F_4E5A; // "ROBOT_NZ"

/// One sensor effect, as a scenario's `[[plant.sensor]]` table gives it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SensorEffect {
    /// A constant offset on the measured actuator angles (an encoder calibration error):
    /// psi_measured = psi + `psi_rad`. Velocities are unchanged.
    Offset {
        /// Offset (left, right), rad. Typical: a few counts of a 14-bit encoder, 0.4-2 mrad.
        psi_rad: [f64; 2],
    },
    /// White Gaussian noise on the measured angles and velocities, drawn each tick from the
    /// robot's stream.
    Noise {
        /// Standard deviation of the angle noise (left, right), rad. Typical: 0.1-0.4 mrad
        /// (about one count of a 14-bit encoder). Default 0.
        #[serde(default)]
        psi_std_rad: [f64; 2],
        /// Standard deviation of the velocity noise (left, right), rad/s. Typical: 0.01-0.1.
        /// Default 0.
        #[serde(default)]
        psi_dot_std_rad_s: [f64; 2],
    },
}

/// One actuator effect, as a scenario's `[[plant.actuator]]` table gives it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ActuatorEffect {
    /// A torque-constant error: the motors apply `scale` times the commanded torque.
    TorqueScale {
        /// Factor (left, right), > 0. Typical: 0.9-1.1 (a motor's torque constant varies by
        /// several percent with temperature and between units).
        scale: [f64; 2],
    },
}

/// The scenario's `[plant]` table: the robot's sensor and actuator stages.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Sensor effects, applied first to last to what MuJoCo's encoders read.
    #[serde(default)]
    pub sensor: Vec<SensorEffect>,
    /// Actuator effects, applied first to last to the controller's torque.
    #[serde(default)]
    pub actuator: Vec<ActuatorEffect>,
}

/// Why a robot specification was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// A value is out of range; `key` is its path in the scenario.
    #[error("{key} = {value} is invalid: it must be {requirement}")]
    Invalid {
        /// The path, e.g. `plant.sensor[1].psi_rad`.
        key: String,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl RobotSpec {
    /// Checks every effect's values.
    ///
    /// # Errors
    /// [`RobotError::Invalid`] naming the effect's path and key.
    pub fn validate(&self) -> Result<(), RobotError> {
        let bad = |key: String, value: f64, requirement| RobotError::Invalid {
            key,
            value,
            requirement,
        };
        for (i, e) in self.sensor.iter().enumerate() {
            match e {
                SensorEffect::Offset { psi_rad } => {
                    for &v in psi_rad {
                        if !v.is_finite() {
                            return Err(bad(format!("plant.sensor[{i}].psi_rad"), v, "finite"));
                        }
                    }
                }
                SensorEffect::Noise {
                    psi_std_rad,
                    psi_dot_std_rad_s,
                } => {
                    for (key, values) in [
                        ("psi_std_rad", psi_std_rad),
                        ("psi_dot_std_rad_s", psi_dot_std_rad_s),
                    ] {
                        for &v in values {
                            if !(v.is_finite() && v >= 0.0) {
                                return Err(bad(
                                    format!("plant.sensor[{i}].{key}"),
                                    v,
                                    "finite and >= 0",
                                ));
                            }
                        }
                    }
                }
            }
        }
        for (i, e) in self.actuator.iter().enumerate() {
            match e {
                ActuatorEffect::TorqueScale { scale } => {
                    for &v in scale {
                        if !(v.is_finite() && v > 0.0) {
                            return Err(bad(
                                format!("plant.actuator[{i}].scale"),
                                v,
                                "finite and > 0",
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether an effect draws random numbers (then every controller's run depends on the
    /// seed, even one without random draws of its own).
    pub fn draws_random(&self) -> bool {
        self.sensor
            .iter()
            .any(|e| matches!(e, SensorEffect::Noise { .. }))
    }

    /// Whether both stages are empty (the ideal robot).
    pub fn is_ideal(&self) -> bool {
        self.sensor.is_empty() && self.actuator.is_empty()
    }
}

/// The robot's two stages, ready to run an episode.
#[derive(Debug, Clone)]
pub struct Robot {
    spec: RobotSpec,
    seed: u64,
    /// The robot's random stream, restarted at every reset.
    rng: SplitMix64,
}

impl Robot {
    /// The ideal robot: no effect.
    pub fn ideal() -> Self {
        Self::new(RobotSpec::default(), 0).expect("no effect to refuse")
    }

    /// A robot with the given (validated) stages, its random stream seeded by `seed`.
    ///
    /// # Errors
    /// [`RobotError`] from [`RobotSpec::validate`].
    pub fn new(spec: RobotSpec, seed: u64) -> Result<Self, RobotError> {
        spec.validate()?;
        Ok(Self {
            spec,
            seed,
            rng: SplitMix64::new(mix(mix(seed) ^ ROBOT_STREAM_TAG)),
        })
    }

    /// The stages.
    pub fn spec(&self) -> &RobotSpec {
        &self.spec
    }

    /// Starts an episode: the random stream from its seed again, any state cleared.
    pub fn reset(&mut self) {
        self.rng = SplitMix64::new(mix(mix(self.seed) ^ ROBOT_STREAM_TAG));
    }

    /// The sensor stage: what the controller is shown, from what MuJoCo's encoders read.
    #[inline]
    pub fn sense(&mut self, mut m: Measurement) -> Measurement {
        for e in &self.spec.sensor {
            match e {
                SensorEffect::Offset { psi_rad } => m.psi += Vector2::from(*psi_rad),
                SensorEffect::Noise {
                    psi_std_rad,
                    psi_dot_std_rad_s,
                } => {
                    for i in 0..2 {
                        let (a, b): (f64, f64) = (
                            StandardNormal.sample(&mut self.rng),
                            StandardNormal.sample(&mut self.rng),
                        );
                        m.psi[i] += psi_std_rad[i] * a;
                        m.psi_dot[i] += psi_dot_std_rad_s[i] * b;
                    }
                }
            }
        }
        m
    }

    /// The actuator stage: the torque the motors are asked for, from the controller's
    /// command (the plant saturates it after).
    #[inline]
    pub fn actuate(&mut self, mut tau: Vector2<f64>) -> Vector2<f64> {
        for e in &self.spec.actuator {
            match e {
                ActuatorEffect::TorqueScale { scale } => {
                    tau.component_mul_assign(&Vector2::from(*scale));
                }
            }
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(psi: [f64; 2]) -> Measurement {
        Measurement {
            psi: Vector2::from(psi),
            psi_dot: Vector2::new(0.5, -0.25),
        }
    }

    #[test]
    fn the_ideal_robot_is_the_identity() {
        let mut r = Robot::ideal();
        let x = m([0.1, -0.2]);
        assert_eq!(r.sense(x), x);
        assert_eq!(r.actuate(Vector2::new(3.0, -4.0)), Vector2::new(3.0, -4.0));
    }

    #[test]
    fn effects_apply_in_order_and_touch_only_their_signal() {
        let spec: RobotSpec = toml::from_str(
            "[[sensor]]\nkind = 'offset'\npsi_rad = [0.01, 0.0]\n\
             [[sensor]]\nkind = 'offset'\npsi_rad = [0.0, -0.02]\n\
             [[actuator]]\nkind = 'torque_scale'\nscale = [0.5, 2.0]\n",
        )
        .unwrap();
        let mut r = Robot::new(spec, 1).unwrap();
        let seen = r.sense(m([0.1, 0.1]));
        // 1e-15: one f64 addition each.
        assert!((seen.psi - Vector2::new(0.11, 0.08)).abs().max() < 1e-15);
        assert_eq!(seen.psi_dot, m([0.0, 0.0]).psi_dot, "velocities untouched");
        assert_eq!(r.actuate(Vector2::new(4.0, 4.0)), Vector2::new(2.0, 8.0));
    }

    #[test]
    fn noise_comes_from_the_robots_own_seeded_stream() {
        let spec: RobotSpec = toml::from_str(
            "[[sensor]]\nkind = 'noise'\npsi_std_rad = [0.001, 0.0]\npsi_dot_std_rad_s = [0.0, 0.1]\n",
        )
        .unwrap();
        let draws = |seed: u64| {
            let mut r = Robot::new(spec.clone(), seed).unwrap();
            r.reset();
            (0..4000)
                .map(|_| r.sense(m([0.0, 0.0])))
                .collect::<Vec<_>>()
        };
        let (a, b, c) = (draws(1), draws(1), draws(2));
        assert_eq!(a, b, "the same seed gives the same noise");
        assert_ne!(a, c);
        let std = |f: &dyn Fn(&Measurement) -> f64| {
            (a.iter().map(|x| f(x).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
        };
        // 4000 draws: the sample std is within ~3.4% (3 sigma of 1/sqrt(2n)) of the true one.
        assert!((std(&|x| x.psi[0]) / 0.001 - 1.0).abs() < 0.034);
        assert!((std(&|x| x.psi_dot[1] - (-0.25)) / 0.1 - 1.0).abs() < 0.034);
        assert!(
            a.iter().all(|x| x.psi[1] == 0.0 && x.psi_dot[0] == 0.5),
            "zero std: no noise"
        );
        // A reset starts the stream again.
        let mut r = Robot::new(spec.clone(), 1).unwrap();
        let first = r.sense(m([0.0, 0.0]));
        r.reset();
        assert_eq!(r.sense(m([0.0, 0.0])), first);
    }

    #[test]
    fn bad_effects_are_refused_naming_the_key() {
        let unknown = toml::from_str::<RobotSpec>("[[sensor]]\nkind = 'gremlin'\n");
        assert!(unknown.unwrap_err().to_string().contains("gremlin"));
        let typo = toml::from_str::<RobotSpec>("[[sensor]]\nkind = 'offset'\npsi = [0, 0]\n");
        assert!(typo.unwrap_err().to_string().contains("psi"));
        let spec = RobotSpec {
            actuator: vec![ActuatorEffect::TorqueScale { scale: [1.0, 0.0] }],
            ..RobotSpec::default()
        };
        let err = Robot::new(spec, 0).unwrap_err().to_string();
        assert!(err.contains("plant.actuator[0].scale"), "{err}");
        let spec = RobotSpec {
            sensor: vec![SensorEffect::Offset {
                psi_rad: [f64::NAN, 0.0],
            }],
            ..RobotSpec::default()
        };
        assert!(Robot::new(spec, 0).is_err());
    }
}
