//! `ankle-mppi reproduce --check`: does this machine reproduce the committed results?
//!
//! The reproduction runs into a temporary folder. Every file the committed folder holds is
//! then compared with the new one byte for byte, except the measured files
//! ([`is_measured`]: compute and wall times, which change with the machine's load and live in
//! files of their own, [`crate::report::measured`]) and the provenance records
//! ([`crate::report::provenance`]: they name the build's commit, which changes with every
//! commit). A deterministic file that differs, is
//! missing from the new run or is new in it is a difference. The command prints one line per
//! file and exits non-zero on any difference.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Folders of the results that `reproduce` does not write (`ankle-mppi bench`'s, and
/// `ankle-mppi tune`'s: the one tuning protocol, ~15 min), left out.
pub const NOT_REPRODUCED: [&str; 2] = ["bench", "tuning"];

/// What the check found for one file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileState {
    /// The same bytes.
    Identical,
    /// Other bytes.
    Different,
    /// Committed, but the new run did not write it.
    Missing,
    /// Written by the new run, but not committed.
    New,
    /// A measured file: not compared.
    Measured,
    /// A provenance record (it names the build's commit): not compared.
    Provenance,
}

impl FileState {
    /// Whether this state fails the check.
    pub fn is_difference(self) -> bool {
        matches!(self, Self::Different | Self::Missing | Self::New)
    }

    fn label(self) -> &'static str {
        match self {
            Self::Identical => "identical",
            Self::Different => "DIFFERENT",
            Self::Missing => "MISSING from the new run",
            Self::New => "NEW (not committed)",
            Self::Measured => "measured, not compared",
            Self::Provenance => "provenance, not compared",
        }
    }
}

/// One file's outcome, by its path relative to the results folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileCheck {
    /// Relative path.
    pub path: PathBuf,
    /// What was found.
    pub state: FileState,
}

/// Whether a results file holds measurements (compute or wall time) rather than what the
/// seeds decide: `timing.csv`, `timing.json`, `timing.md`, `*.timing.csv` (a sweep's measured
/// columns), `compute_time.png` (Fig. 8) and `compute_ms_*.png` (a sweep's compute-time
/// heatmaps). Also `clip.gif` (`crate::study::render`): its pixels come from the machine's
/// OpenGL driver, which differ between drivers, and a machine without EGL does not draw it.
pub fn is_measured(path: &Path) -> bool {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    matches!(
        name,
        "timing.csv" | "timing.json" | "timing.md" | "compute_time.png" | "clip.gif"
    ) || name.ends_with(".timing.csv")
        || (name.starts_with("compute_ms_") && name.ends_with(".png"))
}

fn files(root: &Path) -> std::io::Result<BTreeSet<PathBuf>> {
    let mut out = BTreeSet::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let entry = entry?;
            let path = entry.path();
            let rel = path
                .strip_prefix(root)
                .expect("under the root")
                .to_path_buf();
            let hidden = rel
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with('.'));
            if hidden || NOT_REPRODUCED.iter().any(|d| rel == Path::new(d)) {
                continue;
            }
            if entry.file_type()?.is_dir() {
                stack.push(path);
            } else {
                out.insert(rel);
            }
        }
    }
    Ok(out)
}

/// Compares every file of `committed` with the same file of `fresh`.
///
/// # Errors
/// A folder or file that cannot be read.
pub fn compare_folders(committed: &Path, fresh: &Path) -> std::io::Result<Vec<FileCheck>> {
    let (old, new) = (files(committed)?, files(fresh)?);
    let mut checks = Vec::new();
    for path in old.union(&new) {
        let state = if is_measured(path) {
            FileState::Measured
        } else if path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(crate::report::provenance::is_provenance)
        {
            FileState::Provenance
        } else if !new.contains(path) {
            FileState::Missing
        } else if !old.contains(path) {
            FileState::New
        } else if std::fs::read(committed.join(path))? == std::fs::read(fresh.join(path))? {
            FileState::Identical
        } else {
            FileState::Different
        };
        checks.push(FileCheck {
            path: path.clone(),
            state,
        });
    }
    Ok(checks)
}

/// The report: one line per file, then the counts.
pub fn report(checks: &[FileCheck]) -> String {
    let width = checks
        .iter()
        .map(|c| c.path.display().to_string().len())
        .max()
        .unwrap_or(4);
    let mut s = String::new();
    for c in checks {
        s.push_str(&format!(
            "{:<width$}  {}\n",
            c.path.display(),
            c.state.label()
        ));
    }
    let count = |st: FileState| checks.iter().filter(|c| c.state == st).count();
    s.push_str(&format!(
        "\n{} identical, {} different, {} missing, {} new; {} measured and {} provenance files \
         not compared\n",
        count(FileState::Identical),
        count(FileState::Different),
        count(FileState::Missing),
        count(FileState::New),
        count(FileState::Measured),
        count(FileState::Provenance)
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(name: &str, files: &[(&str, &str)]) -> PathBuf {
        let root = std::env::temp_dir().join(format!("ankle-check-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for (path, text) in files {
            let p = root.join(path);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        root
    }

    #[test]
    fn only_deterministic_files_are_compared_and_every_difference_is_named() {
        let committed = folder(
            "a",
            &[
                ("step/trace.csv", "t\n0\n"),
                ("step/timing.csv", "1 us\n"),
                ("step/metrics.json", "{}"),
                ("sweep/x/sweep.timing.csv", "index,threads\n0,2\n"),
                ("sweep/x/compute_ms_mean.png", "png"),
                ("bench/bench.json", "{}"),
                ("gone.md", "old"),
            ],
        );
        let fresh = folder(
            "b",
            &[
                ("step/trace.csv", "t\n0\n"),
                ("step/timing.csv", "9 us\n"),
                ("step/metrics.json", "{}"),
                ("sweep/x/sweep.timing.csv", "index,threads\n0,1\n"),
                ("sweep/x/compute_ms_mean.png", "other png"),
                ("step/.trace.csv.1-0.tmp", "half"),
                ("step/provenance.json", "{\"commit\": \"abc\"}"),
                ("sweep/x/sweep.provenance.json", "{}"),
                ("extra.md", "new"),
            ],
        );
        let checks = compare_folders(&committed, &fresh).unwrap();
        let state = |p: &str| {
            checks
                .iter()
                .find(|c| c.path == Path::new(p))
                .map(|c| c.state)
        };
        assert_eq!(state("step/trace.csv"), Some(FileState::Identical));
        assert_eq!(state("step/timing.csv"), Some(FileState::Measured));
        assert_eq!(state("sweep/x/sweep.timing.csv"), Some(FileState::Measured));
        assert_eq!(
            state("sweep/x/compute_ms_mean.png"),
            Some(FileState::Measured)
        );
        assert_eq!(
            state("step/provenance.json"),
            Some(FileState::Provenance),
            "new, but a provenance record: not a difference"
        );
        assert_eq!(
            state("sweep/x/sweep.provenance.json"),
            Some(FileState::Provenance)
        );
        assert_eq!(state("gone.md"), Some(FileState::Missing));
        assert_eq!(state("extra.md"), Some(FileState::New));
        assert_eq!(state("bench/bench.json"), None, "not written by reproduce");
        assert_eq!(state("step/.trace.csv.1-0.tmp"), None, "a temporary file");
        // A trace edited by hand is a difference.
        std::fs::write(fresh.join("step/trace.csv"), "t\n1\n").unwrap();
        let checks = compare_folders(&committed, &fresh).unwrap();
        let edited = checks
            .iter()
            .find(|c| c.path == Path::new("step/trace.csv"))
            .unwrap();
        assert_eq!(edited.state, FileState::Different);
        assert!(report(&checks).contains("1 identical, 1 different, 1 missing, 1 new"));
        let _ = std::fs::remove_dir_all(committed);
        let _ = std::fs::remove_dir_all(fresh);
    }
}
