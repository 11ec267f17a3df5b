//! The interface of `reproduce`'s parts: a [`Study`] runs into `results/`, then gives its
//! member of `summary.json`, its section of `summary.md` and its measured numbers for
//! `timing.md`. What one study needs of another's results (the claims need the scenarios'
//! metrics and the hardware profile's; the documents need the wall times) goes through the
//! small [`Context`] they share, in the order `reproduce` runs them
//! ([`crate::study::reproduce::studies`]).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;
use serde_json::Value;

use crate::mapping::Mapping;
use crate::mapping::exact::ExactMapping;
use crate::mapping::network::MappingNetwork;
use crate::plant::Plant;
use crate::study::claims::{Claim, ScenarioMetrics};
use crate::study::paths::{Paths, SweepRecord};

/// One part of `reproduce`.
pub trait Study {
    /// Its name: the key of its member of `summary.json` where it has one, and its place in
    /// `summary.md`'s order ([`crate::study::summary::SECTIONS`]).
    fn name(&self) -> &'static str;

    /// Runs it into `ctx.paths.results`, keeping its result and giving `ctx.shared` what a
    /// later study needs of it.
    ///
    /// # Errors
    /// A bad input file, a failed run or write.
    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()>;

    /// Its member of `summary.json` under [`Study::name`] (`None`: it has none).
    ///
    /// # Errors
    /// If its result does not serialise.
    fn entry(&self) -> anyhow::Result<Option<Value>> {
        Ok(None)
    }

    /// Its section of `summary.md` (`None`: it has none).
    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        None
    }

    /// Its sections of `timing.md` before the wall-time table.
    fn timing_markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        None
    }

    /// Its rows of `timing.md`'s wall-time table.
    fn wall_times(&self) -> Vec<WallTime> {
        Vec::new()
    }

    /// Its notes in `timing.md` after the wall-time table.
    fn timing_notes(&self) -> Option<String> {
        None
    }
}

/// A study's result as its member of `summary.json`.
///
/// # Errors
/// If it does not serialise.
pub fn entry_of<T: Serialize + ?Sized>(result: &T) -> anyhow::Result<Option<Value>> {
    Ok(Some(serde_json::to_value(result)?))
}

/// One row of `timing.md`'s wall-time table.
#[derive(Debug, Clone)]
pub struct WallTime {
    /// What ran.
    pub part: String,
    /// Its runs, if it counts them.
    pub runs: Option<usize>,
    /// Its wall time, s.
    pub seconds: f64,
    /// Its worker threads, if it says.
    pub threads: Option<usize>,
}

/// The reproduction's wall times, s.
#[derive(Debug, Clone, Copy, Default)]
pub struct Timings {
    /// Everything before the hardware part (None: the set has no ideal part to time apart,
    /// as another robot's shortened one).
    pub ideal_seconds: Option<f64>,
    /// The whole reproduction.
    pub seconds: f64,
}

/// What a study gives the later ones.
#[derive(Debug, Default)]
pub struct Shared {
    /// Every scenario's metrics, per controller (the scenarios of `scenarios/*.toml`).
    pub scenarios: ScenarioMetrics,
    /// Per scenario with a spread, per controller the seed moves, its metrics under each of
    /// the spread's seeds, the committed one first ([`crate::sim::spread::Spread::metrics`]).
    pub seed_metrics: BTreeMap<String, BTreeMap<String, Vec<crate::sim::metrics::RunMetrics>>>,
    /// The `step` scenario's controllers, in its order.
    pub controllers: Vec<String>,
    /// The scenarios with joint limits.
    pub limited: Vec<String>,
    /// The paper's scenarios under the hardware profile, per controller.
    pub hardware_scenarios: Option<ScenarioMetrics>,
    /// The hardware profile's gains on the ideal plant, per controller.
    pub hardware_gains_on_ideal_plant: Option<ScenarioMetrics>,
    /// The gains the hardware part searched: the PD family's, and MPPI's actuator (kp, kd).
    pub hardware_gains: Option<(crate::control::pd::PdSettings, [f64; 2])>,
    /// The paper's claims, decided on each profile.
    pub claims: Vec<Claim>,
    /// The wall times.
    pub timings: Timings,
}

/// What the studies share: where things are, the log, the nominal plant and mappings, and
/// [`Shared`].
pub struct Context<'a> {
    /// Where inputs and results are.
    pub paths: &'a Paths,
    /// Gets one line per step.
    pub log: &'a mut dyn FnMut(&str),
    /// The nominal plant (Fig. 3, the PD search and the scenarios run on it in turn).
    pub plant: Plant,
    /// The mapping network.
    pub network: Arc<dyn Mapping>,
    /// The exact map of the nominal geometry.
    pub exact: Arc<dyn Mapping>,
    /// What the studies give the later ones.
    pub shared: Shared,
    started: Instant,
}

impl<'a> Context<'a> {
    /// Loads the plant, the network and the exact map; wall times count from `started`.
    ///
    /// # Errors
    /// A model or weights file that cannot be read.
    pub fn new(
        paths: &'a Paths,
        log: &'a mut dyn FnMut(&str),
        started: Instant,
    ) -> anyhow::Result<Self> {
        let plant = Plant::load(&paths.model)?;
        let geometry = plant.geometry()?;
        let network: Arc<dyn Mapping> = Arc::new(MappingNetwork::load(&paths.weights)?);
        let exact: Arc<dyn Mapping> = Arc::new(ExactMapping::new(geometry));
        Ok(Self {
            paths,
            log,
            plant,
            network,
            exact,
            shared: Shared::default(),
            started,
        })
    }

    /// Writes a line to the log.
    pub fn log(&mut self, line: &str) {
        (self.log)(line);
    }

    /// Seconds since the reproduction started.
    pub fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// A study that runs one committed sweep: what [`SweepPart`] needs to log it, record it and
/// time it, so that each such study writes only its own run and section.
pub trait SweepStudy: Serialize + std::fmt::Debug + Sized {
    /// The study's name ([`Study::name`]).
    const NAME: &'static str;
    /// Its results folder under `results/sweep/`.
    const FOLDER: &'static str;
    /// Runs the sweep into `paths.results` (`None`: nothing to run).
    ///
    /// # Errors
    /// A bad sweep file or a failed run.
    fn run(paths: &Paths) -> anyhow::Result<Option<Self>>;
    /// Its section of `summary.md`.
    fn markdown(&self) -> String;
    /// What it records of its sweep's run (file, runs, threads, wall time).
    fn record(&self) -> &SweepRecord;
    /// Its notes in `timing.md` after the wall-time table.
    fn timing_notes(&self) -> Option<String> {
        None
    }
}

/// The part of `reproduce` of a [`SweepStudy`]: runs it, logs its one line, and gives its
/// member of `summary.json`, its section and its wall-time row.
#[derive(Debug)]
pub struct SweepPart<S>(pub Option<S>);

impl<S> Default for SweepPart<S> {
    fn default() -> Self {
        SweepPart(None)
    }
}

impl<S: SweepStudy> Study for SweepPart<S> {
    fn name(&self) -> &'static str {
        S::NAME
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        self.0 = S::run(ctx.paths)?;
        if let Some(st) = &self.0 {
            let r = st.record();
            let line = format!(
                "sweep {} -> {}/sweep/{}/ ({} runs in {:.1} s)",
                r.file.display(),
                ctx.paths.results.display(),
                S::FOLDER,
                r.grid_points,
                r.seconds
            );
            ctx.log(&line);
        }
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(S::markdown)
    }

    fn wall_times(&self) -> Vec<WallTime> {
        self.0
            .iter()
            .map(|st| {
                let r = st.record();
                WallTime {
                    part: format!("sweep `{}`", r.file.display()),
                    runs: Some(r.grid_points),
                    seconds: r.seconds,
                    threads: r.threads,
                }
            })
            .collect()
    }

    fn timing_notes(&self) -> Option<String> {
        self.0.as_ref().and_then(S::timing_notes)
    }
}
