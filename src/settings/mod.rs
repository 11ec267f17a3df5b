//! Settings described once: every field of every settings struct (a controller kind's, the
//! plant's) has one [`Field`] descriptor beside it, written by the [`settings!`](crate::settings!)
//! macro together with the field itself: its name, the paper's symbol, aliases, unit, range,
//! default and doc. Everything that needs a field's facts reads the descriptor: parsing a
//! table ([`from_table`]), validation messages ([`check_fields`]), the scenario template,
//! the docs check, sweep axes, `--set` and the tuner's search ranges.
//!
//! Values travel typed ([`Value`]: a real, a count, a pair, a choice, ...) from the first
//! parse on; a TOML table is read once, into the settings struct, and a setting changed
//! later (a sweep point, `--set`) is changed on the struct ([`Settings::set`]), checked
//! against its range there and then.

mod field;
mod macros;
mod value;

pub use field::{Bound, Field, Range, Search, Shape, field};
pub use value::{ChoiceType, FieldType, Value, cell_number};

/// The choice-enum macro, reached through this module (`crate::settings::choice_type!`).
pub use crate::choice_type;

use std::fmt;

/// Why a setting was refused: the path names it (`mppi.temperature`,
/// `plant.sensor.delay_ticks`, or the bare field name where the caller adds the path).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SettingError {
    /// A value out of its field's range.
    #[error("`{path}` = {value} is invalid: it must be {expected}")]
    Invalid {
        /// The setting's path.
        path: String,
        /// The value given, as written.
        value: String,
        /// What it must satisfy (from the field's range, or a rule across fields).
        expected: String,
    },
    /// A value of the wrong type (a name where a number belongs, ...).
    #[error("`{path}` = {value}: expected {expected}")]
    WrongType {
        /// The setting's path.
        path: String,
        /// The value given, as written.
        value: String,
        /// What the field takes.
        expected: String,
    },
    /// A key that is no field of the struct, named by its whole path once (`mppi.foo`).
    #[error("`{}`: unknown setting (one of: {known})", key_path(path, key))]
    Unknown {
        /// The table's path ("mppi", "plant.sensor").
        path: String,
        /// The key given.
        key: String,
        /// The struct's fields, with their aliases in brackets.
        known: String,
    },
    /// One field given under two of its names.
    #[error("`{path}`: `{first}` and `{second}` are the same setting: give one of them")]
    Twice {
        /// The table's path.
        path: String,
        /// One name given.
        first: String,
        /// The other.
        second: String,
    },
    /// Anything else, in words.
    #[error("{0}")]
    Other(String),
}

/// `path.key`, or `key` at the top.
fn key_path(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

impl SettingError {
    /// The same error with `prefix.` put before its path (a table inside another).
    pub fn within(self, prefix: &str) -> Self {
        let join = |p: String| {
            if prefix.is_empty() {
                p
            } else if p.is_empty() {
                prefix.to_string()
            } else if p.starts_with('[') {
                format!("{prefix}{p}")
            } else {
                format!("{prefix}.{p}")
            }
        };
        match self {
            SettingError::Invalid {
                path,
                value,
                expected,
            } => SettingError::Invalid {
                path: join(path),
                value,
                expected,
            },
            SettingError::WrongType {
                path,
                value,
                expected,
            } => SettingError::WrongType {
                path: join(path),
                value,
                expected,
            },
            SettingError::Unknown { path, key, known } => SettingError::Unknown {
                path: join(path),
                key,
                known,
            },
            SettingError::Twice {
                path,
                first,
                second,
            } => SettingError::Twice {
                path: join(path),
                first,
                second,
            },
            other => other,
        }
    }
}

/// A settings struct whose every field has a [`Field`] descriptor: written by
/// [`settings!`](crate::settings!), which also writes the struct, its `Default` and the
/// accessors, so a field's name is written once.
pub trait Settings: Default + Clone + fmt::Debug + PartialEq + Send + Sync + 'static {
    /// One descriptor per field, in the struct's order.
    const FIELDS: &'static [Field];

    /// The value of field `name` (its name, not an alias); `None` for no such field or a
    /// field that is no single value (a nested table, a list of tables).
    fn get(&self, name: &str) -> Option<Value>;

    /// Field `name` set to `value`, converted to the field's type (a count given as a real
    /// is refused) but not range-checked: [`Settings::set`] checks.
    ///
    /// # Errors
    /// No such field, or a value of another shape.
    fn put(&mut self, name: &str, value: Value) -> Result<(), SettingError>;

    /// The nested settings table (or list of tables) `name` (`[plant.sensor]`), if the
    /// struct has one so named.
    fn nested_mut(&mut self, _name: &str) -> Option<&mut dyn Nested> {
        None
    }

    /// The nested table `name`, to read.
    fn nested(&self, _name: &str) -> Option<&dyn Nested> {
        None
    }

    /// Field `name` (or an alias) set to `value` and range-checked.
    ///
    /// # Errors
    /// [`SettingError`] naming the field: unknown, wrong shape, out of range.
    fn set(&mut self, name: &str, value: Value) -> Result<(), SettingError> {
        let f = lookup(Self::FIELDS, name).ok_or_else(|| unknown(Self::FIELDS, "", name))?;
        f.check(&value)?;
        self.put(f.name, value)
    }
}

/// A nested table of settings (or a list of such tables) seen without its type: what
/// [`Settings::nested_mut`] hands out, so that a table inside a table is read, and a path
/// `sensor.delay_ticks` set, through its parent.
pub trait Nested: fmt::Debug {
    /// The fields of the table (of each table of a list).
    fn fields(&self) -> &'static [Field];
    /// Reads a TOML value (a table; a list of tables for a list) over what is there.
    ///
    /// # Errors
    /// As [`read_table`].
    fn read(&mut self, value: &toml::Value) -> Result<(), SettingError>;
    /// Sets the field at `path` (`delay_ticks`, or `geometry.rod_length_mm` further down).
    ///
    /// # Errors
    /// As [`Settings::set`].
    fn set_path(&mut self, path: &str, value: Value) -> Result<(), SettingError>;
    /// Checks every value ([`check_fields`]).
    ///
    /// # Errors
    /// As [`check_fields`].
    fn check(&self) -> Result<(), SettingError>;
}

/// Sets the field at a dotted `path` inside `s`, through its nested tables.
///
/// # Errors
/// As [`Settings::set`], the path relative to `s`.
pub fn set_path<S: Settings>(s: &mut S, path: &str, value: Value) -> Result<(), SettingError> {
    if let Some((head, rest)) = path.split_once('.') {
        return match s.nested_mut(head) {
            Some(nested) => nested.set_path(rest, value).map_err(|e| e.within(head)),
            None => Err(unknown(S::FIELDS, "", head)),
        };
    }
    s.set(path, value)
}

/// [`Nested::read`] for a settings struct: the value must be a table.
///
/// # Errors
/// Not a table, or as [`read_table`].
pub fn read_nested<S: Settings>(s: &mut S, value: &toml::Value) -> Result<(), SettingError> {
    match value {
        toml::Value::Table(t) => read_table(s, t),
        other => Err(SettingError::WrongType {
            path: String::new(),
            value: value::brief_toml(other),
            expected: "a table".into(),
        }),
    }
}

/// The field called `key` (its name or one of its aliases).
pub fn lookup(fields: &'static [Field], key: &str) -> Option<&'static Field> {
    fields
        .iter()
        .find(|f| f.name == key || f.aliases.contains(&key))
}

/// The error for a key that names no field, listing the fields (aliases in brackets).
pub fn unknown(fields: &'static [Field], path: &str, key: &str) -> SettingError {
    let known: Vec<String> = fields
        .iter()
        .map(|f| {
            if f.aliases.is_empty() {
                f.name.to_string()
            } else {
                format!("{} ({})", f.name, f.aliases.join(", "))
            }
        })
        .collect();
    SettingError::Unknown {
        path: path.to_string(),
        key: key.to_string(),
        known: known.join(", "),
    }
}

/// Reads a TOML table into `s`, over the values it has: every key a field (by its name or an
/// alias, not both), every value of the field's shape and within its range; nested tables go
/// to the struct's nested settings.
///
/// # Errors
/// [`SettingError`] naming the first bad key (its path relative to the table).
pub fn read_table<S: Settings>(s: &mut S, table: &toml::Table) -> Result<(), SettingError> {
    let mut seen: Vec<(&'static str, &str)> = Vec::new();
    for (key, value) in table {
        if let Some(nested) = s.nested_mut(key) {
            nested.read(value).map_err(|e| e.within(key))?;
            continue;
        }
        let f = lookup(S::FIELDS, key).ok_or_else(|| unknown(S::FIELDS, "", key))?;
        if let Some((_, first)) = seen.iter().find(|(name, _)| *name == f.name) {
            return Err(SettingError::Twice {
                path: String::new(),
                first: first.to_string(),
                second: key.clone(),
            });
        }
        seen.push((f.name, key));
        let v = f.parse_toml(value)?;
        f.check(&v)?;
        s.put(f.name, v)?;
    }
    Ok(())
}

/// A settings struct read from a TOML table: the defaults, then the table's keys
/// ([`read_table`]).
///
/// # Errors
/// As [`read_table`].
pub fn from_table<S: Settings>(table: &toml::Table) -> Result<S, SettingError> {
    let mut s = S::default();
    read_table(&mut s, table)?;
    Ok(s)
}

/// Checks every field's value against its descriptor's range (a struct built in code, not
/// read from a table, has not been checked yet).
///
/// # Errors
/// [`SettingError::Invalid`] naming the first bad field.
pub fn check_fields<S: Settings>(s: &S) -> Result<(), SettingError> {
    for f in S::FIELDS {
        if let Some(v) = s.get(f.name) {
            f.check(&v)?;
        } else if let Some(nested) = s.nested(f.name) {
            nested.check().map_err(|e| e.within(f.name))?;
        }
    }
    Ok(())
}

/// Every single-valued field's value as a TOML table (absent optional fields left out): what
/// a sweep writes in its settings columns, and what a result records of the settings in
/// effect.
pub fn to_table<S: Settings>(s: &S) -> toml::Table {
    S::FIELDS
        .iter()
        .filter_map(|f| Some((f.name.to_string(), s.get(f.name)?.to_toml()?)))
        .collect()
}

#[cfg(test)]
mod tests;
