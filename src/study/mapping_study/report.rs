//! The study's tables: the CSV files and the markdown of `summary.md` (deterministic) and of
//! the study's `timing.md` (measured), each with the knee verdict in words.

use std::fmt::Write as _;
use std::path::Path;

use super::measure::NetworkTiming;
use super::{Knee, MappingStudy, MappingStudyTiming, StudyRow};
use crate::report::output::{OutputError, write_atomic};

fn opt(v: Option<f64>, scale: f64, digits: usize) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{:.digits$}", v * scale))
}

/// Writes `metrics.csv`: one line per network, SI units (rad, rad/s, s).
///
/// # Errors
/// A failed write.
pub fn write_metrics_csv(path: &Path, rows: &[StudyRow]) -> Result<(), OutputError> {
    let mut s = String::from(
        "network,activation,paper,parameters,multiply_adds,epochs,\
         validation_rmse_pitch_rad,validation_rmse_roll_rad,\
         pos_rmse_rad,pos_max_rad,vel_rmse_rad_s,vel_max_rad_s,\
         jacobian_rms,jacobian_max,\
         step_settling_s,step_overshoot_rad,step_steady_error_rad,\
         limit_below_settling_s,limit_below_steady_error_rad,limit_below_violation_rad,\
         limit_below_time_beyond_s\n",
    );
    let o = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:e}"));
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:e},{},{:e},{:e},{:e}",
            r.name,
            r.activation.name(),
            r.paper,
            r.parameters,
            r.multiply_adds,
            r.epochs,
            r.validation_rmse_rad[0],
            r.validation_rmse_rad[1],
            r.fig3.pos_rmse_rad,
            r.fig3.pos_max_rad,
            r.fig3.vel_rmse_rad_s,
            r.fig3.vel_max_rad_s,
            r.jacobian_rms,
            r.jacobian_max,
            o(r.step.settling_time_s),
            o(r.step.overshoot_rad),
            r.step.steady_state_error_rad,
            o(r.limit_below.settling_time_s),
            r.limit_below.steady_state_error_rad,
            r.limit_below.max_violation_rad,
            r.limit_below.time_beyond_limit_s,
        );
    }
    write_atomic(path, s.as_bytes())
}

/// Writes `timing.csv`: one line per network, ns and us.
///
/// # Errors
/// A failed write.
pub fn write_timing_csv(path: &Path, rows: &[NetworkTiming]) -> Result<(), OutputError> {
    let mut s = String::from(
        "network,training_s,single_ns,single_jacobian_ns,batch600_f32_ns_per_point,\
         batch600_f64_ns_per_point,tick_median_us,tick_p99_us\n",
    );
    for t in rows {
        let _ = writeln!(
            s,
            "{},{:.2},{:.1},{:.1},{:.2},{:.2},{:.2},{:.2}",
            t.name,
            t.training_s,
            t.single_ns,
            t.single_jacobian_ns,
            t.batch_f32_ns_per_point,
            t.batch_f64_ns_per_point,
            t.tick_median_us,
            t.tick_p99_us
        );
    }
    write_atomic(path, s.as_bytes())
}

/// The verdict on the paper's network in words, `cost` naming the cost axis.
pub fn verdict(knee: Option<&Knee>, rows: &[StudyRow], cost: &str) -> String {
    let Some(paper) = rows.iter().find(|r| r.paper) else {
        return "The paper's 2-32-16-2 ReLU network was not in this run: no verdict.".to_owned();
    };
    let Some(k) = knee else {
        return format!("No knee on {cost}: a cost or an error was not positive and finite.");
    };
    let rule = "the first network of the Pareto front from which the next one buys a smaller \
                relative gain in accuracy than its relative cost, `src/study/mapping_study/knee.rs`";
    let front = k.front.join(", ");
    let position = if k.knee == paper.label {
        "**is at the knee**".to_owned()
    } else if k.front.contains(&paper.label) {
        format!(
            "**is not at the knee** (it is on the Pareto front; the knee is {})",
            k.knee
        )
    } else {
        format!(
            "**is not at the knee**: it is off the Pareto front (a cheaper network is at least as accurate); the knee is {}",
            k.knee
        )
    };
    let steps: Vec<String> = k.elasticities.iter().map(|e| format!("{e:.2}")).collect();
    format!(
        "On Fig. 3 position RMSE against {cost}, the knee ({rule}) is **{}**; the paper's \
         2-32-16-2 ReLU {position}. Pareto front, cheapest first: {front} (elasticities of the \
         steps along it: {}).",
        k.knee,
        if steps.is_empty() {
            "none".to_owned()
        } else {
            steps.join(", ")
        }
    )
}

/// The section of `summary.md`: the deterministic table and the verdict on multiply-adds.
pub fn markdown(study: &MappingStudy) -> String {
    let mut s = String::from(
        "\n## The mapping study: accuracy against cost\n\n\
         Networks trained by one seeded procedure on the committed dataset \
         (`ankle-mppi mapping-study`, `src/study/mapping_study/`); Fig. 3 errors on the \
         spline drive, Jacobian errors against the exact map at its 10,001 actuator states, \
         the MPPI of `step` and `step_limit_below` with each network as its mapping. \
         Measured inference and tick times: `mapping_study/timing.md`.\n\n\
         | network | MACs/point | pos RMSE (mrad) | pos max (mrad) | vel RMSE (rad/s) | vel max (rad/s) | J RMS err | J max err | step settling (s) | step overshoot (mrad) | step ss err (mrad) | limit-below violation (mrad) | limit-below ss err (mrad) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &study.rows {
        let name = if r.paper {
            format!("**{}** (paper)", r.label)
        } else {
            r.label.clone()
        };
        let _ = writeln!(
            s,
            "| {name} | {} | {:.3} | {:.2} | {:.4} | {:.3} | {:.2e} | {:.2e} | {} | {} | {:.3} | {:.3} | {:.3} |",
            r.multiply_adds,
            r.fig3.pos_rmse_rad * 1e3,
            r.fig3.pos_max_rad * 1e3,
            r.fig3.vel_rmse_rad_s,
            r.fig3.vel_max_rad_s,
            r.jacobian_rms,
            r.jacobian_max,
            opt(r.step.settling_time_s, 1.0, 3),
            opt(r.step.overshoot_rad, 1e3, 3),
            r.step.steady_state_error_rad * 1e3,
            r.limit_below.max_violation_rad * 1e3,
            r.limit_below.steady_state_error_rad * 1e3,
        );
    }
    let _ = writeln!(
        s,
        "\n{}",
        verdict(
            study.knee_by_multiply_adds.as_ref(),
            &study.rows,
            "multiply-adds per point (deterministic; the tick's mapping phase grows with them)"
        )
    );
    s
}

/// The study's `timing.md`: the measured table and the verdict on the tick.
pub fn timing_markdown(study: &MappingStudy, measured: &MappingStudyTiming) -> String {
    let mut s = format!(
        "# Mapping study: measured times\n\nOn {} (wall-clock; changes with the machine's load). \
         Training time is the one recorded in each weights file, on the machine that trained it.\n\n\
         | network | pos RMSE (mrad) | training (s) | single (ns) | single + J (ns) | batch 600 f32 (ns/pt) | batch 600 f64 (ns/pt) | MPPI tick median (us) | tick p99 (us) |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        measured.cpu
    );
    for (r, t) in study.rows.iter().zip(&measured.networks) {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.1} | {:.0} | {:.0} | {:.1} | {:.1} | {:.1} | {:.1} |",
            r.label,
            r.fig3.pos_rmse_rad * 1e3,
            t.training_s,
            t.single_ns,
            t.single_jacobian_ns,
            t.batch_f32_ns_per_point,
            t.batch_f64_ns_per_point,
            t.tick_median_us,
            t.tick_p99_us
        );
    }
    let _ = writeln!(
        s,
        "\n{}",
        verdict(
            measured.knee_by_tick.as_ref(),
            &study.rows,
            "the measured MPPI tick median (N 200, T 3, one thread)"
        )
    );
    s
}
