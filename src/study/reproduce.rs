//! `ankle-mppi reproduce`: every figure of the paper and the summary, into `results/`.
//!
//! 1. `results/model.json`: the model's facts (`inspect`).
//! 2. `results/mapping/`: Fig. 3, the network's (and the exact map's) joint state estimates
//!    along cubic-spline trajectories, with `summary.json`.
//! 3. `results/pd_tuning/`: the PD gain search and whether it still picks the defaults.
//! 4. `results/<scenario>/`: Figs. 4-7 for every `scenarios/*.toml`, with Fig. 8 (compute
//!    time) for each, traces, timing and metrics.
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
//! 8. `results/summary.json` and `results/summary.md`: our numbers beside the paper's, ideal and
//!    hardware side by side, the paper's claims decided on each ([`crate::study::claims`]), and
//!    the robustness boundaries.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::control::pd::PdSettings;
use crate::mapping::Mapping;
use crate::mapping::exact::ExactMapping;
use crate::mapping::network::MappingNetwork;
use crate::mapping::report::{self, EstimationErrors, ReportSettings};
use crate::plant::Plant;
use crate::plant::kinematics::AnkleGeometry;
use crate::plant::spec::PlantSpec;
use crate::report::measured::write_json_split;
use crate::report::output::{write_atomic, write_json_atomic};
use crate::sim::episode::Pacing;
use crate::sim::experiment::{self, ScenarioRun};
use crate::sim::metrics::RunMetrics;
use crate::sim::scenario::Scenario;
use crate::study::claims::{self, Claim, ScenarioMetrics};
use crate::study::figures;
use crate::study::hardware::{self, HardwareSummary};
use crate::study::inspect;
use crate::study::paper::{self, VIOLATION_BOUND_RAD};
use crate::study::paths::{Paths, run_sweep_fresh};
use crate::study::sampling::{self, SamplingStudy};
use crate::study::sweep::{self, Axis};
use crate::study::tuning;
use crate::study::{comparison, literal, robustness, variants};

/// The default sweep, relative to the scenarios folder.
pub const DEFAULT_SWEEP: &str = "sweeps/limit_below.toml";
/// The paper's setting at the limit below the target (Fig. 5c-d): lambda = 1.0, N = 200.
pub const PAPER_LIMIT_SETTING: [(&str, f64); 2] = [("temperature", 1.0), ("rollouts", 200.0)];
/// How much slower than the paper's setting the chosen one may settle: 25 %.
pub const SETTLING_TOLERANCE: f64 = 1.25;
/// How much faster than the paper's tick ours must be, and the whole reproduction's wall
/// time, s (the reproduction issue's bounds; [`paper::VIOLATION_BOUND_RAD`] is the third).
const SPEEDUP_BOUND: f64 = 10.0;
const REPRODUCE_BOUND_S: f64 = 60.0;
/// The whole reproduction's wall time with the hardware part, s (the hardware issue's bound).
const REPRODUCE_WITH_HARDWARE_BOUND_S: f64 = 120.0;

/// The machine-readable summary.
#[derive(Debug, Serialize)]
pub struct Summary {
    /// Per scenario, per controller, every metric.
    pub scenarios: BTreeMap<String, BTreeMap<String, RunMetrics>>,
    /// Fig. 3 errors of the network and of the exact map.
    pub mapping: BTreeMap<String, EstimationErrors>,
    /// The PD gains the search picked, and whether they are the defaults in use.
    pub pd_tuning: PdTuningSummary,
    /// The default sweep's answer.
    pub sweep: Option<SweepAnswer>,
    /// Mirrored pairs vs independent draws over N ([`crate::study::sampling`]).
    pub sampling: Option<SamplingStudy>,
    /// The paper's scenarios under the hardware profile, with the gains searched there.
    pub hardware: Option<HardwareSummary>,
    /// The paper's claims about Figs. 4-7, decided on each profile.
    pub claims: Vec<Claim>,
    /// The robustness and model-mismatch sweeps ([`crate::study::robustness`]).
    pub robustness: Vec<robustness::Study>,
    /// MPPI's variants ([`crate::study::variants`]).
    pub variants: Option<variants::VariantsStudy>,
    /// The literal MPPI beside ours, with and without the tick of latency
    /// ([`crate::study::literal`]).
    pub literal: Option<literal::LiteralStudy>,
    /// Every controller of the paper's scenarios side by side, ideal and hardware
    /// ([`crate::study::comparison`]).
    pub comparison: Vec<comparison::ComparisonRow>,
    /// Wall time of everything but the hardware part, s.
    pub ideal_seconds: f64,
    /// Wall time of the whole reproduction, s.
    pub seconds: f64,
}

/// What the PD search found.
#[derive(Debug, Serialize)]
pub struct PdTuningSummary {
    /// The search's best gains (network mapping).
    pub best: PdSettings,
    /// Its IAE, rad s.
    pub best_iae_rad_s: f64,
    /// The defaults used by the scenarios.
    pub defaults: PdSettings,
    /// The defaults' IAE in the same search, rad s.
    pub defaults_iae_rad_s: f64,
}

/// One setting's numbers in the sweep answer (means over the seeds; rad, s, ms).
#[derive(Debug, Clone, Serialize)]
pub struct SweepSetting {
    /// lambda (None for PD).
    pub temperature: Option<f64>,
    /// N (None for PD).
    pub rollouts: Option<f64>,
    /// Seeds averaged.
    pub seeds: usize,
    /// Mean vibration, rad.
    pub vibration_rad: Option<f64>,
    /// Its spread over the seeds, rad.
    pub vibration_std_rad: Option<f64>,
    /// Mean settling to the final value, s.
    pub settling_final_s: Option<f64>,
    /// Mean largest limit violation, rad.
    pub max_violation_rad: Option<f64>,
    /// Mean steady error against the clipped reference, rad.
    pub steady_state_error_feasible_rad: Option<f64>,
    /// Mean compute time per tick, ms (measured with the sweep's threads running at once).
    pub compute_ms_mean: Option<f64>,
}

impl SweepSetting {
    fn of(g: &sweep::Group) -> Self {
        Self {
            temperature: g.setting(Axis::mppi("temperature")),
            rollouts: g.setting(Axis::mppi("rollouts")),
            seeds: g.seeds,
            vibration_rad: g.mean_of("vibration_rad"),
            vibration_std_rad: g.std_of("vibration_rad"),
            settling_final_s: g.mean_of("settling_final_s"),
            max_violation_rad: g.mean_of("max_violation_rad"),
            steady_state_error_feasible_rad: g.mean_of("steady_state_error_feasible_rad"),
            compute_ms_mean: g.mean_of("compute_ms_mean"),
        }
    }
}

/// What the default sweep found.
#[derive(Debug, Clone, Serialize)]
pub struct SweepAnswer {
    /// The sweep file.
    pub file: PathBuf,
    /// The scenario swept.
    pub scenario: String,
    /// Grid points run.
    pub grid_points: usize,
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the sweep, s.
    pub seconds: f64,
    /// The least-vibration setting that settles within the bound.
    pub best: SweepSetting,
    /// The paper's setting (lambda 1, N 200).
    pub paper: Option<SweepSetting>,
    /// The PD baseline.
    pub pd: Option<SweepSetting>,
    /// The settling bound, s (1.25 x the paper setting's).
    pub settling_bound_s: f64,
}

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

/// The paper's five scenarios (Figs. 4-7) of a per-scenario table.
fn paper_scenarios(all: &ScenarioMetrics) -> ScenarioMetrics {
    all.iter()
        .filter(|(name, _)| paper::SCENARIOS.contains(&name.as_str()))
        .map(|(name, per)| (name.clone(), per.clone()))
        .collect()
}

/// Runs everything; `log` gets one line per step.
///
/// # Errors
/// Any failure of a step, with its context.
pub fn reproduce(paths: &Paths, log: &mut dyn FnMut(&str)) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let root = &paths.results;
    let r = root.display();

    let plant = Plant::load(&paths.model)?;
    figures::save_mechanism(&plant, &root.join("mechanism.png"))?;
    let facts = inspect::inspect(plant)?;
    write_json_atomic(&root.join("model.json"), &facts)?;
    log(&format!("model facts -> {r}/model.json, {r}/mechanism.png"));

    let mut plant = Plant::load(&paths.model)?;
    let geometry = AnkleGeometry::from_model(plant.model())?;
    let network: Arc<dyn Mapping> = Arc::new(MappingNetwork::load(&paths.weights)?);
    let exact: Arc<dyn Mapping> = Arc::new(ExactMapping::new(geometry));

    // Fig. 3.
    let (net_errors, exact_errors) = write_mapping_report(
        &mut plant,
        network.as_ref(),
        exact.as_ref(),
        &root.join("mapping"),
    )?;
    log(&format!(
        "Fig. 3 -> {r}/mapping/ (network position RMSE {:.5} rad, velocity RMSE {:.4} rad/s)",
        net_errors.pos_rmse_rad, net_errors.vel_rmse_rad_s
    ));

    // The PD search, with the network Jacobian as the paper's PD used.
    let tuning = tuning::tune_pd(&mut plant, Arc::clone(&network), &PlantSpec::default(), 1)?;
    let dir = root.join("pd_tuning");
    tuning::write_trials_csv(&dir.join("trials.csv"), &tuning.trials, true)?;
    let defaults = PdSettings::default();
    // The defaults' score in the same search (NaN if the grid does not hold them).
    let defaults_iae = tuning
        .trials
        .iter()
        .find(|t| t.kp == defaults.kp && t.kd == defaults.kd)
        .map_or(f64::NAN, |t| t.iae_rad_s);
    let pd_tuning = PdTuningSummary {
        best: tuning.best.clone(),
        best_iae_rad_s: tuning.best_iae_rad_s,
        defaults: defaults.clone(),
        defaults_iae_rad_s: defaults_iae,
    };
    write_json_atomic(&dir.join("best.json"), &pd_tuning)?;
    log(&format!(
        "PD search -> {r}/pd_tuning/ (best kp {:?} kd {:?}, IAE {:.3e}; defaults IAE {:.3e})",
        tuning.best.kp, tuning.best.kd, tuning.best_iae_rad_s, defaults_iae
    ));

    // Figs. 4-8.
    let mut files: Vec<PathBuf> = std::fs::read_dir(&paths.scenarios)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut scenarios = BTreeMap::new();
    let mut runs = Vec::new();
    for file in &files {
        let (scenario, reference) = Scenario::load(file)?;
        let mut scenario = scenario;
        if scenario.weights.is_none() {
            scenario.weights = Some(paths.weights.clone());
        }
        let run = experiment::run_scenario(
            &mut plant,
            scenario,
            reference,
            file,
            Pacing::AsFastAsPossible,
        )?;
        figures::write_scenario_outputs(root, &run)?;
        let mut per = BTreeMap::new();
        for (t, m) in run.traces.iter().zip(&run.metrics) {
            per.insert(t.controller.clone(), m.clone());
        }
        log(&format!(
            "{} -> {r}/{}/",
            run.scenario.name, run.scenario.name
        ));
        scenarios.insert(run.scenario.name.clone(), per);
        runs.push(run);
    }

    let sweep = default_sweep(paths)?;
    if let Some(a) = &sweep {
        let v = |x: Option<f64>| x.map_or_else(|| "-".to_string(), |v| format!("{v}"));
        log(&format!(
            "sweep {} -> {r}/sweep/limit_below/ ({} runs in {:.1} s): least vibration at lambda {}, N {}",
            a.file.display(),
            a.grid_points,
            a.seconds,
            v(a.best.temperature),
            v(a.best.rollouts)
        ));
    }

    let sampling = sampling::run(paths)?;
    if let Some(st) = &sampling {
        log(&format!(
            "sweep {} -> {r}/sweep/sampling/ ({} runs in {:.1} s)",
            st.file.display(),
            st.grid_points,
            st.seconds
        ));
    }

    let ideal_seconds = start.elapsed().as_secs_f64();

    let hw = hardware::run(paths, &network, log)?;
    let claims = claims::decide(
        &paper_scenarios(&scenarios),
        Some(&hw.scenarios),
        Some(&hw.gains_on_ideal_plant),
    );

    let order: Vec<String> = runs
        .iter()
        .find(|r| r.scenario.name == "step")
        .map(|r| r.traces.iter().map(|t| t.controller.clone()).collect())
        .unwrap_or_default();
    let limited: Vec<String> = runs
        .iter()
        .filter(|r| r.scenario.limits.is_some())
        .map(|r| r.scenario.name.clone())
        .collect();
    let comparison = comparison::rows(
        &paper_scenarios(&scenarios),
        Some(&hw.scenarios),
        &order,
        &limited,
    );

    let variants = variants::run(paths)?;
    if let Some(v) = &variants {
        log(&format!(
            "sweep {} -> {r}/sweep/mppi_variants/ ({} runs in {:.1} s)",
            v.file.display(),
            v.grid_points,
            v.seconds
        ));
    }
    let literal = literal::run(paths)?;
    if let Some(l) = &literal {
        log(&format!(
            "sweep {} -> {r}/sweep/literal/ ({} runs in {:.1} s)",
            l.file.display(),
            l.grid_points,
            l.seconds
        ));
    }
    let robustness = robustness::run(paths)?;
    for st in &robustness {
        let failing: Vec<String> = st
            .records
            .iter()
            .map(|r| format!("{} {} {}/{}", r.scenario, r.controller, r.failing, r.points))
            .collect();
        log(&format!(
            "sweep {} -> {r}/sweep/{}/ ({} runs in {:.1} s): failing points {}",
            st.file.display(),
            st.name,
            st.grid_points,
            st.seconds,
            failing.join(", ")
        ));
    }

    let mut mapping = BTreeMap::new();
    mapping.insert("network".to_string(), net_errors);
    mapping.insert("exact".to_string(), exact_errors);
    let summary = Summary {
        scenarios,
        mapping,
        pd_tuning,
        sweep,
        sampling,
        hardware: Some(hw),
        comparison,
        claims,
        robustness,
        variants,
        literal,
        ideal_seconds,
        seconds: start.elapsed().as_secs_f64(),
    };
    write_json_split(
        &root.join("summary.json"),
        &root.join("timing.json"),
        &summary,
    )?;
    write_atomic(
        &root.join("summary.md"),
        summary_markdown(&summary, &runs).as_bytes(),
    )?;
    write_atomic(
        &root.join("timing.md"),
        crate::study::timing::timing_markdown(&summary).as_bytes(),
    )?;
    log(&format!(
        "summary -> {r}/summary.{{json,md}}; measured: {r}/timing.{{json,md}}"
    ));
    Ok(summary)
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
    let trace = report::drive(plant, &[network, exact], &ReportSettings::default())?;
    report::write_csv(&dir.join("trace.csv"), &trace)?;
    figures::save(
        &figures::mapping_figure(&trace, 0),
        &dir.join("estimation.png"),
    )?;
    let net = report::errors(&trace, 0);
    let exact = report::errors(&trace, 1);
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

fn ms(v: f64) -> String {
    format!("{v:.4}")
}

fn rad(v: Option<f64>) -> String {
    v.map_or_else(|| "never".to_string(), |x| format!("{x:.4}"))
}

/// The human-readable summary: our numbers beside the paper's.
pub fn summary_markdown(summary: &Summary, runs: &[ScenarioRun]) -> String {
    let mut s = String::new();
    s.push_str("# Results summary\n\n");
    s.push_str(
        "Regenerated by `make reproduce` (`ankle-mppi reproduce`). Simulated plant: MuJoCo 3.17.0, \
         `assets/ankle_fourbar.xml`, 1 kHz. Joint metrics use MuJoCo's true joint angles; the \
         controllers see only actuator angles and velocities. Every number here is fixed by the \
         seeds: the same command gives the same file on an idle and on a busy machine. Compute \
         and wall times, which are measured, are in `timing.md` beside it.\n\n",
    );
    s.push_str("## Fig. 3: joint state estimation from actuator measurements\n\n");
    s.push_str("| mapping | position RMSE [rad] | position max [rad] | velocity RMSE [rad/s] | velocity max [rad/s] |\n|---|---|---|---|---|\n");
    s.push_str(&format!(
        "| paper (NN, simulation) | {} | {} | {} | {} |\n",
        paper::POS_RMSE,
        paper::POS_MAX,
        paper::VEL_RMSE,
        paper::VEL_MAX
    ));
    for (name, e) in &summary.mapping {
        s.push_str(&format!(
            "| ours, {name} | {:.5} | {:.5} | {:.4} | {:.4} |\n",
            e.pos_rmse_rad, e.pos_max_rad, e.vel_rmse_rad_s, e.vel_max_rad_s
        ));
    }
    s.push_str("\n## Figs. 4-7: closed loop, MPPI vs PD\n\n");
    s.push_str("Settling: time after the event to stay within 2% of the step (at least 1 mrad). Steady-state error: RMS over the last second. RMSE: from the event to the end. Violation: largest distance beyond a joint limit.\n\n");
    s.push_str("| scenario | controller | settling [s] | overshoot [rad] | steady-state [rad] | roll steady-state [rad] | RMSE [rad] | RMSE vs clipped ref. [rad] | max violation [rad] | time beyond limit [s] |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for run in runs {
        for (t, m) in run.traces.iter().zip(&run.metrics) {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.5} | {:.5} | {:.5} | {:.5} | {:.5} | {:.3} |\n",
                run.scenario.name,
                t.controller,
                rad(m.settling_time_s),
                rad(m.overshoot_rad),
                m.steady_state_error_rad,
                m.roll.steady_state_error_rad,
                m.rmse_rad,
                m.rmse_feasible_rad,
                m.max_violation_rad,
                m.time_beyond_limit_s
            ));
        }
    }
    s.push_str("\nThe paper's reported values (real robot): step (Fig. 4) MPPI settles 8.0 -> 8.1 s (0.1 s) without much overshoot, PD 0.22 s with 0.06 rad overshoot in pitch; after settling PD has 0.0012 rad steady-state error in roll, MPPI an RMSE of 0.00029 rad. Limits above the target (Fig. 5a-b): PD overshoots ~0.05 rad through the limit, MPPI ~0.01 rad and respects it; settling 0.22 s vs 0.17 s. Limits below the target (Fig. 5c-d): PD crosses the limit, MPPI respects it with vibration (lambda = 1.0). Spline (Fig. 6): roll RMSE 0.0012 (MPPI) and 0.00029 (PD). Sine with limits (Fig. 7): MPPI tracks and respects the limits.\n");
    s.push_str(&targets_markdown(summary));
    if let Some(hw) = &summary.hardware {
        s.push_str(&hardware::markdown(
            hw,
            &paper_scenarios(&summary.scenarios),
            &summary.claims,
        ));
    }
    if !summary.comparison.is_empty() {
        s.push_str(&comparison::markdown(&summary.comparison));
    }
    let t = &summary.pd_tuning;
    s.push_str(&format!(
        "\n## PD gains\n\nGrid search on the 0.2 rad step (see `src/study/tuning.rs`), network Jacobian: best kp {:?}, kd {:?} (IAE {:.3e} rad s); the defaults in use, kp {:?}, kd {:?}, score {:.3e} rad s in the same search.\n",
        t.best.kp, t.best.kd, t.best_iae_rad_s, t.defaults.kp, t.defaults.kd, t.defaults_iae_rad_s
    ));
    if let Some(a) = &summary.sweep {
        s.push_str(&sweep_markdown(a));
    }
    if let Some(st) = &summary.sampling {
        s.push_str(&sampling::markdown(st));
    }
    if let Some(v) = &summary.variants {
        s.push_str(&variants::markdown(v));
    }
    if let Some(l) = &summary.literal {
        s.push_str(&literal::markdown(l));
    }
    s.push_str(&robustness::markdown(&summary.robustness));
    s
}

/// The targets the reproduction is held to, each with our number and whether it is met.
fn targets_markdown(summary: &Summary) -> String {
    let get = |scenario: &str, controller: &str| {
        summary
            .scenarios
            .get(scenario)
            .and_then(|per| per.get(controller))
    };
    let yes_no = |ok: bool| if ok { "yes" } else { "**no**" };
    let mut rows: Vec<(String, String, String, &str)> = Vec::new();
    if let Some(m) = get("step", "mppi") {
        let v = m.roll.steady_state_error_rad;
        rows.push((
            "MPPI roll steady-state error after settling (`step`, RMS over the last second)".into(),
            format!("{} rad", paper::MPPI_ROLL_STEADY_RAD),
            format!("{v:.6} rad"),
            yes_no(v <= paper::MPPI_ROLL_STEADY_RAD),
        ));
    }
    for scenario in ["step_limit_below", "sine"] {
        if let Some(m) = get(scenario, "mppi") {
            let v = m.max_violation_rad;
            rows.push((
                format!("MPPI largest limit violation (`{scenario}`)"),
                format!("respects the limits; bound < {VIOLATION_BOUND_RAD} rad"),
                format!("{v:.5} rad"),
                yes_no(v < VIOLATION_BOUND_RAD),
            ));
        }
    }
    if let Some(m) = get("step_limit_below", "pd") {
        let v = m.max_violation_rad;
        rows.push((
            "PD crosses the limit (`step_limit_below`)".into(),
            "crosses it".into(),
            format!("{v:.5} rad beyond"),
            yes_no(v > 0.0),
        ));
    }
    let paper_runs: Vec<&RunMetrics> = paper::SCENARIOS
        .iter()
        .filter_map(|name| get(name, "mppi"))
        .collect();
    if !paper_runs.is_empty() {
        let timeouts: usize = paper_runs.iter().map(|m| m.timeouts).sum();
        rows.push((
            "MPPI timeouts in the paper scenarios".into(),
            "none".into(),
            format!("{timeouts}"),
            yes_no(timeouts == 0),
        ));
    }
    table("Targets", rows)
}

fn table(title: &str, rows: Vec<(String, String, String, &str)>) -> String {
    let mut s =
        format!("\n## {title}\n\n| target | paper / bound | ours | met |\n|---|---|---|---|\n");
    for (what, bound, ours, met) in rows {
        s.push_str(&format!("| {what} | {bound} | {ours} | {met} |\n"));
    }
    s
}

/// The measured targets (tick speed, the reproduction's wall time), for `timing.md`.
pub(crate) fn measured_targets_markdown(summary: &Summary) -> String {
    let yes_no = |ok: bool| if ok { "yes" } else { "**no**" };
    let mut rows: Vec<(String, String, String, &str)> = Vec::new();
    let paper_runs: Vec<&RunMetrics> = paper::SCENARIOS
        .iter()
        .filter_map(|name| summary.scenarios.get(*name).and_then(|per| per.get("mppi")))
        .collect();
    if !paper_runs.is_empty() {
        let slowest = paper_runs
            .iter()
            .map(|m| m.compute_ms_mean)
            .fold(0.0, f64::max);
        rows.push((
            format!(
                "MPPI mean tick, N = 200, T = 3 (slowest of the {} paper scenarios)",
                paper_runs.len()
            ),
            format!(
                "{} ms; ours at least {SPEEDUP_BOUND}x faster",
                paper::TICK_MEAN_MS
            ),
            format!(
                "{slowest:.4} ms ({:.0}x faster)",
                paper::TICK_MEAN_MS / slowest
            ),
            yes_no(slowest * SPEEDUP_BOUND <= paper::TICK_MEAN_MS),
        ));
    }
    rows.push((
        "`make reproduce` after the build, all but `results/hardware/`".into(),
        format!("under {REPRODUCE_BOUND_S} s"),
        format!("{:.1} s", summary.ideal_seconds),
        yes_no(summary.ideal_seconds < REPRODUCE_BOUND_S),
    ));
    rows.push((
        "the whole `make reproduce` after the build, `results/hardware/` included".into(),
        format!("under {REPRODUCE_WITH_HARDWARE_BOUND_S} s"),
        format!("{:.1} s", summary.seconds),
        yes_no(summary.seconds < REPRODUCE_WITH_HARDWARE_BOUND_S),
    ));
    table("Measured targets", rows)
}

/// Fig. 8's table: MPPI's compute time per tick in every scenario, for `timing.md`.
pub(crate) fn fig8_markdown(summary: &Summary) -> String {
    let mut s = String::new();
    s.push_str("\n## Fig. 8: compute time per MPPI tick\n\n");
    s.push_str("| scenario | mean [ms] | median [ms] | p99 [ms] | max [ms] | ticks > 1 ms | timeouts |\n|---|---|---|---|---|---|---|\n");
    s.push_str(&format!(
        "| paper (PC, N = 200, T = 3) | {} | | | > 1 occasionally | some | 0.85 ms timeout used |\n",
        paper::TICK_MEAN_MS
    ));
    for (name, per) in &summary.scenarios {
        if let Some(m) = per.get("mppi") {
            s.push_str(&format!(
                "| {name} | {} | {} | {} | {} | {} | {} |\n",
                ms(m.compute_ms_mean),
                ms(m.compute_ms_median),
                ms(m.compute_ms_p99),
                ms(m.compute_ms_max),
                m.ticks_over_1ms,
                m.timeouts
            ));
        }
    }
    s
}

fn mrad(v: Option<f64>) -> String {
    v.map_or_else(|| "never".to_string(), |x| format!("{:.3}", x * 1e3))
}

fn msec(v: Option<f64>) -> String {
    v.map_or_else(|| "never".to_string(), |x| format!("{:.1}", x * 1e3))
}

/// The sweep section of the summary.
fn sweep_markdown(a: &SweepAnswer) -> String {
    let mut s = format!(
        "\n## Parameter sweep: lambda x N at the limit (Fig. 5c-d)\n\n`{}` on `{}` ({} runs; shortened runs: step at 0.5 s, 2 s after it; means over the seeds). Vibration: RMS of the joint's deviation from its 25 ms moving average over the last second. Settling: to the run's own final value. The least-vibration setting among those that settle within {:.0} ms (1.25 x the paper's lambda = 1, N = 200):\n\n",
        a.file.display(),
        a.scenario,
        a.grid_points,
        a.settling_bound_s * 1e3
    );
    s.push_str("| setting | lambda | N | seeds | vibration [mrad] | settling [ms] | max violation [mrad] | steady error vs clipped ref. [mrad] |\n|---|---|---|---|---|---|---|---|\n");
    let row = |label: &str, x: &SweepSetting| {
        format!(
            "| {label} | {} | {} | {} | {} +/- {} | {} | {} | {} |\n",
            x.temperature.map_or("-".into(), |v| format!("{v}")),
            x.rollouts.map_or("-".into(), |v| format!("{v}")),
            x.seeds,
            mrad(x.vibration_rad),
            mrad(x.vibration_std_rad),
            msec(x.settling_final_s),
            mrad(x.max_violation_rad),
            mrad(x.steady_state_error_feasible_rad),
        )
    };
    s.push_str(&row("least vibration", &a.best));
    if let Some(p) = &a.paper {
        s.push_str(&row("paper (Fig. 5c-d)", p));
    }
    if let Some(p) = &a.pd {
        s.push_str(&row("PD baseline", p));
    }
    s.push_str("\nHeatmaps of every metric over lambda x N: `results/sweep/limit_below/*.png`; every run: `sweep.csv`; means and spreads: `summary.csv`.\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(step_roll_steady: f64, limit_violation: f64, tick_ms: f64) -> Summary {
        let mut scenarios = BTreeMap::new();
        for name in paper::SCENARIOS {
            let mut mppi = RunMetrics {
                compute_ms_mean: tick_ms,
                ..RunMetrics::default()
            };
            if name == "step" {
                mppi.roll.steady_state_error_rad = step_roll_steady;
            }
            if name == "step_limit_below" {
                mppi.max_violation_rad = limit_violation;
            }
            let pd = RunMetrics {
                max_violation_rad: 0.056,
                ..RunMetrics::default()
            };
            scenarios.insert(
                name.to_string(),
                BTreeMap::from([("mppi".to_string(), mppi), ("pd".to_string(), pd)]),
            );
        }
        Summary {
            scenarios,
            mapping: BTreeMap::new(),
            pd_tuning: PdTuningSummary {
                best: PdSettings::default(),
                best_iae_rad_s: 0.0,
                defaults: PdSettings::default(),
                defaults_iae_rad_s: 0.0,
            },
            sweep: None,
            sampling: None,
            hardware: None,
            claims: Vec::new(),
            robustness: Vec::new(),
            variants: None,
            literal: None,
            comparison: Vec::new(),
            ideal_seconds: 20.0,
            seconds: 70.0,
        }
    }

    fn row<'a>(table: &'a str, starts: &str) -> &'a str {
        table
            .lines()
            .find(|l| l.starts_with(&format!("| {starts}")))
            .unwrap_or_else(|| panic!("no row '{starts}' in\n{table}"))
    }

    #[test]
    fn the_targets_table_says_which_bound_is_missed() {
        let met = targets_markdown(&summary(0.00001, 0.001, 0.02));
        assert!(!met.contains("**no**"), "{met}");
        assert_eq!(met.matches("| yes |").count(), 5, "{met}");
        let measured = measured_targets_markdown(&summary(0.00001, 0.001, 0.02));
        assert_eq!(measured.matches("| yes |").count(), 3, "{measured}");
        assert!(
            !met.contains("tick"),
            "a measured number in the summary: {met}"
        );

        let missed = targets_markdown(&summary(0.001, 0.006, 0.1));
        assert!(row(&missed, "MPPI roll steady-state").ends_with("| **no** |"));
        assert!(
            row(&missed, "MPPI largest limit violation (`step_limit_below`)")
                .ends_with("| **no** |")
        );
        assert!(row(&missed, "MPPI largest limit violation (`sine`)").ends_with("| yes |"));
        // 0.1 ms is only 6x faster than the paper's 0.617 ms.
        let slow = measured_targets_markdown(&summary(0.001, 0.006, 0.1));
        assert!(row(&slow, "MPPI mean tick").ends_with("| **no** |"));
        assert!(row(&missed, "PD crosses").ends_with("| yes |"));
    }

    #[test]
    fn the_wall_time_targets_are_the_ideal_part_and_the_whole() {
        let mut s = summary(0.00001, 0.001, 0.02);
        s.ideal_seconds = 65.0;
        s.seconds = 100.0;
        let t = measured_targets_markdown(&s);
        assert!(row(&t, "`make reproduce` after the build, all but").ends_with("| **no** |"));
        assert!(row(&t, "the whole `make reproduce`").ends_with("| yes |"));
        s.ideal_seconds = 50.0;
        s.seconds = 130.0;
        let t = measured_targets_markdown(&s);
        assert!(row(&t, "`make reproduce` after the build, all but").ends_with("| yes |"));
        assert!(row(&t, "the whole `make reproduce`").ends_with("| **no** |"));
    }
}
