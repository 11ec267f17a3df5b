//! Where a study reads its inputs and writes its results, the fresh run of a sweep file into
//! `<results>/sweep/<name>/` that `reproduce` and the sampling study share, and the run of one
//! committed scenario file into its results folder (`reproduce`'s paper scenarios and the
//! fault study).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::plant::Plant;
use crate::sim::episode::Pacing;
use crate::sim::experiment::{self, ScenarioRun};
use crate::sim::reference::Reference;
use crate::sim::scenario::Scenario;
use crate::sim::spread::{Spread, seed_spread};
use crate::study::figures::write_scenario_outputs;
use crate::study::sweep::{self, Sweep, SweepOverrides};

/// Where things are.
#[derive(Debug, Clone)]
pub struct Paths {
    /// The MJCF model.
    pub model: PathBuf,
    /// The network weights.
    pub weights: PathBuf,
    /// The scenarios folder.
    pub scenarios: PathBuf,
    /// The results root.
    pub results: PathBuf,
}

/// The `*.toml` files directly in `dir`, in name order (the scenarios a study runs).
///
/// # Errors
/// If `dir` cannot be read.
pub fn toml_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

/// What a study records of a committed sweep's run: the file, its runs, the worker threads
/// (where the study records them) and the wall time. Each study keeps it flattened into its
/// own record, so its `summary.json` member keeps these keys at the top.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepRecord {
    /// The sweep file.
    pub file: PathBuf,
    /// Runs in the grid.
    pub grid_points: usize,
    /// Worker threads (recorded by the studies that show them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Wall time of the sweep, s (measured).
    pub seconds: f64,
}

/// A committed sweep run afresh: the checked sweep, its outcome (rows' summary over seeds)
/// and its record.
pub struct CommittedSweep {
    /// The sweep as read.
    pub sweep: Sweep,
    /// What the run gave.
    pub outcome: sweep::SweepOutcome,
    /// What the study records of it.
    pub record: SweepRecord,
}

impl CommittedSweep {
    /// The groups of `controller` in `scenario`, in grid order.
    pub fn groups<'a>(
        &'a self,
        scenario: &'a str,
        controller: &'a str,
    ) -> impl Iterator<Item = &'a sweep::Group> + 'a {
        self.outcome
            .summary
            .iter()
            .filter(move |g| g.scenario == scenario && g.controller == controller)
    }
}

/// Runs the sweep file `file` (relative to the scenarios folder) from scratch into
/// `<results>/sweep/<name>/` ([`run_sweep_fresh`]); None when the scenarios folder has no
/// such file (a study that is not part of this reproduction).
///
/// # Errors
/// A bad sweep file, a failed run or write.
pub fn run_committed_sweep(paths: &Paths, file: &str) -> anyhow::Result<Option<CommittedSweep>> {
    let file = paths.scenarios.join(file);
    if !file.is_file() {
        return Ok(None);
    }
    let (sweep, outcome) = run_sweep_fresh(paths, &file)?;
    let record = SweepRecord {
        file,
        grid_points: outcome.grid_points,
        threads: None,
        seconds: outcome.seconds,
    };
    Ok(Some(CommittedSweep {
        sweep,
        outcome,
        record,
    }))
}

/// Runs the sweep file `file` from scratch into `<results>/sweep/<name>/`, with the model and
/// weights of `paths`.
///
/// # Errors
/// A bad sweep file, a failed run or write.
pub fn run_sweep_fresh(paths: &Paths, file: &Path) -> anyhow::Result<(Sweep, sweep::SweepOutcome)> {
    let sweep = Sweep::load(Some(file), &SweepOverrides::default(), &paths.scenarios)?;
    let opts = sweep::RunOptions {
        model: paths.model.clone(),
        weights: paths.weights.clone(),
        out_dir: paths.results.join("sweep").join(&sweep.name),
        fresh: true,
        ..sweep::RunOptions::new(&sweep.name)
    };
    let outcome = sweep::run(&sweep, &opts, &mut |_| {})?;
    Ok((sweep, outcome))
}

/// Runs scenario `file` (loaded as `scenario`, `reference`) as fast as it goes, with the
/// committed network where it names no weights, then its spread over `spread_seeds` seeds
/// ([`seed_spread`]; fewer than 2: none), and writes its outputs under `root`. Returns the
/// run, its spread and the spread's wall time, s.
///
/// # Errors
/// A failed run or write.
pub fn run_committed_scenario(
    plant: &mut Plant,
    mut scenario: Scenario,
    reference: Reference,
    file: &Path,
    paths: &Paths,
    root: &Path,
    spread_seeds: usize,
) -> anyhow::Result<(ScenarioRun, Option<Spread>, f64)> {
    scenario
        .weights
        .get_or_insert_with(|| paths.weights.clone());
    let run = experiment::run_scenario(plant, scenario, reference, file, Pacing::AsFastAsPossible)?;
    let start = Instant::now();
    let spread = seed_spread(plant, &run, spread_seeds)?;
    let seconds = start.elapsed().as_secs_f64();
    write_scenario_outputs(root, &run, spread.as_ref(), &[])?;
    Ok((run, spread, seconds))
}
