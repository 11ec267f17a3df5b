//! `results/timing.md`: the reproduction's measured numbers, apart from `summary.md`, whose
//! every number the seeds fix ([`crate::report::measured`]). Compute time per tick (Fig. 8,
//! every controller), the speed and wall-time targets, and the wall time of each study,
//! with the machine they were measured on.

use crate::study::comparison;
use crate::study::reproduce::{Summary, fig8_markdown, measured_targets_markdown};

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

/// The document.
pub fn timing_markdown(summary: &Summary) -> String {
    let mut s = format!(
        "# Measured on this machine\n\n\
         Written by `ankle-mppi reproduce` beside `summary.md`: the numbers here are wall-clock \
         measurements, and they change with the machine and its load. Everything in \
         `summary.md` is fixed by the seeds. Machine: {}.\n",
        machine()
    );
    s.push_str(&measured_targets_markdown(summary));
    s.push_str(&fig8_markdown(summary));
    if !summary.comparison.is_empty() {
        s.push_str(&comparison::timing_markdown(&summary.comparison));
    }
    s.push_str(
        "\n## Wall time of each part\n\n| part | runs | wall time [s] | threads |\n|---|---|---|---|\n",
    );
    let mut part = |what: String, runs: Option<usize>, seconds: f64, threads: Option<usize>| {
        let or_dash = |v: Option<usize>| v.map_or_else(|| "-".to_string(), |v| v.to_string());
        s.push_str(&format!(
            "| {what} | {} | {seconds:.1} | {} |\n",
            or_dash(runs),
            or_dash(threads)
        ));
    };
    if let Some(a) = &summary.sweep {
        part(
            format!("sweep `{}`", a.file.display()),
            Some(a.grid_points),
            a.seconds,
            Some(a.threads),
        );
    }
    if let Some(st) = &summary.sampling {
        part(
            format!("sweep `{}`", st.file.display()),
            Some(st.grid_points),
            st.seconds,
            Some(st.threads),
        );
    }
    if let Some(hw) = &summary.hardware {
        part(
            "`hardware/` (searches and scenarios)".into(),
            None,
            hw.seconds,
            None,
        );
    }
    if let Some(v) = &summary.variants {
        part(
            format!("sweep `{}`", v.file.display()),
            Some(v.grid_points),
            v.seconds,
            None,
        );
    }
    if let Some(l) = &summary.literal {
        part(
            format!("sweep `{}`", l.file.display()),
            Some(l.grid_points),
            l.seconds,
            None,
        );
    }
    for st in &summary.robustness {
        part(
            format!("sweep `{}`", st.file.display()),
            Some(st.grid_points),
            st.seconds,
            None,
        );
    }
    part(
        "all but `hardware/`".into(),
        None,
        summary.ideal_seconds,
        None,
    );
    part("the whole reproduction".into(), None, summary.seconds, None);
    if let Some(a) = &summary.sweep {
        s.push_str(&format!(
            "\nMean tick in the default sweep (`{}`, measured with {} simulations at once): least \
             vibration {} ms",
            a.file.display(),
            a.threads,
            tick(a.best.compute_ms_mean)
        ));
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
    }
    if let Some(st) = &summary.sampling {
        s.push_str(&format!(
            "\nMean tick in the sampling study (`{}`, {} at once):\n\n| sampling | N | tick mean [ms] |\n|---|---|---|\n",
            st.file.display(),
            st.threads
        ));
        for r in &st.rows {
            s.push_str(&format!(
                "| {} | {} | {:.4} |\n",
                r.sampling, r.rollouts, r.compute_ms_mean
            ));
        }
    }
    s
}

fn tick(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.4}"))
}
