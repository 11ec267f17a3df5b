//! Robustness: a sweep over plant axes (`[axes.plant]`) answers "at what delay or encoder
//! resolution does a controller stop respecting the limit or stop settling?". Its figures are
//! heatmaps over the first two multi-valued plant axes, one panel per scenario and controller
//! side by side with one colour scale per scenario; [`boundaries`] marks every plant point where
//! a controller fails a bound: a limit violation over [`FAIL_VIOLATION_RAD`] (on any seed), or
//! no settling to the final value within [`FAIL_SETTLING_S`] of the event (on some seed: a
//! limit cycle that happens to enter the band in the run's last milliseconds has not
//! settled).

use crate::report::plot::{Figure, Panel};
use crate::settings::Value;
use crate::study::figures::controller_label;

use super::axes::{Axis, VariantAxis};
use super::file::Sweep;
use super::plots::{fmt_value, is_limit_metric, metric_label};
use super::summary::Group;

/// A limit violation beyond this fails the bound, rad (5 mrad).
pub const FAIL_VIOLATION_RAD: f64 = 0.005;
/// Settling to the final value later than this after the event fails the bound, s (the
/// paper's controllers settle in 0.1-0.22 s).
pub const FAIL_SETTLING_S: f64 = 1.0;

/// Why a plant point fails, if it does.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The largest violation over the seeds, rad.
    Violation(f64),
    /// Some seed does not settle to its final value within [`FAIL_SETTLING_S`].
    NoSettling,
    /// Some seed's simulation diverged: this many of the point's runs.
    Diverged(usize),
    /// Some seed's controller ran a fallback on too many ticks (`degraded`): this many runs.
    Degraded(usize),
}

/// One controller (with one setting) on one base scenario over the plant grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Boundary {
    /// Base scenario name.
    pub scenario: String,
    /// Controller name, with its setting cells for a swept one.
    pub controller: String,
    /// Per plant point (cells in [`Sweep::variant_axes`] order): its failure, if any.
    pub points: Vec<(Vec<String>, Option<Failure>)>,
}

impl Boundary {
    /// The failing points.
    pub fn failing(&self) -> usize {
        self.points.iter().filter(|(_, f)| f.is_some()).count()
    }
}

fn failure(g: &Group) -> Option<Failure> {
    if g.diverged > 0 {
        return Some(Failure::Diverged(g.diverged));
    }
    if g.degraded > 0 {
        return Some(Failure::Degraded(g.degraded));
    }
    if let Some(v) = g
        .max_of("max_violation_rad")
        .filter(|v| *v > FAIL_VIOLATION_RAD)
    {
        return Some(Failure::Violation(v));
    }
    if g.max_of("settling_final_s")
        .is_none_or(|s| s > FAIL_SETTLING_S)
    {
        return Some(Failure::NoSettling);
    }
    None
}

/// The multi-valued scenario axes: the first two span a table or heatmap, every further one
/// makes a series (a table, a panel) per value.
fn multi_valued(sweep: &Sweep) -> Vec<usize> {
    let axes = &sweep.variant_axes;
    (0..axes.len())
        .filter(|&i| axes[i].values.len() > 1)
        .collect()
}

/// One table or panel: a scenario, a controller with its settings, and the cells of the
/// scenario axes beyond the first two multi-valued ones.
#[derive(Debug, Clone, PartialEq)]
struct SeriesKey {
    scenario: String,
    controller: String,
    settings: Vec<(Axis, Value)>,
    /// (axis index, cell) of the further axes.
    others: Vec<(usize, String)>,
}

impl SeriesKey {
    fn holds(&self, g: &Group) -> bool {
        g.scenario == self.scenario
            && g.controller == self.controller
            && g.settings == self.settings
            && self.others.iter().all(|(i, c)| g.variant[*i].1 == *c)
    }
}

/// The distinct series of the groups, in order.
fn series(sweep: &Sweep, groups: &[Group]) -> Vec<SeriesKey> {
    let further: Vec<usize> = multi_valued(sweep).into_iter().skip(2).collect();
    let mut out: Vec<SeriesKey> = Vec::new();
    for g in groups {
        let key = SeriesKey {
            scenario: g.scenario.clone(),
            controller: g.controller.clone(),
            settings: g.settings.clone(),
            others: further
                .iter()
                .map(|&i| (i, g.variant[i].1.clone()))
                .collect(),
        };
        if !out.contains(&key) {
            out.push(key);
        }
    }
    out
}

fn series_label(sweep: &Sweep, key: &SeriesKey) -> String {
    let (scenario, controller, settings) = (&key.scenario, &key.controller, &key.settings);
    let specs = sweep
        .scenarios
        .iter()
        .find(|sc| sc.scenario.name == *scenario)
        .map(|sc| sc.scenario.controllers.clone())
        .unwrap_or_default();
    let mut label = specs
        .iter()
        .find(|c| c.name == *controller)
        .map_or_else(|| controller.to_string(), |c| controller_label(c, &specs));
    let swept: Vec<String> = sweep
        .swept_axes()
        .iter()
        .filter_map(|(a, _)| {
            let (_, v) = settings
                .iter()
                .find(|(x, v)| x == a && *v != Value::Absent)?;
            Some(format!("{} = {}", a.symbol(), v.cell()))
        })
        .collect();
    if !swept.is_empty() {
        label.push_str(&format!(" ({})", swept.join(", ")));
    }
    for (i, cell) in &key.others {
        let name = sweep.variant_axes[*i].column();
        label.push_str(&format!(", {} = {cell}", name.trim_start_matches("plant.")));
    }
    label
}

/// Every controller's failures over the plant grid, per base scenario (empty without plant
/// axes).
pub fn boundaries(sweep: &Sweep, groups: &[Group]) -> Vec<Boundary> {
    if sweep.variant_axes.is_empty() {
        return Vec::new();
    }
    series(sweep, groups)
        .into_iter()
        .map(|key| {
            let points = groups
                .iter()
                .filter(|g| key.holds(g))
                .map(|g| {
                    (
                        g.variant.iter().map(|(_, c)| c.clone()).collect(),
                        failure(g),
                    )
                })
                .collect();
            Boundary {
                controller: series_label(sweep, &key),
                scenario: key.scenario,
                points,
            }
        })
        .collect()
}

/// The boundaries as markdown: per scenario, controller and value of any further axis a
/// table over the first two multi-valued scenario axes (rows: the first, columns: the
/// second) with "ok", the violation in mrad, or "no settling" in each cell, after how many
/// points fail.
pub fn boundaries_markdown(sweep: &Sweep, bounds: &[Boundary]) -> String {
    let mut s = String::new();
    let axes = &sweep.variant_axes;
    let Some((ri, ci)) = table_axes(sweep) else {
        return s;
    };
    let cell = |f: &Option<Failure>| match f {
        None => "ok".to_string(),
        Some(Failure::Violation(v)) => format!("**{:.1} mrad**", v * 1e3),
        Some(Failure::NoSettling) => "**no settling**".to_string(),
        Some(Failure::Diverged(n)) => format!("**diverged** ({n})"),
        Some(Failure::Degraded(n)) => format!("**degraded** ({n})"),
    };
    for b in bounds {
        s.push_str(&format!(
            "\n**{}, {}**: fails at {} of {} plant points (violation > {} mrad, diverged, degraded, or no settling \
             within {} s of the event).\n\n",
            b.scenario,
            b.controller,
            b.failing(),
            b.points.len(),
            FAIL_VIOLATION_RAD * 1e3,
            FAIL_SETTLING_S
        ));
        let cols = table_head(&mut s, axes, ri, ci);
        for rv in &axes[ri].values {
            let r = VariantAxis::cell(rv);
            let mut line = format!("| {r} |");
            for c in &cols {
                // The point with these two cells (single-valued axes have one value).
                let matching: Vec<&Option<Failure>> = b
                    .points
                    .iter()
                    .filter(|(cells, _)| cells[ri] == r && ci.is_none_or(|ci| cells[ci] == *c))
                    .map(|(_, f)| f)
                    .collect();
                let worst = matching
                    .iter()
                    .find(|f| matches!(f, Some(Failure::Diverged(_))))
                    .or_else(|| {
                        matching
                            .iter()
                            .find(|f| matches!(f, Some(Failure::NoSettling)))
                    })
                    .or_else(|| matching.iter().find(|f| f.is_some()))
                    .or_else(|| matching.first())
                    .map_or_else(|| "-".to_string(), |f| cell(f));
                line.push_str(&format!(" {worst} |"));
            }
            s.push_str(&line);
            s.push('\n');
        }
    }
    s
}

/// One figure per plot metric (`robustness_<metric>`): heatmaps over the first two
/// multi-valued scenario axes (columns: the second, rows: the first; one row if only one axis
/// has several values), one panel per scenario, controller and value of any further axis
/// (e.g. `mapping`), the panels of one scenario on the same colour scale. None without a
/// multi-valued scenario axis.
pub fn robustness_figures(sweep: &Sweep, groups: &[Group]) -> Vec<(String, Figure)> {
    let axes = &sweep.variant_axes;
    let multi = multi_valued(sweep);
    let (ri, ci) = match multi.as_slice() {
        [] => return Vec::new(),
        [a] => (None, *a),
        [a, b, ..] => (Some(*a), *b),
    };
    let label_of = |p: &VariantAxis| p.column().trim_start_matches("plant.").to_string();
    let xs: Vec<String> = axes[ci].values.iter().map(VariantAxis::cell).collect();
    let ys: Vec<Option<String>> = match ri {
        Some(r) => axes[r]
            .values
            .iter()
            .map(|v| Some(VariantAxis::cell(v)))
            .collect(),
        None => vec![None],
    };
    let mut figures = Vec::new();
    for metric in &sweep.plot_metrics {
        let (label, scale) = metric_label(metric);
        let mut grids = Vec::new();
        let limit_metric = is_limit_metric(metric);
        for key in series(sweep, groups) {
            let has_limits = sweep
                .scenarios
                .iter()
                .any(|sc| sc.scenario.name == key.scenario && sc.scenario.limits.is_some());
            if limit_metric && !has_limits {
                // Nothing to violate: no panel of zeros.
                continue;
            }
            let mut grid = Vec::new();
            for y in &ys {
                let mut row = Vec::new();
                for x in &xs {
                    let v = groups
                        .iter()
                        .filter(|g| key.holds(g))
                        .find(|g| {
                            g.variant[ci].1 == *x
                                && ri.zip(y.as_ref()).is_none_or(|(r, y)| g.variant[r].1 == *y)
                        })
                        .and_then(|g| g.mean_of(metric))
                        .map_or(f64::NAN, |v| v * scale);
                    row.push(v);
                }
                grid.push(row);
            }
            grids.push((
                key.scenario.clone(),
                format!("{}: {}", key.scenario, series_label(sweep, &key)),
                grid,
            ));
        }
        // One colour scale per scenario: its controllers side by side compare cell by cell.
        let range_of = |scenario: &str| {
            grids
                .iter()
                .filter(|(s, _, _)| s == scenario)
                .flat_map(|(_, _, g)| g.iter().flatten())
                .copied()
                .filter(|v| v.is_finite())
                .fold(None, |r: Option<(f64, f64)>, v| {
                    Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
                })
        };
        let ranges: Vec<Option<(f64, f64)>> = grids.iter().map(|(s, _, _)| range_of(s)).collect();
        let panels: Vec<Panel> = grids
            .into_iter()
            .zip(ranges)
            .map(|((_, title, grid), range)| {
                let mut p = Panel::heatmap(
                    xs.clone(),
                    ys.iter().map(|y| y.clone().unwrap_or_default()).collect(),
                    grid,
                    label.clone(),
                )
                .title(title)
                .x_label(label_of(&axes[ci]))
                .y_label(ri.map_or_else(String::new, |r| label_of(&axes[r])));
                if let Some(r) = range {
                    p = p.color_range(r);
                }
                p
            })
            .collect();
        if panels.is_empty() {
            continue;
        }
        let columns = panels.len().clamp(1, 2);
        let seeds = match &sweep.seeds {
            Some(s) if s.len() > 1 => format!(", mean of {} seeds", s.len()),
            _ => String::new(),
        };
        figures.push((
            format!("robustness_{metric}"),
            Figure::new(panels)
                .columns(columns)
                .title(format!("{label}: {}{seeds}", sweep.name)),
        ));
    }
    figures
}

/// The rows' and the columns' axes of a markdown table over the scenario axes: the first two
/// multi-valued ones (None without any).
fn table_axes(sweep: &Sweep) -> Option<(usize, Option<usize>)> {
    match multi_valued(sweep).as_slice() {
        [] => None,
        [a] => Some((*a, None)),
        [a, b, ..] => Some((*a, Some(*b))),
    }
}

/// Writes a table's header (rows' axis \ columns' axis, then the column cells) and returns
/// the column cells (one empty cell without a columns' axis).
fn table_head(s: &mut String, axes: &[VariantAxis], ri: usize, ci: Option<usize>) -> Vec<String> {
    let cols: Vec<String> = match ci {
        Some(c) => axes[c].values.iter().map(VariantAxis::cell).collect(),
        None => vec![String::new()],
    };
    s.push_str(&format!(
        "| {} \\ {} | {} |\n|---|{}\n",
        axes[ri].column(),
        ci.map_or_else(String::new, |c| axes[c].column()),
        cols.join(" | "),
        "---|".repeat(cols.len())
    ));
    cols
}

/// A metric over the first two multi-valued scenario axes as markdown tables (the mean over
/// the seeds, in the metric's display unit), one per series of `scenario` (rows: the first
/// axis, columns: the second, as [`boundaries_markdown`]).
pub fn metric_markdown(sweep: &Sweep, groups: &[Group], metric: &str, scenario: &str) -> String {
    let mut s = String::new();
    let axes = &sweep.variant_axes;
    let Some((ri, ci)) = table_axes(sweep) else {
        return s;
    };
    let (label, scale) = metric_label(metric);
    for key in series(sweep, groups)
        .into_iter()
        .filter(|k| k.scenario == scenario)
    {
        s.push_str(&format!(
            "\n*{}, {}: {label}*\n\n",
            key.scenario,
            series_label(sweep, &key)
        ));
        let cols = table_head(&mut s, axes, ri, ci);
        for rv in &axes[ri].values {
            let r = VariantAxis::cell(rv);
            let mut line = format!("| {r} |");
            for c in &cols {
                let v = groups
                    .iter()
                    .filter(|g| key.holds(g))
                    .find(|g| g.variant[ri].1 == r && ci.is_none_or(|ci| g.variant[ci].1 == *c))
                    .and_then(|g| g.mean_of(metric));
                line.push_str(&format!(" {} |", fmt_value(v.map(|v| v * scale))));
            }
            s.push_str(&line);
            s.push('\n');
        }
    }
    s
}
