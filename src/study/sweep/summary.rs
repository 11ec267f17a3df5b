//! The summary over seeds per setting, and the paper's question (which setting vibrates least at the limit) answered from it.

use std::collections::BTreeMap;
use std::path::Path;

use crate::control::kind::ControllerKind;
use crate::report::output::write_atomic_with;
use crate::settings::{SettingError, Value};

use super::axes::{Axis, opt_num};
use super::file::Sweep;
use super::plots::{fmt_value, metric_label};
use super::rows::{
    KEY_COLUMNS, MEASURED_COLUMNS, STATUS_COLUMN, columns, stat_columns, timing_path,
};

/// The runs of one setting (scenario, controller, every axis) over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Scenario name.
    pub scenario: String,
    /// The controller's name in the scenario.
    pub controller: String,
    /// The scenario axes' columns (`plant.<path>`, `mapping`:
    /// [`VariantAxis`](super::axes::VariantAxis)) and this group's cells in them (none without
    /// such axes).
    pub variant: Vec<(String, String)>,
    /// The swept kind's sweepable settings, each axis with this group's value, read back from
    /// the CSV once, typed ([`Field::parse_cell`](crate::settings::Field::parse_cell));
    /// [`Value::Absent`] for a baseline's empty cells.
    pub settings: Vec<(Axis, Value)>,
    /// Seeds averaged.
    pub seeds: usize,
    /// Of them, runs whose simulation diverged (a `status` of `diverged: ...`, no numbers).
    pub diverged: usize,
    /// Of them, runs whose controller was on a fallback too often (`degraded: ...`): the
    /// setting is never named best.
    pub degraded: usize,
    /// Per [`stat_columns`]: mean over the seeds (None if any seed has no value, e.g. never
    /// settles).
    pub mean: Vec<Option<f64>>,
    /// Per [`stat_columns`]: sample standard deviation (0 for one seed).
    pub std: Vec<Option<f64>>,
    /// Per [`stat_columns`]: the largest value over the seeds (None as for `mean`).
    pub max: Vec<Option<f64>>,
}

impl Group {
    /// The mean of a stat column.
    pub fn mean_of(&self, column: &str) -> Option<f64> {
        let i = stat_columns().iter().position(|c| *c == column)?;
        self.mean[i]
    }

    /// The spread of a stat column.
    pub fn std_of(&self, column: &str) -> Option<f64> {
        let i = stat_columns().iter().position(|c| *c == column)?;
        self.std[i]
    }

    /// The largest value of a stat column over the seeds.
    pub fn max_of(&self, column: &str) -> Option<f64> {
        let i = stat_columns().iter().position(|c| *c == column)?;
        self.max[i]
    }

    /// A setting's value (None where absent: a baseline's).
    pub fn setting(&self, axis: Axis) -> Option<&Value> {
        self.settings
            .iter()
            .find(|(a, _)| *a == axis)
            .map(|(_, v)| v)
            .filter(|v| **v != Value::Absent)
    }

    /// A setting as its position on a plot's scale: the number, or for a categorical axis
    /// the index of its name ([`Axis::position`]); None where absent.
    pub fn position(&self, axis: Axis) -> Option<f64> {
        self.setting(axis).map(|v| axis.position(v))
    }

    /// Whether two groups have the same value on each of `axes`.
    pub fn same_on(&self, other: &Group, axes: &[Axis]) -> bool {
        axes.iter().all(|&a| self.setting(a) == other.setting(a))
    }
}

/// Groups rows (in grid order) by everything but the seed and averages every stat column;
/// `kind` is the swept controller's (its settings are the settings columns), `plant` the
/// scenario axes' columns ([`Sweep::variant_columns`]).
///
/// # Errors
/// A settings cell its field does not take (a result file edited by hand).
pub fn summarise(
    kind: &'static ControllerKind,
    plant: &[String],
    rows: &[Vec<String>],
) -> Result<Vec<Group>, SettingError> {
    let header = columns(kind, plant);
    let col = |name: &str| header.iter().position(|c| c == name).expect("a column");
    let stats = stat_columns();
    let stat_idx: Vec<usize> = stats.iter().map(|s| col(s)).collect();
    let status = col(STATUS_COLUMN);
    let plant_range = KEY_COLUMNS.len()..KEY_COLUMNS.len() + plant.len();
    let axes = Axis::all(kind);
    let settings = plant_range.end..plant_range.end + axes.len();
    let mut order: Vec<Vec<String>> = Vec::new();
    let mut groups: BTreeMap<Vec<String>, Vec<&Vec<String>>> = BTreeMap::new();
    for row in rows {
        let mut key = vec![row[3].clone(), row[4].clone()];
        key.extend(row[plant_range.clone()].iter().cloned());
        key.extend(row[settings.clone()].iter().cloned());
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(row);
    }
    order
        .into_iter()
        .map(|key| {
            let members = &groups[&key];
            let (mut mean, mut std, mut max) = (Vec::new(), Vec::new(), Vec::new());
            for &i in &stat_idx {
                let values: Option<Vec<f64>> =
                    members.iter().map(|r| r[i].parse::<f64>().ok()).collect();
                match values {
                    Some(v) if !v.is_empty() => {
                        let n = v.len() as f64;
                        let m = v.iter().sum::<f64>() / n;
                        let s = if v.len() > 1 {
                            (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
                        } else {
                            0.0
                        };
                        mean.push(Some(m));
                        std.push(Some(s));
                        max.push(Some(v.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
                    }
                    _ => {
                        mean.push(None);
                        std.push(None);
                        max.push(None);
                    }
                }
            }
            let n_plant = plant.len();
            let settings = axes
                .iter()
                .zip(&key[2 + n_plant..])
                .map(|(&a, cell)| Ok((a, a.field().parse_cell(cell)?)))
                .collect::<Result<_, SettingError>>()?;
            Ok(Group {
                scenario: key[0].clone(),
                controller: key[1].clone(),
                variant: plant
                    .iter()
                    .cloned()
                    .zip(key[2..2 + n_plant].iter().cloned())
                    .collect(),
                settings,
                seeds: members.len(),
                diverged: members
                    .iter()
                    .filter(|r| r[status].starts_with("diverged"))
                    .count(),
                degraded: members
                    .iter()
                    .filter(|r| r[status].starts_with("degraded"))
                    .count(),
                mean,
                std,
                max,
            })
        })
        .collect()
}

/// Writes the summary over seeds: `path` with the means and spreads of every metric the
/// seeds decide, and its [`timing_path`] with the same keys and the measured columns' means
/// and spreads.
pub(super) fn write_summary_csv(
    kind: &'static ControllerKind,
    plant: &[String],
    path: &Path,
    groups: &[Group],
) -> anyhow::Result<()> {
    let stats = stat_columns();
    // The measured stat columns close the list (MEASURED_COLUMNS less `threads`).
    let split = stats.len() - (MEASURED_COLUMNS.len() - 1);
    let mut keys = vec!["scenario".to_string(), "controller".to_string()];
    keys.extend(plant.iter().cloned());
    keys.extend(Axis::all(kind).iter().map(|a| a.name().to_string()));
    keys.push("seeds".into());
    let write = |target: &Path, columns: std::ops::Range<usize>| {
        write_atomic_with(target, |w| {
            let mut csv = csv::Writer::from_writer(w);
            let mut header = keys.clone();
            for s in &stats[columns.clone()] {
                header.push(format!("{s}_mean"));
                header.push(format!("{s}_std"));
            }
            csv.write_record(&header)?;
            for g in groups {
                let mut row = vec![g.scenario.clone(), g.controller.clone()];
                row.extend(g.variant.iter().map(|(_, c)| c.clone()));
                row.extend(g.settings.iter().map(|(_, v)| v.cell()));
                row.push(g.seeds.to_string());
                for (m, s) in g.mean[columns.clone()].iter().zip(&g.std[columns.clone()]) {
                    row.push(opt_num(*m));
                    row.push(opt_num(*s));
                }
                csv.write_record(&row)?;
            }
            csv.flush()
        })
    };
    write(path, 0..split)?;
    write(&timing_path(path), split..stats.len())?;
    Ok(())
}

/// The answer to "which lambda and N vibrate least at the limit without slowing the arrival":
/// among the MPPI settings of a scenario whose mean `settling_final_s` is within
/// `settling_tolerance` (a factor) of the reference setting's, the one of least mean
/// `vibration_rad`.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastVibration {
    /// The chosen setting.
    pub best: Group,
    /// The reference setting (the paper's choice), if it is in the grid.
    pub reference: Option<Group>,
    /// The PD baseline on the same scenario.
    pub pd: Option<Group>,
    /// The settling time the best had to stay under, s.
    pub settling_bound_s: f64,
}

/// Picks the setting of least vibration that keeps the settling time; `reference` is the
/// setting to keep it with (e.g. the paper's lambda = 1, N = 200), as (axis, value) pairs.
/// None if no MPPI setting of the scenario settles.
pub fn least_vibration(
    groups: &[Group],
    scenario: &str,
    reference: &[(&str, f64)],
    settling_tolerance: f64,
) -> Option<LeastVibration> {
    let mppi: Vec<&Group> = groups
        .iter()
        .filter(|g| g.scenario == scenario && g.controller == "mppi" && g.degraded == 0)
        .collect();
    let reference_group = mppi
        .iter()
        .find(|g| {
            reference.iter().all(|(name, v)| {
                Axis::named(&crate::control::mppi::KIND, name)
                    .is_some_and(|a| g.position(a) == Some(*v))
            })
        })
        .map(|g| (*g).clone());
    let fastest = mppi
        .iter()
        .filter_map(|g| g.mean_of("settling_final_s"))
        .fold(f64::INFINITY, f64::min);
    let base = reference_group
        .as_ref()
        .and_then(|g| g.mean_of("settling_final_s"))
        .unwrap_or(fastest);
    let bound = base * settling_tolerance;
    let best = mppi
        .iter()
        .filter(|g| g.mean_of("settling_final_s").is_some_and(|s| s <= bound))
        .filter(|g| g.mean_of("vibration_rad").is_some())
        .min_by(|a, b| {
            let v = |g: &Group| g.mean_of("vibration_rad").unwrap_or(f64::INFINITY);
            v(a).total_cmp(&v(b))
        })?;
    Some(LeastVibration {
        best: (*best).clone(),
        reference: reference_group,
        pd: groups
            .iter()
            .find(|g| g.scenario == scenario && g.controller == "pd")
            .cloned(),
        settling_bound_s: bound,
    })
}

/// What a sweep prints when it ends: per scenario and plotted metric, the swept controller's
/// best setting (least mean over the seeds) and every baseline's value beside it.
pub fn best_settings_text(sweep: &Sweep, groups: &[Group]) -> String {
    let mut s = String::new();
    for sc in &sweep.scenarios {
        let name = &sc.scenario.name;
        s.push_str(&format!("{name}:\n"));
        for metric in &sweep.plot_metrics {
            let (label, scale) = metric_label(metric);
            let value = |g: &Group| g.mean_of(metric);
            // The figures' rule: three significant digits, 0 below display precision.
            let show = |v: f64| fmt_value(Some(v * scale));
            let candidates = || {
                groups
                    .iter()
                    .filter(|g| g.scenario == *name && g.controller == sweep.target)
            };
            // A setting with a degraded run measured its fallback, not itself.
            let left_out = candidates().filter(|g| g.degraded > 0).count();
            let best = candidates()
                .filter(|g| g.degraded == 0)
                .filter_map(|g| value(g).map(|v| (g, v)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((g, v)) = best else {
                s.push_str(&format!(
                    "  {label}: no {} setting has a value\n",
                    sweep.target
                ));
                continue;
            };
            let mut settings: Vec<String> = g
                .variant
                .iter()
                .map(|(k, c)| format!("{k} = {c}"))
                .collect();
            settings.extend(
                g.settings
                    .iter()
                    .filter(|(a, _)| sweep.axes.iter().any(|(b, _)| b == a))
                    .map(|(a, v)| format!("{} = {}", a.name(), v.cell())),
            );
            let mut line = format!("  {label}: best {} ({})", show(v), settings.join(", "));
            if left_out > 0 {
                line.push_str(&format!(" [{left_out} degraded setting(s) left out]"));
            }
            for b in groups.iter().filter(|b| {
                b.scenario == *name && b.controller != sweep.target && b.variant == g.variant
            }) {
                let mark = if b.degraded > 0 { " (degraded)" } else { "" };
                match value(b) {
                    Some(v) => line.push_str(&format!("; {} {}{mark}", b.controller, show(v))),
                    None => line.push_str(&format!("; {} -{mark}", b.controller)),
                }
            }
            s.push_str(&line);
            s.push('\n');
        }
    }
    s
}
