//! The comparison over seeds and a population of robots (`results/population/`): every
//! controller of the paper's five scenarios, on the ideal plant over [`DRAWS`] seeds and under
//! the hardware profile over [`DRAWS`] draws that each pair a seed with a robot, unit `i` of
//! the population of [`crate::plant::population`] (its geometry, friction, payload, bus
//! delay, torque constants and encoder zeros drawn from the profile's tolerances). Every
//! controller runs with the settings the one tuning protocol chose for it on that profile
//! (`results/tuning/<profile>/<controller>/best.toml`, [`crate::study::protocol`]: the same
//! budget and objective for all), so no verdict here comes from unequal tuning; where the
//! protocol has not been run, a controller keeps the scenario files' settings (the hardware
//! part's searched gains under the profile) and the summary says which. One tuning serves
//! every unit, as on a production line.
//!
//! Every run is shortened as the sweeps do ([`crate::study::sweep::shorten`]: the event at
//! 0.5 s). Each number is a distribution over the draws: its mean, a 95% percentile-bootstrap
//! interval of the mean ([`crate::math::stats::bootstrap_mean`], seeded), and the worst draw.
//! The verdicts are decided from them by code ([`verdicts`]): a controller beats another only
//! where the bootstrap interval of their paired difference (the same seed and robot) excludes
//! zero; otherwise they are named together as "no significant difference", and controllers
//! whose runs are identical on every draw are merged ("pd = pd_clip").

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::control::pd::PdSettings;
use crate::math::stats::bootstrap_mean;
use crate::plant::Plant;
use crate::report::output::write_atomic;
use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::metrics::RunMetrics;
use crate::sim::scenario::Scenario;
use crate::study::hardware::hardware_scenario;
use crate::study::paper;
use crate::study::paths::Paths;
use crate::study::protocol::tuned_settings;
use crate::study::study::{Context, Study, WallTime, entry_of};

mod report;
mod verdict;
pub use report::markdown;
use report::runs_csv;
pub use verdict::{cells, verdicts};
use verdict::{interval, show};

/// Draws per profile: seeds 1..=DRAWS, and under the hardware profile units 0..DRAWS-1 with
/// them (draw `i`: seed `i + 1`, unit `i`).
pub const DRAWS: u64 = 20;
/// The profiles, in the tables' order.
pub const PROFILES: [&str; 2] = ["ideal", "hardware"];
/// The bootstrap's resamples.
pub const RESAMPLES: usize = 2000;
/// The bootstrap's level.
pub const LEVEL: f64 = 0.95;
/// The bootstrap's stream.
pub const BOOTSTRAP_SEED: u64 = 0x626f_6f74;

/// One controller's run on one draw.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    /// "ideal" or "hardware".
    pub profile: &'static str,
    /// The paper scenario.
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
    /// The draw's index.
    pub draw: u64,
    /// Its seed.
    pub seed: u64,
    /// Its robot (None on the ideal plant).
    pub unit: Option<u64>,
    /// Settling to the clipped target, s (None: never).
    pub settling_feasible_s: Option<f64>,
    /// Overshoot past the clipped target, rad.
    pub overshoot_feasible_rad: Option<f64>,
    /// Steady state against the clipped reference, rad.
    pub steady_state_feasible_rad: f64,
    /// RMSE against the clipped reference, rad.
    pub rmse_feasible_rad: f64,
    /// Peak violation, rad.
    pub violation_peak_rad: f64,
    /// Standing violation, rad.
    pub violation_standing_rad: f64,
    /// Oscillating violation, rad.
    pub violation_oscillation_rad: f64,
    /// Ticks on a fallback.
    pub fallback_ticks: usize,
    /// Whether the run is degraded.
    pub degraded: bool,
    /// Ticks at a torque limit.
    pub saturated_ticks: usize,
    /// Every metric of the run, for the paper's claims decided per draw.
    #[serde(skip)]
    pub metrics: RunMetrics,
}

impl Sample {
    fn of(
        profile: &'static str,
        scenario: &str,
        controller: &str,
        draw: u64,
        unit: Option<u64>,
        seed: u64,
        m: &RunMetrics,
    ) -> Self {
        Self {
            profile,
            scenario: scenario.to_string(),
            controller: controller.to_string(),
            draw,
            seed,
            unit,
            settling_feasible_s: m.settling_feasible_s,
            overshoot_feasible_rad: m.overshoot_feasible_rad,
            steady_state_feasible_rad: m.steady_state_feasible_rad,
            rmse_feasible_rad: m.rmse_feasible_rad,
            violation_peak_rad: m.max_violation_rad,
            violation_standing_rad: m.violation_standing_rad,
            violation_oscillation_rad: m.violation_oscillation_rad,
            fallback_ticks: m.health.fallback_ticks,
            degraded: m.health.degraded(),
            saturated_ticks: m.health.saturated_ticks,
            metrics: m.clone(),
        }
    }
}

/// A distribution over the draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Draws with a value.
    pub n: usize,
    /// The mean.
    pub mean: f64,
    /// The 95% bootstrap interval of the mean.
    pub lo: f64,
    /// See `lo`.
    pub hi: f64,
    /// The worst (largest) draw.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`; None without any.
    pub fn of(values: &[f64]) -> Option<Self> {
        let (lo, hi) = bootstrap_mean(values, LEVEL, RESAMPLES, BOOTSTRAP_SEED)?;
        Some(Self {
            n: values.len(),
            mean: values.iter().sum::<f64>() / values.len() as f64,
            lo,
            hi,
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// One controller on one scenario and profile, over the draws.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// "ideal" or "hardware".
    pub profile: &'static str,
    /// The scenario.
    pub scenario: String,
    /// The controller.
    pub controller: String,
    /// Whether the scenario has limits.
    pub limited: bool,
    /// Draws.
    pub draws: usize,
    /// Draws that never settle to the clipped target.
    pub never_settles: usize,
    /// Settling to the clipped target over the draws that settle, s.
    pub settling_s: Option<Spread>,
    /// Overshoot past the clipped target, rad.
    pub overshoot_rad: Option<Spread>,
    /// Steady state against the clipped reference, rad.
    pub steady_state_rad: Option<Spread>,
    /// RMSE against the clipped reference, rad.
    pub rmse_rad: Option<Spread>,
    /// Peak violation, rad.
    pub peak_rad: Option<Spread>,
    /// Standing violation, rad.
    pub standing_rad: Option<Spread>,
    /// Oscillating violation, rad.
    pub oscillation_rad: Option<Spread>,
    /// Draws whose peak violation stays below [`HOLDS_RAD`](crate::study::comparison::HOLDS_RAD).
    pub holds: usize,
    /// Degraded draws.
    pub degraded: usize,
    /// Mean fallback ticks.
    pub fallback_ticks_mean: f64,
}

/// How one of the paper's claims fared over the draws of one profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClaimFraction {
    /// Draws on which the claim's rule holds.
    pub holds: usize,
    /// Draws on which it could be decided (every run it needs present).
    pub draws: usize,
    /// The 95 % Wilson interval of the fraction.
    pub interval: (f64, f64),
    /// "holds", "does not hold" or "mixed": the interval wholly above one half, wholly below
    /// it, or neither.
    pub verdict: &'static str,
}

impl ClaimFraction {
    /// The fraction `holds` of `draws`, decided.
    pub fn of(holds: usize, draws: usize) -> Option<Self> {
        let interval = crate::math::stats::wilson(holds, draws, 1.96)?;
        let verdict = if interval.0 > 0.5 {
            "holds"
        } else if interval.1 < 0.5 {
            "does not hold"
        } else {
            "mixed"
        };
        Some(Self {
            holds,
            draws,
            interval,
            verdict,
        })
    }

    fn text(&self) -> String {
        let v = if self.verdict == "holds" {
            "holds".to_string()
        } else {
            format!("**{}**", self.verdict)
        };
        format!(
            "{v} on {}/{} [{:.0}, {:.0}] %",
            self.holds,
            self.draws,
            self.interval.0 * 100.0,
            self.interval.1 * 100.0
        )
    }
}

/// One of the paper's claims over the population.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PopulationClaim {
    /// The claim's key.
    pub id: &'static str,
    /// The figure.
    pub figure: &'static str,
    /// What the paper claims.
    pub claim: &'static str,
    /// Over the ideal plant's seeds.
    pub ideal: Option<ClaimFraction>,
    /// Over the hardware profile's robots.
    pub hardware: Option<ClaimFraction>,
}

/// Every claim of [`crate::study::claims::CLAIMS`] decided on each draw's runs (the same rule
/// as on the one committed seed), counted per profile.
pub fn claims_over(samples: &[Sample]) -> Vec<PopulationClaim> {
    use crate::study::claims::{CLAIMS, ScenarioMetrics};
    let mut per_draw: BTreeMap<(&str, u64), ScenarioMetrics> = BTreeMap::new();
    for s in samples {
        per_draw
            .entry((s.profile, s.draw))
            .or_default()
            .entry(s.scenario.clone())
            .or_default()
            .insert(s.controller.clone(), s.metrics.clone());
    }
    CLAIMS
        .iter()
        .map(|c| {
            let fraction = |profile: &str| {
                let decided: Vec<bool> = per_draw
                    .iter()
                    .filter(|((p, _), _)| *p == profile)
                    .filter_map(|(_, m)| (c.decide)(m).map(|v| v.holds))
                    .collect();
                ClaimFraction::of(decided.iter().filter(|h| **h).count(), decided.len())
            };
            PopulationClaim {
                id: c.id,
                figure: c.figure,
                claim: c.claim,
                ideal: fraction("ideal"),
                hardware: fraction("hardware"),
            }
        })
        .collect()
}

/// What the study found.
#[derive(Debug, Clone, Serialize)]
pub struct Population {
    /// Draws per profile.
    pub draws: u64,
    /// Every cell, per profile and scenario in the paper's order, controllers in the
    /// scenario's order.
    pub cells: Vec<Cell>,
    /// The verdicts, per profile: one line per scenario.
    pub verdicts: Vec<(String, Vec<String>)>,
    /// The (profile, controller) pairs that ran with the protocol's settings.
    pub tuned: Vec<(String, String)>,
    /// The paper's claims ([`crate::study::claims::CLAIMS`]) decided on every draw.
    pub claims: Vec<PopulationClaim>,
    /// Runs made.
    pub runs: usize,
    /// Wall time, s (measured: `timing.md` only).
    #[serde(skip)]
    pub seconds: f64,
}

/// One job: a profile, a scenario and a draw.
#[derive(Debug, Clone, Copy)]
struct Job {
    profile: &'static str,
    scenario: &'static str,
    draw: u64,
}

/// The scenario of a job: the ideal scenario file with its own gains, or the hardware part's
/// (searched gains, the profile) with the draw's robot; shortened; the draw's seed.
/// The protocol's settings per (profile, controller), read once for the whole study, in the
/// profiles' and the scenario's order.
type Tuned = Vec<((String, String), toml::Table)>;

fn scenario_of(
    paths: &Paths,
    job: Job,
    gains: &(PdSettings, [f64; 2]),
    tuned: &Tuned,
) -> anyhow::Result<(Scenario, crate::sim::reference::Reference)> {
    let (mut scenario, reference) = base_scenario_of(paths, job, gains)?;
    let names: Vec<String> = scenario
        .controllers
        .iter()
        .map(|c| c.name.clone())
        .collect();
    for name in names {
        if let Some((_, table)) = tuned
            .iter()
            .find(|((p, c), _)| p == job.profile && *c == name)
        {
            for (key, value) in table {
                scenario
                    .set(&format!("{name}.{key}"), value.clone())
                    .map_err(|e| anyhow::anyhow!("the tuned settings of '{name}': {e}"))?;
            }
        }
    }
    Ok((scenario, reference))
}

/// The protocol's settings of every controller of the paper's scenarios on each profile
/// (those it has been run for).
fn tuned_tables(paths: &Paths) -> anyhow::Result<Tuned> {
    let mut out = Tuned::new();
    let (step, _) = Scenario::load(
        paths
            .scenarios
            .join(format!("{}.toml", paper::SCENARIOS[0])),
    )?;
    for profile in PROFILES {
        for c in &step.controllers {
            if let Some(t) = tuned_settings(&paths.results.join("tuning"), profile, &c.name)? {
                out.push(((profile.to_string(), c.name.clone()), t));
            }
        }
    }
    Ok(out)
}

fn base_scenario_of(
    paths: &Paths,
    job: Job,
    gains: &(PdSettings, [f64; 2]),
) -> anyhow::Result<(Scenario, crate::sim::reference::Reference)> {
    let (mut scenario, reference) = if job.profile == "hardware" {
        let (mut s, r) = hardware_scenario(paths, job.scenario, &gains.0, gains.1, true)?;
        s.set(
            "plant.unit",
            toml::Value::Integer(i64::try_from(job.draw).expect("a small draw")),
        )
        .map_err(anyhow::Error::msg)?;
        (s, r)
    } else {
        let (mut s, r) = Scenario::load(paths.scenarios.join(format!("{}.toml", job.scenario)))?;
        if s.weights.is_none() {
            s.weights = Some(paths.weights.clone());
        }
        (s, r)
    };
    let reference = crate::study::sweep::shorten(&mut scenario, &reference)?;
    scenario.seed = job.draw + 1;
    Ok((scenario, reference))
}

fn run_job(
    paths: &Paths,
    plant: &mut Plant,
    job: Job,
    gains: &(PdSettings, [f64; 2]),
    tuned: &Tuned,
) -> anyhow::Result<Vec<Sample>> {
    let (scenario, reference) = scenario_of(paths, job, gains, tuned)?;
    let seed = scenario.seed;
    let file = paths.scenarios.join(format!("{}.toml", job.scenario));
    let run = experiment::run_scenario(plant, scenario, reference, &file, Pacing::AsFastAsPossible)
        .map_err(|e| {
            anyhow::anyhow!("{} {} draw {}: {e:#}", job.profile, job.scenario, job.draw)
        })?;
    let unit = (job.profile == "hardware").then_some(job.draw);
    Ok(run
        .traces
        .iter()
        .zip(&run.metrics)
        .map(|(t, m)| {
            Sample::of(
                job.profile,
                job.scenario,
                &t.controller,
                job.draw,
                unit,
                seed,
                m,
            )
        })
        .collect())
}

/// A worker's samples, each with its job's index.
type Done = anyhow::Result<Vec<(usize, Vec<Sample>)>>;

/// Runs every job on `threads` workers, each with its own plant; the samples come back in the
/// jobs' order whatever the threads.
fn run_jobs(
    paths: &Paths,
    jobs: &[Job],
    gains: &(PdSettings, [f64; 2]),
    tuned: &Tuned,
    threads: usize,
) -> anyhow::Result<Vec<Sample>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Done> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads.max(1))
            .map(|_| {
                s.spawn(|| -> Done {
                    let mut plant = Plant::load(&paths.model)?;
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&job) = jobs.get(i) else {
                            return Ok(out);
                        };
                        out.push((i, run_job(paths, &mut plant, job, gains, tuned)?));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .map(|w| {
                w.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a worker panicked")))
            })
            .collect()
    });
    let mut all = Vec::new();
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().flat_map(|(_, s)| s).collect())
}

/// Runs the study into `<results>/population/`.
///
/// # Errors
/// A bad scenario, a failed run or write.
pub fn run(
    paths: &Paths,
    gains: &(PdSettings, [f64; 2]),
    limited: &[String],
    draws: u64,
    threads: usize,
) -> anyhow::Result<Population> {
    let start = Instant::now();
    let jobs: Vec<Job> = PROFILES
        .iter()
        .flat_map(|&profile| {
            paper::SCENARIOS.iter().flat_map(move |&scenario| {
                (0..draws).map(move |draw| Job {
                    profile,
                    scenario,
                    draw,
                })
            })
        })
        .collect();
    let tables = tuned_tables(paths)?;
    let samples = run_jobs(paths, &jobs, gains, &tables, threads)?;
    let tuned: Vec<(String, String)> = tables.into_iter().map(|(k, _)| k).collect();
    let cells = cells(&samples, limited);
    let verdicts = verdicts(&samples, &cells);
    let claims = claims_over(&samples);
    write_atomic(
        &paths.results.join("population").join("runs.csv"),
        runs_csv(&samples).as_bytes(),
    )?;
    Ok(Population {
        draws,
        cells,
        verdicts,
        tuned,
        claims,
        runs: samples.len(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The population's part of `reproduce` ([`Study`]); it needs the hardware part's gains.
#[derive(Debug, Default)]
pub struct Part(pub Option<Population>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "population"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let Some(gains) = ctx.shared.hardware_gains.clone() else {
            anyhow::bail!("the population study needs the hardware part's searched gains");
        };
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(4));
        let p = run(ctx.paths, &gains, &ctx.shared.limited, DRAWS, threads)?;
        ctx.log(&format!(
            "population: {} runs ({} draws x 2 profiles x {} scenarios) in {:.1} s -> {}",
            p.runs,
            p.draws,
            paper::SCENARIOS.len(),
            p.seconds,
            Path::new(&ctx.paths.results).join("population").display()
        ));
        self.0 = Some(p);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        match &self.0 {
            Some(p) => entry_of(p),
            None => Ok(None),
        }
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(markdown)
    }

    fn wall_times(&self) -> Vec<WallTime> {
        self.0.as_ref().map_or_else(Vec::new, |p| {
            vec![WallTime {
                part: "population (seeds x robots)".into(),
                runs: Some(p.runs),
                seconds: p.seconds,
                threads: None,
            }]
        })
    }
}

#[cfg(test)]
mod tests;
