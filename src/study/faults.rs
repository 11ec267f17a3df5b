//! `reproduce`'s fault part: every `scenarios/faults/*.toml` ([`crate::plant::faults`]) run
//! into `<results>/faults/<scenario>/` with the same files and figures as any scenario, and
//! the table of what each fault did to each controller ([`crate::sim::fault_metrics`]) for
//! the summary; and, given the hardware part's searched gains, every one again under the
//! hardware profile with the hardware part's set-up ([`hardware_scenario_file`]) into
//! `<results>/hardware/faults/<scenario>/`.
//!
//! A controller *stayed inside* the limits when its largest violation from the fault's start
//! on is under the claims' bound ([`VIOLATION_BOUND_RAD`]); one that was beyond the limit
//! before the fault (the PD, which knows no limits) is marked so.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::control::pd::PdSettings;
use crate::sim::experiment::ScenarioRun;
use crate::sim::fault_metrics::FaultMetrics;
use crate::sim::scenario::Scenario;
use crate::study::hardware::{self, hardware_scenario_file};
use crate::study::paper::VIOLATION_BOUND_RAD;
use crate::study::paths::{Paths, run_committed_scenario};
use crate::study::study::{Context, Study, entry_of};

/// The scenarios' folder under the scenarios root, and the results' under the results root.
pub const DIR: &str = "faults";

/// The profile names of [`FaultRecord::profile`].
pub const IDEAL: &str = "ideal";

/// One controller under one fault.
#[derive(Debug, Clone, Serialize)]
pub struct FaultRecord {
    /// The plant's profile: `ideal`, or `hardware` ([`hardware::PROFILE`]).
    pub profile: String,
    /// The scenario.
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
    /// What the fault did.
    #[serde(flatten)]
    pub metrics: FaultMetrics,
    /// Whether the largest violation from the fault's start on is under the bound.
    pub stayed_inside: bool,
    /// Whether it was beyond the bound before the fault already.
    pub beyond_before: bool,
}

/// The fault part's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct FaultStudy {
    /// The scenario files run, in name order.
    pub files: Vec<PathBuf>,
    /// Per scenario and controller, on the ideal plant.
    pub records: Vec<FaultRecord>,
    /// Per scenario and controller under the hardware profile with the hardware part's
    /// searched gains; `None` when the hardware part did not run (no gains).
    pub hardware_records: Option<Vec<FaultRecord>>,
}

/// The records of one run's fault-bearing traces.
fn records_of(run: &ScenarioRun, profile: &str) -> Vec<FaultRecord> {
    run.traces
        .iter()
        .zip(&run.metrics)
        .filter_map(|(t, m)| {
            let f = m.faults.as_ref()?;
            Some(FaultRecord {
                profile: profile.to_string(),
                scenario: run.scenario.name.clone(),
                controller: t.controller.clone(),
                stayed_inside: f.violation_after_rad < VIOLATION_BOUND_RAD,
                beyond_before: f.violation_before_rad >= VIOLATION_BOUND_RAD,
                metrics: f.clone(),
            })
        })
        .collect()
}

/// Runs fault scenario `file` under the hardware profile with the hardware part's set-up
/// ([`hardware_scenario_file`]: the searched PD gains for the PD family and the MPC's
/// fallback, MPPI's actuator gains, the MPC's model given the profile's round trip) into
/// `<root>/<scenario>/`.
///
/// # Errors
/// A bad scenario file, a failed run or write.
pub fn run_on_hardware(
    plant: &mut crate::plant::Plant,
    paths: &Paths,
    file: &Path,
    gains: &(PdSettings, [f64; 2]),
    root: &Path,
) -> anyhow::Result<ScenarioRun> {
    let (scenario, reference) = hardware_scenario_file(paths, file, &gains.0, gains.1, true)?;
    let (run, _, _) = run_committed_scenario(plant, scenario, reference, file, paths, root, 1)?;
    Ok(run)
}

/// Runs every fault scenario (none: `None`) on the ideal plant and, with `hardware_gains`
/// (the hardware part's searched PD settings and MPPI kp, kd), under the hardware profile,
/// logging one line each.
///
/// # Errors
/// A bad scenario file, a failed run or write.
pub fn run(
    paths: &Paths,
    hardware_gains: Option<&(PdSettings, [f64; 2])>,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Option<FaultStudy>> {
    let dir = paths.scenarios.join(DIR);
    if !dir.is_dir() {
        return Ok(None);
    }
    let files = crate::study::paths::toml_files(&dir)?;
    let mut plant = crate::plant::Plant::load(&paths.model)?;
    let root = paths.results.join(DIR);
    let mut records = Vec::new();
    for file in &files {
        let (scenario, reference) = Scenario::load(file)?;
        if scenario.faults.is_empty() {
            anyhow::bail!(
                "{}: a scenario in {} has no [[faults]] table",
                file.display(),
                dir.display()
            );
        }
        // No bands: a fault's figure is about one event on a settled foot.
        let (run, _, _) =
            run_committed_scenario(&mut plant, scenario, reference, file, paths, &root, 1)?;
        records.extend(records_of(&run, IDEAL));
        log(&format!(
            "{} -> {}/{}/",
            run.scenario.name,
            root.display(),
            run.scenario.name
        ));
    }
    let hardware_records = match hardware_gains {
        None => {
            log("faults: no hardware gains (the hardware part did not run): ideal plant only");
            None
        }
        Some(gains) => {
            let root = paths.results.join(hardware::DIR).join(DIR);
            let mut out = Vec::new();
            for file in &files {
                let run = run_on_hardware(&mut plant, paths, file, gains, &root)?;
                out.extend(records_of(&run, hardware::PROFILE));
                log(&format!(
                    "{} (hardware profile) -> {}/{}/",
                    run.scenario.name,
                    root.display(),
                    run.scenario.name
                ));
            }
            Some(out)
        }
    };
    Ok(Some(FaultStudy {
        files,
        records,
        hardware_records,
    }))
}

/// The summary's section.
pub fn markdown(study: &FaultStudy) -> String {
    let mut s = String::from("\n## Faults\n\n");
    s.push_str(&format!(
        "Each scenario of `scenarios/faults/` (results in `results/faults/`) is the limit-below \
         step, shortened: the step at 0.5 s towards 0.2 rad with the limits at 0.15 rad, and one \
         fault 1 s later on a settled foot (`src/plant/faults.rs` lists the faults, \
         `src/control/guard.rs` each controller's fallback: a lost reading turns its motor's \
         torque off and the controller runs on the last good one). Columns: the largest limit \
         violation in the 100 ms before the fault (the foot settled) and from its start on; inside: that violation under {:.0} \
         mrad (\"was beyond\": the controller was beyond the limit before the fault); deviation: \
         the largest distance from the pose held in the 100 ms before the fault; recovery: from \
         the fault's end until back within the settling band of that pose for good; fallback: \
         ticks whose command was a fallback.\n\n",
        VIOLATION_BOUND_RAD * 1e3
    ));
    if study.hardware_records.is_some() {
        s.push_str(
            "Profile: `ideal`, the ideal plant with each scenario's own settings; `hardware`, \
             the same scenario under the hardware profile with the hardware part's set-up \
             (its searched PD gains for the PD family and the MPC's fallback, its searched \
             MPPI actuator gains, the MPC's model given the profile's round trip; results in \
             `results/hardware/faults/`).\n\n",
        );
    } else {
        s.push_str(
            "Profile: the ideal plant only. The hardware part did not run (no searched \
             hardware gains), so the faults were not run under the hardware profile \
             (`results/hardware/faults/` is not written).\n\n",
        );
    }
    s.push_str(
        "| profile | fault | controller | violation before [mrad] | violation after [mrad] | \
         inside | deviation [mrad] | recovery [ms] | fallback [ticks] |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let all: Vec<&FaultRecord> = study
        .records
        .iter()
        .chain(study.hardware_records.iter().flatten())
        .collect();
    for r in &all {
        let m = &r.metrics;
        let inside = match (r.stayed_inside, r.beyond_before) {
            (_, true) => "was beyond",
            (true, false) => "yes",
            (false, false) => "**no**",
        };
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {inside} | {:.2} | {} | {} |\n",
            r.profile,
            m.faults.join("; "),
            r.controller,
            m.violation_before_rad * 1e3,
            m.violation_after_rad * 1e3,
            m.max_deviation_rad * 1e3,
            m.recovery_s
                .map_or_else(|| "never".to_string(), |v| format!("{:.0}", v * 1e3)),
            m.fallback_ticks
        ));
    }
    s.push('\n');
    // Per profile and fault: who the fault moved most and least, read off the rows.
    let mut groups: Vec<(&str, &str)> = all
        .iter()
        .map(|r| (r.profile.as_str(), r.scenario.as_str()))
        .collect();
    groups.dedup();
    for (profile, sc) in groups {
        let rows: Vec<&FaultRecord> = all
            .iter()
            .copied()
            .filter(|r| r.profile == profile && r.scenario == sc)
            .collect();
        let by = |a: &&&FaultRecord, b: &&&FaultRecord| {
            a.metrics
                .max_deviation_rad
                .total_cmp(&b.metrics.max_deviation_rad)
        };
        let (Some(most), Some(least)) = (rows.iter().max_by(by), rows.iter().min_by(by)) else {
            continue;
        };
        let pushed: Vec<&str> = rows
            .iter()
            .filter(|r| !r.stayed_inside && !r.beyond_before)
            .map(|r| r.controller.as_str())
            .collect();
        s.push_str(&format!(
            "- `{sc}` ({profile}): moved {} most ({:.1} mrad) and {} least ({:.2} mrad); {}.\n",
            most.controller,
            most.metrics.max_deviation_rad * 1e3,
            least.controller,
            least.metrics.max_deviation_rad * 1e3,
            if pushed.is_empty() {
                "no controller was pushed past the limit".to_string()
            } else {
                format!("pushed past the limit: {}", pushed.join(", "))
            }
        ));
    }
    s
}

/// The fault part of `reproduce` ([`Study`]).
#[derive(Debug, Default)]
pub struct Part(pub Option<FaultStudy>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "faults"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let gains = ctx.shared.hardware_gains.clone();
        self.0 = run(ctx.paths, gains.as_ref(), ctx.log)?;
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(markdown)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(profile: &str, controller: &str, after: f64, deviation: f64) -> FaultRecord {
        FaultRecord {
            profile: profile.into(),
            scenario: "torque_loss".into(),
            controller: controller.into(),
            metrics: FaultMetrics {
                faults: vec!["left torque lost".into()],
                violation_before_rad: 0.0,
                violation_after_rad: after,
                max_deviation_rad: deviation,
                band_rad: 0.002,
                recovery_s: Some(0.12),
                fallback_ticks: 0,
            },
            stayed_inside: after < VIOLATION_BOUND_RAD,
            beyond_before: false,
        }
    }

    #[test]
    fn the_markdown_has_a_row_and_a_verdict_per_profile() {
        let study = FaultStudy {
            files: vec![],
            records: vec![record(IDEAL, "mppi", 0.0, 0.004)],
            hardware_records: Some(vec![record(hardware::PROFILE, "mppi", 0.05, 0.06)]),
        };
        let md = markdown(&study);
        assert!(md.contains("| profile | fault | controller |"), "{md}");
        assert!(
            md.contains("|---|---|---|---|---|---|---|---|---|\n"),
            "{md}"
        );
        // The ideal row stayed inside, the hardware one was pushed past the limit.
        assert!(
            md.contains("| ideal | left torque lost | mppi | 0.00 | 0.00 | yes | 4.00 | 120 | 0 |"),
            "{md}"
        );
        assert!(
            md.contains(
                "| hardware | left torque lost | mppi | 0.00 | 50.00 | **no** | 60.00 | 120 | 0 |"
            ),
            "{md}"
        );
        assert!(
            md.contains("- `torque_loss` (ideal): moved mppi most (4.0 mrad)"),
            "{md}"
        );
        assert!(
            md.contains("no controller was pushed past the limit"),
            "{md}"
        );
        assert!(
            md.contains("- `torque_loss` (hardware): moved mppi most (60.0 mrad)"),
            "{md}"
        );
        assert!(md.contains("pushed past the limit: mppi"), "{md}");
        assert!(md.contains("`results/hardware/faults/`"), "{md}");
        assert!(!md.contains("ideal plant only"), "{md}");
    }

    #[test]
    fn without_hardware_gains_the_markdown_says_ideal_only() {
        let study = FaultStudy {
            files: vec![],
            records: vec![record(IDEAL, "pd", 0.0, 0.004)],
            hardware_records: None,
        };
        let md = markdown(&study);
        assert!(md.contains("ideal plant only"), "{md}");
        assert!(md.contains("| ideal | left torque lost | pd |"), "{md}");
        assert!(!md.contains("| hardware |"), "{md}");
    }

    #[test]
    fn the_entry_keeps_the_ideal_records_and_adds_the_hardware_ones() {
        let study = FaultStudy {
            files: vec![],
            records: vec![record(IDEAL, "pd", 0.0, 0.004)],
            hardware_records: Some(vec![record(hardware::PROFILE, "pd", 0.0, 0.004)]),
        };
        let v = serde_json::to_value(&study).unwrap();
        assert_eq!(v["records"][0]["profile"], "ideal");
        assert_eq!(v["hardware_records"][0]["profile"], "hardware");
        assert_eq!(v["hardware_records"][0]["controller"], "pd");
    }
}
