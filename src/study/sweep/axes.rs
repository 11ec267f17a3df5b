//! The settings a sweep can vary (its axes): the swept controller's, as its kind lists them
//! ([`ControllerKind::settings`]): names, symbols, value parsing and labels, the TOML value
//! a point's settings table gets, and a setting's CSV cell; and the scenarios' own settings
//! ([`VariantAxis`]: `[plant]` keys and the mapping).

use super::*;
use crate::control::kind::{Setting, SettingValue};

/// One sweepable setting of a controller kind: entry `index` of the kind's
/// [`ControllerKind::settings`]. Axes order as the kind lists them (the first varies slowest).
#[derive(Clone, Copy)]
pub struct Axis {
    kind: &'static ControllerKind,
    index: usize,
}

impl std::fmt::Debug for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.kind.kind, self.name())
    }
}

impl PartialEq for Axis {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self.kind, other.kind) && self.index == other.index
    }
}

impl Eq for Axis {}

impl PartialOrd for Axis {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Axis {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (self.kind.kind, self.index).cmp(&(other.kind.kind, other.index))
    }
}

impl std::hash::Hash for Axis {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        (self.kind.kind, self.index).hash(state);
    }
}

impl Axis {
    /// Every sweepable setting of `kind`, in grid order.
    pub fn all(kind: &'static ControllerKind) -> Vec<Axis> {
        (0..kind.settings.len())
            .map(|index| Axis { kind, index })
            .collect()
    }

    /// The setting of `kind` called `name`.
    pub fn named(kind: &'static ControllerKind, name: &str) -> Option<Axis> {
        Axis::all(kind).into_iter().find(|a| a.name() == name)
    }

    /// An MPPI setting by name (the paper's axes: lambda, N, T, nu, sampling, ...).
    ///
    /// # Panics
    /// If MPPI has no such setting (a programming error; a test lists them).
    pub fn mppi(name: &str) -> Axis {
        Axis::named(&crate::control::mppi::KIND, name)
            .unwrap_or_else(|| panic!("MPPI has no sweepable setting '{name}'"))
    }

    /// The kind whose setting this is.
    pub fn kind(self) -> &'static ControllerKind {
        self.kind
    }

    fn setting(self) -> &'static Setting {
        &self.kind.settings[self.index]
    }

    /// The key in the kind's settings table (and the CSV column).
    pub fn name(self) -> &'static str {
        self.setting().name
    }

    /// The paper's symbol, for plot labels.
    pub fn symbol(self) -> &'static str {
        self.setting().symbol
    }

    /// Whether the setting is a count (N, T): whole numbers >= 1.
    pub fn is_count(self) -> bool {
        self.setting().value == SettingValue::Count
    }

    /// The names of a categorical axis's values, value `i` being `names[i]`; None for a
    /// numeric axis.
    pub fn value_names(self) -> Option<&'static [&'static str]> {
        match self.setting().value {
            SettingValue::Choice(names) => Some(names),
            _ => None,
        }
    }

    /// Whether the axis takes names instead of numbers (`sampling`).
    pub fn is_categorical(self) -> bool {
        self.value_names().is_some()
    }

    /// A value as written, in a file or on the command line, or as a CSV cell: a name of
    /// [`Axis::value_names`] for a categorical axis (giving its index), else a number.
    ///
    /// # Errors
    /// An unknown name (the message lists the valid ones), or not a number.
    pub fn parse_value(self, text: &str) -> Result<f64, String> {
        match self.value_names() {
            Some(names) => names
                .iter()
                .position(|n| *n == text)
                .map(|i| i as f64)
                .ok_or_else(|| {
                    format!(
                        "unknown {} value '{text}' (one of: {})",
                        self.name(),
                        names.join(", ")
                    )
                }),
            None => text
                .parse()
                .map_err(|_| format!("'{text}' is not a number")),
        }
    }

    /// The name of a categorical value (None for a numeric axis or an index out of range).
    pub fn value_name(self, v: f64) -> Option<&'static str> {
        let names = self.value_names()?;
        (v >= 0.0 && v.fract() == 0.0)
            .then(|| names.get(v as usize).copied())
            .flatten()
    }

    /// A value for people (plot ticks, titles, messages): the name of a categorical value,
    /// a count as an integer, else the number.
    pub fn value_label(self, v: f64) -> String {
        if let Some(name) = self.value_name(v) {
            name.to_string()
        } else if self.is_count() {
            format!("{}", v as usize)
        } else {
            format!("{v}")
        }
    }

    /// The axis for a plot's axis label: "lambda (temperature)", or just "sampling".
    pub(super) fn label(self) -> String {
        if self.symbol() == self.name() {
            self.name().to_string()
        } else {
            format!("{} ({})", self.symbol(), self.name())
        }
    }

    /// The value `v` as the setting's TOML value in a controller table (the kind checks it
    /// when the point is built): a count as an integer, a pair with `v` twice, a categorical
    /// index as its name.
    pub fn toml_value(self, v: f64) -> toml::Value {
        match self.setting().value {
            SettingValue::Count => toml::Value::Integer(v as i64),
            SettingValue::Pair => toml::Value::Array(vec![v.into(), v.into()]),
            // Checked by `Sweep::parse`: an index of the names.
            SettingValue::Choice(names) => names[v as usize].into(),
            SettingValue::Real => toml::Value::Float(v),
        }
    }

    /// The setting's CSV cell from a table of the values in effect
    /// ([`ControllerKind::effective`]): a number in its shortest exact form, a pair as one
    /// number when both are equal (else "l;r"), a name as it is. Empty if absent.
    pub(super) fn cell(self, effective: &toml::Table) -> String {
        fn number(v: &toml::Value) -> Option<String> {
            match v {
                toml::Value::Float(f) => Some(num(*f)),
                toml::Value::Integer(i) => Some(i.to_string()),
                _ => None,
            }
        }
        match effective.get(self.name()) {
            None => String::new(),
            Some(toml::Value::String(s)) => s.clone(),
            Some(toml::Value::Array(pair)) if pair.len() == 2 => {
                let (l, r) = (number(&pair[0]), number(&pair[1]));
                match (l, r) {
                    (Some(l), Some(r)) if l == r => l,
                    (Some(l), Some(r)) => format!("{l};{r}"),
                    _ => String::new(),
                }
            }
            Some(v) => number(v).unwrap_or_default(),
        }
    }
}

/// A number as a CSV cell: Rust's shortest representation that reads back to the same f64
/// (exponent form far from 1), so equal values give equal bytes.
pub(super) fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

pub(super) fn opt_num(v: Option<f64>) -> String {
    v.map_or_else(String::new, num)
}

/// One setting of the scenarios themselves that a sweep varies, by its path as
/// [`Scenario::set`] takes it: a key of the `[plant]` table (`plant.sensor.delay_ticks`, from
/// `[axes.plant.sensor] delay_ticks = [...]`) or the scenario's `mapping` (from
/// `[axes.scenario] mapping = ["network", "exact"]`), and its values as written.
#[derive(Debug, Clone, PartialEq)]
pub struct VariantAxis {
    /// The path, e.g. `plant.sensor.delay_ticks` or `mapping`.
    pub path: String,
    /// The values, in the file's order.
    pub values: Vec<toml::Value>,
}

/// The scenario keys (outside `[plant]`) a sweep can vary, under `[axes.scenario]`.
pub const SCENARIO_AXES: [&str; 1] = ["mapping"];

impl VariantAxis {
    /// The CSV column (and plot label): the path.
    pub fn column(&self) -> String {
        self.path.clone()
    }

    /// A value as its CSV cell: a number as Rust prints it, a name as it is.
    pub fn cell(v: &toml::Value) -> String {
        match v {
            toml::Value::String(s) => s.clone(),
            toml::Value::Float(x) => num(*x),
            other => other.to_string(),
        }
    }
}

/// Every leaf of the `[axes.plant]` table as a plant axis, in path order.
///
/// # Errors
/// A leaf that is not a non-empty list of distinct values, naming its key.
pub(super) fn variant_axes_of(
    table: &toml::Table,
    prefix: &str,
    out: &mut Vec<VariantAxis>,
) -> Result<(), String> {
    for (key, value) in table {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(t) => variant_axes_of(t, &path, out)?,
            toml::Value::Array(items) => {
                if items.is_empty() {
                    return Err(format!(
                        "axes.plant.{path} is empty: give at least one value"
                    ));
                }
                let cells: HashSet<String> = items.iter().map(VariantAxis::cell).collect();
                if cells.len() != items.len() {
                    return Err(format!("axes.plant.{path}: a value is listed twice"));
                }
                out.push(VariantAxis {
                    path,
                    values: items.clone(),
                });
            }
            other => {
                return Err(format!("axes.{path} must be a list of values, got {other}"));
            }
        }
    }
    Ok(())
}

/// Puts the `--set` axes into a sweep file's `[axes]` table: `a.b.c` becomes `[axes.a]`
/// `"b.c" = [...]`.
pub(super) fn set_axes(
    axes: &mut toml::Table,
    set: &[(String, toml::Value)],
) -> Result<(), String> {
    for (path, values) in set {
        let Some((table, key)) = path.split_once('.') else {
            return Err(format!(
                "--set {path}: an axis is controller.setting, plant.<key> or scenario.mapping"
            ));
        };
        if !values.is_array() {
            return Err(format!(
                "--set {path}: the values must be a list, e.g. 0.05,0.08"
            ));
        }
        let entry = axes
            .entry(table.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let Some(t) = entry.as_table_mut() else {
            return Err(format!("--set {path}: axes.{table} is not a table"));
        };
        t.insert(key.to_string(), values.clone());
    }
    Ok(())
}
