//! Atomic file output: every file under `results/` holds either its old content or its complete
//! new content, never a torn write from an interrupted run.
//!
//! Each writer fills a temporary file in the target's own directory (so the final step is a
//! rename within one file system), flushes it to disk (`fsync`), then renames it over the
//! target. On any error the temporary file is removed and the old target is left as it was.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

/// A file could not be written. Each variant names the target path; the cause is the source.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target's parent directory could not be created.
    #[error("cannot create directory {}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// Writing, flushing or renaming into place failed; the old target is untouched.
    #[error("cannot write {}", path.display())]
    Write {
        /// The target file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// The value could not be serialised as JSON; nothing was written.
    #[error("cannot serialise JSON for {}", path.display())]
    Json {
        /// The target file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// The data to write are inconsistent (a programming error); nothing was written.
    #[error("cannot write {}: {message}", path.display())]
    Invalid {
        /// The target file.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
}

/// Replaces `path` with `bytes` atomically, creating missing parent directories.
///
/// # Errors
/// [`OutputError::CreateDir`] or [`OutputError::Write`]; the old file is then untouched and no
/// temporary file remains.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Replaces `path` atomically with what `write` streams into the writer it is given (buffered),
/// e.g. a `csv::Writer` built on it. The target is replaced only if `write` returns `Ok`.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("run/step.csv");
/// ankle_mppi::report::output::write_atomic_with(&path, |w| {
///     let mut csv = csv::Writer::from_writer(w);
///     csv.write_record(["t", "pitch"])?;
///     csv.write_record(["0.001", "0.25"])?;
///     csv.flush()
/// })
/// .unwrap();
/// assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,pitch\n0.001,0.25\n");
/// ```
///
/// # Errors
/// As [`write_atomic`]; an error returned by `write` becomes [`OutputError::Write`].
pub fn write_atomic_with<F>(path: &Path, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let temp = TempFile::beside(path, ".tmp")?;
    let result = (|| {
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp.path)?;
        let mut writer = BufWriter::new(file);
        write(&mut writer)?;
        let file = writer
            .into_inner()
            .map_err(io::IntoInnerError::into_error)?;
        file.sync_all()
    })();
    result.map_err(|source| write_error(path, source))?;
    temp.commit(path)
}

/// Replaces `path` atomically with `value` as pretty-printed JSON and a final newline.
///
/// # Errors
/// [`OutputError::Json`] before anything is written, else as [`write_atomic`].
pub fn write_json_atomic<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), OutputError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| OutputError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Replaces `path` atomically with a file that `write` creates itself at the temporary path it
/// is given, for writers that only take a path (an image encoder). The temporary name ends in
/// `temp_suffix`, so a writer that picks its format from the extension (".tmp.png") works.
///
/// # Errors
/// As [`write_atomic`]; an error returned by `write` becomes [`OutputError::Write`].
pub fn write_atomic_via_path<F>(path: &Path, temp_suffix: &str, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&Path) -> io::Result<()>,
{
    let temp = TempFile::beside(path, temp_suffix)?;
    let result = (|| {
        write(&temp.path)?;
        // The writer closed its file; reopen it only to flush it to disk before the rename.
        File::open(&temp.path)?.sync_all()
    })();
    result.map_err(|source| write_error(path, source))?;
    temp.commit(path)
}

fn write_error(path: &Path, source: io::Error) -> OutputError {
    OutputError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// A temporary file beside a target; removed on drop unless committed.
struct TempFile {
    path: PathBuf,
    dir: PathBuf,
    committed: bool,
}

impl TempFile {
    /// Creates the target's parent directory and picks a fresh temporary name in it (the
    /// process id and a counter keep concurrent writers, threads or processes, apart).
    fn beside(target: &Path, suffix: &str) -> Result<Self, OutputError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let Some(name) = target.file_name() else {
            return Err(write_error(
                target,
                io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"),
            ));
        };
        let dir = match target.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&dir).map_err(|source| OutputError::CreateDir {
            path: dir.clone(),
            source,
        })?;
        let seq = COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_name = format!(
            ".{}.{}-{seq}{suffix}",
            name.to_string_lossy(),
            std::process::id()
        );
        Ok(Self {
            path: dir.join(temp_name),
            dir,
            committed: false,
        })
    }

    /// Renames the finished temporary file over `target`.
    fn commit(mut self, target: &Path) -> Result<(), OutputError> {
        fs::rename(&self.path, target).map_err(|source| write_error(target, source))?;
        self.committed = true;
        // Persist the rename itself. Best effort: the data is already complete either way,
        // and some file systems refuse to sync a directory.
        #[cfg(unix)]
        if let Ok(dir) = File::open(&self.dir) {
            let _ = dir.sync_all();
        }
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            // The file may never have been created; nothing to report either way.
            let _ = fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names in `dir`, sorted, so a test can assert that no temporary file was left.
    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn writes_and_replaces_creating_parents() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a/b/out.txt");
        write_atomic(&path, b"first").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"first");
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(entries(&dir.path().join("a/b")), ["out.txt"]);
    }

    #[test]
    fn failing_writer_keeps_old_content_and_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        write_atomic(&path, b"old").unwrap();
        let err = write_atomic_with(&path, |w| {
            w.write_all(b"partial new content")?;
            Err(io::Error::other("simulated failure half-way"))
        })
        .unwrap_err();
        assert!(matches!(&err, OutputError::Write { path: p, .. } if p == &path));
        assert!(err.to_string().contains("out.csv"), "{err}");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(dir.path()), ["out.csv"]);
    }

    #[test]
    fn failing_path_writer_keeps_old_content_and_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("fig.png");
        write_atomic(&path, b"old").unwrap();
        let err = write_atomic_via_path(&path, ".tmp.png", |temp| {
            assert!(temp.to_string_lossy().ends_with(".tmp.png"));
            assert_eq!(temp.parent(), path.parent());
            fs::write(temp, b"partial")?;
            Err(io::Error::other("encoder failed"))
        })
        .unwrap_err();
        assert!(matches!(err, OutputError::Write { .. }));
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(dir.path()), ["fig.png"]);

        write_atomic_via_path(&path, ".tmp.png", |temp| fs::write(temp, b"new")).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(entries(dir.path()), ["fig.png"]);
    }

    #[test]
    fn failed_rename_onto_a_directory_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("occupied");
        fs::create_dir(&path).unwrap();
        fs::write(path.join("keep"), b"x").unwrap();
        assert!(write_atomic(&path, b"data").is_err());
        assert_eq!(entries(dir.path()), ["occupied"]);
        assert_eq!(entries(&path), ["keep"]);
    }

    #[test]
    fn parent_that_is_a_file_is_a_create_dir_error() {
        let dir = tempfile::tempdir().unwrap();
        let blocker = dir.path().join("blocker");
        fs::write(&blocker, b"").unwrap();
        let err = write_atomic(&blocker.join("out.txt"), b"data").unwrap_err();
        assert!(matches!(err, OutputError::CreateDir { .. }), "{err:?}");
    }

    #[test]
    fn json_is_pretty_with_final_newline() {
        #[derive(Serialize)]
        struct Summary {
            rmse: f64,
            label: &'static str,
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        let summary = Summary {
            rmse: 0.0036,
            label: "pitch",
        };
        write_json_atomic(&path, &summary).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text, "{\n  \"rmse\": 0.0036,\n  \"label\": \"pitch\"\n}\n");
    }

    #[test]
    fn json_error_writes_nothing() {
        // serde_json refuses maps whose keys are not strings.
        let mut map = std::collections::BTreeMap::new();
        map.insert((1, 2), 3);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.json");
        let err = write_json_atomic(&path, &map).unwrap_err();
        assert!(matches!(err, OutputError::Json { .. }));
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn path_without_file_name_is_an_error() {
        let err = write_atomic(Path::new(".."), b"x").unwrap_err();
        assert!(matches!(err, OutputError::Write { .. }));
    }
}
