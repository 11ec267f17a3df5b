//! A run's output folder, replaced as a whole: its files are written into a staging folder
//! beside it and moved into place together only when all of them were written. A run that
//! fails (or is killed) halfway leaves the earlier folder as it was. The staging folders a
//! killed process left behind are removed by the next writer of that folder.
//!
//! Only a folder that looks like a run's outputs is replaced (absent, empty, or holding a
//! `trace.csv` or `metrics.json` and no subfolder), so that `--out .` with a scenario
//! named like a source folder cannot wipe it.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::lock::{DirLock, alive};

/// Removes `.<name>.staging-<pid>` and `.<name>.old-<pid>` folders beside `dir` whose
/// process is gone.
fn remove_stale(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let pid = [".staging-", ".old-"].iter().find_map(|tag| {
            file_name
                .strip_prefix(&format!(".{name}{tag}"))
                .and_then(|p| p.parse::<u32>().ok())
        });
        if let Some(pid) = pid
            && pid != std::process::id()
            && !alive(pid)
        {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Whether `dir` may be replaced: absent, empty, or a run's outputs (a `trace.csv` or a
/// `metrics.json`, and no subfolder).
fn replaceable(dir: &Path) -> std::io::Result<bool> {
    if !dir.exists() {
        return Ok(true);
    }
    let mut ours = false;
    let mut empty = true;
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        empty = false;
        if entry.file_type()?.is_dir() {
            return Ok(false);
        }
        ours |= matches!(
            entry.file_name().to_str(),
            Some("trace.csv" | "metrics.json")
        );
    }
    Ok(empty || ours)
}

/// Writes the folder `parent/name` as a whole: `fill` gets a fresh staging folder and writes
/// every file into it; then the earlier folder (if any) is moved aside, the staging folder
/// moved into its place, and the earlier one removed. Holds the folder's lock
/// ([`DirLock::acquire_beside`]) throughout.
///
/// # Errors
/// The lock held by another process; a folder that does not look like a run's outputs;
/// `fill`'s error (the earlier folder is then untouched and the staging folder removed); a
/// move that fails.
pub fn replace_folder<T>(
    parent: &Path,
    name: &str,
    fill: impl FnOnce(&Path) -> anyhow::Result<T>,
) -> anyhow::Result<(PathBuf, T)> {
    let _lock = DirLock::acquire_beside(parent, name)?;
    remove_stale(parent, name);
    let dir = parent.join(name);
    anyhow::ensure!(
        replaceable(&dir).with_context(|| format!("cannot read {}", dir.display()))?,
        "{} exists and is not a run's results folder (it has subfolders, or no trace.csv or \
         metrics.json): it is left alone; pick another --out",
        dir.display()
    );
    let pid = std::process::id();
    let staging = parent.join(format!(".{name}.staging-{pid}"));
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging)
        .with_context(|| format!("cannot create {}", staging.display()))?;
    let value = match fill(&staging) {
        Ok(v) => v,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e.context(format!("{} was left as it was", dir.display())));
        }
    };
    let old = parent.join(format!(".{name}.old-{pid}"));
    if dir.exists() {
        std::fs::rename(&dir, &old)
            .with_context(|| format!("cannot move {} aside", dir.display()))?;
    }
    if let Err(e) = std::fs::rename(&staging, &dir) {
        // Put the earlier folder back before reporting.
        let _ = std::fs::rename(&old, &dir);
        return Err(anyhow::Error::new(e)
            .context(format!("cannot move the new {} into place", dir.display())));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok((dir, value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_earlier_folder_and_a_good_one_replaces_it_whole() {
        let root = tempfile::tempdir().unwrap();
        let write = |text: &'static str, fail: bool| {
            replace_folder(root.path(), "step", move |dir| {
                std::fs::write(dir.join("trace.csv"), text)?;
                if fail {
                    anyhow::bail!("plotting failed");
                }
                std::fs::write(dir.join("metrics.json"), text)?;
                Ok(())
            })
        };
        write("good", false).unwrap();
        std::fs::write(root.path().join("step/old.png"), "stale").unwrap();
        let err = write("bad", true).unwrap_err();
        assert!(format!("{err:#}").contains("left as it was"), "{err:#}");
        let dir = root.path().join("step");
        assert_eq!(
            std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
            "good"
        );
        assert!(dir.join("old.png").exists(), "the earlier folder untouched");
        write("new", false).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
            "new"
        );
        assert!(!dir.join("old.png").exists(), "replaced as a whole");
        // Nothing left beside it: no staging, no old folder, no lock.
        let names: Vec<String> = std::fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["step"]);
    }

    #[test]
    fn stale_staging_is_removed_and_a_folder_that_is_not_ours_is_refused() {
        let root = tempfile::tempdir().unwrap();
        let stale = root.path().join(".step.staging-4194305");
        std::fs::create_dir_all(&stale).unwrap();
        std::fs::write(stale.join(".trace.csv.1-0.tmp"), "half").unwrap();
        replace_folder(root.path(), "step", |dir| {
            std::fs::write(dir.join("trace.csv"), "t")?;
            Ok(())
        })
        .unwrap();
        assert!(
            !stale.exists(),
            "a killed process's staging folder is removed"
        );
        let src = root.path().join("src");
        std::fs::create_dir_all(src.join("control")).unwrap();
        std::fs::write(src.join("lib.rs"), "code").unwrap();
        let err = replace_folder(root.path(), "src", |_| Ok(())).unwrap_err();
        assert!(
            err.to_string().contains("is not a run's results folder"),
            "{err}"
        );
        assert!(src.join("lib.rs").exists());
    }
}
