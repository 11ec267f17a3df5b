//! The record beside a sweep's result file, `<name>.provenance.json` (`sweep.provenance.json`,
//! `shard-2-of-8.provenance.json`): the program that ran it, the sweep file and the command
//! line's changes to it, the grid's identity, the model and weights files by content
//! ([`GridInputs`]), the axes and every base scenario's resolved settings (its plant's and
//! its controllers', [`ScenarioRecord`]). Resuming reads it back to say which
//! input changed when the rows on file were made from other inputs; merging reads the shards'
//! to say the same of two shards. Like every provenance record it names the build's commit,
//! so it is not compared by `reproduce --check`
//! ([`crate::report::provenance::is_provenance`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::report::output::write_json_atomic;
use crate::report::provenance::Program;
use crate::settings::Value;
use crate::sim::provenance::ScenarioRecord;

use super::axes::VariantAxis;
use super::file::{Sweep, SweepError};
use super::grid::GridInputs;

/// The provenance record of the result file `csv`: `<stem>.provenance.json` beside it.
pub fn provenance_path(csv: &Path) -> PathBuf {
    csv.with_extension("provenance.json")
}

/// What `<name>.provenance.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct SweepProvenance {
    /// The program that ran the sweep.
    pub program: Program,
    /// The sweep file ("command line" without one).
    pub sweep_file: String,
    /// The command line's changes to it, as given ([`Sweep::overrides`]).
    pub overrides: Vec<String>,
    /// The grid's hash ([`Sweep::grid_hash`]), as in every row's `grid` cell.
    pub grid: String,
    /// The grid's size.
    pub grid_points: usize,
    /// The model and weights files, by content.
    pub inputs: GridInputs,
    /// The swept controller (by name).
    pub target: String,
    /// Each axis (the swept controller's settings, then the scenario axes by path) and its
    /// values, as the CSV writes them.
    pub axes: Vec<(String, Vec<String>)>,
    /// The seeds of the seeded runs; None: each scenario's own.
    pub seeds: Option<Vec<u64>>,
    /// Every base scenario as run, at the first combination of the scenario axes (the
    /// others differ from it by the axes' values alone): its plant's and every controller's
    /// resolved settings, before the controller axes.
    pub scenarios: Vec<ScenarioRecord>,
}

impl SweepProvenance {
    /// The record of `sweep` on `inputs`, grid `grid` of `grid_points` points.
    pub fn new(sweep: &Sweep, grid: &str, grid_points: usize, inputs: &GridInputs) -> Self {
        let mut axes: Vec<(String, Vec<String>)> = sweep
            .axes
            .iter()
            .map(|(a, values)| {
                (
                    a.name().to_string(),
                    values.iter().map(Value::cell).collect(),
                )
            })
            .collect();
        axes.extend(sweep.variant_axes.iter().map(|a| {
            let cells = a.values.iter().map(VariantAxis::cell).collect();
            (a.column(), cells)
        }));
        let mut scenarios: Vec<ScenarioRecord> = Vec::new();
        for sc in &sweep.scenarios {
            if !scenarios.iter().any(|r| r.name == sc.scenario.name) {
                scenarios.push(ScenarioRecord::of(&sc.scenario));
            }
        }
        Self {
            program: Program::this(),
            sweep_file: sweep.source_name.clone(),
            overrides: sweep.overrides.clone(),
            grid: grid.to_string(),
            grid_points,
            inputs: inputs.clone(),
            target: sweep.target.clone(),
            axes,
            seeds: sweep.seeds.clone(),
            scenarios,
        }
    }
}

/// The part of a provenance record that resuming and merging read back (a record of a later
/// version, with more keys, reads as well).
#[derive(Debug, Deserialize)]
struct Recorded {
    inputs: GridInputs,
}

/// The inputs recorded beside `csv`; None without a (readable) record.
fn recorded(csv: &Path) -> Option<GridInputs> {
    let text = std::fs::read_to_string(provenance_path(csv)).ok()?;
    serde_json::from_str::<Recorded>(&text)
        .ok()
        .map(|r| r.inputs)
}

/// Writes `record` beside `csv`.
///
/// # Errors
/// The file cannot be written.
pub(super) fn write(csv: &Path, record: &SweepProvenance) -> anyhow::Result<()> {
    write_json_atomic(&provenance_path(csv), record)?;
    Ok(())
}

/// Refuses to resume `csv` on other inputs than its rows were made from, naming each file
/// that changed (by the record beside it; without one, the rows' grid hash still refuses
/// them, [`super::rows`]).
///
/// # Errors
/// [`SweepError::Mismatch`] naming the changed files.
pub(super) fn check_inputs(csv: &Path, inputs: &GridInputs) -> Result<(), SweepError> {
    let Some(earlier) = recorded(csv) else {
        return Ok(());
    };
    let changes: Vec<String> = inputs
        .differences(&earlier)
        .into_iter()
        .map(|(what, then, now)| {
            let path = if then.path == now.path {
                now.path
            } else {
                format!("{} (then {})", now.path, then.path)
            };
            format!(
                "the {what} file {path} changed (content hash {} then, {} now)",
                then.fnv1a64, now.fnv1a64
            )
        })
        .collect();
    if changes.is_empty() {
        return Ok(());
    }
    Err(SweepError::Mismatch {
        path: csv.to_path_buf(),
        message: format!(
            "its rows were made from other inputs: {}; resuming would put rows of both beside \
             each other. Move the file away or pass --fresh to start again",
            changes.join("; ")
        ),
    })
}

/// Which inputs differ between the result files `a` and `b`, by their records, in words
/// ("the weights file differs: ..."); None if that cannot be told.
pub(super) fn explain(a: &Path, b: &Path) -> Option<String> {
    let changes: Vec<String> = recorded(b)?
        .differences(&recorded(a)?)
        .into_iter()
        .map(|(what, in_a, in_b)| {
            format!(
                "the {what} file differs: {} (content hash {}) for {}, {} ({}) for {}",
                in_a.path,
                in_a.fnv1a64,
                a.display(),
                in_b.path,
                in_b.fnv1a64,
                b.display()
            )
        })
        .collect();
    (!changes.is_empty()).then(|| changes.join("; "))
}

/// The record of a merged file `out`: the first shard's, with `merged_from` naming every
/// shard file; without a record beside the first shard, none (an earlier one is removed, so
/// no other grid's record stays beside the merged rows).
///
/// # Errors
/// The record cannot be written or removed.
pub(super) fn write_merged(shards: &[PathBuf], out: &Path) -> Result<(), SweepError> {
    let target = provenance_path(out);
    let failed = |e: String| SweepError::Mismatch {
        path: target.clone(),
        message: e,
    };
    let first = shards
        .first()
        .and_then(|p| std::fs::read_to_string(provenance_path(p)).ok())
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    match first {
        Some(serde_json::Value::Object(mut record)) => {
            let names: Vec<String> = shards.iter().map(|p| p.display().to_string()).collect();
            record.insert("merged_from".into(), names.into());
            write_json_atomic(&target, &record).map_err(|e| failed(e.to_string()))
        }
        _ => match std::fs::remove_file(&target) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(failed(e.to_string())),
            _ => Ok(()),
        },
    }
}
