//! `ankle-mppi reproduce`: every figure of the paper and the summary, into `results/`.
//!
//! 1. `results/model.json`: the model's facts (`inspect`).
//! 2. `results/mapping/`: Fig. 3, the network's (and the exact map's) joint state estimates
//!    along cubic-spline trajectories, with `summary.json`; `jacobian.json`, both mappings'
//!    Jacobians against the simulator's finite differences
//!    ([`crate::mapping::jacobian_check`]).
//! 3. `results/pd_tuning/`: the PD gain search and whether it still picks the defaults.
//! 4. `results/<scenario>/`: Figs. 4-7 for every `scenarios/*.toml`, with Fig. 8 (compute
//!    time) for each, traces, timing and metrics, and in the paper's five scenarios the
//!    seeded controllers' spread over seeds (`band.csv`, the bands of `response.png`:
//!    [`crate::sim::spread`]).
//! 5. `results/sweep/limit_below/`: the default parameter sweep (`scenarios/sweeps/
//!    limit_below.toml`), lambda x N at the limit below the target, and its answer.
//!    `results/sweep/sampling/`: mirrored pairs vs independent draws over N
//!    ([`crate::study::sampling`]).
//! 6. `results/hardware/`: the paper's five scenarios (Figs. 4-7) again under the `hardware`
//!    plant profile, both controllers' gains searched again on that robot first
//!    ([`crate::study::hardware`]).
//! 7. `results/sweep/mppi_variants/`: smooth exploration x adaptive temperature
//!    ([`crate::study::variants`]). `results/sweep/literal/`: the paper's literal MPPI and
//!    each of our departures, with and without the plant's tick of latency
//!    ([`crate::study::literal`]).
//!    `results/sweep/robustness/` and `results/sweep/mismatch/`: command delay x encoder
//!    resolution, and geometry error x payload with the network and the exact nominal map
//!    ([`crate::study::robustness`]): where each controller fails a bound.
//! 8. `results/faults/`: every `scenarios/faults/*.toml`, a fault injected on a settled foot
//!    at the limit ([`crate::study::faults`]).
//! 9. `results/summary.json` and `results/summary.md`: our numbers beside the paper's, ideal and
//!    hardware side by side, the paper's claims decided on each ([`crate::study::claims`]), and
//!    the robustness boundaries.
//!
//! Each step is a [`Study`] ([`studies`] lists them in the order they run); what one needs of
//! another's results goes through their [`Context`].

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use crate::control::pd::PdSettings;
use crate::mapping::Mapping;
use crate::mapping::accuracy::{self, EstimationErrors, ReportSettings};
use crate::mapping::jacobian_check::{self, JacobianCheck};
use crate::plant::Plant;
use crate::plant::spec::PlantSpec;
use crate::report::measured::write_json_split;
use crate::report::output::{write_atomic, write_json_atomic};
use crate::sim::scenario::Scenario;
use crate::sim::spread::SPREAD_SEEDS;
use crate::study::figures;
use crate::study::inspect;
use crate::study::paper;
use crate::study::paths::{Paths, run_committed_scenario, run_sweep_fresh, toml_files};
use crate::study::study::{Context, Study, WallTime, entry_of};
use crate::study::summary::{
    RunRow, fig3_markdown, pd_tuning_markdown, scenarios_markdown, sweep_markdown,
};
use crate::study::sweep;
use crate::study::timing::{self, fig8_markdown, tick};
use crate::study::tuning;
use crate::study::{
    actuator, claims, comparison, faults, hardware, identify, literal, mapping_study, population,
    realtime, robustness, sampling, variants,
};

pub use crate::study::summary::{PdTuningSummary, Summary, SweepAnswer, SweepSetting};

/// The default sweep, relative to the scenarios folder.
pub const DEFAULT_SWEEP: &str = "sweeps/limit_below.toml";
/// The paper's setting at the limit below the target (Fig. 5c-d): lambda = 1.0, N = 200.
pub const PAPER_LIMIT_SETTING: [(&str, f64); 2] = [("temperature", 1.0), ("rollouts", 200.0)];
/// How much slower than the paper's setting the chosen one may settle: 25 %.
pub const SETTLING_TOLERANCE: f64 = 1.25;
/// Runs the default sweep into `<results>/sweep/<name>/` from scratch and answers the paper's
/// question from it.
///
/// # Errors
/// A bad sweep file or a failed run.
pub fn default_sweep(paths: &Paths) -> anyhow::Result<Option<SweepAnswer>> {
    let file = paths.scenarios.join(DEFAULT_SWEEP);
    let (sweep, outcome) = run_sweep_fresh(paths, &file)?;
    let scenario = sweep.scenarios[0].scenario.name.clone();
    let answer = sweep::least_vibration(
        &outcome.summary,
        &scenario,
        &PAPER_LIMIT_SETTING,
        SETTLING_TOLERANCE,
    );
    Ok(answer.map(|a| SweepAnswer {
        file,
        scenario,
        grid_points: outcome.grid_points,
        threads: outcome.threads,
        seconds: outcome.seconds,
        best: SweepSetting::of(&a.best),
        paper: a.reference.as_ref().map(SweepSetting::of),
        pd: a.pd.as_ref().map(SweepSetting::of),
        settling_bound_s: a.settling_bound_s,
    }))
}

/// Every study of the reproduction, in the order it runs.
pub fn studies() -> Vec<Box<dyn Study>> {
    vec![
        Box::new(ModelFacts),
        Box::new(Fig3::default()),
        Box::new(PdSearch::default()),
        Box::new(Scenarios::default()),
        Box::new(Clip),
        Box::new(DefaultSweep::default()),
        Box::new(sampling::Part::default()),
        Box::new(IdealPart::default()),
        Box::new(hardware::Part::default()),
        Box::new(identify::part::Part::default()),
        Box::new(actuator::Part::default()),
        Box::new(claims::Part::default()),
        Box::new(comparison::Part::default()),
        Box::new(population::Part::default()),
        Box::new(variants::Part::default()),
        Box::new(literal::Part::default()),
        Box::new(robustness::Part::default()),
        Box::new(faults::Part::default()),
        Box::new(mapping_study::Part::default()),
        Box::new(realtime::Part::default()),
    ]
}

/// The studies of a robot other than today's ankle (`reproduce --robot NAME`, into
/// `results/robots/<name>/`), in the order they run: the shortened set of
/// [`ROBOT_STUDIES`]. The committed studies of today's ankle ([`studies`]) need hours of
/// sweeps and populations on it; these are what makes another robot's Figs. 3-7 trustworthy
/// on their own: its model's facts, the network against the simulator (values and
/// Jacobian), the PD gain search against the robot's own gains, the paper's five scenarios
/// with their seed bands, the paper's claims decided on them, and the clip.
pub fn robot_studies() -> Vec<Box<dyn Study>> {
    vec![
        Box::new(ModelFacts),
        Box::new(Fig3::default()),
        Box::new(PdSearch::default()),
        Box::new(Scenarios::paper_only()),
        Box::new(Clip),
        Box::new(claims::Part::default()),
    ]
}

/// What [`robot_studies`] runs, for the docs and the summary's header.
pub const ROBOT_STUDIES: &str = "the model's facts, Fig. 3 with the Jacobian check, the PD \
    gain search, the paper's five scenarios (Figs. 4-7) with their seed bands, the paper's \
    claims decided on them, and the clip";

/// The studies for the robot of `manifest`: [`studies`] for today's ankle, else
/// [`robot_studies`].
pub fn studies_for(manifest: &crate::plant::manifest::RobotManifest) -> Vec<Box<dyn Study>> {
    if manifest.is_default() {
        studies()
    } else {
        robot_studies()
    }
}

/// Runs every study of [`studies_for`] the robot in turn, then writes `summary.{json,md}` and their measured
/// twins `timing.{json,md}`; `log` gets one line per step.
///
/// # Errors
/// Any failure of a step, with its context.
pub fn reproduce(paths: &Paths, log: &mut dyn FnMut(&str)) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let root = &paths.results;
    // One reproduction per results folder at a time.
    let _lock = crate::report::lock::DirLock::acquire(root)?;
    let mut ctx = Context::new(paths, log, start)?;
    let mut studies = studies_for(ctx.plant.manifest());
    for study in &mut studies {
        study.run(&mut ctx)?;
    }
    ctx.shared.timings.seconds = ctx.elapsed();
    let summary = Summary::of(&studies, &ctx)?;
    write_json_split(
        &root.join("summary.json"),
        &root.join("timing.json"),
        &summary.json(),
    )?;
    write_atomic(&root.join("summary.md"), summary.markdown().as_bytes())?;
    write_atomic(
        &root.join("timing.md"),
        timing::timing_markdown(&studies, &ctx).as_bytes(),
    )?;
    let r = root.display();
    ctx.log(&format!(
        "summary -> {r}/summary.{{json,md}}; measured: {r}/timing.{{json,md}}"
    ));
    Ok(summary)
}

/// The model's facts (`model.json`) and the mechanism's picture.
struct ModelFacts;

impl Study for ModelFacts {
    fn name(&self) -> &'static str {
        "model"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let root = &ctx.paths.results;
        let plant = Plant::load(&ctx.paths.model)?;
        figures::save_mechanism(&plant, &root.join("mechanism.png"))?;
        let facts = inspect::inspect(plant)?;
        write_json_atomic(&root.join("model.json"), &facts)?;
        let r = root.display();
        let line = format!("model facts -> {r}/model.json, {r}/mechanism.png");
        ctx.log(&line);
        Ok(())
    }
}

/// Fig. 3: the network's and the exact map's estimates ([`write_mapping_report`]).
#[derive(Default)]
struct Fig3(BTreeMap<String, EstimationErrors>);

impl Study for Fig3 {
    fn name(&self) -> &'static str {
        "mapping"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let dir = ctx.paths.results.join("mapping");
        let (net, exact) = write_mapping_report(
            &mut ctx.plant,
            ctx.network.as_ref(),
            ctx.exact.as_ref(),
            &dir,
        )?;
        let jacobian = write_jacobian_check(
            &mut ctx.plant,
            ctx.network.as_ref(),
            ctx.exact.as_ref(),
            &dir,
        )?;
        let line = format!(
            "Fig. 3 -> {}/mapping/ (network position RMSE {:.5} rad, velocity RMSE {:.4} rad/s; \
             Jacobian vs the simulator's: network max {:.2} %, exact max {:.2} %)",
            ctx.paths.results.display(),
            net.pos_rmse_rad,
            net.vel_rmse_rad_s,
            jacobian.mappings[0].rel_max * 100.0,
            jacobian.mappings[1].rel_max * 100.0,
        );
        anyhow::ensure!(
            jacobian.passes(),
            "a mapping's Jacobian misses the simulator's by more than {:.0} % RMS or {:.0} % at a \
             pose ({}/jacobian.json)",
            jacobian.bound_rms * 100.0,
            jacobian.bound_max * 100.0,
            dir.display()
        );
        ctx.log(&line);
        self.0 = BTreeMap::from([("network".to_string(), net), ("exact".to_string(), exact)]);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        Some(fig3_markdown(&self.0))
    }
}

/// The PD search, with the network Jacobian as the paper's PD used, and whether it still picks
/// the defaults.
#[derive(Default)]
struct PdSearch(Option<PdTuningSummary>);

impl Study for PdSearch {
    fn name(&self) -> &'static str {
        "pd_tuning"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let network = std::sync::Arc::clone(&ctx.network);
        let tuning = tuning::tune_pd(&mut ctx.plant, network, &PlantSpec::default(), 1)?;
        let dir = ctx.paths.results.join("pd_tuning");
        tuning::write_trials_csv(&dir.join("trials.csv"), &tuning.trials, true)?;
        // The gains in use: the robot's own (its manifest's `[gains]`), else the defaults.
        let defaults = match ctx.plant.manifest().gains.pd {
            Some(g) => PdSettings { kp: g.kp, kd: g.kd },
            None => PdSettings::default(),
        };
        // The defaults' score in the same search (NaN if the grid does not hold them).
        let defaults_iae = tuning
            .trials
            .iter()
            .find(|t| t.kp == defaults.kp && t.kd == defaults.kd)
            .map_or(f64::NAN, |t| t.iae_rad_s);
        let pd_tuning = PdTuningSummary {
            best: tuning.best.clone(),
            best_iae_rad_s: tuning.best_iae_rad_s,
            defaults,
            defaults_iae_rad_s: defaults_iae,
        };
        write_json_atomic(&dir.join("best.json"), &pd_tuning)?;
        let line = format!(
            "PD search -> {}/pd_tuning/ (best kp {:?} kd {:?}, IAE {:.3e}; defaults IAE {:.3e})",
            ctx.paths.results.display(),
            tuning.best.kp,
            tuning.best.kd,
            tuning.best_iae_rad_s,
            defaults_iae
        );
        ctx.log(&line);
        self.0 = Some(pd_tuning);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(pd_tuning_markdown)
    }
}

/// Figs. 4-8: every `scenarios/*.toml` into `results/<scenario>/`; their metrics, the `step`
/// scenario's controllers and the scenarios with limits go to the shared context.
#[derive(Default)]
struct Scenarios {
    /// Only the paper's five ([`paper::SCENARIOS`]), not every file of the folder.
    paper_only: bool,
    /// Per scenario, per controller.
    metrics: claims::ScenarioMetrics,
    /// Every run, in file order.
    runs: Vec<RunRow>,
    /// The wall time of the figures' spread bands, s (measured).
    spread_seconds: f64,
}

impl Scenarios {
    /// The paper's five scenarios only.
    fn paper_only() -> Self {
        Self {
            paper_only: true,
            ..Self::default()
        }
    }
}

impl Study for Scenarios {
    fn name(&self) -> &'static str {
        "scenarios"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let paths = ctx.paths;
        let root = &paths.results;
        for file in &toml_files(&paths.scenarios)? {
            let (scenario, reference) = Scenario::load(file)?;
            if self.paper_only && !paper::SCENARIOS.contains(&scenario.name.as_str()) {
                continue;
            }
            // Bands on the paper's five only: the others' nine more MPPI runs would add as
            // much time again, most of it `step_n3000`'s N = 3000 (docs/closed-loop.md).
            let seeds = if paper::SCENARIOS.contains(&scenario.name.as_str()) {
                SPREAD_SEEDS
            } else {
                1
            };
            let (run, spread, spread_seconds) = run_committed_scenario(
                &mut ctx.plant,
                scenario,
                reference,
                file,
                paths,
                root,
                seeds,
            )?;
            self.spread_seconds += spread_seconds;
            let name = run.scenario.name.clone();
            if let Some(spread) = spread {
                ctx.shared
                    .seed_metrics
                    .insert(name.clone(), spread.metrics.into_iter().collect());
            }
            let mut per = BTreeMap::new();
            for (t, m) in run.traces.iter().zip(&run.metrics) {
                per.insert(t.controller.clone(), m.clone());
                self.runs.push(RunRow {
                    scenario: name.clone(),
                    controller: t.controller.clone(),
                    metrics: m.clone(),
                });
            }
            ctx.log(&format!("{name} -> {}/{name}/", root.display()));
            if name == "step" && ctx.shared.controllers.is_empty() {
                ctx.shared.controllers = run.traces.iter().map(|t| t.controller.clone()).collect();
            }
            if run.scenario.limits.is_some() {
                ctx.shared.limited.push(name.clone());
            }
            self.metrics.insert(name, per);
        }
        ctx.shared.scenarios = self.metrics.clone();
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.metrics)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        // The timeouts are measured by the real-time study, which another robot's set lacks.
        let with_timeouts = !self.paper_only;
        Some(scenarios_markdown(&self.runs, &self.metrics, with_timeouts))
    }

    fn timing_markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        Some(fig8_markdown(&self.metrics))
    }

    fn wall_times(&self) -> Vec<WallTime> {
        vec![WallTime {
            part: format!(
                "figure bands of the paper's five scenarios, ideal plant ({} more seeds of the \
                 seeded controllers)",
                SPREAD_SEEDS - 1
            ),
            runs: None,
            seconds: self.spread_seconds,
            threads: None,
        }]
    }
}

/// The clip of the paper's main claim (skipped, with the reason, where nothing renders).
struct Clip;

impl Study for Clip {
    fn name(&self) -> &'static str {
        "clip"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let p = ctx.paths;
        crate::study::render::reproduce_clip(&p.scenarios, &p.model, &p.results, ctx.log)?;
        Ok(())
    }
}

/// The default sweep ([`DEFAULT_SWEEP`], [`default_sweep`]) and its answer.
#[derive(Default)]
struct DefaultSweep(Option<SweepAnswer>);

impl Study for DefaultSweep {
    fn name(&self) -> &'static str {
        "sweep"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        self.0 = default_sweep(ctx.paths)?;
        if let Some(a) = &self.0 {
            let v = |x: Option<f64>| x.map_or_else(|| "-".to_string(), |v| format!("{v}"));
            let line = format!(
                "sweep {} -> {}/sweep/limit_below/ ({} runs in {:.1} s): least vibration at lambda {}, N {}",
                a.file.display(),
                ctx.paths.results.display(),
                a.grid_points,
                a.seconds,
                v(a.best.temperature),
                v(a.best.rollouts)
            );
            ctx.log(&line);
        }
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(sweep_markdown)
    }

    fn wall_times(&self) -> Vec<WallTime> {
        self.0
            .iter()
            .map(|a| WallTime {
                part: format!("sweep `{}`", a.file.display()),
                runs: Some(a.grid_points),
                seconds: a.seconds,
                threads: Some(a.threads),
            })
            .collect()
    }

    fn timing_notes(&self) -> Option<String> {
        let a = self.0.as_ref()?;
        let mut s = format!(
            "\nMean tick in the default sweep (`{}`, measured with {} simulations at once): least \
             vibration {} ms",
            a.file.display(),
            a.threads,
            tick(a.best.compute_ms_mean)
        );
        if let Some(p) = &a.paper {
            s.push_str(&format!(
                ", the paper's setting {} ms",
                tick(p.compute_ms_mean)
            ));
        }
        if let Some(p) = &a.pd {
            s.push_str(&format!(", PD {} ms", tick(p.compute_ms_mean)));
        }
        s.push_str(".\n");
        Some(s)
    }
}

/// Where the ideal part ends: its wall time (`ideal_seconds`) is taken here, before the
/// hardware part.
#[derive(Default)]
struct IdealPart(Option<f64>);

impl Study for IdealPart {
    fn name(&self) -> &'static str {
        "ideal_seconds"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let seconds = ctx.elapsed();
        ctx.shared.timings.ideal_seconds = Some(seconds);
        self.0 = Some(seconds);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }
}

/// Fig. 3 into `dir`: drives the plant, writes `trace.csv`, `estimation.png` (the network's
/// estimates) and `summary.json` (network errors at the top level, the exact map's and the
/// paper's beside them). Returns the (network, exact) errors.
///
/// # Errors
/// If the simulation fails or a file cannot be written.
pub fn write_mapping_report(
    plant: &mut Plant,
    network: &dyn Mapping,
    exact: &dyn Mapping,
    dir: &Path,
) -> anyhow::Result<(EstimationErrors, EstimationErrors)> {
    let trace = accuracy::drive(plant, &[network, exact], &ReportSettings::default())?;
    accuracy::write_csv(&dir.join("trace.csv"), &trace)?;
    figures::save(
        &figures::mapping_figure(&trace, 0),
        &dir.join("estimation.png"),
    )?;
    let net = accuracy::errors(&trace, 0);
    let exact = accuracy::errors(&trace, 1);
    write_json_atomic(
        &dir.join("summary.json"),
        &serde_json::json!({
            "pos_rmse_rad": net.pos_rmse_rad,
            "pos_max_rad": net.pos_max_rad,
            "vel_rmse_rad_s": net.vel_rmse_rad_s,
            "vel_max_rad_s": net.vel_max_rad_s,
            "network": net,
            "exact": exact,
            "paper": {
                "pos_rmse_rad": paper::POS_RMSE,
                "pos_max_rad": paper::POS_MAX,
                "vel_rmse_rad_s": paper::VEL_RMSE,
                "vel_max_rad_s": paper::VEL_MAX,
            },
        }),
    )?;
    Ok((net, exact))
}

/// The mappings' Jacobians against the simulator's ([`jacobian_check`]) into
/// `dir/jacobian.json`; returns the check.
///
/// # Errors
/// If the simulation fails or the file cannot be written.
pub fn write_jacobian_check(
    plant: &mut Plant,
    network: &dyn Mapping,
    exact: &dyn Mapping,
    dir: &Path,
) -> anyhow::Result<JacobianCheck> {
    let check = jacobian_check::check(plant, &[network, exact])?;
    write_json_atomic(&dir.join("jacobian.json"), &check)?;
    Ok(check)
}
