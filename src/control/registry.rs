//! The controller registry: every controller kind a scenario may name, each one entry.
//!
//! A scenario lists its controllers as `[[controller]]` tables, each with a `kind`, an
//! optional `name` (unique in the scenario; the kind by default) and that kind's settings:
//!
//! ```toml
//! [[controller]]
//! kind = "mppi"
//! name = "mppi_l01"
//! temperature = 0.1
//!
//! [[controller]]
//! kind = "pd"
//! ```
//!
//! A [`ControllerKind`] ([`crate::control::kind`]) says how to check such a table (parse it into the kind's settings
//! struct, refusing unknown keys, and validate it) and how to build a [`Controller`] from it.
//! Everything downstream (trace columns, metrics, figures, summaries, sweeps) works from the
//! controllers' names and never matches on a kind. A new kind is one file that defines its
//! `ControllerKind` and one line in [`BUILTIN`]; code outside the crate (a test, a user's
//! experiment) adds its own with [`register`].
//!
//! Settings that every controller shares come from the scenario, not from the table: the seed
//! (`seed` in a controller table is refused: the scenario's `seed` seeds every random draw)
//! and whether the wall-clock deadline is enforced ([`BuildContext::enforce_deadline`]).

use std::sync::{Arc, RwLock};

use crate::control::kind::{BuildContext, ControllerConfig, ControllerKind};
use crate::control::{Controller, mpc, mppi, pd, pd_cbf, pd_shaped};
use crate::plant::manifest::RobotGains;
use crate::settings::{SettingError, Value};

/// The kinds built into the crate, in the order `kinds()` lists them.
pub const BUILTIN: [&ControllerKind; 6] = [
    &mppi::KIND,
    &pd::KIND,
    &pd_shaped::CLIP_KIND,
    &pd_shaped::RAMP_KIND,
    &pd_cbf::KIND,
    &mpc::KIND,
];

/// Why a kind could not be registered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegistryError {
    /// A kind of that name is already registered.
    #[error("a controller kind `{0}` is already registered")]
    Duplicate(String),
}

fn registered() -> &'static RwLock<Vec<&'static ControllerKind>> {
    static EXTRA: RwLock<Vec<&'static ControllerKind>> = RwLock::new(Vec::new());
    &EXTRA
}

/// Adds a controller kind for the rest of the process (after the built-in ones).
///
/// # Errors
/// [`RegistryError::Duplicate`] if a kind of that name exists.
pub fn register(kind: &'static ControllerKind) -> Result<(), RegistryError> {
    let mut extra = registered().write().unwrap_or_else(|e| e.into_inner());
    if BUILTIN
        .iter()
        .chain(extra.iter())
        .any(|k| k.kind == kind.kind)
    {
        return Err(RegistryError::Duplicate(kind.kind.to_string()));
    }
    extra.push(kind);
    Ok(())
}

/// The kind registered under `kind`.
pub fn lookup(kind: &str) -> Option<&'static ControllerKind> {
    BUILTIN
        .iter()
        .copied()
        .find(|k| k.kind == kind)
        .or_else(|| {
            let extra = registered().read().unwrap_or_else(|e| e.into_inner());
            extra.iter().copied().find(|k| k.kind == kind)
        })
}

/// The names of every registered kind, built-in first.
pub fn kinds() -> Vec<&'static str> {
    let extra = registered().read().unwrap_or_else(|e| e.into_inner());
    BUILTIN.iter().chain(extra.iter()).map(|k| k.kind).collect()
}

/// The keys every `[[controller]]` table may have whatever its kind: read and removed by
/// [`ControllerSpec::from_table`] before the kind checks the rest (its settings).
pub const COMMON_KEYS: [&str; 2] = ["kind", "name"];

/// One controller of a scenario: its name, its kind and its configuration, typed and checked
/// from the first parse on.
#[derive(Clone)]
pub struct ControllerSpec {
    /// Unique in the scenario: trace columns, metrics, legends and sweeps name it so.
    pub name: String,
    /// Its kind.
    pub kind: &'static ControllerKind,
    /// Its settings, checked by the kind.
    pub config: Arc<dyn ControllerConfig>,
    /// The settings written for it (the scenario's table, `--set`, a sweep's axes, a
    /// search's trial), by their field names: a robot's own gains
    /// ([`crate::plant::manifest::RobotGains`]) fill only the others.
    written: Arc<[&'static str]>,
}

/// As `derive(Debug)` wrote it before `written` existed: the committed sweeps' grid
/// identities read this text, and which settings were written is already in `config`'s
/// values.
impl std::fmt::Debug for ControllerSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControllerSpec")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("config", &self.config)
            .finish()
    }
}

impl PartialEq for ControllerSpec {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
            && std::ptr::eq(self.kind, other.kind)
            && self.config.same_as(other.config.as_ref())
    }
}

impl ControllerSpec {
    /// A spec from a `[[controller]]` table: `kind` looked up, `name` (default: the kind)
    /// checked for letters, digits and '_' (it becomes column and file names), the settings
    /// read once into the kind's settings struct and checked.
    ///
    /// # Errors
    /// A message naming the key: no or an unknown `kind` (listing the registered ones), a bad
    /// `name`, or the kind's own refusal of a setting.
    pub fn from_table(mut table: toml::Table) -> Result<Self, String> {
        let kind_name = match table.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(other) => return Err(format!("`kind` must be a string, got {other}")),
            None => {
                return Err(format!(
                    "a [[controller]] needs a `kind` (one of: {})",
                    kinds().join(", ")
                ));
            }
        };
        let kind = lookup(&kind_name).ok_or_else(|| {
            format!(
                "unknown controller kind '{kind_name}' (one of: {})",
                kinds().join(", ")
            )
        })?;
        let name = match table.remove("name") {
            Some(toml::Value::String(n)) => n,
            Some(other) => return Err(format!("`name` must be a string, got {other}")),
            None => kind.kind.to_string(),
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "controller name '{name}' must be non-empty letters, digits or '_' (it names \
                 trace columns)"
            ));
        }
        if name == "plant" {
            return Err(
                "controller name 'plant' is reserved: `plant.key` paths name the [plant] table"
                    .into(),
            );
        }
        let config =
            (kind.parse)(&table).map_err(|e| format!("controller '{name}' ({kind_name}): {e}"))?;
        let written = table
            .keys()
            .filter_map(|k| kind.field(k).map(|f| f.name))
            .collect();
        Ok(Self {
            name,
            kind,
            config,
            written,
        })
    }

    /// A spec of `kind` named `name` with `config`, none of its settings written (a
    /// controller built in code: a Python object, a test's).
    pub fn new(
        name: impl Into<String>,
        kind: &'static ControllerKind,
        config: Arc<dyn ControllerConfig>,
    ) -> Self {
        Self {
            name: name.into(),
            kind,
            config,
            written: Arc::from([]),
        }
    }

    /// The same controller with the robot's own gains ([`RobotGains`], the manifest's
    /// `[gains]`) in the settings that were not written for it: the PD's joint gains for
    /// every kind built on the PD's law and for the MPC's fallback PD, MPPI's actuator gains
    /// for MPPI. Written settings stay; the applied ones count as not written, so applying
    /// again changes nothing.
    ///
    /// # Errors
    /// The kind's refusal of a gain (the manifest checks its gains, so none in practice).
    pub fn with_robot_gains(&self, gains: &RobotGains) -> Result<Self, SettingError> {
        let mut settings: Vec<(&str, Value)> = Vec::new();
        if let Some(g) = &gains.pd {
            if pd::has_pd_gains(self.kind) {
                settings.push(("kp", Value::Pair(g.kp)));
                settings.push(("kd", Value::Pair(g.kd)));
            }
            if std::ptr::eq(self.kind, &mpc::KIND) {
                settings.push(("fallback_kp", Value::Pair(g.kp)));
                settings.push(("fallback_kd", Value::Pair(g.kd)));
            }
        }
        if let Some(g) = &gains.mppi
            && std::ptr::eq(self.kind, &mppi::KIND)
        {
            settings.push(("kp", Value::Real(g.kp)));
            settings.push(("kd", Value::Real(g.kd)));
        }
        let mut config = Arc::clone(&self.config);
        for (key, value) in settings {
            if !self.is_written(key) {
                config = config.with(key, value).map_err(|e| e.within(&self.name))?;
            }
        }
        Ok(Self {
            config,
            ..self.clone()
        })
    }

    /// Whether the setting `key` (a field name or alias) was written for this controller
    /// rather than left at the kind's default.
    pub fn is_written(&self, key: &str) -> bool {
        self.kind
            .field(key)
            .is_some_and(|f| self.written.contains(&f.name))
    }

    /// A spec of `kind` with its default settings, named as the kind.
    ///
    /// # Panics
    /// If no such kind is registered (a programming error).
    pub fn default_of(kind: &str) -> Self {
        let kind = lookup(kind).unwrap_or_else(|| panic!("no controller kind '{kind}'"));
        Self::new(kind.kind, kind, kind.default_config())
    }

    /// The same controller with one setting (by name or alias) replaced, checked.
    ///
    /// # Errors
    /// [`SettingError`] with the path `name.setting`.
    pub fn with(&self, key: &str, value: Value) -> Result<Self, SettingError> {
        let config = self.config.with(key, value).map_err(|e| match e {
            SettingError::Unknown { key, .. } => self.kind.unknown(&key).within(&self.name),
            other => other.within(&self.name),
        })?;
        let mut written = self.written.to_vec();
        if let Some(f) = self.kind.field(key)
            && !written.contains(&f.name)
        {
            written.push(f.name);
        }
        Ok(Self {
            config,
            written: written.into(),
            ..self.clone()
        })
    }

    /// [`ControllerSpec::with`] for a value written in TOML (`--set`, a scenario override),
    /// read by the field's shape.
    ///
    /// # Errors
    /// An unknown key (listing the kind's settings), a value of the wrong type or out of
    /// range; the path is `name.setting`.
    pub fn with_setting(&self, key: &str, value: &toml::Value) -> Result<Self, SettingError> {
        // A key of a nested table, `model.delay_ticks`: read by that table's descriptor.
        if let Some((table, rest)) = key.split_once('.')
            && let Some(fields) = self.config.nested_fields(table)
        {
            let field = crate::settings::lookup(fields, rest)
                .ok_or_else(|| crate::settings::unknown(fields, table, rest).within(&self.name))?;
            let value = field
                .parse_toml(value)
                .map_err(|e| e.within(table).within(&self.name))?;
            return self.with(&format!("{table}.{}", field.name), value);
        }
        let field = self
            .kind
            .field(key)
            .ok_or_else(|| self.kind.unknown(key).within(&self.name))?;
        let value = field.parse_toml(value).map_err(|e| e.within(&self.name))?;
        self.with(field.name, value)
    }

    /// The value of setting `name` in effect.
    pub fn get(&self, name: &str) -> Option<Value> {
        self.config.get(name)
    }

    /// Builds the controller, behind the reading guard ([`crate::control::guard`]: its
    /// fallback when a reading is lost).
    ///
    /// # Errors
    /// The kind's own error.
    pub fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(crate::control::guard::Guarded::new(
            self.config.build(ctx)?,
        )))
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn specs_name_their_kind_and_refuse_what_they_do_not_know() {
        let s = ControllerSpec::from_table(table("kind = 'mppi'\ntemperature = 1.0")).unwrap();
        assert_eq!((s.name.as_str(), s.kind.kind), ("mppi", "mppi"));
        assert!(s.get("kind").is_none());
        let err = ControllerSpec::from_table(table("kind = 'lqr'")).unwrap_err();
        assert!(err.contains("unknown controller kind 'lqr'") && err.contains("mppi, pd"));
        let err = ControllerSpec::from_table(table("kind = 'pd'\nname = 'a b'")).unwrap_err();
        assert!(err.contains("'a b'"), "{err}");
        let err = ControllerSpec::from_table(table("kind = 'mppi'\ntemprature = 1")).unwrap_err();
        assert!(err.contains("temprature"), "{err}");
        let err = ControllerSpec::from_table(table("kind = 'mppi'\nseed = 3")).unwrap_err();
        assert!(err.contains("top-level `seed`"), "{err}");
        let err = ControllerSpec::from_table(table("kind = 'mppi'\nrollouts = 0")).unwrap_err();
        assert!(err.contains("rollouts"), "{err}");
        let s = ControllerSpec::from_table(table("kind = 'mppi'\nlambda = 0.5")).unwrap();
        assert_eq!(s.get("temperature"), Some(Value::Real(0.5)), "an alias");
        assert!(ControllerSpec::from_table(table("name = 'x'")).is_err());
    }

    #[test]
    fn the_common_keys_are_taken_before_the_kind_sees_the_table() {
        // Every common key set (to "pd", a valid kind and name): the PD, which knows none of
        // them, accepts the table, so each was consumed before the kind saw it.
        let mut t = table("kp = [1.0, 2.0]");
        for key in COMMON_KEYS {
            t.insert(key.into(), toml::Value::String("pd".into()));
        }
        let s = ControllerSpec::from_table(t).unwrap();
        assert_eq!((s.name.as_str(), s.kind.kind), ("pd", "pd"));
        assert_eq!(s.get("kp"), Some(Value::Pair([1.0, 2.0])));
        // Any other key reaches the kind, which refuses what it does not know.
        let err = ControllerSpec::from_table(table("kind = 'pd'\nlabel = 'x'")).unwrap_err();
        assert!(err.contains("label"), "{err}");
    }

    #[test]
    fn a_setting_replaced_is_checked_again() {
        let s = ControllerSpec::default_of("mppi");
        let t = s
            .with_setting("temperature", &toml::Value::Float(0.3))
            .unwrap();
        assert_eq!(t.get("temperature"), Some(Value::Real(0.3)));
        assert_eq!(s.get("temperature"), Some(Value::Real(0.1)), "unchanged");
        let err = s
            .with_setting("temperature", &toml::Value::Float(-1.0))
            .unwrap_err();
        assert_eq!(
            err,
            SettingError::Invalid {
                path: "mppi.temperature".into(),
                value: "-1".into(),
                expected: "finite, >= 0.0001 and <= 10000".into()
            }
        );
        let err = s.with("lambda", Value::Count(3)).unwrap_err();
        assert!(matches!(err, SettingError::WrongType { .. }), "{err}");
        let err = s.with("temprature", Value::Real(1.0)).unwrap_err();
        assert!(err.to_string().contains("temperature (lambda)"), "{err}");
        // A rule across fields is checked too.
        let err = s
            .with("rollouts", Value::Count(3_000_000))
            .unwrap_err()
            .to_string();
        assert!(err.contains("rollouts * horizon"), "{err}");
    }

    #[test]
    fn the_deadline_binds_only_when_enforced() {
        use crate::control::test_support::LinearMapping;
        use crate::types::{JointReference, Measurement};
        use nalgebra::Vector2;
        // A deadline no tick can meet: enforced, the tick stops after its first chunk.
        let spec = ControllerSpec::default_of("mppi")
            .with_setting("deadline_s", &toml::Value::Float(1e-12))
            .unwrap();
        let m = Measurement {
            psi: Vector2::zeros(),
            psi_dot: Vector2::zeros(),
        };
        let r = JointReference {
            q: Vector2::new(0.1, 0.0),
            q_dot: Vector2::zeros(),
        };
        let chunk = crate::control::mppi::MppiSettings::default().chunk_rollouts;
        for (enforce, timed_out, evaluated) in [(true, true, chunk), (false, false, 200)] {
            let ctx = BuildContext {
                mapping: Arc::new(LinearMapping),
                seed: 1,
                enforce_deadline: enforce,
            };
            let mut c = spec.build(&ctx).unwrap();
            c.reset(&m);
            let (_, status) = c.tick(&m, &r, None);
            assert_eq!(status.timed_out, timed_out, "enforce {enforce}");
            assert_eq!(status.rollouts_evaluated, evaluated, "enforce {enforce}");
        }
    }

    #[test]
    fn every_kind_has_valid_defaults_and_one_descriptor_per_setting() {
        for name in kinds() {
            let kind = lookup(name).unwrap();
            let config = kind.default_config();
            let table = config.to_table();
            for f in kind.fields {
                assert!(!f.doc.is_empty(), "{name}.{}: no doc", f.name);
                if f.shape == crate::settings::Shape::Composite {
                    // A nested table (MPPI's `[controller.model]`) is no single value.
                    assert_eq!(config.get(f.name), None, "{name}.{}", f.name);
                    continue;
                }
                assert_eq!(config.get(f.name), Some((f.default)()), "{name}.{}", f.name);
                if !f.optional {
                    assert!(table.contains_key(f.name), "{name}.{}", f.name);
                }
            }
            // The table of the values in effect reads back to the same configuration.
            let back = (kind.parse)(&table).unwrap();
            assert!(back.same_as(config.as_ref()), "{name}");
        }
    }

    #[test]
    fn every_tuned_setting_searches_inside_its_valid_range() {
        use crate::settings::{Shape, Value};
        for name in kinds() {
            let kind = lookup(name).unwrap();
            assert!(
                kind.tunables().count() > 0,
                "{name} declares what a tuner searches"
            );
            for f in kind.tunables() {
                let s = f.search.unwrap();
                assert!(s.lo < s.hi && (!s.log || s.lo > 0.0), "{name}.{}", f.name);
                for x in [s.lo, s.hi] {
                    let v = match f.shape {
                        Shape::Count => Value::Count(x as u64),
                        Shape::Pair => Value::Pair([x, x]),
                        _ => Value::Real(x),
                    };
                    assert!(f.check(&v).is_ok(), "{name}.{} = {x}", f.name);
                }
            }
        }
    }

    #[test]
    fn a_kind_is_registered_once() {
        assert_eq!(
            register(&mppi::KIND),
            Err(RegistryError::Duplicate("mppi".into()))
        );
        assert!(lookup("pd").is_some() && lookup("nope").is_none());
    }
}
