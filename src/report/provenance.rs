//! What made an output: the program (its version, the git commit it was built from where
//! known) and the content hashes of the files it read, for the `provenance.json` a run's
//! folder gets and the `*.provenance.json` beside a sweep's result file.
//!
//! A content hash is 64-bit FNV-1a over the file's bytes, as 16 hex digits: no dependency,
//! the same on every machine and build, enough to tell two versions of a file apart (it is
//! no defence against a file made to collide).
//!
//! The commit changes with every commit, so a provenance file is not a deterministic output:
//! `reproduce --check` lists it without comparing it ([`is_provenance`]), as it does the
//! measured files ([`crate::report::measured`]).

use serde::{Deserialize, Serialize};

/// The name of a run folder's provenance file.
pub const FILE: &str = "provenance.json";

/// Whether a file is a provenance record: `provenance.json`, or `<name>.provenance.json`
/// beside a sweep's `<name>.csv`.
pub fn is_provenance(file_name: &str) -> bool {
    file_name == FILE || file_name.ends_with(".provenance.json")
}

/// The git commit this binary was built from (`build.rs` reads it, with `-dirty` when the
/// sources differed from it); None outside a git checkout or without git.
pub const GIT_COMMIT: Option<&str> = option_env!("ANKLE_MPPI_GIT_COMMIT");

/// 64-bit FNV-1a of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The content hash of `bytes`: [`fnv1a64`] as 16 hex digits.
pub fn content_hash(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a64(bytes))
}

/// The program that wrote an output.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Program {
    /// The package's name.
    pub name: String,
    /// Its version (`Cargo.toml`).
    pub version: String,
    /// The git commit it was built from, where known ([`GIT_COMMIT`]).
    pub commit: Option<String>,
}

impl Program {
    /// This binary.
    pub fn this() -> Self {
        Self {
            name: env!("CARGO_PKG_NAME").to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            commit: GIT_COMMIT.map(str::to_string),
        }
    }
}

/// One file an output was made from: its path as given and its [`content_hash`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputFile {
    /// The path as given (`(bundled)` after it when the copy compiled into the binary was
    /// read because no such file exists).
    pub path: String,
    /// [`content_hash`] of the bytes read.
    pub fnv1a64: String,
}

impl InputFile {
    /// The record of `bytes` read from `path`.
    pub fn of(path: impl Into<String>, bytes: &[u8]) -> Self {
        Self {
            path: path.into(),
            fnv1a64: content_hash(bytes),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_is_fnv1a_and_names_are_recognised() {
        // The published FNV-1a 64 test vectors.
        assert_eq!(content_hash(b""), "cbf29ce484222325");
        assert_eq!(content_hash(b"a"), "af63dc4c8601ec8c");
        assert_eq!(content_hash(b"foobar"), "85944171f73967e8");
        assert!(is_provenance("provenance.json"));
        assert!(is_provenance("shard-2-of-8.provenance.json"));
        assert!(!is_provenance("metrics.json"));
        assert_eq!(Program::this().version, env!("CARGO_PKG_VERSION"));
    }
}
