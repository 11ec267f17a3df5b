//! Figs. 4-7: the joint responses, each controller's spread over seeds as a band, identical
//! traces merged, the joint limits under the traces and a zoom inset on the event.

use crate::report::plot::{Band, Figure, LineStyle, Panel, RefLine, Series, Zoom};
use crate::sim::experiment::ScenarioRun;
use crate::sim::reference::ReferenceSpec;
use crate::sim::spread::{SPREAD_QUANTILES, Spread, same_samples};

use super::{JOINTS, controller_styles};

/// The window a response figure shows, and its zoom (none here for a sine, whose whole run is
/// the event: its inset is on a joint's first visit to a limit, [`limit_zoom`]).
fn windows(run: &ScenarioRun) -> ((f64, f64), Option<(f64, f64)>) {
    let end = run.scenario.duration_s;
    let event = run.reference.event_time();
    let view = ((event - 1.0).max(0.0), end);
    // A fault scenario: the view is the fault, from 0.3 s before it to 0.7 s after its end,
    // and needs no inset. Steps: the first 0.5 s after the step. Splines: the arrival at the
    // final value.
    let faults = &run.scenario.faults;
    if let Some(start) = faults.iter().map(|f| f.start_s).reduce(f64::min) {
        let last = faults.iter().map(|f| f.end_s()).fold(start, f64::max);
        return (((start - 0.3).max(0.0), (last + 0.7).min(end)), None);
    }
    let zoom = match run.reference.spec() {
        ReferenceSpec::Sine { .. } => None,
        ReferenceSpec::Step { .. } => Some((event - 0.05, event + 0.45)),
        ReferenceSpec::Spline { .. } => run
            .reference
            .rest_time()
            .map(|rest| (rest - 0.15, rest + 0.35)),
    };
    (view, zoom)
}

/// The zoom of a sine's joint `k` on its first visit to a joint limit: the span over which
/// the desired path is beyond the limit, widened by a quarter of it on each side (out to
/// whole tenths of a second), and in y
/// the limit with 6 % of the path's range on the inside and 4 % beyond (the traces riding on
/// the limit, the desired path leaving through the inset's edge). `None` without limits or
/// where the path stays inside them.
fn limit_zoom(run: &ScenarioRun, k: usize) -> Option<Zoom> {
    let limits = run.scenario.limits.as_ref()?;
    let (lo, hi) = (limits.lower()[k], limits.upper()[k]);
    let t0 = run.traces.first()?;
    let event = run.reference.event_time();
    let beyond = |q: f64| q > hi || q < lo;
    let samples = || t0.t.iter().zip(&t0.q_desired).map(|(t, q)| (*t, q[k]));
    let (enter, q_enter) = samples().find(|&(t, q)| t >= event && beyond(q))?;
    let leave = samples()
        .find(|&(t, q)| t > enter && !beyond(q))
        .map_or(run.scenario.duration_s, |(t, _)| t);
    let bound = if q_enter > hi { hi } else { lo };
    let (d_min, d_max) = samples().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, q)| {
        (a.min(q), b.max(q))
    });
    let span = (d_max - d_min).max(0.01);
    let (inside, outside) = (0.06 * span, 0.04 * span);
    let y = if bound == hi {
        (bound - inside, bound + outside)
    } else {
        (bound - outside, bound + inside)
    };
    // Out to whole tenths of a second, so the inset's few ticks fall on round times; smaller
    // than a step's inset, as a sine leaves less of the panel free.
    let pad = 0.25 * (leave - enter);
    let x = (
        ((enter - pad) * 10.0).floor() / 10.0,
        ((leave + pad) * 10.0).ceil() / 10.0,
    );
    Some(Zoom::new(x).y_range(y).size((0.34, 0.42)))
}

/// Groups the traces `samples` (one joint's, over the plotted span) into runs of the same
/// samples ([`same_samples`]): each group lists its members in order, the groups in order of
/// their first member, every trace in exactly one group.
pub fn identical_groups(samples: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        match groups.iter_mut().find(|g| same_samples(&samples[g[0]], s)) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// The legend row of the bands: `"<controller>: 5-95 % over N seeds"` where one controller
/// is banded, `"bands: 5-95 % over N seeds"` where several are (each in its colour).
fn band_label(spread: &Spread, one: Option<&str>) -> String {
    let what = format!(
        "{:.0}-{:.0} % over {} seeds",
        SPREAD_QUANTILES.0 * 100.0,
        SPREAD_QUANTILES.1 * 100.0,
        spread.seeds.len()
    );
    match one {
        Some(label) => format!("{label}: {what}"),
        None => format!("bands: {what}"),
    }
}

/// Figs. 4-7: pitch and roll against time for every controller of the run, with each banded
/// controller's spread over seeds beneath its line where `spread` is given (module docs).
pub fn response_figure(run: &ScenarioRun, spread: Option<&Spread>) -> Figure {
    let (view, zoom) = windows(run);
    let styles = controller_styles(run);
    let mut panels = Vec::new();
    for (k, joint) in JOINTS.iter().enumerate() {
        let (mut series, bands) = joint_lines(run, &styles, spread, k, view);
        let t0 = &run.traces[0];
        series.push(Series::new(
            "desired",
            t0.t.clone(),
            t0.q_desired.iter().map(|q| q[k]).collect(),
            LineStyle::DESIRED,
        ));
        let mut panel = Panel::lines(series)
            .title(format!("({}) {} joint", ['a', 'b'][k], joint))
            .x_label("time [s]")
            .y_label(format!("{joint} [rad]"))
            .x_range(view);
        if let Some(spread) = spread {
            let one = (bands.len() == 1).then(|| bands[0].1.as_str());
            let label = band_label(spread, one);
            for (i, (band, _)) in bands.into_iter().enumerate() {
                panel = panel.band(if i == 0 {
                    band.label(label.clone())
                } else {
                    band
                });
            }
        }
        panel = with_faults(panel, run, k, view);
        panel = with_limits(panel, run, k);
        panels.push(with_inset(panel, run, k, zoom));
    }
    Figure::new(panels)
        .columns(2)
        .title(run.scenario.description.clone())
}

/// Joint `k`'s traces, one line per group of identical ones ([`identical_groups`]) labelled
/// with their names joined by " = ", and each distinct band of the group's members with its
/// controller's label.
fn joint_lines(
    run: &ScenarioRun,
    styles: &[(LineStyle, String)],
    spread: Option<&Spread>,
    k: usize,
    view: (f64, f64),
) -> (Vec<Series>, Vec<(Band, String)>) {
    let in_view: Vec<Vec<f64>> = run
        .traces
        .iter()
        .map(|tr| {
            tr.t.iter()
                .zip(&tr.q_true)
                .filter(|(t, _)| **t >= view.0 && **t <= view.1)
                .map(|(_, q)| q[k])
                .collect()
        })
        .collect();
    let mut series = Vec::new();
    let mut bands: Vec<(Band, String)> = Vec::new();
    for group in identical_groups(&in_view) {
        let first = group[0];
        let (tr, (style, _)) = (&run.traces[first], &styles[first]);
        let label = group
            .iter()
            .map(|&i| styles[i].1.as_str())
            .collect::<Vec<_>>()
            .join(" = ");
        series.push(Series::new(
            label,
            tr.t.clone(),
            tr.q_true.iter().map(|q| q[k]).collect(),
            *style,
        ));
        // The group's bands, each once (members drawn as one line may still spread
        // differently under other seeds).
        for &i in &group {
            let Some(b) = spread.and_then(|s| s.band(&run.traces[i].controller)) else {
                continue;
            };
            let lo: Vec<f64> = b.lo.iter().map(|q| q[k]).collect();
            let hi: Vec<f64> = b.hi.iter().map(|q| q[k]).collect();
            if bands.iter().any(|(d, _)| d.lo == lo && d.hi == hi) {
                continue;
            }
            let times = spread.map_or_else(Vec::new, |s| s.t.clone());
            bands.push((
                Band::new(times, lo, hi, styles[i].0.color),
                styles[i].1.clone(),
            ));
        }
    }
    (series, bands)
}

/// The faults' start and end as vertical lines, and room above the data for the legend.
fn with_faults(mut panel: Panel, run: &ScenarioRun, k: usize, view: (f64, f64)) -> Panel {
    for (i, f) in run.scenario.faults.iter().enumerate() {
        let label = if i == 0 { "fault start / end" } else { "" };
        panel = panel
            .v_line(RefLine::new(f.start_s, label, LineStyle::FAULT))
            .v_line(RefLine::new(f.end_s(), "", LineStyle::FAULT));
    }
    if run.scenario.faults.is_empty() {
        return panel;
    }
    // Room above the data for the legend of six controllers: a fault scenario's traces run
    // flat across the whole view, so no corner of the data is free.
    let (lo, hi) = run
        .traces
        .iter()
        .flat_map(|tr| {
            tr.t.iter()
                .zip(tr.q_true.iter().zip(&tr.q_desired))
                .filter(|(t, _)| **t >= view.0 && **t <= view.1)
                .flat_map(|(_, (q, d))| [q[k], d[k]])
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo.is_finite() && hi.is_finite() {
        let span = (hi - lo).max(0.01);
        panel = panel.y_range((lo - 0.05 * span, hi + 1.4 * span));
    }
    panel
}

/// The joint limits that matter in view: a far-away bound would squash the plot.
fn with_limits(mut panel: Panel, run: &ScenarioRun, k: usize) -> Panel {
    let Some(l) = &run.scenario.limits else {
        return panel;
    };
    let t0 = &run.traces[0];
    let (lo, hi) = (l.lower()[k], l.upper()[k]);
    let data_min = t0
        .q_desired
        .iter()
        .map(|q| q[k])
        .fold(f64::INFINITY, f64::min);
    let data_max = t0
        .q_desired
        .iter()
        .map(|q| q[k])
        .fold(f64::NEG_INFINITY, f64::max);
    let span = (data_max - data_min).max(0.05);
    let mut label = "joint limit";
    if hi < data_max + 0.5 * span {
        panel = panel.h_line(RefLine::new(hi, label, LineStyle::JOINT_LIMIT));
        label = "";
    }
    if lo > data_min - 0.5 * span {
        panel = panel.h_line(RefLine::new(lo, label, LineStyle::JOINT_LIMIT));
    }
    panel
}

/// The zoom inset: a sine's first visit to a limit, or a step's arrival (none on a joint
/// that does not step: its zoom would show nothing new, and a panel of jitter has no empty
/// corner to put it in).
fn with_inset(panel: Panel, run: &ScenarioRun, k: usize, zoom: Option<(f64, f64)>) -> Panel {
    let still = run
        .reference
        .step_values()
        .is_some_and(|(before, after)| after[k] == before[k]);
    if matches!(run.reference.spec(), ReferenceSpec::Sine { .. })
        && run.scenario.faults.is_empty()
        && let Some(z) = limit_zoom(run, k)
    {
        return panel.zoom(z);
    }
    let Some(zoom) = zoom.filter(|_| !still) else {
        return panel;
    };
    // The corner that covers the least data (the legend and the zoomed region kept clear):
    // a fixed one hid the roll trace of a pitch-only step.
    let mut z = Zoom::new(zoom);
    // Zoom in y too, on the arrival: +/-12% of the step around the final value, and any
    // limit near it, so overshoot and limit respect can be read.
    if let Some((before, after)) = run.reference.step_values() {
        let size = (after[k] - before[k]).abs().max(0.01);
        let (mut lo, mut hi) = (after[k] - 0.12 * size, after[k] + 0.12 * size);
        if let Some(l) = &run.scenario.limits {
            for b in [l.lower()[k], l.upper()[k]] {
                if (b - after[k]).abs() < 0.5 * size {
                    lo = lo.min(b - 0.1 * size);
                    hi = hi.max(b + 0.05 * size);
                }
            }
        }
        // A larger overshoot than the band shows (a soft PD on a real robot): widen that
        // side to its peak, so the inset does not cut it off.
        let up = after[k] >= before[k];
        let peak = run
            .traces
            .iter()
            .flat_map(|tr| {
                tr.t.iter()
                    .zip(&tr.q_true)
                    .filter(|(t, _)| **t >= zoom.0 && **t <= zoom.1)
                    .map(|(_, q)| q[k])
            })
            .fold(after[k], |p, q| if up { p.max(q) } else { p.min(q) });
        if up && peak + 0.03 * size > hi {
            hi = peak + 0.03 * size;
        } else if !up && peak - 0.03 * size < lo {
            lo = peak - 0.03 * size;
        }
        z = z.y_range((lo, hi));
    }
    panel.zoom(z)
}
