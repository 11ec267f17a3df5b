//! The reproduction's summary: what `reproduce` found ([`Summary`], `summary.json`) and the
//! document beside the paper (`summary.md`), every number in it fixed by the seeds. The
//! measured numbers go to `timing.md` ([`crate::study::timing`]).

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use crate::control::pd::PdSettings;
use crate::mapping::report::EstimationErrors;
use crate::sim::experiment::ScenarioRun;
use crate::sim::metrics::RunMetrics;
use crate::study::claims::{Claim, ScenarioMetrics};
use crate::study::hardware::{self, HardwareSummary};
use crate::study::paper::{self, VIOLATION_BOUND_RAD};
use crate::study::sampling::{self, SamplingStudy};
use crate::study::sweep::{self, Axis};
use crate::study::{comparison, literal, robustness, variants};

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
    /// What each fault of `scenarios/faults/` did to each controller
    /// ([`crate::study::faults`]).
    pub faults: Option<crate::study::faults::FaultStudy>,
    /// The mapping networks' accuracy against cost ([`crate::study::mapping_study`]).
    pub mapping_study: Option<crate::study::mapping_study::MappingStudy>,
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
    pub(crate) fn of(g: &sweep::Group) -> Self {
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

/// The paper's five scenarios (Figs. 4-7) of a per-scenario table.
pub(crate) fn paper_scenarios(all: &ScenarioMetrics) -> ScenarioMetrics {
    all.iter()
        .filter(|(name, _)| paper::SCENARIOS.contains(&name.as_str()))
        .map(|(name, per)| (name.clone(), per.clone()))
        .collect()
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
    if let Some(m) = &summary.mapping_study {
        s.push_str(&crate::study::mapping_study::markdown(m));
    }
    if let Some(f) = &summary.faults {
        s.push_str(&crate::study::faults::markdown(f));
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
pub(crate) fn targets_markdown(summary: &Summary) -> String {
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

pub(crate) fn table(title: &str, rows: Vec<(String, String, String, &str)>) -> String {
    let mut s =
        format!("\n## {title}\n\n| target | paper / bound | ours | met |\n|---|---|---|---|\n");
    for (what, bound, ours, met) in rows {
        s.push_str(&format!("| {what} | {bound} | {ours} | {met} |\n"));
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

/// A summary of made-up numbers, for the tests of the two documents.
#[cfg(test)]
pub(crate) mod test_support {
    use super::*;

    pub(crate) fn summary(step_roll_steady: f64, limit_violation: f64, tick_ms: f64) -> Summary {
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
            faults: None,
            mapping_study: None,
            ideal_seconds: 20.0,
            seconds: 70.0,
        }
    }

    pub(crate) fn row<'a>(table: &'a str, starts: &str) -> &'a str {
        table
            .lines()
            .find(|l| l.starts_with(&format!("| {starts}")))
            .unwrap_or_else(|| panic!("no row '{starts}' in\n{table}"))
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::{row, summary};
    use super::*;

    #[test]
    fn the_targets_table_says_which_bound_is_missed() {
        let met = targets_markdown(&summary(0.00001, 0.001, 0.02));
        assert!(!met.contains("**no**"), "{met}");
        assert_eq!(met.matches("| yes |").count(), 5, "{met}");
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
        assert!(row(&missed, "PD crosses").ends_with("| yes |"));
    }
}
