//! The zoom inset: the zoomed region outlined in the main axes, connectors, and a small axes in
//! the corner that covers the least data.

use super::RGBColor;
use super::axes::{draw_axes, draw_grid};
use super::canvas::{Canvas, Rect, SS, region_area};
use super::curves::draw_curves;
use super::figure::{InsetCorner, Panel, Series, Zoom};
use super::occupancy::Occupancy;
use super::style::BLACK;
use super::text::{Sizes, TextFont};
use super::ticks::{Frame, Scale, data_range, pad_range, ticks};

/// Draws the zoom rectangle, connectors and inset; returns the rectangles the legend must avoid.
pub(super) fn draw_zoom(
    canvas: &mut Canvas,
    main: &Frame,
    series: &[&Series],
    panel: &Panel,
    zoom: &Zoom,
    ink: &Occupancy,
    sizes: &Sizes,
) -> Vec<Rect> {
    let fs = sizes.fs;
    let (x0, x1) = zoom.x_range;
    let y = zoom.y_range.unwrap_or_else(|| {
        let ys: Vec<f64> = series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, _)| **x >= x0 && **x <= x1)
                    .map(|(_, y)| *y)
            })
            .collect();
        match data_range(ys.iter().copied(), panel.log_y) {
            Some((lo, hi)) => {
                let span = (hi - lo).max(1e-12);
                let near = panel
                    .h_lines
                    .iter()
                    .map(|l| l.value)
                    .filter(|v| *v >= lo - 0.5 * span && *v <= hi + 0.5 * span);
                let r = data_range(ys.iter().copied().chain(near), panel.log_y).unwrap_or((lo, hi));
                pad_range(r, 0.1, panel.log_y)
            }
            None => (main.sy.lo, main.sy.hi),
        }
    });
    let zoom_frame_scales = (
        Scale {
            lo: x0,
            hi: x1,
            log: panel.log_x,
        },
        Scale {
            lo: y.0,
            hi: y.1,
            log: panel.log_y,
        },
    );
    // The zoomed region in the main axes, clamped to them.
    let (ax, ay) = main.pixel(x0, y.0);
    let (bx, by) = main.pixel(x1, y.1);
    let r = main.rect;
    let region = Rect::new(
        ax.min(bx).max(r.x0),
        ay.min(by).max(r.y0),
        ax.max(bx).min(r.x1),
        ay.max(by).min(r.y1),
    );

    // Inset box (tick labels included) inside the main axes.
    let margin = 10.0 * fs;
    let (w, h) = (
        (zoom.size.0.clamp(0.15, 0.8) * r.width()).round(),
        (zoom.size.1.clamp(0.15, 0.8) * r.height()).round(),
    );
    let boxes = |corner: InsetCorner| -> Rect {
        let (left, top) = match corner {
            InsetCorner::UpperLeft => (true, true),
            InsetCorner::LowerLeft => (true, false),
            InsetCorner::LowerRight => (false, false),
            InsetCorner::UpperRight | InsetCorner::Best => (false, true),
        };
        let x = if left {
            r.x0 + margin
        } else {
            r.x1 - margin - w
        };
        let y = if top {
            r.y0 + margin
        } else {
            r.y1 - margin - h
        };
        Rect::new(x, y, x + w, y + h)
    };
    let outer = match zoom.corner {
        InsetCorner::Best => [
            InsetCorner::UpperRight,
            InsetCorner::UpperLeft,
            InsetCorner::LowerRight,
            InsetCorner::LowerLeft,
        ]
        .into_iter()
        .map(boxes)
        .min_by(|a, b| {
            let score = |q: &Rect| {
                ink.coverage(q)
                    + 10.0 * q.expanded(margin).overlap_area(&region) / region_area(&region)
            };
            score(a).total_cmp(&score(b))
        })
        .unwrap_or_else(|| boxes(InsetCorner::UpperRight)),
        c => boxes(c),
    };

    // Inner axes of the inset, leaving room for its tick labels.
    let font = TextFont::new(sizes.inset_tick, BLACK);
    let y_ticks = ticks(&zoom_frame_scales.1, h / (45.0 * fs));
    let label_w =
        canvas.max_text_width(y_ticks.iter().filter_map(|t| t.label.as_deref()), font.size);
    let mut inner = Rect::new(
        (outer.x0 + label_w + 12.0 * fs).round(),
        (outer.y0 + 6.0 * fs).round(),
        (outer.x1 - 10.0 * fs).round(),
        (outer.y1 - canvas.text_height(font.size) - 12.0 * fs).round(),
    );
    let x_ticks = ticks(&zoom_frame_scales.0, inner.width() / (80.0 * fs));
    // Keep a label on the right end of the axis inside the white box.
    if let Some(last) = x_ticks.last().and_then(|t| t.label.as_deref()) {
        let half = canvas.text_width(last, font.size) / 2.0;
        inner.x1 = inner.x1.min((outer.x1 - half - 3.0 * fs).round());
    }
    let inset = Frame {
        rect: inner,
        sx: zoom_frame_scales.0,
        sy: zoom_frame_scales.1,
    };

    // Region outline and connectors in the main axes, unless the zoom lies outside them.
    let outline = RGBColor(90, 90, 90);
    let lw = fs.max(1.0).round();
    if region.width() > 0.0 && region.height() > 0.0 {
        canvas.set_clip(Some(r.expanded(lw)));
        canvas.stroke_rect(
            Rect::new(region.x0, region.y0, region.x1 + lw, region.y1 + lw),
            outline,
            lw,
        );
        // Drawn before the inset's white box, which then hides their ends behind its tick
        // labels. Not marked as ink: a legend may cover a connector rather than data.
        for (p, q) in connectors(&region, &inner) {
            let path = [(p.0 * SS, p.1 * SS), (q.0 * SS, q.1 * SS)];
            canvas.stroke_styled(&path, lw * SS * 0.75, outline, false);
        }
        canvas.set_clip(None);
    }

    canvas.fill_rect(outer, RGBColor(255, 255, 255));
    draw_grid(canvas, &inset, &x_ticks, &y_ticks, fs);
    draw_curves(canvas, &inset, series, panel, fs * 0.85);
    draw_axes(canvas, &inset, (&x_ticks, &y_ticks), font, fs);
    vec![outer, region]
}

/// Two lines joining the facing edges of the zoomed region and the inset axes, across the
/// wider of the horizontal and vertical gaps between them (so they cross neither box); none
/// where the two overlap.
pub(super) fn connectors(region: &Rect, inset: &Rect) -> Vec<((f64, f64), (f64, f64))> {
    let gap_x = (inset.x0 - region.x1).max(region.x0 - inset.x1);
    let gap_y = (inset.y0 - region.y1).max(region.y0 - inset.y1);
    if gap_x <= 0.0 && gap_y <= 0.0 {
        return Vec::new();
    }
    if gap_x >= gap_y {
        let (rx, ix) = if inset.x0 >= region.x1 {
            (region.x1, inset.x0)
        } else {
            (region.x0, inset.x1)
        };
        vec![
            ((rx, region.y0), (ix, inset.y0)),
            ((rx, region.y1), (ix, inset.y1)),
        ]
    } else {
        let (ry, iy) = if inset.y0 >= region.y1 {
            (region.y1, inset.y0)
        } else {
            (region.y0, inset.y1)
        };
        vec![
            ((region.x0, ry), (inset.x0, iy)),
            ((region.x1, ry), (inset.x1, iy)),
        ]
    }
}
