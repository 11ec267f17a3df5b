//! A sweep file's `[axes]` tables: split by controller and plant, then each controller
//! setting's list read through its descriptor into typed values and checked (non-empty, in
//! range, none twice).

use std::collections::{BTreeMap, HashSet};

use crate::control::kind::ControllerKind;
use crate::settings::Value;

use super::axes::{Axis, SCENARIO_AXES, VariantAxis, variant_axes_of};
use super::file::DEFAULT_TARGET;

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
