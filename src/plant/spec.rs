//! The scenario's `[plant]` table: the robot as it really is, effect by effect.
//!
//! ```toml
//! [plant]
//! profile = "hardware"         # optional: "ideal" (the default) or "hardware"
//!
//! [plant.sensor]               # what the drive makes of the motor encoders
//! encoder_bits = 14            # counts per motor turn = 2^bits (0.38 mrad at 14 bits)
//! velocity = "difference"      # "exact" (MuJoCo's) or "difference" (of the quantised angle)
//! delay_ticks = 1              # the measurement is this many ticks old
//!
//! [plant.actuator]
//! delay_ticks = 1              # the command reaches the drive this many ticks late
//! bandwidth_hz = 300           # first-order lag of the applied torque
//!
//! [plant.mechanism]
//! motor_friction_nm = 0.5      # Coulomb friction (MuJoCo frictionloss) on each motor
//! backlash_rad = 0.002         # play between each motor and its crank
//!
//! [plant.mechanism.geometry]   # the real robot against the model the mapping knows
//! rod_length_mm = [1.0, -1.0]
//! ```
//!
//! Every key is optional; an absent key is the ideal plant's value (no effect). A scenario
//! that names a `profile` starts from that profile's table ([`crate::plant::profile::PROFILES`]; the `hardware`
//! values and their sources are in `assets/profiles/hardware.toml`) and overrides any key.
//! A value given for both motors (or both joints) is a pair `[left, right]` (`[pitch, roll]`)
//! or one number for both ([`Pair`]), so that one sweep axis can move both.
//!
//! The table is kept as written ([`crate::plant::profile::PlantTable`]) beside the resolved [`PlantSpec`], so that a
//! sweep or `run --set` can change one key by its path (`plant.sensor.delay_ticks`) and the
//! result is checked as a file would be. [`PlantSpec::validate`] refuses a bad value before
//! anything runs, naming its key (a delay < 0, 0 encoder bits, a NaN friction, a geometry
//! error over [`MAX_GEOMETRY_ERROR_MM`]); a geometry that does not assemble is refused when
//! the plant is built ([`crate::plant::Plant::variant`]).

use serde::{Deserialize, Serialize};

use crate::settings::{Field, FieldType, Nested, SettingError, Shape, Value, check_fields, field};

/// Largest geometry error accepted per dimension, mm: beyond it the robot is another design,
/// not the model with an error.
pub const MAX_GEOMETRY_ERROR_MM: f64 = 20.0;
/// Largest delay accepted, ticks (100 ms at 1 kHz).
pub const MAX_DELAY_TICKS: i64 = 100;
/// Largest push torque accepted, per joint, N m. The motors (45 N m each, through the
/// linkage) hold about 63 N m of roll and 73 N m of pitch; a push of 100 N m on both joints,
/// held for seconds, presses the foot 0.62 rad past its range (PD and MPPI, measured), inside
/// the states a valid run has ([`crate::plant::MAX_PAST_RANGE_RAD`]). A 200 N m push (the old
/// bound) drove roll to -1.71 rad: such a run now stops as diverged, so the bound is the push a
/// run can survive.
pub const MAX_PUSH_NM: f64 = 100.0;

/// Two values, one per motor (left, right) or per joint (pitch, roll). A file gives a pair
/// or one number for both.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pair(pub [f64; 2]);

impl Pair {
    /// The same value for both.
    pub const fn both(v: f64) -> Self {
        Pair([v, v])
    }

    /// Whether both are zero.
    pub fn is_zero(&self) -> bool {
        self.0 == [0.0, 0.0]
    }
}

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            One(f64),
            Two([f64; 2]),
        }
        match Repr::deserialize(d) {
            Ok(Repr::One(v)) => Ok(Pair([v, v])),
            Ok(Repr::Two(v)) => Ok(Pair(v)),
            Err(_) => Err(serde::de::Error::custom(
                "expected a number or a pair [a, b] of numbers",
            )),
        }
    }
}

impl FieldType for Pair {
    const SHAPE: Shape = Shape::Pair;
    fn to_value(&self) -> Value {
        Value::Pair(self.0)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Pair(p) => Some(Pair(p)),
            _ => None,
        }
    }
}

/// The names of the velocity estimates, as a `[plant.sensor]` table writes them.
pub const VELOCITY_NAMES: [&str; 2] = ["exact", "difference"];
crate::settings::choice_type!(VelocityEstimate, VELOCITY_NAMES, [Exact, Difference]);

/// How the drive estimates the motor velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityEstimate {
    /// MuJoCo's joint velocity (with the configured noise): an ideal velocity sensor.
    #[default]
    Exact,
    /// The backward difference of the measured (quantised, noisy) angle over one tick, as a
    /// drive computes it, then the optional low-pass.
    Difference,
}

crate::settings! {
    /// `[plant.sensor]`: the encoders and what the drive makes of them. Applied in this order:
    /// the zero calibration, offset and noise on the true angle, quantisation to the encoder's count, the velocity
    /// estimate, its low-pass, then the delay of the whole measurement.
    #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct SensorSpec {
        /// Encoder resolution, bits per motor turn (1-32); absent: a continuous reading. A 14-bit
        /// magnetic encoder counts 2 pi / 2^14 = 0.38 mrad.
        pub encoder_bits: Option<i64> = None => field().unit("bits").min(1.0).max(32.0).sweep().example("14"),
        /// Zero calibration: the encoders' zero is set where the motors stand with the foot level
        /// (q = 0, on a jig), as on a real robot. With geometry errors the assembled motors stand
        /// off the nominal zero (1.5 mm of rod length is ~35 mrad at the motor); calibration
        /// removes that constant part and leaves the geometry's error away from q = 0 and
        /// `offset_rad`. Default false (no effect without geometry errors).
        pub calibrate_zero: bool = false => field(),
        /// Calibration offset added to the measured angles (left, right), rad. Typical: a few
        /// counts, 0.4-2 mrad.
        pub offset_rad: Pair = Pair::both(0.0) => field().unit("rad").within(0.5).sweep(),
        /// Standard deviation of white noise on the angles before quantisation, rad. Typical: up
        /// to one count (0.1-0.4 mrad).
        pub noise_rad: Pair = Pair::both(0.0) => field().unit("rad").min(0.0).max(0.1).sweep(),
        /// Standard deviation of white noise on the velocity (with `velocity = "exact"`), rad/s.
        pub velocity_noise_rad_s: Pair = Pair::both(0.0) => field().unit("rad/s").min(0.0).max(100.0).sweep(),
        /// The velocity estimate.
        pub velocity: VelocityEstimate = VelocityEstimate::Exact => field().sweep(),
        /// Cut-off of a first-order low-pass on the velocity estimate, Hz (below half the control
        /// rate); absent: none. Drives use 100-1000 Hz.
        pub velocity_cutoff_hz: Option<f64> = None => field().unit("Hz").above(0.0).below(500.0).sweep().example("200.0"),
        /// Age of the measurement, ticks (0-100), on top of the built-in tick (see `fresh`). A
        /// 1 kHz EtherCAT bus delivers the drive's reading one cycle late.
        pub delay_ticks: i64 = 0 => field().unit("ticks").min(0.0).max(MAX_DELAY_TICKS as f64).sweep(),
        /// Read the encoders at the state the coming step starts from: the plant steps in MuJoCo's
        /// two halves, `mj_step1` (positions, velocities, sensors) before the controller and
        /// `mj_step2` (forces, integration) after it, so the measurement has no latency at all.
        /// Default false: one `mj_step` per tick, whose sensors describe the state that step
        /// started from, so every reading is one tick old (a sampled drive's latency). The
        /// dynamics are the same either way (`tests/hardware.rs`); only when the controller reads
        /// them differs. The paper's literal MPPI needs it (docs/closed-loop.md, "Choices the
        /// paper leaves open").
        pub fresh: bool = false => field().sweep(),
    }
}

crate::settings! {
    /// `[plant.actuator]`: from the controller's torque to the torque at the motor. Applied in
    /// this order: the delay, the torque-constant error, the torque-speed limit, the motor's
    /// saturation (the model's `ctrlrange`), then the torque bandwidth (MuJoCo's first-order
    /// `filterexact` actuator dynamics).
    #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct ActuatorSpec {
        /// Command delay, ticks (0-100): bus latency.
        pub delay_ticks: i64 = 0 => field().unit("ticks").min(0.0).max(MAX_DELAY_TICKS as f64).sweep(),
        /// Torque bandwidth, Hz: the applied torque follows the command with a first-order lag of
        /// time constant 1 / (2 pi f). Absent: instantaneous.
        pub bandwidth_hz: Option<f64> = None => field().unit("Hz").positive().sweep().example("300.0"),
        /// Torque-constant error: the motor applies `torque_scale` times the command (> 0).
        pub torque_scale: Pair = Pair::both(1.0) => field().above(0.0).max(10.0).sweep(),
        /// No-load speed omega_max, rad/s: a DC motor's voltage limit leaves
        /// tau in [-tau_max (1 + omega / omega_max), tau_max (1 - omega / omega_max)], tau_max the
        /// motor's torque limit. Absent: no speed limit.
        pub no_load_speed_rad_s: Option<f64> = None => field().unit("rad/s").positive().sweep().example("25.0"),
    }
}

crate::settings! {
    /// `[plant.mechanism.geometry]`: how the real linkage differs from the model, mm, per leg
    /// (left, right). The controllers' mapping (network or exact map) stays the nominal one.
    #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct GeometrySpec {
        /// Crank radius error, mm (nominal 43 mm).
        pub crank_radius_mm: Pair = Pair::both(0.0) => GEOMETRY_FIELD,
        /// Rod length error, mm (nominal 184 and 124 mm).
        pub rod_length_mm: Pair = Pair::both(0.0) => GEOMETRY_FIELD,
        /// Foot ball point position error along x (forward), mm.
        pub ball_x_mm: Pair = Pair::both(0.0) => GEOMETRY_FIELD,
        /// Foot ball point position error along y (left), mm.
        pub ball_y_mm: Pair = Pair::both(0.0) => GEOMETRY_FIELD,
        /// Foot ball point position error along z (up), mm.
        pub ball_z_mm: Pair = Pair::both(0.0) => GEOMETRY_FIELD,
    }
}

/// The descriptor every geometry error shares: mm, within [`MAX_GEOMETRY_ERROR_MM`].
const GEOMETRY_FIELD: Field = field().unit("mm").within(MAX_GEOMETRY_ERROR_MM).sweep();

impl GeometrySpec {
    /// The five errors with their keys.
    pub fn entries(&self) -> [(&'static str, Pair); 5] {
        [
            ("crank_radius_mm", self.crank_radius_mm),
            ("rod_length_mm", self.rod_length_mm),
            ("ball_x_mm", self.ball_x_mm),
            ("ball_y_mm", self.ball_y_mm),
            ("ball_z_mm", self.ball_z_mm),
        ]
    }

    /// Whether every error is zero.
    pub fn is_nominal(&self) -> bool {
        self.entries().iter().all(|(_, p)| p.is_zero())
    }
}

crate::settings! {
    /// `[plant.mechanism]`: friction, damping, play, payload and geometry, all put into the
    /// MuJoCo model ([`crate::plant::Plant::variant`]). Friction and damping add to the model's
    /// own values (motors 0.05, ankle hinges 0.02 N m s/rad of damping).
    #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct MechanismSpec {
        /// Coulomb friction on each motor hinge (MuJoCo `frictionloss`), N m.
        pub motor_friction_nm: Pair = Pair::both(0.0) => field().unit("N m").min(0.0).max(45.0).sweep(),
        /// Extra viscous damping on each motor hinge, N m s/rad.
        pub motor_damping_nms: Pair = Pair::both(0.0) => field().unit("N m s/rad").min(0.0).max(100.0).sweep(),
        /// Extra reflected rotor inertia (armature) on each motor hinge, kg m^2 (model: 0.03).
        pub motor_armature_kgm2: Pair = Pair::both(0.0) => field().unit("kg m^2").min(0.0).max(10.0).sweep(),
        /// Coulomb friction on the ankle hinges (pitch, roll), N m.
        pub joint_friction_nm: Pair = Pair::both(0.0) => field().unit("N m").min(0.0).max(45.0).sweep(),
        /// Extra viscous damping on the ankle hinges (pitch, roll), N m s/rad.
        pub joint_damping_nms: Pair = Pair::both(0.0) => field().unit("N m s/rad").min(0.0).max(100.0).sweep(),
        /// Play between each motor and its crank, total width, rad: a second hinge on the crank,
        /// free within +/- half the width (a stiff joint limit at its ends). The encoder reads the
        /// motor, not the crank.
        pub backlash_rad: Pair = Pair::both(0.0) => field().unit("rad").min(0.0).max(0.2).sweep(),
        /// Extra mass on the foot (a payload, or a foot heavier than modelled), kg.
        pub payload_kg: f64 = 0.0 => field().unit("kg").min(0.0).max(50.0).sweep(),
        /// Where the payload sits, in the foot's frame (at q = 0 the shank frame), m. Default:
        /// under the middle of the sole.
        pub payload_pos_m: [f64; 3] = [0.035, 0.0, -0.07] => field().unit("m").within(1.0),
    }
    tables {
        /// The linkage's geometry errors.
        pub geometry: GeometrySpec,
    }
}

/// One push: a torque on the foot, about the pitch and roll axes, for a while.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// Start, s.
    pub time_s: f64,
    /// Length, s (> 0).
    pub duration_s: f64,
    /// Torque (pitch, roll), N m.
    pub torque_nm: [f64; 2],
}

/// The pushes of `[[plant.disturbance.push]]`: every key of a push is required, so a push has
/// no defaults to describe; its checks are written here.
impl Nested for Vec<Push> {
    fn fields(&self) -> &'static [Field] {
        &[]
    }
    fn read(&mut self, value: &toml::Value) -> Result<(), SettingError> {
        *self = value
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| SettingError::Other(e.to_string()))?;
        Ok(())
    }
    fn set_path(&mut self, path: &str, _value: Value) -> Result<(), SettingError> {
        Err(SettingError::Other(format!(
            "{path}: a push is set as a whole table, [[plant.disturbance.push]]"
        )))
    }
    fn check(&self) -> Result<(), SettingError> {
        for (i, p) in self.iter().enumerate() {
            let bad = |key: &str, value: f64, expected: &str| SettingError::Invalid {
                path: format!("[{i}].{key}"),
                value: value.to_string(),
                expected: expected.to_string(),
            };
            if !(p.time_s.is_finite() && p.time_s >= 0.0) {
                return Err(bad("time_s", p.time_s, "finite and >= 0 s"));
            }
            if !(p.duration_s.is_finite() && p.duration_s > 0.0) {
                return Err(bad("duration_s", p.duration_s, "finite and > 0 s"));
            }
            for v in p.torque_nm {
                if !(v.is_finite() && v.abs() <= MAX_PUSH_NM) {
                    return Err(bad(
                        "torque_nm",
                        v,
                        &format!(
                            "finite and within +/- {MAX_PUSH_NM} N m (beyond, the foot is driven \
                             through its stop: the motors hold about 63 N m of roll)"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

crate::settings! {
    /// `[plant.disturbance]`: external torques on the foot (MuJoCo `qfrc_applied` on the ankle
    /// hinges).
    #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct DisturbanceSpec {
        /// Standard deviation of a random torque (pitch, roll), N m: white noise through a
        /// first-order low-pass, scaled so that its stationary deviation is this.
        pub random_torque_nm: Pair = Pair::both(0.0) => field().unit("N m").min(0.0).max(100.0).sweep(),
        /// Cut-off of the random torque's low-pass, Hz.
        pub random_cutoff_hz: f64 = 2.0 => field().unit("Hz").above(0.0).below(500.0).sweep(),
    }
    tables {
        /// Pushes, `[[plant.disturbance.push]]` tables.
        pub push: Vec<Push>,
    }
}

impl DisturbanceSpec {
    /// Whether any torque is applied.
    pub fn is_active(&self) -> bool {
        !self.push.is_empty() || !self.random_torque_nm.is_zero()
    }
}

crate::settings! {
    /// The resolved `[plant]` table.
    #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct PlantSpec {
    }
    tables {
        /// The sensor stage.
        pub sensor: SensorSpec,
        /// The actuator stage.
        pub actuator: ActuatorSpec,
        /// The mechanism (in the MuJoCo model).
        pub mechanism: MechanismSpec,
        /// External torques.
        pub disturbance: DisturbanceSpec,
    }
}

/// Why a `[plant]` table was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantSpecError {
    /// Not the table's shape (an unknown key, a wrong type); toml's message names the key.
    #[error("[plant]: {0}")]
    Parse(String),
    /// A value out of range; `key` is its path.
    #[error("{key} = {value} is invalid: it must be {requirement}")]
    Invalid {
        /// The path, e.g. `plant.sensor.delay_ticks`.
        key: String,
        /// The value given.
        value: String,
        /// What it must satisfy.
        requirement: String,
    },
    /// An unknown profile.
    #[error("plant.profile = '{0}' is not a profile (one of: ideal, hardware)")]
    UnknownProfile(String),
}

impl PlantSpec {
    /// Checks every value against its field's descriptor (and each push), naming the first
    /// bad key by its path (`plant.sensor.delay_ticks`).
    ///
    /// # Errors
    /// [`PlantSpecError::Invalid`].
    pub fn validate(&self) -> Result<(), PlantSpecError> {
        check_fields(self).map_err(|e| match e.within("plant") {
            SettingError::Invalid {
                path,
                value,
                expected,
            } => PlantSpecError::Invalid {
                key: path,
                value,
                requirement: expected,
            },
            other => PlantSpecError::Parse(other.to_string()),
        })
    }

    /// Whether an effect draws random numbers (then every controller's run depends on the
    /// seed, even one without random draws of its own).
    pub fn draws_random(&self) -> bool {
        !self.sensor.noise_rad.is_zero()
            || (!self.sensor.velocity_noise_rad_s.is_zero()
                && self.sensor.velocity == VelocityEstimate::Exact)
            || !self.disturbance.random_torque_nm.is_zero()
    }

    /// Whether the sensor stage changes what the controller sees.
    pub fn sensor_is_active(&self) -> bool {
        let mut sensor = self.sensor.clone();
        // The reading's timing alone changes no value between the truth and the reading.
        sensor.fresh = false;
        sensor != SensorSpec::default()
    }

    /// Whether the MuJoCo model must be edited (mechanism effects or the torque bandwidth).
    pub fn edits_model(&self) -> bool {
        self.mechanism != MechanismSpec::default() || self.actuator.bandwidth_hz.is_some()
    }

    /// Whether nothing differs from the ideal plant.
    pub fn is_ideal(&self) -> bool {
        *self == PlantSpec::default()
    }

    /// Every effect that differs from the ideal plant, in words, for reports (e.g. "14-bit
    /// encoders, velocity by difference low-passed at 200 Hz, ..."); "the ideal plant" if none.
    pub fn describe(&self) -> String {
        let pair = |p: Pair, scale: f64, unit: &str| {
            if p.0[0] == p.0[1] {
                format!("{} {unit}", p.0[0] * scale)
            } else {
                format!("[{}, {}] {unit}", p.0[0] * scale, p.0[1] * scale)
            }
        };
        let mut out = Vec::new();
        let (sn, a, m, d) = (
            &self.sensor,
            &self.actuator,
            &self.mechanism,
            &self.disturbance,
        );
        if let Some(b) = sn.encoder_bits {
            out.push(format!("{b}-bit encoders"));
        }
        if sn.calibrate_zero {
            out.push("encoder zero calibrated with the foot level".into());
        }
        if !sn.offset_rad.is_zero() {
            out.push(format!("zero error {}", pair(sn.offset_rad, 1e3, "mrad")));
        }
        if !sn.noise_rad.is_zero() {
            out.push(format!("angle noise {}", pair(sn.noise_rad, 1e3, "mrad")));
        }
        match (sn.velocity, sn.velocity_cutoff_hz) {
            (VelocityEstimate::Difference, Some(f)) => {
                out.push(format!("velocity by difference low-passed at {f} Hz"))
            }
            (VelocityEstimate::Difference, None) => out.push("velocity by difference".into()),
            (VelocityEstimate::Exact, Some(f)) => {
                out.push(format!("velocity low-passed at {f} Hz"))
            }
            _ => {}
        }
        if !sn.velocity_noise_rad_s.is_zero() && sn.velocity == VelocityEstimate::Exact {
            out.push(format!(
                "velocity noise {}",
                pair(sn.velocity_noise_rad_s, 1.0, "rad/s")
            ));
        }
        if sn.fresh {
            out.push("encoders read before the step (no built-in tick of latency)".into());
        }
        if sn.delay_ticks > 0 {
            out.push(format!(
                "{} more tick(s) of measurement delay",
                sn.delay_ticks
            ));
        }
        if a.delay_ticks > 0 {
            out.push(format!("{} tick(s) of command delay", a.delay_ticks));
        }
        if let Some(f) = a.bandwidth_hz {
            out.push(format!("{f} Hz torque bandwidth"));
        }
        if a.torque_scale != Pair::both(1.0) {
            out.push(format!(
                "torque constants x{}",
                pair(a.torque_scale, 1.0, "").trim_end()
            ));
        }
        if let Some(w) = a.no_load_speed_rad_s {
            out.push(format!("a torque-speed limit (no-load speed {w} rad/s)"));
        }
        for (p, what, scale, unit) in [
            (m.motor_friction_nm, "motor friction", 1.0, "N m"),
            (m.motor_damping_nms, "extra motor damping", 1.0, "N m s/rad"),
            (m.motor_armature_kgm2, "extra rotor inertia", 1.0, "kg m^2"),
            (m.joint_friction_nm, "ankle friction", 1.0, "N m"),
            (m.joint_damping_nms, "extra ankle damping", 1.0, "N m s/rad"),
            (m.backlash_rad, "backlash", 1e3, "mrad"),
        ] {
            if !p.is_zero() {
                out.push(format!("{} of {what}", pair(p, scale, unit)));
            }
        }
        if m.payload_kg > 0.0 {
            out.push(format!("a {} kg payload on the foot", m.payload_kg));
        }
        let geo: Vec<String> = m
            .geometry
            .entries()
            .iter()
            .filter(|(_, p)| !p.is_zero())
            .map(|(k, p)| {
                format!(
                    "{} {}",
                    k.trim_end_matches("_mm").replace('_', " "),
                    pair(*p, 1.0, "mm")
                )
            })
            .collect();
        if !geo.is_empty() {
            out.push(format!("geometry errors ({})", geo.join(", ")));
        }
        if !d.push.is_empty() {
            out.push(format!("{} push(es)", d.push.len()));
        }
        if !d.random_torque_nm.is_zero() {
            out.push(format!(
                "a random torque of {}",
                pair(d.random_torque_nm, 1.0, "N m")
            ));
        }
        if out.is_empty() {
            "the ideal plant".into()
        } else {
            out.join(", ")
        }
    }
}
