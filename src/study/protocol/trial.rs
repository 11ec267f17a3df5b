//! A trial: the shortened step scenarios with only the tuned controller, run over the seeds
//! on a plant per worker, scored (IAE against the clipped reference) and checked for
//! admissibility.

use std::path::PathBuf;

use serde::Serialize;

use crate::control::pd::PdSettings;
use crate::control::registry::ControllerSpec;
use crate::plant::Plant;
use crate::settings::Value;
use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::metrics::RunStatus;
use crate::sim::reference::Reference;
use crate::sim::scenario::Scenario;
use crate::study::hardware::hardware_scenario;
use crate::study::paths::Paths;

use super::{
    FAILED_OBJECTIVE, MAX_OVERSHOOT_RAD, MAX_SATURATED_SHARE, MAX_VIOLATION_RAD, PENALTY, PROFILES,
    TRIAL_AFTER_S, TRIAL_SEEDS,
};

/// What one run of a trial measured.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RunScore {
    /// IAE against the clipped reference, both joints, from the step on, rad s.
    pub iae_rad_s: f64,
    /// Largest limit violation, rad.
    pub violation_rad: f64,
    /// Largest overshoot past the clipped target, rad.
    pub overshoot_rad: f64,
    /// Share of ticks with a torque cut at a motor limit.
    pub saturated_share: f64,
    /// Share of ticks on a controller fallback.
    pub fallback_share: f64,
    /// Whether the run was degraded.
    pub degraded: bool,
}

impl RunScore {
    /// Whether `other` measured the same, bit for bit.
    pub(super) fn same_as(&self, other: &Self) -> bool {
        let bits = |r: &Self| {
            [
                r.iae_rad_s,
                r.violation_rad,
                r.overshoot_rad,
                r.saturated_share,
                r.fallback_share,
            ]
            .map(f64::to_bits)
        };
        bits(self) == bits(other) && self.degraded == other.degraded
    }
}

/// One trial: a point of the search and its nine runs' worst.
#[derive(Debug, Clone, Serialize)]
pub struct Trial {
    /// 0 for the start, then in CMA-ES's order.
    pub index: usize,
    /// CMA-ES's generation (0: the start).
    pub generation: usize,
    /// The searched numbers, in [`dims`](super::dims) order.
    pub values: Vec<f64>,
    /// IAE, summed over the scenarios, mean over the seeds, rad s (infinite if a run failed).
    pub iae_rad_s: f64,
    /// Largest violation over the runs, rad.
    pub violation_rad: f64,
    /// Largest overshoot past the clipped target, rad.
    pub overshoot_rad: f64,
    /// Largest saturated share.
    pub saturated_share: f64,
    /// Largest fallback share.
    pub fallback_share: f64,
    /// Whether it meets every bound.
    pub admissible: bool,
    /// Why not, in words ("" if admissible).
    pub reason: String,
    /// What CMA-ES minimised.
    pub objective: f64,
}

impl Trial {
    pub(super) fn of(
        index: usize,
        generation: usize,
        values: Vec<f64>,
        runs: Result<Vec<RunScore>, String>,
        seeds: u64,
    ) -> Self {
        let runs = match runs {
            Ok(r) => r,
            Err(why) => {
                return Self {
                    index,
                    generation,
                    values,
                    iae_rad_s: f64::INFINITY,
                    violation_rad: f64::NAN,
                    overshoot_rad: f64::NAN,
                    saturated_share: f64::NAN,
                    fallback_share: f64::NAN,
                    admissible: false,
                    reason: why,
                    objective: FAILED_OBJECTIVE,
                };
            }
        };
        let worst = |f: fn(&RunScore) -> f64| runs.iter().map(f).fold(0.0, f64::max);
        let iae = runs.iter().map(|r| r.iae_rad_s).sum::<f64>() / seeds as f64;
        let violation = worst(|r| r.violation_rad);
        let overshoot = worst(|r| r.overshoot_rad);
        let saturated = worst(|r| r.saturated_share);
        let fallback = worst(|r| r.fallback_share);
        let degraded = runs.iter().any(|r| r.degraded);
        let mut reasons = Vec::new();
        let mut excess = 0.0;
        for (what, v, bound) in [
            ("violation", violation, MAX_VIOLATION_RAD),
            ("overshoot", overshoot, MAX_OVERSHOOT_RAD),
            ("saturation", saturated, MAX_SATURATED_SHARE),
        ] {
            if v > bound {
                reasons.push(what);
                excess += v / bound - 1.0;
            }
        }
        if degraded {
            reasons.push("degraded");
            excess += 1.0;
        }
        let finite = iae.is_finite();
        if !finite {
            reasons.push("non-finite IAE");
        }
        Self {
            index,
            generation,
            values,
            iae_rad_s: iae,
            violation_rad: violation,
            overshoot_rad: overshoot,
            saturated_share: saturated,
            fallback_share: fallback,
            admissible: reasons.is_empty(),
            reason: reasons.join(" + "),
            objective: if finite {
                iae + PENALTY * excess
            } else {
                FAILED_OBJECTIVE
            },
        }
    }
}

/// One controller's search on one profile.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The profile.
    pub profile: String,
    /// The controller's name in the scenario files.
    pub controller: String,
    /// Its kind.
    pub kind: &'static str,
    /// The searched numbers' names.
    pub dims: Vec<String>,
    /// Seeds per scenario after the start (1 where the seed changed nothing).
    pub seeds: u64,
    /// Every trial, in order.
    pub trials: Vec<Trial>,
    /// The best admissible trial's index (None: none admissible).
    pub best: Option<usize>,
    /// The chosen trial: `best`, or without an admissible one the least objective.
    pub chosen: usize,
    /// The chosen settings as `name = value`.
    pub settings: Vec<(String, String)>,
    /// Wall time, s (measured).
    #[serde(skip)]
    pub seconds: f64,
}

/// What the search needs to run trials: the base scenarios and a plant per worker.
pub(super) struct Bench {
    /// Per scenario: the scenario with only the tuned controller, shortened, and its file.
    bases: Vec<(Scenario, Reference, PathBuf)>,
    plants: Vec<Plant>,
    /// Seeds per scenario: [`TRIAL_SEEDS`], or 1 once the start showed that the seed changes
    /// nothing for this controller on this robot.
    pub(super) seeds: u64,
}

pub(super) fn scenario_for(
    paths: &Paths,
    profile: &str,
    name: &str,
    controller: &str,
) -> anyhow::Result<(Scenario, Reference, ControllerSpec)> {
    let file = paths.scenarios.join(format!("{name}.toml"));
    let (loaded, loaded_reference) = Scenario::load(&file)?;
    let (mut scenario, reference) =
        match profile {
            "ideal" => {
                let mut s = loaded;
                s.weights.get_or_insert_with(|| paths.weights.clone());
                (s, loaded_reference)
            }
            "hardware" => {
                // The hardware part's set-up (the profile, the MPC's round trip) with the
                // scenario's own gains: the search starts where the scenario files do.
                let pd = loaded
                    .controllers
                    .iter()
                    .find(|c| crate::control::pd::has_pd_gains(c.kind))
                    .map_or_else(PdSettings::default, |c| PdSettings {
                        kp: pair_of(c, "kp").unwrap_or(crate::control::pd::DEFAULT_KP),
                        kd: pair_of(c, "kd").unwrap_or(crate::control::pd::DEFAULT_KD),
                    });
                let mppi = loaded.controllers.iter().find(|c| c.name == "mppi").map_or(
                    [2000.0, 20.0],
                    |c| {
                        [
                            real_of(c, "kp").unwrap_or(2000.0),
                            real_of(c, "kd").unwrap_or(20.0),
                        ]
                    },
                );
                hardware_scenario(paths, name, &pd, mppi, true)?
            }
            other => anyhow::bail!("unknown profile '{other}' (tuned: {})", PROFILES.join(", ")),
        };
    let Some(spec) = scenario
        .controllers
        .iter()
        .find(|c| c.name == controller)
        .cloned()
    else {
        anyhow::bail!(
            "scenario '{name}' has no controller '{controller}' (its controllers: {})",
            scenario.controller_names()
        );
    };
    scenario.controllers = vec![spec.clone()];
    let reference = crate::study::sweep::shorten(&mut scenario, &reference)?;
    scenario.duration_s = scenario
        .duration_s
        .min(reference.event_time() + TRIAL_AFTER_S);
    Ok((scenario, reference, spec))
}

fn pair_of(c: &ControllerSpec, key: &str) -> Option<[f64; 2]> {
    match c.get(key) {
        Some(Value::Pair(p)) => Some(p),
        _ => None,
    }
}

fn real_of(c: &ControllerSpec, key: &str) -> Option<f64> {
    match c.get(key) {
        Some(Value::Real(x)) => Some(x),
        _ => None,
    }
}

/// The score of one run from its trace and metrics.
fn run_score(run: &experiment::ScenarioRun) -> anyhow::Result<RunScore> {
    let (Some(trace), Some(m)) = (run.traces.first(), run.metrics.first()) else {
        anyhow::bail!("the run has no trace");
    };
    let event = run.reference.event_time();
    let dt = if trace.t.len() > 1 {
        trace.t[1] - trace.t[0]
    } else {
        0.0
    };
    let limits = run.scenario.limits.as_ref();
    let mut iae = 0.0;
    for i in 0..trace.len() {
        if trace.t[i] < event {
            continue;
        }
        for k in 0..2 {
            let d = trace.q_desired[i][k];
            let d = limits.map_or(d, |l| d.clamp(l.lower()[k], l.upper()[k]));
            iae += (d - trace.q_true[i][k]).abs() * dt;
        }
    }
    let ticks = m.health.ticks.max(1) as f64;
    Ok(RunScore {
        iae_rad_s: iae,
        violation_rad: m.max_violation_rad,
        overshoot_rad: m.overshoot_feasible_rad.unwrap_or(0.0),
        saturated_share: m.health.saturated_ticks as f64 / ticks,
        fallback_share: m.health.fallbacks.controller() as f64 / ticks,
        degraded: m.health.status == RunStatus::Degraded,
    })
}

impl Bench {
    pub(super) fn new(
        paths: &Paths,
        bases: Vec<(Scenario, Reference, PathBuf)>,
        threads: usize,
    ) -> anyhow::Result<Self> {
        let plants = (0..threads.max(1))
            .map(|_| Plant::load(&paths.model))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            bases,
            plants,
            seeds: TRIAL_SEEDS,
        })
    }

    /// The runs of `spec`: every scenario over every seed, on the workers in turn; in the
    /// same order whatever the threads. A failed run fails the trial with its message.
    pub(super) fn runs(&mut self, spec: &ControllerSpec) -> Result<Vec<RunScore>, String> {
        let jobs: Vec<(usize, u64)> = (0..self.bases.len())
            .flat_map(|s| (0..self.seeds).map(move |k| (s, k)))
            .collect();
        let workers = self.plants.len();
        let bases = &self.bases;
        let jobs = &jobs;
        let mut done: Vec<(usize, Result<RunScore, String>)> = std::thread::scope(|scope| {
            let handles: Vec<_> = self
                .plants
                .iter_mut()
                .enumerate()
                .map(|(w, plant)| {
                    scope.spawn(move || {
                        jobs.iter()
                            .enumerate()
                            .filter(|(i, _)| i % workers == w)
                            .map(|(i, &(s, k))| {
                                let (base, reference, file) = &bases[s];
                                let mut scenario = base.clone();
                                scenario.controllers = vec![spec.clone()];
                                scenario.seed = base.seed + k;
                                let r = experiment::run_scenario(
                                    plant,
                                    scenario,
                                    reference.clone(),
                                    file,
                                    Pacing::AsFastAsPossible,
                                )
                                .and_then(|run| run_score(&run))
                                .map_err(|e| {
                                    format!("{} seed {}: {e:#}", base.name, base.seed + k)
                                });
                                (i, r)
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| {
                    h.join()
                        .unwrap_or_else(|_| vec![(usize::MAX, Err("a worker panicked".into()))])
                })
                .collect()
        });
        done.sort_by_key(|(i, _)| *i);
        done.into_iter().map(|(_, r)| r).collect()
    }
}
