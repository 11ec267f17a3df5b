//! The committed scenario and sweep files, compiled into the binary, so that a scenario's
//! name works from any folder (`ankle-mppi run step`) and an installed binary needs no
//! checkout. A file on disk always comes first: a path as given, then
//! `scenarios/<name>.toml` under the working directory; the bundled copy only where neither
//! exists. A test keeps this list equal to `scenarios/`.

use std::path::{Path, PathBuf};

use crate::sim::reference::Reference;
use crate::sim::scenario::{Scenario, ScenarioError};

/// Every `scenarios/*.toml`: (name, text).
pub const SCENARIOS: [(&str, &str); 9] = [
    ("sine", include_str!("../../scenarios/sine.toml")),
    (
        "sine_feedforward",
        include_str!("../../scenarios/sine_feedforward.toml"),
    ),
    ("spline", include_str!("../../scenarios/spline.toml")),
    (
        "spline_feedforward",
        include_str!("../../scenarios/spline_feedforward.toml"),
    ),
    ("step", include_str!("../../scenarios/step.toml")),
    (
        "step_independent",
        include_str!("../../scenarios/step_independent.toml"),
    ),
    (
        "step_limit_above",
        include_str!("../../scenarios/step_limit_above.toml"),
    ),
    (
        "step_limit_below",
        include_str!("../../scenarios/step_limit_below.toml"),
    ),
    (
        "step_n3000",
        include_str!("../../scenarios/step_n3000.toml"),
    ),
];

/// Every `scenarios/sweeps/*.toml`: (name, text).
pub const SWEEPS: [(&str, &str); 7] = [
    (
        "limit_below",
        include_str!("../../scenarios/sweeps/limit_below.toml"),
    ),
    (
        "literal",
        include_str!("../../scenarios/sweeps/literal.toml"),
    ),
    (
        "mismatch",
        include_str!("../../scenarios/sweeps/mismatch.toml"),
    ),
    (
        "mppi_variants",
        include_str!("../../scenarios/sweeps/mppi_variants.toml"),
    ),
    (
        "population",
        include_str!("../../scenarios/sweeps/population.toml"),
    ),
    (
        "robustness",
        include_str!("../../scenarios/sweeps/robustness.toml"),
    ),
    (
        "sampling",
        include_str!("../../scenarios/sweeps/sampling.toml"),
    ),
];

/// Every `scenarios/faults/*.toml`: (name, text).
pub const FAULTS: [(&str, &str); 7] = [
    (
        "encoder_dropout",
        include_str!("../../scenarios/faults/encoder_dropout.toml"),
    ),
    (
        "encoder_freeze",
        include_str!("../../scenarios/faults/encoder_freeze.toml"),
    ),
    (
        "encoder_jump",
        include_str!("../../scenarios/faults/encoder_jump.toml"),
    ),
    (
        "mapping_fail",
        include_str!("../../scenarios/faults/mapping_fail.toml"),
    ),
    (
        "torque_half",
        include_str!("../../scenarios/faults/torque_half.toml"),
    ),
    (
        "torque_loss",
        include_str!("../../scenarios/faults/torque_loss.toml"),
    ),
    (
        "torque_spike",
        include_str!("../../scenarios/faults/torque_spike.toml"),
    ),
];

/// The bundled scenario called `name` (of `scenarios/`, then of `scenarios/faults/`), with
/// the path it stands for.
pub fn scenario(name: &str) -> Option<(&'static str, String)> {
    if let Some((_, t)) = SCENARIOS.iter().find(|(n, _)| *n == name) {
        return Some((t, format!("scenarios/{name}.toml")));
    }
    FAULTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| (*t, format!("scenarios/faults/{name}.toml")))
}

/// The bundled sweep file called `name`.
pub fn sweep(name: &str) -> Option<&'static str> {
    SWEEPS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Whether `entry` is a bare name (no `.toml`, no folder), which may name a bundled file.
pub fn is_name(entry: &Path) -> bool {
    entry.extension().is_none() && entry.components().count() == 1
}

/// Where a scenario argument points: the file itself if it exists; for a bare name,
/// `<dir>/<name>.toml` or `<dir>/faults/<name>.toml` if it exists (`run`: `scenarios/` under
/// the working directory; a sweep: its scenarios folder), else the bundled scenario of that
/// name. Returns the scenario, its reference, and the path that names it in
/// messages and outputs (`scenarios/<name>.toml (bundled)` for a bundled one).
///
/// # Errors
/// [`ScenarioError::Io`] naming the path when there is no such file and, for a bare name, no
/// such bundled scenario (the message lists them); otherwise as [`Scenario::parse`].
pub fn load_scenario(
    entry: &Path,
    dir: &Path,
) -> Result<(Scenario, Reference, PathBuf), ScenarioError> {
    if entry.is_file() || !is_name(entry) {
        let (s, r) = Scenario::load(entry)?;
        return Ok((s, r, entry.to_path_buf()));
    }
    let name = entry.display().to_string();
    let local = dir.join(format!("{name}.toml"));
    for file in [
        local.clone(),
        dir.join("faults").join(format!("{name}.toml")),
    ] {
        if file.is_file() {
            let (s, r) = Scenario::load(&file)?;
            return Ok((s, r, file));
        }
    }
    match scenario(&name) {
        Some((text, path)) => {
            let label = PathBuf::from(format!("{path} (bundled)"));
            let (s, r) = Scenario::parse(text, &label)?;
            Ok((s, r, label))
        }
        None => Err(ScenarioError::Io {
            path: entry.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "no such file, no {}, and no bundled scenario of that name (bundled: {}; \
                     faults: {})",
                    local.display(),
                    SCENARIOS.map(|(n, _)| n).join(", "),
                    FAULTS.map(|(n, _)| n).join(", ")
                ),
            ),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on_disk(dir: &str) -> Vec<(String, String)> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
        let mut files: Vec<(String, String)> = std::fs::read_dir(&root)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| {
                (
                    p.file_stem().unwrap().to_string_lossy().into_owned(),
                    std::fs::read_to_string(&p).unwrap(),
                )
            })
            .collect();
        files.sort();
        files
    }

    #[test]
    fn the_bundle_is_every_committed_scenario_and_sweep_file() {
        let bundled = |list: &[(&str, &str)]| -> Vec<(String, String)> {
            list.iter()
                .map(|(n, t)| (n.to_string(), t.to_string()))
                .collect()
        };
        assert_eq!(
            bundled(&SCENARIOS),
            on_disk("scenarios"),
            "scenarios/*.toml"
        );
        assert_eq!(
            bundled(&SWEEPS),
            on_disk("scenarios/sweeps"),
            "scenarios/sweeps/*.toml"
        );
        assert_eq!(
            bundled(&FAULTS),
            on_disk("scenarios/faults"),
            "scenarios/faults/*.toml"
        );
        for (name, text) in SCENARIOS.iter().chain(&FAULTS) {
            Scenario::parse(text, Path::new(name)).unwrap();
        }
    }

    #[test]
    fn a_bare_name_resolves_and_an_unknown_one_lists_the_bundle() {
        assert!(is_name(Path::new("step")));
        assert!(!is_name(Path::new("step.toml")) && !is_name(Path::new("a/step")));
        let (s, _, _) =
            load_scenario(Path::new("step_limit_below"), Path::new("scenarios")).unwrap();
        assert_eq!(s.name, "step_limit_below");
        let err = anyhow::Error::from(
            load_scenario(Path::new("no_such_scenario"), Path::new("scenarios")).unwrap_err(),
        );
        let text = format!("{err:#}");
        assert!(
            text.contains("no_such_scenario") && text.contains("bundled: sine"),
            "{text}"
        );
    }
}
