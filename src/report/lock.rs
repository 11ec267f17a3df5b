//! One writer per output folder: a lock file `.ankle-mppi.lock` holding the writer's pid.
//!
//! Two runs or sweeps into one folder would interleave their files, or one would silently
//! replace the other's grid. The second writer is refused instead, with the holder's pid in
//! the message. A lock whose process is gone (a killed run) is taken over. The lock file is
//! removed when the writer finishes, or fails, by [`DirLock`]'s drop.
//!
//! Liveness is read from `/proc/<pid>` (Linux). Where that does not exist, every lock counts
//! as held, so nothing is overwritten by mistake.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The lock file's name in the folder it guards (hidden, so `reproduce --check` and
/// listings skip it).
pub const LOCK_FILE: &str = ".ankle-mppi.lock";

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another live process writes there.
    #[error(
        "{} is being written by another ankle-mppi process (pid {pid}); wait for it to finish, or pick another --out (lock file {})",
        dir.display(),
        dir.join(LOCK_FILE).display()
    )]
    Held {
        /// The folder.
        dir: PathBuf,
        /// The holder's pid.
        pid: u32,
    },
    /// The output folder, or a folder above it, is a file.
    #[error(
        "{} is a file, not a folder: an output folder (--out) must be a folder, or a path that does not exist yet",
        path.display()
    )]
    NotAFolder {
        /// The file in the way.
        path: PathBuf,
    },
    /// The folder or its lock file cannot be created or read.
    #[error("cannot lock {}", path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// A held lock on a folder; released when dropped (by the guard that took it: a lock this
/// process already holds is lent again, and the inner guard leaves it in place).
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
    owner: bool,
}

/// Whether process `pid` runs (from `/proc`; without `/proc`, every process counts as
/// running, so nothing is taken over by mistake).
pub(super) fn alive(pid: u32) -> bool {
    !Path::new("/proc/self").exists() || Path::new(&format!("/proc/{pid}")).exists()
}

/// Creates `dir` and the folders above it; a file where a folder belongs is named as such
/// (not as the operating system's "File exists" or "Not a directory").
fn create_folder(dir: &Path) -> Result<(), LockError> {
    if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
        return Err(LockError::NotAFolder {
            path: file.to_path_buf(),
        });
    }
    std::fs::create_dir_all(dir).map_err(|source| LockError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

impl DirLock {
    /// Locks `dir` for this process, creating it if needed.
    ///
    /// # Errors
    /// [`LockError::Held`] when another live process holds it; [`LockError::Io`] when the
    /// folder or the file cannot be made.
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        create_folder(dir)?;
        Self::take(dir.join(LOCK_FILE), dir)
    }

    /// Locks the folder `parent/name` by a lock file beside it, `parent/.name.lock`, for a
    /// folder that is replaced as a whole (a run's outputs, [`crate::report::output`]).
    ///
    /// # Errors
    /// As for [`DirLock::acquire`].
    pub fn acquire_beside(parent: &Path, name: &str) -> Result<DirLock, LockError> {
        create_folder(parent)?;
        Self::take(parent.join(format!(".{name}.lock")), &parent.join(name))
    }

    fn take(path: PathBuf, dir: &Path) -> Result<DirLock, LockError> {
        let io = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut file) => {
                    writeln!(file, "{}", std::process::id()).map_err(io)?;
                    return Ok(DirLock { path, owner: true });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    match text.trim().parse::<u32>() {
                        // This process writes there already (reproduce, then a scenario).
                        Ok(pid) if pid == std::process::id() => {
                            return Ok(DirLock { path, owner: false });
                        }
                        Ok(pid) if alive(pid) => {
                            return Err(LockError::Held {
                                dir: dir.to_path_buf(),
                                pid,
                            });
                        }
                        // A dead holder, or a file cut short by a kill: take it over.
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => return Err(io(e)),
            }
        }
        Err(io(std::io::Error::other(
            "the lock file came back while taking over a stale one",
        )))
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        if self.owner {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_with_the_holders_pid_and_a_stale_lock_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let lock = DirLock::acquire(&out).unwrap();
        // The same process again: lent, and left in place by the inner guard.
        drop(DirLock::acquire(&out).unwrap());
        assert!(out.join(LOCK_FILE).exists());
        drop(lock);
        assert!(!out.join(LOCK_FILE).exists(), "released on drop");
        // Held by another live process (pid 1 always runs).
        std::fs::write(out.join(LOCK_FILE), "1\n").unwrap();
        let err = DirLock::acquire(&out).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, LockError::Held { pid: 1, .. }), "{text}");
        assert!(text.contains("pid 1)") && text.contains("out"), "{text}");
        // A dead holder (beyond Linux's largest pid) and a half-written file are taken over.
        for stale in ["4194305\n", ""] {
            std::fs::write(out.join(LOCK_FILE), stale).unwrap();
            let lock = DirLock::acquire(&out).unwrap();
            let text = std::fs::read_to_string(out.join(LOCK_FILE)).unwrap();
            assert_eq!(text.trim(), std::process::id().to_string());
            drop(lock);
        }
        // A file where the folder (or one above it) belongs is named as a file.
        let file = dir.path().join("a_file");
        std::fs::write(&file, "x").unwrap();
        for at in [file.clone(), file.join("below")] {
            let err = DirLock::acquire(&at).unwrap_err();
            assert!(
                matches!(&err, LockError::NotAFolder { path } if *path == file),
                "{err}"
            );
            assert!(err.to_string().contains("is a file, not a folder"), "{err}");
        }
        assert!(DirLock::acquire_beside(&file, "step").is_err());
        // Beside a folder: the lock file is a sibling.
        let beside = DirLock::acquire_beside(dir.path(), "step").unwrap();
        assert!(dir.path().join(".step.lock").exists());
        drop(beside);
        assert!(!dir.path().join(".step.lock").exists());
    }
}
