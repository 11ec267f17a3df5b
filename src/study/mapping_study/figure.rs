//! The study's figure: Fig. 3 joint-angle RMSE against the measured MPPI tick, one point per
//! network, colour by size, marker by activation, a thin line through each activation's
//! networks in order of size.

use std::path::Path;

use crate::mapping::network::Activation;
use crate::report::plot::{
    Figure, GREEN, GREY, LegendPosition, LineStyle, MPPI_BLUE, Marker, PD_ORANGE, PURPLE, Panel,
    RGBColor, Series, render_png,
};

use super::StudyRow;
use super::measure::NetworkTiming;

/// Colours of the sizes, smallest first (more sizes cycle).
const SIZE_COLOURS: [RGBColor; 4] = [MPPI_BLUE, PD_ORANGE, GREEN, PURPLE];

fn marker(a: Activation) -> Marker {
    match a {
        Activation::Relu => Marker::Circle,
        Activation::Tanh => Marker::Triangle,
    }
}

/// Writes the figure to `path` (atomically). `rows` and `timing` are in the same order.
///
/// # Errors
/// A figure the plotter refuses or a failed write.
pub fn save(rows: &[StudyRow], timing: &[NetworkTiming], path: &Path) -> anyhow::Result<()> {
    let mut sizes: Vec<&[usize]> = Vec::new();
    for r in rows {
        if !sizes.contains(&r.architecture.as_slice()) {
            sizes.push(&r.architecture);
        }
    }
    sizes.sort_by_key(|a| a.iter().product::<usize>());
    let mut series = Vec::new();
    for a in Activation::ALL {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .zip(timing)
            .filter(|(r, _)| r.activation == a)
            .map(|(r, t)| (t.tick_median_us, r.fig3.pos_rmse_rad * 1e3))
            .collect();
        pts.sort_by(|p, q| p.0.total_cmp(&q.0));
        if pts.len() > 1 {
            let style = LineStyle {
                dashed: a == Activation::Tanh,
                ..LineStyle::solid(GREY, 1)
            };
            series.push(Series::new(
                "",
                pts.iter().map(|p| p.0).collect(),
                pts.iter().map(|p| p.1).collect(),
                style,
            ));
        }
    }
    for (r, t) in rows.iter().zip(timing) {
        let size = sizes
            .iter()
            .position(|s| *s == r.architecture.as_slice())
            .unwrap_or(0);
        let style = LineStyle {
            marker: marker(r.activation),
            ..LineStyle::solid(SIZE_COLOURS[size % SIZE_COLOURS.len()], 0)
        };
        let paper = if r.paper { " (paper)" } else { "" };
        series.push(Series::new(
            format!("{}{paper}", r.label),
            vec![t.tick_median_us],
            vec![r.fig3.pos_rmse_rad * 1e3],
            style,
        ));
    }
    let panel = Panel::lines(series)
        .title("Mapping networks: accuracy against MPPI tick time")
        .x_label("MPPI tick, median (us), N 200, T 3, one thread")
        .y_label("Fig. 3 joint-angle RMSE (mrad)")
        .log_x()
        .log_y()
        .legend(LegendPosition::UpperRight);
    render_png(&Figure::new(vec![panel]).panel_size((900, 560)), path)?;
    Ok(())
}
