//! The sweep file and the command line's overrides and their checks: a checked [`Sweep`]
//! ([`super::grid`] expands it into its points).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::control::kind::ControllerKind;
use crate::settings::Value;
use crate::sim::reference::{Reference, ReferenceSpec};
use crate::sim::scenario::{Scenario, ScenarioError};

use super::axes::{Axis, VariantAxis, axes_by_controller, checked_axes, set_axes};
use super::rows::stat_columns;
use super::{DEFAULT_PLOT_METRICS, SHORT_LEAD_S};

/// The controller a sweep's axes apply to when neither the file nor the command line names one.
pub const DEFAULT_TARGET: &str = "mppi";
/// The most grid points a sweep may hold (its rows and points are built in memory).
pub const MAX_GRID_POINTS: usize = 1_000_000;
/// Above this many runs, or [`LONG_SWEEP_S`] of estimated work, a sweep runs only when asked
/// (`--yes`, [`crate::study::sweep::RunOptions::yes`]).
pub const LARGE_GRID_POINTS: usize = 10_000;
/// The estimated wall time above which a sweep runs only when asked, s.
pub const LONG_SWEEP_S: f64 = 3600.0;

/// The `[plot]` table.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlotFile {
    /// The metrics to plot; absent: [`DEFAULT_PLOT_METRICS`]; `[]`: no figures (a sweep whose
    /// answer is a table).
    pub(super) metrics: Option<Vec<String>>,
    pub(super) axes: Option<Vec<String>>,
}

/// A sweep file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SweepFile {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) scenarios: Vec<String>,
    pub(super) seeds: Option<Vec<u64>>,
    #[serde(default)]
    pub(super) shorten: bool,
    /// `controller.setting = [values]` for one controller name, `plant.<path> = [values]`.
    #[serde(default)]
    pub(super) axes: toml::Table,
    #[serde(default)]
    pub(super) plot: PlotFile,
    /// Which of the scenarios' controllers run (by name; default: all of them).
    #[serde(default)]
    pub(super) controllers: Option<Vec<String>>,
}

/// What the command line adds to (or puts in place of) a sweep file: each given field replaces
/// the file's.
#[derive(Debug, Clone, Default)]
pub struct SweepOverrides {
    /// The sweep's name (results go to `results/sweep/<name>/`).
    pub name: Option<String>,
    /// Scenario names or paths.
    pub scenarios: Option<Vec<String>>,
    /// The controller the axes below apply to (by name; default: the file's, else "mppi").
    pub controller: Option<String>,
    /// Seeds.
    pub seeds: Option<Vec<u64>>,
    /// Move the event to [`SHORT_LEAD_S`].
    pub shorten: Option<bool>,
    /// Metrics to plot.
    pub plot_metrics: Option<Vec<String>>,
    /// Axes by path, as the file's `[axes]` table writes them (`mppi.control_weight`,
    /// `plant.sensor.delay_ticks`, `scenario.mapping`), each a TOML array of values; each
    /// replaces the file's list for that axis.
    pub set: Vec<(String, toml::Value)>,
}

impl SweepOverrides {
    /// The overrides as the command line writes them (`--scenario step`, `--seeds 1,2`,
    /// `--set mppi.temperature=[0.1, 1.0]`), in a fixed order; empty for none.
    pub fn flags(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(n) = &self.name {
            out.push(format!("--name {n}"));
        }
        if let Some(s) = &self.scenarios {
            out.push(format!("--scenario {}", s.join(",")));
        }
        if let Some(c) = &self.controller {
            out.push(format!("--controller {c}"));
        }
        if let Some(s) = &self.seeds {
            let s: Vec<String> = s.iter().map(u64::to_string).collect();
            out.push(format!("--seeds {}", s.join(",")));
        }
        if self.shorten == Some(true) {
            out.push("--shorten".into());
        }
        if let Some(m) = &self.plot_metrics {
            out.push(format!("--metrics {}", m.join(",")));
        }
        for (path, values) in &self.set {
            out.push(format!("--set {path}={values}"));
        }
        out
    }
}

/// Errors of a sweep: its file, its grid, resuming or merging result files.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file cannot be read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, a wrong type.
    #[error("sweep {source_name}: {message}")]
    Parse {
        /// The sweep file (or "command line").
        source_name: String,
        /// toml's message, naming the key.
        message: String,
    },
    /// A value is out of range, a scenario is unknown, the grid is empty.
    #[error("sweep {source_name}: {message}")]
    Invalid {
        /// The sweep file (or "command line").
        source_name: String,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A base scenario is bad.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An existing result file does not belong to this grid.
    #[error("{}: {message}", path.display())]
    Mismatch {
        /// The result file.
        path: PathBuf,
        /// What does not match.
        message: String,
    },
    /// A CSV cannot be parsed.
    #[error("{}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// csv's message.
        message: String,
    },
}

/// One scenario of a sweep: a base scenario, shortened if asked, with one combination of the
/// plant axes' values applied to its `[plant]` table.
#[derive(Debug, Clone)]
pub struct SweepScenario {
    /// The file it came from.
    pub path: PathBuf,
    /// The scenario as run (event moved and duration cut when shortened, plant axes set).
    pub scenario: Scenario,
    /// Its reference.
    pub reference: Reference,
    /// The plant axes' values it runs with, as CSV cells ([`Sweep::variant_axes`] order).
    pub variant_cells: Vec<String>,
}

/// A checked sweep: its scenarios and axes, ready to expand into a grid.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Name (the results folder).
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Where it was read from ("command line" without a file).
    pub source_name: String,
    /// The scenarios: every base scenario times every combination of the plant axes (the
    /// first plant axis slowest), in file order.
    pub scenarios: Vec<SweepScenario>,
    /// The scenario axes (`[axes.plant]`, `[axes.scenario]`), in path order; empty for a
    /// sweep of the scenarios as written.
    pub variant_axes: Vec<VariantAxis>,
    /// The axes that were given, in the kind's order, with their values; the others keep
    /// each scenario's value.
    pub axes: Vec<(Axis, Vec<Value>)>,
    /// The controller (by name) the axes apply to, in every scenario of the sweep; the
    /// scenarios' other controllers run beside it as baselines.
    pub target: String,
    /// Its kind, whose sweepable settings are the axes and the settings columns.
    pub kind: &'static ControllerKind,
    /// Seeds of the seeded controllers' runs; `None`: each scenario's own.
    pub seeds: Option<Vec<u64>>,
    /// Whether the events were moved to [`SHORT_LEAD_S`].
    pub shorten: bool,
    /// Metrics to plot.
    pub plot_metrics: Vec<String>,
    /// Heatmap (columns, rows) axes, if the file names them.
    pub plot_axes: Option<(Axis, Axis)>,
    /// The command line's changes to the file, as flags ([`SweepOverrides::flags`]), for the
    /// provenance record.
    pub overrides: Vec<String>,
}

/// Moves a reference's event to `SHORT_LEAD_S` and cuts the lead from the duration.
pub fn shorten(scenario: &mut Scenario, reference: &Reference) -> Result<Reference, ScenarioError> {
    let shift = reference.event_time() - SHORT_LEAD_S;
    if shift <= 0.0 {
        return Ok(reference.clone());
    }
    let spec = match reference.spec().clone() {
        ReferenceSpec::Step {
            start,
            target,
            time_s,
        } => ReferenceSpec::Step {
            start,
            target,
            time_s: time_s - shift,
        },
        ReferenceSpec::Spline {
            knots_s,
            pitch,
            roll,
        } => ReferenceSpec::Spline {
            knots_s: knots_s.iter().map(|t| t - shift).collect(),
            pitch,
            roll,
        },
        ReferenceSpec::Sine {
            offset,
            amplitude,
            frequency_hz,
            start_s,
        } => ReferenceSpec::Sine {
            offset,
            amplitude,
            frequency_hz,
            start_s: start_s - shift,
        },
    };
    scenario.duration_s -= shift;
    scenario.reference = spec.clone();
    Reference::new(spec).map_err(|e| ScenarioError::Invalid {
        path: PathBuf::from(&scenario.name),
        message: e.to_string(),
    })
}

/// Where a scenario entry points: a path if it ends in `.toml` or has a `/`, else
/// `<scenarios_dir>/<name>.toml`.
pub(super) fn scenario_path(entry: &str, scenarios_dir: &Path) -> PathBuf {
    if entry.ends_with(".toml") || entry.contains('/') {
        PathBuf::from(entry)
    } else {
        scenarios_dir.join(format!("{entry}.toml"))
    }
}

/// The sweep file's text read (empty text: a sweep from the command line alone).
fn read_sweep_file(text: &str, source_name: &str) -> Result<SweepFile, SweepError> {
    if text.trim().is_empty() {
        return Ok(SweepFile {
            name: "quick".into(),
            description: "from the command line".into(),
            scenarios: Vec::new(),
            seeds: None,
            shorten: false,
            axes: toml::Table::new(),
            plot: PlotFile::default(),
            controllers: None,
        });
    }
    toml::from_str(text).map_err(|e| SweepError::Parse {
        source_name: source_name.to_string(),
        message: e.to_string().trim_end().to_string(),
    })
}

/// A sweep's name names its results folder: non-empty letters, digits, '_' or '-'.
fn check_name(name: &str) -> Result<(), String> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(format!(
            "name '{name}' must be non-empty letters, digits, '_' or '-' (it names the results folder)"
        ));
    }
    Ok(())
}

/// Every combination of the plant axes' values, the first slowest (one empty combination
/// without plant axes).
fn plant_combinations(variant_axes: &[VariantAxis]) -> Vec<Vec<&toml::Value>> {
    let mut plant_combos: Vec<Vec<&toml::Value>> = vec![Vec::new()];
    for a in variant_axes {
        plant_combos = plant_combos
            .into_iter()
            .flat_map(|c| {
                a.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push(v);
                    c
                })
            })
            .collect();
    }
    plant_combos
}

/// The swept controller: the command line's, the file's (they must agree), or
/// [`DEFAULT_TARGET`].
fn target_of(overrides: &SweepOverrides, file_target: Option<String>) -> Result<String, String> {
    Ok(match (&overrides.controller, file_target) {
        (Some(cli), Some(f)) if *cli != f => {
            return Err(format!(
                "--controller names '{cli}' but the file's axes are for '{f}' ([axes.{f}]); \
                 a sweep varies one controller's settings"
            ));
        }
        (Some(cli), _) => cli.clone(),
        (None, Some(f)) => f,
        (None, None) => DEFAULT_TARGET.to_string(),
    })
}

/// Given seeds are at least one, none twice.
fn check_seeds(seeds: Option<&[u64]>) -> Result<(), String> {
    if let Some(s) = seeds {
        if s.is_empty() {
            return Err(
                "seeds is empty: give at least one, or leave it out for each scenario's own".into(),
            );
        }
        let unique: HashSet<_> = s.iter().collect();
        if unique.len() != s.len() {
            return Err("seeds: a seed is listed twice".into());
        }
    }
    Ok(())
}

/// How the sweep's base scenarios are read: the swept controller, which controllers run,
/// whether the runs are shortened, the plant axes each scenario is varied over.
struct BaseScenarios<'a> {
    target: &'a str,
    keep: Option<&'a [String]>,
    shorten: bool,
    variant_axes: &'a [VariantAxis],
    scenarios_dir: &'a Path,
}

impl BaseScenarios<'_> {
    /// Every entry's scenario, once per combination of the plant axes' values, and the swept
    /// controller's kind (the same in every scenario).
    fn load(
        &self,
        entries: &[String],
        invalid: &dyn Fn(String) -> SweepError,
    ) -> Result<(Vec<SweepScenario>, &'static ControllerKind), SweepError> {
        if entries.is_empty() {
            return Err(invalid(
                "scenarios is empty: name at least one base scenario".into(),
            ));
        }
        let plant_combos = plant_combinations(self.variant_axes);
        let mut scenarios = Vec::new();
        let mut names = HashSet::new();
        let mut kind: Option<&'static ControllerKind> = None;
        for entry in entries {
            let (scenario, reference, path) = self.base(entry, &mut names, invalid)?;
            let c_kind = self.swept_kind(&scenario).map_err(invalid)?;
            match kind {
                None => kind = Some(c_kind),
                Some(k) if !std::ptr::eq(k, c_kind) => {
                    let target = self.target;
                    return Err(invalid(format!(
                        "controller '{target}' is of kind '{}' in scenario '{}' but '{}' in \
                         another; a sweep's axes are one kind's settings",
                        c_kind.kind, scenario.name, k.kind
                    )));
                }
                Some(_) => {}
            }
            for combo in &plant_combos {
                let mut variant = scenario.clone();
                for (a, v) in self.variant_axes.iter().zip(combo) {
                    variant.set(&a.path, (*v).clone()).map_err(|e| {
                        invalid(format!(
                            "axes.{} = {v}: scenario '{}': {e}",
                            a.path, scenario.name
                        ))
                    })?;
                }
                scenarios.push(SweepScenario {
                    path: path.clone(),
                    scenario: variant,
                    reference: reference.clone(),
                    variant_cells: combo.iter().map(|v| VariantAxis::cell(v)).collect(),
                });
            }
        }
        // The swept controller's kind: its settings are the axes and the settings columns.
        let kind =
            kind.expect("every scenario has the swept controller, and there is one at least");
        Ok((scenarios, kind))
    }

    /// One entry's scenario (its name not among `names`, then added), shortened if asked, with the chosen controllers, checked for a
    /// sweep (no enforced deadline).
    fn base(
        &self,
        entry: &str,
        names: &mut HashSet<String>,
        invalid: &dyn Fn(String) -> SweepError,
    ) -> Result<(Scenario, Reference, PathBuf), SweepError> {
        let target = self.target;
        // A path, `<scenarios>/<name>.toml`, or (outside a checkout) the bundled copy.
        let (mut scenario, reference, path) = match crate::sim::bundled::load_scenario(
            Path::new(entry),
            self.scenarios_dir,
        ) {
            Err(ScenarioError::Io { source, .. })
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                return Err(invalid(format!(
                    "unknown scenario '{entry}': no file {} and no bundled scenario of that name",
                    scenario_path(entry, self.scenarios_dir).display()
                )));
            }
            found => found?,
        };
        if !names.insert(scenario.name.clone()) {
            return Err(invalid(format!(
                "scenario '{}' is listed twice",
                scenario.name
            )));
        }
        let reference = if self.shorten {
            shorten(&mut scenario, &reference)?
        } else {
            reference
        };
        let has_target = scenario.controllers.iter().any(|c| c.name == target);
        if let Some(keep) = self.keep {
            // (A scenario without the swept controller is refused below, naming it.)
            if has_target && !keep.iter().any(|k| k == target) {
                return Err(invalid(format!(
                    "controllers = {keep:?} leaves out '{target}', the controller the axes vary"
                )));
            }
            if let Some(missing) = keep
                .iter()
                .find(|k| !scenario.controllers.iter().any(|c| &c.name == *k))
            {
                return Err(invalid(format!(
                    "controllers: scenario '{}' has no controller named '{missing}' (its \
                     controllers: {})",
                    scenario.name,
                    scenario.controller_names()
                )));
            }
            scenario.controllers.retain(|c| keep.contains(&c.name));
        }
        if scenario.enforce_deadline {
            return Err(invalid(format!(
                "scenario '{}' sets enforce_deadline = true, but a sweep never enforces the \
                 wall-clock deadline (its rows must not depend on the machine's load); \
                 remove the key or run the scenario with `run`",
                scenario.name
            )));
        }
        Ok((scenario, reference, path))
    }

    /// The kind of the scenario's swept controller, which it must have.
    fn swept_kind(&self, scenario: &Scenario) -> Result<&'static ControllerKind, String> {
        let target = self.target;
        match scenario.controllers.iter().find(|c| c.name == target) {
            Some(c) => Ok(c.kind),
            None => Err(format!(
                "axes.{target}: scenario '{}' has no controller named '{target}' (its \
                 controllers: {}); a sweep varies one controller of every scenario, named by \
                 [axes.NAME] or --controller (default {DEFAULT_TARGET})",
                scenario.name,
                scenario.controller_names()
            )),
        }
    }
}

/// The plot metrics and the heatmap's two axes, if named.
type PlotSettings = (Vec<String>, Option<(Axis, Axis)>);

/// The plot settings: the metrics (the command line's, the file's, or
/// [`DEFAULT_PLOT_METRICS`]), all known, and the heatmap's two axes if the file names them.
fn plot_settings(
    overrides: &SweepOverrides,
    plot: PlotFile,
    kind: &'static ControllerKind,
) -> Result<PlotSettings, String> {
    let plot_metrics = overrides
        .plot_metrics
        .clone()
        .or(plot.metrics)
        .unwrap_or_else(|| DEFAULT_PLOT_METRICS.iter().map(|s| s.to_string()).collect());
    let stats = stat_columns();
    for m in &plot_metrics {
        if !stats.contains(&m.as_str()) {
            return Err(format!(
                "plot.metrics: unknown metric '{m}' (one of: {})",
                stats.join(", ")
            ));
        }
    }
    let plot_axes = match plot.axes {
        None => None,
        Some(list) => {
            let parsed: Vec<Axis> = list
                .iter()
                .map(|n| {
                    Axis::named(kind, n).ok_or_else(|| format!("plot.axes: unknown axis '{n}'"))
                })
                .collect::<Result<_, _>>()?;
            if parsed.len() != 2 || parsed[0] == parsed[1] {
                return Err("plot.axes must name two different axes (columns, rows)".into());
            }
            Some((parsed[0], parsed[1]))
        }
    };
    Ok((plot_metrics, plot_axes))
}

impl Sweep {
    /// Reads a sweep file (or none: everything from `overrides`, which must then name the
    /// scenarios), applies the overrides, and
    /// checks everything a run needs: every scenario exists and loads, every axis is a
    /// non-empty list of valid values, every grid point's settings pass their
    /// kind's rules ([`crate::control::kind::ControllerConfig::with`]), the plot metrics and axes exist.
    ///
    /// # Errors
    /// [`SweepError`] naming the file and the key.
    pub fn load(
        file: Option<&Path>,
        overrides: &SweepOverrides,
        scenarios_dir: &Path,
    ) -> Result<Sweep, SweepError> {
        let bundled = file
            .filter(|p| !p.is_file() && crate::sim::bundled::is_name(p))
            .and_then(|p| {
                let local = scenarios_dir.join("sweeps").join(p).with_extension("toml");
                if local.is_file() {
                    return std::fs::read_to_string(&local)
                        .ok()
                        .map(|t| (t, local.display().to_string()));
                }
                crate::sim::bundled::sweep(&p.display().to_string()).map(|t| {
                    (
                        t.to_string(),
                        format!("scenarios/sweeps/{}.toml (bundled)", p.display()),
                    )
                })
            });
        let (text, source_name) = match (bundled, file) {
            (Some(found), _) => found,
            (None, Some(path)) => (
                std::fs::read_to_string(path).map_err(|source| SweepError::Io {
                    path: path.to_path_buf(),
                    source,
                })?,
                path.display().to_string(),
            ),
            (None, None) if overrides.scenarios.is_none() => {
                return Err(SweepError::Invalid {
                    source_name: "command line".to_string(),
                    message: "give a sweep file or --scenario".to_string(),
                });
            }
            (None, None) => (String::new(), "command line".to_string()),
        };
        Self::parse(&text, &source_name, overrides, scenarios_dir)
    }

    /// As [`Sweep::load`] from text; `source_name` is for messages. Empty text with overrides
    /// that name the scenarios is a sweep from the command line alone.
    ///
    /// # Errors
    /// As [`Sweep::load`].
    pub fn parse(
        text: &str,
        source_name: &str,
        overrides: &SweepOverrides,
        scenarios_dir: &Path,
    ) -> Result<Sweep, SweepError> {
        let invalid = |message: String| SweepError::Invalid {
            source_name: source_name.to_string(),
            message,
        };
        let mut file = read_sweep_file(text, source_name)?;
        let name = overrides.name.clone().unwrap_or(file.name);
        check_name(&name).map_err(invalid)?;
        let shorten_runs = overrides.shorten.unwrap_or(file.shorten);
        let cli_axes = set_axes(&mut file.axes, &overrides.set).map_err(invalid)?;

        let (file_target, file_axes_table, variant_axes) =
            axes_by_controller(file.axes).map_err(invalid)?;
        let target = target_of(overrides, file_target).map_err(invalid)?;
        let seeds = overrides.seeds.clone().or(file.seeds);
        check_seeds(seeds.as_deref()).map_err(invalid)?;

        let entries = overrides.scenarios.clone().unwrap_or(file.scenarios);
        let base = BaseScenarios {
            target: &target,
            keep: file.controllers.as_deref(),
            shorten: shorten_runs,
            variant_axes: &variant_axes,
            scenarios_dir,
        };
        let (scenarios, kind) = base.load(&entries, &invalid)?;
        let axes = checked_axes(kind, &target, file_axes_table, &cli_axes).map_err(invalid)?;
        let (plot_metrics, plot_axes) =
            plot_settings(overrides, file.plot, kind).map_err(invalid)?;

        let sweep = Sweep {
            name,
            description: file.description,
            source_name: source_name.to_string(),
            scenarios,
            variant_axes,
            axes,
            target,
            kind,
            seeds,
            shorten: shorten_runs,
            plot_metrics,
            plot_axes,
            overrides: overrides.flags(),
        };
        sweep.check_size().map_err(invalid)?;
        sweep.try_points().map_err(invalid)?;
        Ok(sweep)
    }

    /// The grid's size before it is built (a million points already take gigabytes): at most
    /// [`MAX_GRID_POINTS`].
    fn check_size(&self) -> Result<(), String> {
        let combos: usize = self
            .axes
            .iter()
            .map(|(_, v)| v.len())
            .try_fold(1usize, |n, k| n.checked_mul(k))
            .unwrap_or(usize::MAX);
        let seeds = self.seeds.as_ref().map_or(1, Vec::len);
        let upper = combos
            .saturating_mul(seeds)
            .saturating_mul(self.scenarios.len());
        if upper > MAX_GRID_POINTS {
            return Err(format!(
                "this grid is {upper} runs (axes x seeds x scenarios), more than the \
                 {MAX_GRID_POINTS} a sweep may hold: split it into several sweeps or shards"
            ));
        }
        Ok(())
    }
}
