//! Heatmap panels: a table of numbers as viridis cells that print their values, and a colour
//! bar.

use super::RGBColor;
use super::axes::{FRAME, draw_titles, layout};
use super::canvas::{Canvas, Rect, SS};
use super::figure::Panel;
use super::style::BLACK;
use super::text::{HAlign, Sizes, TextFont, VAlign};
use super::ticks::{Scale, Tick, data_range, minus, pad_range, ticks};

/// Matplotlib's viridis, sampled at nine points and interpolated linearly.
pub(super) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 8.0;
    let k = (t.floor() as usize).min(7);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A cell value with three significant digits (integers as they are).
pub(super) fn format_cell(v: f64) -> String {
    if !v.is_finite() {
        return "–".to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        return minus(&format!("{v:.2e}"));
    }
    let decimals = (2 - mag).max(0) as usize;
    minus(&format!("{v:.decimals$}"))
}

/// Where a heatmap's parts go inside its cell.
pub(super) struct HeatmapLayout {
    /// The axes holding the table's cells.
    pub(super) plot: Rect,
    /// The colour bar, right of the axes.
    pub(super) bar: Rect,
    /// The values' range, mapped onto viridis.
    pub(super) scale: Scale,
    /// The colour bar's ticks.
    pub(super) bar_ticks: Vec<Tick>,
}

/// Lays out a heatmap: the colour scale from the finite values, room on the right for the
/// colour bar, its tick labels and label, and the row names as y tick labels.
pub(super) fn heatmap_layout(
    canvas: &Canvas,
    panel: &Panel,
    (y_labels, values, colorbar_label): (&[String], &[Vec<f64>], &String),
    cell: Rect,
    sizes: &Sizes,
) -> HeatmapLayout {
    let fs = sizes.fs;
    let range = panel
        .color_range
        .filter(|r| r.0.is_finite() && r.1.is_finite() && r.0 <= r.1)
        .or_else(|| data_range(values.iter().flatten().copied(), false))
        .map(|r| {
            if r.0 == r.1 {
                pad_range(r, 0.0, false)
            } else {
                r
            }
        })
        .unwrap_or((0.0, 1.0));
    let scale = Scale {
        lo: range.0,
        hi: range.1,
        log: false,
    };
    let bar_ticks = ticks(&scale, 5.0);
    let bar_label_w = canvas.max_text_width(
        bar_ticks.iter().filter_map(|t| t.label.as_deref()),
        sizes.tick,
    );
    let bar_w = 22.0 * fs;
    let right_extra = 18.0 * fs
        + bar_w
        + sizes.tick_len
        + 5.0 * fs
        + bar_label_w
        + if colorbar_label.is_empty() {
            0.0
        } else {
            canvas.text_height(sizes.label) + 12.0 * fs
        };

    let unit = Scale {
        lo: 0.0,
        hi: 1.0,
        log: false,
    };
    let plot = layout(
        canvas,
        panel,
        cell,
        sizes,
        (unit, unit),
        (right_extra, Some(y_labels)),
    )
    .plot;
    let bar = Rect::new(
        (plot.x1 + 18.0 * fs).round(),
        plot.y0,
        (plot.x1 + 18.0 * fs + bar_w).round(),
        plot.y1,
    );
    HeatmapLayout {
        plot,
        bar,
        scale,
        bar_ticks,
    }
}

/// The cell of row `i` (from the top) and column `j` of a `rows` x `cols` table in `plot`,
/// edges on whole logical pixels.
pub(super) fn cell_rect(plot: Rect, (rows, cols): (usize, usize), (i, j): (usize, usize)) -> Rect {
    let (cw, ch) = (
        plot.width() / cols.max(1) as f64,
        plot.height() / rows.max(1) as f64,
    );
    Rect::new(
        (plot.x0 + j as f64 * cw).round(),
        (plot.y0 + i as f64 * ch).round(),
        (plot.x0 + (j + 1) as f64 * cw).round(),
        (plot.y0 + (i + 1) as f64 * ch).round(),
    )
}

pub(super) fn draw_heatmap_panel(
    canvas: &mut Canvas,
    panel: &Panel,
    (x_labels, y_labels, values, colorbar_label): (&[String], &[String], &[Vec<f64>], &String),
    cell: Rect,
    sizes: &Sizes,
) {
    let fs = sizes.fs;
    let (rows, cols) = (y_labels.len(), x_labels.len());
    let HeatmapLayout {
        plot,
        bar,
        scale: bar_scale,
        bar_ticks,
    } = heatmap_layout(
        canvas,
        panel,
        (y_labels, values, colorbar_label),
        cell,
        sizes,
    );
    let tick_font = TextFont::new(sizes.tick, BLACK);
    let (cw, ch) = (
        plot.width() / cols.max(1) as f64,
        plot.height() / rows.max(1) as f64,
    );
    // Shrink the cell text until the widest value fits its cell.
    let cell_texts: Vec<Vec<String>> = values
        .iter()
        .map(|row| row.iter().map(|&v| format_cell(v)).collect())
        .collect();
    let widest = canvas.max_text_width(cell_texts.iter().flatten().map(String::as_str), sizes.cell);
    let cell_font = sizes
        .cell
        .min(ch * 0.5)
        .min(sizes.cell * 0.85 * cw / widest.max(1.0));
    for (i, row) in values.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            let r = cell_rect(plot, (rows, cols), (i, j));
            let color = if v.is_finite() {
                viridis(bar_scale.frac(v))
            } else {
                RGBColor(200, 200, 200)
            };
            canvas.fill_rect(r, color);
            let luma = 0.299 * f64::from(color.0)
                + 0.587 * f64::from(color.1)
                + 0.114 * f64::from(color.2);
            let text_color = if luma < 140.0 {
                RGBColor(255, 255, 255)
            } else {
                BLACK
            };
            canvas.text(
                &cell_texts[i][j],
                ((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0),
                TextFont::new(cell_font, text_color),
                (HAlign::Center, VAlign::Center),
            );
        }
    }
    let w = fs.max(1.0).round();
    canvas.stroke_rect(
        Rect::new(plot.x0, plot.y0, plot.x1 + w, plot.y1 + w),
        FRAME,
        w,
    );
    for (j, l) in x_labels.iter().enumerate() {
        let x = plot.x0 + (j as f64 + 0.5) * cw;
        canvas.fill_rect(
            Rect::new(
                x.round(),
                plot.y1 + w,
                x.round() + w,
                plot.y1 + w + sizes.tick_len,
            ),
            FRAME,
        );
        canvas.text(
            l,
            (x, plot.y1 + w + sizes.tick_len + 5.0 * fs),
            tick_font,
            (HAlign::Center, VAlign::Top),
        );
    }
    for (i, l) in y_labels.iter().enumerate() {
        let y = plot.y0 + (i as f64 + 0.5) * ch;
        canvas.fill_rect(
            Rect::new(plot.x0 - sizes.tick_len, y.round(), plot.x0, y.round() + w),
            FRAME,
        );
        canvas.text(
            l,
            (plot.x0 - sizes.tick_len - 5.0 * fs, y),
            tick_font,
            (HAlign::Right, VAlign::Center),
        );
    }
    draw_titles(canvas, panel, cell, plot, sizes);

    // Colour bar.
    let steps = (bar.height() * SS) as usize;
    for k in 0..steps {
        let y0 = bar.y1 - (k + 1) as f64 / SS;
        let t = (k as f64 + 0.5) / steps as f64;
        canvas.fill_rect(Rect::new(bar.x0, y0, bar.x1, y0 + 1.0 / SS), viridis(t));
    }
    canvas.stroke_rect(Rect::new(bar.x0, bar.y0, bar.x1 + w, bar.y1 + w), FRAME, w);
    for t in &bar_ticks {
        let y = (bar.y1 - bar_scale.frac(t.value) * bar.height()).round();
        canvas.fill_rect(
            Rect::new(bar.x1 + w, y, bar.x1 + w + sizes.tick_len, y + w),
            FRAME,
        );
        if let Some(label) = &t.label {
            canvas.text(
                label,
                (bar.x1 + w + sizes.tick_len + 5.0 * fs, y),
                tick_font,
                (HAlign::Left, VAlign::Center),
            );
        }
    }
    canvas.text_up(
        colorbar_label,
        (
            cell.x1 - sizes.pad - canvas.text_height(sizes.label),
            (bar.y0 + bar.y1) / 2.0,
        ),
        TextFont::new(sizes.label, BLACK),
        (HAlign::Center, VAlign::Top),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::testutil::{default_panel, is, pixel_at};
    use crate::report::plot::{Figure, PanelKind, render_rgb};

    #[test]
    fn viridis_runs_through_its_stops_and_brightens() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(0.5), RGBColor(33, 144, 141));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        // Halfway between the first two stops.
        assert_eq!(viridis(1.0 / 16.0), RGBColor(70, 23, 103));
        assert_eq!(viridis(-1.0), viridis(0.0));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        let luma =
            |c: RGBColor| 0.299 * f64::from(c.0) + 0.587 * f64::from(c.1) + 0.114 * f64::from(c.2);
        let lumas: Vec<f64> = (0..=50)
            .map(|k| luma(viridis(f64::from(k) / 50.0)))
            .collect();
        assert!(lumas.windows(2).all(|w| w[0] < w[1]), "{lumas:?}");
    }

    #[test]
    fn heatmap_cells_have_the_colour_maps_colours() {
        let panel = Panel::heatmap(
            vec!["a".into(), "b".into(), "c".into()],
            vec!["top".into(), "bottom".into()],
            vec![vec![0.0, 1.0, 2.0], vec![3.0, f64::NAN, 6.0]],
            "value",
        )
        .title("cells")
        .x_label("column")
        .y_label("row");
        let img = render_rgb(&Figure::new(vec![panel.clone()])).unwrap();
        let (canvas, cell, sizes) = default_panel();
        let PanelKind::Heatmap {
            y_labels,
            values,
            colorbar_label,
            ..
        } = &panel.kind
        else {
            unreachable!()
        };
        let lay = heatmap_layout(
            &canvas,
            &panel,
            (y_labels, values, colorbar_label),
            cell,
            &sizes,
        );
        assert_eq!((lay.scale.lo, lay.scale.hi), (0.0, 6.0));
        for (i, row) in values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let r = cell_rect(lay.plot, (2, 3), (i, j));
                let want = if v.is_finite() {
                    viridis(v / 6.0)
                } else {
                    RGBColor(200, 200, 200)
                };
                // Near the corners, away from the value printed in the middle.
                for (fx, fy) in [(0.1, 0.1), (0.9, 0.1), (0.1, 0.9), (0.9, 0.9)] {
                    let (x, y) = pixel_at((r.x0 + fx * r.width(), r.y0 + fy * r.height()));
                    let got = img.pixel(x, y);
                    assert!(
                        is(got, want),
                        "cell ({i}, {j}) = {v}: {got:?} at ({x}, {y}), want {want:?}"
                    );
                }
                // The value in the middle: white on a dark cell, black on a light one.
                let (cx, cy) = pixel_at(((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0));
                let middle = (cx - 15..cx + 15).flat_map(|x| (cy - 8..cy + 8).map(move |y| (x, y)));
                let text = |p: [u8; 3]| match v {
                    0.0 => p.iter().all(|&c| c > 200),
                    6.0 => p.iter().all(|&c| c < 60),
                    _ => !is(p, want),
                };
                assert!(
                    middle.into_iter().any(|(x, y)| text(img.pixel(x, y))),
                    "cell ({i}, {j}): no value printed"
                );
            }
        }
        // The colour bar: viridis from the lowest value at the bottom to the highest on top.
        let bar = lay.bar;
        let x = ((bar.x0 + bar.x1) / 2.0) as u32;
        for y in [
            bar.y1 as u32 - 2,
            ((bar.y0 + bar.y1) / 2.0) as u32,
            bar.y0 as u32 + 2,
        ] {
            let want = viridis((bar.y1 - (f64::from(y) + 0.5)) / bar.height());
            let got = img.pixel(x, y);
            let close = [want.0, want.1, want.2]
                .iter()
                .zip(got)
                .all(|(&w, g)| w.abs_diff(g) <= 2);
            assert!(close, "colour bar row {y}: {got:?}, want {want:?}");
        }
    }
}
