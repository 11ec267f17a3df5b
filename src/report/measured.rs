//! Measured numbers apart from deterministic ones.
//!
//! A run's outputs hold two kinds of numbers. Most are fixed by the seeds: traces, metrics,
//! sweep rows. A few are wall-clock measurements of the machine that ran the command: compute
//! time per tick, ticks over budget, the threads a sweep ran on, wall times of whole studies.
//! Only the second kind may change between two runs of the same command. It changes with the
//! machine's load. They go to files of their own (`timing.json`, `timing.csv`,
//! `*.timing.csv`, `timing.md`), so that a deterministic file is the same bytes on every run
//! and `ankle-mppi reproduce --check` can compare it byte for byte.
//!
//! [`split_measured`] splits a JSON document by key: every object member named in
//! [`MEASURED_KEYS`] moves, with the path to it, into a second document.

use std::path::Path;

use serde::Serialize;
use serde_json::{Map, Value};

use super::output::{OutputError, write_json_atomic};

/// The JSON members that hold measurements: compute times and their counts, wall times, the
/// threads a measurement ran on and a real-time run's pacing report.
pub const MEASURED_KEYS: [&str; 13] = [
    "compute_ms_mean",
    "compute_ms_median",
    "compute_ms_p99",
    "compute_ms_max",
    "ticks_over_1ms",
    "ticks_over_budget",
    "tick_ms_mean",
    "tick_ms_p99",
    "seconds",
    "ideal_seconds",
    "threads",
    "realtime",
    "wall_s",
];

/// Splits `value` into (deterministic part, measured part): the measured part holds every
/// member named in [`MEASURED_KEYS`] at the same path (arrays keep their length, with `null`
/// where an element holds nothing measured); `None` if there is none.
pub fn split_measured(value: Value) -> (Value, Option<Value>) {
    match value {
        Value::Object(map) => {
            let (mut kept, mut moved) = (Map::new(), Map::new());
            for (k, v) in map {
                if MEASURED_KEYS.contains(&k.as_str()) {
                    moved.insert(k, v);
                } else {
                    let (d, m) = split_measured(v);
                    if let Some(m) = m {
                        moved.insert(k.clone(), m);
                    }
                    kept.insert(k, d);
                }
            }
            let moved = (!moved.is_empty()).then_some(Value::Object(moved));
            (Value::Object(kept), moved)
        }
        Value::Array(items) => {
            let (mut kept, mut moved, mut any) = (Vec::new(), Vec::new(), false);
            for v in items {
                let (d, m) = split_measured(v);
                any |= m.is_some();
                kept.push(d);
                moved.push(m.unwrap_or(Value::Null));
            }
            (Value::Array(kept), any.then_some(Value::Array(moved)))
        }
        other => (other, None),
    }
}

/// Writes `value`'s deterministic part to `path` and its measured part to `measured` (the
/// latter only if there is one; an earlier one is then removed, so no stale measurement
/// stays beside new results).
///
/// # Errors
/// [`OutputError`] from serialising or writing either file.
pub fn write_json_split<T: Serialize + ?Sized>(
    path: &Path,
    measured: &Path,
    value: &T,
) -> Result<(), OutputError> {
    let value = serde_json::to_value(value).map_err(|source| OutputError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    let (deterministic, timing) = split_measured(value);
    write_json_atomic(path, &deterministic)?;
    match timing {
        Some(t) => write_json_atomic(measured, &t),
        None => match std::fs::remove_file(measured) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(OutputError::Write {
                path: measured.to_path_buf(),
                source: e,
            }),
            _ => Ok(()),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_members_move_with_their_path_and_the_rest_stays() {
        let v = serde_json::json!({
            "scenario": "step",
            "seconds": 3.5,
            "controllers": {"mppi": {"rmse_rad": 0.01, "compute_ms_mean": 0.02}},
            "rows": [{"n": 1, "threads": 2}, {"n": 2}],
        });
        let (d, m) = split_measured(v);
        assert_eq!(
            d,
            serde_json::json!({
                "scenario": "step",
                "controllers": {"mppi": {"rmse_rad": 0.01}},
                "rows": [{"n": 1}, {"n": 2}],
            })
        );
        assert_eq!(
            m.unwrap(),
            serde_json::json!({
                "seconds": 3.5,
                "controllers": {"mppi": {"compute_ms_mean": 0.02}},
                "rows": [{"threads": 2}, null],
            })
        );
        let (_, none) = split_measured(serde_json::json!({"a": [1, 2]}));
        assert_eq!(none, None);
    }
}
