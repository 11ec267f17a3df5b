//! MPPI's own variants in `reproduce`: `scenarios/sweeps/mppi_variants.toml` ->
//! `results/sweep/mppi_variants/`, smooth exploration (`noise_correlation`, rho) x adaptive
//! temperature (`ess_target`) on the limit below the target and the free step, and the table
//! of what they change (vibration at the limit, violation, steady state, settling) against
//! the paper's MPPI (rho 0, fixed lambda).

use serde::Serialize;

use crate::study::paths::{Paths, SweepRecord, run_committed_sweep};
use crate::study::study::{SweepPart, SweepStudy};
use crate::study::sweep::{Axis, Group};

/// The sweep file, relative to the scenarios folder.
pub const VARIANTS_SWEEP: &str = "sweeps/mppi_variants.toml";

/// One variant on one scenario, means over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct VariantRow {
    /// Scenario.
    pub scenario: String,
    /// rho.
    pub noise_correlation: String,
    /// ESS target (0: fixed lambda).
    pub ess_target: String,
    /// Vibration at the final value, rad.
    pub vibration_rad: Option<f64>,
    /// Largest violation, rad (the largest over the seeds).
    pub max_violation_rad: Option<f64>,
    /// Steady-state error (RMS over the last second), rad.
    pub steady_state_error_rad: Option<f64>,
    /// Settling to the final value, s.
    pub settling_final_s: Option<f64>,
}

/// The study's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct VariantsStudy {
    /// The sweep's run.
    #[serde(flatten)]
    pub sweep: SweepRecord,
    /// Per scenario and variant.
    pub rows: Vec<VariantRow>,
}

fn row(g: &Group) -> Option<VariantRow> {
    // The cell as the CSV has it (empty where the setting is absent).
    let cell = |name: &str| {
        let axis = Axis::mppi(name);
        g.settings
            .iter()
            .find(|(a, _)| *a == axis)
            .map(|(_, v)| v.cell())
    };
    Some(VariantRow {
        scenario: g.scenario.clone(),
        noise_correlation: cell("noise_correlation")?,
        ess_target: cell("ess_target")?,
        vibration_rad: g.mean_of("vibration_rad"),
        max_violation_rad: g.max_of("max_violation_rad"),
        steady_state_error_rad: g.mean_of("steady_state_error_rad"),
        settling_final_s: g.mean_of("settling_final_s"),
    })
}

/// Runs the study (None without the sweep file).
///
/// # Errors
/// A bad sweep file, a failed run or write.
pub fn run(paths: &Paths) -> anyhow::Result<Option<VariantsStudy>> {
    let Some(run) = run_committed_sweep(paths, VARIANTS_SWEEP)? else {
        return Ok(None);
    };
    let rows = run
        .outcome
        .summary
        .iter()
        .filter(|g| g.controller == run.sweep.target)
        .filter_map(row)
        .collect();
    Ok(Some(VariantsStudy {
        sweep: run.record,
        rows,
    }))
}

/// The summary's section.
pub fn markdown(st: &VariantsStudy) -> String {
    let mrad = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{:.2}", v * 1e3));
    let ms = |v: Option<f64>| v.map_or_else(|| "never".to_string(), |v| format!("{:.0}", v * 1e3));
    let mut s = format!(
        "\n## MPPI's variants: smooth exploration and an adaptive temperature\n\n\
         `{}` ({} runs; means over the seeds, violation the largest): rho correlates \
         each rollout's perturbation from one horizon step to the next (AR(1), variance nu kept); \
         an ESS target steers lambda each tick so that the weights' effective sample size is that \
         fraction of N, starting from the scenario's lambda. rho 0 with a fixed lambda is the \
         paper's MPPI.\n\n\
         | scenario | rho | ESS target | vibration [mrad] | max violation [mrad] | steady state [mrad] | settling [ms] |\n\
         |---|---|---|---|---|---|---|\n",
        st.sweep.file.display(),
        st.sweep.grid_points,
    );
    for r in &st.rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.scenario,
            r.noise_correlation,
            if r.ess_target == "0" {
                "fixed lambda".to_string()
            } else {
                r.ess_target.clone()
            },
            mrad(r.vibration_rad),
            mrad(r.max_violation_rad),
            mrad(r.steady_state_error_rad),
            ms(r.settling_final_s)
        ));
    }
    // What the numbers say, from the numbers.
    let paper = |scenario: &str| {
        st.rows
            .iter()
            .find(|r| r.scenario == scenario && r.noise_correlation == "0" && r.ess_target == "0")
    };
    if let Some(base) = paper("step_limit_below") {
        let others: Vec<&VariantRow> = st
            .rows
            .iter()
            .filter(|r| r.scenario == "step_limit_below" && !std::ptr::eq(*r, base))
            .collect();
        let quieter = others
            .iter()
            .filter(|r| r.vibration_rad < base.vibration_rad && r.max_violation_rad <= Some(0.005))
            .count();
        let breaking = others
            .iter()
            .filter(|r| r.max_violation_rad > Some(0.005))
            .count();
        s.push_str(&format!(
            "\nAt the limit below the target the paper's MPPI vibrates {} mrad with {} mrad of \
             violation; of the {} variants, {} vibrate less while staying within 5 mrad of the \
             limit, and {} go more than 5 mrad through it.\n",
            mrad(base.vibration_rad),
            mrad(base.max_violation_rad),
            others.len(),
            quieter,
            breaking
        ));
    }
    s
}

/// The variants study's part of `reproduce` ([`crate::study::study::Study`]).
pub type Part = SweepPart<VariantsStudy>;

impl SweepStudy for VariantsStudy {
    const NAME: &'static str = "variants";
    const FOLDER: &'static str = "mppi_variants";
    fn run(paths: &Paths) -> anyhow::Result<Option<Self>> {
        run(paths)
    }
    fn markdown(&self) -> String {
        markdown(self)
    }
    fn record(&self) -> &SweepRecord {
        &self.sweep
    }
}
