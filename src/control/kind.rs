//! What a controller kind is: the entry a kind's own file defines ([`ControllerKind`]), what
//! every controller of a run shares ([`BuildContext`]), and a controller's configuration, typed
//! from the first parse on ([`ControllerConfig`]: its kind's settings struct behind a small
//! trait). [`crate::control::registry`] lists the kinds.
//!
//! A kind's settings struct is written with [`settings!`](crate::settings!), so each field has
//! one descriptor ([`Field`]: name, symbol, aliases, unit, range, default, doc), and implements
//! [`KindSettings`] (its rules across fields and how it builds its controller). The kind's
//! entry is then its names, its colour and `parse: parse_config::<ItsSettings>`.

use std::any::Any;
use std::fmt;
use std::sync::Arc;

use crate::control::Controller;
use crate::mapping::Mapping;
use crate::settings::{self, Field, SettingError, Settings, Value};

/// What every controller of a run shares.
#[derive(Clone)]
pub struct BuildContext {
    /// The actuator-joint mapping the controllers see the joints through.
    pub mapping: Arc<dyn Mapping>,
    /// The scenario's seed: every random draw of a controller comes from it.
    pub seed: u64,
    /// Whether the controller stops its work at its wall-clock deadline (MPPI's 0.85 ms
    /// timeout). Off in offline runs, so the commands do not depend on the machine's load;
    /// on under `--realtime` or `enforce_deadline = true`.
    pub enforce_deadline: bool,
}

/// One controller kind.
pub struct ControllerKind {
    /// The `kind` a scenario names it by ("mppi").
    pub kind: &'static str,
    /// How reports name it for people ("MPPI").
    pub label: &'static str,
    /// The colour its first controller in a figure is drawn in, RGB (the paper's: MPPI blue,
    /// PD orange); further controllers of the kind take the next free colour of the palette.
    pub colour: [u8; 3],
    /// Whether its commands depend on the seed (a sweep then runs it once per seed).
    pub seeded: bool,
    /// Reads a settings table (the `[[controller]]` table less `kind` and `name`) into a
    /// checked configuration: unknown keys refused, every value checked. Usually
    /// [`parse_config`] of the kind's settings struct.
    pub parse: fn(&toml::Table) -> Result<Arc<dyn ControllerConfig>, SettingError>,
    /// One descriptor per setting, in the struct's order: what a table may hold, what a
    /// sweep may vary ([`Field::sweep`], in grid order), what the template and the docs list.
    pub fields: &'static [Field],
}

impl ControllerKind {
    /// The setting called `key` (its name or an alias).
    pub fn field(&self, key: &str) -> Option<&'static Field> {
        settings::lookup(self.fields, key)
    }

    /// The settings a sweep may vary, in grid order (the first varies slowest).
    pub fn axes(&self) -> impl Iterator<Item = &'static Field> + '_ {
        self.fields.iter().filter(|f| f.sweep)
    }

    /// The settings a tuner searches, with their ranges ([`Field::search`]): the one list a
    /// tuning protocol reads, so every kind declares what is tuned beside the setting.
    pub fn tunables(&self) -> impl Iterator<Item = &'static Field> + '_ {
        self.fields.iter().filter(|f| f.search.is_some())
    }

    /// The kind's configuration with every setting at its default.
    ///
    /// # Panics
    /// If the defaults do not pass the kind's own checks (a programming error; tested for
    /// every built-in kind).
    pub fn default_config(&self) -> Arc<dyn ControllerConfig> {
        (self.parse)(&toml::Table::new()).expect("a kind's defaults are valid")
    }

    /// The error for a key that is no setting of this kind, listing its settings. Its path
    /// is the key alone: the caller puts the controller's name before it
    /// ([`SettingError::within`]), which is not always the kind's (it read `mppi.mppi.foo`).
    pub fn unknown(&self, key: &str) -> SettingError {
        settings::unknown(self.fields, "", key)
    }
}

impl fmt::Debug for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.kind)
    }
}

/// A controller's configuration: its kind's settings struct, checked, behind a small trait,
/// so that a scenario, a sweep point or `--set` carries the typed value and changes one field
/// on it, never a table parsed again.
pub trait ControllerConfig: Send + Sync + fmt::Debug + Any {
    /// Its kind.
    fn kind(&self) -> &'static ControllerKind;
    /// The fields of the nested table `name` (MPPI's `model`), if it is one.
    fn nested_fields(&self, _name: &str) -> Option<&'static [Field]> {
        None
    }
    /// The value of setting `name` (its field name).
    fn get(&self, name: &str) -> Option<Value>;
    /// The same configuration with one setting (by name or alias) changed, checked.
    ///
    /// # Errors
    /// [`SettingError`] naming the field: unknown, wrong shape, out of range, or a rule across
    /// fields.
    fn with(&self, name: &str, value: Value) -> Result<Arc<dyn ControllerConfig>, SettingError>;
    /// Builds the controller.
    ///
    /// # Errors
    /// The kind's own error.
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>>;
    /// Every setting in effect, as a table (absent optional settings left out).
    fn to_table(&self) -> toml::Table;
    /// Whether `other` is the same kind with the same settings.
    fn same_as(&self, other: &dyn ControllerConfig) -> bool;
    /// For [`settings_of`].
    fn as_any(&self) -> &dyn Any;
}

/// A kind's settings struct: its fields described by [`settings!`](crate::settings!), its
/// rules across fields, and how it builds its controller.
pub trait KindSettings: Settings {
    /// The kind these are the settings of.
    fn kind() -> &'static ControllerKind;

    /// Rules across fields, after each field's own range (e.g. N T bounded). Default none.
    ///
    /// # Errors
    /// [`SettingError::Invalid`] naming a field.
    fn check(&self) -> Result<(), SettingError> {
        Ok(())
    }

    /// Builds the controller from checked settings.
    ///
    /// # Errors
    /// The kind's own error.
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>>;
}

/// The configuration of a kind with settings `S`.
#[derive(Clone, PartialEq)]
pub struct Config<S>(pub S);

/// Only the settings that differ from their defaults, in the struct's order (a nested table
/// whole, when it differs): a setting added later at its default changes no configuration's
/// text, so neither the grid hash of a sweep that never names it.
impl<S: Settings> fmt::Debug for Config<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let default = S::default();
        let mut out = f.debug_map();
        for field in S::FIELDS {
            if let Some(v) = self.0.get(field.name) {
                if default.get(field.name) != Some(v) {
                    out.entry(&field.name, &v);
                }
            } else if let (Some(n), Some(d)) =
                (self.0.nested(field.name), default.nested(field.name))
                && format!("{n:?}") != format!("{d:?}")
            {
                out.entry(&field.name, &n);
            }
        }
        out.finish()
    }
}

impl<S: KindSettings> ControllerConfig for Config<S> {
    fn kind(&self) -> &'static ControllerKind {
        S::kind()
    }
    fn get(&self, name: &str) -> Option<Value> {
        self.0.get(name)
    }
    fn with(&self, name: &str, value: Value) -> Result<Arc<dyn ControllerConfig>, SettingError> {
        let mut s = self.0.clone();
        // A dotted name reaches into a nested table (`model.delay_ticks`).
        settings::set_path(&mut s, name, value)?;
        s.check()?;
        Ok(Arc::new(Config(s)))
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        self.0.build(ctx)
    }
    fn to_table(&self) -> toml::Table {
        settings::to_table(&self.0)
    }
    fn same_as(&self, other: &dyn ControllerConfig) -> bool {
        other
            .as_any()
            .downcast_ref::<Self>()
            .is_some_and(|o| o == self)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn nested_fields(&self, name: &str) -> Option<&'static [Field]> {
        self.0.nested(name).map(|n| n.fields())
    }
}

/// [`ControllerKind::parse`] for a settings struct: the defaults, the table's keys over them
/// (by name or alias), every value checked, then the rules across fields; `seed` refused.
///
/// # Errors
/// [`SettingError`] naming the key.
pub fn parse_config<S: KindSettings>(
    table: &toml::Table,
) -> Result<Arc<dyn ControllerConfig>, SettingError> {
    if table.contains_key("seed") {
        return Err(SettingError::Other(
            "`seed` is not a controller setting: the scenario's top-level `seed` seeds every \
             controller"
                .into(),
        ));
    }
    let s: S = settings::from_table(table)?;
    s.check()?;
    Ok(Arc::new(Config(s)))
}

/// A configuration from settings built in code, checked as a table's would be.
///
/// # Errors
/// [`SettingError`] naming the first bad field.
pub fn config_of<S: KindSettings>(s: S) -> Result<Arc<dyn ControllerConfig>, SettingError> {
    settings::check_fields(&s)?;
    s.check()?;
    Ok(Arc::new(Config(s)))
}

/// The settings struct behind a configuration, if it is of type `S`.
pub fn settings_of<S: KindSettings>(config: &dyn ControllerConfig) -> Option<&S> {
    config.as_any().downcast_ref::<Config<S>>().map(|c| &c.0)
}
