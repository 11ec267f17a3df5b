//! The legend: its entries (labelled series and reference lines, histogram bars) and a box at a
//! fixed corner or where it covers the least ink.

use super::RGBColor;
use super::canvas::region_area;
use super::canvas::{Canvas, Rect, SS};
use super::figure::{LegendPosition, Panel, Series};
use super::occupancy::Occupancy;
use super::style::{BLACK, LineStyle, Marker};
use super::text::{HAlign, Sizes, TextFont, VAlign};

pub(super) enum Swatch {
    Line(LineStyle),
    Patch(RGBColor),
    /// A band's translucent patch: its colour at its opacity.
    Shade(RGBColor, f64),
}

/// The legend's rows: labelled series, then labelled bands, then labelled reference lines.
pub(super) fn legend_entries(panel: &Panel, series: &[&Series]) -> Vec<(String, Swatch)> {
    series
        .iter()
        .filter(|s| !s.label.is_empty())
        .map(|s| (s.label.clone(), Swatch::Line(s.style)))
        .chain(
            panel
                .bands
                .iter()
                .filter(|b| !b.label.is_empty())
                .map(|b| (b.label.clone(), Swatch::Shade(b.color, b.alpha))),
        )
        .chain(
            panel
                .h_lines
                .iter()
                .chain(&panel.v_lines)
                .filter(|l| !l.label.is_empty())
                .map(|l| {
                    (
                        l.label.clone(),
                        Swatch::Line(LineStyle {
                            marker: Marker::None,
                            ..l.style
                        }),
                    )
                }),
        )
        .collect()
}

pub(super) fn draw_legend(
    canvas: &mut Canvas,
    panel: &Panel,
    entries: Vec<(String, Swatch)>,
    ink: &Occupancy,
    keep_clear: &[Rect],
    sizes: &Sizes,
) {
    if entries.is_empty() || panel.legend == LegendPosition::Hidden {
        return;
    }
    let fs = sizes.fs;
    let font = TextFont::new(sizes.legend, BLACK);
    let row = (sizes.legend * 1.45).round();
    let pad = 9.0 * fs;
    let sample = 38.0 * fs;
    let text_w = canvas.max_text_width(entries.iter().map(|(l, _)| l.as_str()), font.size);
    let (w, h) = (
        (pad + sample + 8.0 * fs + text_w + pad).round(),
        (pad * 2.0 + row * entries.len() as f64 - (row - canvas.text_height(font.size))).round(),
    );
    let r = ink.rect;
    let m = 8.0 * fs;
    let at = |fx: f64, fy: f64| {
        let x = (r.x0 + m + fx * (r.width() - 2.0 * m - w)).round();
        let y = (r.y0 + m + fy * (r.height() - 2.0 * m - h)).round();
        Rect::new(x, y, x + w, y + h)
    };
    let bx = match panel.legend {
        LegendPosition::Best => {
            // The four corners first, then a 7x7 grid of places: each must cover clearly less
            // to win over an earlier one.
            let corners = [(1.0, 0.0), (0.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
            let grid =
                (0..7).flat_map(|i| (0..7).map(move |j| (f64::from(j) / 6.0, f64::from(i) / 6.0)));
            corners
                .into_iter()
                .map(|c| (c, 0.0))
                .chain(grid.map(|c| (c, 0.02)))
                .map(|((fx, fy), bias)| {
                    let b = at(fx, fy);
                    let clash: f64 = keep_clear
                        .iter()
                        .map(|c| b.overlap_area(c) / region_area(&b))
                        .sum();
                    (ink.coverage(&b) + 2.0 * clash + bias, b)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map_or_else(|| at(1.0, 0.0), |(_, b)| b)
        }
        LegendPosition::UpperLeft => at(0.0, 0.0),
        LegendPosition::LowerRight => at(1.0, 1.0),
        LegendPosition::LowerLeft => at(0.0, 1.0),
        LegendPosition::UpperRight | LegendPosition::Hidden => at(1.0, 0.0),
    };
    // Mostly opaque, as matplotlib's legends: data it cannot avoid still shows faintly.
    canvas.blend_rect(bx, RGBColor(255, 255, 255), 0.85);
    canvas.stroke_rect(bx, RGBColor(200, 200, 200), fs.max(1.0).round());
    for (k, (label, swatch)) in entries.iter().enumerate() {
        let cy = bx.y0 + pad + canvas.cap(font.size) / 2.0 + row * k as f64;
        let sx0 = bx.x0 + pad;
        match swatch {
            Swatch::Line(style) => {
                let width = f64::from(style.width.max(1)) * fs * SS;
                if style.width > 0 {
                    canvas.stroke_styled(
                        &[(sx0 * SS, cy * SS), ((sx0 + sample) * SS, cy * SS)],
                        width,
                        style.color,
                        style.dashed,
                    );
                }
                if style.marker != Marker::None {
                    let radius = (3.0 + f64::from(style.width)) * fs * SS;
                    canvas.marker(
                        ((sx0 + sample / 2.0) * SS, cy * SS),
                        style.marker,
                        radius,
                        style.color,
                    );
                }
            }
            Swatch::Patch(color) => {
                let half = canvas.cap(font.size) / 2.0 + 2.0 * fs;
                canvas.fill_rect(
                    Rect::new(sx0 + sample * 0.2, cy - half, sx0 + sample * 0.8, cy + half),
                    *color,
                );
            }
            Swatch::Shade(color, alpha) => {
                let half = canvas.cap(font.size) / 2.0 + 2.0 * fs;
                canvas.blend_rect(
                    Rect::new(sx0, cy - half, sx0 + sample, cy + half),
                    *color,
                    *alpha,
                );
            }
        }
        canvas.text(
            label,
            (sx0 + sample + 8.0 * fs, cy),
            font,
            (HAlign::Left, VAlign::Center),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::testutil::{all_inside, is, lines_rect, pixels_where};
    use crate::report::plot::{Figure, GREY, PURPLE, render_rgb};

    /// Grey data on the diagonal (lower left to upper right) and a labelled purple series
    /// wholly outside the axes: the only purple in the picture is the legend's swatch.
    fn panel(legend: LegendPosition) -> Panel {
        Panel::lines(vec![
            Series::new(
                "",
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                LineStyle::solid(GREY, 2),
            ),
            Series::new(
                "off the axes",
                vec![5.0, 6.0],
                vec![5.0, 6.0],
                LineStyle::solid(PURPLE, 3),
            ),
        ])
        .x_range((0.0, 1.0))
        .y_range((0.0, 1.0))
        .legend(legend)
    }

    /// The smallest whole-pixel rectangle holding `pixels`.
    fn bounds(pixels: &[(u32, u32)]) -> Rect {
        let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
        for &(x, y) in pixels {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
        }
        Rect::new(x0.into(), y0.into(), x1.into(), y1.into())
    }

    #[test]
    fn legend_entry_is_drawn_inside_the_axes_where_asked() {
        let plot = lines_rect(&panel(LegendPosition::Hidden));
        let cases = [
            (LegendPosition::UpperLeft, (true, true)),
            (LegendPosition::UpperRight, (false, true)),
            (LegendPosition::LowerLeft, (true, false)),
            (LegendPosition::LowerRight, (false, false)),
            // The data cross the upper right corner: the next corner tried is upper left.
            (LegendPosition::Best, (true, true)),
        ];
        let mut placed = Vec::new();
        for (legend, (left, top)) in cases {
            let img = render_rgb(&Figure::new(vec![panel(legend)])).unwrap();
            let swatch = pixels_where(&img, |p| is(p, PURPLE));
            assert!(!swatch.is_empty(), "{legend:?}: no swatch");
            assert!(
                all_inside(&swatch, &plot),
                "{legend:?}: swatch outside {plot:?}"
            );
            let b = bounds(&swatch);
            // A 38 px sample of a 3 px line, with round caps.
            assert!(
                (37.0..=41.0).contains(&b.width()) && (2.0..=3.0).contains(&b.height()),
                "{legend:?}: swatch {b:?}"
            );
            // In its corner: the box 8 px inside the axes, the swatch 9 px inside the box (on
            // the right, the label comes between them).
            let from_side = if left { b.x0 - plot.x0 } else { plot.x1 - b.x1 };
            let from_edge = if top { b.y0 - plot.y0 } else { plot.y1 - b.y1 };
            let max_side = if left { 20.0 } else { 130.0 };
            assert!(
                (8.0..=max_side).contains(&from_side) && (8.0..=28.0).contains(&from_edge),
                "{legend:?}: swatch {b:?} not in its corner of {plot:?}"
            );
            // Its label: dark text right of the swatch, on its row (the grey data are lighter).
            let row = ((b.y0 + b.y1) / 2.0) as u32;
            let text_columns = (b.x1 as u32 + 2..(b.x1 as u32 + 140).min(plot.x1 as u32))
                .filter(|&x| (row - 6..row + 6).any(|y| img.pixel(x, y).iter().all(|&c| c < 80)))
                .count();
            assert!(
                text_columns > 20,
                "{legend:?}: {text_columns} columns of text"
            );
            placed.push(b);
        }
        assert_eq!(placed[4], placed[0], "Best is upper left");
        // A labelled band: its translucent patch in the legend, the band itself off the axes.
        let band =
            crate::report::plot::Band::new(vec![5.0, 6.0], vec![5.0; 2], vec![6.0; 2], PURPLE)
                .label("spread")
                .alpha(0.5);
        let img = render_rgb(&Figure::new(vec![
            panel(LegendPosition::UpperLeft).band(band),
        ]))
        .unwrap();
        let shade = |c: u8| (255.0 + (f64::from(c) - 255.0) * 0.5).round() as u8;
        let patch = pixels_where(&img, |p| {
            p == [shade(PURPLE.0), shade(PURPLE.1), shade(PURPLE.2)]
        });
        assert!(
            patch.len() > 200,
            "{} pixels of the band's patch",
            patch.len()
        );
        assert!(all_inside(&patch, &plot));
        let hidden = render_rgb(&Figure::new(vec![panel(LegendPosition::Hidden)])).unwrap();
        assert!(pixels_where(&hidden, |p| is(p, PURPLE)).is_empty());
    }
}
