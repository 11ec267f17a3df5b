//! Bands, series and reference lines drawn into a frame, clipped to it: what a line panel and
//! its zoom inset both draw. The order is the layering: bands at the bottom, then the
//! reference lines (a joint limit), then the series in order, then any reference line marked
//! [`RefLine::over_data`](super::RefLine::over_data).

use super::canvas::{Canvas, SS};
use super::clip::series_paths;
use super::figure::{Band, Panel, RefLine, Series};
use super::style::Marker;
use super::ticks::Frame;

/// Draws the panel's bands, reference lines and `series` into `frame`, clipped to it, in
/// layer order ([module docs](self)). Returns the drawn paths (physical px) so the caller can
/// record where ink is (a band by its two edges).
pub(super) fn draw_curves(
    canvas: &mut Canvas,
    frame: &Frame,
    series: &[&Series],
    panel: &Panel,
    fs: f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut drawn = Vec::new();
    let clip_px = frame.rect.scaled(SS);
    canvas.set_clip(Some(frame.rect));
    for band in &panel.bands {
        drawn.extend(draw_band(canvas, frame, band));
    }
    drawn.extend(draw_ref_lines(canvas, frame, panel, fs, |l| !l.over));
    for s in series {
        let width = f64::from(s.style.width) * fs * SS;
        let paths = series_paths(&s.x, &s.y, frame, &clip_px.expanded(width + 2.0));
        if s.style.width > 0 {
            for p in &paths {
                canvas.stroke_styled(p, width, s.style.color, s.style.dashed);
            }
        }
        if s.style.marker != Marker::None {
            let radius = (3.0 + f64::from(s.style.width)) * fs * SS;
            for (&x, &y) in s.x.iter().zip(&s.y) {
                let (px, py) = frame.pixel(x, y);
                let p = (px * SS, py * SS);
                if clip_px.expanded(radius).contains(p) {
                    canvas.marker(p, s.style.marker, radius, s.style.color);
                    drawn.push(vec![p]);
                }
            }
        }
        drawn.extend(paths);
    }
    drawn.extend(draw_ref_lines(canvas, frame, panel, fs, |l| l.over));
    canvas.set_clip(None);
    drawn
}

/// Fills `band` into `frame` (the canvas already clipped to it): every physical pixel column
/// the band's x span crosses gets one translucent span, from the lowest to the highest of the
/// bounds in that column (each sample's, and the segments' between samples at the column's
/// centre), so each pixel is blended once however many samples share its column. Returns the
/// band's two edges as paths, for the ink map.
fn draw_band(canvas: &mut Canvas, frame: &Frame, band: &Band) -> Vec<Vec<(f64, f64)>> {
    let clip = frame.rect.scaled(SS);
    let (c0, c1) = (clip.x0.floor() as i64, clip.x1.ceil() as i64);
    if c1 <= c0 {
        return Vec::new();
    }
    // Per physical column: (top, bottom) in physical y, or none.
    let mut columns: Vec<Option<(f64, f64)>> = vec![None; (c1 - c0) as usize];
    let mut cover = |col: i64, a: f64, b: f64| {
        if col < c0 || col >= c1 {
            return;
        }
        let slot = &mut columns[(col - c0) as usize];
        let (top, bottom) = (a.min(b), a.max(b));
        *slot = Some(slot.map_or((top, bottom), |(t, u)| (t.min(top), u.max(bottom))));
    };
    let point = |i: usize| -> Option<(f64, f64, f64)> {
        let (x, lo) = frame.pixel(band.x[i], band.lo[i]);
        let (_, hi) = frame.pixel(band.x[i], band.hi[i]);
        let p = (x * SS, lo * SS, hi * SS);
        (p.0.is_finite() && p.1.is_finite() && p.2.is_finite()).then_some(p)
    };
    let n = band.x.len().min(band.lo.len()).min(band.hi.len());
    let mut prev: Option<(f64, f64, f64)> = None;
    for i in 0..n {
        let Some(p) = point(i) else {
            prev = None;
            continue;
        };
        cover(p.0.floor() as i64, p.1, p.2);
        if let Some(a) = prev {
            let (l, r) = if a.0 <= p.0 { (a, p) } else { (p, a) };
            let first = ((l.0 - 0.5).ceil() as i64).max(c0);
            let last = ((r.0 - 0.5).floor() as i64).min(c1 - 1);
            for col in first..=last {
                let t = if r.0 > l.0 {
                    (col as f64 + 0.5 - l.0) / (r.0 - l.0)
                } else {
                    0.0
                };
                cover(col, l.1 + t * (r.1 - l.1), l.2 + t * (r.2 - l.2));
            }
        }
        prev = Some(p);
    }
    for (k, slot) in columns.iter().enumerate() {
        if let Some((top, bottom)) = slot {
            let (y0, y1) = ((top - 0.5).ceil() as i64, (bottom - 0.5).floor() as i64);
            for y in y0..=y1 {
                canvas.blend(c0 + k as i64, y, band.color, band.alpha);
            }
        }
    }
    let mut edges = series_paths(&band.x, &band.lo, frame, &clip);
    edges.extend(series_paths(&band.x, &band.hi, frame, &clip));
    edges
}

/// Strokes the panel's reference lines for which `which` holds; returns their paths.
pub(super) fn draw_ref_lines(
    canvas: &mut Canvas,
    frame: &Frame,
    panel: &Panel,
    fs: f64,
    which: impl Fn(&RefLine) -> bool,
) -> Vec<Vec<(f64, f64)>> {
    let r = frame.rect;
    let mut drawn = Vec::new();
    let lines = panel
        .h_lines
        .iter()
        .map(|l| (l, true))
        .chain(panel.v_lines.iter().map(|l| (l, false)))
        .filter(|(l, _)| which(l));
    for (line, horizontal) in lines {
        let path = if horizontal {
            let y = frame.pixel(frame.sx.lo, line.value).1;
            vec![(r.x0 * SS, y * SS), (r.x1 * SS, y * SS)]
        } else {
            let x = frame.pixel(line.value, frame.sy.lo).0;
            vec![(x * SS, r.y1 * SS), (x * SS, r.y0 * SS)]
        };
        if path.iter().any(|p| !(p.0.is_finite() && p.1.is_finite()))
            || !r.scaled(SS).expanded(1.0).contains(path[0])
                && !r.scaled(SS).expanded(1.0).contains(path[1])
        {
            continue;
        }
        let width = f64::from(line.style.width.max(1)) * fs * SS;
        canvas.stroke_styled(&path, width, line.style.color, line.style.dashed);
        drawn.push(path);
    }
    drawn
}

#[cfg(test)]
mod tests {
    use crate::report::plot::testutil::{is, lines_rect, pixel_at, pixels_where};
    use crate::report::plot::{
        Band, Figure, GREEN, LIMIT_RED, LegendPosition, LineStyle, MPPI_BLUE, Panel, RefLine,
        Series, render_rgb,
    };

    /// A line panel over the fixed unit square, without a legend.
    fn unit(series: Vec<Series>) -> Panel {
        Panel::lines(series)
            .x_range((0.0, 1.0))
            .y_range((0.0, 1.0))
            .legend(LegendPosition::Hidden)
    }

    /// `c` blended over white at opacity `a`, as the canvas rounds it.
    fn over_white(c: crate::report::plot::RGBColor, a: f64) -> [u8; 3] {
        let f = |v: u8| (255.0 + (f64::from(v) - 255.0) * a).round() as u8;
        [f(c.0), f(c.1), f(c.2)]
    }

    #[test]
    fn a_band_is_filled_translucent_between_its_bounds_and_beneath_the_lines() {
        // A green band from 0.25 to 0.75 over the whole width, a blue line through its middle.
        let band = Band::new(vec![0.0, 0.5, 1.0], vec![0.25; 3], vec![0.75; 3], GREEN);
        let line = Series::new("", vec![0.0, 1.0], vec![0.5, 0.5], LineStyle::MPPI);
        let panel = unit(vec![line]).band(band);
        let r = lines_rect(&panel);
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        let at = |fx: f64, fy: f64| {
            let (x, y) = pixel_at((r.x0 + fx * r.width(), r.y1 - fy * r.height()));
            img.pixel(x, y)
        };
        let shade = over_white(GREEN, Band::ALPHA);
        // Inside the band, away from the grid lines (at 0.2, 0.4, ...) and the line: the shade.
        for (fx, fy) in [(0.1, 0.3), (0.5, 0.7), (0.9, 0.3), (0.3, 0.65)] {
            let p = at(fx, fy);
            assert!(
                p.iter().zip(shade).all(|(a, b)| a.abs_diff(b) <= 1),
                "({fx}, {fy}): {p:?}, the shade is {shade:?}"
            );
        }
        // Outside it: white paper.
        for (fx, fy) in [(0.1, 0.1), (0.5, 0.9)] {
            assert_eq!(at(fx, fy), [255, 255, 255], "({fx}, {fy})");
        }
        // The line on top, in its own colour, not tinted by the band.
        assert!(is(at(0.3, 0.5), MPPI_BLUE), "{:?}", at(0.3, 0.5));
        // Without the band there is no green-tinted pixel at all.
        let bare = unit(vec![Series::new(
            "",
            vec![0.0, 1.0],
            vec![0.5, 0.5],
            LineStyle::MPPI,
        )]);
        let img = render_rgb(&Figure::new(vec![bare])).unwrap();
        assert!(pixels_where(&img, |p| p == shade).is_empty());
    }

    #[test]
    fn a_band_follows_its_bounds_and_breaks_at_non_finite_values() {
        // lo = 0, hi = x: a triangle under the diagonal; NaN on (0.4, 0.6) cuts it.
        let x: Vec<f64> = (0..=100).map(|i| f64::from(i) / 100.0).collect();
        let hi: Vec<f64> = x
            .iter()
            .map(|&x| if x > 0.4 && x < 0.6 { f64::NAN } else { x })
            .collect();
        let panel = unit(vec![]).band(Band::new(x.clone(), vec![0.0; x.len()], hi, GREEN));
        let r = lines_rect(&panel);
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        let shaded = |fx: f64, fy: f64| {
            let (px, py) = pixel_at((r.x0 + fx * r.width(), r.y1 - fy * r.height()));
            img.pixel(px, py) != [255, 255, 255]
        };
        assert!(shaded(0.3, 0.1) && shaded(0.9, 0.7), "under the diagonal");
        assert!(!shaded(0.3, 0.5) && !shaded(0.7, 0.9), "above it");
        assert!(!shaded(0.5, 0.1), "the NaN gap");
    }

    #[test]
    fn reference_lines_are_drawn_beneath_the_series_unless_marked_over() {
        // A red dashed limit at 0.5 and a blue trace riding on it: the trace hides the limit
        // where they meet; marked over, the limit's dashes show on the trace.
        let red_on_the_row = |limit: RefLine| {
            let trace = Series::new("", vec![0.0, 1.0], vec![0.5, 0.5], LineStyle::MPPI);
            let panel = unit(vec![trace]).h_line(limit);
            let r = lines_rect(&panel);
            let img = render_rgb(&Figure::new(vec![panel])).unwrap();
            let (_, y) = pixel_at((r.x0, r.y1 - 0.5 * r.height()));
            (r.x0 as u32 + 2..r.x1 as u32 - 2)
                .filter(|&x| is(img.pixel(x, y), LIMIT_RED))
                .count()
        };
        let limit = RefLine::new(0.5, "joint limit", LineStyle::JOINT_LIMIT);
        assert_eq!(red_on_the_row(limit.clone()), 0, "the limit shows through");
        assert!(
            red_on_the_row(limit.over_data()) > 100,
            "over: the dashes show"
        );
    }
}
