//! Parameter sweeps: the MPPI settings (lambda, N, T, nu, R, ...) over a grid, against the PD
//! baseline, on one or more scenarios, in parallel on one machine or sharded over many.
//!
//! A sweep file (`scenarios/sweeps/*.toml`) names base scenarios and the axes:
//!
//! ```toml
//! name = "limit_below"
//! description = "lambda x N at the limit below the target (Fig. 5c-d)"
//! scenarios = ["step_limit_below"]   # names under scenarios/, or paths to .toml files
//! seeds = [1, 2, 3]                  # optional: each scenario's own seed by default
//! shorten = true                     # optional: event at 0.5 s instead of 8 s (see below)
//!
//! [axes]                             # MppiSettings field names; each a non-empty list
//! temperature = [0.1, 0.3, 1.0]      # lambda
//! rollouts = [50, 200, 1000]         # N
//! horizon = [3]                      # T
//! sampling = ["antithetic", "independent"]  # the perturbation scheme (names, not numbers)
//!
//! [plot]                             # optional
//! metrics = ["vibration_rad", "settling_final_s"]
//! axes = ["temperature", "rollouts"] # heatmap columns, rows (default: the first two swept)
//! ```
//!
//! The numeric axes are `temperature`, `rollouts`, `horizon`, `exploration_variance`,
//! `control_weight` (both actuators), `tracking_weight`, `limit_penalty`, `kp` and `kd`; the
//! one categorical axis is `sampling` ([`Sampling`]: `"antithetic"` pairs or `"independent"`
//! draws), which compares the two perturbation schemes. Internally every axis value is an
//! f64 and a categorical one is the index of its name in [`Axis::value_names`] (0 antithetic,
//! 1 independent), but the names are what a sweep file and `--sampling` take and what the CSV
//! cells, the plot labels and the messages show; [`Axis::parse_value`] and
//! [`Axis::value_label`] convert. `sampling` is last in [`Axis::ALL`], so it varies fastest
//! and the two schemes of a setting sit in adjacent rows.
//!
//! The grid is, per scenario in file order, the PD baseline once (PD has no random draw) and
//! then every combination of the axes (in [`Axis::ALL`] order, the last fastest) times every
//! seed. A grid point's run is fully determined by (scenario, settings, seed): MPPI's deadline
//! is disabled (`deadline_s = inf`), so a loaded machine computes the same rollouts as an idle
//! one, and only the measured compute-time columns ([`MEASURED_COLUMNS`]) differ between runs.
//!
//! Each run is one CSV row ([`columns`]): the grid's hash and size, the point's index, every
//! setting, every metric of [`crate::sim::metrics`] (overall and per joint) and four sweep metrics
//! computed here from the trace ([`SweepMetrics`]), among them the vibration at a limit.
//! Rows are written in grid order, the whole file atomically as runs finish (at most once a
//! second, and at the end), so an interrupted sweep keeps what it finished and a restart
//! skips it. `--shard K/M` runs the points whose index is K-1 modulo M; [`merge`] joins the
//! shards' files into the single-run file.
//!
//! [`plot_figures`] draws, per plot metric, heatmaps over two swept axes (the file's
//! `plot.axes`, or the first two swept in [`Axis::ALL`] order) with one panel per scenario and
//! combination of the other swept axes (titled e.g. "sampling = independent"), or lines over
//! the one swept axis. A categorical axis has no scale to draw a line over: when `sampling`
//! is the only swept axis the plot is a one-row heatmap, a cell per scheme.

use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde::Deserialize;

use crate::control::JointLimits;
use crate::control::mppi::{MppiSettings, Sampling};
use crate::mapping::Mapping;
use crate::math::stats::rms;
use crate::plant::Plant;
use crate::plant::kinematics::AnkleGeometry;
use crate::report::output::write_atomic_with;
use crate::report::plot::{Figure, LegendPosition, LineStyle, Marker, Panel, RefLine, Series};
use crate::sim::episode::{Pacing, run_episode};
use crate::sim::experiment::{self, DEFAULT_WEIGHTS};
use crate::sim::metrics::{JointMetrics, MIN_SETTLING_BAND_RAD, RunMetrics, SETTLING_BAND};
use crate::sim::metrics::{STEADY_WINDOW_S, evaluate};
use crate::sim::reference::{Reference, ReferenceSpec};
use crate::sim::scenario::{ControllerKind, Scenario, ScenarioError};
use crate::sim::trace::Trace;

/// With `shorten = true` the event (step, spline start, sine start) moves to this time, s.
/// The scenarios hold still for 8 s before it; 0.5 s is enough for the plant to rest (it
/// starts at rest at qpos0), and the run keeps the same time after the event.
pub const SHORT_LEAD_S: f64 = 0.5;
/// Width of the centred moving average that [`SweepMetrics::vibration_rad`] subtracts, s:
/// the limit vibration of MPPI has a period near 10 ms, a settling drift lasts 50 ms or more.
pub const VIBRATION_WINDOW_S: f64 = 0.025;
/// The plot metrics when a sweep file names none.
pub const DEFAULT_PLOT_METRICS: [&str; 4] = [
    "vibration_rad",
    "settling_final_s",
    "max_violation_rad",
    "compute_ms_mean",
];

// ---------------------------------------------------------------------------------------------
// Axes
// ---------------------------------------------------------------------------------------------

/// An MPPI setting a sweep can vary, named as the field of [`MppiSettings`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Axis {
    /// Temperature lambda (Eq. 4).
    Temperature,
    /// Rollouts N.
    Rollouts,
    /// Horizon T, steps.
    Horizon,
    /// Exploration variance nu, (rad/s)^2.
    ExplorationVariance,
    /// Control weight R, the same on both actuators.
    ControlWeight,
    /// Tracking weight of Eq. (6).
    TrackingWeight,
    /// Limit penalty P of Eq. (6).
    LimitPenalty,
    /// Actuator PD stiffness.
    Kp,
    /// Actuator PD damping.
    Kd,
    /// How the perturbations are drawn ([`Sampling`]): categorical, the value is the index of
    /// the scheme's name in [`Axis::value_names`].
    Sampling,
}

/// The perturbation schemes in the order of their index on [`Axis::Sampling`].
const SAMPLING_SCHEMES: [Sampling; 2] = [Sampling::Antithetic, Sampling::Independent];

/// The name of a scheme, as in scenario files (serde's snake case).
const fn sampling_name(s: Sampling) -> &'static str {
    match s {
        Sampling::Antithetic => "antithetic",
        Sampling::Independent => "independent",
    }
}

/// The names of [`SAMPLING_SCHEMES`], index by index.
const SAMPLING_NAMES: [&str; 2] = [
    sampling_name(SAMPLING_SCHEMES[0]),
    sampling_name(SAMPLING_SCHEMES[1]),
];

impl Axis {
    /// Every axis, in grid order (the first varies slowest).
    pub const ALL: [Axis; 10] = [
        Axis::Temperature,
        Axis::Rollouts,
        Axis::Horizon,
        Axis::ExplorationVariance,
        Axis::ControlWeight,
        Axis::TrackingWeight,
        Axis::LimitPenalty,
        Axis::Kp,
        Axis::Kd,
        Axis::Sampling,
    ];

    /// The field name in [`MppiSettings`] (and the CSV column).
    pub fn name(self) -> &'static str {
        match self {
            Axis::Temperature => "temperature",
            Axis::Rollouts => "rollouts",
            Axis::Horizon => "horizon",
            Axis::ExplorationVariance => "exploration_variance",
            Axis::ControlWeight => "control_weight",
            Axis::TrackingWeight => "tracking_weight",
            Axis::LimitPenalty => "limit_penalty",
            Axis::Kp => "kp",
            Axis::Kd => "kd",
            Axis::Sampling => "sampling",
        }
    }

    /// The paper's symbol, for plot labels.
    pub fn symbol(self) -> &'static str {
        match self {
            Axis::Temperature => "lambda",
            Axis::Rollouts => "N",
            Axis::Horizon => "T",
            Axis::ExplorationVariance => "nu",
            Axis::ControlWeight => "R",
            Axis::TrackingWeight => "w_track",
            Axis::LimitPenalty => "P",
            Axis::Kp => "actuator kp",
            Axis::Kd => "actuator kd",
            Axis::Sampling => "sampling",
        }
    }

    /// The axis of a field name.
    pub fn from_name(name: &str) -> Option<Axis> {
        Axis::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Whether the setting is a count (N, T): whole numbers >= 1.
    pub fn is_count(self) -> bool {
        matches!(self, Axis::Rollouts | Axis::Horizon)
    }

    /// The names of a categorical axis's values, value `i` being `names[i]`; None for a
    /// numeric axis.
    pub fn value_names(self) -> Option<&'static [&'static str]> {
        match self {
            Axis::Sampling => Some(&SAMPLING_NAMES),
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
    fn label(self) -> String {
        if self.symbol() == self.name() {
            self.name().to_string()
        } else {
            format!("{} ({})", self.symbol(), self.name())
        }
    }

    fn apply(self, s: &mut MppiSettings, v: f64) {
        match self {
            Axis::Temperature => s.temperature = v,
            Axis::Rollouts => s.rollouts = v as usize,
            Axis::Horizon => s.horizon = v as usize,
            Axis::ExplorationVariance => s.exploration_variance = v,
            Axis::ControlWeight => s.control_weight = [v, v],
            Axis::TrackingWeight => s.tracking_weight = v,
            Axis::LimitPenalty => s.limit_penalty = v,
            Axis::Kp => s.kp = v,
            Axis::Kd => s.kd = v,
            // Checked by `Sweep::parse`: an index of `SAMPLING_SCHEMES`.
            Axis::Sampling => s.sampling = SAMPLING_SCHEMES[v as usize],
        }
    }

    /// The setting's value as its CSV cell.
    fn cell(self, s: &MppiSettings) -> String {
        match self {
            Axis::Temperature => num(s.temperature),
            Axis::Rollouts => s.rollouts.to_string(),
            Axis::Horizon => s.horizon.to_string(),
            Axis::ExplorationVariance => num(s.exploration_variance),
            Axis::ControlWeight => {
                let [l, r] = s.control_weight;
                if l == r {
                    num(l)
                } else {
                    format!("{};{}", num(l), num(r))
                }
            }
            Axis::TrackingWeight => num(s.tracking_weight),
            Axis::LimitPenalty => num(s.limit_penalty),
            Axis::Kp => num(s.kp),
            Axis::Kd => num(s.kd),
            Axis::Sampling => sampling_name(s.sampling).to_string(),
        }
    }
}

/// A number as a CSV cell: Rust's shortest representation that reads back to the same f64
/// (exponent form far from 1), so equal values give equal bytes.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn opt_num(v: Option<f64>) -> String {
    v.map_or_else(String::new, num)
}

// ---------------------------------------------------------------------------------------------
// The sweep file
// ---------------------------------------------------------------------------------------------

/// The `[axes]` table: each key a field of [`MppiSettings`], each value a list.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxesFile {
    temperature: Option<Vec<f64>>,
    rollouts: Option<Vec<f64>>,
    horizon: Option<Vec<f64>>,
    exploration_variance: Option<Vec<f64>>,
    control_weight: Option<Vec<f64>>,
    tracking_weight: Option<Vec<f64>>,
    limit_penalty: Option<Vec<f64>>,
    kp: Option<Vec<f64>>,
    kd: Option<Vec<f64>>,
    /// Names, turned into indices by [`AxesFile::into_list`].
    sampling: Option<Vec<String>>,
}

impl AxesFile {
    /// The axes given, in [`Axis::ALL`] order, names turned into their indices.
    ///
    /// # Errors
    /// An unknown name, the message naming the key (`axes.sampling`) and the valid names.
    fn into_list(self) -> Result<Vec<(Axis, Vec<f64>)>, String> {
        let sampling = self
            .sampling
            .map(|names| {
                names
                    .iter()
                    .map(|n| Axis::Sampling.parse_value(n))
                    .collect::<Result<Vec<f64>, String>>()
            })
            .transpose()
            .map_err(|e| format!("axes.sampling: {e}"))?;
        let values = [
            self.temperature,
            self.rollouts,
            self.horizon,
            self.exploration_variance,
            self.control_weight,
            self.tracking_weight,
            self.limit_penalty,
            self.kp,
            self.kd,
            sampling,
        ];
        Ok(Axis::ALL
            .into_iter()
            .zip(values)
            .filter_map(|(a, v)| v.map(|v| (a, v)))
            .collect())
    }
}

/// The `[plot]` table.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlotFile {
    #[serde(default)]
    metrics: Vec<String>,
    axes: Option<Vec<String>>,
}

/// A sweep file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    #[serde(default)]
    description: String,
    scenarios: Vec<String>,
    seeds: Option<Vec<u64>>,
    #[serde(default)]
    shorten: bool,
    #[serde(default)]
    axes: AxesFile,
    #[serde(default)]
    plot: PlotFile,
}

/// What the command line adds to (or puts in place of) a sweep file: each given field replaces
/// the file's.
#[derive(Debug, Clone, Default)]
pub struct SweepOverrides {
    /// The sweep's name (results go to `results/sweep/<name>/`).
    pub name: Option<String>,
    /// Scenario names or paths.
    pub scenarios: Option<Vec<String>>,
    /// Axes to set (each replaces the file's list for that axis); a categorical axis's values
    /// are indices of its names ([`Axis::parse_value`] gives them).
    pub axes: Vec<(Axis, Vec<f64>)>,
    /// Seeds.
    pub seeds: Option<Vec<u64>>,
    /// Move the event to [`SHORT_LEAD_S`].
    pub shorten: Option<bool>,
    /// Metrics to plot.
    pub plot_metrics: Option<Vec<String>>,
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

/// One base scenario of a sweep, shortened if asked.
#[derive(Debug, Clone)]
pub struct SweepScenario {
    /// The file it came from.
    pub path: PathBuf,
    /// The scenario as run (event moved and duration cut when shortened).
    pub scenario: Scenario,
    /// Its reference.
    pub reference: Reference,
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
    /// The base scenarios.
    pub scenarios: Vec<SweepScenario>,
    /// The axes that were given, in [`Axis::ALL`] order; the others keep each scenario's value.
    /// A categorical axis's values are indices of [`Axis::value_names`].
    pub axes: Vec<(Axis, Vec<f64>)>,
    /// Seeds of the MPPI runs; `None`: each scenario's own.
    pub seeds: Option<Vec<u64>>,
    /// Whether the events were moved to [`SHORT_LEAD_S`].
    pub shorten: bool,
    /// Metrics to plot.
    pub plot_metrics: Vec<String>,
    /// Heatmap (columns, rows) axes, if the file names them.
    pub plot_axes: Option<(Axis, Axis)>,
}

/// Which controller a grid point runs.
#[derive(Debug, Clone, PartialEq)]
pub enum PointKind {
    /// The PD baseline with the scenario's gains.
    Pd,
    /// MPPI with these settings (the axes applied, the seed set, the deadline off).
    Mppi(Box<MppiSettings>),
}

/// One run of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Position in the grid (rows are sorted by it; shards are taken modulo it).
    pub index: usize,
    /// Which of [`Sweep::scenarios`].
    pub scenario: usize,
    /// What runs.
    pub kind: PointKind,
}

impl Point {
    /// The controller that runs.
    pub fn controller(&self) -> ControllerKind {
        match self.kind {
            PointKind::Pd => ControllerKind::Pd,
            PointKind::Mppi(_) => ControllerKind::Mppi,
        }
    }

    /// The MPPI seed (None for PD).
    pub fn seed(&self) -> Option<u64> {
        match &self.kind {
            PointKind::Pd => None,
            PointKind::Mppi(s) => Some(s.seed),
        }
    }
}

/// Moves a reference's event to `SHORT_LEAD_S` and cuts the lead from the duration.
fn shorten(scenario: &mut Scenario, reference: &Reference) -> Result<Reference, ScenarioError> {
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
fn scenario_path(entry: &str, scenarios_dir: &Path) -> PathBuf {
    if entry.ends_with(".toml") || entry.contains('/') {
        PathBuf::from(entry)
    } else {
        scenarios_dir.join(format!("{entry}.toml"))
    }
}

impl Sweep {
    /// Reads a sweep file (or none: everything from `overrides`), applies the overrides, and
    /// checks everything a run needs: every scenario exists and loads, every axis is a
    /// non-empty list of valid values, every grid point's settings pass
    /// [`MppiSettings::validate`], the plot metrics and axes exist.
    ///
    /// # Errors
    /// [`SweepError`] naming the file and the key.
    pub fn load(
        file: Option<&Path>,
        overrides: &SweepOverrides,
        scenarios_dir: &Path,
    ) -> Result<Sweep, SweepError> {
        let (text, source_name) = match file {
            Some(path) => (
                std::fs::read_to_string(path).map_err(|source| SweepError::Io {
                    path: path.to_path_buf(),
                    source,
                })?,
                path.display().to_string(),
            ),
            None => (String::new(), "command line".to_string()),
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
        let file: SweepFile = if text.trim().is_empty() {
            SweepFile {
                name: "quick".into(),
                description: "from the command line".into(),
                scenarios: Vec::new(),
                seeds: None,
                shorten: false,
                axes: AxesFile::default(),
                plot: PlotFile::default(),
            }
        } else {
            toml::from_str(text).map_err(|e| SweepError::Parse {
                source_name: source_name.to_string(),
                message: e.to_string().trim_end().to_string(),
            })?
        };
        let name = overrides.name.clone().unwrap_or(file.name);
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(invalid(format!(
                "name '{name}' must be non-empty letters, digits, '_' or '-' (it names the results folder)"
            )));
        }
        let shorten_runs = overrides.shorten.unwrap_or(file.shorten);

        let mut axes: BTreeMap<Axis, Vec<f64>> = file
            .axes
            .into_list()
            .map_err(invalid)?
            .into_iter()
            .collect();
        for (a, v) in &overrides.axes {
            axes.insert(*a, v.clone());
        }
        for (axis, values) in &axes {
            let key = format!("axes.{}", axis.name());
            if values.is_empty() {
                return Err(invalid(format!("{key} is empty: give at least one value")));
            }
            for &v in values {
                if let Some(names) = axis.value_names() {
                    if axis.value_name(v).is_none() {
                        return Err(invalid(format!(
                            "{key}: index {v} names no value (one of: {})",
                            names.join(", ")
                        )));
                    }
                    continue;
                }
                if !v.is_finite() {
                    return Err(invalid(format!("{key}: {v} is not a finite number")));
                }
                if axis.is_count() && !(v >= 1.0 && v.fract() == 0.0) {
                    return Err(invalid(format!(
                        "{key}: {v} is not a whole number >= 1 ({} counts {})",
                        axis.symbol(),
                        if *axis == Axis::Rollouts {
                            "rollouts"
                        } else {
                            "steps"
                        }
                    )));
                }
            }
            let mut seen = HashSet::new();
            for &v in values {
                if !seen.insert(v.to_bits()) {
                    let v = axis.value_label(v);
                    return Err(invalid(format!("{key}: {v} is listed twice")));
                }
            }
        }
        let axes: Vec<(Axis, Vec<f64>)> = axes.into_iter().collect();

        let seeds = overrides.seeds.clone().or(file.seeds);
        if let Some(s) = &seeds {
            if s.is_empty() {
                return Err(invalid(
                    "seeds is empty: give at least one, or leave it out for each scenario's own"
                        .into(),
                ));
            }
            let unique: HashSet<_> = s.iter().collect();
            if unique.len() != s.len() {
                return Err(invalid("seeds: a seed is listed twice".into()));
            }
        }

        let entries = overrides.scenarios.clone().unwrap_or(file.scenarios);
        if entries.is_empty() {
            return Err(invalid(
                "scenarios is empty: name at least one base scenario".into(),
            ));
        }
        let mut scenarios = Vec::new();
        let mut names = HashSet::new();
        for entry in &entries {
            let path = scenario_path(entry, scenarios_dir);
            if !path.is_file() {
                return Err(invalid(format!(
                    "unknown scenario '{entry}': no file {}",
                    path.display()
                )));
            }
            let (mut scenario, reference) = Scenario::load(&path)?;
            if !names.insert(scenario.name.clone()) {
                return Err(invalid(format!(
                    "scenario '{}' is listed twice",
                    scenario.name
                )));
            }
            let reference = if shorten_runs {
                shorten(&mut scenario, &reference)?
            } else {
                reference
            };
            scenarios.push(SweepScenario {
                path,
                scenario,
                reference,
            });
        }

        let plot_metrics = overrides
            .plot_metrics
            .clone()
            .or(if file.plot.metrics.is_empty() {
                None
            } else {
                Some(file.plot.metrics)
            })
            .unwrap_or_else(|| DEFAULT_PLOT_METRICS.iter().map(|s| s.to_string()).collect());
        let stats = stat_columns();
        for m in &plot_metrics {
            if !stats.contains(&m.as_str()) {
                return Err(invalid(format!(
                    "plot.metrics: unknown metric '{m}' (one of: {})",
                    stats.join(", ")
                )));
            }
        }
        let plot_axes = match file.plot.axes {
            None => None,
            Some(list) => {
                let parsed: Vec<Axis> = list
                    .iter()
                    .map(|n| {
                        Axis::from_name(n)
                            .ok_or_else(|| invalid(format!("plot.axes: unknown axis '{n}'")))
                    })
                    .collect::<Result<_, _>>()?;
                if parsed.len() != 2 || parsed[0] == parsed[1] {
                    return Err(invalid(
                        "plot.axes must name two different axes (columns, rows)".into(),
                    ));
                }
                Some((parsed[0], parsed[1]))
            }
        };

        let sweep = Sweep {
            name,
            description: file.description,
            source_name: source_name.to_string(),
            scenarios,
            axes,
            seeds,
            shorten: shorten_runs,
            plot_metrics,
            plot_axes,
        };
        for p in sweep.points() {
            if let PointKind::Mppi(s) = &p.kind {
                s.validate().map_err(|e| {
                    invalid(format!(
                        "axes: scenario '{}': {e}",
                        sweep.scenarios[p.scenario].scenario.name
                    ))
                })?;
            }
        }
        Ok(sweep)
    }

    /// Every combination of the axes' values, the first axis slowest.
    fn combinations(&self) -> Vec<Vec<f64>> {
        let mut combos = vec![Vec::new()];
        for (_, values) in &self.axes {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    values.iter().map(move |&v| {
                        let mut c = c.clone();
                        c.push(v);
                        c
                    })
                })
                .collect();
        }
        combos
    }

    /// The whole grid, in order: per scenario the PD baseline, then every combination of the
    /// axes times every seed.
    pub fn points(&self) -> Vec<Point> {
        let mut points = Vec::new();
        let combos = self.combinations();
        for (si, sc) in self.scenarios.iter().enumerate() {
            points.push(Point {
                index: points.len(),
                scenario: si,
                kind: PointKind::Pd,
            });
            let seeds = self.seeds.clone().unwrap_or_else(|| vec![sc.scenario.seed]);
            for combo in &combos {
                for &seed in &seeds {
                    let mut s = sc.scenario.mppi.clone();
                    for ((axis, _), &v) in self.axes.iter().zip(combo) {
                        axis.apply(&mut s, v);
                    }
                    s.seed = seed;
                    // Results must not depend on the machine's load.
                    s.deadline_s = f64::INFINITY;
                    points.push(Point {
                        index: points.len(),
                        scenario: si,
                        kind: PointKind::Mppi(Box::new(s)),
                    });
                }
            }
        }
        points
    }

    /// A hash of everything that decides the rows: each scenario as run (reference, limits,
    /// duration, every setting) and every point. Two files with the same hash come from the
    /// same grid. FNV-1a 64 over a canonical text (no dependency, stable across builds).
    pub fn grid_hash(&self) -> String {
        let mut text = String::from("ankle-mppi sweep v1\n");
        for sc in &self.scenarios {
            let _ = writeln!(text, "{:?}", sc.scenario);
        }
        for p in self.points() {
            let _ = writeln!(text, "{p:?}");
        }
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{h:016x}")
    }

    /// The axes with more than one value (the ones plotted).
    pub fn swept_axes(&self) -> Vec<(Axis, Vec<f64>)> {
        self.axes
            .iter()
            .filter(|(_, v)| v.len() > 1)
            .cloned()
            .collect()
    }
}

/// A slice of the grid: the points whose index is `k - 1` modulo `m` (`k` counts from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, 1..=m.
    pub k: usize,
    /// How many slices.
    pub m: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("--shard '{s}' must be K/M with 1 <= K <= M, e.g. 2/8");
        let (k, m) = s.split_once('/').ok_or_else(bad)?;
        let (k, m): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            m.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > m {
            return Err(bad());
        }
        Ok(Shard { k, m })
    }
}

impl Shard {
    /// Whether this shard runs grid point `index`.
    pub fn contains(self, index: usize) -> bool {
        index % self.m == self.k - 1
    }
}

// ---------------------------------------------------------------------------------------------
// Sweep metrics
// ---------------------------------------------------------------------------------------------

/// Metrics of a run that the closed-loop metrics lack, computed from the true joint angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepMetrics {
    /// Vibration: over the last second, the RMS of each joint's deviation from its own centred
    /// moving average over [`VIBRATION_WINDOW_S`] (a high-pass filter: it keeps the 10 ms
    /// chatter of MPPI at a limit and drops the offset and slow drift), the larger of the two
    /// joints, rad.
    pub vibration_rad: f64,
    /// RMS joint velocity over the last second, the larger of the two joints, rad/s: the
    /// filter-free view of the same vibration.
    pub velocity_rms_rad_s: f64,
    /// Settling to the run's own final value: the time from the event until the joint stays
    /// within the settling band (2% of the step, at least 1 mrad) of its mean over the last
    /// second; the larger of the stepping joints, s. Unlike `settling_time_s` it exists when a
    /// limit stops the joint short of the target (Fig. 5c-d). None without a step, or when a
    /// joint is still outside the band at the end.
    pub settling_final_s: Option<f64>,
    /// RMS error over the last second against the reference clipped to the limits (the best
    /// a controller that respects them can hold), the larger of the two joints, rad.
    pub steady_state_error_feasible_rad: f64,
}

/// Computes [`SweepMetrics`] of a trace.
pub fn sweep_metrics(
    trace: &Trace,
    reference: &Reference,
    limits: Option<&JointLimits>,
) -> SweepMetrics {
    let t = &trace.t;
    let n = t.len();
    let dt = if n > 1 { t[1] - t[0] } else { 1e-3 };
    let end = t.last().copied().unwrap_or(0.0);
    let steady: Vec<usize> = (0..n).filter(|&i| t[i] >= end - STEADY_WINDOW_S).collect();
    let half = ((VIBRATION_WINDOW_S / dt / 2.0).round() as usize).max(1);
    let event = reference.event_time();
    let step = reference.step_values();
    let (mut vibration, mut velocity, mut feasible) = (0.0_f64, 0.0_f64, 0.0_f64);
    // Settling over the stepping joints: the larger time, None if a joint never settles.
    let (mut stepped, mut never, mut settle) = (false, false, 0.0_f64);
    for k in 0..2 {
        let q: Vec<f64> = trace.q_true.iter().map(|q| q[k]).collect();
        let mut prefix = vec![0.0; n + 1];
        for i in 0..n {
            prefix[i + 1] = prefix[i] + q[i];
        }
        let deviation = |i: usize| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            q[i] - (prefix[b] - prefix[a]) / (b - a) as f64
        };
        vibration = vibration.max(rms(steady.iter().map(|&i| deviation(i))));
        velocity = velocity.max(rms(steady.iter().map(|&i| trace.q_dot_true[i][k])));
        feasible = feasible.max(rms(steady.iter().map(|&i| {
            let d = trace.q_desired[i][k];
            let d = limits.map_or(d, |l| d.clamp(l.lower()[k], l.upper()[k]));
            q[i] - d
        })));
        if let Some((before, target)) = step {
            let size = target[k] - before[k];
            if size != 0.0 && !steady.is_empty() {
                let last = steady.iter().map(|&i| q[i]).sum::<f64>() / steady.len() as f64;
                let band = (SETTLING_BAND * size.abs()).max(MIN_SETTLING_BAND_RAD);
                let last_out = (0..n)
                    .rev()
                    .take_while(|&i| t[i] >= event)
                    .find(|&i| (q[i] - last).abs() > band);
                stepped = true;
                match last_out {
                    None => {}
                    Some(i) if i + 1 < n => settle = settle.max(t[i + 1] - event),
                    Some(_) => never = true,
                }
            }
        }
    }
    SweepMetrics {
        vibration_rad: vibration,
        velocity_rms_rad_s: velocity,
        settling_final_s: (stepped && !never).then_some(settle),
        steady_state_error_feasible_rad: feasible,
    }
}

// ---------------------------------------------------------------------------------------------
// Rows
// ---------------------------------------------------------------------------------------------

/// The columns that say which run a row is (before the metrics).
const KEY_COLUMNS: [&str; 8] = [
    "grid",
    "grid_points",
    "index",
    "scenario",
    "controller",
    "seed",
    "duration_s",
    "event_s",
];

/// The per-joint metrics ([`joint_cells`] order), pitch then roll.
const JOINT_COLUMNS: [&str; 16] = [
    "pitch_settling_time_s",
    "pitch_overshoot_rad",
    "pitch_steady_state_error_rad",
    "pitch_rmse_rad",
    "pitch_max_error_rad",
    "pitch_rmse_feasible_rad",
    "pitch_max_violation_rad",
    "pitch_time_beyond_limit_s",
    "roll_settling_time_s",
    "roll_overshoot_rad",
    "roll_steady_state_error_rad",
    "roll_rmse_rad",
    "roll_max_error_rad",
    "roll_rmse_feasible_rad",
    "roll_max_violation_rad",
    "roll_time_beyond_limit_s",
];

const RUN_METRICS: [&str; 9] = [
    "settling_time_s",
    "overshoot_rad",
    "steady_state_error_rad",
    "rmse_rad",
    "rmse_feasible_rad",
    "max_violation_rad",
    "time_beyond_limit_s",
    "timeouts",
    "loop_closure_error_m",
];

const EXTRA_METRICS: [&str; 4] = [
    "settling_final_s",
    "steady_state_error_feasible_rad",
    "vibration_rad",
    "velocity_rms_rad_s",
];

/// The columns that hold measured wall time (and the thread count it was measured under):
/// the only cells that differ between two runs of the same grid. Compute time is measured
/// per tick while `threads` simulations run at once, one per worker thread; on a machine
/// with fewer free cores than threads it is inflated by the sharing.
pub const MEASURED_COLUMNS: [&str; 6] = [
    "compute_ms_mean",
    "compute_ms_median",
    "compute_ms_p99",
    "compute_ms_max",
    "ticks_over_1ms",
    "threads",
];

/// Every column of a sweep CSV, in order: key, settings, metrics, measured.
pub fn columns() -> Vec<String> {
    let mut c: Vec<String> = KEY_COLUMNS.iter().map(|s| s.to_string()).collect();
    c.extend(Axis::ALL.iter().map(|a| a.name().to_string()));
    c.extend(stat_columns().iter().map(|s| s.to_string()));
    c.push("threads".into());
    c
}

/// The numeric result columns (metrics and compute time), which the summary averages.
pub fn stat_columns() -> Vec<&'static str> {
    let mut c: Vec<&'static str> = RUN_METRICS.to_vec();
    c.extend(JOINT_COLUMNS);
    c.extend(EXTRA_METRICS);
    c.extend(&MEASURED_COLUMNS[..5]);
    c
}

fn joint_cells(m: &JointMetrics) -> [String; 8] {
    [
        opt_num(m.settling_time_s),
        opt_num(m.overshoot_rad),
        num(m.steady_state_error_rad),
        num(m.rmse_rad),
        num(m.max_error_rad),
        num(m.rmse_feasible_rad),
        num(m.max_violation_rad),
        num(m.time_beyond_limit_s),
    ]
}

/// The key and settings cells of a point (the row without its results).
fn point_cells(sweep: &Sweep, grid: &str, total: usize, p: &Point) -> Vec<String> {
    let sc = &sweep.scenarios[p.scenario];
    let mut c = vec![
        grid.to_string(),
        total.to_string(),
        p.index.to_string(),
        sc.scenario.name.clone(),
        p.controller().name().to_string(),
        p.seed().map_or_else(String::new, |s| s.to_string()),
        num(sc.scenario.duration_s),
        num(sc.reference.event_time()),
    ];
    for a in Axis::ALL {
        c.push(match &p.kind {
            PointKind::Pd => String::new(),
            PointKind::Mppi(s) => a.cell(s),
        });
    }
    c
}

fn result_cells(m: &RunMetrics, x: &SweepMetrics, threads: usize) -> Vec<String> {
    let mut c = vec![
        opt_num(m.settling_time_s),
        opt_num(m.overshoot_rad),
        num(m.steady_state_error_rad),
        num(m.rmse_rad),
        num(m.rmse_feasible_rad),
        num(m.max_violation_rad),
        num(m.time_beyond_limit_s),
        m.timeouts.to_string(),
        num(m.loop_closure_error_m),
    ];
    c.extend(joint_cells(&m.pitch));
    c.extend(joint_cells(&m.roll));
    c.extend([
        opt_num(x.settling_final_s),
        num(x.steady_state_error_feasible_rad),
        num(x.vibration_rad),
        num(x.velocity_rms_rad_s),
        num(m.compute_ms_mean),
        num(m.compute_ms_median),
        num(m.compute_ms_p99),
        num(m.compute_ms_max),
        m.ticks_over_1ms.to_string(),
        threads.to_string(),
    ]);
    c
}

/// A relative cost of a point, for ordering work (longest first) and for the time estimate.
fn cost(sweep: &Sweep, p: &Point) -> f64 {
    let ticks = sweep.scenarios[p.scenario].scenario.duration_s * 1000.0;
    match &p.kind {
        // Per tick: the plant step and mapping (~4 us), plus ~0.09 us per rollout step.
        PointKind::Pd => ticks * 4.0,
        PointKind::Mppi(s) => ticks * (4.0 + 0.09 * (s.rollouts * s.horizon) as f64),
    }
}

// ---------------------------------------------------------------------------------------------
// CSV files
// ---------------------------------------------------------------------------------------------

fn write_csv(
    path: &Path,
    header: &[String],
    rows: &BTreeMap<usize, Vec<String>>,
) -> anyhow::Result<()> {
    write_atomic_with(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(header)?;
        for row in rows.values() {
            csv.write_record(row)?;
        }
        csv.flush()
    })?;
    Ok(())
}

/// Reads a sweep CSV: its header and rows.
///
/// # Errors
/// [`SweepError::Io`] or [`SweepError::Csv`].
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), SweepError> {
    let csv_err = |e: csv::Error| SweepError::Csv {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(|source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = csv::Reader::from_reader(file);
    let header: Vec<String> = reader
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for record in reader.records() {
        rows.push(record.map_err(csv_err)?.iter().map(String::from).collect());
    }
    Ok((header, rows))
}

/// Checks rows of a file against the grid and returns them by index.
fn check_existing(
    path: &Path,
    header: &[String],
    rows: Vec<Vec<String>>,
    expected: &BTreeMap<usize, Vec<String>>,
) -> Result<BTreeMap<usize, Vec<String>>, SweepError> {
    let mismatch = |message: String| SweepError::Mismatch {
        path: path.to_path_buf(),
        message,
    };
    let want = columns();
    if header != want.as_slice() {
        return Err(mismatch(format!(
            "its columns differ from this version's ({} vs {}): it was written by another version; move it away or pass --fresh",
            header.len(),
            want.len()
        )));
    }
    let n_key = KEY_COLUMNS.len() + Axis::ALL.len();
    let mut done = BTreeMap::new();
    for row in rows {
        let index: usize = row[2]
            .parse()
            .map_err(|_| mismatch(format!("index '{}' is not a number", row[2])))?;
        let Some(key) = expected.get(&index) else {
            return Err(mismatch(format!(
                "row with index {index} is not a point of this sweep (grid {} of {} points in the file, {} here): another grid; move it away or pass --fresh",
                row[0],
                row[1],
                want_grid(expected)
            )));
        };
        if row[..n_key] != key[..] {
            return Err(mismatch(format!(
                "row {index} was made by another grid (file: grid {}, {} points, {} {} seed '{}'; this sweep: grid {}): move it away or pass --fresh",
                row[0], row[1], row[3], row[4], row[5], key[0]
            )));
        }
        done.insert(index, row);
    }
    Ok(done)
}

fn want_grid(expected: &BTreeMap<usize, Vec<String>>) -> String {
    expected
        .values()
        .next()
        .map_or_else(String::new, |k| format!("{} of {} points", k[0], k[1]))
}

// ---------------------------------------------------------------------------------------------
// Running
// ---------------------------------------------------------------------------------------------

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The MJCF model.
    pub model: PathBuf,
    /// Network weights for scenarios that name none.
    pub weights: PathBuf,
    /// Output folder: `sweep.csv` (or `shard-K-of-M.csv`), `summary.csv`, the PNGs.
    pub out_dir: PathBuf,
    /// Run only this slice of the grid.
    pub shard: Option<Shard>,
    /// Worker threads (0: one per core).
    pub jobs: usize,
    /// Ignore (and overwrite) an existing result file instead of resuming it.
    pub fresh: bool,
}

impl RunOptions {
    /// Defaults: the shipped model and weights, `results/sweep/<name>/`, every core, resume.
    pub fn new(name: &str) -> Self {
        Self {
            model: PathBuf::from(crate::plant::DEFAULT_MODEL),
            weights: PathBuf::from(DEFAULT_WEIGHTS),
            out_dir: Path::new("results/sweep").join(name),
            shard: None,
            jobs: 0,
            fresh: false,
        }
    }

    /// The result file this run writes.
    pub fn csv_path(&self) -> PathBuf {
        match self.shard {
            None => self.out_dir.join("sweep.csv"),
            Some(s) => self.out_dir.join(format!("shard-{}-of-{}.csv", s.k, s.m)),
        }
    }
}

/// Where a sweep stands, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepProgress {
    /// Runs finished in this invocation.
    pub done: usize,
    /// Runs this invocation has to do (the shard's points less those already in the file).
    pub total: usize,
    /// Estimated work done, in the units of `work_total` (for the time estimate).
    pub work_done: f64,
    /// Estimated work in all.
    pub work_total: f64,
}

/// What a sweep run did.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The result file.
    pub csv: PathBuf,
    /// Points of the grid.
    pub grid_points: usize,
    /// Points of this shard (the whole grid without one).
    pub shard_points: usize,
    /// Runs done now.
    pub ran: usize,
    /// Runs found finished in the file and skipped.
    pub skipped: usize,
    /// Worker threads used.
    pub threads: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// The summary over seeds (whole grids only).
    pub summary: Vec<Group>,
    /// Files written besides the result file (summary CSV, PNGs).
    pub written: Vec<PathBuf>,
}

/// Runs one grid point on a plant.
fn run_point(
    plant: &mut Plant,
    sweep: &Sweep,
    mapping: &Arc<dyn Mapping>,
    p: &Point,
) -> anyhow::Result<(RunMetrics, SweepMetrics)> {
    let sc = &sweep.scenarios[p.scenario];
    let mut scenario = sc.scenario.clone();
    if let PointKind::Mppi(s) = &p.kind {
        scenario.mppi = (**s).clone();
        scenario.seed = s.seed;
    }
    let mut controller =
        experiment::build_controller(p.controller(), &scenario, Arc::clone(mapping))?;
    let trace = run_episode(
        plant,
        controller.as_mut(),
        &sc.reference,
        scenario.limits.as_ref(),
        scenario.duration_s,
        Pacing::AsFastAsPossible,
    )?;
    let limits = scenario.limits.as_ref();
    Ok((
        evaluate(&trace, &sc.reference, limits),
        sweep_metrics(&trace, &sc.reference, limits),
    ))
}

/// Runs the sweep (or its shard): loads and checks everything first, resumes an existing
/// result file, runs the missing points on `jobs` threads (each with its own MuJoCo plant),
/// rewrites the result file atomically as runs finish, and for a whole grid writes
/// `summary.csv` and the plots. `progress` is called after every run.
///
/// # Errors
/// Unreachable references, missing weights, a result file from another grid (see
/// [`SweepError::Mismatch`]), a failed run (the finished rows are kept), a failed write.
pub fn run(
    sweep: &Sweep,
    opts: &RunOptions,
    progress: &mut dyn FnMut(&SweepProgress),
) -> anyhow::Result<SweepOutcome> {
    let start = Instant::now();
    let probe = Plant::load(&opts.model)?;
    let geometry = AnkleGeometry::from_model(probe.model())?;
    let mut mappings = Vec::new();
    for sc in &sweep.scenarios {
        sc.scenario
            .check_reachable(&sc.reference, &geometry, &sc.path)?;
        let weights = sc.scenario.weights.as_deref().unwrap_or(&opts.weights);
        mappings.push(experiment::load_mapping(
            sc.scenario.mapping,
            Some(weights),
            &geometry,
        )?);
    }
    drop(probe);

    let points = sweep.points();
    let grid = sweep.grid_hash();
    let total = points.len();
    let mine: Vec<&Point> = points
        .iter()
        .filter(|p| opts.shard.is_none_or(|s| s.contains(p.index)))
        .collect();
    let keys: BTreeMap<usize, Vec<String>> = mine
        .iter()
        .map(|p| (p.index, point_cells(sweep, &grid, total, p)))
        .collect();

    let csv_path = opts.csv_path();
    let header = columns();
    let mut rows = if csv_path.exists() && !opts.fresh {
        let (h, r) = read_csv(&csv_path)?;
        check_existing(&csv_path, &h, r, &keys)?
    } else {
        BTreeMap::new()
    };
    let skipped = rows.len();
    let mut pending: Vec<&Point> = mine
        .iter()
        .copied()
        .filter(|p| !rows.contains_key(&p.index))
        .collect();
    // Longest first: the last runs to finish are then short, and the threads end together.
    pending.sort_by(|a, b| cost(sweep, b).total_cmp(&cost(sweep, a)));
    let work_total: f64 = pending.iter().map(|p| cost(sweep, p)).sum();
    let threads = if opts.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.jobs
    }
    .min(pending.len().max(1));

    let mut state = SweepProgress {
        done: 0,
        total: pending.len(),
        work_done: 0.0,
        work_total,
    };
    progress(&state);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let mut failure: Option<anyhow::Error> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<(usize, anyhow::Result<Vec<String>>)>();
        for _ in 0..threads {
            let tx = tx.clone();
            let (pending, next, stop, mappings) = (&pending, &next, &stop, &mappings);
            let model = &opts.model;
            scope.spawn(move || {
                let mut plant = match Plant::load(model) {
                    Ok(p) => p,
                    Err(e) => {
                        let _ = tx.send((usize::MAX, Err(e.into())));
                        return;
                    }
                };
                while !stop.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(p) = pending.get(i) else { break };
                    let result = run_point(&mut plant, sweep, &mappings[p.scenario], p)
                        .map(|(m, x)| result_cells(&m, &x, threads));
                    if tx.send((i, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut last_write = Instant::now();
        for (i, result) in rx {
            match result {
                Ok(cells) => {
                    let p = pending[i];
                    let mut row = keys[&p.index].clone();
                    row.extend(cells);
                    rows.insert(p.index, row);
                    state.done += 1;
                    state.work_done += cost(sweep, p);
                    if last_write.elapsed() >= Duration::from_secs(1) || state.done == state.total {
                        if let Err(e) = write_csv(&csv_path, &header, &rows) {
                            failure.get_or_insert(e);
                            stop.store(true, Ordering::Relaxed);
                        }
                        last_write = Instant::now();
                    }
                    progress(&state);
                }
                Err(e) => {
                    let what = pending.get(i).map_or_else(
                        || "a worker could not load the model".to_string(),
                        |p| {
                            format!(
                                "grid point {} ({} {} seed {:?})",
                                p.index,
                                sweep.scenarios[p.scenario].scenario.name,
                                p.controller().name(),
                                p.seed()
                            )
                        },
                    );
                    failure.get_or_insert(e.context(what));
                    stop.store(true, Ordering::Relaxed);
                }
            }
        }
    });
    // Keep what finished, even after a failure.
    write_csv(&csv_path, &header, &rows)?;
    if let Some(e) = failure {
        return Err(e.context(format!(
            "sweep stopped; {} finished runs kept in {}",
            rows.len(),
            csv_path.display()
        )));
    }

    let mut written = Vec::new();
    let mut summary = Vec::new();
    if opts.shard.is_none() {
        let all: Vec<Vec<String>> = rows.into_values().collect();
        summary = summarise(&all);
        let path = opts.out_dir.join("summary.csv");
        write_summary_csv(&path, &summary)?;
        written.push(path);
        written.extend(write_plots(sweep, &summary, &opts.out_dir)?);
    }
    Ok(SweepOutcome {
        csv: csv_path,
        grid_points: total,
        shard_points: mine.len(),
        ran: state.done,
        skipped,
        threads,
        seconds: start.elapsed().as_secs_f64(),
        summary,
        written,
    })
}

// ---------------------------------------------------------------------------------------------
// Merging shards
// ---------------------------------------------------------------------------------------------

/// Joins shard files into one result file (sorted by index), identical to a single run's file
/// apart from the [`MEASURED_COLUMNS`]. Refuses files of another version (columns), of
/// different grids (the `grid` hash or size), conflicting duplicates and missing points.
/// Returns the number of rows written.
///
/// # Errors
/// [`SweepError::Mismatch`] naming the file and the problem; nothing is written then.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<usize, SweepError> {
    let want = columns();
    let measured: HashSet<usize> = want
        .iter()
        .enumerate()
        .filter(|(_, c)| MEASURED_COLUMNS.contains(&c.as_str()))
        .map(|(i, _)| i)
        .collect();
    let mut first: Option<(PathBuf, String, usize)> = None;
    let mut rows: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    if inputs.is_empty() {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: "no shard files to merge".into(),
        });
    }
    for path in inputs {
        let mismatch = |message: String| SweepError::Mismatch {
            path: path.clone(),
            message,
        };
        let (header, file_rows) = read_csv(path)?;
        if header != want {
            return Err(mismatch(
                "its columns are not a sweep file's of this version".into(),
            ));
        }
        for row in file_rows {
            let points: usize = row[1]
                .parse()
                .map_err(|_| mismatch(format!("grid_points '{}' is not a number", row[1])))?;
            let index: usize = row[2]
                .parse()
                .map_err(|_| mismatch(format!("index '{}' is not a number", row[2])))?;
            match &first {
                None => first = Some((path.clone(), row[0].clone(), points)),
                Some((p0, g0, n0)) => {
                    if *g0 != row[0] || *n0 != points {
                        return Err(mismatch(format!(
                            "mismatched grids: this file is grid {} of {points} points, {} is grid {g0} of {n0} points",
                            row[0],
                            p0.display()
                        )));
                    }
                }
            }
            if index >= points {
                return Err(mismatch(format!(
                    "index {index} is outside the grid of {points} points"
                )));
            }
            if let Some(old) = rows.get(&index) {
                let same = old
                    .iter()
                    .zip(&row)
                    .enumerate()
                    .all(|(i, (a, b))| measured.contains(&i) || a == b);
                if !same {
                    return Err(mismatch(format!(
                        "grid point {index} appears twice with different results"
                    )));
                }
                continue;
            }
            rows.insert(index, row);
        }
    }
    let Some((_, grid, points)) = first else {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: "the shard files hold no rows".into(),
        });
    };
    let missing: Vec<usize> = (0..points).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: format!(
                "grid {grid} has {points} points but the shards hold {}: {} missing (first: index {}); run the missing shards, or resume them",
                rows.len(),
                missing.len(),
                missing[0]
            ),
        });
    }
    write_csv(out, &want, &rows).map_err(|e| SweepError::Mismatch {
        path: out.to_path_buf(),
        message: format!("{e:#}"),
    })?;
    Ok(rows.len())
}

// ---------------------------------------------------------------------------------------------
// Summary over seeds
// ---------------------------------------------------------------------------------------------

/// The runs of one setting (scenario, controller, every axis) over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Scenario name.
    pub scenario: String,
    /// "mppi" or "pd".
    pub controller: String,
    /// The setting cells, one per [`Axis::ALL`] (empty for PD).
    pub settings: Vec<String>,
    /// Seeds averaged.
    pub seeds: usize,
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

    /// The value of a setting (None for PD): the number, or for a categorical axis the index
    /// of its name (see [`Axis::parse_value`]); [`Group::setting_cell`] gives the name.
    pub fn setting(&self, axis: Axis) -> Option<f64> {
        axis.parse_value(self.setting_cell(axis)?).ok()
    }

    /// A setting as its CSV cell, e.g. "200" or "independent" (None for PD).
    pub fn setting_cell(&self, axis: Axis) -> Option<&str> {
        let i = Axis::ALL.iter().position(|a| *a == axis)?;
        Some(self.settings.get(i)?.as_str()).filter(|c| !c.is_empty())
    }
}

/// Groups rows (in grid order) by everything but the seed and averages every stat column.
pub fn summarise(rows: &[Vec<String>]) -> Vec<Group> {
    let header = columns();
    let col = |name: &str| header.iter().position(|c| c == name).expect("a column");
    let stats = stat_columns();
    let stat_idx: Vec<usize> = stats.iter().map(|s| col(s)).collect();
    let settings = KEY_COLUMNS.len()..KEY_COLUMNS.len() + Axis::ALL.len();
    let mut order: Vec<Vec<String>> = Vec::new();
    let mut groups: BTreeMap<Vec<String>, Vec<&Vec<String>>> = BTreeMap::new();
    for row in rows {
        let mut key = vec![row[3].clone(), row[4].clone()];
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
            Group {
                scenario: key[0].clone(),
                controller: key[1].clone(),
                settings: key[2..].to_vec(),
                seeds: members.len(),
                mean,
                std,
                max,
            }
        })
        .collect()
}

fn write_summary_csv(path: &Path, groups: &[Group]) -> anyhow::Result<()> {
    write_atomic_with(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        let mut header = vec!["scenario".to_string(), "controller".to_string()];
        header.extend(Axis::ALL.iter().map(|a| a.name().to_string()));
        header.push("seeds".into());
        for s in stat_columns() {
            header.push(format!("{s}_mean"));
            header.push(format!("{s}_std"));
        }
        csv.write_record(&header)?;
        for g in groups {
            let mut row = vec![g.scenario.clone(), g.controller.clone()];
            row.extend(g.settings.iter().cloned());
            row.push(g.seeds.to_string());
            for (m, s) in g.mean.iter().zip(&g.std) {
                row.push(opt_num(*m));
                row.push(opt_num(*s));
            }
            csv.write_record(&row)?;
        }
        csv.flush()
    })?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------------

/// A metric's plot label and the factor to its display unit (rad -> mrad, s -> ms).
pub fn metric_label(metric: &str) -> (String, f64) {
    let named = match metric {
        "vibration_rad" => Some("vibration, high-pass RMS [mrad]"),
        "settling_final_s" => Some("settling to the final value [ms]"),
        "max_violation_rad" => Some("limit violation, max [mrad]"),
        "steady_state_error_feasible_rad" => Some("steady error vs clipped ref. [mrad]"),
        _ => None,
    };
    if let Some(label) = named {
        let scale = if metric.ends_with("_rad") || metric.ends_with("_s") {
            1e3
        } else {
            1.0
        };
        return (label.to_string(), scale);
    }
    let pretty = |base: &str| base.replace('_', " ");
    if let Some(q) = metric.strip_prefix("compute_ms_") {
        return (format!("compute time per tick, {q} [ms]"), 1.0);
    }
    if let Some(base) = metric.strip_suffix("_rad_s") {
        (format!("{} [rad/s]", pretty(base)), 1.0)
    } else if let Some(base) = metric.strip_suffix("_rad") {
        (format!("{} [mrad]", pretty(base)), 1e3)
    } else if let Some(base) = metric.strip_suffix("_ms") {
        (format!("{} [ms]", pretty(base)), 1.0)
    } else if let Some(base) = metric.strip_suffix("_s") {
        (format!("{} [ms]", pretty(base)), 1e3)
    } else if let Some(base) = metric.strip_suffix("_m") {
        (format!("{} [m]", pretty(base)), 1.0)
    } else {
        (pretty(metric), 1.0)
    }
}

/// A value for a title, three significant digits.
fn fmt_value(v: Option<f64>) -> String {
    match v {
        None => "none".into(),
        Some(v) if v == 0.0 || !v.is_finite() => format!("{v}"),
        Some(v) if !(1e-3..1e5).contains(&v.abs()) => format!("{v:.2e}"),
        Some(v) => {
            let decimals = (2 - v.abs().log10().floor() as i32).max(0) as usize;
            format!("{v:.decimals$}")
        }
    }
}

/// Writes one PNG per plot metric, `<metric>.png`, the figures of [`plot_figures`]. Returns
/// the files written.
///
/// # Errors
/// If a figure cannot be rendered or written.
pub fn write_plots(sweep: &Sweep, groups: &[Group], dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (metric, fig) in plot_figures(sweep, groups) {
        let path = dir.join(format!("{metric}.png"));
        crate::report::plot::render_png(&fig, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// One figure per plot metric (with the metric's name; none without a swept axis): heatmaps
/// over two swept axes (one panel per scenario and combination of the other swept axes), or
/// a line over the one swept axis, with the PD value in each panel's title (and as a dashed
/// line on line plots). A categorical axis's values show as their names; a lone swept
/// categorical axis (`sampling`) gets a one-row heatmap, a cell per value, instead of a line.
pub fn plot_figures(sweep: &Sweep, groups: &[Group]) -> Vec<(String, Figure)> {
    let swept = sweep.swept_axes();
    if swept.is_empty() {
        return Vec::new();
    }
    let (ax, ay) = match sweep.plot_axes {
        Some(p) => p,
        None if swept.len() >= 2 => (swept[0].0, swept[1].0),
        None => (swept[0].0, swept[0].0),
    };
    let values_of = |a: Axis| -> Vec<f64> {
        sweep
            .axes
            .iter()
            .find(|(x, _)| *x == a)
            .map_or_else(Vec::new, |(_, v)| v.clone())
    };
    let (xs, ys) = (values_of(ax), values_of(ay));
    // The other swept axes: one panel per combination.
    let others: Vec<(Axis, Vec<f64>)> = swept
        .iter()
        .filter(|(a, _)| *a != ax && *a != ay)
        .cloned()
        .collect();
    let mut combos: Vec<Vec<(Axis, f64)>> = vec![Vec::new()];
    for (a, vs) in &others {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vs.iter().map(move |&v| {
                    let mut c = c.clone();
                    c.push((*a, v));
                    c
                })
            })
            .collect();
    }
    let seeds_note = match &sweep.seeds {
        Some(s) if s.len() > 1 => format!(", {} seeds", s.len()),
        _ => String::new(),
    };
    let find = |scenario: &str, fixed: &[(Axis, f64)]| -> Vec<&Group> {
        groups
            .iter()
            .filter(|g| {
                g.scenario == scenario
                    && g.controller == "mppi"
                    && fixed.iter().all(|(a, v)| g.setting(*a) == Some(*v))
            })
            .collect()
    };
    let mut figures = Vec::new();
    for metric in &sweep.plot_metrics {
        let (label, scale) = metric_label(metric);
        let unit = label.rsplit_once('[').map_or_else(String::new, |(_, u)| {
            format!(" {}", u.trim_end_matches(']'))
        });
        let mut panels = Vec::new();
        for sc in &sweep.scenarios {
            let name = &sc.scenario.name;
            let pd = groups
                .iter()
                .find(|g| &g.scenario == name && g.controller == "pd")
                .and_then(|g| g.mean_of(metric))
                .map(|v| v * scale);
            for combo in &combos {
                let combo_text: Vec<String> = combo
                    .iter()
                    .map(|(a, v)| format!("{} = {}", a.symbol(), a.value_label(*v)))
                    .collect();
                let mut title = name.clone();
                if !combo_text.is_empty() {
                    title.push_str(&format!(", {}", combo_text.join(", ")));
                }
                title.push_str(&format!("; PD: {}{unit}", fmt_value(pd)));
                if ax != ay || ax.is_categorical() {
                    // One row per value of the row axis; a lone categorical axis has no scale
                    // for a line, so it gets one row of cells.
                    let rows: Vec<Option<f64>> = if ax != ay {
                        ys.iter().copied().map(Some).collect()
                    } else {
                        vec![None]
                    };
                    let mut grid = Vec::new();
                    for &y in &rows {
                        let mut row = Vec::new();
                        for &x in &xs {
                            let mut fixed = combo.clone();
                            fixed.push((ax, x));
                            fixed.extend(y.map(|y| (ay, y)));
                            let v = find(name, &fixed)
                                .first()
                                .and_then(|g| g.mean_of(metric))
                                .map_or(f64::NAN, |v| v * scale);
                            row.push(v);
                        }
                        grid.push(row);
                    }
                    let (y_labels, y_label) = if ax != ay {
                        (ys.iter().map(|&y| ay.value_label(y)).collect(), ay.label())
                    } else {
                        (vec!["MPPI".to_string()], String::new())
                    };
                    panels.push(
                        Panel::heatmap(
                            xs.iter().map(|&x| ax.value_label(x)).collect(),
                            y_labels,
                            grid,
                            label.clone(),
                        )
                        .title(title)
                        .x_label(ax.label())
                        .y_label(y_label),
                    );
                } else {
                    let (mut px, mut py, mut lo, mut hi) =
                        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
                    for &x in &xs {
                        let mut fixed = combo.clone();
                        fixed.push((ax, x));
                        let g = find(name, &fixed);
                        let Some(g) = g.first() else { continue };
                        let m = g.mean_of(metric).map_or(f64::NAN, |v| v * scale);
                        let s = g.std_of(metric).map_or(0.0, |v| v * scale);
                        px.push(x);
                        py.push(m);
                        lo.push(m - s);
                        hi.push(m + s);
                    }
                    let mut series = vec![Series::new(
                        "MPPI",
                        px.clone(),
                        py,
                        LineStyle::MPPI.with_marker(Marker::Circle),
                    )];
                    if seeds_note.is_empty() {
                        // One seed: no spread to show.
                    } else {
                        let spread = LineStyle::dashed(crate::report::plot::MPPI_BLUE, 1);
                        series.push(Series::new("MPPI mean +/- std", px.clone(), lo, spread));
                        series.push(Series::new("", px.clone(), hi, spread));
                    }
                    let mut panel = Panel::lines(series)
                        .title(title)
                        .x_label(ax.label())
                        .y_label(label.clone())
                        .legend(LegendPosition::Best);
                    if let Some(pd) = pd.filter(|v| v.is_finite()) {
                        panel = panel.h_line(RefLine::new(
                            pd,
                            "PD",
                            LineStyle::dashed(crate::report::plot::PD_ORANGE, 2),
                        ));
                    }
                    let positive = xs.iter().all(|&x| x > 0.0);
                    let (mn, mx) = xs
                        .iter()
                        .fold((f64::INFINITY, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
                    if positive && mx / mn >= 10.0 {
                        panel = panel.log_x();
                    }
                    panels.push(panel);
                }
            }
        }
        let columns = panels.len().clamp(1, 3);
        let fig = Figure::new(panels)
            .columns(columns)
            .title(format!("{label}: {}{seeds_note}", sweep.name));
        figures.push((metric.clone(), fig));
    }
    figures
}

// ---------------------------------------------------------------------------------------------
// The paper's question
// ---------------------------------------------------------------------------------------------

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
    reference: &[(Axis, f64)],
    settling_tolerance: f64,
) -> Option<LeastVibration> {
    let mppi: Vec<&Group> = groups
        .iter()
        .filter(|g| g.scenario == scenario && g.controller == "mppi")
        .collect();
    let reference_group = mppi
        .iter()
        .find(|g| reference.iter().all(|(a, v)| g.setting(*a) == Some(*v)))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_the_grid() {
        assert_eq!("2/8".parse::<Shard>(), Ok(Shard { k: 2, m: 8 }));
        for bad in ["0/4", "5/4", "1", "a/b", "1/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let m = 3;
        for i in 0..10 {
            let owners = (1..=m).filter(|&k| Shard { k, m }.contains(i)).count();
            assert_eq!(owners, 1, "each point in exactly one shard");
        }
    }

    #[test]
    fn cells_read_back_to_the_same_number() {
        for v in [
            0.0,
            0.034,
            1e-12,
            2.0792661674482627e-14,
            123.5,
            1e9,
            -3.25e-7,
        ] {
            assert_eq!(num(v).parse::<f64>().unwrap(), v, "{}", num(v));
        }
        assert_eq!(num(0.05), "0.05");
        assert_eq!(num(2.5e-11), "2.5e-11");
    }

    /// A step to 0.2 rad at 0.5 s that the joint follows to `level`, plus a 5 ms chatter of
    /// amplitude `a` in pitch during the last second.
    fn limited_trace(level: f64, a: f64) -> (Trace, Reference) {
        let reference = Reference::new(ReferenceSpec::Step {
            start: [0.0, 0.0],
            target: [0.2, 0.0],
            time_s: 0.5,
        })
        .unwrap();
        let mut trace = Trace::with_capacity("test", 2500);
        for i in 0..2500 {
            let t = i as f64 * 1e-3;
            let mut q = if t < 0.5 {
                0.0
            } else {
                level * (1.0 - (-(t - 0.5) / 0.01).exp())
            };
            if t >= 1.5 {
                q += a * (std::f64::consts::TAU * t / 0.005).sin();
            }
            trace.t.push(t);
            trace.q_desired.push(reference.at(t).0.into());
            trace.q_true.push([q, 0.0]);
            trace.q_dot_true.push([0.0, 0.0]);
        }
        (trace, reference)
    }

    #[test]
    fn vibration_is_the_chatter_not_the_offset() {
        let limits = JointLimits::new(
            nalgebra::Vector2::new(-0.3, -0.3),
            nalgebra::Vector2::new(0.15, 0.15),
        )
        .unwrap();
        let (quiet, r) = limited_trace(0.147, 0.0);
        let m = sweep_metrics(&quiet, &r, Some(&limits));
        assert!(m.vibration_rad < 1e-9, "{}", m.vibration_rad);
        // 3 mrad short of the clipped target (0.15).
        assert!((m.steady_state_error_feasible_rad - 0.003).abs() < 1e-6);
        // 0.147 (1 - exp(-t/10 ms)) enters the 4 mrad band (2% of the 0.2 rad step) around
        // 0.147 at 10 ms ln(147/4) = 36 ms; one sample of slack.
        let expected = 0.01 * (0.147_f64 / 0.004).ln();
        assert!((m.settling_final_s.unwrap() - expected).abs() < 1.5e-3);

        let (chatter, r) = limited_trace(0.147, 1e-3);
        let m = sweep_metrics(&chatter, &r, Some(&limits));
        // RMS of a sine is a / sqrt(2); the 27-sample moving average leaves up to 2 samples of
        // a 5-sample period in the mean, hence 10%.
        let rms = 1e-3 / 2.0_f64.sqrt();
        assert!(
            (m.vibration_rad - rms).abs() < 0.1 * rms,
            "{}",
            m.vibration_rad
        );

        // A chatter wider than the band: never settles.
        let (loud, r) = limited_trace(0.147, 6e-3);
        assert_eq!(
            sweep_metrics(&loud, &r, Some(&limits)).settling_final_s,
            None
        );
    }

    #[test]
    fn the_grid_runs_pd_first_then_the_last_axis_fastest_and_seeds_innermost() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
        let text = r#"
name = "g"
scenarios = ["step"]
seeds = [7, 8]
[axes]
temperature = [0.1, 1.0]
rollouts = [10, 20]
"#;
        let s = Sweep::parse(text, "g.toml", &SweepOverrides::default(), &dir).unwrap();
        let key: Vec<String> = s
            .points()
            .iter()
            .map(|p| match &p.kind {
                PointKind::Pd => "pd".to_string(),
                PointKind::Mppi(m) => format!("{} {} {}", m.temperature, m.rollouts, m.seed),
            })
            .collect();
        assert_eq!(
            key,
            [
                "pd", "0.1 10 7", "0.1 10 8", "0.1 20 7", "0.1 20 8", "1 10 7", "1 10 8", "1 20 7",
                "1 20 8"
            ]
        );
        for p in s.points() {
            if let PointKind::Mppi(m) = p.kind {
                assert!(
                    m.deadline_s.is_infinite(),
                    "results must not depend on load"
                );
            }
        }
        let mut other = s.clone();
        other.scenarios[0].scenario.mppi.kp += 1.0;
        assert_ne!(
            s.grid_hash(),
            other.grid_hash(),
            "the hash sees every setting"
        );
        let mut other = s.clone();
        other.scenarios[0].scenario.mppi.sampling = Sampling::Independent;
        assert_ne!(s.grid_hash(), other.grid_hash(), "and the sampling scheme");
    }

    #[test]
    fn sampling_values_are_names_outside_and_indices_inside() {
        let a = Axis::Sampling;
        assert!(a.is_categorical() && !a.is_count());
        assert_eq!(Axis::ALL.last(), Some(&a), "varies fastest");
        assert_eq!(Axis::from_name("sampling"), Some(a));
        for (i, scheme) in SAMPLING_SCHEMES.into_iter().enumerate() {
            let name = sampling_name(scheme);
            // The names are the scenario files' (serde's) spelling.
            let parsed: MppiSettings = toml::from_str(&format!("sampling = \"{name}\"")).unwrap();
            assert_eq!(parsed.sampling, scheme);
            assert_eq!(a.parse_value(name), Ok(i as f64));
            assert_eq!(a.value_label(i as f64), name);
            let mut s = MppiSettings::default();
            a.apply(&mut s, i as f64);
            assert_eq!(s.sampling, scheme);
            assert_eq!(a.cell(&s), name);
        }
        assert_eq!(MppiSettings::default().sampling, SAMPLING_SCHEMES[0]);
        let err = a.parse_value("0").unwrap_err();
        assert!(err.contains("antithetic, independent"), "{err}");
        assert_eq!(a.value_name(2.0), None);
        assert_eq!(a.value_name(0.5), None);
        // Numeric axes are unchanged.
        assert_eq!(Axis::Rollouts.parse_value("200"), Ok(200.0));
        assert_eq!(Axis::Rollouts.value_label(200.0), "200");
        assert_eq!(Axis::Temperature.value_label(0.3), "0.3");
        assert_eq!(Axis::Temperature.value_names(), None);
    }
}
