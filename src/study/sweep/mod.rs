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
//! controllers = ["mppi", "pd"]       # optional: which of the scenarios' controllers run
//!
//! [axes.mppi]                        # the controller (by name) and its settings; lists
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
//! The axes are settings by path, `controller.setting`: `[axes.mppi]` varies the settings of
//! the scenarios' controller named `mppi` ([`Sweep::target`]; one controller per sweep), and
//! `--set mppi.temperature=0.1,1` names them on the command line. Which settings can be swept,
//! their symbols and their values come from that controller's kind in the registry: its
//! fields' descriptors marked sweepable ([`ControllerKind::fields`](crate::control::kind::ControllerKind::fields), [`crate::settings::Field::sweep`];
//! [`Axis`] is one of them). Every value is read once, typed, and checked against the field's
//! range when the file is read, and by the kind's rules when the grid is built. The scenarios'
//! other controllers are the baselines: each runs once (once per seed if it draws random
//! numbers) beside the swept one.
//!
//! The scenarios' own settings can be axes too ([`VariantAxis`]): keys of the `[plant]` table
//! by path (`[axes.plant.sensor] encoder_bits = [10, 12, 14]`) and the mapping
//! (`[axes.scenario] mapping = ["network", "exact"]`). Each base scenario then runs once per
//! combination of their values (the first slowest), every controller of it at each; the rows
//! get a column per such axis, and the figures and `robustness.md` show where each controller
//! fails a bound ([`boundaries`], [`robustness_figures`]).
//!
//! MPPI's axes are `temperature`, `rollouts`, `horizon`, `exploration_variance`,
//! `control_weight` (both actuators), `tracking_weight`, `limit_penalty`, `kp` and `kd`, and
//! the categorical `sampling` (`"antithetic"` pairs or `"independent"` draws); PD's are `kp`
//! and `kd` (both joints). Every axis value is a typed [`crate::settings::Value`] (a real, a
//! count, a pair, a name): the names are what a sweep file and `--set` take and what the CSV
//! cells, the plot labels and the messages show ([`Axis::parse_value`], [`Axis::value_label`]);
//! a plot places a categorical value at the index of its name ([`Axis::position`]).
//! `sampling` is last in MPPI's list, so it varies fastest and the two schemes of a setting
//! sit in adjacent rows.
//!
//! The grid is, per scenario in file order, the baselines (PD once: it has no random draw) and
//! then every combination of the axes (in the kind's order, the last fastest) times every
//! seed. A grid point's run is fully determined by (scenario, settings, seed): the wall-clock
//! deadline is not enforced, so a loaded machine computes the same rollouts as an idle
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
//! `plot.axes`, or the first two swept in the kind's order) with one panel per scenario and
//! combination of the other swept axes (titled e.g. "sampling = independent"), or lines over
//! the one swept axis. A categorical axis has no scale to draw a line over: when `sampling`
//! is the only swept axis the plot is a one-row heatmap, a cell per scheme.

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

mod axes;
mod file;
pub use file::shorten;
mod grid;
mod metrics;
mod plant_axes;
mod plots;
mod provenance;
mod rows;
mod run;
mod shards;
mod summary;
#[cfg(test)]
mod tests;

pub use axes::*;
pub use file::*;
pub use grid::*;
pub use metrics::*;
pub use plant_axes::*;
pub use plots::*;
pub use provenance::*;
pub use rows::*;
pub use run::*;
pub use shards::MergeOutcome;
pub use summary::*;
