//! The comparison a controls reviewer asks for: every controller of the paper's five
//! scenarios (MPPI, the PD, the clipped and ramped PD, the CBF-filtered PD, linear MPC) side
//! by side, on the ideal plant and under the hardware profile, and who wins where, decided
//! from the numbers.

use serde::Serialize;

use crate::sim::metrics::RunMetrics;
use crate::study::claims::ScenarioMetrics;
use crate::study::paper;
use crate::study::study::{Context, Study, entry_of};

/// A controller "holds" a limit when its largest violation stays below this, rad (the
/// robustness studies' bound).
pub const HOLDS_RAD: f64 = 0.005;

/// One controller on one scenario and profile.
#[derive(Debug, Clone, Serialize)]
pub struct ComparisonRow {
    /// Scenario.
    pub scenario: String,
    /// "ideal" or "hardware".
    pub profile: &'static str,
    /// Controller name.
    pub controller: String,
    /// Whether the scenario has joint limits.
    pub limited: bool,
    /// Settling time (2% band, both joints), s; None: never.
    pub settling_s: Option<f64>,
    /// Overshoot, rad.
    pub overshoot_rad: Option<f64>,
    /// Steady-state error against the target (RMS over the last second), rad.
    pub steady_state_rad: f64,
    /// RMSE against the reference clipped to the limits, rad.
    pub rmse_feasible_rad: f64,
    /// Largest violation, rad: the peak.
    pub max_violation_rad: f64,
    /// Settling to the target clipped to the limits from the reference's rest, s; None: never.
    pub settling_feasible_s: Option<f64>,
    /// Overshoot past the clipped target, rad.
    pub overshoot_feasible_rad: Option<f64>,
    /// Steady-state error against the clipped reference, rad.
    pub steady_state_feasible_rad: f64,
    /// Standing violation (mean over the last second), rad.
    pub violation_standing_rad: f64,
    /// Oscillating violation (RMS about that mean), rad.
    pub violation_oscillation_rad: f64,
    /// Ticks the controller ran a fallback ([`crate::sim::metrics::Health`]).
    pub fallback_ticks: usize,
    /// Whether the run is degraded (on a fallback on more than 1 % of its ticks): its numbers
    /// are the fallback's, and it wins nothing.
    pub degraded: bool,
    /// Tick compute time, mean and p99, ms (measured).
    pub tick_ms_mean: f64,
    /// See `tick_ms_mean`.
    pub tick_ms_p99: f64,
}

fn row(
    scenario: &str,
    profile: &'static str,
    controller: &str,
    limited: bool,
    m: &RunMetrics,
) -> ComparisonRow {
    ComparisonRow {
        scenario: scenario.to_string(),
        profile,
        controller: controller.to_string(),
        limited,
        settling_s: m.settling_time_s,
        overshoot_rad: m.overshoot_rad,
        steady_state_rad: m.steady_state_error_rad,
        rmse_feasible_rad: m.rmse_feasible_rad,
        max_violation_rad: m.max_violation_rad,
        settling_feasible_s: m.settling_feasible_s,
        overshoot_feasible_rad: m.overshoot_feasible_rad,
        steady_state_feasible_rad: m.steady_state_feasible_rad,
        violation_standing_rad: m.violation_standing_rad,
        violation_oscillation_rad: m.violation_oscillation_rad,
        fallback_ticks: m.health.fallback_ticks,
        degraded: m.health.degraded(),
        tick_ms_mean: m.compute_ms_mean,
        tick_ms_p99: m.compute_ms_p99,
    }
}

/// Every row: per paper scenario, the ideal plant's controllers in `order`, then the hardware
/// profile's; `limited` names the scenarios with joint limits.
pub fn rows(
    ideal: &ScenarioMetrics,
    hardware: Option<&ScenarioMetrics>,
    order: &[String],
    limited: &[String],
) -> Vec<ComparisonRow> {
    let mut out = Vec::new();
    for scenario in paper::SCENARIOS {
        for (profile, metrics) in [("ideal", Some(ideal)), ("hardware", hardware)] {
            let Some(per) = metrics.and_then(|m| m.get(scenario)) else {
                continue;
            };
            for c in order.iter().filter(|c| per.contains_key(*c)) {
                let has_limits = limited.iter().any(|l| l == scenario);
                out.push(row(scenario, profile, c, has_limits, &per[c]));
            }
        }
    }
    out
}

fn mrad(v: f64) -> String {
    format!("{:.2}", v * 1e3)
}

fn settle(v: Option<f64>) -> String {
    v.map_or_else(|| "never".to_string(), |s| format!("{:.0}", s * 1e3))
}

/// The best row by `key` (smaller is better; None is worst), with its value.
fn best<'a>(
    rows: &[&'a ComparisonRow],
    key: impl Fn(&ComparisonRow) -> Option<f64>,
) -> Option<(&'a ComparisonRow, f64)> {
    rows.iter()
        .filter_map(|r| key(r).map(|v| (*r, v)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The summary's section: a table per scenario (ideal and hardware rows), then a paragraph
/// per profile saying who wins where.
pub fn markdown(rows: &[ComparisonRow]) -> String {
    let mut s = String::from("\n## Comparison: MPPI against the baselines a reviewer asks for\n\n");
    s.push_str(
        "Every controller of the paper's five scenarios on the same plant and reference: the \
         PD (Eq. 9, knows no limits), the PD towards the clipped reference (`pd_clip`), \
         towards a rate-limited one (`pd_ramp`), the PD behind a CBF filter (`pd_cbf`), and \
         linear MPC solved by Clarabel every tick (`mpc`, 20 ms horizon in 5 steps). Under the \
         hardware profile the PD family gets the PD's searched gains and MPPI its searched \
         actuator gains; the MPC keeps its weights, its fallback PD takes the PD's searched \
         gains and its model the profile's round trip (dead time, torque lag). Every column is \
         against the feasible target, the reference clipped to the joint limits (beyond a limit \
         the target cannot be reached by a controller that respects it): settling within the 2% \
         band of the clipped final target, both joints, from when the reference comes to rest \
         (the step; a spline's last knot); overshoot past it; the steady state (RMS over the \
         last second) and the RMSE against the clipped reference. The violation in its three \
         kinds: peak (the largest, a transient on arrival), standing (its mean over the last \
         second, an offset held beyond the limit) and oscillation (its RMS about that mean, a \
         limit cycle). Fallback: ticks the controller ran its fallback instead of its own law (a \
         run on it for more than 1 % of its ticks is *degraded*: its numbers are the fallback's, \
         and it wins nothing below); ticks measured on this machine.\n",
    );
    for scenario in paper::SCENARIOS {
        let these: Vec<&ComparisonRow> = rows.iter().filter(|r| r.scenario == scenario).collect();
        if these.is_empty() {
            continue;
        }
        s.push_str(&format!(
            "\n**{scenario}**\n\n| profile | controller | settling [ms] | overshoot [mrad] | steady state [mrad] | RMSE [mrad] | violation peak / standing / oscillation [mrad] | fallback [ticks] |\n|---|---|---|---|---|---|---|---|\n"
        ));
        for r in &these {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} / {} / {} | {}{} |\n",
                r.profile,
                r.controller,
                settle(r.settling_feasible_s),
                r.overshoot_feasible_rad
                    .map_or_else(|| "-".to_string(), mrad),
                mrad(r.steady_state_feasible_rad),
                mrad(r.rmse_feasible_rad),
                mrad(r.max_violation_rad),
                mrad(r.violation_standing_rad),
                mrad(r.violation_oscillation_rad),
                r.fallback_ticks,
                if r.degraded { " (degraded)" } else { "" },
            ));
        }
    }
    s.push_str(
        "\n**Who wins where on this one seed and robot** (from the tables above; a hint: the \
         population study below decides over seeds and robots, with intervals):\n\n",
    );
    for profile in ["ideal", "hardware"] {
        let mut lines = Vec::new();
        for scenario in paper::SCENARIOS {
            let all: Vec<&ComparisonRow> = rows
                .iter()
                .filter(|r| r.scenario == scenario && r.profile == profile)
                .collect();
            if all.is_empty() {
                continue;
            }
            // A degraded run measured its fallback: it wins nothing.
            let these: Vec<&ComparisonRow> = all.iter().copied().filter(|r| !r.degraded).collect();
            let mut parts = Vec::new();
            if these.iter().any(|r| r.limited) {
                let holding: Vec<&ComparisonRow> = these
                    .iter()
                    .copied()
                    .filter(|r| r.max_violation_rad < HOLDS_RAD)
                    .collect();
                let names: Vec<String> = holding
                    .iter()
                    .map(|r| format!("{} ({} mrad)", r.controller, mrad(r.max_violation_rad)))
                    .collect();
                parts.push(if names.is_empty() {
                    format!(
                        "no controller holds the limits within {} mrad",
                        mrad(HOLDS_RAD)
                    )
                } else {
                    format!(
                        "within {} mrad of the limits: {}",
                        mrad(HOLDS_RAD),
                        names.join(", ")
                    )
                });
                if let Some((r, v)) = best(&holding, |r| Some(r.rmse_feasible_rad)) {
                    parts.push(format!(
                        "of those, {} tracks the clipped reference best ({} mrad RMSE)",
                        r.controller,
                        mrad(v)
                    ));
                }
            } else {
                if let Some((r, v)) = best(&these, |r| r.settling_feasible_s) {
                    parts.push(format!(
                        "{} settles first ({:.0} ms)",
                        r.controller,
                        v * 1e3
                    ));
                }
                if let Some((r, v)) = best(&these, |r| r.overshoot_feasible_rad) {
                    parts.push(format!(
                        "{} overshoots least ({} mrad)",
                        r.controller,
                        mrad(v)
                    ));
                }
                if let Some((r, v)) = best(&these, |r| Some(r.steady_state_feasible_rad)) {
                    parts.push(format!(
                        "{} holds the target best ({} mrad)",
                        r.controller,
                        mrad(v)
                    ));
                }
            }
            let out: Vec<&str> = all
                .iter()
                .filter(|r| r.degraded)
                .map(|r| r.controller.as_str())
                .collect();
            if !out.is_empty() {
                parts.push(format!("left out as degraded: {}", out.join(", ")));
            }
            lines.push(format!("{scenario}: {}", parts.join("; ")));
        }
        if !lines.is_empty() {
            s.push_str(&format!("- *{profile}*: {}.\n", lines.join(". ")));
        }
    }
    s
}

/// The measured part of the comparison, for `timing.md`: every controller's tick time per
/// scenario and profile, and the most expensive against the budget.
pub fn timing_markdown(rows: &[ComparisonRow]) -> String {
    let mut s = String::from(
        "\n## Every controller's tick\n\n| scenario | profile | controller | tick mean [us] | tick p99 [us] |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.1} | {:.1} |\n",
            r.scenario,
            r.profile,
            r.controller,
            r.tick_ms_mean * 1e3,
            r.tick_ms_p99 * 1e3
        ));
    }
    let ticks: Vec<&ComparisonRow> = rows.iter().filter(|r| r.profile == "ideal").collect();
    if let Some((r, v)) = best(&ticks, |r| Some(-r.tick_ms_p99)) {
        s.push_str(&format!(
            "\nThe most expensive is {} ({:.0} us at p99, {}), against the 0.85 ms budget.\n",
            r.controller,
            -v * 1e3,
            r.scenario
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(c: &str, scenario: &str, settle: f64, violation: f64, rmse: f64) -> ComparisonRow {
        ComparisonRow {
            scenario: scenario.into(),
            profile: "ideal",
            controller: c.into(),
            limited: scenario.contains("limit"),
            settling_s: Some(settle),
            overshoot_rad: Some(settle / 10.0),
            steady_state_rad: 0.001,
            rmse_feasible_rad: rmse,
            max_violation_rad: violation,
            settling_feasible_s: Some(settle),
            overshoot_feasible_rad: Some(settle / 10.0),
            steady_state_feasible_rad: 0.001,
            violation_standing_rad: 0.0,
            violation_oscillation_rad: 0.0,
            fallback_ticks: 0,
            degraded: false,
            tick_ms_mean: 0.01,
            tick_ms_p99: 0.02,
        }
    }

    #[test]
    fn the_winners_are_read_from_the_numbers() {
        let rows = vec![
            r("a", "step", 0.05, 0.0, 0.01),
            r("b", "step", 0.03, 0.0, 0.01),
            r("a", "step_limit_below", 0.05, 0.0004, 0.02),
            r("b", "step_limit_below", 0.03, 0.02, 0.001),
            r("c", "step_limit_below", 0.03, 0.001, 0.01),
        ];
        let mut rows = rows;
        // The fastest of all, but on its fallback: it wins nothing.
        let mut d = r("d", "step", 0.01, 0.0, 0.001);
        d.degraded = true;
        d.fallback_ticks = 900;
        rows.push(d);
        let md = markdown(&rows);
        assert!(md.contains("step: b settles first (30 ms)"), "{md}");
        assert!(md.contains("left out as degraded: d"), "{md}");
        assert!(md.contains("| 900 (degraded) |"), "{md}");
        // b crosses the limit by 20 mrad: not among those that hold it, however well it tracks.
        assert!(
            md.contains("within 5.00 mrad of the limits: a (0.40 mrad), c (1.00 mrad)"),
            "{md}"
        );
        assert!(
            md.contains("of those, c tracks the clipped reference best (10.00 mrad RMSE)"),
            "{md}"
        );
    }
}

/// The comparison's part of `reproduce` ([`Study`]).
#[derive(Debug, Default)]
pub struct Part(pub Vec<ComparisonRow>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "comparison"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let shared = &ctx.shared;
        self.0 = rows(
            &paper::scenarios_of(&shared.scenarios),
            shared.hardware_scenarios.as_ref(),
            &shared.controllers,
            &shared.limited,
        );
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        (!self.0.is_empty()).then(|| markdown(&self.0))
    }

    fn timing_markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        (!self.0.is_empty()).then(|| timing_markdown(&self.0))
    }
}
