//! The settings a sweep can vary (its axes): the swept controller's, as its kind lists them
//! ([`ControllerKind::settings`]): names, symbols, value parsing and labels, the TOML value
//! a point's settings table gets, and a setting's CSV cell; and the scenarios' own settings
//! ([`VariantAxis`]: `[plant]` keys and the mapping). A sweep file's `[axes]` tables are read
//! here too: split by controller and plant, then each controller setting's list read through
//! its descriptor into typed values and checked (non-empty, in range, none twice).

use std::collections::{BTreeMap, HashSet};

use crate::control::kind::{ControllerConfig, ControllerKind};
use crate::settings::{Field, Shape, Value};

use super::file::DEFAULT_TARGET;

/// One sweepable setting of a controller kind: a field of the kind's settings whose
/// descriptor is marked [`Field::sweep`]. Axes order as the kind lists its fields (the first
/// varies slowest).
#[derive(Clone, Copy)]
pub struct Axis {
    kind: &'static ControllerKind,
    /// The field's position in [`ControllerKind::fields`].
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
        (0..kind.fields.len())
            .filter(|&index| kind.fields[index].sweep)
            .map(|index| Axis { kind, index })
            .collect()
    }

    /// The sweepable setting of `kind` called `name` (its name or an alias).
    pub fn named(kind: &'static ControllerKind, name: &str) -> Option<Axis> {
        Axis::all(kind)
            .into_iter()
            .find(|a| a.name() == name || a.field().aliases.contains(&name))
    }

    /// Every sweepable setting of `kind` for a message, its aliases in brackets
    /// ("temperature (lambda), rollouts, ...").
    pub fn names_with_aliases(kind: &'static ControllerKind) -> String {
        Axis::all(kind)
            .iter()
            .map(|a| match a.field().aliases {
                [] => a.name().to_string(),
                aliases => format!("{} ({})", a.name(), aliases.join(", ")),
            })
            .collect::<Vec<_>>()
            .join(", ")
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

    /// The setting's descriptor.
    pub fn field(self) -> &'static Field {
        &self.kind.fields[self.index]
    }

    /// The key in the kind's settings table (and the CSV column).
    pub fn name(self) -> &'static str {
        self.field().name
    }

    /// The paper's symbol, for plot labels.
    pub fn symbol(self) -> &'static str {
        self.field().symbol
    }

    /// Whether the setting is a count (N, T): whole numbers.
    pub fn is_count(self) -> bool {
        self.field().is_count()
    }

    /// The names of a categorical axis's values; None for a numeric axis.
    pub fn value_names(self) -> Option<&'static [&'static str]> {
        self.field().choices()
    }

    /// Whether the axis takes names instead of numbers (`sampling`).
    pub fn is_categorical(self) -> bool {
        self.value_names().is_some()
    }

    /// A value as written, in a file or on the command line, or as a CSV cell: a name of a
    /// categorical axis, else a number (one number for both entries of a pair).
    ///
    /// # Errors
    /// A value the setting does not take, naming it.
    pub fn parse_value(self, text: &str) -> Result<Value, String> {
        self.field().parse_text(text).map_err(|e| e.to_string())
    }

    /// A value read from TOML (a sweep file's list), checked against the field's shape and
    /// range: a pair axis takes one number, applied to both entries.
    ///
    /// # Errors
    /// The value's fault, naming the setting.
    pub fn value_of_toml(self, t: &toml::Value) -> Result<Value, String> {
        let v = match (self.field().shape, t) {
            (Shape::Pair, toml::Value::Array(_)) => {
                return Err(format!(
                    "{t}: a sweep of {} takes one number per point, applied to both entries",
                    self.name()
                ));
            }
            _ => self.field().parse_toml(t).map_err(|e| e.to_string())?,
        };
        self.field().check(&v).map_err(|e| e.to_string())?;
        Ok(v)
    }

    /// The value's position on a plot's scale: the number (a pair's entry), or the index of
    /// a categorical value's name.
    pub fn position(self, v: &Value) -> f64 {
        v.as_f64(self.value_names()).unwrap_or(f64::NAN)
    }

    /// A value for people (plot ticks, titles, messages): the name of a categorical value,
    /// a count as an integer, a pair as its one number.
    pub fn value_label(self, v: &Value) -> String {
        v.label()
    }

    /// A position on the plot's scale ([`Axis::position`]) for people: the name of a
    /// categorical value, a count as an integer, else the number.
    pub fn position_label(self, x: f64) -> String {
        match self.value_names() {
            Some(names) if x >= 0.0 && x.fract() == 0.0 && (x as usize) < names.len() => {
                names[x as usize].to_string()
            }
            _ if self.is_count() => format!("{}", x as i64),
            _ => format!("{x}"),
        }
    }

    /// The axis for a plot's axis label: "lambda (temperature)", or just "sampling".
    pub(super) fn label(self) -> String {
        self.field().label()
    }

    /// The setting's CSV cell in a configuration: a number in its shortest exact form, a pair
    /// as one number when both are equal (else "l;r"), a name as it is; empty if absent.
    pub(super) fn cell(self, config: &dyn ControllerConfig) -> String {
        config
            .get(self.name())
            .map_or_else(String::new, |v| v.cell())
    }
}

/// A number as a CSV cell: Rust's shortest representation that reads back to the same f64
/// (exponent form far from 1), so equal values give equal bytes.
pub(super) fn num(v: f64) -> String {
    crate::settings::cell_number(v)
}

pub(super) fn opt_num(v: Option<f64>) -> String {
    v.map_or_else(String::new, num)
}

/// One setting of the scenarios themselves that a sweep varies, by its path as
/// [`Scenario::set`](crate::sim::scenario::Scenario::set) takes it: a key of the `[plant]`
/// table (`plant.sensor.delay_ticks`, from `[axes.plant.sensor] delay_ticks = [...]`) or the
/// scenario's `mapping` (from `[axes.scenario] mapping = ["network", "exact"]`), and its
/// values as written.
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
        // As the file writes it: `axes.plant.sensor.delay_ticks`, `axes.scenario.mapping`.
        let written = if prefix.is_empty() {
            format!("axes.scenario.{path}")
        } else {
            format!("axes.{path}")
        };
        match value {
            toml::Value::Table(t) => variant_axes_of(t, &path, out)?,
            toml::Value::Array(items) => {
                if items.is_empty() {
                    return Err(format!("{written} is empty: give at least one value"));
                }
                let cells: HashSet<String> = items.iter().map(VariantAxis::cell).collect();
                if cells.len() != items.len() {
                    return Err(format!("{written}: a value is listed twice"));
                }
                // A dotted key beside its table (`"sensor.delay_ticks" = [...]` and
                // `[axes.plant.sensor] delay_ticks = [...]`) names one axis twice.
                if out.iter().any(|a| a.path == path) {
                    return Err(format!(
                        "{written} is given twice (as a dotted key and in its table); give it \
                         once"
                    ));
                }
                out.push(VariantAxis {
                    path,
                    values: items.clone(),
                });
            }
            other => {
                return Err(format!("{written} must be a list of values, got {other}"));
            }
        }
    }
    Ok(())
}

/// Puts the `--set` axes into a sweep file's `[axes]` table, each replacing the file's list
/// for that key: `mppi.b` becomes `[axes.mppi]` `b = [...]` (a controller's settings are one
/// key each, `model.delay_ticks` among them), `plant.a.b` becomes `[axes.plant.a]` `b = [...]`
/// (so that it meets the file's `[axes.plant.a]` table, not a second axis beside it). Returns
/// the paths given, for [`super::file`] to tell the command line's keys from the file's (a
/// setting given under one name here and another there is the command line's).
///
/// # Errors
/// A path without a table, values that are not a list, a path given twice, a path through
/// a key of the file that is not a table.
pub(super) fn set_axes(
    axes: &mut toml::Table,
    set: &[(String, toml::Value)],
) -> Result<HashSet<String>, String> {
    let mut given = HashSet::new();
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
        if !given.insert(path.clone()) {
            return Err(format!(
                "--set {path} is given twice; give each axis once, with all its values"
            ));
        }
        // The scenario's tables nest by path; a controller's settings are one key each.
        let mut keys: Vec<&str> = if table == "plant" || table == "scenario" {
            key.split('.').collect()
        } else {
            vec![key]
        };
        let leaf = keys.pop().expect("split gives one part at least");
        let mut t = &mut *axes;
        let mut at = String::from("axes");
        for k in std::iter::once(table).chain(keys) {
            at = format!("{at}.{k}");
            let entry = t
                .entry(k.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let Some(inner) = entry.as_table_mut() else {
                return Err(format!("--set {path}: {at} is not a table"));
            };
            t = inner;
        }
        t.insert(leaf.to_string(), values.clone());
    }
    Ok(given)
}

/// Axes and their values, in the kind's order.
pub(super) type AxisList = Vec<(Axis, Vec<Value>)>;

/// The axes' tables split: the controller the file names and its table of setting lists
/// (read once the controller's kind is known, [`axes_of_kind`]), and the plant axes
/// (`[axes.plant]`, [`VariantAxis`]).
pub(super) type SplitAxes = (Option<String>, toml::Table, Vec<VariantAxis>);

/// Splits the file's `[axes]` table: `controller.setting = [values]` for one controller, and
/// `plant.<path> = [values]` for the scenarios' `[plant]` tables.
///
/// # Errors
/// A setting given without its controller (the old flat form), or axes for two controllers;
/// each message names the key.
pub(super) fn axes_by_controller(table: toml::Table) -> Result<SplitAxes, String> {
    let mut target = None;
    let mut axes = toml::Table::new();
    let mut plant = Vec::new();
    for (name, value) in table {
        if name == "plant" || name == "scenario" {
            let toml::Value::Table(t) = value else {
                return Err(format!(
                    "axes.{name} = {value}: scenario axes are keys by path, e.g. \
                     [axes.plant.sensor] delay_ticks = [0, 1, 2] or [axes.scenario] mapping = \
                     [\"network\", \"exact\"]"
                ));
            };
            let unknown = t.keys().find(|k| !SCENARIO_AXES.contains(&k.as_str()));
            if let (true, Some(k)) = (name == "scenario", unknown) {
                return Err(format!(
                    "axes.scenario.{k}: not a scenario key a sweep can vary (one of: {}; the \
                     plant's keys go under [axes.plant])",
                    SCENARIO_AXES.join(", ")
                ));
            }
            let prefix = if name == "plant" { "plant" } else { "" };
            variant_axes_of(&t, prefix, &mut plant)?;
            continue;
        }
        let toml::Value::Table(settings) = value else {
            return Err(format!(
                "axes.{name} = {value}: an axis is a setting by path, controller.setting = [values]: \
                 put it under the controller's table, e.g. [axes.{DEFAULT_TARGET}] {name} = [...]"
            ));
        };
        if let Some(first) = &target {
            return Err(format!(
                "axes name settings of two controllers ('{first}', '{name}'); a sweep varies one \
                 controller's settings, the scenario's others run beside it"
            ));
        }
        axes = settings;
        target = Some(name);
    }
    Ok((target, axes, plant))
}

/// The axes of `axes.<target>`, each key a sweepable setting of `kind` and each value a list
/// (names for a categorical setting, numbers otherwise), in the kind's order.
///
/// # Errors
/// A key that is no sweepable setting of the kind (the message lists them), a value that is
/// not a list, a name that is not one of the setting's, a number where a name belongs or the
/// other way round.
fn axes_of_kind(
    kind: &'static ControllerKind,
    target: &str,
    table: toml::Table,
    cli: &HashSet<String>,
) -> Result<AxisList, String> {
    // Each axis with the key it was given under and whether the command line gave it.
    let mut axes: Vec<(Axis, Vec<Value>, String, bool)> = Vec::new();
    for (key, value) in table {
        let path = format!("axes.{target}.{key}");
        // By the setting's name or an alias (the paper's symbols: `lambda` for temperature).
        let axis = Axis::named(kind, &key).ok_or_else(|| {
            format!(
                "{path}: '{key}' is not a sweepable setting of kind '{}' (one of: {}){}",
                kind.kind,
                Axis::names_with_aliases(kind),
                if key == "seed" {
                    "; a sweep's seeds are its `seeds` list (--seeds)"
                } else {
                    ""
                }
            )
        })?;
        let from_cli = cli.contains(&format!("{target}.{key}"));
        if let Some(at) = axes.iter().position(|(a, ..)| *a == axis) {
            let (_, _, first, first_cli) = &axes[at];
            match (*first_cli, from_cli) {
                (true, true) => {
                    return Err(format!(
                        "--set {target}.{first} and --set {target}.{key} are the same \
                         setting, {} given twice; give it once",
                        axis.name()
                    ));
                }
                // The command line's list replaces the file's, under either name.
                (true, false) => continue,
                (false, true) => {
                    axes.remove(at);
                }
                (false, false) => {
                    return Err(format!(
                        "{path}: {} is given twice (under two of its names); give it once",
                        axis.name()
                    ));
                }
            }
        }
        let toml::Value::Array(items) = value else {
            return Err(format!("{path} must be a list of values, got {value}"));
        };
        let values = items
            .iter()
            .map(|v| axis.value_of_toml(v))
            .collect::<Result<Vec<Value>, String>>()
            .map_err(|e| format!("{path}: {e}"))?;
        axes.push((axis, values, key, from_cli));
    }
    let mut axes: AxisList = axes.into_iter().map(|(a, v, ..)| (a, v)).collect();
    axes.sort_by_key(|(a, _)| *a);
    Ok(axes)
}

/// The swept controller's axes from the file's table, each a non-empty list of valid values,
/// none twice, in the kind's order.
pub(super) fn checked_axes(
    kind: &'static ControllerKind,
    target: &str,
    table: toml::Table,
    cli: &HashSet<String>,
) -> Result<AxisList, String> {
    let axes: BTreeMap<Axis, Vec<Value>> = axes_of_kind(kind, target, table, cli)?
        .into_iter()
        .collect();
    for (axis, values) in &axes {
        let key = format!("axes.{target}.{}", axis.name());
        if values.is_empty() {
            return Err(format!("{key} is empty: give at least one value"));
        }
        for v in values {
            axis.field().check(v).map_err(|e| format!("{key}: {e}"))?;
        }
        let mut seen = HashSet::new();
        for v in values {
            if !seen.insert(v.cell()) {
                let v = axis.value_label(v);
                return Err(format!("{key}: {v} is listed twice"));
            }
        }
    }
    Ok(axes.into_iter().collect())
}
