//! Paper-style figures from plain data: line panels (time responses, with an optional zoom
//! inset), histograms (the compute-time distribution of Fig. 8), log-log panels (scaling of the
//! tick time with N and T) and annotated heatmaps (parameter sweeps), rendered to PNG.
//!
//! The module knows nothing about controllers: a [`Figure`] is a grid of [`Panel`]s, a panel
//! holds [`Series`] (or histogram or heatmap data) and reference lines, and [`render_png`]
//! writes the picture atomically. The paper's colours are constants: MPPI blue, PD orange,
//! desired black dashed, joint limit red dashed ([`LineStyle::MPPI`] and its siblings).
//!
//! Rendering is our own small rasteriser over an RGB buffer at twice the output resolution,
//! averaged down (2x2 supersampling gives anti-aliased lines); plotters only rasterises glyphs of
//! the embedded DejaVu Sans (so output is identical on every machine, no system fonts) and
//! encodes the PNG. Line data are clipped to the axes and decimated to the first, lowest,
//! highest and last point of each pixel column, so a 10 s run at 1 kHz draws as fast as a short
//! one and looks the same as the full polyline. Non-finite values break a line.
//!
//! ```
//! use ankle_mppi::report::plot::{render_png, Figure, LineStyle, Panel, RefLine, Series, Zoom};
//! let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
//! let pitch: Vec<f64> = t.iter().map(|&t| if t < 8.0 { 0.0 } else { 0.3 }).collect();
//! let panel = Panel::lines(vec![Series::new("desired", t.clone(), pitch, LineStyle::DESIRED)])
//!     .title("(a) Pitch")
//!     .x_label("time [s]")
//!     .y_label("pitch [rad]")
//!     .h_line(RefLine::new(0.35, "joint limit", LineStyle::JOINT_LIMIT))
//!     .zoom(Zoom::new((7.9, 8.4)));
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("step.png");
//! render_png(&Figure::new(vec![panel]), &path).unwrap();
//! # assert!(std::fs::read(&path).unwrap().starts_with(b"\x89PNG"));
//! ```
//!
//! The renderer's parts, one file each: [`Figure`] and its [`Panel`]s (`figure`), colours and
//! [`LineStyle`] (`style`), [`PlotError`] (`error`) and the checks before drawing
//! (`validate`), the embedded font and its metrics (`font`), the supersampled canvas, its fill
//! primitives and the rendered [`Image`] (`canvas`), text on the canvas (`text`), scales, ticks
//! and ranges (`ticks`), series clipping and decimation (`clip`), where ink is (`occupancy`),
//! a panel's layout, grid and frame (`axes`), curves and reference lines in a frame (`curves`),
//! line panels (`lines`), the zoom inset (`inset`), the legend (`legend`), histograms
//! (`histogram`), heatmaps and viridis (`heatmap`); this file puts a figure's panels on one
//! canvas. No file imports one that imports it back.
//!
//! Why not plotters' own chart layer ([`ChartBuilder`](plotters::chart::ChartBuilder), its
//! mesh, `LineSeries`, log ranges)? With the features this crate enables (`bitmap_backend`,
//! `bitmap_encoder`, `ab_glyph`) the chart builder and log coordinates compile but
//! `LineSeries`, histograms and colour maps do not, and enabling them would still leave most of
//! this module to write: plotters has no heatmap with a colour bar, no zoom inset with
//! connectors, only fixed legend positions (none placed where it covers the least data), and
//! no decimation of a 10,000-point series. Its bitmap rasteriser works in whole pixels and
//! anti-aliases only 1-px lines, so wide solid and dashed curves would come out jagged where
//! this canvas supersamples everything 2x2. Tick labels with a real minus sign, `×10ⁿ`
//! notation and labelled 2 and 5 on short log axes would need custom formatters and layout code
//! either way, and a port would change every figure's pixels. So the hand-written renderer is
//! kept: plotters rasterises the glyphs and encodes the PNG, and the rest stays plain code
//! (about 2,400 lines without tests) whose output is tested pixel by pixel.

mod axes;
mod canvas;
mod clip;
mod curves;
#[cfg(test)]
mod demo;
mod error;
mod figure;
mod font;
mod heatmap;
mod histogram;
mod inset;
mod legend;
mod lines;
mod occupancy;
mod style;
#[cfg(test)]
mod testutil;
mod text;
mod ticks;
mod validate;

use std::io;
use std::path::Path;

use plotters::backend::{BitMapBackend, DrawingBackend};
pub use plotters::style::RGBColor;

pub use canvas::Image;
pub use error::PlotError;
pub use figure::{
    Band, Figure, InsetCorner, LegendPosition, Panel, PanelKind, RefLine, Series, Zoom,
};
pub use font::embedded_font;
pub use style::{BLACK, GREEN, GREY, LIMIT_RED, LineStyle, MPPI_BLUE, Marker, PD_ORANGE, PURPLE};

use crate::report::output;
use canvas::{Canvas, Rect};
use font::{font_metrics, font_scale, title_height};
use heatmap::draw_heatmap_panel;
use histogram::draw_histogram_panel;
use lines::draw_lines_panel;
use text::{HAlign, Sizes, TextFont, VAlign};
use validate::validate;

/// Renders `fig` and writes it to `path` as PNG, atomically: the picture is encoded to a
/// temporary `*.tmp.png` beside `path` and renamed over it, so `path` is never half written.
///
/// # Errors
/// [`PlotError`] for invalid figure data (nothing is written) or a failed write.
pub fn render_png(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    let image = render_rgb(fig)?;
    output::write_atomic_via_path(path, ".tmp.png", |temp| {
        let size = (image.width, image.height);
        let mut backend = BitMapBackend::new(temp, size);
        backend
            .blit_bitmap((0, 0), size, &image.rgb)
            .map_err(|e| io::Error::other(e.to_string()))?;
        backend
            .present()
            .map_err(|e| io::Error::other(e.to_string()))
    })?;
    Ok(())
}

/// Renders `fig` into memory.
///
/// # Errors
/// [`PlotError`] for invalid figure data.
pub fn render_rgb(fig: &Figure) -> Result<Image, PlotError> {
    validate(fig)?;
    let metrics = font_metrics()?;
    let (width, height) = fig.pixel_size();
    let mut canvas = Canvas::new(width, height, metrics);
    let fs = font_scale(fig.panel_size);
    let sizes = Sizes::new(fs);
    let top = if let Some(title) = &fig.title {
        canvas.text(
            title,
            (f64::from(width) / 2.0, 12.0 * fs),
            TextFont::new(sizes.figure_title, BLACK),
            (HAlign::Center, VAlign::Top),
        );
        f64::from(title_height(fs))
    } else {
        0.0
    };
    let (pw, ph) = (f64::from(fig.panel_size.0), f64::from(fig.panel_size.1));
    for (i, panel) in fig.panels.iter().enumerate() {
        let (row, col) = (i / fig.columns, i % fig.columns);
        let cell = Rect::new(
            col as f64 * pw,
            top + row as f64 * ph,
            (col + 1) as f64 * pw,
            top + (row + 1) as f64 * ph,
        );
        draw_panel(&mut canvas, panel, cell, &sizes);
    }
    Ok(canvas.into_image())
}

fn draw_panel(canvas: &mut Canvas, panel: &Panel, cell: Rect, sizes: &Sizes) {
    match &panel.kind {
        PanelKind::Lines { series } => draw_lines_panel(canvas, panel, series, cell, sizes),
        PanelKind::Histogram {
            values,
            bins,
            color,
            label,
        } => draw_histogram_panel(canvas, panel, (values, *bins, *color, label), cell, sizes),
        PanelKind::Heatmap {
            x_labels,
            y_labels,
            values,
            colorbar_label,
        } => draw_heatmap_panel(
            canvas,
            panel,
            (x_labels, y_labels, values, colorbar_label),
            cell,
            sizes,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::testutil::{lines_panel, png_size, uniform};
    use super::*;
    use crate::report::output::OutputError;

    #[test]
    fn each_panel_kind_renders_a_png_of_the_expected_size() {
        let dir = tempfile::tempdir().unwrap();
        let histogram = Panel::histogram(uniform(1000, 7), 30)
            .title("(b) Histogram")
            .x_label("time [ms]")
            .v_line(RefLine::new(1.0, "1 ms", LineStyle::JOINT_LIMIT));
        let heatmap = Panel::heatmap(
            vec!["50".into(), "100".into(), "200".into()],
            vec!["T = 3".into(), "T = 10".into()],
            vec![vec![0.1, 0.2, 0.3], vec![0.4, f64::NAN, 0.6]],
            "RMSE [rad]",
        )
        .title("(c) Heatmap")
        .x_label("rollouts N");
        let log = Panel::lines(vec![Series::new(
            "T = 3",
            vec![10.0, 100.0, 1000.0],
            vec![0.01, 0.1, 1.0],
            LineStyle::MPPI.with_marker(Marker::Circle),
        )])
        .log_x()
        .log_y()
        .h_line(RefLine::new(1.0, "budget", LineStyle::DESIRED));
        let cases = [
            ("lines", Figure::new(vec![lines_panel()]), (800, 500)),
            (
                "zoom",
                Figure::new(vec![lines_panel().zoom(Zoom::new((2.0, 3.0)))]).panel_size((640, 400)),
                (640, 400),
            ),
            ("histogram", Figure::new(vec![histogram]), (800, 500)),
            ("heatmap", Figure::new(vec![heatmap]), (800, 500)),
            (
                "log",
                Figure::new(vec![log]).title("Log-log"),
                (800, 500 + title_height(1.0)),
            ),
        ];
        for (name, fig, size) in cases {
            let path = dir.path().join(format!("{name}.png"));
            render_png(&fig, &path).unwrap();
            assert_eq!(png_size(&std::fs::read(&path).unwrap()), size, "{name}");
            assert_eq!(fig.pixel_size(), size, "{name}");
        }
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 5, "no temporary files left: {names:?}");
    }

    #[test]
    fn every_inset_corner_and_legend_position_renders_deterministically() {
        let corners = [
            InsetCorner::Best,
            InsetCorner::UpperLeft,
            InsetCorner::UpperRight,
            InsetCorner::LowerLeft,
            InsetCorner::LowerRight,
        ];
        let legends = [
            LegendPosition::Best,
            LegendPosition::UpperRight,
            LegendPosition::UpperLeft,
            LegendPosition::LowerRight,
            LegendPosition::LowerLeft,
            LegendPosition::Hidden,
        ];
        let panels: Vec<Panel> = corners
            .iter()
            .zip(legends.iter().cycle())
            .map(|(&c, &l)| {
                lines_panel()
                    .zoom(Zoom::new((2.0, 3.0)).corner(c))
                    .legend(l)
            })
            .chain([lines_panel().zoom(Zoom::new((20.0, 30.0)).y_range((5.0, 6.0)))])
            .collect();
        let fig = Figure::new(panels).columns(3).panel_size((480, 300));
        let first = render_rgb(&fig).unwrap();
        assert_eq!(first, render_rgb(&fig).unwrap());
    }

    #[test]
    fn grid_layout_is_columns_by_rows() {
        let fig =
            Figure::new(vec![lines_panel(), lines_panel(), lines_panel()]).panel_size((400, 300));
        let img = render_rgb(&fig).unwrap();
        assert_eq!((img.width, img.height), (800, 600));
        let fig = fig.columns(3);
        assert_eq!(fig.pixel_size(), (1200, 300));
    }

    #[test]
    fn unwritable_path_is_an_output_error_and_keeps_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let blocker = dir.path().join("not-a-dir");
        std::fs::write(&blocker, b"").unwrap();
        let err =
            render_png(&Figure::new(vec![lines_panel()]), &blocker.join("fig.png")).unwrap_err();
        assert!(
            matches!(err, PlotError::Output(OutputError::CreateDir { .. })),
            "{err:?}"
        );

        // A directory squatting on the target: the rename fails, the temp file is removed.
        let squat = dir.path().join("fig.png");
        std::fs::create_dir(&squat).unwrap();
        std::fs::write(squat.join("x"), b"").unwrap();
        let err = render_png(&Figure::new(vec![lines_panel()]), &squat).unwrap_err();
        assert!(
            matches!(err, PlotError::Output(OutputError::Write { .. })),
            "{err:?}"
        );
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["fig.png", "not-a-dir"]);
    }
}
