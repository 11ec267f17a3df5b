//! The scenario's `[plant]` table as written ([`PlantTable`]): a named profile ([`PROFILES`])
//! with the table's own keys over it, resolved into a checked [`PlantSpec`], and set key by key
//! by path (`plant.sensor.delay_ticks`) for sweeps and `run --set`. The keys themselves, their
//! units and their checks are in [`crate::plant::spec`].

use crate::plant::population::{self, UNIT_KEY};
use crate::plant::spec::{PlantSpec, PlantSpecError};

/// The one key of `[plant]` read before the table is resolved (so not a field of
/// [`PlantSpec`]): the profile the table's own keys override.
pub const PROFILE_KEY: &str = "profile";

/// The built-in profiles: name and table text.
pub const PROFILES: [(&str, &str); 2] = [
    ("ideal", ""),
    (
        "hardware",
        include_str!("../../assets/profiles/hardware.toml"),
    ),
];

/// The `[plant]` table as written, and what it resolves to.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantTable {
    table: toml::Table,
    spec: PlantSpec,
}

impl PlantTable {
    /// Resolves and checks a `[plant]` table: the named profile's values, then the table's
    /// own over them.
    ///
    /// # Errors
    /// [`PlantSpecError`] naming the key.
    pub fn new(table: toml::Table) -> Result<Self, PlantSpecError> {
        let spec = resolve(&table)?;
        Ok(Self { table, spec })
    }

    /// A named profile with no overrides.
    ///
    /// # Errors
    /// [`PlantSpecError::UnknownProfile`].
    pub fn profile(name: &str) -> Result<Self, PlantSpecError> {
        let mut t = toml::Table::new();
        t.insert(PROFILE_KEY.into(), toml::Value::String(name.into()));
        Self::new(t)
    }

    /// The resolved values.
    pub fn spec(&self) -> &PlantSpec {
        &self.spec
    }

    /// The table as written.
    pub fn table(&self) -> &toml::Table {
        &self.table
    }

    /// The profile named (`ideal` when none).
    pub fn profile_name(&self) -> &str {
        self.table
            .get(PROFILE_KEY)
            .and_then(|v| v.as_str())
            .unwrap_or("ideal")
    }

    /// Sets one key by its path below `plant.` (e.g. `sensor.delay_ticks`, `profile`), then
    /// resolves and checks the whole table again.
    ///
    /// # Errors
    /// A path into a value that is not a table, or a value the check refuses.
    pub fn set(&mut self, path: &str, value: toml::Value) -> Result<(), PlantSpecError> {
        let mut table = self.table.clone();
        let keys: Vec<&str> = path.split('.').collect();
        let mut t = &mut table;
        for k in &keys[..keys.len() - 1] {
            let entry = t
                .entry(k.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = entry.as_table_mut().ok_or_else(|| {
                PlantSpecError::Parse(format!("plant.{path}: '{k}' is not a table"))
            })?;
        }
        t.insert(keys[keys.len() - 1].to_string(), value);
        *self = Self::new(table)?;
        Ok(())
    }
}

/// Merges `over` into `base`: tables key by key, every other value replaced.
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn resolve(table: &toml::Table) -> Result<PlantSpec, PlantSpecError> {
    let mut own = table.clone();
    let mut base = match own.remove(PROFILE_KEY) {
        None => toml::Table::new(),
        Some(toml::Value::String(name)) => {
            let Some((_, text)) = PROFILES.iter().find(|(n, _)| *n == name) else {
                return Err(PlantSpecError::UnknownProfile(name));
            };
            text.parse::<toml::Table>()
                .map_err(|e| PlantSpecError::Parse(format!("profile '{name}': {e}")))?
        }
        Some(other) => return Err(PlantSpecError::UnknownProfile(other.to_string())),
    };
    if let Some(unit) = own.remove(UNIT_KEY) {
        // Unit i of the population: its draws over the profile, the table's own keys over them.
        let unit = population::unit_of(&unit).map_err(PlantSpecError::Parse)?;
        let profile = to_spec(base.clone())?;
        merge(
            &mut base,
            &population::draw(unit, &profile, &population::TOLERANCES),
        );
    }
    merge(&mut base, &own);
    to_spec(base)
}

fn to_spec(table: toml::Table) -> Result<PlantSpec, PlantSpecError> {
    let spec: PlantSpec = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| PlantSpecError::Parse(e.to_string().trim_end().into()))?;
    spec.validate()?;
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::spec::Pair;

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn an_empty_table_and_the_ideal_profile_are_the_ideal_plant() {
        assert!(
            PlantTable::new(toml::Table::new())
                .unwrap()
                .spec()
                .is_ideal()
        );
        assert!(PlantTable::profile("ideal").unwrap().spec().is_ideal());
    }

    #[test]
    fn the_hardware_profile_resolves_and_a_scenario_overrides_one_key() {
        let hw = PlantTable::profile("hardware").unwrap();
        let s = hw.spec();
        assert_eq!(s.sensor.encoder_bits, Some(14));
        assert!(s.actuator.delay_ticks + s.sensor.delay_ticks >= 1);
        assert!(s.edits_model());
        let over =
            PlantTable::new(table("profile = 'hardware'\n[sensor]\ndelay_ticks = 3\n")).unwrap();
        assert_eq!(over.spec().sensor.delay_ticks, 3);
        // Everything else is the profile's.
        assert_eq!(over.spec().sensor.encoder_bits, Some(14));
        assert_eq!(over.spec().mechanism, s.mechanism);
    }

    #[test]
    fn the_description_lists_what_differs() {
        assert_eq!(PlantSpec::default().describe(), "the ideal plant");
        let d = PlantTable::profile("hardware").unwrap().spec().describe();
        assert!(d.starts_with("14-bit encoders"), "{d}");
        assert!(
            d.contains("1 tick(s) of command delay") && d.contains("2 mrad of backlash"),
            "{d}"
        );
    }

    #[test]
    fn a_pair_is_one_number_or_two() {
        let t = PlantTable::new(table(
            "[mechanism]\nmotor_friction_nm = 0.3\nbacklash_rad = [0.001, 0.002]\n",
        ))
        .unwrap();
        assert_eq!(t.spec().mechanism.motor_friction_nm, Pair([0.3, 0.3]));
        assert_eq!(t.spec().mechanism.backlash_rad, Pair([0.001, 0.002]));
        let int = PlantTable::new(table("[mechanism]\nmotor_friction_nm = 1\n")).unwrap();
        assert_eq!(int.spec().mechanism.motor_friction_nm, Pair([1.0, 1.0]));
    }

    #[test]
    fn set_by_path_changes_one_key_and_checks_it() {
        let mut t = PlantTable::profile("hardware").unwrap();
        t.set("sensor.encoder_bits", toml::Value::Integer(10))
            .unwrap();
        assert_eq!(t.spec().sensor.encoder_bits, Some(10));
        t.set("mechanism.geometry.rod_length_mm", toml::Value::Float(2.0))
            .unwrap();
        assert_eq!(t.spec().mechanism.geometry.rod_length_mm, Pair([2.0, 2.0]));
        let err = t
            .set("sensor.delay_ticks", toml::Value::Integer(-1))
            .unwrap_err();
        assert!(
            err.to_string().contains("plant.sensor.delay_ticks"),
            "{err}"
        );
        // A refused value leaves the table as it was.
        assert_eq!(t.spec().sensor.encoder_bits, Some(10));
        let err = t
            .set("sensor.encoder_bit", toml::Value::Integer(3))
            .unwrap_err();
        assert!(err.to_string().contains("encoder_bit"), "{err}");
    }

    #[test]
    fn bad_values_are_refused_naming_the_key() {
        for (text, key) in [
            ("[sensor]\ndelay_ticks = -1", "plant.sensor.delay_ticks"),
            (
                "[actuator]\ndelay_ticks = 1000",
                "plant.actuator.delay_ticks",
            ),
            ("[sensor]\nencoder_bits = 0", "plant.sensor.encoder_bits"),
            (
                "[mechanism]\nmotor_friction_nm = nan",
                "plant.mechanism.motor_friction_nm",
            ),
            (
                "[mechanism]\njoint_friction_nm = [0.1, -0.1]",
                "plant.mechanism.joint_friction_nm",
            ),
            (
                "[mechanism.geometry]\nrod_length_mm = 50",
                "plant.mechanism.geometry.rod_length_mm",
            ),
            (
                "[actuator]\ntorque_scale = 0",
                "plant.actuator.torque_scale",
            ),
            (
                "[sensor]\nvelocity_cutoff_hz = 600",
                "plant.sensor.velocity_cutoff_hz",
            ),
            (
                "[[disturbance.push]]\ntime_s = 1\nduration_s = 0\ntorque_nm = [1, 0]",
                "plant.disturbance.push[0].duration_s",
            ),
        ] {
            let err = PlantTable::new(table(text)).unwrap_err().to_string();
            assert!(err.contains(key), "{text}: {err}");
        }
        let err = PlantTable::new(table("profile = 'lab'"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("lab") && err.contains("hardware"), "{err}");
        let err = PlantTable::new(table("[sensor]\nvelocity = 'guess'"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("guess"), "{err}");
        let err = PlantTable::new(table("[sensr]\ndelay_ticks = 1"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("sensr"), "{err}");
    }
}
