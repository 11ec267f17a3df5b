//! The timeouts claim measured for real: MPPI in the paper's five scenarios once more, paced on
//! the wall clock at 1 kHz with its 0.85 ms deadline enforced, as on the robot.
//!
//! Every other run of the reproduction goes as fast as the machine allows with no deadline,
//! so its outputs do not depend on the machine's load; there a timeout cannot happen, and a
//! "no timeouts" count would say nothing. Here each scenario is shortened as the sweeps do
//! ([`crate::study::sweep::shorten`]: 0.5 s before the event, the rest after it; 2.5 s of
//! paced time each) and run with [`Pacing::RealTime`]: each tick waits for its 1 ms slot, and
//! a tick whose rollouts pass the deadline stops them and acts on those done. What comes out
//! is measured (ticks over the 1 ms budget, timeouts, the slowest tick) and lives in
//! `timing.md` only; the traces are not kept (they depend on the load).

use std::fmt::Write as _;
use std::time::Instant;

use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::scenario::Scenario;
use crate::study::paper;
use crate::study::study::{Context, Study, WallTime};

/// The controller the claim is about.
const CONTROLLER: &str = "mppi";

/// One paced run.
#[derive(Debug, Clone)]
pub struct PacedRun {
    /// The scenario.
    pub scenario: String,
    /// Ticks.
    pub ticks: usize,
    /// Ticks whose compute passed 1 ms.
    pub over_1ms: usize,
    /// Ticks that hit the deadline.
    pub timeouts: usize,
    /// Mean and largest compute per tick, ms.
    pub mean_ms: f64,
    /// Largest compute per tick, ms.
    pub max_ms: f64,
}

/// The part of `reproduce` ([`Study`]): measured only, no member of `summary.json`.
#[derive(Debug, Default)]
pub struct Part {
    runs: Vec<PacedRun>,
    seconds: f64,
}

impl Study for Part {
    fn name(&self) -> &'static str {
        "realtime"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let start = Instant::now();
        let mut plant = crate::plant::Plant::load(&ctx.paths.model)?;
        for name in paper::SCENARIOS {
            let file = ctx.paths.scenarios.join(format!("{name}.toml"));
            let (mut scenario, reference) = Scenario::load(&file)?;
            scenario
                .weights
                .get_or_insert_with(|| ctx.paths.weights.clone());
            scenario.controllers.retain(|c| c.name == CONTROLLER);
            anyhow::ensure!(
                !scenario.controllers.is_empty(),
                "{}: no controller '{CONTROLLER}'",
                file.display()
            );
            let reference = crate::study::sweep::shorten(&mut scenario, &reference)?;
            let run =
                experiment::run_scenario(&mut plant, scenario, reference, &file, Pacing::RealTime)?;
            anyhow::ensure!(run.deadline_enforced, "a paced run enforces the deadline");
            let m = &run.metrics[0];
            self.runs.push(PacedRun {
                scenario: name.to_string(),
                ticks: m.health.ticks,
                over_1ms: m.ticks_over_1ms,
                timeouts: m.timeouts,
                mean_ms: m.compute_ms_mean,
                max_ms: m.compute_ms_max,
            });
        }
        self.seconds = start.elapsed().as_secs_f64();
        let timeouts: usize = self.runs.iter().map(|r| r.timeouts).sum();
        ctx.log(&format!(
            "paced real-time runs: MPPI in {} scenarios, {timeouts} timeouts ({:.1} s)",
            self.runs.len(),
            self.seconds
        ));
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        // Measured: never in `summary.json`.
        Ok(None)
    }

    fn timing_markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        (!self.runs.is_empty()).then(|| markdown(&self.runs))
    }

    fn wall_times(&self) -> Vec<WallTime> {
        vec![WallTime {
            part: "paced real-time runs (MPPI, deadline enforced)".into(),
            runs: Some(self.runs.len()),
            seconds: self.seconds,
            threads: None,
        }]
    }
}

/// `timing.md`'s section: one row per scenario and the verdict on the paper's claim.
pub fn markdown(runs: &[PacedRun]) -> String {
    let timeouts: usize = runs.iter().map(|r| r.timeouts).sum();
    let ticks: usize = runs.iter().map(|r| r.ticks).sum();
    let mut s = String::from(
        "\n## The deadline enforced: MPPI paced at 1 kHz\n\nThe paper's five scenarios once \
         more, MPPI alone, paced on the wall clock at 1 kHz with its 0.85 ms deadline enforced \
         (shortened: 0.5 s before the event; `src/study/realtime.rs`). The other runs of the \
         reproduction go as fast as they can with no deadline, where a timeout cannot happen; \
         this is the measurement the claim needs, on this machine under its load now.\n\n\
         | scenario | ticks | mean [ms] | max [ms] | ticks > 1 ms | timeouts |\n|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {:.4} | {} | {} |",
            r.scenario, r.ticks, r.mean_ms, r.max_ms, r.over_1ms, r.timeouts
        );
    }
    let _ = writeln!(
        s,
        "\nMPPI timeouts in the paper scenarios, deadline enforced (paper: none): **{timeouts}** \
         of {ticks} ticks: {}.",
        if timeouts == 0 {
            "the claim holds on this machine"
        } else {
            "the claim does not hold on this machine under this load"
        }
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(timeouts: usize) -> PacedRun {
        PacedRun {
            scenario: "step".into(),
            ticks: 2500,
            over_1ms: timeouts,
            timeouts,
            mean_ms: 0.02,
            max_ms: 0.9,
        }
    }

    #[test]
    fn the_verdict_follows_the_count_of_timeouts() {
        let ok = markdown(&[run(0), run(0)]);
        assert!(ok.contains("**0** of 5000 ticks: the claim holds"), "{ok}");
        let bad = markdown(&[run(0), run(3)]);
        assert!(
            bad.contains("**3** of 5000 ticks: the claim does not hold"),
            "{bad}"
        );
    }
}
