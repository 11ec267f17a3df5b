//! Running a grid (in parallel, resumable, by shard) and merging the shards' files.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::mapping::Mapping;
use crate::plant::{Plant, PlantError};
use crate::report::output::write_atomic;
use crate::sim::episode::Pacing;
use crate::sim::experiment::{self, DEFAULT_WEIGHTS, Experiment, Setup};
use crate::sim::metrics::{RunMetrics, evaluate};

use super::file::{LARGE_GRID_POINTS, LONG_SWEEP_S, Sweep, SweepError};
use super::grid::{GridInputs, Point, Shard};
use super::metrics::{SweepMetrics, sweep_metrics};
use super::plant_axes::{boundaries, boundaries_markdown};
use super::plots::write_plots;
use super::provenance::{self, SweepProvenance};
use super::rows::{
    KEY_COLUMNS, MEASURED_COLUMNS, check_existing, check_holds, columns, cost, failed_cells,
    point_cells, read_csv, result_cells, with_check, write_csv,
};
use super::shards::{self, MergeOutcome};
use super::summary::{Group, summarise, write_summary_csv};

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
    /// Run a grid over [`LARGE_GRID_POINTS`] runs or [`LONG_SWEEP_S`] of estimated work
    /// (without it such a sweep is refused, with the estimate).
    pub yes: bool,
}

impl RunOptions {
    /// Defaults: the shipped model and weights, `runs/sweep/<name>/` (the committed
    /// `results/sweep/` is `reproduce`'s), every core, resume.
    pub fn new(name: &str) -> Self {
        Self {
            model: PathBuf::from(crate::plant::DEFAULT_MODEL),
            weights: PathBuf::from(DEFAULT_WEIGHTS),
            out_dir: Path::new("runs/sweep").join(name),
            shard: None,
            jobs: 0,
            fresh: false,
            yes: false,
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
    /// The estimated wall time of the runs on the threads used, s (the figures come after):
    /// the time a sweep is refused for without `--yes`, and what `sweep` prints before it
    /// runs.
    pub estimate_s: f64,
    /// Worker threads.
    pub threads: usize,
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
pub(super) fn run_point(
    plant: &mut Plant,
    sweep: &Sweep,
    mapping: &Arc<dyn Mapping>,
    p: &Point,
) -> anyhow::Result<(RunMetrics, SweepMetrics)> {
    let sc = &sweep.scenarios[p.scenario];
    let scenario = &sc.scenario;
    // Offline: the deadline is off, so a loaded machine computes the same rollouts.
    let setup = Setup {
        seed: p.seed.unwrap_or(scenario.seed),
        enforce_deadline: false,
    };
    let mut experiment = Experiment::prepare(plant, scenario, mapping, setup)?;
    let mut controller = experiment.controller(&p.controller)?;
    let episode = Experiment::episode(scenario, &sc.reference, Pacing::AsFastAsPossible);
    let trace = experiment
        .rig
        .run(controller.as_mut(), &p.controller.name, &episode)?;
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
    // One sweep per folder: a second one into the same --out would replace this one's grid.
    let _lock = crate::report::lock::DirLock::acquire(&opts.out_dir)?;
    let mappings = checked_mappings(sweep, opts)?;
    let inputs = GridInputs::read(sweep, &opts.model, &opts.weights)?;

    let points = sweep.points();
    let grid = sweep.grid_hash(&inputs);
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
    let header = sweep.columns();
    let mut rows = if csv_path.exists() && !opts.fresh {
        provenance::check_inputs(&csv_path, &inputs)?;
        let (h, r) = read_csv(&csv_path)?;
        check_existing(sweep, &csv_path, &h, r, &keys)?
    } else {
        BTreeMap::new()
    };
    let skipped = rows.len();
    let mut pending: Vec<&Point> = mine
        .iter()
        .copied()
        .filter(|p| !rows.contains_key(&p.index))
        .collect();
    // Each point's cost once (it reads the point's settings table).
    let costs: BTreeMap<usize, f64> = pending.iter().map(|p| (p.index, cost(sweep, p))).collect();
    // Longest first: the last runs to finish are then short, and the threads end together.
    pending.sort_by(|a, b| costs[&b.index].total_cmp(&costs[&a.index]));
    let work_total: f64 = costs.values().sum();
    let threads = if opts.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.jobs
    }
    .min(pending.len().max(1));

    // Per tick ~4 us of plant and mapping plus ~0.09 us per rollout step (`cost`).
    let estimate_s = work_total * 1e-6 / threads as f64;
    if !opts.yes && (pending.len() > LARGE_GRID_POINTS || estimate_s > LONG_SWEEP_S) {
        anyhow::bail!(
            "this grid is {} runs, about {} on {threads} threads; pass --yes to run it",
            pending.len(),
            duration_words(estimate_s)
        );
    }
    provenance::write(
        &csv_path,
        &SweepProvenance::new(sweep, &grid, total, &inputs),
    )?;
    let mut state = SweepProgress {
        done: 0,
        total: pending.len(),
        work_done: 0.0,
        work_total,
        estimate_s,
        threads,
    };
    progress(&state);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let mut failure: Option<anyhow::Error> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<WorkerResult>();
        for _ in 0..threads {
            let tx = tx.clone();
            let (pending, next, stop, mappings) = (&pending, &next, &stop, &mappings);
            let model = &opts.model;
            scope.spawn(move || work(model, sweep, pending, mappings, threads, (next, stop), &tx));
        }
        drop(tx);
        let mut last_write = Instant::now();
        for (i, result) in rx {
            match result {
                Ok(cells) => {
                    let p = pending[i];
                    let mut row = keys[&p.index].clone();
                    row.extend(cells);
                    rows.insert(p.index, with_check(row));
                    state.done += 1;
                    state.work_done += costs[&p.index];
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
                        |p| point_label(sweep, p),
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

    let (summary, written) = if opts.shard.is_none() {
        let all: Vec<Vec<String>> = rows.into_values().collect();
        whole_grid_files(sweep, &opts.out_dir, &all)?
    } else {
        (Vec::new(), Vec::new())
    };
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

/// A grid point for a message: "grid point 3 (step mppi seed 1)", "... (step pd, no seed)".
pub(super) fn point_label(sweep: &Sweep, p: &Point) -> String {
    let seed = p
        .seed()
        .map_or_else(|| ", no seed".to_string(), |s| format!(" seed {s}"));
    format!(
        "grid point {} ({} {}{seed})",
        p.index,
        sweep.scenarios[p.scenario].scenario.name,
        p.controller_name()
    )
}

/// Checks every scenario of the sweep against the model ([`Experiment::check`]) and loads
/// each one's mapping (its weights, or the options'), once for all its runs.
fn checked_mappings(sweep: &Sweep, opts: &RunOptions) -> anyhow::Result<Vec<Arc<dyn Mapping>>> {
    let mut probe = Plant::load(&opts.model)?;
    let mut mappings = Vec::new();
    for sc in &sweep.scenarios {
        let geometry = Experiment::check(&mut probe, &sc.scenario, &sc.reference, &sc.path)?;
        mappings.push(experiment::scenario_mapping(
            &sc.scenario,
            &opts.weights,
            &geometry,
        )?);
    }
    Ok(mappings)
}

/// A worker's result: the index into the pending points (`usize::MAX`: the worker could not
/// load the model) and the row's result cells.
type WorkerResult = (usize, anyhow::Result<Vec<String>>);

/// One worker thread: its own plant, the next pending point until none is left or `stop`
/// is set (`next` counts the claimed points), each result sent on `tx`.
fn work(
    model: &Path,
    sweep: &Sweep,
    pending: &[&Point],
    mappings: &[Arc<dyn Mapping>],
    threads: usize,
    (next, stop): (&AtomicUsize, &AtomicBool),
    tx: &mpsc::Sender<WorkerResult>,
) {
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
        let result = match run_point(&mut plant, sweep, &mappings[p.scenario], p) {
            Ok((m, x)) => Ok(result_cells(&m, &x, threads)),
            // A point whose simulation diverges is a finding, not a failure of
            // the sweep: recorded as such, with no numbers.
            Err(e)
                if matches!(
                    e.downcast_ref::<PlantError>(),
                    Some(PlantError::Diverged { .. })
                ) =>
            {
                Ok(failed_cells(format!("diverged: {e}"), threads))
            }
            Err(e) => Err(e),
        };
        if tx.send((i, result)).is_err() {
            break;
        }
    }
}

/// A whole grid's files beside the result file: `summary.csv`, the plots and, with failure
/// boundaries, `robustness.md`. Returns the summary and the files written.
fn whole_grid_files(
    sweep: &Sweep,
    out_dir: &Path,
    all: &[Vec<String>],
) -> anyhow::Result<(Vec<Group>, Vec<PathBuf>)> {
    let mut written = Vec::new();
    let plant = sweep.variant_columns();
    let summary = summarise(sweep.kind, &plant, all)?;
    let path = out_dir.join("summary.csv");
    write_summary_csv(sweep.kind, &plant, &path, &summary)?;
    written.push(path);
    written.extend(write_plots(sweep, &summary, out_dir)?);
    let bounds = boundaries(sweep, &summary);
    let path = out_dir.join("robustness.md");
    if bounds.is_empty() {
        // An earlier grid's table must not stay beside this one's rows.
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                anyhow::bail!("cannot remove the stale {}: {e}", path.display())
            }
            _ => {}
        }
    } else {
        let text = format!(
            "# {}: where each controller fails

{}
{}",
            sweep.name,
            sweep.description,
            boundaries_markdown(sweep, &bounds)
        );
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok((summary, written))
}

/// Joins shard files into one result file (sorted by index), identical to a single run's file
/// apart from the [`MEASURED_COLUMNS`]. Refuses files of another version (columns), of
/// different grids (the `grid` hash or size), conflicting duplicates and missing points, and
/// a shard's timing file that times other points than the shard holds; skips timing files
/// given beside their shards (`shard-*.csv`). Returns the number of rows written and notes
/// for people (a skipped timing file, a shard without one).
///
/// # Errors
/// [`SweepError::Mismatch`] naming the file and the problem; nothing is written then.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<MergeOutcome, SweepError> {
    let (inputs, mut notes) = shards::shard_files(inputs)?;
    let inputs = inputs.as_slice();
    // The columns of the first file, if they are a sweep file's for some registered kind
    // (with the scenario axes' columns between the key and the kind's settings); every other
    // file must have the same.
    let want: Vec<String> = match inputs.first() {
        Some(path) => {
            let (header, _) = read_csv(path)?;
            crate::control::registry::kinds()
                .into_iter()
                .filter_map(crate::control::registry::lookup)
                .find_map(|k| {
                    let plain = columns(k, &[]);
                    let tail = &plain[KEY_COLUMNS.len()..];
                    let n = header.len().checked_sub(plain.len())?;
                    let axes = header
                        .get(KEY_COLUMNS.len()..KEY_COLUMNS.len() + n)?
                        .to_vec();
                    let want = columns(k, &axes);
                    (want == header && header.ends_with(tail)).then_some(want)
                })
                .unwrap_or_default()
        }
        None => Vec::new(),
    };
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
        if std::fs::metadata(path).is_ok_and(|m| m.len() == 0) {
            return Err(mismatch(
                "the file is empty (no header, no rows), not a shard as a sweep writes it (a \
                 shard of no grid point still has its header): was its job killed before it \
                 wrote? Run that shard again"
                    .into(),
            ));
        }
        let (header, file_rows) = read_csv(path)?;
        if want.is_empty() {
            return Err(mismatch(
                "its columns are not a sweep file's of this version".into(),
            ));
        }
        if header != want {
            return Err(mismatch(
                "its columns differ from the first file's (another controller kind's settings, \
                 or another version)"
                    .into(),
            ));
        }
        notes.extend(shards::check_timing(path, &file_rows)?);
        for row in file_rows {
            let points: usize = row[1]
                .parse()
                .map_err(|_| mismatch(format!("grid_points '{}' is not a number", row[1])))?;
            let index: usize = row[2]
                .parse()
                .map_err(|_| mismatch(format!("index '{}' is not a number", row[2])))?;
            if !check_holds(&row) {
                return Err(mismatch(format!(
                    "row {index} does not match its check: a cell (a setting or a result) was changed after the sweep wrote it"
                )));
            }
            match &first {
                None => first = Some((path.clone(), row[0].clone(), points)),
                Some((p0, g0, n0)) => {
                    if *g0 != row[0] || *n0 != points {
                        let why = provenance::explain(p0, path)
                            .map_or_else(String::new, |w| format!(" ({w})"));
                        return Err(mismatch(format!(
                            "mismatched grids: this file is grid {} of {points} points, {} is grid {g0} of {n0} points{why}",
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
    provenance::write_merged(inputs, out)?;
    Ok(MergeOutcome {
        rows: rows.len(),
        notes,
    })
}

/// A duration in the largest unit that keeps it readable ("about 3 hours").
pub fn duration_words(seconds: f64) -> String {
    match seconds {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} minutes", s / 60.0),
        s if s < 172_800.0 => format!("{:.0} hours", s / 3600.0),
        s => format!("{:.0} days", s / 86_400.0),
    }
}
