//! The paper's figures from runs: Figs. 4-7 (joint responses), Fig. 8 (compute time) and
//! Fig. 3 (mapping estimates). Paper colours: desired black dashed, joint limits red dashed,
//! MPPI blue, PD orange; a zoom inset on the event.
//!
//! A response figure layers, from the bottom: each seeded controller's spread over seeds (a
//! translucent band in its colour, [`crate::sim::spread`]), the joint limits, the traces, the
//! desired path. Controllers whose traces of a joint are the same over the plotted span
//! ([`SAME_RAD`](crate::sim::spread::SAME_RAD)) are drawn once, labelled with their names joined by " = " ("PD = PD,
//! clipped ref."), so no line hides another without a word.
//!
//! `response.rs` draws Figs. 4-7 and `mechanism.rs` the labelled diagram of the mechanism;
//! this file holds the colours and labels every figure shares, Figs. 3 and 8, and the writing
//! of a scenario's outputs.

use std::path::{Path, PathBuf};

use crate::control::kind::ControllerKind;
use crate::control::registry::ControllerSpec;
use crate::mapping::accuracy::MappingTrace;
use crate::report::plot::{
    Figure, GREEN, GREY, LineStyle, PURPLE, Panel, PlotError, RGBColor, RefLine, Series, render_png,
};
use crate::sim::experiment::{self, ScenarioRun};
use crate::sim::provenance::RunProvenance;
use crate::sim::spread::{Spread, write_band_csv};

mod mechanism;
mod response;

pub use mechanism::{mechanism_figure, save_mechanism};
pub use response::{identical_groups, response_figure};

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
mod tests;
