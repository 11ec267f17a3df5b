//! What the population's runs say: each scenario's cells (a controller's metrics as means
//! with bootstrap intervals over the draws), and "who wins where" decided from the intervals,
//! naming ties where they overlap.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::math::stats::bootstrap_mean;
use crate::study::comparison::HOLDS_RAD;
use crate::study::paper;

use super::{BOOTSTRAP_SEED, Cell, LEVEL, PROFILES, RESAMPLES, Sample, Spread};

fn spread(samples: &[&Sample], f: impl Fn(&Sample) -> Option<f64>) -> Option<Spread> {
    let v: Vec<f64> = samples.iter().filter_map(|s| f(s)).collect();
    Spread::of(&v)
}

/// The cells of the samples, in the samples' order of first appearance.
pub fn cells(samples: &[Sample], limited: &[String]) -> Vec<Cell> {
    let mut order: Vec<(&'static str, String, String)> = Vec::new();
    let mut groups: BTreeMap<(&'static str, String, String), Vec<&Sample>> = BTreeMap::new();
    for s in samples {
        let key = (s.profile, s.scenario.clone(), s.controller.clone());
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(s);
    }
    order
        .into_iter()
        .map(|key| {
            let g = &groups[&key];
            Cell {
                profile: key.0,
                limited: limited.contains(&key.1),
                scenario: key.1,
                controller: key.2,
                draws: g.len(),
                never_settles: g
                    .iter()
                    .filter(|s| {
                        s.settling_feasible_s.is_none() && s.overshoot_feasible_rad.is_some()
                    })
                    .count(),
                settling_s: spread(g, |s| s.settling_feasible_s),
                overshoot_rad: spread(g, |s| s.overshoot_feasible_rad),
                steady_state_rad: spread(g, |s| Some(s.steady_state_feasible_rad)),
                rmse_rad: spread(g, |s| Some(s.rmse_feasible_rad)),
                peak_rad: spread(g, |s| Some(s.violation_peak_rad)),
                standing_rad: spread(g, |s| Some(s.violation_standing_rad)),
                oscillation_rad: spread(g, |s| Some(s.violation_oscillation_rad)),
                holds: g
                    .iter()
                    .filter(|s| s.violation_peak_rad < HOLDS_RAD)
                    .count(),
                degraded: g.iter().filter(|s| s.degraded).count(),
                fallback_ticks_mean: g.iter().map(|s| s.fallback_ticks as f64).sum::<f64>()
                    / g.len().max(1) as f64,
            }
        })
        .collect()
}

/// How one controller compares with the best on a metric, over the paired draws.
#[derive(Debug, Clone, PartialEq)]
enum Against {
    /// The same value on every draw.
    Identical,
    /// The interval of the mean paired difference (other - best) contains zero.
    NoDifference,
    /// It excludes zero: the best is better.
    Worse,
}

/// Compares `other` with `best` on paired values (the same draws, in order).
fn against(best: &[f64], other: &[f64]) -> Against {
    if best == other {
        return Against::Identical;
    }
    let d: Vec<f64> = other.iter().zip(best).map(|(o, b)| o - b).collect();
    match bootstrap_mean(&d, LEVEL, RESAMPLES, BOOTSTRAP_SEED) {
        Some((lo, _)) if lo > 0.0 => Against::Worse,
        _ => Against::NoDifference,
    }
}

/// The paired values of one controller on one metric (None when a draw has none).
fn values(
    samples: &[Sample],
    profile: &str,
    scenario: &str,
    controller: &str,
    f: &dyn Fn(&Sample) -> Option<f64>,
) -> Option<Vec<f64>> {
    samples
        .iter()
        .filter(|s| s.profile == profile && s.scenario == scenario && s.controller == controller)
        .map(f)
        .collect()
}

pub(super) fn show(v: f64, scale: f64) -> String {
    let x = v * scale;
    if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else if x.abs() >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.2}")
    }
}

pub(super) fn interval(s: &Spread, scale: f64) -> String {
    format!(
        "{} [{}, {}]",
        show(s.mean, scale),
        show(s.lo, scale),
        show(s.hi, scale)
    )
}

/// The winner on one metric among `names` (smaller is better), decided over the paired draws:
/// the least mean, the controllers identical to it merged with "=", those not significantly
/// worse named as ties, and on how many draws the winner beats the runner-up.
fn winner(
    samples: &[Sample],
    profile: &str,
    scenario: &str,
    names: &[&str],
    what: &str,
    unit: (&str, f64),
    f: &dyn Fn(&Sample) -> Option<f64>,
) -> Option<String> {
    let mut scored: Vec<(&str, Vec<f64>, f64)> = names
        .iter()
        .filter_map(|c| {
            let v = values(samples, profile, scenario, c, f)?;
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            (!v.is_empty()).then_some((*c, v, mean))
        })
        .collect();
    if scored.is_empty() {
        return None;
    }
    scored.sort_by(|a, b| a.2.total_cmp(&b.2));
    let (best, bv, _) = scored[0].clone();
    let (mut same, mut ties, mut beaten) = (vec![best.to_string()], Vec::new(), Vec::new());
    for (c, v, _) in &scored[1..] {
        match against(&bv, v) {
            Against::Identical => same.push(c.to_string()),
            Against::NoDifference => ties.push(c.to_string()),
            Against::Worse => beaten.push((c, v)),
        }
    }
    let spread = Spread::of(&bv).expect("values");
    let mut line = format!(
        "{what}: {} ({} {})",
        same.join(" = "),
        interval(&spread, unit.1),
        unit.0
    );
    if !ties.is_empty() {
        let _ = write!(line, ", no significant difference from {}", ties.join(", "));
    } else if let Some((c, v)) = beaten.first() {
        let wins = bv.iter().zip(v.iter()).filter(|(b, o)| b < o).count();
        let _ = write!(line, ", ahead of {c} on {wins}/{} draws", bv.len());
    }
    Some(line)
}

/// The verdicts, decided from the draws: per profile, one line per scenario. Degraded
/// controllers (a run on its fallback on any draw) win nothing and are named.
pub fn verdicts(samples: &[Sample], cells: &[Cell]) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    for profile in PROFILES {
        let mut lines = Vec::new();
        for scenario in paper::SCENARIOS {
            let these: Vec<&Cell> = cells
                .iter()
                .filter(|c| c.profile == profile && c.scenario == scenario)
                .collect();
            if these.is_empty() {
                continue;
            }
            let n = these[0].draws;
            let ok: Vec<&Cell> = these.iter().copied().filter(|c| c.degraded == 0).collect();
            let mut parts = Vec::new();
            if these[0].limited {
                let holding: Vec<&str> = ok
                    .iter()
                    .filter(|c| c.holds == c.draws)
                    .map(|c| c.controller.as_str())
                    .collect();
                let fractions: Vec<String> = ok
                    .iter()
                    .map(|c| format!("{} {}/{}", c.controller, c.holds, c.draws))
                    .collect();
                parts.push(format!(
                    "within {} mrad of the limits on every draw: {} (draws held: {})",
                    show(HOLDS_RAD, 1e3),
                    if holding.is_empty() {
                        "none".to_string()
                    } else {
                        holding.join(", ")
                    },
                    fractions.join(", ")
                ));
                if let Some(w) = winner(
                    samples,
                    profile,
                    scenario,
                    &holding,
                    "of those, tracks the clipped reference best",
                    ("mrad RMSE", 1e3),
                    &|s| Some(s.rmse_feasible_rad),
                ) {
                    parts.push(w);
                }
            } else {
                let settling: Vec<&str> = ok
                    .iter()
                    .filter(|c| c.never_settles == 0)
                    .map(|c| c.controller.as_str())
                    .collect();
                let never: Vec<String> = ok
                    .iter()
                    .filter(|c| c.never_settles > 0)
                    .map(|c| format!("{} on {}/{}", c.controller, c.never_settles, c.draws))
                    .collect();
                if let Some(w) = winner(
                    samples,
                    profile,
                    scenario,
                    &settling,
                    "settles first",
                    ("ms", 1e3),
                    &|s| s.settling_feasible_s,
                ) {
                    parts.push(w);
                }
                if !never.is_empty() {
                    parts.push(format!("never settles: {}", never.join(", ")));
                }
                let all: Vec<&str> = ok.iter().map(|c| c.controller.as_str()).collect();
                for (what, f) in [
                    (
                        "overshoots least",
                        &(|s: &Sample| s.overshoot_feasible_rad) as &dyn Fn(&Sample) -> Option<f64>,
                    ),
                    ("holds the target best", &|s: &Sample| {
                        Some(s.steady_state_feasible_rad)
                    }),
                ] {
                    if let Some(w) =
                        winner(samples, profile, scenario, &all, what, ("mrad", 1e3), f)
                    {
                        parts.push(w);
                    }
                }
            }
            let degraded: Vec<String> = these
                .iter()
                .filter(|c| c.degraded > 0)
                .map(|c| format!("{} ({}/{} draws)", c.controller, c.degraded, c.draws))
                .collect();
            if !degraded.is_empty() {
                parts.push(format!("left out as degraded: {}", degraded.join(", ")));
            }
            lines.push(format!("{scenario} ({n} draws): {}", parts.join("; ")));
        }
        out.push((profile.to_string(), lines));
    }
    out
}
