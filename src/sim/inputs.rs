//! The files a run reads besides its scenario, by content ([`InputFile`]): the MuJoCo model
//! and the network weights, read as [`crate::plant::Plant::load`] and
//! [`crate::mapping::network::MappingNetwork::load`] read them (the copy compiled into the
//! binary for the default path where no such file exists). A sweep's grid identity and every
//! provenance record hold their hashes, so a model or weights file changed between two runs
//! is seen.

use std::path::Path;

use crate::mapping::network::{BUNDLED_WEIGHTS_JSON, DEFAULT_WEIGHTS};
use crate::plant::manifest::{RobotManifest, is_manifest};
use crate::plant::{BUNDLED_MODEL_XML, DEFAULT_MODEL};
pub use crate::report::provenance::InputFile;

/// `path` read as the loaders read it: the file, or the bundled text for `default` where no
/// such file exists.
fn read(path: &Path, default: &str, bundled: &str) -> std::io::Result<InputFile> {
    if path == Path::new(default) && !path.exists() {
        return Ok(InputFile::of(
            format!("{} (bundled)", path.display()),
            bundled.as_bytes(),
        ));
    }
    let bytes = std::fs::read(path)?;
    Ok(InputFile::of(path.display().to_string(), &bytes))
}

/// The MJCF model at `path`, or for a robot manifest (`.toml`), the manifest and its model
/// together (a change to either is seen).
///
/// # Errors
/// The file cannot be read.
pub fn model_file(path: &Path) -> std::io::Result<InputFile> {
    if is_manifest(path) {
        let manifest = RobotManifest::load(path).map_err(std::io::Error::other)?;
        let model = read(&manifest.model, DEFAULT_MODEL, BUNDLED_MODEL_XML)?;
        let mut bytes = std::fs::read(path)?;
        bytes.extend_from_slice(model.fnv1a64.as_bytes());
        return Ok(InputFile::of(
            format!("{} ({})", path.display(), model.path),
            &bytes,
        ));
    }
    read(path, DEFAULT_MODEL, BUNDLED_MODEL_XML)
}

/// The network weights at `path`.
///
/// # Errors
/// The file cannot be read.
pub fn weights_file(path: &Path) -> std::io::Result<InputFile> {
    read(path, DEFAULT_WEIGHTS, BUNDLED_WEIGHTS_JSON)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_copy_hashes_as_the_committed_file() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let committed = model_file(&root.join(DEFAULT_MODEL)).unwrap();
        // A default path that does not exist (a folder without assets/): the bundled copy.
        let gone = Path::new("/nonexistent/ankle.xml");
        let bundled = read(gone, "/nonexistent/ankle.xml", BUNDLED_MODEL_XML).unwrap();
        assert_eq!(bundled.fnv1a64, committed.fnv1a64);
        assert_eq!(bundled.path, "/nonexistent/ankle.xml (bundled)");
        let weights = weights_file(&root.join(DEFAULT_WEIGHTS)).unwrap();
        let gone = Path::new("/nonexistent/nn.json");
        let bundled = read(gone, "/nonexistent/nn.json", BUNDLED_WEIGHTS_JSON).unwrap();
        assert_eq!(bundled.fnv1a64, weights.fnv1a64);
        assert!(model_file(gone).is_err(), "another path is read or refused");
    }
}
