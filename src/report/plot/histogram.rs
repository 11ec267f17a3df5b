//! Histogram panels: counts in equal bins (linear or log x) drawn as bars.

use super::RGBColor;
use super::axes::{draw_axes, draw_grid, draw_titles, layout};
use super::canvas::{Canvas, Rect, SS};
use super::curves::draw_ref_lines;
use super::figure::Panel;
use super::legend::{Swatch, draw_legend, legend_entries};
use super::occupancy::Occupancy;
use super::style::BLACK;
use super::text::{Sizes, TextFont};
use super::ticks::{Frame, Scale, data_range, default_range, pad_range};

pub(super) fn draw_histogram_panel(
    canvas: &mut Canvas,
    panel: &Panel,
    (values, bins, color, label): (&[f64], usize, RGBColor, &String),
    cell: Rect,
    sizes: &Sizes,
) {
    let fs = sizes.fs;
    let (lo, hi) = panel.x_range.unwrap_or_else(|| {
        data_range(values.iter().copied(), panel.log_x)
            .map(|r| {
                if r.0 == r.1 {
                    pad_range(r, 0.0, panel.log_x)
                } else {
                    r
                }
            })
            .unwrap_or_else(|| default_range(panel.log_x))
    });
    let sx_bins = Scale {
        lo,
        hi,
        log: panel.log_x,
    };
    let mut counts = vec![0usize; bins];
    for &v in values {
        let f = sx_bins.frac(v);
        if f.is_finite() && (0.0..=1.0).contains(&f) {
            counts[((f * bins as f64) as usize).min(bins - 1)] += 1;
        }
    }
    let max = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    // The x axis also shows the reference lines (a time budget right of all samples).
    let x = panel.x_range.unwrap_or_else(|| {
        data_range(
            [lo, hi]
                .into_iter()
                .chain(panel.v_lines.iter().map(|l| l.value)),
            panel.log_x,
        )
        .unwrap_or((lo, hi))
    });
    let y = panel.y_range.unwrap_or(if panel.log_y {
        (0.7, max * 1.6)
    } else {
        (0.0, max * 1.06)
    });
    let sx = Scale {
        lo: x.0,
        hi: x.1,
        log: panel.log_x,
    };
    let sy = Scale {
        lo: y.0,
        hi: y.1,
        log: panel.log_y,
    };
    let lay = layout(canvas, panel, cell, sizes, (sx, sy), (0.0, None));
    let frame = Frame {
        rect: lay.plot,
        sx,
        sy,
    };
    draw_grid(canvas, &frame, &lay.x_ticks, &lay.y_ticks, fs);
    let mut ink = Occupancy::new(lay.plot, 6.0 * fs);
    canvas.set_clip(Some(lay.plot));
    let edge_of = |k: usize| {
        let f = k as f64 / bins as f64;
        if panel.log_x {
            10f64.powf(lo.log10() + f * (hi.log10() - lo.log10()))
        } else {
            lo + f * (hi - lo)
        }
    };
    let bar_w = lay.plot.width() * (sx.frac(edge_of(1)) - sx.frac(edge_of(0)));
    let gap = if bar_w >= 5.0 * fs { 1.0 / SS } else { 0.0 };
    for (k, &n) in counts.iter().enumerate() {
        if n == 0 {
            continue;
        }
        let (xa, _) = frame.pixel(edge_of(k), sy.lo);
        let (xb, _) = frame.pixel(edge_of(k + 1), sy.lo);
        let top = frame.pixel(sx.lo, n as f64).1.max(lay.plot.y0);
        let bar = Rect::new(xa + gap, top, xb - gap, lay.plot.y1);
        canvas.fill_rect(bar, color);
        ink.mark_rect(bar);
    }
    for p in draw_ref_lines(canvas, &frame, panel, fs, |_| true) {
        ink.mark_path(&p);
    }
    canvas.set_clip(None);
    draw_axes(
        canvas,
        &frame,
        (&lay.x_ticks, &lay.y_ticks),
        TextFont::new(sizes.tick, BLACK),
        fs,
    );
    draw_titles(canvas, panel, cell, lay.plot, sizes);
    let mut entries = Vec::new();
    if !label.is_empty() {
        entries.push((label.clone(), Swatch::Patch(color)));
    }
    entries.extend(legend_entries(panel, &[]));
    draw_legend(canvas, panel, entries, &ink, &[], sizes);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::testutil::{axes_rect, is, is_blue, pixel_at};
    use crate::report::plot::{Figure, LegendPosition, MPPI_BLUE, render_rgb};

    #[test]
    fn histogram_bars_rise_to_their_counts() {
        // Four bins of width 1 on [0, 4]: counts 3, 1, 0, 2; a value outside the range and a
        // NaN are not counted.
        let values = vec![0.2, 0.5, 0.7, 1.5, 3.1, 3.9, 7.0, f64::NAN];
        let panel = Panel::histogram(values, 4)
            .x_range((0.0, 4.0))
            .y_range((0.0, 4.0))
            .legend(LegendPosition::Hidden);
        let unit = |hi| Scale {
            lo: 0.0,
            hi,
            log: false,
        };
        let plot = axes_rect(&panel, (unit(4.0), unit(4.0)));
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        for (k, n) in [3.0, 1.0, 0.0, 2.0].into_iter().enumerate() {
            let x = plot.x0 + (k as f64 + 0.5) / 4.0 * plot.width();
            let top = plot.y1 - n / 4.0 * plot.height();
            let (bx, by) = pixel_at((x, top + 3.0));
            assert_eq!(
                is(img.pixel(bx, by), MPPI_BLUE),
                n > 0.0,
                "bin {k} below {n}"
            );
            let (ax, ay) = pixel_at((x, top - 3.0));
            assert!(!is_blue(img.pixel(ax, ay)), "bin {k} above {n}");
        }
    }
}
