//! `reproduce`'s fault part: every `scenarios/faults/*.toml` ([`crate::plant::faults`]) run
//! into `<results>/faults/<scenario>/` with the same files and figures as any scenario, and
//! the table of what each fault did to each controller ([`crate::sim::fault_metrics`]) for
//! the summary.
//!
//! A controller *stayed inside* the limits when its largest violation from the fault's start
//! on is under the claims' bound ([`VIOLATION_BOUND_RAD`]); one that was beyond the limit
//! before the fault (the PD, which knows no limits) is marked so.

use std::path::PathBuf;

use serde::Serialize;

use crate::sim::fault_metrics::FaultMetrics;
use crate::sim::scenario::Scenario;
use crate::study::paper::VIOLATION_BOUND_RAD;
use crate::study::paths::{Paths, run_committed_scenario};
use crate::study::study::{Context, Study, entry_of};

/// The scenarios' folder under the scenarios root, and the results' under the results root.
pub const DIR: &str = "faults";

/// One controller under one fault.
#[derive(Debug, Clone, Serialize)]
pub struct FaultRecord {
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
    /// Per scenario and controller.
    pub records: Vec<FaultRecord>,
}

/// Runs every fault scenario (none: `None`), logging one line each.
///
/// # Errors
/// A bad scenario file, a failed run or write.
pub fn run(paths: &Paths, log: &mut dyn FnMut(&str)) -> anyhow::Result<Option<FaultStudy>> {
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
        let (run, _) =
            run_committed_scenario(&mut plant, scenario, reference, file, paths, &root, 1)?;
        for (t, m) in run.traces.iter().zip(&run.metrics) {
            let Some(f) = &m.faults else { continue };
            records.push(FaultRecord {
                scenario: run.scenario.name.clone(),
                controller: t.controller.clone(),
                stayed_inside: f.violation_after_rad < VIOLATION_BOUND_RAD,
                beyond_before: f.violation_before_rad >= VIOLATION_BOUND_RAD,
                metrics: f.clone(),
            });
        }
        log(&format!(
            "{} -> {}/{}/",
            run.scenario.name,
            root.display(),
            run.scenario.name
        ));
    }
    Ok(Some(FaultStudy { files, records }))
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
    s.push_str(
        "| fault | controller | violation before [mrad] | violation after [mrad] | inside | \
         deviation [mrad] | recovery [ms] | fallback [ticks] |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in &study.records {
        let m = &r.metrics;
        let inside = match (r.stayed_inside, r.beyond_before) {
            (_, true) => "was beyond",
            (true, false) => "yes",
            (false, false) => "**no**",
        };
        s.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {inside} | {:.2} | {} | {} |\n",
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
    // Per fault: who the fault moved most and least, read off the rows.
    let mut scenarios: Vec<&str> = study.records.iter().map(|r| r.scenario.as_str()).collect();
    scenarios.dedup();
    for sc in scenarios {
        let rows: Vec<&FaultRecord> = study.records.iter().filter(|r| r.scenario == sc).collect();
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
            "- `{sc}`: moved {} most ({:.1} mrad) and {} least ({:.2} mrad); {}.\n",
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
        self.0 = run(ctx.paths, ctx.log)?;
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(markdown)
    }
}
