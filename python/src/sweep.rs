//! `ankle_mppi._core.sweep`: a grid of settings as `ankle-mppi sweep` runs it
//! (`src/cli/sweep.rs`): the sweep file and the overrides read into one sweep, run on every
//! core, its files written. The Python side reads the result file.

use std::path::{Path, PathBuf};

use ankle_mppi::plant::DEFAULT_MODEL;
use ankle_mppi::sim::experiment::DEFAULT_WEIGHTS;
use ankle_mppi::study::sweep::{RunOptions, Sweep, SweepOverrides, best_settings_text};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{message, to_toml};

/// Runs the sweep of `file` (a path or a committed sweep's name, or None) with the overrides
/// of `ankle-mppi sweep`'s flags; `axes` are (setting path, values). Returns a dict: `csv`,
/// `files`, `grid_points`, `ran`, `skipped`, `threads`, `seconds`, `best` (the printed best
/// settings).
#[pyfunction]
#[pyo3(signature = (file, axes, scenarios=None, controller=None, seeds=None, shorten=false, metrics=None, name=None, jobs=0, fresh=false, yes=false, out=None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    file: Option<PathBuf>,
    axes: Vec<(String, Bound<'py, PyAny>)>,
    scenarios: Option<Vec<String>>,
    controller: Option<String>,
    seeds: Option<Vec<u64>>,
    shorten: bool,
    metrics: Option<Vec<String>>,
    name: Option<String>,
    jobs: usize,
    fresh: bool,
    yes: bool,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut set = Vec::new();
    for (path, values) in &axes {
        // One value is an axis of one, as `--set path=v`.
        let values = match to_toml(values)? {
            toml::Value::Array(a) => toml::Value::Array(a),
            one => toml::Value::Array(vec![one]),
        };
        set.push((path.clone(), values));
    }
    let overrides = SweepOverrides {
        name,
        scenarios,
        controller,
        seeds,
        shorten: shorten.then_some(true),
        plot_metrics: metrics,
        set,
    };
    let outcome = py.detach(|| -> anyhow::Result<_> {
        let sweep = Sweep::load(file.as_deref(), &overrides, Path::new("scenarios"))?;
        let mut opts = RunOptions::new(&sweep.name);
        opts.model = PathBuf::from(DEFAULT_MODEL);
        opts.weights = PathBuf::from(DEFAULT_WEIGHTS);
        opts.jobs = jobs;
        opts.fresh = fresh;
        opts.yes = yes;
        if let Some(out) = out {
            opts.out_dir = out;
        }
        let outcome = ankle_mppi::study::sweep::run(&sweep, &opts, &mut |_| {})?;
        let best = if outcome.summary.is_empty() {
            String::new()
        } else {
            best_settings_text(&sweep, &outcome.summary)
        };
        Ok((outcome, best))
    });
    let (outcome, best) = outcome.map_err(|e| PyValueError::new_err(message(&e)))?;
    let d = PyDict::new(py);
    d.set_item("csv", outcome.csv.display().to_string())?;
    let files: Vec<String> = outcome
        .written
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    d.set_item("files", files)?;
    d.set_item("grid_points", outcome.grid_points)?;
    d.set_item("ran", outcome.ran)?;
    d.set_item("skipped", outcome.skipped)?;
    d.set_item("threads", outcome.threads)?;
    d.set_item("seconds", outcome.seconds)?;
    d.set_item("best", best)?;
    Ok(d)
}
