//! `results/timing.md`: the reproduction's measured numbers, apart from `summary.md`, whose
//! every number the seeds fix ([`crate::report::measured`]). Compute time per tick (Fig. 8,
//! every controller), the speed and wall-time targets, and the wall time of each study,
//! with the machine they were measured on.

use crate::sim::metrics::RunMetrics;
use crate::study::claims::ScenarioMetrics;
use crate::study::paper;
use crate::study::study::{Context, Study, Timings, WallTime};
use crate::study::summary::table;

/// How much faster than the paper's tick ours must be, and the whole reproduction's wall
/// time, s (the reproduction issue's bounds; [`paper::VIOLATION_BOUND_RAD`] is the third).
const SPEEDUP_BOUND: f64 = 10.0;
const REPRODUCE_BOUND_S: f64 = 60.0;
/// The whole reproduction's wall time with the hardware part, s (the hardware issue's bound).
const REPRODUCE_WITH_HARDWARE_BOUND_S: f64 = 120.0;

fn ms(v: f64) -> String {
    format!("{v:.4}")
}

/// The measured targets (tick speed, the reproduction's wall time), for `timing.md`.
pub fn measured_targets_markdown(scenarios: &ScenarioMetrics, timings: &Timings) -> String {
    let yes_no = |ok: bool| if ok { "yes" } else { "**no**" };
    let mut rows: Vec<(String, String, String, &str)> = Vec::new();
    let paper_runs: Vec<&RunMetrics> = paper::SCENARIOS
        .iter()
        .filter_map(|name| scenarios.get(*name).and_then(|per| per.get("mppi")))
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
    // The wall-time targets are the committed set's: without its ideal part (another
    // robot's shortened set) there is nothing to hold to them.
    let Some(ideal_seconds) = timings.ideal_seconds else {
        return table("Measured targets", rows);
    };
    rows.push((
        "`make reproduce` after the build, all but `results/hardware/`".into(),
        format!("under {REPRODUCE_BOUND_S} s"),
        format!("{ideal_seconds:.1} s"),
        yes_no(ideal_seconds < REPRODUCE_BOUND_S),
    ));
    rows.push((
        "the whole `make reproduce` after the build, `results/hardware/` included".into(),
        format!("under {REPRODUCE_WITH_HARDWARE_BOUND_S} s"),
        format!("{:.1} s", timings.seconds),
        yes_no(timings.seconds < REPRODUCE_WITH_HARDWARE_BOUND_S),
    ));
    table("Measured targets", rows)
}

/// Fig. 8's table: MPPI's compute time per tick in every scenario, for `timing.md`.
pub fn fig8_markdown(scenarios: &ScenarioMetrics) -> String {
    let mut s = String::new();
    s.push_str("\n## Fig. 8: compute time per MPPI tick\n\n");
    s.push_str("| scenario | mean [ms] | median [ms] | p99 [ms] | max [ms] | ticks > 1 ms | timeouts |\n|---|---|---|---|---|---|---|\n");
    s.push_str(&format!(
        "| paper (PC, N = 200, T = 3) | {} | | | > 1 occasionally | some | 0.85 ms timeout used |\n",
        paper::TICK_MEAN_MS
    ));
    for (name, per) in scenarios {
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

/// The machine, in a line: CPU model (Linux) and the CPUs this process may use.
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "CPU model unknown".into());
    let cpus = std::thread::available_parallelism().map_or(1, usize::from);
    format!("{model}, {cpus} CPUs available to the process")
}

/// The document: the header and the measured targets, each study's sections, the wall-time
/// table (each study's rows, then the ideal part and the whole), each study's notes.
pub fn timing_markdown(studies: &[Box<dyn Study>], ctx: &Context<'_>) -> String {
    let timings = &ctx.shared.timings;
    let mut s = format!(
        "# Measured on this machine\n\n\
         Written by `ankle-mppi reproduce` beside `summary.md`: the numbers here are wall-clock \
         measurements, and they change with the machine and its load. Everything in \
         `summary.md` is fixed by the seeds. Machine: {}.\n",
        machine()
    );
    s.push_str(&measured_targets_markdown(&ctx.shared.scenarios, timings));
    for study in studies {
        s.extend(study.timing_markdown(ctx));
    }
    s.push_str(
        "\n## Wall time of each part\n\n| part | runs | wall time [s] | threads |\n|---|---|---|---|\n",
    );
    let whole = [
        timings.ideal_seconds.map(|t| ("all but `hardware/`", t)),
        Some(("the whole reproduction", timings.seconds)),
    ]
    .into_iter()
    .flatten()
    .map(|(part, seconds)| WallTime {
        part: part.into(),
        runs: None,
        seconds,
        threads: None,
    });
    let or_dash = |v: Option<usize>| v.map_or_else(|| "-".to_string(), |v| v.to_string());
    for w in studies.iter().flat_map(|st| st.wall_times()).chain(whole) {
        s.push_str(&format!(
            "| {} | {} | {:.1} | {} |\n",
            w.part,
            or_dash(w.runs),
            w.seconds,
            or_dash(w.threads)
        ));
    }
    for study in studies {
        s.extend(study.timing_notes());
    }
    s
}

/// A mean tick, ms, or "-".
pub(crate) fn tick(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.4}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::summary::test_support::{row, scenarios};

    #[test]
    fn the_measured_targets_say_which_bound_is_missed() {
        let t = Timings {
            ideal_seconds: Some(20.0),
            seconds: 70.0,
        };
        let measured = measured_targets_markdown(&scenarios(0.00001, 0.001, 0.02), &t);
        assert_eq!(measured.matches("| yes |").count(), 3, "{measured}");
        // 0.1 ms is only 6x faster than the paper's 0.617 ms.
        let slow = measured_targets_markdown(&scenarios(0.001, 0.006, 0.1), &t);
        assert!(row(&slow, "MPPI mean tick").ends_with("| **no** |"));
    }

    #[test]
    fn the_wall_time_targets_are_the_ideal_part_and_the_whole() {
        let m = scenarios(0.00001, 0.001, 0.02);
        let mut s = Timings {
            ideal_seconds: Some(65.0),
            seconds: 100.0,
        };
        let t = measured_targets_markdown(&m, &s);
        assert!(row(&t, "`make reproduce` after the build, all but").ends_with("| **no** |"));
        assert!(row(&t, "the whole `make reproduce`").ends_with("| yes |"));
        s.ideal_seconds = Some(50.0);
        s.seconds = 130.0;
        let t = measured_targets_markdown(&m, &s);
        assert!(row(&t, "`make reproduce` after the build, all but").ends_with("| yes |"));
        assert!(row(&t, "the whole `make reproduce`").ends_with("| **no** |"));
        // Another robot's shortened set has no ideal part to time apart.
        s.ideal_seconds = None;
        let t = measured_targets_markdown(&m, &s);
        assert!(!t.contains("make reproduce"), "{t}");
        assert!(t.contains("MPPI mean tick"), "{t}");
    }
}
