//! One tuning protocol for every controller kind (`ankle-mppi tune`).
//!
//! A comparison of controllers means little if one was tuned for hours and another not at all.
//! This protocol gives every controller the same search on every robot:
//!
//! - **What is searched**: the settings the kind declares tunable, each with its range, beside
//!   the setting ([`Field::search`], listed by [`ControllerKind::tunables`]): the PD's Kp and
//!   Kd per joint; the clipped, ramped and CBF-filtered PDs' the same plus their margin, the
//!   ramp's speed and acceleration, the barrier's rate; the MPC's horizon and weights; MPPI's
//!   temperature, horizon, control weight and actuator Kp, Kd. A pair (pitch, roll) is two
//!   searched numbers; a gain or weight spanning decades is searched in its logarithm.
//! - **The trial**: the three steps of Figs. 4-5 ([`SCENARIOS`]: no limits, limits above and
//!   below the target), each over [`TRIAL_SEEDS`] seeds, shortened to 0.5 s before the step
//!   and [`TRIAL_AFTER_S`] after it ([`crate::study::sweep::shorten`]), on the robot of the
//!   profile (the `hardware` profile with the MPC's round trip in its model, as in the
//!   hardware part). One setting serves all three steps, as on a robot: MPPI's temperature is
//!   no longer 0.1 in one scenario and 1.0 in another.
//! - **The objective**: the tracking error, IAE = integral of |q_feasible - q| over both joints
//!   from the step to the end, against the reference clipped to the joint limits (the best a
//!   controller that respects them can do), summed over the three steps and averaged over the
//!   seeds (true joint angles from MuJoCo).
//! - **Admissible**: largest limit violation at most [`MAX_VIOLATION_RAD`] (5 mrad), overshoot
//!   past the clipped target at most [`MAX_OVERSHOOT_RAD`] (20 mrad, 10 % of the step), a torque
//!   cut at a motor limit on at most [`MAX_SATURATED_SHARE`] of the ticks, never `degraded` (on
//!   a fallback for more than 1 % of the ticks), no run failing; each the worst over the nine
//!   runs. The best trial is the admissible one with the least IAE; none admissible (the plain
//!   PD knows no limits, so it crosses the one below the target whatever its gains), the one
//!   with the least penalised objective, and the summary says so. A controller that draws no
//!   random number gives the same run for every seed on a robot whose seed changes nothing;
//!   where the start's runs show that (bit for bit in every score), later trials run one seed.
//! - **The search**: CMA-ES (the `cmaes` crate) over the searched numbers mapped onto [0, 1]
//!   (log-scaled where the field says so), started from the controller's own settings in the
//!   scenario files with a step size of [`SIGMA0`] of the box, population [`POPULATION`] for
//!   [`GENERATIONS`] generations. CMA-ES needs no gradient and few evaluations, copes with noisy
//!   objectives (MPPI's runs vary with the seed) and with scales that differ by decades, and is
//!   invariant to the ranges' units; a grid over 7 numbers would need thousands of trials. It
//!   minimises the IAE plus [`PENALTY`] for each bound's excess relative to the bound (so an
//!   inadmissible trial points the search back), plus the squared distance outside the box (the
//!   point is evaluated clamped into it). The start is trial 0; a search that CMA-ES ends early
//!   restarts from its best point until the budget is spent, so every controller gets exactly
//!   [`BUDGET`] trials. Everything is seeded: the same command gives the same trials.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::control::kind::ControllerKind;
use crate::control::pd::PdSettings;
use crate::control::registry::{ControllerSpec, lookup};
use crate::plant::Plant;
use crate::report::output::write_atomic;
use crate::settings::{Field, Shape, Value};
use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::metrics::RunStatus;
use crate::sim::reference::Reference;
use crate::sim::scenario::Scenario;
use crate::study::hardware::hardware_scenario;
use crate::study::paths::Paths;

mod report;
pub use report::{best_toml, markdown, pareto, pareto_png, trials_csv};

/// The scenarios of a trial: the steps of Figs. 4 and 5.
pub const SCENARIOS: [&str; 3] = ["step", "step_limit_above", "step_limit_below"];
/// Seeds per scenario in a trial (the scenario's seed and the next ones).
pub const TRIAL_SEEDS: u64 = 3;
/// How long a trial's run goes on after the step, s (0.5 s before it).
pub const TRIAL_AFTER_S: f64 = 1.0;
/// The controllers tuned by default: every built-in kind, as the scenario files name them.
pub const CONTROLLERS: [&str; 6] = ["pd", "pd_clip", "pd_ramp", "pd_cbf", "mpc", "mppi"];
/// The profiles tuned by default.
pub const PROFILES: [&str; 2] = ["ideal", "hardware"];
/// CMA-ES's population (about 4 + 3 ln n for the 4-7 numbers searched).
pub const POPULATION: usize = 9;
/// CMA-ES's generations.
pub const GENERATIONS: usize = 7;
/// Trials per controller and profile: the start, then CMA-ES's.
pub const BUDGET: usize = 1 + POPULATION * GENERATIONS;
/// CMA-ES's initial step size, in the unit box.
pub const SIGMA0: f64 = 0.25;
/// Admissible: the largest limit violation, rad.
pub const MAX_VIOLATION_RAD: f64 = 0.005;
/// Admissible: the largest overshoot past the clipped target, rad.
pub const MAX_OVERSHOOT_RAD: f64 = 0.02;
/// Admissible: the largest share of ticks with a torque cut at a motor limit.
pub const MAX_SATURATED_SHARE: f64 = 0.05;
/// The objective's price of a bound exceeded by its own size, rad s.
pub const PENALTY: f64 = 0.1;
/// The objective of a trial that could not run (refused settings, a diverged run), rad s.
pub const FAILED_OBJECTIVE: f64 = 10.0;

/// One searched number: a field, or one entry of a pair field.
#[derive(Debug, Clone, Copy)]
pub struct Dim {
    /// The field.
    pub field: &'static Field,
    /// The entry of a pair (0 pitch or left, 1 roll or right); `None` for a single value.
    pub entry: Option<usize>,
}

impl Dim {
    /// Its column name: the field's, with `[0]` / `[1]` for a pair's entries.
    pub fn name(&self) -> String {
        match self.entry {
            Some(i) => format!("{}[{i}]", self.field.name),
            None => self.field.name.to_string(),
        }
    }

    fn search(&self) -> crate::settings::Search {
        self.field.search.expect("a dim is a searched field")
    }

    /// The value at `u` in [0, 1] of its range (clamped), whole for a count.
    pub fn value(&self, u: f64) -> f64 {
        let s = self.search();
        let u = u.clamp(0.0, 1.0);
        let v = if s.log {
            (s.lo.ln() + u * (s.hi.ln() - s.lo.ln())).exp()
        } else {
            s.lo + u * (s.hi - s.lo)
        };
        if self.field.shape == Shape::Count {
            v.round()
        } else {
            // Three significant digits: what is written is what ran, and reads as a setting.
            round_sig(v, 3).clamp(s.lo.min(s.hi), s.hi.max(s.lo))
        }
    }

    /// Where `v` lies in its range, in [0, 1].
    pub fn unit(&self, v: f64) -> f64 {
        let s = self.search();
        let u = if s.log {
            (v.max(f64::MIN_POSITIVE).ln() - s.lo.ln()) / (s.hi.ln() - s.lo.ln())
        } else {
            (v - s.lo) / (s.hi - s.lo)
        };
        u.clamp(0.0, 1.0)
    }
}

/// `v` rounded to `digits` significant digits.
pub fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

/// The numbers a kind's search varies, in its fields' order.
pub fn dims(kind: &ControllerKind) -> Vec<Dim> {
    kind.tunables()
        .flat_map(|field| match field.shape {
            Shape::Pair => vec![
                Dim {
                    field,
                    entry: Some(0),
                },
                Dim {
                    field,
                    entry: Some(1),
                },
            ],
            _ => vec![Dim { field, entry: None }],
        })
        .collect()
}

/// The numbers of `dims` in `spec`.
///
/// # Errors
/// A searched field the spec has no number for.
pub fn values_of(spec: &ControllerSpec, dims: &[Dim]) -> anyhow::Result<Vec<f64>> {
    dims.iter()
        .map(|d| match (spec.get(d.field.name), d.entry) {
            (Some(Value::Real(x)), None) => Ok(x),
            (Some(Value::Count(n)), None) => Ok(n as f64),
            (Some(Value::Pair(p)), Some(i)) => Ok(p[i]),
            (other, _) => Err(anyhow::anyhow!(
                "controller '{}': `{}` is {other:?}, not a searched number",
                spec.name,
                d.field.name
            )),
        })
        .collect()
}

/// `spec` with the numbers `values` of `dims` set, checked by the kind.
///
/// # Errors
/// The kind's refusal (a rule across fields).
pub fn with_values(
    spec: &ControllerSpec,
    dims: &[Dim],
    values: &[f64],
) -> anyhow::Result<ControllerSpec> {
    let mut out = spec.clone();
    let mut i = 0;
    while i < dims.len() {
        let d = dims[i];
        let value = match (d.field.shape, d.entry) {
            (Shape::Pair, Some(_)) => {
                let pair = [values[i], values[i + 1]];
                i += 1;
                Value::Pair(pair)
            }
            (Shape::Count, _) => Value::Count(values[i].round() as u64),
            _ => Value::Real(values[i]),
        };
        out = out.with(d.field.name, value)?;
        i += 1;
    }
    Ok(out)
}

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
    fn same_as(&self, other: &Self) -> bool {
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
    /// The searched numbers, in [`dims`] order.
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
    fn of(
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
struct Bench {
    /// Per scenario: the scenario with only the tuned controller, shortened, and its file.
    bases: Vec<(Scenario, Reference, PathBuf)>,
    plants: Vec<Plant>,
    /// Seeds per scenario: [`TRIAL_SEEDS`], or 1 once the start showed that the seed changes
    /// nothing for this controller on this robot.
    seeds: u64,
}

fn scenario_for(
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
    fn new(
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
    fn runs(&mut self, spec: &ControllerSpec) -> Result<Vec<RunScore>, String> {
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

/// The options of a search.
#[derive(Debug, Clone)]
pub struct Options {
    /// Trials per controller and profile (at least 1 + [`POPULATION`]).
    pub budget: usize,
    /// CMA-ES's seed.
    pub seed: u64,
    /// Workers (each with its own plant).
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            budget: BUDGET,
            seed: 1,
            threads: 2,
        }
    }
}

/// Refuses a budget that cannot hold the start and one generation, or whose generations do
/// not fill it (every controller must get exactly the budget).
///
/// # Errors
/// Naming the budget and the nearest ones that work.
pub fn check_budget(budget: usize) -> anyhow::Result<()> {
    if budget < 1 + POPULATION || !(budget - 1).is_multiple_of(POPULATION) {
        let below = 1 + POPULATION * (budget.saturating_sub(1) / POPULATION).max(1);
        anyhow::bail!(
            "--budget {budget}: a budget is the start and whole generations of {POPULATION},              1 + {POPULATION} k trials (e.g. {below} or {})",
            below + POPULATION
        );
    }
    Ok(())
}

/// Runs the protocol for `controller` (a name in the scenario files) on `profile`; `log` gets
/// a line per generation.
///
/// # Errors
/// An unknown profile or controller, a kind with nothing to tune, a bad budget.
pub fn search(
    paths: &Paths,
    profile: &str,
    controller: &str,
    opts: &Options,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Outcome> {
    let start = Instant::now();
    check_budget(opts.budget)?;
    let mut bases = Vec::new();
    let mut spec0: Option<ControllerSpec> = None;
    for name in SCENARIOS {
        let (s, r, spec) = scenario_for(paths, profile, name, controller)?;
        // The start is the first scenario's settings; the others' differ in nothing searched
        // that the trial does not set.
        spec0.get_or_insert(spec);
        bases.push((s, r, paths.scenarios.join(format!("{name}.toml"))));
    }
    let spec0 = spec0.expect("three scenarios");
    let kind = lookup(spec0.kind.kind).expect("a registered kind");
    let dims = dims(kind);
    if dims.is_empty() {
        anyhow::bail!(
            "controller kind '{}' declares no tunable setting",
            kind.kind
        );
    }
    let start_values = values_of(&spec0, &dims)?;
    let mut bench = Bench::new(paths, bases, opts.threads)?;
    let mut trials: Vec<Trial> = Vec::new();
    let evaluate = |bench: &mut Bench, values: &[f64]| -> Result<Vec<RunScore>, String> {
        let spec = with_values(&spec0, &dims, values).map_err(|e| format!("refused: {e:#}"))?;
        bench.runs(&spec)
    };
    let first = evaluate(&mut bench, &start_values);
    // A controller that draws no random number, on a robot whose seed changes nothing, gives
    // the same run for every seed: then one seed is the same trial at a third of the cost.
    let seed_free = !kind.seeded
        && first.as_ref().is_ok_and(|runs| {
            runs.chunks(TRIAL_SEEDS as usize)
                .all(|c| c.iter().all(|r| r.same_as(&c[0])))
        });
    trials.push(Trial::of(0, 0, start_values.clone(), first, TRIAL_SEEDS));
    if seed_free {
        bench.seeds = 1;
    }

    let mut mean: Vec<f64> = dims
        .iter()
        .zip(&start_values)
        .map(|(d, &v)| d.unit(v))
        .collect();
    let mut restart = 0u64;
    let mut generation = 0usize;
    while trials.len() + POPULATION <= opts.budget {
        let objective = |x: &cmaes::DVector<f64>| -> f64 {
            let clamped: Vec<f64> = x.iter().map(|u| u.clamp(0.0, 1.0)).collect();
            let outside: f64 = x.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum();
            let values: Vec<f64> = dims
                .iter()
                .zip(&clamped)
                .map(|(d, &u)| d.value(u))
                .collect();
            let runs = evaluate(&mut bench, &values);
            let trial = Trial::of(
                trials.len(),
                1 + (trials.len() - 1) / POPULATION,
                values,
                runs,
                bench.seeds,
            );
            let f = trial.objective + outside;
            trials.push(trial);
            f
        };
        let mut cma = cmaes::CMAESOptions::new(mean.clone(), SIGMA0)
            .population_size(POPULATION)
            .seed(opts.seed.wrapping_add(restart.wrapping_mul(0x9e37_79b9)))
            .parallel_update(false)
            .build(objective)
            .map_err(|e| anyhow::anyhow!("CMA-ES refused its options: {e:?}"))?;
        let mut ended = false;
        // The objective borrows `trials`: count the budget from the evaluations instead.
        let mut used = 0usize;
        let room = (opts.budget - 1 - generation * POPULATION) / POPULATION;
        for _ in 0..room {
            ended = cma.next().is_some();
            used += 1;
            if ended {
                break;
            }
        }
        let best_mean = cma.overall_best_individual().map(|b| {
            b.point
                .iter()
                .map(|u| u.clamp(0.0, 1.0))
                .collect::<Vec<f64>>()
        });
        drop(cma);
        generation += used;
        log(&format!(
            "tune {profile} {controller}: {} of {} trials{}",
            trials.len(),
            opts.budget,
            if ended {
                " (CMA-ES ended; restarting)"
            } else {
                ""
            }
        ));
        if let Some(m) = best_mean {
            mean = m;
        }
        restart += 1;
        if !ended {
            break;
        }
    }
    let best = trials
        .iter()
        .filter(|t| t.admissible)
        .min_by(|a, b| a.iae_rad_s.total_cmp(&b.iae_rad_s))
        .map(|t| t.index);
    let chosen = best.unwrap_or_else(|| {
        trials
            .iter()
            .min_by(|a, b| a.objective.total_cmp(&b.objective))
            .map_or(0, |t| t.index)
    });
    let spec = with_values(&spec0, &dims, &trials[chosen].values)?;
    let settings = kind
        .tunables()
        .filter_map(|f| spec.get(f.name).map(|v| (f.name.to_string(), v.brief())))
        .collect();
    Ok(Outcome {
        profile: profile.to_string(),
        controller: controller.to_string(),
        kind: kind.kind,
        dims: dims.iter().map(Dim::name).collect(),
        seeds: bench.seeds,
        trials,
        best,
        chosen,
        settings,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The settings the protocol chose for `controller` on `profile`, from
/// `<tuning>/<profile>/<controller>/best.toml` ([`best_toml`]): the table's keys less `kind`
/// and `name`, ready for `Scenario::set("<controller>.<key>", value)`. `None` where the
/// protocol has not been run for it.
///
/// # Errors
/// A file that cannot be read, is not TOML, or is another controller's.
pub fn tuned_settings(
    tuning: &Path,
    profile: &str,
    controller: &str,
) -> anyhow::Result<Option<toml::Table>> {
    let file = tuning.join(profile).join(controller).join("best.toml");
    let text = match std::fs::read_to_string(&file) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(anyhow::anyhow!("{}: {e}", file.display())),
    };
    let doc: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let Some(mut table) = doc
        .get("controller")
        .and_then(toml::Value::as_array)
        .and_then(|a| a.first())
        .and_then(toml::Value::as_table)
        .cloned()
    else {
        anyhow::bail!("{}: no [[controller]] table", file.display());
    };
    let name = table.remove("name");
    if name.as_ref().and_then(toml::Value::as_str) != Some(controller) {
        anyhow::bail!(
            "{}: the table is controller {name:?}'s, not '{controller}''s",
            file.display()
        );
    }
    table.remove("kind");
    Ok(Some(table))
}

/// Runs the protocol for every controller on every profile given and writes
/// `<out>/<profile>/<controller>/{trials.csv, best.toml}`, `<out>/<profile>/pareto.png` and
/// `<out>/summary.md`.
///
/// # Errors
/// As for [`search`]; a failed write.
pub fn run(
    paths: &Paths,
    profiles: &[String],
    controllers: &[String],
    opts: &Options,
    out: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Vec<Outcome>> {
    // Every name and the budget checked before any work starts.
    check_budget(opts.budget)?;
    for p in profiles {
        if !PROFILES.contains(&p.as_str()) {
            anyhow::bail!("unknown profile '{p}' (tuned: {})", PROFILES.join(", "));
        }
    }
    for c in controllers {
        scenario_for(paths, "ideal", SCENARIOS[0], c)?;
    }
    let mut all = Vec::new();
    for p in profiles {
        let mut mine = Vec::new();
        for c in controllers {
            let s = search(paths, p, c, opts, log)?;
            let dir = out.join(p).join(c);
            write_atomic(&dir.join("trials.csv"), trials_csv(&s).as_bytes())?;
            write_atomic(&dir.join("best.toml"), best_toml(&s).as_bytes())?;
            log(&format!(
                "tune {p} {c}: {} trials in {:.0} s, best {}",
                s.trials.len(),
                s.seconds,
                match s.best {
                    Some(i) => format!("trial {i}, IAE {:.4e} rad s", s.trials[i].iae_rad_s),
                    None => format!("none admissible (chosen: trial {})", s.chosen),
                }
            ));
            mine.push(s);
        }
        let refs: Vec<&Outcome> = mine.iter().collect();
        pareto_png(&refs, &out.join(p).join("pareto.png"))?;
        all.extend(mine);
    }
    let mut md = String::from(
        "# One tuning protocol\n\nWritten by `ankle-mppi tune` (`src/study/protocol/mod.rs`, whose module docs state the rule). ",
    );
    let _ = writeln!(
        md,
        "Every controller: {} trials on each profile (the start, then CMA-ES, population {POPULATION}, seed {}), each trial the steps {} over {TRIAL_SEEDS} seeds, scored by IAE against the clipped reference; admissible: violation <= {} mrad, overshoot <= {} mrad, saturation <= {} %, never degraded.\n",
        opts.budget,
        opts.seed,
        SCENARIOS.join(", "),
        MAX_VIOLATION_RAD * 1e3,
        MAX_OVERSHOOT_RAD * 1e3,
        MAX_SATURATED_SHARE * 100.0
    );
    md.push_str(&markdown(&all));
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    Ok(all)
}

#[cfg(test)]
mod tests;
