//! Line panels: axis ranges fitted to the series and bands, bands, reference lines and curves
//! drawn into the axes (clipped, in that order), then the zoom inset and the legend.

use super::axes::{draw_axes, draw_grid, draw_titles, layout};
use super::canvas::{Canvas, Rect};
use super::curves::draw_curves;
use super::figure::{Panel, Series};
use super::inset::draw_zoom;
use super::legend::{draw_legend, legend_entries};
use super::occupancy::Occupancy;
use super::style::{BLACK, Marker};
use super::text::{Sizes, TextFont};
use super::ticks::{Frame, Scale, data_range, default_range, pad_range};

/// The axis ranges of a line panel: fixed, or fitted to the data (x tight unless markers are
/// drawn; y to the data inside the x range, padded 5 %), reference lines included.
pub(super) fn lines_scales(panel: &Panel, series: &[&Series]) -> (Scale, Scale) {
    let has_markers = series.iter().any(|s| s.style.marker != Marker::None);
    let xr = panel.x_range.unwrap_or_else(|| {
        let xs = series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(_, y)| y.is_finite())
                    .map(|(x, _)| *x)
            })
            .chain(panel.v_lines.iter().map(|l| l.value))
            .chain(panel.bands.iter().flat_map(|b| b.x.iter().copied()));
        match data_range(xs, panel.log_x) {
            Some(r) if has_markers || r.0 == r.1 || panel.log_x => {
                pad_range(r, if has_markers { 0.05 } else { 0.0 }, panel.log_x)
            }
            Some(r) => r,
            None => default_range(panel.log_x),
        }
    });
    let y = panel.y_range.unwrap_or_else(|| {
        let ys = series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, _)| **x >= xr.0 && **x <= xr.1)
                    .map(|(_, y)| *y)
            })
            .chain(panel.h_lines.iter().map(|l| l.value))
            .chain(panel.bands.iter().flat_map(|b| {
                b.x.iter()
                    .zip(b.lo.iter().zip(&b.hi))
                    .filter(|(x, _)| **x >= xr.0 && **x <= xr.1)
                    .flat_map(|(_, (lo, hi))| [*lo, *hi])
            }));
        data_range(ys, panel.log_y)
            .map(|r| pad_range(r, 0.05, panel.log_y))
            .unwrap_or_else(|| default_range(panel.log_y))
    });
    (
        Scale {
            lo: xr.0,
            hi: xr.1,
            log: panel.log_x,
        },
        Scale {
            lo: y.0,
            hi: y.1,
            log: panel.log_y,
        },
    )
}

pub(super) fn draw_lines_panel(
    canvas: &mut Canvas,
    panel: &Panel,
    series: &[Series],
    cell: Rect,
    sizes: &Sizes,
) {
    let fs = sizes.fs;
    let series: Vec<&Series> = series.iter().filter(|s| !s.x.is_empty()).collect();
    let (sx, sy) = lines_scales(panel, &series);
    let lay = layout(canvas, panel, cell, sizes, (sx, sy), (0.0, None));
    let frame = Frame {
        rect: lay.plot,
        sx,
        sy,
    };
    draw_grid(canvas, &frame, &lay.x_ticks, &lay.y_ticks, fs);
    let paths = draw_curves(canvas, &frame, &series, panel, fs);
    draw_axes(
        canvas,
        &frame,
        (&lay.x_ticks, &lay.y_ticks),
        TextFont::new(sizes.tick, BLACK),
        fs,
    );
    draw_titles(canvas, panel, cell, lay.plot, sizes);

    let mut ink = Occupancy::new(lay.plot, 6.0 * fs);
    for p in &paths {
        ink.mark_path(p);
    }
    let mut keep_clear = Vec::new();
    if let Some(zoom) = &panel.zoom {
        keep_clear = draw_zoom(canvas, &frame, &series, panel, zoom, &ink, sizes);
    }
    draw_legend(
        canvas,
        panel,
        legend_entries(panel, &series),
        &ink,
        &keep_clear,
        sizes,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::font::font_metrics;
    use crate::report::plot::testutil::{
        all_inside, blue_columns, is, is_blue, lines_rect, pixel_at, pixels_where, ramp,
    };
    use crate::report::plot::{Figure, LegendPosition, LineStyle, MPPI_BLUE, render_rgb};

    /// A line panel of `series` over the fixed unit square, without a legend.
    fn unit_panel(series: Vec<Series>) -> Panel {
        Panel::lines(series)
            .x_range((0.0, 1.0))
            .y_range((0.0, 1.0))
            .legend(LegendPosition::Hidden)
    }

    #[test]
    fn nan_breaks_the_line_and_degenerate_data_render() {
        // y = 0.5 on [0, 10] with NaN on (4, 6): no blue in the middle fifth of the axes.
        let t = ramp(1001, 0.01);
        let y: Vec<f64> = t
            .iter()
            .map(|&t| if t > 4.0 && t < 6.0 { f64::NAN } else { 0.5 })
            .collect();
        let panel = Panel::lines(vec![Series::new("", t, y, LineStyle::MPPI)]).y_range((0.0, 1.0));
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        let cols = blue_columns(&img);
        let (first, last) = (cols[0], *cols.last().unwrap());
        let span = f64::from(last - first);
        let gap_lo = first + (0.42 * span) as u32;
        let gap_hi = first + (0.58 * span) as u32;
        assert!(
            cols.iter().all(|&c| c < gap_lo || c > gap_hi),
            "line not broken at NaN"
        );
        assert!(cols.iter().any(|&c| c < gap_lo) && cols.iter().any(|&c| c > gap_hi));

        // Empty, all-NaN, infinite, constant and single-point series: no panic, valid size.
        let series = vec![
            Series::new("empty", vec![], vec![], LineStyle::PD),
            Series::new(
                "nan",
                vec![0.0, 1.0],
                vec![f64::NAN, f64::NAN],
                LineStyle::PD,
            ),
            Series::new(
                "inf",
                vec![0.0, 1.0, 2.0],
                vec![1.0, f64::INFINITY, 1.0],
                LineStyle::PD,
            ),
            Series::new(
                "const",
                vec![0.0, 1.0, 2.0],
                vec![1.0, 1.0, 1.0],
                LineStyle::MPPI,
            ),
            Series::new("point", vec![1.0], vec![1.0], LineStyle::DESIRED),
        ];
        let fig = Figure::new(vec![
            Panel::lines(series.clone()),
            Panel::lines(series).log_x().log_y(),
            Panel::lines(vec![]),
            Panel::histogram(vec![f64::NAN, 2.0, 2.0], 10),
            Panel::histogram(vec![], 10).log_y(),
            Panel::heatmap(vec![], vec![], vec![], ""),
        ]);
        let img = render_rgb(&fig).unwrap();
        assert_eq!((img.width, img.height), (1600, 1500));
    }

    #[test]
    fn data_outside_a_fixed_range_is_clipped_to_the_axes() {
        // y = 100 t on [0, 10] seen through x in [2, 8], y in [0, 500]: leaves through the top.
        let t = ramp(101, 0.1);
        let y: Vec<f64> = t.iter().map(|t| 100.0 * t).collect();
        let series = vec![Series::new("", t, y, LineStyle::MPPI)];
        let panel = Panel::lines(series.clone())
            .x_range((2.0, 8.0))
            .y_range((0.0, 500.0))
            .legend(LegendPosition::Hidden);
        let img = render_rgb(&Figure::new(vec![panel.clone()])).unwrap();
        let canvas = Canvas::new(800, 500, font_metrics().unwrap());
        let scales = lines_scales(&panel, &series.iter().collect::<Vec<_>>());
        let cell = Rect::new(0.0, 0.0, 800.0, 500.0);
        let plot = layout(&canvas, &panel, cell, &Sizes::new(1.0), scales, (0.0, None)).plot;
        let mut blue = 0;
        for y in 0..img.height {
            for x in 0..img.width {
                if is_blue(img.pixel(x, y)) {
                    blue += 1;
                    let (x, y) = (f64::from(x), f64::from(y));
                    assert!(
                        x >= plot.x0 - 1.0
                            && x <= plot.x1 + 1.0
                            && y >= plot.y0 - 1.0
                            && y <= plot.y1 + 1.0,
                        "blue pixel ({x}, {y}) outside the axes {plot:?}"
                    );
                }
            }
        }
        assert!(blue > 100, "the visible part is drawn");
    }

    #[test]
    fn a_straight_line_crosses_the_pixels_it_should() {
        // The diagonal of the unit square: in every pixel column of the axes the blue ink sits
        // where the line crosses that column, full colour at its centre, nowhere else.
        let panel = unit_panel(vec![Series::new(
            "",
            vec![0.0, 1.0],
            vec![0.0, 1.0],
            LineStyle::MPPI,
        )]);
        let r = lines_rect(&panel);
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        let mut full = 0;
        for x in (r.x0 as u32 + 3)..(r.x1 as u32 - 3) {
            let t = (f64::from(x) + 0.5 - r.x0) / r.width();
            let y_line = r.y1 - t * r.height();
            let rows: Vec<u32> = (0..img.height)
                .filter(|&y| is_blue(img.pixel(x, y)))
                .collect();
            assert!(!rows.is_empty(), "column {x}: no line");
            for &y in &rows {
                assert!(
                    (f64::from(y) + 0.5 - y_line).abs() <= 3.0,
                    "column {x}: blue at row {y}, the line is at {y_line:.1}"
                );
            }
            full += usize::from(is(img.pixel(x, y_line.floor() as u32), MPPI_BLUE));
        }
        // Two pixels wide: the pixel under the line's centre is solid blue (a few may be
        // anti-aliased where the centre passes near a pixel corner).
        let columns = (r.x1 - r.x0) as usize - 6;
        assert!(
            full * 10 >= columns * 9,
            "{full} of {columns} columns solid"
        );
    }

    #[test]
    fn a_dashed_line_alternates_dashes_and_gaps() {
        // A horizontal line at y = 0.5, solid and dashed: the row under it is all blue, or
        // dashes of 12 px (4 widths + 4 px) and gaps of 7 px (2 widths + 3 px) at width 2.
        let runs = |style: LineStyle| -> Vec<(bool, u32)> {
            let panel = unit_panel(vec![Series::new("", vec![0.0, 1.0], vec![0.5, 0.5], style)]);
            let r = lines_rect(&panel);
            let img = render_rgb(&Figure::new(vec![panel])).unwrap();
            let (_, y) = pixel_at((r.x0, r.y1 - 0.5 * r.height()));
            let mut runs: Vec<(bool, u32)> = Vec::new();
            // Inside the frame, whose left edge covers the first column.
            for x in r.x0 as u32 + 1..r.x1 as u32 {
                let on = is_blue(img.pixel(x, y));
                match runs.last_mut() {
                    Some((state, n)) if *state == on => *n += 1,
                    _ => runs.push((on, 1)),
                }
            }
            runs
        };
        let solid = runs(LineStyle::solid(MPPI_BLUE, 2));
        assert_eq!(solid.len(), 1, "{solid:?}");
        assert!(solid[0].0);

        let dashed = runs(LineStyle::dashed(MPPI_BLUE, 2));
        assert!(dashed[0].0, "the pattern starts with a dash: {dashed:?}");
        assert!(dashed.len() > 60, "{} runs", dashed.len());
        // The first dash runs under the frame, the last one may be cut short by the line's end.
        for &(on, n) in &dashed[1..dashed.len() - 1] {
            assert_eq!(n, if on { 12 } else { 7 }, "a run of {on}: {dashed:?}");
        }
    }

    #[test]
    fn markers_outside_the_range_are_clipped_at_the_axes() {
        // Markers only (width 0, radius 3 px): one inside, one 2 px right of the axes and one
        // 1 px above them (their disks reach 1 and 2 px in, the top row being the frame's),
        // one far off.
        let plot = lines_rect(&unit_panel(vec![]));
        let (dx, dy) = (2.0 / plot.width(), 1.0 / plot.height());
        let style = LineStyle::solid(MPPI_BLUE, 0).with_marker(Marker::Circle);
        let panel = unit_panel(vec![Series::new(
            "",
            vec![0.5, 1.0 + dx, 0.25, 3.0],
            vec![0.5, 0.5, 1.0 + dy, 3.0],
            style,
        )]);
        assert_eq!(lines_rect(&panel), plot);
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        let blue = pixels_where(&img, is_blue);
        assert!(all_inside(&blue, &plot), "marker ink outside {plot:?}");

        let centre =
            |x: f64, y: f64| pixel_at((plot.x0 + x * plot.width(), plot.y1 - y * plot.height()));
        let (x, y) = centre(0.5, 0.5);
        assert!(is(img.pixel(x, y), MPPI_BLUE), "the inside marker");
        let (_, y) = centre(1.0, 0.5);
        assert!(
            is_blue(img.pixel(plot.x1 as u32 - 1, y)),
            "right marker's edge"
        );
        let (x, _) = centre(0.25, 1.0);
        assert!(
            is_blue(img.pixel(x, plot.y0 as u32 + 1)),
            "top marker's edge"
        );
        // Only those three: about a disk and two slivers.
        let disk = std::f64::consts::PI * 9.0;
        assert!(
            (blue.len() as f64) < disk + 20.0,
            "{} blue pixels",
            blue.len()
        );
    }
}
