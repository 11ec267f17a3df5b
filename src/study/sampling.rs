//! Mirrored pairs against independent draws, over N: the study behind MPPI's default
//! sampling ([`crate::control::mppi::Sampling`]), run by `make reproduce`.
//!
//! `scenarios/sweeps/sampling.toml` sweeps `sampling` x `rollouts` over seeds on the step of
//! Fig. 4 (the paper's steady-state figure, MPPI's roll RMSE after settling) and the limit
//! step of Fig. 5c-d (the largest violation). From its rows this module takes, per sampling
//! scheme and N, the mean, spread and worst case over the seeds, draws
//! `results/sweep/sampling/steady_state_vs_rollouts.png` and gives the summary its table.

use serde::Serialize;

use crate::report::plot::{Figure, LegendPosition, LineStyle, Marker, Panel, RefLine, Series};
use crate::settings::Value;
use crate::study::figures;
use crate::study::paper::MPPI_ROLL_STEADY_RAD as PAPER_ROLL_STEADY_RAD;
use crate::study::paper::VIOLATION_BOUND_RAD;
use crate::study::paths::{Paths, SweepRecord, run_committed_sweep};
use crate::study::study::{SweepPart, SweepStudy};
use crate::study::sweep::{Axis, Group};

/// The study's sweep file, relative to the scenarios folder.
pub const SAMPLING_SWEEP: &str = "sweeps/sampling.toml";
/// The scenario whose steady state is compared (the step of Fig. 4).
const STEP: &str = "step";
/// The scenario whose limit violation is compared (Fig. 5c-d).
const LIMIT: &str = "step_limit_below";
/// The sweep column of the roll error after settling.
const ROLL_STEADY: &str = "roll_steady_state_error_rad";

/// One sampling scheme at one N, over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct SamplingRow {
    /// "antithetic" or "independent".
    pub sampling: String,
    /// Rollouts N.
    pub rollouts: usize,
    /// Seeds run.
    pub seeds: usize,
    /// Roll steady-state error after the step (RMS over the last second): mean, sample
    /// standard deviation and largest over the seeds, rad.
    pub roll_steady_mean_rad: f64,
    /// See `roll_steady_mean_rad`.
    pub roll_steady_std_rad: f64,
    /// See `roll_steady_mean_rad`.
    pub roll_steady_max_rad: f64,
    /// The step's slowest settling time over the seeds, s; None if a seed never settles.
    pub settling_max_s: Option<f64>,
    /// Largest limit violation in the limit step: mean and largest over the seeds, rad.
    pub violation_mean_rad: f64,
    /// See `violation_mean_rad`.
    pub violation_max_rad: f64,
    /// Mean compute time per tick in the step, ms (measured with the sweep's threads
    /// running at once).
    pub compute_ms_mean: f64,
}

/// What the study found.
#[derive(Debug, Clone, Serialize)]
pub struct SamplingStudy {
    /// The sweep's run (its worker threads recorded).
    #[serde(flatten)]
    pub sweep: SweepRecord,
    /// Seconds of simulated time after each step (the shortened runs').
    pub after_event_s: f64,
    /// Per scheme, then by N.
    pub rows: Vec<SamplingRow>,
}

/// Runs the study's sweep into `<results>/sweep/<name>/` from scratch, then draws its figure
/// there. None when the scenarios folder has no study file.
///
/// # Errors
/// A bad sweep file, a failed run or write.
pub fn run(paths: &Paths) -> anyhow::Result<Option<SamplingStudy>> {
    let Some(mut run) = run_committed_sweep(paths, SAMPLING_SWEEP)? else {
        return Ok(None);
    };
    run.record.threads = Some(run.outcome.threads);
    let after_event_s = run
        .sweep
        .scenarios
        .iter()
        .find(|s| s.scenario.name == STEP)
        .map_or(0.0, |s| s.scenario.duration_s - s.reference.event_time());
    let mppi = |scenario: &'static str| run.groups(scenario, "mppi");
    let mut rows: Vec<SamplingRow> = mppi(STEP)
        .filter_map(|step| {
            // The same scheme and N (the scenarios' own lambda differ).
            let same =
                |g: &&Group| g.same_on(step, &[Axis::mppi("sampling"), Axis::mppi("rollouts")]);
            let limit = mppi(LIMIT).find(same)?;
            Some(SamplingRow {
                sampling: step.setting(Axis::mppi("sampling"))?.cell(),
                rollouts: match step.setting(Axis::mppi("rollouts"))? {
                    Value::Count(n) => *n as usize,
                    _ => return None,
                },
                seeds: step.seeds,
                roll_steady_mean_rad: step.mean_of(ROLL_STEADY)?,
                roll_steady_std_rad: step.std_of(ROLL_STEADY)?,
                roll_steady_max_rad: step.max_of(ROLL_STEADY)?,
                settling_max_s: step.max_of("settling_time_s"),
                violation_mean_rad: limit.mean_of("max_violation_rad")?,
                violation_max_rad: limit.max_of("max_violation_rad")?,
                compute_ms_mean: step.mean_of("compute_ms_mean")?,
            })
        })
        .collect();
    rows.sort_by(|a, b| (&a.sampling, a.rollouts).cmp(&(&b.sampling, b.rollouts)));
    let dir = run.outcome.csv.parent().unwrap_or(&paths.results);
    let study = SamplingStudy {
        sweep: run.record.clone(),
        after_event_s,
        rows,
    };
    figures::save(&figure(&study), &dir.join("steady_state_vs_rollouts.png"))?;
    Ok(Some(study))
}

/// The schemes of the study with their plot styles, in legend order.
fn schemes() -> [(&'static str, &'static str, LineStyle); 2] {
    [
        (
            "antithetic",
            "MPPI, mirrored pairs (default)",
            LineStyle::MPPI.with_marker(Marker::Circle),
        ),
        (
            "independent",
            "MPPI, independent draws",
            LineStyle::solid(crate::report::plot::GREEN, 2).with_marker(Marker::Square),
        ),
    ]
}

/// (a) the step's roll steady-state error against N, log-log, mean and worst seed, with the
/// paper's 0.29 mrad; (b) the limit step's largest violation against N, with the 5 mrad bound.
pub fn figure(study: &SamplingStudy) -> Figure {
    let mut steady = Vec::new();
    let mut violation = Vec::new();
    for (name, label, style) in schemes() {
        let rows: Vec<&SamplingRow> = study.rows.iter().filter(|r| r.sampling == name).collect();
        let n: Vec<f64> = rows.iter().map(|r| r.rollouts as f64).collect();
        let worst = LineStyle::dashed(style.color, 1);
        steady.push(Series::new(
            format!("{label}, mean"),
            n.clone(),
            rows.iter().map(|r| r.roll_steady_mean_rad * 1e3).collect(),
            style,
        ));
        steady.push(Series::new(
            format!("{label}, worst seed"),
            n.clone(),
            rows.iter().map(|r| r.roll_steady_max_rad * 1e3).collect(),
            worst,
        ));
        violation.push(Series::new(
            format!("{label}, mean"),
            n.clone(),
            rows.iter().map(|r| r.violation_mean_rad * 1e3).collect(),
            style,
        ));
        violation.push(Series::new(
            format!("{label}, worst seed"),
            n,
            rows.iter().map(|r| r.violation_max_rad * 1e3).collect(),
            worst,
        ));
    }
    let seeds = study.rows.first().map_or(0, |r| r.seeds);
    Figure::new(vec![
        Panel::lines(steady)
            .title("(a) step (Fig. 4): roll error after settling")
            .x_label("rollouts N")
            .y_label("roll steady-state RMS error [mrad]")
            .log_x()
            .log_y()
            .h_line(RefLine::new(
                PAPER_ROLL_STEADY_RAD * 1e3,
                "paper's MPPI (0.29 mrad)",
                LineStyle::dashed(crate::report::plot::BLACK, 2),
            ))
            .legend(LegendPosition::Best),
        Panel::lines(violation)
            .title("(b) limit below the target (Fig. 5c-d): largest violation")
            .x_label("rollouts N")
            .y_label("largest limit violation [mrad]")
            .log_x()
            .h_line(RefLine::new(
                VIOLATION_BOUND_RAD * 1e3,
                "bound (5 mrad)",
                LineStyle::JOINT_LIMIT,
            ))
            .legend(LegendPosition::Best),
    ])
    .title(format!(
        "MPPI perturbations: mirrored pairs vs independent draws (T = 3, {seeds} seeds, network mapping)"
    ))
    .columns(2)
}

/// The summary's section.
pub fn markdown(study: &SamplingStudy) -> String {
    let mut s = format!(
        "\n## Sampling: mirrored pairs vs independent draws\n\n`{}` ({} runs; shortened runs, {:.0} s after each step; deadline off). Roll steady-state error: RMS over the last second of `step` (the paper's MPPI: 0.29 mrad). Violation: largest distance beyond the limit in `step_limit_below` (bound 5 mrad). Mean +/- standard deviation and worst over the seeds. Figure: `results/sweep/sampling/steady_state_vs_rollouts.png`.\n\n",
        study.sweep.file.display(),
        study.sweep.grid_points,
        study.after_event_s
    );
    s.push_str("| sampling | N | seeds | roll steady-state [mrad] | worst seed [mrad] | slowest settling [ms] | violation mean [mrad] | worst violation [mrad] |\n|---|---|---|---|---|---|---|---|\n");
    for r in &study.rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.3} +/- {:.3} | {:.3} | {} | {:.2} | {:.2} |\n",
            r.sampling,
            r.rollouts,
            r.seeds,
            r.roll_steady_mean_rad * 1e3,
            r.roll_steady_std_rad * 1e3,
            r.roll_steady_max_rad * 1e3,
            r.settling_max_s
                .map_or_else(|| "never".to_string(), |t| format!("{:.0}", t * 1e3)),
            r.violation_mean_rad * 1e3,
            r.violation_max_rad * 1e3,
        ));
    }
    s
}

/// The sampling study's part of `reproduce` ([`crate::study::study::Study`]).
pub type Part = SweepPart<SamplingStudy>;

impl SweepStudy for SamplingStudy {
    const NAME: &'static str = "sampling";
    const FOLDER: &'static str = "sampling";
    fn run(paths: &Paths) -> anyhow::Result<Option<Self>> {
        run(paths)
    }
    fn markdown(&self) -> String {
        markdown(self)
    }
    fn record(&self) -> &SweepRecord {
        &self.sweep
    }

    fn timing_notes(&self) -> Option<String> {
        let mut s = format!(
            "\nMean tick in the sampling study (`{}`, {} at once):\n\n| sampling | N | tick mean [ms] |\n|---|---|---|\n",
            self.sweep.file.display(),
            self.sweep.threads.unwrap_or(1)
        );
        for r in &self.rows {
            s.push_str(&format!(
                "| {} | {} | {:.4} |\n",
                r.sampling, r.rollouts, r.compute_ms_mean
            ));
        }
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study() -> SamplingStudy {
        let rows = ["antithetic", "independent"]
            .into_iter()
            .flat_map(|sampling| {
                [50, 200, 1000].into_iter().map(move |n| {
                    let jitter = 1e-3 * (200.0 / n as f64).sqrt();
                    SamplingRow {
                        sampling: sampling.to_string(),
                        rollouts: n,
                        seeds: 3,
                        roll_steady_mean_rad: if sampling == "antithetic" {
                            1e-5
                        } else {
                            jitter
                        },
                        roll_steady_std_rad: 1e-6,
                        roll_steady_max_rad: if sampling == "antithetic" {
                            2e-5
                        } else {
                            1.1 * jitter
                        },
                        settling_max_s: (n >= 200).then_some(0.06),
                        violation_mean_rad: 0.0,
                        violation_max_rad: 1e-3,
                        compute_ms_mean: 1e-4 * n as f64,
                    }
                })
            })
            .collect();
        SamplingStudy {
            sweep: SweepRecord {
                file: "sweeps/sampling.toml".into(),
                grid_points: 14,
                threads: Some(2),
                seconds: 1.0,
            },
            after_event_s: 2.0,
            rows,
        }
    }

    #[test]
    fn the_table_has_a_row_per_scheme_and_n() {
        let md = markdown(&study());
        let rows: Vec<&str> = md
            .lines()
            .filter(|l| l.starts_with("| antithetic") || l.starts_with("| independent"))
            .collect();
        assert_eq!(rows.len(), 6);
        assert!(rows[0].starts_with("| antithetic | 50 | 3 | 0.010 +/- 0.001 | 0.020 | never |"));
        assert!(rows[4].starts_with("| independent | 200 | 3 | 1.000 +/- 0.001 | 1.100 | 60 |"));
    }

    #[test]
    fn the_figure_draws_both_schemes_with_the_papers_line_and_the_bound() {
        let fig = figure(&study());
        assert_eq!(fig.panels.len(), 2);
        for (panel, line) in fig.panels.iter().zip([0.29, 5.0]) {
            let crate::report::plot::PanelKind::Lines { series } = &panel.kind else {
                panic!("a line panel");
            };
            // Mean and worst seed per scheme, every N.
            assert_eq!(series.len(), 4);
            assert!(series.iter().all(|s| s.x == [50.0, 200.0, 1000.0]));
            assert!(
                series[0].label.contains("mirrored") && series[2].label.contains("independent")
            );
            assert_eq!(panel.h_lines.len(), 1);
            assert!((panel.h_lines[0].value - line).abs() < 1e-12);
            assert!(panel.log_x);
        }
        // (a) in mrad on a log scale: the independent mean at N = 200 is 1 mrad.
        let crate::report::plot::PanelKind::Lines { series } = &fig.panels[0].kind else {
            unreachable!()
        };
        assert!((series[2].y[1] - 1.0).abs() < 1e-12);
        assert!(fig.panels[0].log_y && !fig.panels[1].log_y);
        let image = crate::report::plot::render_rgb(&fig).unwrap();
        assert!(image.width > 0 && image.height > 0);
    }
}
