//! `reproduce`'s hardware part: the paper's experiments of Sec. IV-B (Figs. 4-7) again on the
//! robot as it really is, the `hardware` profile of [`crate::plant::spec`], into
//! `<results>/hardware/`.
//!
//! Gains tuned on the ideal plant limit-cycle on that robot, for both controllers, so both are
//! re-tuned first by the one rule of [`crate::study::tuning`], on the hardware robot:
//! 1. `hardware/pd_tuning/`: the PD baseline's search (`trials.csv`, `best.json`);
//! 2. `hardware/mppi_tuning/`: the search of MPPI's actuator PD gains (`kp`, `kd`), every other
//!    MPPI setting the `step` scenario's (`trials.csv`, `best.json`).
//!
//! Each `best.json` also scores the gains the ideal scenarios use on the hardware robot, for
//! comparison. Then each of [`paper::SCENARIOS`] is loaded from its file, switched to the
//! profile (`plant.profile`), given the searched gains (`pd.kp`, `pd.kd`, `mppi.kp`,
//! `mppi.kd`; the PD's also as the MPC's fallback, `mpc.fallback_kp`, `mpc.fallback_kd`), the
//! MPC's model given the profile's round trip (`mpc.delay_ticks`, `mpc.bandwidth_hz`: what the
//! robot's bus and drive datasheet say, [`mpc_round_trip`]) with [`Scenario::set`] and run into
//! `hardware/<scenario>/`, with the same files and figures as the ideal runs. Nothing here is
//! hard-coded but the profile's name: the gains come from the searches of this run, the round
//! trip from the profile.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::control::kind::BuildContext;
use crate::control::pd::PdSettings;
use crate::control::registry::ControllerSpec;
use crate::mapping::Mapping;
use crate::plant::Plant;
use crate::plant::profile::PlantTable;
use crate::report::output::write_json_atomic;
use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::scenario::Scenario;
use crate::sim::spread::{SPREAD_SEEDS, seed_spread};
use crate::study::claims::{self, Claim, ScenarioMetrics, Verdict};
use crate::study::figures::write_scenario_outputs;
use crate::study::paper;
use crate::study::paths::Paths;
use crate::study::study::{Context, Study, WallTime, entry_of};
use crate::study::tuning::write_trials_csv;
use crate::study::tuning::{self, TrialResult, TrialRobot};

/// The profile the part runs under.
pub const PROFILE: &str = "hardware";
/// Its folder under the results root.
pub const DIR: &str = "hardware";
/// The scenario whose MPPI settings the actuator-gain search keeps (Fig. 4's step).
pub const TUNING_SCENARIO: &str = "step";

/// A gain set's score in a search: the rule of [`crate::study::tuning`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// IAE over both joints in the second after the step, rad s.
    pub iae_rad_s: f64,
    /// Fraction of ticks with a torque at a motor limit.
    pub saturated_fraction: f64,
    /// Whether the rule admits it.
    pub admissible: bool,
}

impl Score {
    fn of((iae_rad_s, saturated_fraction): (f64, f64)) -> Self {
        Self {
            iae_rad_s,
            saturated_fraction,
            admissible: tuning::admissible(iae_rad_s, saturated_fraction),
        }
    }
}

/// The PD baseline's gains on the hardware robot (`hardware/pd_tuning/best.json`).
#[derive(Debug, Clone, Serialize)]
pub struct PdGains {
    /// The search's best gains, used in `hardware/<scenario>/`.
    pub best: PdSettings,
    /// Their IAE, rad s.
    pub best_iae_rad_s: f64,
    /// Their fraction of ticks with a torque at a motor limit.
    pub best_saturated_fraction: f64,
    /// Trials run.
    pub trials: usize,
    /// Admissible trials.
    pub admissible_trials: usize,
    /// The largest Kp and the largest Kd of an admissible trial of the common pass.
    pub largest_admissible: [f64; 2],
    /// The gains the ideal scenarios use (the defaults, tuned on the ideal plant).
    pub ideal_gains: PdSettings,
    /// Their score on the hardware robot.
    pub ideal_gains_on_hardware: Score,
}

/// MPPI's actuator PD gains on the hardware robot (`hardware/mppi_tuning/best.json`).
#[derive(Debug, Clone, Serialize)]
pub struct MppiGains {
    /// The search's best actuator stiffness, N m/rad, used in `hardware/<scenario>/`.
    pub kp: f64,
    /// The search's best actuator damping, N m s/rad.
    pub kd: f64,
    /// Their IAE, rad s.
    pub best_iae_rad_s: f64,
    /// Their fraction of ticks with a torque at a motor limit.
    pub best_saturated_fraction: f64,
    /// Trials run.
    pub trials: usize,
    /// Admissible trials.
    pub admissible_trials: usize,
    /// The largest Kp and the largest Kd of an admissible trial.
    pub largest_admissible: [f64; 2],
    /// The scenario whose other MPPI settings the search kept.
    pub settings_of: String,
    /// The actuator gains the ideal scenarios use (kp, kd).
    pub ideal_gains: [f64; 2],
    /// Their score on the hardware robot.
    pub ideal_gains_on_hardware: Score,
}

/// What the hardware part found.
#[derive(Debug, Clone, Serialize)]
pub struct HardwareSummary {
    /// The `[plant]` profile.
    pub profile: String,
    /// The PD baseline's search.
    pub pd_tuning: PdGains,
    /// MPPI's actuator-gain search.
    pub mppi_tuning: MppiGains,
    /// Per scenario, per controller, every metric (the paper's five scenarios).
    pub scenarios: ScenarioMetrics,
    /// The same scenarios and gains on the ideal plant (no files): what the gains do without
    /// the robot's effects.
    pub gains_on_ideal_plant: ScenarioMetrics,
    /// Wall time of the part, s.
    pub seconds: f64,
    /// Of it, the wall time of the figures' spread bands (the scenarios run again under the
    /// other seeds of [`crate::sim::spread::spread_seeds`]), s; measured, so `timing.md`'s
    /// and not `summary.json`'s.
    #[serde(skip)]
    pub spread_seconds: f64,
}

fn controller<'a>(scenario: &'a Scenario, name: &str) -> anyhow::Result<&'a ControllerSpec> {
    scenario
        .controllers
        .iter()
        .find(|c| c.name == name)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "scenario '{}' has no controller named '{name}' (its controllers: {})",
                scenario.name,
                scenario.controller_names()
            )
        })
}

fn float_setting(c: &ControllerSpec, key: &str) -> anyhow::Result<f64> {
    match c.get(key) {
        Some(crate::settings::Value::Real(x)) => Ok(x),
        _ => Err(anyhow::anyhow!("controller '{}' has no `{key}`", c.name)),
    }
}

/// The saturated fraction of the admissible trial with these gains (NaN if none).
fn best_saturated(trials: &[TrialResult], kp: [f64; 2], kd: [f64; 2]) -> f64 {
    trials
        .iter()
        .find(|t| t.admissible && t.kp == kp && t.kd == kd)
        .map_or(f64::NAN, |t| t.saturated_fraction)
}

/// The largest Kp and the largest Kd among the admissible trials of the common pass (NaN if
/// none).
fn largest_admissible(trials: &[TrialResult]) -> [f64; 2] {
    let ok = || trials.iter().filter(|t| t.pass == "common" && t.admissible);
    let max = |v: Vec<f64>| v.into_iter().reduce(f64::max).unwrap_or(f64::NAN);
    [
        max(ok().map(|t| t.kp[0]).collect()),
        max(ok().map(|t| t.kd[0]).collect()),
    ]
}

fn pair(v: [f64; 2]) -> toml::Value {
    toml::Value::Array(vec![toml::Value::Float(v[0]), toml::Value::Float(v[1])])
}

/// The loop's round trip as a plant's spec states it, in the terms of the MPC's model
/// ([`crate::control::mpc::MpcSettings::delay_ticks`], `bandwidth_hz`): the dead time D (the
/// measurement's and the command's delays, and one tick more with a torque bandwidth, whose
/// `filterexact` lag MuJoCo applies a step late; the reading's own tick of age is the model's)
/// and the torque bandwidth (0: none). 2 ticks and 300 Hz on the `hardware` profile, what
/// `ankle-mppi identify` measures there (2 ticks, 271 Hz); 0 and 0 on the ideal plant.
pub fn mpc_round_trip(spec: &crate::plant::spec::PlantSpec) -> (usize, f64) {
    let bandwidth = spec.actuator.bandwidth_hz;
    let delay = spec.sensor.delay_ticks.max(0)
        + spec.actuator.delay_ticks.max(0)
        + i64::from(bandwidth.is_some())
        - i64::from(spec.sensor.fresh);
    (delay.max(0) as usize, bandwidth.unwrap_or(0.0))
}

/// The scenario file `name` with the given gains (PD kp, kd, also the MPC's fallback PD's;
/// MPPI's actuator kp, kd) and, with `on_hardware`, under the hardware profile, the MPC's model
/// given the profile's round trip ([`mpc_round_trip`]), its description saying so (it titles
/// the figures).
///
/// # Errors
/// A bad file, or a scenario without controllers named `mppi` and `pd`.
pub fn hardware_scenario(
    paths: &Paths,
    name: &str,
    pd: &PdSettings,
    mppi: [f64; 2],
    on_hardware: bool,
) -> anyhow::Result<(Scenario, crate::sim::reference::Reference)> {
    hardware_scenario_file(
        paths,
        &paths.scenarios.join(format!("{name}.toml")),
        pd,
        mppi,
        on_hardware,
    )
}

/// [`hardware_scenario`] for the scenario file at `file` (any folder: the fault study's
/// `scenarios/faults/*.toml`).
///
/// # Errors
/// A bad file, or a scenario without controllers named `mppi` and `pd`.
pub fn hardware_scenario_file(
    paths: &Paths,
    file: &std::path::Path,
    pd: &PdSettings,
    mppi: [f64; 2],
    on_hardware: bool,
) -> anyhow::Result<(Scenario, crate::sim::reference::Reference)> {
    let (mut scenario, reference) = Scenario::load(file)?;
    let name = scenario.name.clone();
    if scenario.weights.is_none() {
        scenario.weights = Some(paths.weights.clone());
    }
    let set = |s: &mut Scenario, path: &str, v: toml::Value| {
        s.set(path, v)
            .map_err(|e| anyhow::anyhow!("scenario '{name}': {e}"))
    };
    if on_hardware {
        set(
            &mut scenario,
            "plant.profile",
            toml::Value::String(PROFILE.into()),
        )?;
    }
    // The PD's searched gains go to every controller of the PD family (the clipped, ramped
    // and CBF-filtered PD share its law, so they share its gains).
    let pd_family: Vec<String> = scenario
        .controllers
        .iter()
        .filter(|c| crate::control::pd::has_pd_gains(c.kind))
        .map(|c| c.name.clone())
        .collect();
    for c in &pd_family {
        set(&mut scenario, &format!("{c}.kp"), pair(pd.kp))?;
        set(&mut scenario, &format!("{c}.kd"), pair(pd.kd))?;
    }
    // The MPC's fallback PD is the PD's law: it takes the PD's searched gains too. On the
    // hardware robot its model also takes the loop's round trip as the profile states it.
    let mpcs: Vec<String> = scenario
        .controllers
        .iter()
        .filter(|c| c.kind.kind == crate::control::mpc::KIND.kind)
        .map(|c| c.name.clone())
        .collect();
    let (delay, bandwidth) = mpc_round_trip(scenario.plant.spec());
    for c in &mpcs {
        set(&mut scenario, &format!("{c}.fallback_kp"), pair(pd.kp))?;
        set(&mut scenario, &format!("{c}.fallback_kd"), pair(pd.kd))?;
        if on_hardware {
            set(
                &mut scenario,
                &format!("{c}.delay_ticks"),
                toml::Value::Integer(delay as i64),
            )?;
            set(
                &mut scenario,
                &format!("{c}.bandwidth_hz"),
                toml::Value::Float(bandwidth),
            )?;
        }
    }
    set(&mut scenario, "mppi.kp", toml::Value::Float(mppi[0]))?;
    set(&mut scenario, "mppi.kd", toml::Value::Float(mppi[1]))?;
    scenario.description = if on_hardware {
        format!(
            "{} - hardware profile, re-tuned gains",
            scenario.description
        )
    } else {
        format!("{} - ideal plant, hardware gains", scenario.description)
    };
    Ok((scenario, reference))
}

/// Runs the hardware part into `<results>/hardware/`; `pd_mapping` is the mapping the PD search
/// uses (the network, as for the ideal search). `log` gets one line per step.
///
/// # Errors
/// A bad scenario file, a failed run or write.
pub fn run(
    paths: &Paths,
    pd_mapping: &Arc<dyn Mapping>,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<HardwareSummary> {
    let start = Instant::now();
    let root = paths.results.join(DIR);
    let r = root.display();
    let table = PlantTable::profile(PROFILE)?;
    let spec = table.spec();
    let mut plant = Plant::load(&paths.model)?;

    // The step scenario: its seed seeds the robot, its MPPI settings stay in the MPPI search.
    let (step, _) = Scenario::load(paths.scenarios.join(format!("{TUNING_SCENARIO}.toml")))?;
    let seed = step.seed;

    // 1. The PD baseline.
    let pd = tuning::tune_pd(&mut plant, Arc::clone(pd_mapping), spec, seed)?;
    let ideal_pd = PdSettings::default();
    let ideal_pd_score = {
        let mut robot = TrialRobot::new(&mut plant, spec, seed)?;
        Score::of(tuning::score_pd(&mut robot, pd_mapping, &ideal_pd)?)
    };
    let dir = root.join("pd_tuning");
    write_trials_csv(&dir.join("trials.csv"), &pd.trials, true)?;
    let pd_gains = PdGains {
        best: pd.best.clone(),
        best_iae_rad_s: pd.best_iae_rad_s,
        best_saturated_fraction: best_saturated(&pd.trials, pd.best.kp, pd.best.kd),
        trials: pd.trials.len(),
        admissible_trials: pd.trials.iter().filter(|t| t.admissible).count(),
        largest_admissible: largest_admissible(&pd.trials),
        ideal_gains: ideal_pd.clone(),
        ideal_gains_on_hardware: ideal_pd_score,
    };
    write_json_atomic(&dir.join("best.json"), &pd_gains)?;
    log(&format!(
        "hardware PD search -> {r}/pd_tuning/ (best kp {:?} kd {:?}, IAE {:.3e}; ideal gains IAE {:.3e}, saturated {:.1}%)",
        pd.best.kp,
        pd.best.kd,
        pd.best_iae_rad_s,
        ideal_pd_score.iae_rad_s,
        ideal_pd_score.saturated_fraction * 100.0
    ));

    // 2. MPPI's actuator PD, the mapping and seed as the step scenario's run has them.
    let mppi_spec = controller(&step, "mppi")?;
    let geometry = plant.geometry()?;
    let weights = step
        .weights
        .clone()
        .unwrap_or_else(|| paths.weights.clone());
    let ctx = BuildContext {
        mapping: experiment::load_mapping(step.mapping, Some(&weights), &geometry)?,
        seed,
        enforce_deadline: false,
    };
    let mppi = tuning::tune_mppi(&mut plant, mppi_spec, &ctx, spec, seed)?;
    let ideal_mppi = [
        float_setting(mppi_spec, "kp")?,
        float_setting(mppi_spec, "kd")?,
    ];
    let ideal_mppi_score = {
        let mut robot = TrialRobot::new(&mut plant, spec, seed)?;
        Score::of(tuning::score_mppi(
            &mut robot,
            mppi_spec,
            &ctx,
            ideal_mppi[0],
            ideal_mppi[1],
        )?)
    };
    let dir = root.join("mppi_tuning");
    write_trials_csv(&dir.join("trials.csv"), &mppi.trials, false)?;
    let mppi_gains = MppiGains {
        kp: mppi.kp,
        kd: mppi.kd,
        best_iae_rad_s: mppi.best_iae_rad_s,
        best_saturated_fraction: best_saturated(
            &mppi.trials,
            [mppi.kp, mppi.kp],
            [mppi.kd, mppi.kd],
        ),
        trials: mppi.trials.len(),
        admissible_trials: mppi.trials.iter().filter(|t| t.admissible).count(),
        largest_admissible: largest_admissible(&mppi.trials),
        settings_of: TUNING_SCENARIO.to_string(),
        ideal_gains: ideal_mppi,
        ideal_gains_on_hardware: ideal_mppi_score,
    };
    write_json_atomic(&dir.join("best.json"), &mppi_gains)?;
    log(&format!(
        "hardware MPPI actuator-gain search -> {r}/mppi_tuning/ (best kp {} kd {}, IAE {:.3e}; ideal gains IAE {:.3e}, saturated {:.1}%)",
        mppi.kp,
        mppi.kd,
        mppi.best_iae_rad_s,
        ideal_mppi_score.iae_rad_s,
        ideal_mppi_score.saturated_fraction * 100.0
    ));

    // 3. Figs. 4-7 with those gains on the hardware robot, then (metrics only) on the ideal
    // plant, which tells the gains' part from the robot's.
    let mut scenarios = ScenarioMetrics::new();
    let mut gains_on_ideal_plant = ScenarioMetrics::new();
    let mut spread_seconds = 0.0;
    for name in paper::SCENARIOS {
        let file = paths.scenarios.join(format!("{name}.toml"));
        for on_hardware in [true, false] {
            let (scenario, reference) =
                hardware_scenario(paths, name, &pd.best, [mppi.kp, mppi.kd], on_hardware)?;
            let run = experiment::run_scenario(
                &mut plant,
                scenario,
                reference,
                &file,
                Pacing::AsFastAsPossible,
            )?;
            let per = run
                .traces
                .iter()
                .zip(&run.metrics)
                .map(|(t, m)| (t.controller.clone(), m.clone()))
                .collect();
            if on_hardware {
                let started = Instant::now();
                let spread = seed_spread(&mut plant, &run, SPREAD_SEEDS)?;
                spread_seconds += started.elapsed().as_secs_f64();
                write_scenario_outputs(&root, &run, spread.as_ref(), &[])?;
                scenarios.insert(name.to_string(), per);
                log(&format!("{name} (hardware) -> {r}/{name}/"));
            } else {
                gains_on_ideal_plant.insert(name.to_string(), per);
            }
        }
    }
    Ok(HardwareSummary {
        profile: PROFILE.to_string(),
        pd_tuning: pd_gains,
        mppi_tuning: mppi_gains,
        scenarios,
        gains_on_ideal_plant,
        seconds: start.elapsed().as_secs_f64(),
        spread_seconds,
    })
}

fn score_text(s: &Score) -> String {
    format!(
        "IAE {:.3e} rad s, {:.1}% of ticks at a motor limit{}",
        s.iae_rad_s,
        s.saturated_fraction * 100.0,
        if s.admissible {
            ""
        } else {
            " (not admissible)"
        }
    )
}

/// The summary's hardware section: the gains, the side-by-side table of every Fig. 4-7
/// number, the claims on each profile, and whether the paper's PD behaviour appears.
pub fn markdown(hw: &HardwareSummary, ideal: &ScenarioMetrics, claims: &[Claim]) -> String {
    let mut s = String::from("\n## Figs. 4-7 under the hardware profile\n\n");
    s.push_str(&format!(
        "The paper's five scenarios again, on the robot as the `{}` profile makes it (`assets/profiles/hardware.toml`: {}; and, as on every plant here, one tick of measurement latency). Files: `results/{DIR}/<scenario>/`, the same as the ideal runs'. The controllers' mapping stays the nominal model's network.\n\n",
        hw.profile,
        crate::plant::profile::PlantTable::profile(&hw.profile)
            .map_or_else(|e| e.to_string(), |t| t.spec().describe()),
    ));
    let (delay, bandwidth) = crate::plant::profile::PlantTable::profile(&hw.profile)
        .map_or((0, 0.0), |t| mpc_round_trip(t.spec()));
    s.push_str(&format!("### Gains\n\nGains tuned on the ideal plant are not the ones an engineer would keep on this robot, so both controllers are searched again on it, by the one rule of `src/study/tuning.rs`: the 0.2 rad step, the least IAE over the second after it, trials with a torque at a motor limit (`ctrlrange` or the torque-speed limit) on more than 5% of the ticks excluded. The PD: a common (Kp, Kd) over the grid, then each joint. MPPI: its actuator PD (one Kp, Kd for both motors, the common pass over the same grid), every other setting the `step` scenario's. The searched gains are then set in every hardware scenario (`pd.kp`, `pd.kd` for the PD and the PD family built on its law: `pd_clip`, `pd_ramp`, `pd_cbf`; `mppi.kp`, `mppi.kd`); MPPI's temperature stays each scenario's own, the MPC keeps its weights; its fallback PD (a tick whose QP finds no solution) takes the PD's searched gains, and its model the profile's round trip (`mpc.delay_ticks` {delay}, `mpc.bandwidth_hz` {bandwidth}: `src/study/hardware.rs`, `mpc_round_trip`). Trials: `results/hardware/pd_tuning/trials.csv`, `results/hardware/mppi_tuning/trials.csv`.\n\n"));
    s.push_str("| controller | gains used on the ideal plant | their score on the hardware robot | gains searched on the hardware robot | their score | admissible trials | largest admissible Kp, Kd (common pass) |\n|---|---|---|---|---|---|---|\n");
    let p = &hw.pd_tuning;
    s.push_str(&format!(
        "| PD (joint space, pitch / roll) | Kp {:?}, Kd {:?} | {} | **Kp {:?}, Kd {:?}** | {} | {} of {} | {}, {} |\n",
        p.ideal_gains.kp,
        p.ideal_gains.kd,
        score_text(&p.ideal_gains_on_hardware),
        p.best.kp,
        p.best.kd,
        score_text(&Score::of((p.best_iae_rad_s, p.best_saturated_fraction))),
        p.admissible_trials,
        p.trials,
        p.largest_admissible[0],
        p.largest_admissible[1]
    ));
    let m = &hw.mppi_tuning;
    s.push_str(&format!(
        "| MPPI actuator PD (both motors) | Kp {}, Kd {} | {} | **Kp {}, Kd {}** | {} | {} of {} | {}, {} |\n",
        m.ideal_gains[0],
        m.ideal_gains[1],
        score_text(&m.ideal_gains_on_hardware),
        m.kp,
        m.kd,
        score_text(&Score::of((m.best_iae_rad_s, m.best_saturated_fraction))),
        m.admissible_trials,
        m.trials,
        m.largest_admissible[0],
        m.largest_admissible[1]
    ));
    s.push_str("\n### Every Fig. 4-7 number: ideal plant, hardware profile, paper\n\nSettling: time after the event to stay within 2% of the step (at least 1 mrad), both joints; overshoot, steady state (RMS over the last second), RMSE (from the event on) and violation: the larger of the two joints unless marked roll. The paper's numbers are its real robot's, in pitch where it says so; \"-\": not reported, or no step.\n\n");
    s.push_str(&claims::side_by_side_markdown(ideal, Some(&hw.scenarios)));
    s.push_str("\n### The paper's claims, decided on each profile\n\nEach verdict is computed from the numbers above by the rule in its row (`src/study/claims.rs`).\n\n");
    s.push_str(&claims::claims_markdown(claims));
    let causes = claims::causes_markdown(claims);
    if !causes.is_empty() {
        s.push_str("\n### Where a claim does not hold: the likely cause\n\n");
        s.push_str(&causes);
    }
    s.push_str(&pd_behaviour_markdown(claims));
    s
}

/// Whether the paper's PD behaviour (tens of mrad of overshoot, settling in about 0.2 s)
/// appears on each profile, from the two claims that say so.
pub fn pd_behaviour_markdown(claims: &[Claim]) -> String {
    let find = |id: &str| claims.iter().find(|c| c.id == id);
    let (Some(o), Some(t)) = (find("pd_overshoot"), find("pd_settling")) else {
        return String::new();
    };
    let says = |o: Option<&Verdict>, t: Option<&Verdict>| match (o, t) {
        (Some(o), Some(t)) => {
            let what = match (o.holds, t.holds) {
                (true, true) => "appears: both its overshoot and its settling time",
                (true, false) => "appears in part: its overshoot, not its settling time",
                (false, true) => "appears in part: its settling time, not its overshoot",
                (false, false) => "does not appear: neither its overshoot nor its settling time",
            };
            format!("{what} ({}; {})", o.numbers, t.numbers)
        }
        _ => "cannot be told (a run is missing)".into(),
    };
    format!(
        "\n**The paper's PD behaviour** (overshoot of tens of mrad, settling in about 0.2 s, Fig. 4): on the ideal plant it {}; under the hardware profile, with the gains searched there, it {}.\n",
        says(o.ideal.as_ref(), t.ideal.as_ref()),
        says(o.hardware.as_ref(), t.hardware.as_ref()),
    )
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::control::kind::{KindSettings, settings_of};
    use crate::control::mpc::MpcSettings;
    use crate::control::mppi::MppiSettings;
    use crate::control::pd::PdSettings;

    fn paths() -> Paths {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        Paths {
            model: root.join(crate::plant::DEFAULT_MODEL),
            weights: root.join(experiment::DEFAULT_WEIGHTS),
            scenarios: root.join("scenarios"),
            results: std::env::temp_dir(),
        }
    }

    #[test]
    fn a_hardware_scenario_has_the_profile_and_the_searched_gains_and_nothing_else() {
        let pd = PdSettings {
            kp: [300.0, 250.0],
            kd: [4.0, 3.0],
        };
        let (ideal, _) = Scenario::load(paths().scenarios.join("step_limit_below.toml")).unwrap();
        let (hw, _) =
            hardware_scenario(&paths(), "step_limit_below", &pd, [200.0, 6.0], true).unwrap();
        assert_eq!(hw.plant.profile_name(), "hardware");
        assert_eq!(
            hw.plant.spec(),
            PlantTable::profile(PROFILE).unwrap().spec()
        );
        fn of<S: KindSettings>(s: &Scenario, name: &str) -> S {
            settings_of::<S>(controller(s, name).unwrap().config.as_ref())
                .unwrap()
                .clone()
        }
        let hw_pd: PdSettings = of(&hw, "pd");
        assert_eq!(hw_pd, pd);
        let hw_mppi: MppiSettings = of(&hw, "mppi");
        let ideal_mppi: MppiSettings = of(&ideal, "mppi");
        assert_eq!((hw_mppi.kp, hw_mppi.kd), (200.0, 6.0));
        // Everything else is the scenario's own: lambda = 1 at the limit stays.
        assert_eq!(hw_mppi.temperature, 1.0);
        assert_eq!(
            MppiSettings {
                kp: ideal_mppi.kp,
                kd: ideal_mppi.kd,
                ..hw_mppi
            },
            ideal_mppi
        );
        // The MPC: the PD's gains for its fallback, the profile's round trip in its model,
        // everything else the scenario's own.
        let hw_mpc: MpcSettings = of(&hw, "mpc");
        let ideal_mpc: MpcSettings = of(&ideal, "mpc");
        assert_eq!((hw_mpc.fallback_kp, hw_mpc.fallback_kd), (pd.kp, pd.kd));
        assert_eq!((hw_mpc.delay_ticks, hw_mpc.bandwidth_hz), (2, 300.0));
        assert_eq!(
            MpcSettings {
                fallback_kp: ideal_mpc.fallback_kp,
                fallback_kd: ideal_mpc.fallback_kd,
                delay_ticks: 0,
                bandwidth_hz: 0.0,
                ..hw_mpc.clone()
            },
            ideal_mpc
        );
        assert_eq!(ideal_mpc.horizon, 5);
        assert_eq!(hw.limits, ideal.limits);
        assert_eq!(hw.reference, ideal.reference);
        assert!(hw.description.ends_with("hardware profile, re-tuned gains"));

        let (on_ideal, _) =
            hardware_scenario(&paths(), "step_limit_below", &pd, [200.0, 6.0], false).unwrap();
        assert!(on_ideal.plant.spec().is_ideal());
        assert_eq!(
            of::<PdSettings>(&on_ideal, "pd"),
            of::<PdSettings>(&hw, "pd")
        );
        // On the ideal plant the MPC keeps the fallback gains but models no round trip.
        let on_ideal_mpc: MpcSettings = of(&on_ideal, "mpc");
        assert_eq!(on_ideal_mpc.fallback_kp, pd.kp);
        assert_eq!(
            (on_ideal_mpc.delay_ticks, on_ideal_mpc.bandwidth_hz),
            (0, 0.0)
        );
        assert_eq!(
            mpc_round_trip(&crate::plant::spec::PlantSpec::default()),
            (0, 0.0)
        );
    }

    #[test]
    fn the_largest_admissible_gains_come_from_the_common_pass_only() {
        let t = |pass, kp: f64, kd: f64, admissible| TrialResult {
            pass,
            kp: [kp, kp],
            kd: [kd, kd],
            iae_rad_s: 0.01,
            saturated_fraction: 0.0,
            admissible,
        };
        let trials = [
            t("common", 300.0, 8.0, true),
            t("common", 750.0, 4.0, true),
            t("common", 1000.0, 12.0, false),
            t("pitch", 6000.0, 48.0, true),
        ];
        assert_eq!(largest_admissible(&trials), [750.0, 8.0]);
        assert!(largest_admissible(&trials[2..3])[0].is_nan());
        assert_eq!(best_saturated(&trials, [750.0; 2], [4.0; 2]), 0.0);
        assert!(best_saturated(&trials, [1000.0; 2], [12.0; 2]).is_nan());
    }
}

/// The hardware part of `reproduce` ([`Study`]): its result, its section of the summary.
#[derive(Debug, Default)]
pub struct Part(pub Option<HardwareSummary>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "hardware"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let hw = run(ctx.paths, &ctx.network, ctx.log)?;
        ctx.shared.hardware_scenarios = Some(hw.scenarios.clone());
        ctx.shared.hardware_gains_on_ideal_plant = Some(hw.gains_on_ideal_plant.clone());
        ctx.shared.hardware_gains = Some((
            hw.pd_tuning.best.clone(),
            [hw.mppi_tuning.kp, hw.mppi_tuning.kd],
        ));
        self.0 = Some(hw);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, ctx: &Context<'_>) -> Option<String> {
        let hw = self.0.as_ref()?;
        Some(markdown(
            hw,
            &paper::scenarios_of(&ctx.shared.scenarios),
            &ctx.shared.claims,
        ))
    }

    fn wall_times(&self) -> Vec<WallTime> {
        self.0
            .iter()
            .flat_map(|hw| {
                [
                    WallTime {
                        part: "`hardware/` (searches and scenarios)".into(),
                        runs: None,
                        seconds: hw.seconds,
                        threads: None,
                    },
                    WallTime {
                        part: format!(
                            "of it, the figures' spread bands ({} more seeds)",
                            SPREAD_SEEDS - 1
                        ),
                        runs: None,
                        seconds: hw.spread_seconds,
                        threads: None,
                    },
                ]
            })
            .collect()
    }
}
