//! Runs a scenario: every named controller on the same plant and reference, then the traces,
//! the timing log and the metrics as files; and the one episode set-up ([`Experiment`]) that
//! `run`, sweeps and the bench share.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use serde::Serialize;

use crate::control::Controller;
use crate::control::kind::BuildContext;
use crate::control::registry::ControllerSpec;
use crate::mapping::Mapping;
use crate::mapping::exact::ExactMapping;
use crate::mapping::faulty::FaultyMapping;
use crate::mapping::network::{MPPI_BATCH_PRECISION, MappingNetwork, NetworkError};
use crate::plant::faults::{FaultSpec, Faults, MappingSwitch};
use crate::plant::kinematics::AnkleGeometry;
use crate::plant::manifest::RobotGains;
use crate::plant::robot::Robot;
use crate::plant::spec::PlantSpec;
use crate::plant::{Plant, PlantError};
use crate::report::measured::write_json_split;
use crate::report::series::{Column, write_time_series};
use crate::sim::episode::{Episode, Pacing, run_episode};
use crate::sim::fault_metrics::evaluate_faults;
use crate::sim::metrics::{RunMetrics, evaluate};
use crate::sim::provenance::RunInputs;
use crate::sim::reference::Reference;
use crate::sim::scenario::{MappingKind, Scenario};
use crate::sim::trace::{RealtimeReport, Trace};

/// Where the trained network lives by default.
pub use crate::mapping::network::DEFAULT_WEIGHTS;

/// One scenario's runs, one per controller.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The scenario.
    pub scenario: Scenario,
    /// Its reference.
    pub reference: Reference,
    /// One trace per controller, in the scenario's order.
    pub traces: Vec<Trace>,
    /// The metrics of each trace.
    pub metrics: Vec<RunMetrics>,
    /// Whether the controllers' wall-clock deadlines were enforced.
    pub deadline_enforced: bool,
    /// The files the run read (scenario, model, weights), for its provenance record.
    pub inputs: RunInputs,
}

/// The metrics file of a scenario.
#[derive(Debug, Serialize)]
struct MetricsFile<'a> {
    scenario: &'a str,
    description: &'a str,
    mapping: MappingKind,
    seed: u64,
    /// Whether the controllers' wall-clock deadlines were enforced (`--realtime` or
    /// `enforce_deadline`); otherwise every rollout was computed and `ticks_over_budget` says
    /// how many ticks an enforced deadline would have cut.
    deadline_enforced: bool,
    /// Per controller name, in the scenario's order.
    controllers: ByName<'a, RunMetrics>,
    /// Per controller name, what the wall-clock-paced run saw (`run --realtime` only).
    #[serde(skip_serializing_if = "ByName::is_empty")]
    realtime: ByName<'a, RealtimeReport>,
}

/// A JSON object keyed by controller name, in the scenario's order (a map that keeps the
/// order without a map type that would sort it).
#[derive(Debug)]
struct ByName<'a, T>(Vec<(&'a str, &'a T)>);

impl<T> ByName<'_, T> {
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl<T: Serialize> Serialize for ByName<'_, T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.0.iter().copied())
    }
}

/// Loads the mapping a scenario asks for.
///
/// # Errors
/// A clear error for a missing or corrupt weights file.
pub fn load_mapping(
    kind: MappingKind,
    weights: Option<&Path>,
    geometry: &AnkleGeometry,
) -> anyhow::Result<Arc<dyn Mapping>> {
    Ok(match kind {
        MappingKind::Exact => Arc::new(ExactMapping::new(geometry.clone())),
        MappingKind::Network => {
            let path = weights.unwrap_or(Path::new(DEFAULT_WEIGHTS));
            // The MPPI rollouts' batch in f32 (see `MPPI_BATCH_PRECISION`); the PD and the
            // controller's own joint estimate use the f64 single-point path either way.
            let network = MappingNetwork::load(path).map_err(|e| match e {
                // These name the file themselves.
                NetworkError::Io { .. } | NetworkError::Parse { .. } => anyhow::Error::new(e),
                other => {
                    anyhow::Error::new(other).context(format!("network weights {}", path.display()))
                }
            })?;
            network
                .check_workspace(geometry)
                .and_then(|()| network.check_accuracy(geometry))
                .with_context(|| format!("network weights {}", path.display()))?;
            Arc::new(network.with_batch_precision(MPPI_BATCH_PRECISION))
        }
    })
}

/// A scenario's faults, armed: the robot's [`Faults`] at tick `dt`, and the mapping the
/// controllers get (with a `mapping_fail` fault, `mapping` behind a [`FaultyMapping`] whose
/// switch the faults set; otherwise `mapping` itself). One pair per run: the switch is the
/// run's own.
pub fn arm_faults(
    mapping: &Arc<dyn Mapping>,
    faults: &[FaultSpec],
    dt: f64,
) -> (Arc<dyn Mapping>, Faults) {
    if Faults::needs_switch(faults) {
        let switch = MappingSwitch::default();
        let faulty: Arc<dyn Mapping> =
            Arc::new(FaultyMapping::new(Arc::clone(mapping), Arc::clone(&switch)));
        (faulty, Faults::new(faults, dt, Some(switch)))
    } else {
        (Arc::clone(mapping), Faults::new(faults, dt, None))
    }
}

/// The plant an episode runs on and the robot around it: the loaded plant, or its MuJoCo
/// variant when the `[plant]` table edits the model (built once, here), and the robot's
/// sensor and actuator stages for the spec. One rig serves any number of episodes (each
/// resets the plant and the robot): a scenario's controllers in turn, or a gain search's
/// trials (the tuning study's `TrialRobot` keeps one for the whole search).
pub struct Rig<'p> {
    loaded: &'p mut Plant,
    variant: Option<Plant>,
    robot: Robot,
}

impl<'p> Rig<'p> {
    /// The robot of `spec` on `plant` (or on its variant for `spec`), its random draws (if
    /// any) seeded by `seed`, without faults.
    ///
    /// # Errors
    /// A spec whose variant cannot be built (a geometry that does not assemble), or whose
    /// robot stages are invalid.
    pub fn new(plant: &'p mut Plant, spec: &PlantSpec, seed: u64) -> anyhow::Result<Self> {
        let variant = plant.variant_for(spec)?;
        let robot = match &variant {
            Some(v) => v.robot(spec, seed)?,
            None => plant.robot(spec, seed)?,
        };
        Ok(Self {
            loaded: plant,
            variant,
            robot,
        })
    }

    /// With these faults armed on the robot.
    pub fn with_faults(mut self, faults: Faults) -> Self {
        self.robot = self.robot.with_faults(faults);
        self
    }

    /// The plant the episodes run on (the variant, if there is one).
    pub fn plant(&mut self) -> &mut Plant {
        match self.variant.as_mut() {
            Some(v) => v,
            None => self.loaded,
        }
    }

    /// The plant the episodes run on and the robot around it, for code that drives the loop
    /// itself (the identification's experiments).
    pub fn parts(&mut self) -> (&mut Plant, &mut Robot) {
        let plant = match self.variant.as_mut() {
            Some(v) => v,
            None => &mut *self.loaded,
        };
        (plant, &mut self.robot)
    }

    /// Runs one episode of `controller` (named `name` in the trace) on the rig.
    ///
    /// # Errors
    /// As [`run_episode`].
    pub fn run(
        &mut self,
        controller: &mut dyn Controller,
        name: &str,
        episode: &Episode<'_>,
    ) -> Result<Trace, PlantError> {
        let plant = match self.variant.as_mut() {
            Some(v) => v,
            None => &mut *self.loaded,
        };
        run_episode(plant, &mut self.robot, controller, name, episode)
    }
}

/// How one user of [`Experiment::prepare`] differs from another.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// The seed of the controllers' and the robot's random draws: the scenario's, or a sweep
    /// point's own.
    pub seed: u64,
    /// Whether the controllers' wall-clock deadlines are enforced: `run` with `--realtime` or
    /// `enforce_deadline`; off in sweeps and the bench, so a loaded machine computes the same
    /// rollouts.
    pub enforce_deadline: bool,
}

/// One episode set-up, the same for `run`, sweeps and the bench: the scenario's faults armed
/// (the mapping behind them in [`BuildContext`], the robot's [`Faults`]), the plant variant
/// and the robot ([`Rig`]). The mapping is loaded by the caller ([`load_mapping`] or
/// [`scenario_mapping`]), so a sweep loads it once per scenario and a thread's loaded
/// [`Plant`] serves all its runs; the bench passes the network whatever the scenario names
/// (it times the network). A gain search reuses one [`Rig`] for all its trials instead (the
/// tuning study's `TrialRobot`): its trials have no faults and build their
/// controllers from their own contexts.
pub struct Experiment<'p> {
    /// What the controllers are built with.
    pub ctx: BuildContext,
    /// The plant and the robot the episodes run on.
    pub rig: Rig<'p>,
    /// The robot's own gains (its manifest's `[gains]`), for the settings a controller's spec
    /// leaves at their defaults.
    gains: RobotGains,
}

impl<'p> Experiment<'p> {
    /// Checks `scenario` against `plant` before any run: its reference reachable by the
    /// plant's geometry and sampled at its rate, its start pose the plant's (the plant is
    /// reset). Returns the geometry. `path` names the scenario in the errors.
    ///
    /// # Errors
    /// Unreachable references, a rate mismatch, another start pose.
    pub fn check(
        plant: &mut Plant,
        scenario: &Scenario,
        reference: &Reference,
        path: &Path,
    ) -> anyhow::Result<AnkleGeometry> {
        let geometry = plant.geometry()?;
        scenario.check_reachable(reference, &geometry, path)?;
        scenario.check_rate(reference, plant.timestep(), path)?;
        plant.reset();
        scenario.check_start(plant.joint_truth().q, path)?;
        Ok(geometry)
    }

    /// The set-up of `scenario`'s episodes on `plant` with `mapping`: its faults armed at
    /// the plant's timestep (a fresh switch per set-up), the context of its controllers and
    /// the rig of its `[plant]` table, both seeded by `setup.seed`.
    ///
    /// # Errors
    /// A `[plant]` table whose variant or robot cannot be built.
    pub fn prepare(
        plant: &'p mut Plant,
        scenario: &Scenario,
        mapping: &Arc<dyn Mapping>,
        setup: Setup,
    ) -> anyhow::Result<Self> {
        let (mapping, faults) = arm_faults(mapping, &scenario.faults, plant.timestep());
        let ctx = BuildContext {
            mapping,
            seed: setup.seed,
            enforce_deadline: setup.enforce_deadline,
        };
        let gains = plant.manifest().gains;
        let rig = Rig::new(plant, scenario.plant.spec(), setup.seed)?.with_faults(faults);
        Ok(Self { ctx, rig, gains })
    }

    /// Builds one of the controllers with the set-up's context, the robot's own gains in the
    /// settings its spec leaves at their defaults.
    ///
    /// # Errors
    /// Invalid settings.
    pub fn controller(&self, spec: &ControllerSpec) -> anyhow::Result<Box<dyn Controller>> {
        spec.with_robot_gains(&self.gains)?.build(&self.ctx)
    }

    /// The episode of `scenario`: its reference, limits and duration, at `pacing`.
    pub fn episode<'a>(
        scenario: &'a Scenario,
        reference: &'a Reference,
        pacing: Pacing,
    ) -> Episode<'a> {
        Episode {
            reference,
            limits: scenario.limits.as_ref(),
            duration_s: scenario.duration_s,
            pacing,
        }
    }
}

/// The mapping `scenario` asks for, its weights the scenario's own or else `default_weights`.
///
/// # Errors
/// As [`load_mapping`].
pub fn scenario_mapping(
    scenario: &Scenario,
    default_weights: &Path,
    geometry: &AnkleGeometry,
) -> anyhow::Result<Arc<dyn Mapping>> {
    let weights = scenario.weights.as_deref().unwrap_or(default_weights);
    load_mapping(scenario.mapping, Some(weights), geometry)
}

/// Runs every controller of the scenario on the plant.
///
/// # Errors
/// Unreachable references, missing weights, a diverging simulation.
pub fn run_scenario(
    plant: &mut Plant,
    scenario: Scenario,
    reference: Reference,
    scenario_path: &Path,
    pacing: Pacing,
) -> anyhow::Result<ScenarioRun> {
    let geometry = Experiment::check(plant, &scenario, &reference, scenario_path)?;
    // The robot's own gains where the scenario leaves a controller's at their defaults, so
    // that the records and the metrics name the gains that ran.
    let scenario = scenario
        .with_robot_gains(&plant.manifest().gains)
        .map_err(anyhow::Error::msg)?;
    // The robot's own network unless the scenario names one (the default robot's is
    // `DEFAULT_WEIGHTS`).
    let default_weights = plant.manifest().network.clone();
    let mapping = scenario_mapping(&scenario, &default_weights, &geometry)?;
    let inputs = RunInputs::read(plant, &scenario, scenario_path, &default_weights)?;
    let deadline_enforced = scenario.enforce_deadline || pacing.is_realtime();
    let setup = Setup {
        seed: scenario.seed,
        enforce_deadline: deadline_enforced,
    };
    let mut experiment = Experiment::prepare(plant, &scenario, &mapping, setup)?;
    let episode = Experiment::episode(&scenario, &reference, pacing);
    let mut traces = Vec::new();
    let mut metrics = Vec::new();
    // One robot for all the controllers, each controller built just before its episode.
    for spec in &scenario.controllers {
        let mut controller = experiment.controller(spec)?;
        let trace = experiment
            .rig
            .run(controller.as_mut(), &spec.name, &episode)?;
        let mut m = evaluate(&trace, &reference, scenario.limits.as_ref());
        if !scenario.faults.is_empty() {
            m.faults = evaluate_faults(
                &trace,
                &scenario.faults,
                &reference,
                scenario.limits.as_ref(),
                trace.fallbacks.total(),
            );
        }
        metrics.push(m);
        traces.push(trace);
    }
    Ok(ScenarioRun {
        scenario,
        reference,
        traces,
        metrics,
        deadline_enforced,
        inputs,
    })
}

/// Writes `trace.csv`: time, desired joint angles, then one column set per controller (true
/// and estimated joint angles, true joint velocities, the actuator angles the controller saw
/// and their desired values, with sensor effects also the true actuator angles, applied
/// torques). Fixed decimals (micro-radians, 0.1 mN m) so
/// the same seed gives the same bytes.
///
/// # Errors
/// If the file cannot be written.
pub fn write_trace_csv(path: &Path, run: &ScenarioRun) -> anyhow::Result<()> {
    let Some(t0) = run.traces.first() else {
        anyhow::bail!("{}: a run without a trace", path.display());
    };
    let mut columns = vec![
        Column::pair("pitch_desired_rad", 6, &t0.q_desired, 0),
        Column::pair("roll_desired_rad", 6, &t0.q_desired, 1),
    ];
    for tr in &run.traces {
        let c = &tr.controller;
        for (signal, data) in [
            ("true_rad", &tr.q_true),
            ("est_rad", &tr.q_estimate),
            ("vel_true_rad_s", &tr.q_dot_true),
        ] {
            columns.push(Column::pair(format!("{c}_pitch_{signal}"), 6, data, 0));
            columns.push(Column::pair(format!("{c}_roll_{signal}"), 6, data, 1));
        }
        let mut actuator = vec![("rad", &tr.psi), ("desired_rad", &tr.psi_desired)];
        if run.scenario.plant.spec().sensor_is_active() || !run.scenario.faults.is_empty() {
            // With sensor effects or faults `psi` is what the controller saw; the truth goes
            // beside it.
            actuator.push(("true_rad", &tr.psi_true));
        }
        for (signal, data) in actuator {
            columns.push(Column::pair(format!("{c}_psi_left_{signal}"), 6, data, 0));
            columns.push(Column::pair(format!("{c}_psi_right_{signal}"), 6, data, 1));
        }
        columns.push(Column::pair(format!("{c}_tau_left_nm"), 4, &tr.torque, 0));
        columns.push(Column::pair(format!("{c}_tau_right_nm"), 4, &tr.torque, 1));
        if !tr.external_torque.is_empty() {
            let d = &tr.external_torque;
            columns.push(Column::pair(format!("{c}_tau_ext_pitch_nm"), 4, d, 0));
            columns.push(Column::pair(format!("{c}_tau_ext_roll_nm"), 4, d, 1));
        }
    }
    write_time_series(path, &t0.t, &columns)?;
    Ok(())
}

/// Writes `timing.csv`: measured compute time (microseconds) and the timeout flag per tick and
/// controller. The only output no seed can fix.
///
/// # Errors
/// If the file cannot be written.
pub fn write_timing_csv(path: &Path, run: &ScenarioRun) -> anyhow::Result<()> {
    let Some(t0) = run.traces.first() else {
        anyhow::bail!("{}: a run without a trace", path.display());
    };
    let mut columns = Vec::new();
    for tr in &run.traces {
        let c = &tr.controller;
        let us = &tr.compute_s;
        columns.push(Column::new(
            format!("{c}_compute_us"),
            3,
            us.len(),
            move |i| us[i] * 1e6,
        ));
        columns.push(Column::flags(format!("{c}_timed_out"), &tr.timed_out));
    }
    write_time_series(path, &t0.t, &columns)?;
    Ok(())
}

/// Writes the metrics of every controller as `metrics.json`, the measured ones (compute
/// times, ticks over budget, a real-time run's pacing) beside it as `timing.json`
/// ([`crate::report::measured`]).
///
/// # Errors
/// If the file cannot be written.
pub fn write_metrics_json(path: &Path, run: &ScenarioRun) -> anyhow::Result<()> {
    let file = MetricsFile {
        scenario: &run.scenario.name,
        description: &run.scenario.description,
        mapping: run.scenario.mapping,
        seed: run.scenario.seed,
        deadline_enforced: run.deadline_enforced,
        controllers: ByName(
            run.traces
                .iter()
                .zip(&run.metrics)
                .map(|(t, m)| (t.controller.as_str(), m))
                .collect(),
        ),
        realtime: ByName(
            run.traces
                .iter()
                .filter_map(|t| t.realtime.as_ref().map(|r| (t.controller.as_str(), r)))
                .collect(),
        ),
    };
    write_json_split(path, &path.with_file_name("timing.json"), &file)?;
    Ok(())
}

/// The folder a scenario's results go to.
pub fn results_dir(root: &Path, scenario: &Scenario) -> PathBuf {
    root.join(&scenario.name)
}

fn opt(v: Option<f64>, scale: f64, decimals: usize) -> String {
    v.map_or_else(
        || "never".to_string(),
        |x| format!("{:.decimals$}", x * scale),
    )
}

/// A plain-text table of the run's main metrics, for the terminal, with units. With limits
/// the steady-state error is against the reference clipped to them (the target beyond a
/// limit is not reachable by a controller that respects it).
pub fn metrics_table(run: &ScenarioRun) -> String {
    // The name column fits the longest controller name (10 at least).
    let w = run
        .traces
        .iter()
        .map(|t| t.controller.len())
        .max()
        .unwrap_or(0)
        .max(10);
    let limits = run.scenario.limits.as_ref();
    let ss = if limits.is_some() {
        "ss vs clip"
    } else {
        "ss err"
    };
    let mut s = format!(
        "{}: {}\n{:<w$} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>10} {:>10} {:>10} {:>11} {:>8}\n{:<w$} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>10} {:>10} {:>10} {:>11} {:>8}\n",
        run.scenario.name,
        run.scenario.description,
        "controller",
        "settle",
        "overshoot",
        ss,
        "rmse",
        "violation",
        "fallback",
        "saturated",
        "tick mean",
        "tick p99",
        "tick max",
        "over_budget",
        "timeouts",
        "",
        "[ms]",
        "[mrad]",
        "[mrad]",
        "[mrad]",
        "[mrad]",
        "[ticks]",
        "[ticks]",
        "[us]",
        "[us]",
        "[us]",
        "[ticks]",
        "[ticks]"
    );
    // Settling and overshoot are measured on a joint that steps (`overshoot_rad` is then
    // `Some`); without one (a step of size zero, a spline, a sine) there is nothing to settle,
    // which is not "never".
    let stepped = |m: &RunMetrics, v: Option<f64>, decimals: usize| {
        if m.overshoot_rad.is_none() {
            "no step".to_string()
        } else {
            opt(v, 1e3, decimals)
        }
    };
    for (t, m) in run.traces.iter().zip(&run.metrics) {
        let steady = m.steady_state_feasible_rad;
        s.push_str(&format!(
            "{:<w$} {:>9} {:>10} {:>10.3} {:>10.3} {:>10.3} {:>9} {:>9} {:>10.1} {:>10.1} {:>10.1} {:>11} {:>8}\n",
            t.controller,
            stepped(m, m.settling_time_s, 1),
            stepped(m, m.overshoot_rad, 3),
            steady * 1e3,
            m.rmse_rad * 1e3,
            m.max_violation_rad * 1e3,
            m.health.fallback_ticks,
            m.health.saturated_ticks,
            m.compute_ms_mean * 1e3,
            m.compute_ms_p99 * 1e3,
            m.compute_ms_max * 1e3,
            m.ticks_over_budget,
            m.timeouts
        ));
    }
    for (t, m) in run.traces.iter().zip(&run.metrics) {
        if let Some(why) = m.health.reason() {
            s.push_str(&format!(
                "{}: DEGRADED, {why} (more than {:.0} %): these numbers are the fallback's\n",
                t.controller,
                crate::sim::metrics::DEGRADED_SHARE * 100.0
            ));
        }
    }
    if let Some(f) = run.metrics.iter().find_map(|m| m.faults.as_ref()) {
        s.push_str(&format!(
            "faults: {}\n{:<w$} {:>10} {:>10} {:>10} {:>10} {:>10}\n{:<w$} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            f.faults.join("; "),
            "controller",
            "viol. pre",
            "viol. post",
            "deviation",
            "recovery",
            "fallback",
            "",
            "[mrad]",
            "[mrad]",
            "[mrad]",
            "[ms]",
            "[ticks]"
        ));
        for (t, m) in run.traces.iter().zip(&run.metrics) {
            if let Some(f) = &m.faults {
                s.push_str(&format!(
                    "{:<w$} {:>10.3} {:>10.3} {:>10.3} {:>10} {:>10}\n",
                    t.controller,
                    f.violation_before_rad * 1e3,
                    f.violation_after_rad * 1e3,
                    f.max_deviation_rad * 1e3,
                    opt(f.recovery_s, 1e3, 1),
                    f.fallback_ticks
                ));
            }
        }
        s.push_str(&format!(
            "viol. pre/post: the largest limit violation in the 100 ms before / from the fault's start; \
             deviation: from the pose held in the {:.0} ms before it; recovery: from the fault's \
             end until back within {:.1} mrad of that pose for good\n",
            crate::sim::fault_metrics::PRE_FAULT_WINDOW_S * 1e3,
            f.band_rad * 1e3
        ));
    }
    if let Some(end) = run.traces.first().and_then(|t| t.t.last().copied()) {
        let from = crate::sim::metrics::steady_window_start(end, &run.reference);
        let window = end - from;
        if window < crate::sim::metrics::STEADY_WINDOW_S - 1e-9 {
            s.push_str(&format!(
                "note: the steady state is over the last {:.0} ms only (the run ends {:.0} ms after \
                 the reference comes to rest, not {:.0}): it may hold the transient\n",
                window.max(0.0) * 1e3,
                window.max(0.0) * 1e3,
                crate::sim::metrics::STEADY_WINDOW_S * 1e3
            ));
        }
    }
    if !run.deadline_enforced {
        s.push_str(
            "deadline not enforced (offline run): every rollout computed; over_budget counts the \
             ticks past the paper's 0.85 ms budget\n",
        );
    }
    for t in &run.traces {
        if let Some(r) = &t.realtime {
            s.push_str(&format!(
                "{:<6} real time: jitter mean {:.2} us, p99 {:.2} us, max {:.1} us; {} deadline misses (tick past its 1 ms slot), {} timeouts, longest tick {:.1} us\n",
                t.controller,
                r.jitter_us_mean,
                r.jitter_us_p99,
                r.jitter_us_max,
                r.deadline_misses,
                r.timeouts,
                r.tick_us_max
            ));
        }
    }
    s.trim_end().to_string()
}
