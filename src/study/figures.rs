//! The paper's figures from runs: Figs. 4-7 (joint responses), Fig. 8 (compute time) and
//! Fig. 3 (mapping estimates). Paper colours: desired black dashed, joint limits red dashed,
//! MPPI blue, PD orange; a zoom inset on the event.
//!
//! A response figure layers, from the bottom: each seeded controller's spread over seeds (a
//! translucent band in its colour, [`crate::sim::spread`]), the joint limits, the traces, the
//! desired path. Controllers whose traces of a joint are the same over the plotted span
//! ([`SAME_RAD`](crate::sim::spread::SAME_RAD)) are drawn once, labelled with their names joined by " = " ("PD = PD,
//! clipped ref."), so no line hides another without a word.

use std::path::{Path, PathBuf};

use crate::control::kind::ControllerKind;
use crate::control::registry::ControllerSpec;
use crate::mapping::report::MappingTrace;
use crate::report::plot::{
    Band, Figure, GREEN, GREY, LineStyle, PURPLE, Panel, PlotError, RGBColor, RefLine, Series,
    Zoom, render_png,
};
use crate::sim::experiment::{self, ScenarioRun};
use crate::sim::provenance::RunProvenance;
use crate::sim::reference::ReferenceSpec;
use crate::sim::spread::{SPREAD_QUANTILES, Spread, same_samples, write_band_csv};

const JOINTS: [&str; 2] = ["pitch", "roll"];

/// Colours for controllers beyond the first of each kind, in order (tab10 less blue, orange,
/// red and grey, which mean MPPI, PD, limits and the desired path).
const PALETTE: [RGBColor; 5] = [
    GREEN,
    PURPLE,
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// A kind's own colour (the paper's MPPI blue, PD orange).
pub fn kind_colour(kind: &ControllerKind) -> RGBColor {
    let [r, g, b] = kind.colour;
    RGBColor(r, g, b)
}

/// How figures name controller `c` of a scenario with controllers `all`: by its kind's label
/// ("MPPI") while it is the one controller of its kind and named as the kind, else by its
/// name.
pub fn controller_label(c: &ControllerSpec, all: &[ControllerSpec]) -> String {
    let alone = all.iter().filter(|o| std::ptr::eq(o.kind, c.kind)).count() == 1;
    if alone && c.name == c.kind.kind {
        c.kind.label.to_string()
    } else {
        c.name.clone()
    }
}

/// The line style and legend label of each controller of a run, in its order: the first of a
/// kind in the kind's colour, later ones in the next free palette colour; labelled by
/// [`controller_label`].
pub fn controller_styles(run: &ScenarioRun) -> Vec<(LineStyle, String)> {
    let specs = &run.scenario.controllers;
    let mut used: Vec<RGBColor> = Vec::new();
    let mut palette = PALETTE.into_iter();
    specs
        .iter()
        .map(|c| {
            let own = kind_colour(c.kind);
            let colour = if used.contains(&own) {
                palette.by_ref().find(|p| !used.contains(p)).unwrap_or(GREY)
            } else {
                own
            };
            used.push(colour);
            (LineStyle::solid(colour, 2), controller_label(c, specs))
        })
        .collect()
}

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
        let t0 = &run.traces[0];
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
        for (i, f) in run.scenario.faults.iter().enumerate() {
            let label = if i == 0 { "fault start / end" } else { "" };
            panel = panel
                .v_line(RefLine::new(f.start_s, label, LineStyle::FAULT))
                .v_line(RefLine::new(f.end_s(), "", LineStyle::FAULT));
        }
        if !run.scenario.faults.is_empty() {
            // Room above the data for the legend of six controllers: a fault scenario's
            // traces run flat across the whole view, so no corner of the data is free.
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
        }
        if let Some(l) = &run.scenario.limits {
            // Only the limits that matter in view: a far-away bound would squash the plot.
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
        }
        // No inset on a joint that does not step (its zoom would show nothing new, and a
        // panel of jitter has no empty corner to put it in).
        let still = run
            .reference
            .step_values()
            .is_some_and(|(before, after)| after[k] == before[k]);
        if matches!(run.reference.spec(), ReferenceSpec::Sine { .. })
            && run.scenario.faults.is_empty()
            && let Some(z) = limit_zoom(run, k)
        {
            panel = panel.zoom(z);
        } else if let Some(zoom) = zoom.filter(|_| !still) {
            // The corner that covers the least data (the legend and the zoomed region kept
            // clear): a fixed one hid the roll trace of a pitch-only step.
            let mut z = Zoom::new(zoom);
            // Zoom in y too, on the arrival: +/-12% of the step around the final value, and
            // any limit near it, so overshoot and limit respect can be read.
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
                // A larger overshoot than the band shows (a soft PD on a real robot): widen
                // that side to its peak, so the inset does not cut it off.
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
            panel = panel.zoom(z);
        }
        panels.push(panel);
    }
    Figure::new(panels)
        .columns(2)
        .title(run.scenario.description.clone())
}

/// Fig. 8: MPPI compute time per tick over the run, and its distribution, with the paper's
/// 0.85 ms timeout (labelled as not enforced in an offline run) and the 1 ms budget.
pub fn timing_figure(run: &ScenarioRun, controller: &str) -> Option<Figure> {
    let tr = run.traces.iter().find(|t| t.controller == controller)?;
    let us: Vec<f64> = tr.compute_s.iter().map(|s| s * 1e6).collect();
    let mean = us.iter().sum::<f64>() / us.len().max(1) as f64;
    let lines = |p: Panel, horizontal: bool| {
        let budget = RefLine::new(1000.0, "1 ms budget", LineStyle::JOINT_LIMIT);
        // Offline runs compute every rollout: the line marks where a paced run would cut.
        let timeout = RefLine::new(
            850.0,
            if run.deadline_enforced {
                "0.85 ms timeout"
            } else {
                "0.85 ms timeout (off offline)"
            },
            LineStyle::dashed(crate::report::plot::GREY, 2),
        );
        let mean_line = RefLine::new(mean, format!("mean {mean:.1} us"), LineStyle::DESIRED);
        let paper = RefLine::new(
            617.0,
            "paper's mean, 617 us",
            LineStyle::dashed(crate::report::plot::PURPLE, 2),
        );
        // Over the dense trace of compute times, which would hide them.
        let (budget, timeout, paper, mean_line) = (
            budget.over_data(),
            timeout.over_data(),
            paper.over_data(),
            mean_line.over_data(),
        );
        if horizontal {
            p.h_line(budget)
                .h_line(timeout)
                .h_line(paper)
                .h_line(mean_line)
        } else {
            p.v_line(budget)
                .v_line(timeout)
                .v_line(paper)
                .v_line(mean_line)
        }
    };
    let trace = lines(
        Panel::lines(vec![Series::new(
            "compute time",
            tr.t.clone(),
            us.clone(),
            LineStyle::solid(crate::report::plot::MPPI_BLUE, 1),
        )])
        .title("(a) computation time per tick")
        .x_label("time [s]")
        .y_label("compute time [us]")
        .log_y(),
        true,
    );
    let histogram = lines(
        Panel::histogram(us, 80)
            .title("(b) distribution")
            .x_label("compute time [us]")
            .y_label("ticks")
            .log_x(),
        false,
    );
    Some(
        Figure::new(vec![trace, histogram])
            .columns(2)
            .title(format!(
                "{} compute time per control tick, {} ({} ticks)",
                run.traces
                    .iter()
                    .zip(controller_styles(run))
                    .find(|(t, _)| t.controller == controller)
                    .map_or_else(|| controller.to_string(), |(_, (_, label))| label),
                run.scenario.name,
                tr.len()
            )),
    )
}

/// Fig. 3: joint angles and velocities, MuJoCo's truth against the estimates of the mapping at
/// `index` in the trace.
pub fn mapping_figure(trace: &MappingTrace, index: usize) -> Figure {
    let est = &trace.estimates[index];
    let name = &est.name;
    let mut panels = Vec::new();
    let quantities = [
        ("position", "rad", &trace.q_true, &est.q),
        ("velocity", "rad/s", &trace.q_dot_true, &est.q_dot),
    ];
    let letters = ['a', 'b', 'c', 'd'];
    for (row, (what, unit, truth, est)) in quantities.into_iter().enumerate() {
        for (k, joint) in JOINTS.iter().enumerate() {
            panels.push(
                Panel::lines(vec![
                    Series::new(
                        "ground truth (MuJoCo)",
                        trace.t.clone(),
                        truth.iter().map(|v| v[k]).collect(),
                        LineStyle::TRUTH,
                    ),
                    Series::new(
                        format!("{name} estimate"),
                        trace.t.clone(),
                        est.iter().map(|v| v[k]).collect(),
                        LineStyle::ESTIMATE,
                    ),
                ])
                .title(format!("({}) {joint} joint {what}", letters[row * 2 + k]))
                .x_label("time [s]")
                .y_label(format!("{joint} {what} [{unit}]")),
            );
        }
    }
    Figure::new(panels).columns(2).title(format!(
        "Joint state estimation from measured actuator states: {name} vs MuJoCo"
    ))
}

/// Renders a figure, atomically.
///
/// # Errors
/// [`PlotError`] if it cannot be drawn or written.
pub fn save(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    render_png(fig, path)
}

/// One labelled polyline of the mechanism diagram, projected on (axis `ax`, z).
fn seg(
    series: &mut Vec<Series>,
    ax: usize,
    label: String,
    pts: Vec<nalgebra::Vector3<f64>>,
    color: crate::report::plot::RGBColor,
    dashed: bool,
) {
    let style = if dashed {
        LineStyle::dashed(color, 3)
    } else {
        LineStyle::solid(color, 4)
    };
    let label = if dashed { String::new() } else { label };
    series.push(Series::new(
        label,
        pts.iter().map(|p| p[ax]).collect(),
        pts.iter().map(|p| p[2]).collect(),
        style,
    ));
}

/// A labelled diagram of the mechanism, drawn from the compiled model's geometry: side view
/// (x-z) and rear view (y-z), at rest (solid) and at pitch 0.3, roll 0.2 rad (dashed).
///
/// # Errors
/// If a leg's pose cannot be assembled (it always can at these angles).
pub fn mechanism_figure(
    geometry: &crate::plant::kinematics::AnkleGeometry,
    foot_boxes: &[([f64; 3], [f64; 3])],
) -> Result<Figure, crate::plant::kinematics::KinematicsError> {
    use crate::report::plot::{BLACK, GREEN, GREY, LIMIT_RED, MPPI_BLUE, PD_ORANGE};
    use nalgebra::{Vector2, Vector3};
    let poses = [
        (Vector2::new(0.0, 0.0), false),
        (Vector2::new(0.3, 0.2), true),
    ];
    let mut panels = Vec::new();
    for (view, (ax, ax_label), letter) in [
        ("side view", (0usize, "x (forward) [m]"), 'a'),
        ("rear view", (1usize, "y (left) [m]"), 'b'),
    ] {
        let mut series = Vec::new();
        seg(
            &mut series,
            ax,
            "shank".into(),
            vec![Vector3::new(0.0, 0.0, 0.03), Vector3::new(0.0, 0.0, 0.32)],
            GREY,
            false,
        );
        for (q, dashed) in poses {
            let psi = geometry.inverse(q)?;
            for (i, (name, color)) in [("left", MPPI_BLUE), ("right", PD_ORANGE)]
                .into_iter()
                .enumerate()
            {
                let leg = &geometry.legs[i];
                let tip = geometry.crank_tip(i, psi[i]);
                let ball = geometry.foot_ball(i, q);
                seg(
                    &mut series,
                    ax,
                    format!("{name} crank (motor_{name})"),
                    vec![leg.pivot, tip],
                    color,
                    dashed,
                );
                seg(
                    &mut series,
                    ax,
                    format!("{name} rod"),
                    vec![tip, ball],
                    BLACK,
                    dashed,
                );
            }
            // The foot's boxes (sole, bracket) in this view: their corners at this pose.
            for (b, &(centre, half)) in foot_boxes.iter().enumerate() {
                let (centre, half) = (Vector3::from(centre), Vector3::from(half));
                let corners: Vec<Vector3<f64>> = [
                    (-1.0, -1.0),
                    (1.0, -1.0),
                    (1.0, 1.0),
                    (-1.0, 1.0),
                    (-1.0, -1.0),
                ]
                .iter()
                .map(|&(u, v)| {
                    let mut d = Vector3::zeros();
                    d[ax] = u * half[ax];
                    d[2] = v * half[2];
                    geometry.foot_point(centre + d, q)
                })
                .collect();
                let label = if b == 0 { "foot" } else { "" };
                seg(&mut series, ax, label.into(), corners, GREEN, dashed);
            }
            let balls: Vec<Vector3<f64>> = (0..2).map(|i| geometry.foot_ball(i, q)).collect();
            if !dashed {
                series.push(Series::new(
                    "ball joints on the foot",
                    balls.iter().map(|p| p[ax]).collect(),
                    balls.iter().map(|p| p[2]).collect(),
                    LineStyle::solid(BLACK, 0).with_marker(crate::report::plot::Marker::Square),
                ));
            }
        }
        let pivots: Vec<Vector3<f64>> = geometry.legs.iter().map(|l| l.pivot).collect();
        series.push(Series::new(
            "motor axes",
            pivots.iter().map(|p| p[ax]).collect(),
            pivots.iter().map(|p| p[2]).collect(),
            LineStyle::solid(GREY, 0).with_marker(crate::report::plot::Marker::Circle),
        ));
        seg(
            &mut series,
            ax,
            "ankle centre O (pitch and roll axes)".into(),
            vec![geometry.pitch_anchor, geometry.pitch_anchor],
            LIMIT_RED,
            false,
        );
        if let Some(last) = series.last_mut() {
            last.style =
                LineStyle::solid(LIMIT_RED, 0).with_marker(crate::report::plot::Marker::Circle);
        }
        panels.push(
            Panel::lines(series)
                .title(format!(
                    "({letter}) {view}: at rest (solid), pitch 0.3 and roll 0.2 rad (dashed)"
                ))
                .x_label(ax_label)
                .y_label("z (up) [m]")
                .x_range((-0.16, 0.16))
                .y_range((-0.12, 0.33)),
        );
    }
    Ok(Figure::new(panels)
        .columns(2)
        .panel_size((800, 900))
        .title("The parallel ankle of assets/ankle_fourbar.xml, drawn from the compiled model"))
}

/// Draws [`mechanism_figure`] for a plant's model into `path`.
///
/// # Errors
/// If the model lacks the `sole` geom or the ankle's joints, or the file cannot be written.
pub fn save_mechanism(plant: &crate::plant::Plant, path: &Path) -> anyhow::Result<()> {
    let model = plant.model();
    let geometry = plant.geometry()?;
    let mut boxes = Vec::new();
    for name in ["sole", "ankle_bracket"] {
        let id = model
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, name)
            .ok_or_else(|| anyhow::anyhow!("the model has no geom named '{name}'"))?;
        boxes.push((model.geom_pos()[id], model.geom_size()[id]));
    }
    let fig = mechanism_figure(&geometry, &boxes)?;
    save(&fig, path)?;
    Ok(())
}

/// Writes a scenario's trace, timing, metrics, figures and provenance record into
/// `<root>/<name>/`, with `spread` the bands beneath the response figure's lines and their
/// numbers as `band.csv` ([`write_band_csv`]; none where no controller is banded), as a whole ([`crate::report::folder::replace_folder`]: a failure leaves
/// the earlier folder as it was, and a second writer of the folder is refused); returns the
/// folder and the names of the files written. Fig. 8 (`compute_time.png`) shows the
/// scenario's first controller (MPPI in the paper's). `overrides` are the command line's
/// changes to the scenario file, as given, for `provenance.json`
/// ([`crate::sim::provenance`]).
///
/// # Errors
/// If a file cannot be written, the folder is locked by another process, or it holds files
/// that are not a run's.
pub fn write_scenario_outputs(
    root: &Path,
    run: &ScenarioRun,
    spread: Option<&Spread>,
    overrides: &[String],
) -> anyhow::Result<(PathBuf, Vec<&'static str>)> {
    crate::report::folder::replace_folder(root, &run.scenario.name, |dir| {
        experiment::write_trace_csv(&dir.join("trace.csv"), run)?;
        experiment::write_timing_csv(&dir.join("timing.csv"), run)?;
        experiment::write_metrics_json(&dir.join("metrics.json"), run)?;
        save(&response_figure(run, spread), &dir.join("response.png"))?;
        let banded = spread.filter(|s| !s.bands.is_empty());
        if let Some(s) = banded {
            write_band_csv(&dir.join("band.csv"), s)?;
        }
        let provenance = RunProvenance::new(&run.scenario, &run.inputs, overrides);
        crate::report::output::write_json_atomic(
            &dir.join(crate::report::provenance::FILE),
            &provenance,
        )?;
        let mut written = vec![
            "trace.csv",
            "timing.csv",
            "metrics.json",
            "timing.json",
            "response.png",
            crate::report::provenance::FILE,
        ];
        if banded.is_some() {
            written.push("band.csv");
        }
        let first = run.traces.first().map(|t| t.controller.as_str());
        if let Some(fig) = first.and_then(|c| timing_figure(run, c)) {
            save(&fig, &dir.join("compute_time.png"))?;
            written.push("compute_time.png");
        }
        Ok(written)
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::report::plot::{MPPI_BLUE, PD_ORANGE, PanelKind};
    use crate::sim::scenario::Scenario;

    fn run_of(controllers: &str) -> ScenarioRun {
        let text = format!(
            "name = \"t\"\nduration_s = 1.0\nseed = 1\n[reference]\nkind = \"step\"\n\
             start = [0.0, 0.0]\ntarget = [0.1, 0.1]\ntime_s = 0.5\n{controllers}"
        );
        run_of_text(&text)
    }

    fn run_of_text(text: &str) -> ScenarioRun {
        let (scenario, reference) = Scenario::parse(text, Path::new("t.toml")).unwrap();
        ScenarioRun {
            scenario,
            reference,
            traces: Vec::new(),
            metrics: Vec::new(),
            deadline_enforced: false,
            inputs: crate::sim::provenance::RunInputs {
                scenario_file: "t.toml".into(),
                model: crate::report::provenance::InputFile::of("m.xml", b""),
                weights: None,
                robot: None,
            },
        }
    }

    #[test]
    fn controllers_are_drawn_by_kind_colour_and_told_apart_by_name() {
        let paper = run_of("[[controller]]\nkind = \"mppi\"\n[[controller]]\nkind = \"pd\"\n");
        let styles = controller_styles(&paper);
        assert_eq!(
            styles,
            [
                (LineStyle::MPPI, "MPPI".to_string()),
                (LineStyle::PD, "PD".to_string())
            ],
            "the paper's colours and labels"
        );
        let two = run_of(
            "[[controller]]\nkind = \"mppi\"\nname = \"mppi_l01\"\n\
             [[controller]]\nkind = \"mppi\"\nname = \"mppi_l1\"\n[[controller]]\nkind = \"pd\"\n",
        );
        let styles = controller_styles(&two);
        let labels: Vec<&str> = styles.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["mppi_l01", "mppi_l1", "PD"]);
        let colours: Vec<_> = styles.iter().map(|(s, _)| s.color).collect();
        assert_eq!(colours[0], MPPI_BLUE);
        assert_eq!(colours[2], PD_ORANGE);
        assert!(
            colours[1] != MPPI_BLUE && colours[1] != PD_ORANGE,
            "a second MPPI gets a colour of its own"
        );
    }

    /// The four controllers of the merge tests.
    const FOUR: &str = "[[controller]]\nkind = \"mppi\"\n[[controller]]\nkind = \"pd\"\n\
                        [[controller]]\nkind = \"pd_clip\"\n[[controller]]\nkind = \"pd_cbf\"\n";

    /// `run` with one trace per controller over its duration at 1 kHz: the desired path from
    /// its reference, each joint's `q_true` from `paths[i](t)`.
    fn with_traces(mut run: ScenarioRun, paths: &[&dyn Fn(f64) -> f64]) -> ScenarioRun {
        let n = (run.scenario.duration_s * 1e3).round() as usize;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let desired: Vec<[f64; 2]> = t
            .iter()
            .map(|&t| {
                let q = run.reference.at(t).0;
                [q[0], q[1]]
            })
            .collect();
        run.traces = run
            .scenario
            .controllers
            .iter()
            .zip(paths)
            .map(|(c, f)| crate::sim::trace::Trace {
                controller: c.name.clone(),
                t: t.clone(),
                q_desired: desired.clone(),
                q_true: t.iter().map(|&t| [f(t), f(t)]).collect(),
                ..Default::default()
            })
            .collect();
        run
    }

    fn labels(fig: &Figure, panel: usize) -> Vec<String> {
        match &fig.panels[panel].kind {
            crate::report::plot::PanelKind::Lines { series } => {
                series.iter().map(|s| s.label.clone()).collect()
            }
            other => panic!("not a line panel: {other:?}"),
        }
    }

    #[test]
    fn identical_traces_are_one_line_with_their_labels_joined() {
        let rise = |t: f64| {
            if t < 0.5 {
                0.0
            } else {
                0.1 * (1.0 - (-(t - 0.5) * 40.0).exp())
            }
        };
        let mppi = |t: f64| rise(t) + 1e-3 * (t * 90.0).sin();
        // The PD, the clipped PD bit for bit, the CBF's within rounding (1e-15 rad).
        let cbf = |t: f64| rise(t) + 1e-15;
        let run = with_traces(run_of(FOUR), &[&mppi, &rise, &rise, &cbf]);
        let fig = response_figure(&run, None);
        for panel in 0..2 {
            assert_eq!(
                labels(&fig, panel),
                ["MPPI", "PD = PD, clipped ref. = PD + CBF", "desired"],
                "panel {panel}"
            );
        }
        // The clipped PD 1 urad off in the plotted span: a line of its own.
        let off = |t: f64| rise(t) + if t > 0.7 { 1e-6 } else { 0.0 };
        let run = with_traces(run_of(FOUR), &[&mppi, &rise, &off, &cbf]);
        assert_eq!(
            labels(&response_figure(&run, None), 0),
            ["MPPI", "PD = PD + CBF", "PD, clipped ref.", "desired"]
        );
        // The merged line keeps the first member's style (the PD's orange).
        let PanelKind::Lines { series } = &fig.panels[0].kind else {
            unreachable!()
        };
        assert_eq!(series[1].style, LineStyle::PD);
    }

    #[test]
    fn groups_of_identical_samples_keep_their_order() {
        let a = vec![0.0, 1.0];
        let b = vec![0.0, 2.0];
        let groups = identical_groups(&[a.clone(), b.clone(), a.clone(), b, vec![0.0]]);
        assert_eq!(groups, [vec![0, 2], vec![1, 3], vec![4]]);
        assert_eq!(identical_groups(&[]), Vec::<Vec<usize>>::new());
    }

    /// A 0.25 rad, 0.5 Hz sine from 0.5 s in both joints, limits at +/-0.15 rad.
    const SINE: &str = "name = \"s\"\nduration_s = 3.0\nseed = 1\n[reference]\nkind = \"sine\"\n\
                        offset = [0.0, 0.0]\namplitude = [0.25, 0.25]\nfrequency_hz = [0.5, 0.5]\n\
                        start_s = 0.5\n[limits]\nlower = [-0.15, -0.15]\nupper = [0.15, 0.15]\n\
                        [[controller]]\nkind = \"mppi\"\n[[controller]]\nkind = \"pd\"\n";

    #[test]
    fn the_limits_are_drawn_beneath_the_traces_and_a_sine_zooms_on_its_first_limit() {
        let clipped = |t: f64| {
            let q = if t < 0.5 {
                0.0
            } else {
                0.25 * (std::f64::consts::PI * (t - 0.5)).sin()
            };
            q.clamp(-0.148, 0.148)
        };
        let free = |t: f64| {
            if t < 0.5 {
                0.0
            } else {
                0.25 * (std::f64::consts::PI * (t - 0.5)).sin()
            }
        };
        let run = with_traces(run_of_text(SINE), &[&clipped, &free]);
        let fig = response_figure(&run, None);
        for panel in &fig.panels {
            let limits: Vec<&RefLine> = panel.h_lines.iter().collect();
            assert_eq!(limits.len(), 2, "both limits in view");
            assert!(
                limits
                    .iter()
                    .all(|l| !l.over && l.style == LineStyle::JOINT_LIMIT),
                "joint limits are drawn beneath the traces"
            );
            // The desired path passes 0.15 rad at 0.5 + asin(0.6) / pi = 0.705 s and comes
            // back at 1.295 s: the inset holds that visit, to whole tenths, and the limit.
            let zoom = panel.zoom.as_ref().expect("a sine's inset");
            assert_eq!(zoom.x_range, (0.5, 1.5));
            let (lo, hi) = zoom.y_range.unwrap();
            assert!(lo < 0.148 && 0.15 < hi && hi < 0.25, "{lo}..{hi}");
        }
    }

    #[test]
    fn a_spread_is_a_band_beneath_its_controller_with_the_seeds_in_the_legend() {
        let rise = |t: f64| if t < 0.5 { 0.0 } else { 0.1 };
        let run = with_traces(run_of(FOUR), &[&rise, &rise, &rise, &rise]);
        let n = run.traces[0].t.len();
        let spread = Spread {
            seeds: (1..=10).collect(),
            t: run.traces[0].t.clone(),
            bands: vec![crate::sim::spread::ControllerBand {
                controller: "mppi".into(),
                lo: vec![[-0.01, -0.02]; n],
                hi: vec![[0.01, 0.02]; n],
            }],
        };
        // All four drawn as one line; the band is MPPI's and says so.
        let fig = response_figure(&run, Some(&spread));
        assert_eq!(
            labels(&fig, 0)[0],
            "MPPI = PD = PD, clipped ref. = PD + CBF"
        );
        for (k, panel) in fig.panels.iter().enumerate() {
            assert_eq!(panel.bands.len(), 1);
            let band = &panel.bands[0];
            assert_eq!(band.color, MPPI_BLUE);
            assert_eq!(band.label, "MPPI: 5-95 % over 10 seeds");
            assert_eq!(band.hi[0], [0.01, 0.02][k]);
        }
        assert!(response_figure(&run, None).panels[0].bands.is_empty());
    }
}
