//! A population of robots: unit `i` of a production run, drawn from the tolerances of its
//! build, so that a claim can be checked on many robots instead of on the one the profile
//! describes.
//!
//! `[plant] unit = i` (or `--set plant.unit=i`, or a sweep's `[axes.plant] unit = [0, 1, ...]`)
//! replaces the keys below with unit `i`'s draws, after the profile and before the table's
//! own keys (so a key written in the table still wins). Each unit has its own seeded stream
//! ([`UNIT_STREAM`] + i): unit 3 is the same robot in every scenario, sweep and run, whatever
//! the scenario's seed, which stays the controller's.
//!
//! The tolerances ([`TOLERANCES`]) are those of the hardware profile's class of robot
//! (`assets/profiles/hardware.toml` gives one unit's values and where they come from):
//! - linkage geometry, each error uniform over +-the profile's magnitude, of either sign
//!   (crank radius 0.3 mm, rod length 1.5 mm, ball point 0.5 mm on each axis);
//! - Coulomb friction of motors and joints, the profile's value times U(0.5, 1.5) per motor;
//! - payload under the sole, U(0, 0.5) kg;
//! - the command's bus delay, 1 or 2 ticks (a round trip of 2-3 ticks);
//! - torque constants, U(0.95, 1.05) per motor;
//! - the encoders' zero error after calibration, U(-2, 2) counts per motor.
//!
//! The draws are uniform: the tolerances are bounds, not measured spreads, and a uniform draw
//! puts as many robots near the bounds as in the middle, which is the harder population.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use crate::plant::spec::PlantSpec;

/// The `[plant]` key that names the unit.
pub const UNIT_KEY: &str = "unit";

/// The first unit's stream; unit `i` draws from `UNIT_STREAM + i`.
pub const UNIT_STREAM: u64 = 0x756e_6974_0000_0000;

/// The largest unit index (a guard against a typo such as 1e12, not a limit of the draw).
pub const MAX_UNIT: i64 = 1_000_000;

/// The bounds a unit is drawn within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Geometry errors, +- mm: crank radius, rod length, ball point x, y, z.
    pub geometry_mm: [f64; 5],
    /// Friction factor range on the profile's motor and joint friction.
    pub friction_factor: [f64; 2],
    /// Payload range, kg.
    pub payload_kg: [f64; 2],
    /// The command's bus delay, ticks (inclusive range).
    pub actuator_delay_ticks: [i64; 2],
    /// Torque-constant factor range.
    pub torque_scale: [f64; 2],
    /// Encoder zero error, +- counts.
    pub zero_error_counts: f64,
}

/// The hardware profile's class of robot (module doc).
pub const TOLERANCES: Tolerances = Tolerances {
    geometry_mm: [0.3, 1.5, 0.5, 0.5, 0.5],
    friction_factor: [0.5, 1.5],
    payload_kg: [0.0, 0.5],
    actuator_delay_ticks: [1, 2],
    torque_scale: [0.95, 1.05],
    zero_error_counts: 2.0,
};

/// The encoder resolution a zero error is counted in when the profile has none, bits.
const DEFAULT_ENCODER_BITS: i64 = 14;

fn pair(v: [f64; 2]) -> toml::Value {
    toml::Value::Array(vec![toml::Value::Float(v[0]), toml::Value::Float(v[1])])
}

fn table_at<'a>(t: &'a mut toml::Table, key: &str) -> &'a mut toml::Table {
    let entry = t
        .entry(key.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !entry.is_table() {
        *entry = toml::Value::Table(toml::Table::new());
    }
    entry.as_table_mut().expect("a table")
}

/// Unit `unit`'s draws as `[plant]` keys over `base` (the resolved profile, whose friction
/// the draw scales and whose encoder resolution counts the zero error).
pub fn draw(unit: u64, base: &PlantSpec, tol: &Tolerances) -> toml::Table {
    let mut rng = Pcg64::seed_from_u64(UNIT_STREAM.wrapping_add(unit));
    let mut within = |a: f64, b: f64| if a < b { rng.random_range(a..b) } else { a };
    let mut out = toml::Table::new();
    let geometry_keys = [
        "crank_radius_mm",
        "rod_length_mm",
        "ball_x_mm",
        "ball_y_mm",
        "ball_z_mm",
    ];
    let mut geometry = toml::Table::new();
    for (key, m) in geometry_keys.iter().zip(tol.geometry_mm) {
        geometry.insert(key.to_string(), pair([within(-m, m), within(-m, m)]));
    }
    let [f0, f1] = tol.friction_factor;
    let mech = &base.mechanism;
    let motor = [
        mech.motor_friction_nm.0[0] * within(f0, f1),
        mech.motor_friction_nm.0[1] * within(f0, f1),
    ];
    let joint = [
        mech.joint_friction_nm.0[0] * within(f0, f1),
        mech.joint_friction_nm.0[1] * within(f0, f1),
    ];
    let payload = within(tol.payload_kg[0], tol.payload_kg[1]);
    let [d0, d1] = tol.actuator_delay_ticks;
    let delay = d0 + (within(0.0, 1.0) * (d1 - d0 + 1) as f64).floor() as i64;
    let delay = delay.min(d1);
    let [s0, s1] = tol.torque_scale;
    let scale = [within(s0, s1), within(s0, s1)];
    let bits = base.sensor.encoder_bits.unwrap_or(DEFAULT_ENCODER_BITS);
    let count = std::f64::consts::TAU / (1u64 << bits) as f64;
    let z = tol.zero_error_counts;
    let offset = [within(-z, z) * count, within(-z, z) * count];

    let m = table_at(&mut out, "mechanism");
    m.insert("motor_friction_nm".into(), pair(motor));
    m.insert("joint_friction_nm".into(), pair(joint));
    m.insert("payload_kg".into(), toml::Value::Float(payload));
    m.insert("geometry".into(), toml::Value::Table(geometry));
    let a = table_at(&mut out, "actuator");
    a.insert("delay_ticks".into(), toml::Value::Integer(delay));
    a.insert("torque_scale".into(), pair(scale));
    table_at(&mut out, "sensor").insert("offset_rad".into(), pair(offset));
    out
}

/// The unit index of a `[plant]` table's `unit` value.
///
/// # Errors
/// A value that is not a whole number in 0..=[`MAX_UNIT`], in words.
pub fn unit_of(v: &toml::Value) -> Result<u64, String> {
    match v {
        toml::Value::Integer(i) if (0..=MAX_UNIT).contains(i) => Ok(*i as u64),
        other => Err(format!(
            "plant.unit must be a whole number from 0 to {MAX_UNIT} (the robot's index in \
             the population), got {other}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::profile::PlantTable;

    #[test]
    fn a_unit_is_the_same_robot_every_time_and_another_unit_another() {
        let hw = PlantTable::profile("hardware").unwrap();
        let a = draw(3, hw.spec(), &TOLERANCES);
        assert_eq!(a, draw(3, hw.spec(), &TOLERANCES));
        assert_ne!(a, draw(4, hw.spec(), &TOLERANCES));
    }

    #[test]
    fn the_draws_stay_within_the_tolerances_and_cover_them() {
        let (mut delays, mut signs, mut payload) = ([0; 3], [0; 2], [f64::MAX, 0.0_f64]);
        for unit in 0..200 {
            let mut t = toml::Table::new();
            t.insert("profile".into(), "hardware".into());
            t.insert(UNIT_KEY.into(), toml::Value::Integer(unit));
            let s = PlantTable::new(t).unwrap().spec().clone();
            let m = &s.mechanism;
            for k in 0..2 {
                let rod = m.geometry.rod_length_mm.0[k];
                assert!(rod.abs() <= 1.5, "{rod}");
                signs[usize::from(rod > 0.0)] += 1;
                let f = m.motor_friction_nm.0[k];
                assert!((0.25..=0.75).contains(&f), "{f}");
                let scale = s.actuator.torque_scale.0[k];
                assert!((0.95..=1.05).contains(&scale), "{scale}");
                assert!(s.sensor.offset_rad.0[k].abs() <= 2.0 * 0.000_384);
            }
            delays[s.actuator.delay_ticks as usize] += 1;
            payload = [payload[0].min(m.payload_kg), payload[1].max(m.payload_kg)];
            // The profile's other keys are kept.
            assert_eq!(s.actuator.bandwidth_hz, Some(300.0));
        }
        assert_eq!(delays[0], 0);
        assert!(delays[1] > 60 && delays[2] > 60, "{delays:?}");
        assert!(signs[0] > 150 && signs[1] > 150, "{signs:?}");
        assert!(payload[0] < 0.05 && payload[1] > 0.45, "{payload:?}");
    }

    #[test]
    fn a_key_of_the_table_wins_over_the_draw_and_a_bad_unit_is_named() {
        let t: toml::Table = "profile = \"hardware\"\nunit = 5\n[actuator]\ndelay_ticks = 0"
            .parse()
            .unwrap();
        let s = PlantTable::new(t).unwrap();
        assert_eq!(s.spec().actuator.delay_ticks, 0);
        assert!(s.spec().mechanism.payload_kg != 0.2);
        let bad: toml::Table = "unit = -1".parse().unwrap();
        let err = PlantTable::new(bad).unwrap_err().to_string();
        assert!(err.contains("plant.unit must be a whole number"), "{err}");
    }
}
