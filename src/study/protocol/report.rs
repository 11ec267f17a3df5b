//! What the protocol writes: `trials.csv`, `best.toml`, the Pareto front and its figure, the
//! summary table.

use std::fmt::Write as _;
use std::path::Path;

use super::{MAX_VIOLATION_RAD, Outcome, TRIAL_SEEDS, Trial};
use crate::control::registry::lookup;
use crate::report::plot::{Figure, GREY, LineStyle, Marker, Panel, RefLine, Series, render_png};
use crate::study::figures::kind_colour;

fn num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        crate::settings::cell_number(v)
    }
}

/// A search's `trials.csv`: one row per trial, the searched numbers as Rust prints them, the
/// scores with fixed digits, so the same search gives the same bytes.
pub fn trials_csv(s: &Outcome) -> String {
    let mut out = String::from("trial,generation,");
    for d in &s.dims {
        out.push_str(d);
        out.push(',');
    }
    out.push_str(
        "iae_rad_s,violation_rad,overshoot_rad,saturated_share,fallback_share,admissible,objective,reason\n",
    );
    for t in &s.trials {
        let _ = write!(out, "{},{},", t.index, t.generation);
        for v in &t.values {
            let _ = write!(out, "{},", num(*v));
        }
        let fixed = |v: f64, d: usize| {
            if v.is_finite() {
                format!("{v:.d$e}")
            } else if v.is_nan() {
                String::new()
            } else {
                "inf".into()
            }
        };
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},\"{}\"",
            fixed(t.iae_rad_s, 6),
            fixed(t.violation_rad, 4),
            fixed(t.overshoot_rad, 4),
            fixed(t.saturated_share, 4),
            fixed(t.fallback_share, 4),
            t.admissible,
            fixed(t.objective, 6),
            t.reason.replace('"', "'")
        );
    }
    out
}

/// The settings a search chose, as a TOML table to paste into a `[[controller]]` table or to
/// give as `--set` values.
pub fn best_toml(s: &Outcome) -> String {
    let mut out = format!(
        "# `ankle-mppi tune`: controller '{}' ({}) on the '{}' profile, {} trials; {}.\n",
        s.controller,
        s.kind,
        s.profile,
        s.trials.len(),
        match s.best {
            Some(i) => format!("trial {i}, the least IAE of the admissible ones"),
            None => format!(
                "no trial admissible: trial {}, the least penalised objective",
                s.chosen
            ),
        }
    );
    out.push_str("[[controller]]\n");
    let _ = writeln!(out, "kind = \"{}\"", s.kind);
    let _ = writeln!(out, "name = \"{}\"", s.controller);
    for (k, v) in &s.settings {
        let _ = writeln!(out, "{k} = {v}");
    }
    out
}

/// The Pareto front of IAE against worst violation: the trials no other trial beats in both
/// (finite ones), by IAE.
pub fn pareto(trials: &[Trial]) -> Vec<usize> {
    let ok: Vec<&Trial> = trials
        .iter()
        .filter(|t| t.iae_rad_s.is_finite() && t.violation_rad.is_finite())
        .collect();
    let mut front: Vec<&Trial> = ok
        .iter()
        .copied()
        .filter(|t| {
            !ok.iter().any(|o| {
                o.iae_rad_s <= t.iae_rad_s
                    && o.violation_rad <= t.violation_rad
                    && (o.iae_rad_s < t.iae_rad_s || o.violation_rad < t.violation_rad)
            })
        })
        .collect();
    front.sort_by(|a, b| a.iae_rad_s.total_cmp(&b.iae_rad_s));
    front.iter().map(|t| t.index).collect()
}

/// The Pareto figure of one profile: a panel per controller, IAE against the worst violation,
/// admissible trials in the controller's colour, the rest grey, the front as a line, the chosen
/// trial as a square and the start as a triangle, the 5 mrad bound dashed red.
///
/// # Errors
/// A failed write.
pub fn pareto_png(searches: &[&Outcome], path: &Path) -> anyhow::Result<()> {
    let panels: Vec<Panel> = searches
        .iter()
        .map(|s| {
            let colour = lookup(s.kind).map_or(GREY, kind_colour);
            let finite: Vec<&Trial> = s
                .trials
                .iter()
                .filter(|t| t.iae_rad_s.is_finite() && t.violation_rad.is_finite())
                .collect();
            let points = |pick: &dyn Fn(&Trial) -> bool| -> (Vec<f64>, Vec<f64>) {
                finite
                    .iter()
                    .filter(|t| pick(t))
                    .map(|t| (t.iae_rad_s, t.violation_rad * 1e3))
                    .unzip()
            };
            let (ax, ay) = points(&|t| t.admissible);
            let (nx, ny) = points(&|t| !t.admissible);
            let front = pareto(&s.trials);
            let (fx, fy): (Vec<f64>, Vec<f64>) = front
                .iter()
                .map(|&i| (s.trials[i].iae_rad_s, s.trials[i].violation_rad * 1e3))
                .unzip();
            let mut series = vec![
                Series::new(
                    "not admissible",
                    nx,
                    ny,
                    LineStyle::solid(GREY, 0).with_marker(Marker::Circle),
                ),
                Series::new(
                    "admissible",
                    ax,
                    ay,
                    LineStyle::solid(colour, 0).with_marker(Marker::Circle),
                ),
                Series::new("Pareto front", fx, fy, LineStyle::dashed(colour, 1)),
            ];
            let start = &s.trials[0];
            if start.iae_rad_s.is_finite() && start.violation_rad.is_finite() {
                series.push(Series::new(
                    "start",
                    vec![start.iae_rad_s],
                    vec![start.violation_rad * 1e3],
                    LineStyle::solid(crate::report::plot::BLACK, 0).with_marker(Marker::Triangle),
                ));
            }
            {
                let t = &s.trials[s.chosen];
                series.push(Series::new(
                    "chosen",
                    vec![t.iae_rad_s],
                    vec![t.violation_rad * 1e3],
                    LineStyle::solid(crate::report::plot::BLACK, 0).with_marker(Marker::Square),
                ));
            }
            series.retain(|s| !s.x.is_empty());
            Panel::lines(series)
                .title(format!(
                    "{} ({} of {} admissible)",
                    s.controller,
                    s.trials.iter().filter(|t| t.admissible).count(),
                    s.trials.len()
                ))
                .x_label("IAE, 3 steps [rad s]")
                .y_label("worst violation [mrad]")
                .log_x()
                .h_line(RefLine::new(
                    MAX_VIOLATION_RAD * 1e3,
                    "5 mrad bound",
                    LineStyle::JOINT_LIMIT,
                ))
        })
        .collect();
    let profile = searches.first().map_or("", |s| s.profile.as_str());
    let fig = Figure::new(panels)
        .columns(3)
        .panel_size((560, 400))
        .title(format!(
            "One tuning protocol, '{profile}' profile: IAE against worst limit violation per trial"
        ));
    render_png(&fig, path)?;
    Ok(())
}

/// The summary table of searches, markdown.
pub fn markdown(searches: &[Outcome]) -> String {
    let mut out = String::from(
        "| profile | controller | trials | seeds per step | admissible | start IAE [rad s] | start admissible | chosen IAE [rad s] | its violation [mrad] | its overshoot [mrad] | its saturation [%] | settings chosen |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for s in searches {
        let start = &s.trials[0];
        let admissible = s.trials.iter().filter(|t| t.admissible).count();
        let t = &s.trials[s.chosen];
        let iae = if s.best.is_some() {
            format!("{:.4e}", t.iae_rad_s)
        } else {
            format!("{:.4e} (none admissible: {})", t.iae_rad_s, t.reason)
        };
        let v = format!("{:.2}", t.violation_rad * 1e3);
        let o = format!("{:.2}", t.overshoot_rad * 1e3);
        let sat = format!("{:.1}", t.saturated_share * 100.0);
        let settings: Vec<String> = s.settings.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {iae} | {v} | {o} | {sat} | {} |",
            s.profile,
            s.controller,
            s.trials.len(),
            if s.seeds == TRIAL_SEEDS {
                TRIAL_SEEDS.to_string()
            } else {
                format!("{} (the seed changed nothing)", s.seeds)
            },
            admissible,
            if start.iae_rad_s.is_finite() {
                format!("{:.4e}", start.iae_rad_s)
            } else {
                "failed".into()
            },
            if start.admissible {
                "yes".to_string()
            } else {
                format!("no ({})", start.reason)
            },
            settings.join(", ")
        );
    }
    out
}
