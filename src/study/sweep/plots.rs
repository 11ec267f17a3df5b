//! The sweep's figures: heatmaps over two swept axes, or lines over one.

use std::path::{Path, PathBuf};

use crate::control::registry::ControllerSpec;
use crate::report::plot::{
    Figure, LegendPosition, LineStyle, Marker, Panel, RGBColor, RefLine, Series,
};
use crate::study::figures::{controller_label, kind_colour};

use super::axes::Axis;
use super::file::Sweep;
use super::plant_axes::robustness_figures;
use super::rows::stat_columns;
use super::summary::Group;
use crate::settings::Value;

/// A metric's plot label and the factor to its display unit (rad -> mrad, s -> ms).
pub fn metric_label(metric: &str) -> (String, f64) {
    let named = match metric {
        "vibration_rad" => Some("vibration, high-pass RMS [mrad]"),
        "settling_final_s" => Some("settling to the final value [ms]"),
        "max_violation_rad" => Some("limit violation, max [mrad]"),
        "steady_state_error_feasible_rad" => Some("steady error vs clipped ref. [mrad]"),
        _ => None,
    };
    if let Some(label) = named {
        let scale = if metric.ends_with("_rad") || metric.ends_with("_s") {
            1e3
        } else {
            1.0
        };
        return (label.to_string(), scale);
    }
    let pretty = |base: &str| base.replace('_', " ");
    if let Some(q) = metric.strip_prefix("compute_ms_") {
        return (format!("compute time per tick, {q} [ms]"), 1.0);
    }
    if let Some(base) = metric.strip_suffix("_rad_s") {
        (format!("{} [rad/s]", pretty(base)), 1.0)
    } else if let Some(base) = metric.strip_suffix("_rad") {
        (format!("{} [mrad]", pretty(base)), 1e3)
    } else if let Some(base) = metric.strip_suffix("_ms") {
        (format!("{} [ms]", pretty(base)), 1.0)
    } else if let Some(base) = metric.strip_suffix("_s") {
        (format!("{} [ms]", pretty(base)), 1e3)
    } else if let Some(base) = metric.strip_suffix("_m") {
        (format!("{} [m]", pretty(base)), 1.0)
    } else {
        (pretty(metric), 1.0)
    }
}

/// Whether a metric measures the limits (a violation, the time beyond them): a scenario
/// without limits gets no panel of zeros for it.
pub(super) fn is_limit_metric(metric: &str) -> bool {
    metric.contains("violation") || metric.contains("beyond_limit")
}

/// A value for a title, three significant digits; below 1e-3 (in the figure's unit, mrad or
/// ms: below what the data resolve) it is 0, not noise such as "2.08e-11".
pub(super) fn fmt_value(v: Option<f64>) -> String {
    match v {
        None => "none".into(),
        Some(v) if v == 0.0 || !v.is_finite() => format!("{v}"),
        Some(v) if v.abs() < 1e-3 => "0".into(),
        Some(v) if v.abs() >= 1e5 => format!("{v:.2e}"),
        Some(v) => {
            let decimals = (2 - v.abs().log10().floor() as i32).max(0) as usize;
            format!("{v:.decimals$}")
        }
    }
}

/// Writes one PNG per plot metric, `<metric>.png`, the figures of [`plot_figures`] and
/// [`robustness_figures`], then removes every other figure of a sweep's in `dir` (an earlier
/// grid's, or an earlier choice of metrics: a sweep figure's name, [`is_sweep_figure`], not
/// among those just written), so that no figure of another grid stays beside the new CSV.
/// Other files are left alone. Returns the files written.
///
/// # Errors
/// If a figure cannot be rendered or written, or a stale one removed.
pub fn write_plots(sweep: &Sweep, groups: &[Group], dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let mut figures = plot_figures(sweep, groups);
    figures.extend(robustness_figures(sweep, groups));
    for (metric, fig) in figures {
        let path = dir.join(format!("{metric}.png"));
        crate::report::plot::render_png(&fig, &path)?;
        written.push(path);
    }
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if is_sweep_figure(name) && !written.contains(&path) {
            std::fs::remove_file(&path)
                .map_err(|e| anyhow::anyhow!("cannot remove the stale {}: {e}", path.display()))?;
        }
    }
    Ok(written)
}

/// Whether a file name is one [`write_plots`] gives a figure: `<metric>.png` or
/// `robustness_<metric>.png` for a metric of the CSV ([`stat_columns`]).
pub fn is_sweep_figure(name: &str) -> bool {
    name.strip_suffix(".png")
        .map(|stem| stem.strip_prefix("robustness_").unwrap_or(stem))
        .is_some_and(|metric| stat_columns().contains(&metric))
}

/// One figure per plot metric (with the metric's name; none without a swept axis): heatmaps
/// over two swept axes (one panel per scenario and combination of the other swept axes), or
/// a line over the one swept axis, with the first baseline's value (PD in the paper's
/// scenarios) in each panel's title (and as a dashed line on line plots). A categorical axis's values show as their names; a lone swept
/// categorical axis (`sampling`) gets a one-row heatmap, a cell per value, instead of a line.
pub fn plot_figures(sweep: &Sweep, groups: &[Group]) -> Vec<(String, Figure)> {
    let swept = sweep.swept_axes();
    // Over a plant grid the figures are the robustness heatmaps ([`robustness_figures`]).
    if swept.is_empty() || sweep.variant_axes.iter().any(|a| a.values.len() > 1) {
        return Vec::new();
    }
    let (ax, ay) = match sweep.plot_axes {
        Some(p) => p,
        None if swept.len() >= 2 => (swept[0].0, swept[1].0),
        None => (swept[0].0, swept[0].0),
    };
    let values_of = |a: Axis| -> Vec<Value> {
        sweep
            .axes
            .iter()
            .find(|(x, _)| *x == a)
            .map_or_else(Vec::new, |(_, v)| v.clone())
    };
    let (xs, ys) = (values_of(ax), values_of(ay));
    // The other swept axes: one panel per combination.
    let others: Vec<(Axis, Vec<Value>)> = swept
        .iter()
        .filter(|(a, _)| *a != ax && *a != ay)
        .map(|(a, v)| (*a, v.to_vec()))
        .collect();
    let mut combos: Vec<Vec<(Axis, Value)>> = vec![Vec::new()];
    for (a, vs) in &others {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vs.iter().map(move |&v| {
                    let mut c = c.clone();
                    c.push((*a, v));
                    c
                })
            })
            .collect();
    }
    // Legends go by the controllers' names (the kind's label for one named as its kind), in
    // their kind's colour: the swept one, and the first baseline of each scenario.
    let label_of = |c: &ControllerSpec| {
        if c.name == c.kind.kind {
            c.kind.label.to_string()
        } else {
            c.name.clone()
        }
    };
    let colour_of = |c: &ControllerSpec| {
        let [r, g, b] = c.kind.colour;
        crate::report::plot::RGBColor(r, g, b)
    };
    let target_spec = sweep.scenarios.iter().find_map(|sc| {
        sc.scenario
            .controllers
            .iter()
            .find(|c| c.name == sweep.target)
    });
    let target_label = target_spec.map_or_else(|| sweep.target.clone(), label_of);
    let target_colour = target_spec.map_or(crate::report::plot::MPPI_BLUE, colour_of);
    let seeded = target_spec.is_some_and(|c| c.kind.seeded) || sweep.any_robot_draws();
    let seeds_note = match &sweep.seeds {
        Some(s) if s.len() > 1 && seeded => format!(", {} seeds", s.len()),
        _ => String::new(),
    };
    let panels_of = PanelMaker {
        sweep,
        groups,
        ax,
        ay,
        xs,
        ys,
        target_label,
        target_colour,
        spread: !seeds_note.is_empty(),
    };
    let mut figures = Vec::new();
    for metric in &sweep.plot_metrics {
        let (label, scale) = metric_label(metric);
        let unit = label.rsplit_once('[').map_or_else(String::new, |(_, u)| {
            format!(" {}", u.trim_end_matches(']'))
        });
        let mut panels = Vec::new();
        let limit_metric = is_limit_metric(metric);
        for sc in &sweep.scenarios {
            if limit_metric && sc.scenario.limits.is_none() {
                // Nothing to violate: no panel of zeros.
                continue;
            }
            let name = &sc.scenario.name;
            let baseline = sc
                .scenario
                .controllers
                .iter()
                .find(|c| c.name != sweep.target);
            let pd = baseline
                .and_then(|b| {
                    groups
                        .iter()
                        .find(|g| &g.scenario == name && g.controller == b.name)
                })
                .and_then(|g| g.mean_of(metric))
                .map(|v| v * scale);
            let baseline_label = baseline.map(|b| controller_label(b, &sc.scenario.controllers));
            for combo in &combos {
                let combo_text: Vec<String> = combo
                    .iter()
                    .map(|(a, v)| format!("{} = {}", a.symbol(), a.value_label(v)))
                    .collect();
                let mut title = name.clone();
                if !combo_text.is_empty() {
                    title.push_str(&format!(", {}", combo_text.join(", ")));
                }
                if let Some(b) = &baseline_label {
                    title.push_str(&format!("; {b}: {}{unit}", fmt_value(pd)));
                }
                let what = PanelMetric {
                    scenario: name,
                    combo,
                    metric,
                    scale,
                    label: &label,
                };
                if ax != ay || ax.is_categorical() {
                    panels.push(panels_of.heatmap(&what).title(title));
                } else {
                    let reference = pd
                        .filter(|v| v.is_finite())
                        .zip(baseline)
                        .zip(baseline_label.as_ref())
                        .map(|((pd, b), label)| (pd, b, label.as_str()));
                    panels.push(panels_of.lines(&what, reference).title(title));
                }
            }
        }
        if panels.is_empty() {
            // A limit metric of scenarios without limits.
            continue;
        }
        let columns = panels.len().clamp(1, 3);
        let fig = Figure::new(panels)
            .columns(columns)
            .title(format!("{label}: {}{seeds_note}", sweep.name));
        figures.push((metric.clone(), fig));
    }
    figures
}

/// What one panel of [`plot_figures`] shows: a scenario's metric at a combination of the
/// other swept axes.
struct PanelMetric<'a> {
    scenario: &'a str,
    combo: &'a [(Axis, Value)],
    metric: &'a str,
    scale: f64,
    label: &'a str,
}

/// What every panel of [`plot_figures`] shares: the sweep, its summary, the plotted axes
/// (columns `ax`, rows `ay`; the same axis for lines) and their values, the swept
/// controller's label and colour, and whether to draw the spread over seeds.
struct PanelMaker<'a> {
    sweep: &'a Sweep,
    groups: &'a [Group],
    ax: Axis,
    ay: Axis,
    xs: Vec<Value>,
    ys: Vec<Value>,
    target_label: String,
    target_colour: RGBColor,
    spread: bool,
}

impl PanelMaker<'_> {
    /// The swept controller's groups of `scenario` at the `fixed` axis values.
    fn find(&self, scenario: &str, fixed: &[(Axis, Value)]) -> Vec<&Group> {
        self.groups
            .iter()
            .filter(|g| {
                g.scenario == scenario
                    && g.controller == self.sweep.target
                    && fixed.iter().all(|(a, v)| g.setting(*a) == Some(v))
            })
            .collect()
    }

    /// A heatmap over the two axes (one row per value of the row axis; a lone categorical
    /// axis has no scale for a line, so it gets one row of cells).
    fn heatmap(&self, what: &PanelMetric<'_>) -> Panel {
        let (ax, ay) = (self.ax, self.ay);
        let rows: Vec<Option<Value>> = if ax != ay {
            self.ys.iter().copied().map(Some).collect()
        } else {
            vec![None]
        };
        let mut grid = Vec::new();
        for &y in &rows {
            let mut row = Vec::new();
            for &x in &self.xs {
                let mut fixed = what.combo.to_vec();
                fixed.push((ax, x));
                fixed.extend(y.map(|y| (ay, y)));
                let v = self
                    .find(what.scenario, &fixed)
                    .first()
                    .and_then(|g| g.mean_of(what.metric))
                    .map_or(f64::NAN, |v| v * what.scale);
                row.push(v);
            }
            grid.push(row);
        }
        let (y_labels, y_label) = if ax != ay {
            (
                self.ys.iter().map(|y| ay.value_label(y)).collect(),
                ay.label(),
            )
        } else {
            (vec![self.target_label.clone()], String::new())
        };
        Panel::heatmap(
            self.xs.iter().map(|x| ax.value_label(x)).collect(),
            y_labels,
            grid,
            what.label.to_string(),
        )
        .x_label(ax.label())
        .y_label(y_label)
    }

    /// Lines over the one swept axis: the mean (and with several seeds the mean +/- std),
    /// and the baseline's value `reference` (value, controller, label) as a dashed line.
    fn lines(
        &self,
        what: &PanelMetric<'_>,
        reference: Option<(f64, &ControllerSpec, &str)>,
    ) -> Panel {
        let (ax, colour) = (self.ax, self.target_colour);
        let (mut px, mut py, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &x in &self.xs {
            let mut fixed = what.combo.to_vec();
            fixed.push((ax, x));
            let g = self.find(what.scenario, &fixed);
            let Some(g) = g.first() else { continue };
            let m = g.mean_of(what.metric).map_or(f64::NAN, |v| v * what.scale);
            let s = g.std_of(what.metric).map_or(0.0, |v| v * what.scale);
            px.push(ax.position(&x));
            py.push(m);
            lo.push(m - s);
            hi.push(m + s);
        }
        let mut series = vec![Series::new(
            self.target_label.clone(),
            px.clone(),
            py,
            LineStyle::solid(colour, 2).with_marker(Marker::Circle),
        )];
        if self.spread {
            let spread = LineStyle::dashed(colour, 1);
            series.push(Series::new(
                format!("{} mean +/- std", self.target_label),
                px.clone(),
                lo,
                spread,
            ));
            series.push(Series::new("", px.clone(), hi, spread));
        }
        let mut panel = Panel::lines(series)
            .x_label(ax.label())
            .y_label(what.label.to_string())
            .legend(LegendPosition::Best);
        if let Some((pd, b, label)) = reference {
            panel = panel.h_line(RefLine::new(
                pd,
                label.to_string(),
                LineStyle::dashed(kind_colour(b.kind), 2),
            ));
        }
        let xs: Vec<f64> = self.xs.iter().map(|x| ax.position(x)).collect();
        let positive = xs.iter().all(|&x| x > 0.0);
        let (mn, mx) = xs
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
        if positive && mx / mn >= 10.0 {
            panel = panel.log_x();
        }
        panel
    }
}
