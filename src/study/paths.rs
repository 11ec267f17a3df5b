//! Where a study reads its inputs and writes its results, and the fresh run of a sweep file
//! into `<results>/sweep/<name>/` that `reproduce` and the sampling study share.

use std::path::{Path, PathBuf};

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
