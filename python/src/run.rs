//! `ankle_mppi._core.run`: a scenario's run as `ankle-mppi run` does it (`src/cli/run.rs`):
//! the scenario loaded by name or path, the overrides set by their paths, every controller
//! run on the bundled model, the spread over seeds, the files written; then the traces as
//! NumPy arrays. The same calls, in the same order, as the command: the same files.

use std::path::{Path, PathBuf};

use ankle_mppi::plant::{DEFAULT_MODEL, Plant};
use ankle_mppi::sim::bundled::load_scenario;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment::{self, ScenarioRun};
use ankle_mppi::sim::spread::seed_spread;
use ankle_mppi::sim::trace::Trace;
use ankle_mppi::study::figures::write_scenario_outputs;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::controller::PyConfig;
use crate::convert::{message, to_toml};

/// The committed scenarios' names (bundled in the library), for the docs and errors.
#[pyfunction]
pub fn scenario_names() -> Vec<String> {
    use ankle_mppi::sim::bundled::{FAULTS, SCENARIOS};
    SCENARIOS
        .iter()
        .chain(FAULTS.iter())
        .map(|(name, _)| name.to_string())
        .collect()
}

/// What the run gave, before the Python side reads the files.
struct Outcome {
    run: ScenarioRun,
    dir: PathBuf,
    files: Vec<&'static str>,
    table: String,
    degraded: Vec<String>,
}

/// Runs `scenario` (a path, or a committed scenario's name) with `overrides` (setting path,
/// value) and the Python `controllers` (name, object) after the scenario's own; writes
/// `<out>/<scenario name>/` as `ankle-mppi run` does. Returns a dict: `dir`, `files`,
/// `table` (the printed metrics table), `degraded`, `t`, `q_desired`, `q_dot_desired` and
/// `traces` (per controller name, its signals as arrays).
#[pyfunction]
#[pyo3(signature = (scenario, overrides, out, seed=None, mapping=None, spread_seeds=10, allow_degraded=false, controllers=Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    overrides: Vec<(String, Bound<'py, PyAny>)>,
    out: PathBuf,
    seed: Option<u64>,
    mapping: Option<String>,
    spread_seeds: usize,
    allow_degraded: bool,
    controllers: Vec<(String, Bound<'py, PyAny>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let fail = |e: anyhow::Error| PyValueError::new_err(message(&e));
    let (mut sc, reference, path) =
        load_scenario(&scenario, Path::new("scenarios")).map_err(|e| fail(e.into()))?;
    // The command line's changes, as `run` records them in the provenance.
    let mut changes = Vec::new();
    if let Some(m) = mapping {
        sc.set("mapping", toml::Value::String(m.clone()))
            .map_err(|e| PyValueError::new_err(format!("--mapping {e}")))?;
        changes.push(format!("--mapping {m}"));
    }
    if let Some(s) = seed {
        sc.seed = s;
        changes.push(format!("--seed {s}"));
    }
    for (key, value) in &overrides {
        let value = to_toml(value)?;
        changes.push(format!("--set {key}={value}"));
        sc.set(key, value)
            .map_err(|e| PyValueError::new_err(format!("--set {e}")))?;
    }
    let mut python = Vec::new();
    for (name, object) in &controllers {
        if sc.controllers.iter().any(|c| &c.name == name) {
            return Err(PyValueError::new_err(format!(
                "controller '{name}': scenario '{}' already has a controller of that name (its \
                 controllers: {})",
                sc.name,
                sc.controller_names()
            )));
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(PyValueError::new_err(format!(
                "controller name '{name}' must be letters, digits and '_' (it names trace \
                 columns and files)"
            )));
        }
        let (spec, config) = PyConfig::spec(name, object)?;
        sc.controllers.push(spec);
        python.push(config);
    }
    let result = py.detach(|| -> anyhow::Result<Outcome> {
        let mut plant = Plant::load(DEFAULT_MODEL)?;
        let run =
            experiment::run_scenario(&mut plant, sc, reference, &path, Pacing::AsFastAsPossible)?;
        let spread = seed_spread(&mut plant, &run, spread_seeds)?;
        let (dir, files) = write_scenario_outputs(&out, &run, spread.as_ref(), &changes)?;
        let table = experiment::metrics_table(&run);
        let degraded = run
            .traces
            .iter()
            .zip(&run.metrics)
            .filter_map(|(t, m)| Some(format!("'{}' ({})", t.controller, m.health.reason()?)))
            .collect();
        Ok(Outcome {
            run,
            dir,
            files,
            table,
            degraded,
        })
    });
    let outcome = match result {
        Ok(o) => o,
        Err(e) => {
            // A Python controller's own exception first: it is why the run stopped.
            if let Some(err) = python.iter().find_map(|c| c.take_error()) {
                return Err(err);
            }
            return Err(fail(e));
        }
    };
    if !outcome.degraded.is_empty() && !allow_degraded {
        return Err(PyRuntimeError::new_err(format!(
            "degraded run: {}; its numbers are the fallback's, not the controller's (metrics.json \
             says status \"degraded\"; allow_degraded=True to return it)",
            outcome.degraded.join("; ")
        )));
    }
    result_dict(py, &outcome)
}

fn pairs<'py>(py: Python<'py>, v: &[[f64; 2]]) -> Bound<'py, PyAny> {
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    Array2::from_shape_vec((v.len(), 2), flat)
        .expect("n x 2")
        .into_pyarray(py)
        .into_any()
}

fn trace_dict<'py>(py: Python<'py>, tr: &Trace, dt: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (key, data) in [
        ("q_true", &tr.q_true),
        ("q_dot_true", &tr.q_dot_true),
        ("q_estimate", &tr.q_estimate),
        ("psi", &tr.psi),
        ("psi_true", &tr.psi_true),
        ("psi_dot", &tr.psi_dot),
        ("psi_desired", &tr.psi_desired),
        ("torque", &tr.torque),
    ] {
        d.set_item(key, pairs(py, data))?;
    }
    if !tr.external_torque.is_empty() {
        d.set_item("external_torque", pairs(py, &tr.external_torque))?;
    }
    d.set_item(
        "compute_s",
        PyArray1::from_slice(py, &tr.compute_s).into_any(),
    )?;
    let saturated: Vec<bool> = tr.saturated.clone();
    d.set_item("saturated", PyArray1::from_vec(py, saturated))?;
    d.set_item("timed_out", PyArray1::from_vec(py, tr.timed_out.clone()))?;
    d.set_item("dt", dt)?;
    Ok(d)
}

fn result_dict<'py>(py: Python<'py>, o: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dir", o.dir.display().to_string())?;
    d.set_item("files", o.files.clone())?;
    d.set_item("table", &o.table)?;
    d.set_item("degraded", o.degraded.clone())?;
    d.set_item("scenario", &o.run.scenario.name)?;
    let traces = PyDict::new(py);
    if let Some(t0) = o.run.traces.first() {
        d.set_item("t", PyArray1::from_slice(py, &t0.t))?;
        d.set_item("q_desired", pairs(py, &t0.q_desired))?;
        d.set_item("q_dot_desired", pairs(py, &t0.q_dot_desired))?;
        let dt = t0.t.get(1).map_or(0.001, |t1| t1 - t0.t[0]);
        for tr in &o.run.traces {
            traces.set_item(&tr.controller, trace_dict(py, tr, dt)?)?;
        }
    }
    d.set_item("traces", traces)?;
    Ok(d)
}
