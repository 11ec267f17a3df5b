//! A run's `provenance.json`: what made its outputs, so that a run with
//! `--set plant.profile=hardware --set mppi.temperature=7` can be told from the plain run by
//! its folder alone. It records the program ([`Program`]: version and git commit), the
//! scenario file and the command line's changes to it, the model and weights files by content
//! ([`RunInputs`]), and the resolved settings in effect: the plant's (every key of the
//! `[plant]` table after its profile, [`PlantSpec`]) and every
//! controller's (every setting of its kind, [`controller_settings`]).
//!
//! The commit changes with every commit, so the file is not compared by `reproduce --check`
//! ([`crate::report::provenance`]); everything else in it is the same on every machine.

use std::path::Path;

use serde::Serialize;

use crate::control::kind::settings_of;
use crate::control::mppi::MppiSettings;
use crate::control::registry::ControllerSpec;
use crate::plant::spec::PlantSpec;
use crate::plant::{ModelSource, Plant};
use crate::report::provenance::{InputFile, Program};
use crate::sim::inputs::weights_file;
use crate::sim::scenario::{MappingKind, Scenario};

/// The files a run read: the scenario file (by path), the model and the weights (by content).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RunInputs {
    /// The scenario file as given (a committed scenario's name reads `scenarios/<name>.toml`,
    /// or the copy compiled into the binary).
    pub scenario_file: String,
    /// The MJCF model the plant was compiled from.
    pub model: InputFile,
    /// The network weights; None for the exact mapping.
    pub weights: Option<InputFile>,
    /// The robot's manifest, for a robot other than the default one (whose names and files
    /// a plain model path has).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<InputFile>,
}

impl RunInputs {
    /// The inputs of `scenario` run on `plant`: its model as loaded, and the weights its
    /// mapping reads (its own `weights`, else `default_weights`).
    ///
    /// # Errors
    /// A file that cannot be read.
    pub fn read(
        plant: &Plant,
        scenario: &Scenario,
        scenario_file: &Path,
        default_weights: &Path,
    ) -> anyhow::Result<Self> {
        let model = match plant.source() {
            ModelSource::File(path) => {
                let bytes = std::fs::read(path).map_err(|e| {
                    anyhow::anyhow!("cannot read the model {}: {e}", path.display())
                })?;
                InputFile::of(path.display().to_string(), &bytes)
            }
            ModelSource::Xml(text) => {
                let bundled = text == crate::plant::BUNDLED_MODEL_XML;
                let path = plant.path().display();
                let path = if bundled {
                    format!("{path} (bundled)")
                } else {
                    path.to_string()
                };
                InputFile::of(path, text.as_bytes())
            }
        };
        let weights = match scenario.mapping {
            MappingKind::Exact => None,
            MappingKind::Network => {
                let path = scenario.weights.as_deref().unwrap_or(default_weights);
                Some(weights_file(path).map_err(|e| {
                    anyhow::anyhow!("cannot read the weights {}: {e}", path.display())
                })?)
            }
        };
        let manifest = &plant.manifest().path;
        let robot = if manifest == Path::new(crate::plant::manifest::BUNDLED_MANIFEST_PATH) {
            None
        } else {
            let bytes = std::fs::read(manifest).map_err(|e| {
                anyhow::anyhow!("cannot read the robot manifest {}: {e}", manifest.display())
            })?;
            Some(InputFile::of(manifest.display().to_string(), &bytes))
        };
        Ok(Self {
            scenario_file: scenario_file.display().to_string(),
            model,
            weights,
            robot,
        })
    }
}

/// A controller's resolved settings: every setting of its kind in effect (the scenario's,
/// over the kind's defaults, with the command line's changes), nested tables included.
pub fn controller_settings(spec: &ControllerSpec) -> serde_json::Value {
    let mut settings =
        serde_json::to_value(spec.config.to_table()).unwrap_or(serde_json::Value::Null);
    // MPPI's nested table (`model`, the actuator loop of its rollouts) is no single value.
    if let (Some(mppi), Some(map)) = (
        settings_of::<MppiSettings>(spec.config.as_ref()),
        settings.as_object_mut(),
    ) && let Ok(model) = serde_json::to_value(&mppi.model)
    {
        map.insert("model".into(), model);
    }
    settings
}

/// One controller of a provenance record.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerRecord {
    /// Its name in the scenario.
    pub name: String,
    /// Its kind.
    pub kind: String,
    /// [`controller_settings`].
    pub settings: serde_json::Value,
}

impl ControllerRecord {
    /// The record of `spec`.
    pub fn of(spec: &ControllerSpec) -> Self {
        Self {
            name: spec.name.clone(),
            kind: spec.kind.kind.to_string(),
            settings: controller_settings(spec),
        }
    }
}

/// The scenario as run, apart from its controllers and plant.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioRecord {
    /// Its name.
    pub name: String,
    /// The seed of the controllers' and the robot's draws.
    pub seed: u64,
    /// The mapping the controllers see.
    pub mapping: MappingKind,
    /// Its length, s.
    pub duration_s: f64,
    /// The `[plant]` table's profile.
    pub plant_profile: String,
    /// The plant's resolved settings: the profile's values under the table's own.
    pub plant: PlantSpec,
    /// Every controller, in the scenario's order.
    pub controllers: Vec<ControllerRecord>,
}

impl ScenarioRecord {
    /// The record of `scenario`.
    pub fn of(scenario: &Scenario) -> Self {
        Self {
            name: scenario.name.clone(),
            seed: scenario.seed,
            mapping: scenario.mapping,
            duration_s: scenario.duration_s,
            plant_profile: scenario.plant.profile_name().to_string(),
            plant: scenario.plant.spec().clone(),
            controllers: scenario
                .controllers
                .iter()
                .map(ControllerRecord::of)
                .collect(),
        }
    }
}

/// What a run folder's `provenance.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RunProvenance {
    /// The program that ran it.
    pub program: Program,
    /// The command line's changes to the scenario file, as given (`--set mppi.temperature=7`,
    /// `--seed 3`, `--mapping exact`); empty for a run of the file as it is.
    pub overrides: Vec<String>,
    /// The files read.
    pub inputs: RunInputs,
    /// The scenario as run.
    pub scenario: ScenarioRecord,
}

impl RunProvenance {
    /// The record of `scenario` run from `inputs` with `overrides`.
    pub fn new(scenario: &Scenario, inputs: &RunInputs, overrides: &[String]) -> Self {
        Self {
            program: Program::this(),
            overrides: overrides.to_vec(),
            inputs: inputs.clone(),
            scenario: ScenarioRecord::of(scenario),
        }
    }
}
