//! Series and reference lines stroked into a frame, clipped to it: what a line panel and its
//! zoom inset both draw.

use super::canvas::{Canvas, SS};
use super::clip::series_paths;
use super::figure::{Panel, Series};
use super::style::Marker;
use super::ticks::Frame;

/// Strokes series and reference lines into `frame`, clipped to it. Returns the drawn paths
/// (physical px) so the caller can record where ink is.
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
    drawn.extend(draw_ref_lines(canvas, frame, panel, fs));
    canvas.set_clip(None);
    drawn
}

pub(super) fn draw_ref_lines(
    canvas: &mut Canvas,
    frame: &Frame,
    panel: &Panel,
    fs: f64,
) -> Vec<Vec<(f64, f64)>> {
    let r = frame.rect;
    let mut drawn = Vec::new();
    let lines = panel
        .h_lines
        .iter()
        .map(|l| (l, true))
        .chain(panel.v_lines.iter().map(|l| (l, false)));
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
