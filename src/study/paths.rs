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
use crate::sim::spread::seed_spread;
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
/// run and the wall time of its spread, s.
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
) -> anyhow::Result<(ScenarioRun, f64)> {
    scenario
        .weights
        .get_or_insert_with(|| paths.weights.clone());
    let run = experiment::run_scenario(plant, scenario, reference, file, Pacing::AsFastAsPossible)?;
    let start = Instant::now();
    let spread = seed_spread(plant, &run, spread_seeds)?;
    let seconds = start.elapsed().as_secs_f64();
    write_scenario_outputs(root, &run, spread.as_ref(), &[])?;
    Ok((run, seconds))
}
