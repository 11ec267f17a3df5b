//! What `sweep-merge` is given, checked before it joins the rows: the shard files apart from
//! their timing files (`shard-*.csv` picks up `shard-K-of-M.timing.csv` too), and each shard's
//! timing file against the shard itself, so that another run's timing file is not joined by
//! index and a missing one does not leave empty cells unsaid.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::file::SweepError;
use super::rows::{MEASURED_COLUMNS, timing_keys, timing_path};

/// What a merge did: the rows written and what it says about its inputs (timing files passed
/// as shards and skipped, shards without a timing file).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeOutcome {
    /// Rows written.
    pub rows: usize,
    /// Notes for people, one line each.
    pub notes: Vec<String>,
}

/// The shard a timing file belongs to (`shard-1-of-4.timing.csv` -> `shard-1-of-4.csv`), if
/// `path` names a timing file.
fn shard_of_timing(path: &Path) -> Option<PathBuf> {
    let name = path.file_name()?.to_str()?;
    let stem = name.strip_suffix(".timing.csv")?;
    Some(path.with_file_name(format!("{stem}.csv")))
}

/// The shard files among `inputs`, without the timing files that a broad glob picks up (each
/// skipped with a note); the notes.
///
/// # Errors
/// A timing file whose shard is not among `inputs`: it cannot be merged by itself.
pub(super) fn shard_files(inputs: &[PathBuf]) -> Result<(Vec<PathBuf>, Vec<String>), SweepError> {
    let (mut shards, mut notes) = (Vec::new(), Vec::new());
    for path in inputs {
        match shard_of_timing(path) {
            Some(shard) if inputs.contains(&shard) => notes.push(format!(
                "skipped {}: a timing file, not a shard (it is read beside {})",
                path.display(),
                shard.display()
            )),
            Some(shard) => {
                return Err(SweepError::Mismatch {
                    path: path.clone(),
                    message: format!(
                        "a timing file (the measured columns of {}), not a shard: pass the \
                         shard itself; its timing file is read beside it",
                        shard.display()
                    ),
                });
            }
            None => shards.push(path.clone()),
        }
    }
    Ok((shards, notes))
}

/// Checks the timing file of the shard `csv` (its `rows` as [`super::read_csv`] gives them,
/// the timing joined by grid and index) against the shard: it must time the shard's grid
/// (its `grid` column, where it has one) and exactly the shard's grid points. Returns a note for a shard without one (its rows' measured cells stay empty);
/// nothing for a shard that holds its measured columns itself (an older version's).
///
/// # Errors
/// [`SweepError::Mismatch`] for a timing file of another grid or other grid points (another
/// run's), or one that cannot be read.
pub(super) fn check_timing(csv: &Path, rows: &[Vec<String>]) -> Result<Option<String>, SweepError> {
    let timing = timing_path(csv);
    if !timing.is_file() {
        // Every timed row has its `threads` cell, the last; an older file holds its own.
        let untimed = rows
            .iter()
            .filter(|r| r.last().is_some_and(String::is_empty))
            .count();
        return Ok((untimed > 0).then(|| {
            format!(
                "{} has no timing file {}: its {untimed} rows are merged with their measured \
                 columns ({}) empty",
                csv.display(),
                timing.display(),
                MEASURED_COLUMNS.join(", ")
            )
        }));
    }
    let mut reader = csv::Reader::from_path(&timing).map_err(|e| SweepError::Csv {
        path: timing.clone(),
        message: e.to_string(),
    })?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| SweepError::Csv {
            path: timing.clone(),
            message: e.to_string(),
        })?
        .iter()
        .map(String::from)
        .collect();
    // An older timing file has the index alone (read_csv has refused other columns).
    let keys = timing_keys(&header).unwrap_or(1);
    let (mut timed, mut grids) = (BTreeSet::new(), BTreeSet::new());
    for record in reader.records() {
        let record = record.map_err(|e| SweepError::Csv {
            path: timing.clone(),
            message: e.to_string(),
        })?;
        if keys == 2 {
            grids.insert(record.get(0).unwrap_or("").to_string());
        }
        timed.insert(record.get(keys - 1).unwrap_or("").to_string());
    }
    let held: BTreeSet<String> = rows.iter().filter_map(|r| r.get(2).cloned()).collect();
    let held_grids: BTreeSet<String> = rows.iter().filter_map(|r| r.first().cloned()).collect();
    if let Some(other) = grids.difference(&held_grids).next() {
        return Err(SweepError::Mismatch {
            path: timing.clone(),
            message: format!(
                "does not belong to {}: it times another grid ({other}) than the shard holds                  ({}); a timing file of another sweep of the same size. Rerun the shard, or                  remove the timing file to merge without its measured columns",
                csv.display(),
                held_grids.iter().cloned().collect::<Vec<_>>().join(", ")
            ),
        });
    }
    if timed != held {
        let first = |a: &BTreeSet<String>, b: &BTreeSet<String>| {
            a.difference(b).next().cloned().unwrap_or_default()
        };
        let detail = if timed.is_superset(&held) {
            format!("it also times index {}", first(&timed, &held))
        } else {
            format!("it lacks index {}", first(&held, &timed))
        };
        return Err(SweepError::Mismatch {
            path: timing,
            message: format!(
                "does not belong to {}: it times {} grid points, the shard holds {} ({detail}); \
                 a timing file of another run. Rerun the shard, or remove the timing file to \
                 merge without its measured columns",
                csv.display(),
                timed.len(),
                held.len()
            ),
        });
    }
    Ok(None)
}
