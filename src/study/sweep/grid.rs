//! A checked sweep's grid: its points in order, their identity (the grid hash, with the
//! contents of the model and weights files, [`GridInputs`]), its columns, and the shards it
//! is cut into. [`super::file`] reads and checks the sweep; this expands it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::control::kind::ControllerConfig;
use crate::control::registry::ControllerSpec;
use crate::settings::Value;
use crate::sim::inputs::{InputFile, model_file, weights_file};
use crate::sim::scenario::MappingKind;

use super::axes::{Axis, VariantAxis};
use super::file::{Sweep, SweepError};
use super::rows::columns;

/// One run of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Position in the grid (rows are sorted by it; shards are taken modulo it).
    pub index: usize,
    /// Which of [`Sweep::scenarios`].
    pub scenario: usize,
    /// The controller that runs: one of the scenario's, with the axes applied if it is the
    /// swept one ([`Sweep::target`]).
    pub controller: ControllerSpec,
    /// Whether the axes apply to it (false for the scenario's other controllers, the
    /// baselines run beside it).
    pub swept: bool,
    /// The seed of the run for a seeded controller (the sweep's, or the scenario's own); None
    /// for one without random draws (PD), which runs once.
    pub seed: Option<u64>,
}

impl Point {
    /// The name of the controller that runs.
    pub fn controller_name(&self) -> &str {
        &self.controller.name
    }

    /// The seed of the run (None for a controller without random draws).
    pub fn seed(&self) -> Option<u64> {
        self.seed
    }

    /// The configuration of a swept point (every setting in effect); None for a baseline.
    pub fn swept_settings(&self) -> Option<&dyn ControllerConfig> {
        self.swept.then_some(self.controller.config.as_ref())
    }
}

impl Sweep {
    /// Every combination of the axes' values, the first axis slowest.
    pub(super) fn combinations(&self) -> Vec<Vec<Value>> {
        let mut combos = vec![Vec::new()];
        for (_, values) in &self.axes {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    values.iter().map(move |&v| {
                        let mut c = c.clone();
                        c.push(v);
                        c
                    })
                })
                .collect();
        }
        combos
    }

    /// The whole grid, in order: per scenario its baselines (every controller but the swept
    /// one, in the scenario's order: once, or once per seed if seeded), then every
    /// combination of the axes times every seed for the swept controller ([`Sweep::target`]).
    pub fn points(&self) -> Vec<Point> {
        self.try_points()
            .expect("every point was checked when the sweep was read")
    }

    /// As [`Sweep::points`], each swept setting checked by the controller's kind.
    ///
    /// # Errors
    /// The kind's refusal of an axis value, naming the scenario and the setting.
    pub(super) fn try_points(&self) -> Result<Vec<Point>, String> {
        let mut points = Vec::new();
        let combos = self.combinations();
        for (si, sc) in self.scenarios.iter().enumerate() {
            let seeds = self.seeds.clone().unwrap_or_else(|| vec![sc.scenario.seed]);
            let mut push = |controller: &ControllerSpec, swept: bool, seed: Option<u64>| {
                points.push(Point {
                    index: points.len(),
                    scenario: si,
                    controller: controller.clone(),
                    swept,
                    seed,
                });
            };
            // A run depends on the seed if its controller or the scenario's robot draws.
            let noisy = sc.scenario.plant.spec().draws_random();
            for c in &sc.scenario.controllers {
                if c.name == self.target {
                    continue;
                }
                if c.kind.seeded || noisy {
                    for &seed in &seeds {
                        push(c, false, Some(seed));
                    }
                } else {
                    push(c, false, None);
                }
            }
            let Some(target) = sc
                .scenario
                .controllers
                .iter()
                .find(|c| c.name == self.target)
            else {
                continue;
            };
            for combo in &combos {
                let mut c = target.clone();
                for ((axis, _), &v) in self.axes.iter().zip(combo) {
                    c = c
                        .with(axis.name(), v)
                        .map_err(|e| format!("axes: scenario '{}': {e}", sc.scenario.name))?;
                }
                if target.kind.seeded || noisy {
                    for &seed in &seeds {
                        push(&c, true, Some(seed));
                    }
                } else {
                    push(&c, true, None);
                }
            }
        }
        Ok(points)
    }

    /// A hash of everything that decides the rows: each scenario as run (reference, limits,
    /// duration, every setting), every point, and the contents of the model and weights files
    /// the runs read (`inputs`; their paths do not count). Two files with the same hash come
    /// from the same grid on the same inputs. FNV-1a 64 over a canonical text (no dependency,
    /// stable across builds).
    pub fn grid_hash(&self, inputs: &GridInputs) -> String {
        let mut text = String::from("ankle-mppi sweep v1\n");
        for sc in &self.scenarios {
            let _ = writeln!(text, "{:?}", sc.scenario);
        }
        for p in self.points() {
            let _ = writeln!(text, "{p:?}");
        }
        let _ = writeln!(text, "model {}", inputs.model.fnv1a64);
        for w in &inputs.weights {
            let _ = writeln!(text, "weights {}", w.as_ref().map_or("-", |w| &w.fnv1a64));
        }
        crate::report::provenance::content_hash(text.as_bytes())
    }

    /// Whether a scenario's robot draws random numbers (so every run depends on the seed).
    pub fn any_robot_draws(&self) -> bool {
        self.scenarios
            .iter()
            .any(|sc| sc.scenario.plant.spec().draws_random())
    }

    /// The CSV columns of this sweep's result file ([`columns`] with its plant axes).
    pub fn columns(&self) -> Vec<String> {
        columns(self.kind, &self.variant_columns())
    }

    /// The scenario axes' CSV columns, their paths.
    pub fn variant_columns(&self) -> Vec<String> {
        self.variant_axes.iter().map(VariantAxis::column).collect()
    }

    /// The axes with more than one value (the ones plotted).
    pub fn swept_axes(&self) -> Vec<(Axis, Vec<Value>)> {
        self.axes
            .iter()
            .filter(|(_, v)| v.len() > 1)
            .cloned()
            .collect()
    }
}

/// The files a sweep's runs read besides its scenario files, by content: the part of a grid's
/// identity ([`Sweep::grid_hash`]) that no scenario holds.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GridInputs {
    /// The MJCF model.
    pub model: InputFile,
    /// Per scenario of the sweep, in [`Sweep::scenarios`] order: the weights its network
    /// mapping reads (its own `weights`, or the sweep's), None for the exact mapping.
    pub weights: Vec<Option<InputFile>>,
}

impl GridInputs {
    /// Reads the model and every scenario's weights file (each file once).
    ///
    /// # Errors
    /// [`SweepError::Io`] for a file that cannot be read.
    pub fn read(sweep: &Sweep, model: &Path, weights: &Path) -> Result<Self, SweepError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| SweepError::Io { path, source }
        };
        let mut read: BTreeMap<PathBuf, InputFile> = BTreeMap::new();
        let mut per_scenario = Vec::new();
        for sc in &sweep.scenarios {
            if sc.scenario.mapping == MappingKind::Exact {
                per_scenario.push(None);
                continue;
            }
            let path = sc.scenario.weights.as_deref().unwrap_or(weights);
            if !read.contains_key(path) {
                read.insert(path.to_path_buf(), weights_file(path).map_err(io(path))?);
            }
            per_scenario.push(read.get(path).cloned());
        }
        Ok(Self {
            model: model_file(model).map_err(io(model))?,
            weights: per_scenario,
        })
    }

    /// The inputs whose contents differ from `earlier`'s: (which, `earlier`'s file, this
    /// one's), each weights file once.
    pub fn differences(&self, earlier: &GridInputs) -> Vec<(&'static str, InputFile, InputFile)> {
        let mut out = Vec::new();
        if self.model.fnv1a64 != earlier.model.fnv1a64 {
            out.push(("model", earlier.model.clone(), self.model.clone()));
        }
        for (now, then) in self.weights.iter().zip(&earlier.weights) {
            if let (Some(then), Some(now)) = (then, now)
                && then.fnv1a64 != now.fnv1a64
            {
                let d = ("weights", then.clone(), now.clone());
                if !out.contains(&d) {
                    out.push(d);
                }
            }
        }
        out
    }
}

/// A slice of the grid: the points whose index is `k - 1` modulo `m` (`k` counts from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, 1..=m.
    pub k: usize,
    /// How many slices.
    pub m: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("--shard '{s}' must be K/M with 1 <= K <= M, e.g. 2/8");
        let (k, m) = s.split_once('/').ok_or_else(bad)?;
        let (k, m): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            m.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > m {
            return Err(bad());
        }
        Ok(Shard { k, m })
    }
}

impl Shard {
    /// Whether this shard runs grid point `index`.
    pub fn contains(self, index: usize) -> bool {
        index % self.m == self.k - 1
    }
}
