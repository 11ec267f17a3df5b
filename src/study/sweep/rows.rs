//! One CSV row per run: its columns, the row of a finished run, and reading and writing the result files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::control::kind::ControllerKind;
use crate::report::output::write_atomic_with;
use crate::sim::metrics::{JointMetrics, RunMetrics};

use super::axes::{Axis, num, opt_num};
use super::file::{Sweep, SweepError};
use super::grid::Point;
use super::metrics::SweepMetrics;

/// The columns that say which run a row is (before the metrics).
pub(super) const KEY_COLUMNS: [&str; 8] = [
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
pub(super) const JOINT_COLUMNS: [&str; 16] = [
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

pub(super) const RUN_METRICS: [&str; 13] = [
    "settling_time_s",
    "overshoot_rad",
    "steady_state_error_rad",
    "rmse_rad",
    "rmse_feasible_rad",
    "max_violation_rad",
    "time_beyond_limit_s",
    "timeouts",
    "loop_closure_error_m",
    "settling_feasible_s",
    "overshoot_feasible_rad",
    "violation_standing_rad",
    "violation_oscillation_rad",
];

pub(super) const EXTRA_METRICS: [&str; 6] = [
    "settling_final_s",
    "steady_state_error_feasible_rad",
    "vibration_rad",
    "velocity_rms_rad_s",
    "fallback_ticks",
    "saturated_ticks",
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

/// Every column of a sweep CSV whose swept controller is of `kind`, in order: key, the plant
/// axes (`plant.<path>`, none without plant axes), the kind's sweepable settings, metrics,
/// measured.
pub fn columns(kind: &'static ControllerKind, plant: &[String]) -> Vec<String> {
    let mut c: Vec<String> = KEY_COLUMNS.iter().map(|s| s.to_string()).collect();
    c.extend(plant.iter().cloned());
    c.extend(Axis::all(kind).iter().map(|a| a.name().to_string()));
    let stats = stat_columns();
    let measured = stats.len() - (MEASURED_COLUMNS.len() - 1);
    c.extend(stats[..measured].iter().map(|s| s.to_string()));
    c.push(STATUS_COLUMN.into());
    c.push(CHECK_COLUMN.into());
    c.extend(stats[measured..].iter().map(|s| s.to_string()));
    c.push("threads".into());
    c
}

/// The column that says whether a run gave a result: `ok`; `degraded: ...` (its controller
/// ran a fallback on more than [`crate::sim::metrics::DEGRADED_SHARE`] of the ticks: the
/// numbers are the fallback's, and the run never counts as a sweep's best); or
/// `diverged: ...` (the simulation left the valid states; its metric cells are then empty,
/// not numbers).
pub const STATUS_COLUMN: &str = "status";

/// The column after a row's deterministic cells that holds their checksum ([`row_check`]):
/// a row edited after it was written (a setting, a metric) no longer matches it, and resuming
/// or merging refuses it.
pub const CHECK_COLUMN: &str = "check";

/// The checksum of a row's deterministic cells: 64-bit FNV-1a over the cells, each ended by
/// a unit separator, as 16 hex digits.
pub fn row_check(cells: &[String]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for cell in cells {
        for b in cell.bytes().chain(std::iter::once(0x1f)) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// A row of key and result cells (measured last) with its [`CHECK_COLUMN`] put in before
/// the measured cells.
pub(super) fn with_check(mut row: Vec<String>) -> Vec<String> {
    let at = row.len() - MEASURED_COLUMNS.len();
    let check = row_check(&row[..at]);
    row.insert(at, check);
    row
}

/// Whether a whole row (as [`read_csv`] gives it) still matches its check.
pub(super) fn check_holds(row: &[String]) -> bool {
    let at = row.len().saturating_sub(MEASURED_COLUMNS.len() + 1);
    row.len() > MEASURED_COLUMNS.len() && row_check(&row[..at]) == row[at]
}

/// The numeric result columns (metrics and compute time), which the summary averages.
pub fn stat_columns() -> Vec<&'static str> {
    let mut c: Vec<&'static str> = RUN_METRICS.to_vec();
    c.extend(JOINT_COLUMNS);
    c.extend(EXTRA_METRICS);
    c.extend(&MEASURED_COLUMNS[..5]);
    c
}

pub(super) fn joint_cells(m: &JointMetrics) -> [String; 8] {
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
pub(super) fn point_cells(sweep: &Sweep, grid: &str, total: usize, p: &Point) -> Vec<String> {
    let sc = &sweep.scenarios[p.scenario];
    let mut c = vec![
        grid.to_string(),
        total.to_string(),
        p.index.to_string(),
        sc.scenario.name.clone(),
        p.controller_name().to_string(),
        p.seed().map_or_else(String::new, |s| s.to_string()),
        num(sc.scenario.duration_s),
        num(sc.reference.event_time()),
    ];
    c.extend(sc.variant_cells.iter().cloned());
    let settings = p.swept_settings();
    for a in Axis::all(sweep.kind) {
        c.push(settings.map_or_else(String::new, |s| a.cell(s)));
    }
    c
}

pub(super) fn result_cells(m: &RunMetrics, x: &SweepMetrics, threads: usize) -> Vec<String> {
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
        opt_num(m.settling_feasible_s),
        opt_num(m.overshoot_feasible_rad),
        num(m.violation_standing_rad),
        num(m.violation_oscillation_rad),
    ];
    c.extend(joint_cells(&m.pitch));
    c.extend(joint_cells(&m.roll));
    c.extend([
        opt_num(x.settling_final_s),
        num(x.steady_state_error_feasible_rad),
        num(x.vibration_rad),
        num(x.velocity_rms_rad_s),
        m.health.fallback_ticks.to_string(),
        m.health.saturated_ticks.to_string(),
        m.health
            .reason()
            .map_or_else(|| "ok".to_string(), |why| format!("degraded: {why}")),
        num(m.compute_ms_mean),
        num(m.compute_ms_median),
        num(m.compute_ms_p99),
        num(m.compute_ms_max),
        m.ticks_over_1ms.to_string(),
        threads.to_string(),
    ]);
    c
}

/// The result cells of a run that gave no result: every metric and measured cell empty, the
/// status the reason.
pub(super) fn failed_cells(reason: String, threads: usize) -> Vec<String> {
    let metrics = RUN_METRICS.len() + JOINT_COLUMNS.len() + EXTRA_METRICS.len();
    let mut c = vec![String::new(); metrics];
    c.push(reason);
    c.extend(std::iter::repeat_n(
        String::new(),
        MEASURED_COLUMNS.len() - 1,
    ));
    c.push(threads.to_string());
    c
}

/// A relative cost of a point, for ordering work (longest first) and for the time estimate.
pub(super) fn cost(sweep: &Sweep, p: &Point) -> f64 {
    let ticks = sweep.scenarios[p.scenario].scenario.duration_s * 1000.0;
    // Per tick: the plant step and mapping (~4 us), plus ~0.09 us per rollout step of a
    // sampling controller (its effective `rollouts` and `horizon`, MPPI's defaults otherwise).
    let count = |key: &str| match p.controller.get(key) {
        Some(crate::settings::Value::Count(n)) => Some(n),
        _ => None,
    };
    match (count("rollouts"), count("horizon")) {
        (Some(n), Some(t)) => ticks * (4.0 + 0.09 * (n * t) as f64),
        // The MPC's QP per tick grows as H^2: 431 us at H 10 (docs/speed.md); 0.83, 3.07 and
        // 11.3 ms at H 5, 10, 20 on one loaded 2-CPU machine. Counted as 4 us per tick it was
        // underestimated 100-fold.
        (None, Some(h)) if p.controller.kind.kind == "mpc" => ticks * (4.0 + 4.5 * (h * h) as f64),
        _ => ticks * 4.0,
    }
}

/// The file that holds a sweep CSV's measured columns ([`MEASURED_COLUMNS`], the last
/// columns of a row), keyed by the grid's identity and the grid index ([`TIMING_KEYS`]):
/// `sweep.csv` -> `sweep.timing.csv`. The CSV itself then holds only what the seeds decide,
/// the same bytes on every run.
pub fn timing_path(path: &Path) -> PathBuf {
    path.with_extension("timing.csv")
}

/// The columns before the measured ones in a timing file: the grid's identity (the `grid`
/// hash of the rows it times, so that a timing file of another grid of the same size is not
/// joined by index) and the grid index. An older timing file has the index alone.
pub const TIMING_KEYS: [&str; 2] = ["grid", "index"];

/// A timing file's key columns, from its header: the grid's identity and the index, or the
/// index alone (an older file's); `None` for other columns.
pub(super) fn timing_keys(header: &[String]) -> Option<usize> {
    let measured = |from: usize| header.get(from..).is_some_and(|m| m == MEASURED_COLUMNS);
    if header.len() == TIMING_KEYS.len() + MEASURED_COLUMNS.len()
        && header[..TIMING_KEYS.len()] == TIMING_KEYS
        && measured(TIMING_KEYS.len())
    {
        Some(TIMING_KEYS.len())
    } else if header.len() == 1 + MEASURED_COLUMNS.len() && header[0] == "index" && measured(1) {
        Some(1)
    } else {
        None
    }
}

/// Writes rows of [`Sweep::columns`] (whose last columns are the measured ones) as two files:
/// `path` without the measured columns and [`timing_path`] with the grid, the index and those.
pub(super) fn write_csv(
    path: &Path,
    header: &[String],
    rows: &BTreeMap<usize, Vec<String>>,
) -> anyhow::Result<()> {
    let split = header.len() - MEASURED_COLUMNS.len();
    anyhow::ensure!(
        header[split..] == MEASURED_COLUMNS,
        "a sweep row ends with the measured columns"
    );
    write_atomic_with(&timing_path(path), |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(TIMING_KEYS.iter().chain(&MEASURED_COLUMNS))?;
        for row in rows.values() {
            csv.write_record([&row[0], &row[2]].into_iter().chain(&row[split..]))?;
        }
        csv.flush()
    })?;
    write_atomic_with(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(&header[..split])?;
        for row in rows.values() {
            csv.write_record(&row[..split])?;
        }
        csv.flush()
    })?;
    Ok(())
}

fn read_records(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), SweepError> {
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

/// Reads a sweep CSV: its header and rows, whole: the measured columns joined back from its
/// [`timing_path`] by the grid's identity and index (empty cells for rows it lacks, rows of
/// another grid, or without that file; an older timing file without the grid column is
/// joined by the index). A file that holds its measured columns itself (an older sweep's) is
/// read as it is.
///
/// # Errors
/// [`SweepError::Io`] or [`SweepError::Csv`], also for a timing file of other columns.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), SweepError> {
    let (mut header, mut rows) = read_records(path)?;
    let m = MEASURED_COLUMNS.len();
    if header.len() >= m && header[header.len() - m..] == MEASURED_COLUMNS {
        return Ok((header, rows));
    }
    let timing = timing_path(path);
    // Keyed by (grid, index); an older file's by (None, index).
    let mut measured: BTreeMap<(Option<String>, String), Vec<String>> = BTreeMap::new();
    if timing.is_file() {
        let (h, r) = read_records(&timing)?;
        let Some(keys) = timing_keys(&h) else {
            return Err(SweepError::Csv {
                path: timing,
                message: format!(
                    "expected the columns {}, {}",
                    TIMING_KEYS.join(", "),
                    MEASURED_COLUMNS.join(", ")
                ),
            });
        };
        for mut row in r {
            let cells = row.split_off(keys);
            let index = row.pop().unwrap_or_default();
            measured.insert((row.pop(), index), cells);
        }
    }
    header.extend(MEASURED_COLUMNS.iter().map(|c| c.to_string()));
    for row in &mut rows {
        let (grid, index) = (
            row.first().cloned(),
            row.get(2).cloned().unwrap_or_default(),
        );
        let cells = measured
            .get(&(grid, index.clone()))
            .or_else(|| measured.get(&(None, index)))
            .cloned()
            .unwrap_or_else(|| vec![String::new(); m]);
        row.extend(cells);
    }
    Ok((header, rows))
}

/// Checks rows of a file against the grid and returns them by index.
pub(super) fn check_existing(
    sweep: &Sweep,
    path: &Path,
    header: &[String],
    rows: Vec<Vec<String>>,
    expected: &BTreeMap<usize, Vec<String>>,
) -> Result<BTreeMap<usize, Vec<String>>, SweepError> {
    let mismatch = |message: String| SweepError::Mismatch {
        path: path.to_path_buf(),
        message,
    };
    let want = sweep.columns();
    if header != want.as_slice() {
        return Err(mismatch(format!(
            "its columns differ from this sweep's ({} vs {}): it was written by a sweep of another controller kind or by another version; move it away or pass --fresh",
            header.len(),
            want.len()
        )));
    }
    let n_key = KEY_COLUMNS.len() + sweep.variant_axes.len() + Axis::all(sweep.kind).len();
    let mut done = BTreeMap::new();
    for row in rows {
        let index: usize = row[2]
            .parse()
            .map_err(|_| mismatch(format!("index '{}' is not a number", row[2])))?;
        if !check_holds(&row) {
            return Err(mismatch(format!(
                "row {index} does not match its check: a cell was changed after the sweep wrote it; move the file away or pass --fresh"
            )));
        }
        let Some(key) = expected.get(&index) else {
            return Err(mismatch(format!(
                "row with index {index} is not a point of this sweep (grid {} of {} points in the file, {} here): another grid; move it away or pass --fresh",
                row[0],
                row[1],
                want_grid(expected)
            )));
        };
        if row[..n_key] != key[..] {
            let column = (0..n_key)
                .find(|&i| row[i] != key[i])
                .map_or("?", |i| header[i].as_str());
            let i = header.iter().position(|h| h == column).unwrap_or(0);
            return Err(mismatch(format!(
                "row {index} was made by another grid: its {column} is '{}', this sweep's '{}' (file: grid {}, {} points, {} {} seed '{}'; this sweep: grid {}): move it away or pass --fresh",
                row[i], key[i], row[0], row[1], row[3], row[4], row[5], key[0]
            )));
        }
        done.insert(index, row);
    }
    Ok(done)
}

pub(super) fn want_grid(expected: &BTreeMap<usize, Vec<String>>) -> String {
    expected
        .values()
        .next()
        .map_or_else(String::new, |k| format!("{} of {} points", k[0], k[1]))
}
