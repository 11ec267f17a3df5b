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
//! 8. `results/faults/`: every `scenarios/faults/*.toml`, a fault injected on a settled foot
//!    at the limit ([`crate::study::faults`]).
//! 9. `results/summary.json` and `results/summary.md`: our numbers beside the paper's, ideal and
//!    hardware side by side, the paper's claims decided on each ([`crate::study::claims`]), and
//!    the robustness boundaries.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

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
use crate::sim::scenario::Scenario;
use crate::study::claims;
use crate::study::figures;
use crate::study::hardware;
use crate::study::inspect;
use crate::study::paper;
use crate::study::paths::{Paths, run_committed_scenario, run_sweep_fresh};
use crate::study::sampling;
use crate::study::summary::{paper_scenarios, summary_markdown};
use crate::study::sweep;
use crate::study::tuning;
use crate::study::{comparison, literal, robustness, timing, variants};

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

/// Runs everything; `log` gets one line per step.
///
/// # Errors
/// Any failure of a step, with its context.
pub fn reproduce(paths: &Paths, log: &mut dyn FnMut(&str)) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let root = &paths.results;
    let r = root.display();
    // One reproduction per results folder at a time.
    let _lock = crate::report::lock::DirLock::acquire(root)?;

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
    let files = crate::study::paths::toml_files(&paths.scenarios)?;
    let mut scenarios = BTreeMap::new();
    let mut runs = Vec::new();
    for file in &files {
        let (scenario, reference) = Scenario::load(file)?;
        let run = run_committed_scenario(&mut plant, scenario, reference, file, paths, root)?;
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

    // The clip of the paper's main claim (skipped, with the reason, where nothing renders).
    crate::study::render::reproduce_clip(&paths.scenarios, &paths.model, root, log)?;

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

    let faults = crate::study::faults::run(paths, log)?;

    let (mapping_study, _) = crate::study::mapping_study::run(
        paths,
        &crate::study::mapping_study::StudyOptions::default(),
        log,
    )?;
    log(&format!("mapping study -> {r}/mapping_study/"));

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
        faults,
        mapping_study: Some(mapping_study),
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
        timing::timing_markdown(&summary).as_bytes(),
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
