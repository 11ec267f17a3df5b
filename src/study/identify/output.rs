//! The identification's files, each written atomically (an interrupted run leaves the last
//! complete results): `model.toml` (`[model]`, loadable by an MPPI table's `model_file`, and
//! `[fit]`), `experiments.csv` (every tick of every experiment: reading and command) and
//! `prediction.png` (the readings of a stretch of the torque steps beside the identified and
//! the kinematic model's 20 ms predictions, each restarted from the reading).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::report::output::{write_atomic, write_atomic_with};
use crate::report::plot::{Figure, LineStyle, MPPI_BLUE, PD_ORANGE, Panel, Series, render_png};
use crate::study::identify::dynamic::{predict, torque_history};
use crate::study::identify::{Identification, PREDICTION_TICKS};

/// The model file's name.
pub const MODEL_FILE: &str = "model.toml";
/// The data file's name.
pub const DATA_FILE: &str = "experiments.csv";
/// The figure's name.
pub const FIGURE_FILE: &str = "prediction.png";

/// The text of `model.toml`.
///
/// # Errors
/// A fit report that TOML cannot hold.
pub fn model_toml(id: &Identification) -> anyhow::Result<String> {
    // [model] first, then [fit] (one table each: a map would sort them).
    let mut model = toml::Table::new();
    model.insert(
        "model".into(),
        toml::Value::Table(crate::settings::to_table(&id.model)),
    );
    let mut fit = toml::Table::new();
    fit.insert(
        "fit".into(),
        toml::Value::try_from(&id.fit).context("the [fit] table")?,
    );
    let head = format!(
        "# The actuator-loop model of MPPI's rollouts, identified on '{}' by `ankle-mppi identify`\n\
         # (docs/identify.md). An MPPI table uses it with model_file = \"<this file>\".\n\n",
        id.fit.source
    );
    let model = toml::to_string(&model).context("the [model] table")?;
    let fit = toml::to_string(&fit).context("the [fit] table")?;
    Ok(format!("{head}{model}\n{fit}"))
}

/// Writes the three files into `dir`; returns their paths.
///
/// # Errors
/// A file that cannot be written (the earlier one is then left as it was).
pub fn write(dir: &Path, id: &Identification) -> anyhow::Result<Vec<PathBuf>> {
    let model = dir.join(MODEL_FILE);
    let data = dir.join(DATA_FILE);
    let figure = dir.join(FIGURE_FILE);
    write_atomic_with(&data, |w| write_csv(w, id))?;
    render_png(&prediction_figure(id), &figure)
        .with_context(|| format!("cannot draw {}", figure.display()))?;
    // The model last: its presence says the rest is complete.
    write_atomic(&model, model_toml(id)?.as_bytes())?;
    Ok(vec![model, data, figure])
}

fn write_csv(w: &mut dyn Write, id: &Identification) -> std::io::Result<()> {
    writeln!(
        w,
        "experiment,tick,psi_left_rad,psi_right_rad,psi_dot_left_rad_s,psi_dot_right_rad_s,command_left_nm,command_right_nm"
    )?;
    for rec in [&id.grid, &id.excitation] {
        for k in 0..rec.len() {
            let (p, v, u) = (rec.psi[k], rec.psi_dot[k], rec.command[k]);
            writeln!(
                w,
                "{},{k},{},{},{},{},{},{}",
                rec.name, p[0], p[1], v[0], v[1], u[0], u[1]
            )?;
        }
    }
    Ok(())
}

/// The figure: per motor the reading over 200 ms of the torque steps, and every 20 ms the
/// identified and the kinematic model's prediction from that reading.
pub fn prediction_figure(id: &Identification) -> Figure {
    let rec = &id.excitation;
    let (model, dt, h) = (&id.model, id.dt, PREDICTION_TICKS);
    let (delay, lag) = (model.delay(), model.lag_coefficient(dt));
    let torque = torque_history(model, &rec.command, delay, lag);
    let first = id.step_starts.first().copied().unwrap_or(50).max(50);
    let end = (first + 200).min(rec.len().saturating_sub(h + 2));
    let ms = |k: usize| k as f64 * dt;
    let mut panels = Vec::new();
    for (m, name) in ["(a) left motor", "(b) right motor"]
        .into_iter()
        .enumerate()
    {
        let ticks: Vec<usize> = (first..=end + h).collect();
        let mut series = vec![Series::new(
            "reading",
            ticks.iter().map(|&k| ms(k)).collect(),
            ticks.iter().map(|&k| 1e3 * rec.psi[k][m]).collect(),
            LineStyle::TRUTH,
        )];
        let mut out = vec![[0.0; 2]; h];
        for (i, k) in (first..end).step_by(h).enumerate() {
            predict(
                model,
                rec,
                &torque,
                delay,
                lag,
                dt,
                k,
                rec.psi_dot[k],
                &mut out,
            );
            let x: Vec<f64> = (k..=k + h).map(ms).collect();
            let mut y = vec![1e3 * rec.psi[k][m]];
            y.extend(out.iter().map(|p| 1e3 * p[m]));
            let kin: Vec<f64> = (0..=h)
                .map(|j| 1e3 * (rec.psi[k][m] + rec.psi_dot[k][m] * j as f64 * dt))
                .collect();
            let label = |s: &str| if i == 0 { s.to_string() } else { String::new() };
            series.push(Series::new(
                label("identified model, 20 ms from the reading"),
                x.clone(),
                y,
                LineStyle::solid(MPPI_BLUE, 2),
            ));
            series.push(Series::new(
                label("kinematic model (constant velocity)"),
                x,
                kin,
                LineStyle::dashed(PD_ORANGE, 2),
            ));
        }
        panels.push(
            Panel::lines(series)
                .title(name)
                .x_label("time in the excitation [s]")
                .y_label("motor angle reading [mrad]"),
        );
    }
    Figure::new(panels).columns(1).title(format!(
        "'{}': readings, 20 ms predictions (D = {}, {})",
        id.fit.source,
        model.delay_ticks,
        model
            .bandwidth_hz
            .map_or("no lag".to_string(), |f| format!("{f:.0} Hz lag"))
    ))
}
