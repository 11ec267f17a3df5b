//! The robustness and model-mismatch studies of `reproduce`: two sweeps over the scenarios'
//! own settings, and what they answer.
//!
//! - `scenarios/sweeps/robustness.toml` -> `results/sweep/robustness/`: command delay x
//!   encoder resolution on `step_limit_below` and `step`, MPPI and PD with the gains tuned on
//!   the ideal plant. The answer: where each controller fails a bound (limit violation over
//!   5 mrad, or no settling within 1 s), [`crate::study::sweep::boundaries`].
//! - `scenarios/sweeps/mismatch.toml` -> `results/sweep/mismatch/`: rod length error x
//!   payload, the committed network against the exact map of the nominal model, zero-
//!   calibrated encoders. The answer: how the limit violation and the steady-state error grow
//!   with the model error, per controller and mapping.

use serde::Serialize;

use crate::study::paths::{Paths, SweepRecord, run_committed_sweep};
use crate::study::study::{self, Context, WallTime, entry_of};
use crate::study::sweep::{self, Failure};

/// The sweep files, relative to the scenarios folder.
pub const ROBUSTNESS_SWEEP: &str = "sweeps/robustness.toml";
/// See [`ROBUSTNESS_SWEEP`].
pub const MISMATCH_SWEEP: &str = "sweeps/mismatch.toml";

/// One controller's record over a study's grid.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerRecord {
    /// Base scenario.
    pub scenario: String,
    /// Controller (with the value of any further axis, e.g. "PD, mapping = exact").
    pub controller: String,
    /// Grid points where it fails a bound.
    pub failing: usize,
    /// Grid points.
    pub points: usize,
    /// The failing points: the scenario axes' cells and why ("violation 12.3 mrad", "no
    /// settling").
    pub failures: Vec<(Vec<String>, String)>,
}

/// One study's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// The sweep's run.
    #[serde(flatten)]
    pub sweep: SweepRecord,
    /// Its name (results folder).
    pub name: String,
    /// What it varies.
    pub description: String,
    /// Per scenario and controller.
    pub records: Vec<ControllerRecord>,
    /// The markdown for the summary: the boundary tables (and, for the mismatch study, the
    /// violation and steady-state error tables).
    #[serde(skip)]
    pub markdown: String,
}

fn run_one(paths: &Paths, file: &str, tables: &[(&str, &str)]) -> anyhow::Result<Option<Study>> {
    let Some(run) = run_committed_sweep(paths, file)? else {
        return Ok(None);
    };
    let (sw, outcome) = (&run.sweep, &run.outcome);
    let bounds = sweep::boundaries(sw, &outcome.summary);
    let mut markdown = sweep::boundaries_markdown(sw, &bounds);
    for (metric, scenario) in tables {
        markdown.push_str(&sweep::metric_markdown(
            sw,
            &outcome.summary,
            metric,
            scenario,
        ));
    }
    let records = bounds
        .iter()
        .map(|b| ControllerRecord {
            scenario: b.scenario.clone(),
            controller: b.controller.clone(),
            failing: b.failing(),
            points: b.points.len(),
            failures: b
                .points
                .iter()
                .filter_map(|(cells, f)| {
                    let why = match f.as_ref()? {
                        Failure::Violation(v) => format!("violation {:.1} mrad", v * 1e3),
                        Failure::NoSettling => "no settling".to_string(),
                        Failure::Diverged(n) => format!("diverged ({n} runs)"),
                        Failure::Degraded(n) => format!("degraded ({n} runs)"),
                    };
                    Some((cells.clone(), why))
                })
                .collect(),
        })
        .collect();
    Ok(Some(Study {
        sweep: run.record.clone(),
        name: sw.name.clone(),
        description: sw.description.clone(),
        records,
        markdown,
    }))
}

/// Runs both studies (a missing sweep file is skipped).
///
/// # Errors
/// A bad sweep file, a failed run or write.
pub fn run(paths: &Paths) -> anyhow::Result<Vec<Study>> {
    let mut out = Vec::new();
    out.extend(run_one(paths, ROBUSTNESS_SWEEP, &[])?);
    out.extend(run_one(
        paths,
        MISMATCH_SWEEP,
        &[
            ("max_violation_rad", "step_limit_below"),
            ("steady_state_error_rad", "step"),
        ],
    )?);
    Ok(out)
}

/// The summary's section: per study what it varies, then its tables.
pub fn markdown(studies: &[Study]) -> String {
    let mut s = String::new();
    if studies.is_empty() {
        return s;
    }
    s.push_str("\n## Robustness and model mismatch (sweeps over the plant)\n\n");
    s.push_str(&format!(
        "A controller fails a bound at a grid point when its limit violation exceeds {} mrad \
         on any seed or it does not settle to its final value within {} s of the event on some \
         seed (`src/study/sweep/plant_axes.rs`). Both controllers keep the gains tuned on the \
         ideal plant. Figures: `results/sweep/<name>/robustness_<metric>.png`.\n",
        sweep::FAIL_VIOLATION_RAD * 1e3,
        sweep::FAIL_SETTLING_S
    ));
    for st in studies {
        s.push_str(&format!(
            "\n### {} ({}; {} runs)\n",
            st.name, st.description, st.sweep.grid_points
        ));
        s.push_str(&st.markdown);
    }
    s
}

/// The robustness and mismatch sweeps' part of `reproduce` ([`study::Study`]).
#[derive(Debug, Default)]
pub struct Part(pub Vec<Study>);

impl study::Study for Part {
    fn name(&self) -> &'static str {
        "robustness"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        self.0 = run(ctx.paths)?;
        for st in &self.0 {
            let failing: Vec<String> = st
                .records
                .iter()
                .map(|r| format!("{} {} {}/{}", r.scenario, r.controller, r.failing, r.points))
                .collect();
            let line = format!(
                "sweep {} -> {}/sweep/{}/ ({} runs in {:.1} s): failing points {}",
                st.sweep.file.display(),
                ctx.paths.results.display(),
                st.name,
                st.sweep.grid_points,
                st.sweep.seconds,
                failing.join(", ")
            );
            ctx.log(&line);
        }
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        Some(markdown(&self.0))
    }

    fn wall_times(&self) -> Vec<WallTime> {
        self.0
            .iter()
            .map(|st| WallTime {
                part: format!("sweep `{}`", st.sweep.file.display()),
                runs: Some(st.sweep.grid_points),
                seconds: st.sweep.seconds,
                threads: None,
            })
            .collect()
    }
}
