//! A run's output folder, replaced as a whole: its files are written into a staging folder
//! beside it and moved into place together only when all of them were written. A run that
//! fails (or is killed) halfway leaves the earlier folder as it was. The staging folders a
//! killed process left behind are removed by the next writer of that folder.
//!
//! Only a folder that holds nothing but this program's outputs is replaced, so that neither
//! `--out .` with a scenario named like a source folder nor a file a user put into an earlier
//! run's folder (`NOTES.md`, `data.xlsx`) is ever deleted. Every folder written here gets a
//! marker file, [`MARKER`], that lists the files written with it. A folder may be replaced
//! when it is absent or empty, or when it has no subfolder and every file in it is ours: the
//! marker, a file the marker lists, or one of [`OUR_FILES`] (the names any run writes, among
//! them `clip.gif`, which `render` adds to a run's folder later). A folder without the marker
//! (one written before the marker existed, such as the committed `results/` until the next
//! `make reproduce`) counts as a run's folder only if it also holds a `metrics.json`, which
//! every one of ours has. Anything else is refused, naming the files that are not ours, and
//! left as it was.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::lock::{DirLock, alive};

/// The marker file every folder written by [`replace_folder`] gets: a fixed first line, then
/// the names of the files written with it, one a line. Hidden, so `reproduce --check` and
/// listings skip it; the same bytes on every run of the same outputs.
pub const MARKER: &str = ".ankle-mppi-run";

/// The first line of [`MARKER`].
const MARKER_HEAD: &str = "ankle-mppi wrote this folder; the next run of the same name \
                           replaces it whole, unless it holds a file ankle-mppi did not write. \
                           Written with it:";

/// The names of the files the program writes into a folder it replaces whole (a scenario's
/// run, the mapping study), for a folder written before [`MARKER`] existed and for `clip.gif`,
/// which `render` adds to a run's folder after it was written.
pub const OUR_FILES: [&str; 12] = [
    "trace.csv",
    "band.csv",
    "timing.csv",
    "metrics.json",
    "timing.json",
    "response.png",
    "compute_time.png",
    "clip.gif",
    "provenance.json",
    "metrics.csv",
    "timing.md",
    "compute_ms_accuracy.png",
];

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

/// Why `dir` may not be replaced (None: it may): a subfolder, files that are not ours (see
/// the module docs), or no marker and no `metrics.json`.
fn not_replaceable(dir: &Path) -> std::io::Result<Option<String>> {
    if !dir.exists() {
        return Ok(None);
    }
    if !dir.is_dir() {
        return Ok(Some(format!(
            "{} is a file, not a run's results folder: it is left alone; pick another --out",
            dir.display()
        )));
    }
    let (marked, listed): (bool, Vec<String>) = match std::fs::read_to_string(dir.join(MARKER)) {
        Ok(text) => (true, text.lines().skip(1).map(str::to_string).collect()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => (false, Vec::new()),
        Err(e) => return Err(e),
    };
    let (mut subfolders, mut foreign, mut metrics, mut empty) =
        (Vec::new(), Vec::new(), false, true);
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        empty = false;
        let name = entry.file_name().to_string_lossy().into_owned();
        if entry.file_type()?.is_dir() {
            subfolders.push(name);
        } else if name != MARKER && !OUR_FILES.contains(&name.as_str()) && !listed.contains(&name) {
            foreign.push(name);
        } else {
            metrics |= name == "metrics.json";
        }
    }
    let list = |names: &mut Vec<String>| {
        names.sort();
        names.join(", ")
    };
    let d = dir.display();
    Ok(if !subfolders.is_empty() {
        Some(format!(
            "{d} exists and is not a run's results folder (it has subfolders: {}): it is \
             left alone; pick another --out",
            list(&mut subfolders)
        ))
    } else if !foreign.is_empty() {
        Some(format!(
            "{d} holds files ankle-mppi did not write ({}): the next run replaces the folder \
             whole, which would delete them, so it is left alone; move them out, or pick \
             another --out",
            list(&mut foreign)
        ))
    } else if !marked && !metrics && !empty {
        Some(format!(
            "{d} exists and is not a run's results folder (no {MARKER} and no metrics.json): \
             it is left alone; pick another --out"
        ))
    } else {
        None
    })
}

/// Writes [`MARKER`] into `dir`, listing the files there (sorted).
fn mark(dir: &Path) -> anyhow::Result<()> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != MARKER)
        .collect();
    names.sort();
    let mut text = format!("{MARKER_HEAD}\n");
    for n in names {
        text.push_str(&n);
        text.push('\n');
    }
    super::output::write_atomic(&dir.join(MARKER), text.as_bytes())?;
    Ok(())
}

/// Writes the folder `parent/name` as a whole: `fill` gets a fresh staging folder and writes
/// every file into it, then [`MARKER`] is written beside them; then the earlier folder (if
/// any) is moved aside, the staging folder moved into its place, and the earlier one removed. Holds the folder's lock
/// ([`DirLock::acquire_beside`]) throughout.
///
/// # Errors
/// The lock held by another process; a folder that is not only our outputs (a subfolder, a
/// file we did not write: named in the message);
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
    if let Some(why) =
        not_replaceable(&dir).with_context(|| format!("cannot read {}", dir.display()))?
    {
        anyhow::bail!(why);
    }
    let pid = std::process::id();
    let staging = parent.join(format!(".{name}.staging-{pid}"));
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging)
        .with_context(|| format!("cannot create {}", staging.display()))?;
    let value = match fill(&staging).and_then(|v| mark(&staging).map(|()| v)) {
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
        std::fs::write(root.path().join("step/compute_time.png"), "stale").unwrap();
        let err = write("bad", true).unwrap_err();
        assert!(format!("{err:#}").contains("left as it was"), "{err:#}");
        let dir = root.path().join("step");
        assert_eq!(
            std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
            "good"
        );
        assert!(
            dir.join("compute_time.png").exists(),
            "the earlier folder untouched"
        );
        write("new", false).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
            "new"
        );
        assert!(
            !dir.join("compute_time.png").exists(),
            "replaced as a whole"
        );
        // Nothing left beside it: no staging, no old folder, no lock.
        let names: Vec<String> = std::fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["step"]);
    }

    /// Names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut n: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    }

    fn write_run(root: &Path, text: &'static str) -> anyhow::Result<(PathBuf, ())> {
        replace_folder(root, "step", move |dir| {
            std::fs::write(dir.join("trace.csv"), text)?;
            std::fs::write(dir.join("metrics.json"), text)?;
            Ok(())
        })
    }

    #[test]
    fn a_file_the_user_put_in_an_earlier_run_folder_is_refused_not_deleted() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("step");
        write_run(root.path(), "first").unwrap();
        assert_eq!(names(&dir), [MARKER, "metrics.json", "trace.csv"]);
        std::fs::write(dir.join("NOTES.md"), "mine").unwrap();
        let err = write_run(root.path(), "second").unwrap_err();
        let text = format!("{err:#}");
        assert!(
            text.contains("NOTES.md") && text.contains("did not write"),
            "{text}"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("NOTES.md")).unwrap(),
            "mine"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
            "first"
        );
        std::fs::remove_file(dir.join("NOTES.md")).unwrap();
        write_run(root.path(), "second").unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
            "second"
        );
    }

    #[test]
    fn a_folder_without_the_marker_is_ours_only_if_it_holds_nothing_but_our_outputs() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("step");
        // A folder of a version before the marker (today's committed results/): replaced, and
        // marked.
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["trace.csv", "metrics.json", "timing.json", "response.png"] {
            std::fs::write(dir.join(name), "old").unwrap();
        }
        write_run(root.path(), "new").unwrap();
        assert_eq!(names(&dir), [MARKER, "metrics.json", "trace.csv"]);
        // A metrics.json beside a file of the user's, no marker: refused, both kept.
        std::fs::remove_file(dir.join(MARKER)).unwrap();
        std::fs::write(dir.join("data.xlsx"), "mine").unwrap();
        let err = write_run(root.path(), "newer").unwrap_err();
        assert!(format!("{err:#}").contains("data.xlsx"), "{err:#}");
        assert!(dir.join("data.xlsx").exists() && dir.join("metrics.json").exists());
        // Our names alone, but no metrics.json (a user's own folder of plots): refused.
        let plots = root.path().join("plots");
        std::fs::create_dir_all(&plots).unwrap();
        std::fs::write(plots.join("response.png"), "mine").unwrap();
        let err = replace_folder(root.path(), "plots", |_| Ok(())).unwrap_err();
        assert!(
            err.to_string().contains("is not a run's results folder"),
            "{err}"
        );
        assert!(plots.join("response.png").exists());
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
