//! The canvas: an RGB buffer at `SS` times the output resolution with a few fill primitives
//! (spans, rectangles, convex polygons, disks, polylines solid or dashed, markers), all clipped
//! to one rectangle, and averaged down into an [`Image`] (2x2 supersampling).

use super::RGBColor;
use super::font::FontMetrics;
use super::style::Marker;

/// Supersampling factor: the canvas is drawn at this multiple of the output size.
pub(super) const SS: f64 = 2.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rect {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) x1: f64,
    pub(super) y1: f64,
}

impl Rect {
    pub(super) fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Self { x0, y0, x1, y1 }
    }
    pub(super) fn width(&self) -> f64 {
        self.x1 - self.x0
    }
    pub(super) fn height(&self) -> f64 {
        self.y1 - self.y0
    }
    pub(super) fn scaled(&self, k: f64) -> Self {
        Self::new(self.x0 * k, self.y0 * k, self.x1 * k, self.y1 * k)
    }
    pub(super) fn expanded(&self, m: f64) -> Self {
        Self::new(self.x0 - m, self.y0 - m, self.x1 + m, self.y1 + m)
    }
    pub(super) fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
    pub(super) fn overlap_area(&self, other: &Rect) -> f64 {
        let w = self.x1.min(other.x1) - self.x0.max(other.x0);
        let h = self.y1.min(other.y1) - self.y0.max(other.y0);
        if w > 0.0 && h > 0.0 { w * h } else { 0.0 }
    }
}

pub(super) struct Canvas {
    width: usize,
    height: usize,
    px: Vec<u8>,
    /// Physical clip rectangle, half-open pixel indices (x0, y0, x1, y1).
    clip: (i64, i64, i64, i64),
    pub(super) metrics: FontMetrics,
}

impl Canvas {
    pub(super) fn new(width: u32, height: u32, metrics: FontMetrics) -> Self {
        let (w, h) = (
            (f64::from(width) * SS) as usize,
            (f64::from(height) * SS) as usize,
        );
        Self {
            width: w,
            height: h,
            px: vec![255; 3 * w * h],
            clip: (0, 0, w as i64, h as i64),
            metrics,
        }
    }

    /// Restricts drawing to `rect` (logical), or lifts the restriction.
    pub(super) fn set_clip(&mut self, rect: Option<Rect>) {
        let full = (0, 0, self.width as i64, self.height as i64);
        self.clip = match rect {
            None => full,
            Some(r) => {
                let r = r.scaled(SS);
                (
                    (r.x0.round() as i64).max(0),
                    (r.y0.round() as i64).max(0),
                    (r.x1.round() as i64).min(full.2),
                    (r.y1.round() as i64).min(full.3),
                )
            }
        };
    }

    pub(super) fn blend(&mut self, x: i64, y: i64, c: RGBColor, a: f64) {
        let (cx0, cy0, cx1, cy1) = self.clip;
        if x < cx0 || y < cy0 || x >= cx1 || y >= cy1 || a <= 0.0 {
            return;
        }
        let i = 3 * (y as usize * self.width + x as usize);
        if a >= 1.0 {
            self.px[i..i + 3].copy_from_slice(&[c.0, c.1, c.2]);
        } else {
            for (k, v) in [c.0, c.1, c.2].into_iter().enumerate() {
                let d = f64::from(self.px[i + k]);
                self.px[i + k] = (d + (f64::from(v) - d) * a).round() as u8;
            }
        }
    }

    /// Fills the physical pixel span [x0, x1) on row y.
    pub(super) fn span(&mut self, y: i64, x0: i64, x1: i64, c: RGBColor) {
        let (cx0, cy0, cx1, cy1) = self.clip;
        if y < cy0 || y >= cy1 {
            return;
        }
        let (x0, x1) = (x0.max(cx0), x1.min(cx1));
        if x0 >= x1 {
            return;
        }
        let row = 3 * y as usize * self.width;
        for px in self.px[row + 3 * x0 as usize..row + 3 * x1 as usize].chunks_exact_mut(3) {
            px.copy_from_slice(&[c.0, c.1, c.2]);
        }
    }

    /// Fills a logical rectangle, edges rounded to physical pixels.
    pub(super) fn fill_rect(&mut self, r: Rect, c: RGBColor) {
        let r = r.scaled(SS);
        let (x0, x1) = (r.x0.round() as i64, r.x1.round() as i64);
        for y in r.y0.round() as i64..r.y1.round() as i64 {
            self.span(y, x0, x1, c);
        }
    }

    /// Blends a logical rectangle with `c` at opacity `a`.
    pub(super) fn blend_rect(&mut self, r: Rect, c: RGBColor, a: f64) {
        let r = r.scaled(SS);
        for y in r.y0.round() as i64..r.y1.round() as i64 {
            for x in r.x0.round() as i64..r.x1.round() as i64 {
                self.blend(x, y, c, a);
            }
        }
    }

    /// A crisp outline of `width` logical px just inside `r`.
    pub(super) fn stroke_rect(&mut self, r: Rect, c: RGBColor, width: f64) {
        self.fill_rect(Rect::new(r.x0, r.y0, r.x1, r.y0 + width), c);
        self.fill_rect(Rect::new(r.x0, r.y1 - width, r.x1, r.y1), c);
        self.fill_rect(Rect::new(r.x0, r.y0, r.x0 + width, r.y1), c);
        self.fill_rect(Rect::new(r.x1 - width, r.y0, r.x1, r.y1), c);
    }

    /// Fills a convex polygon given in physical coordinates (pixel centres inside are set).
    pub(super) fn fill_convex(&mut self, pts: &[(f64, f64)], c: RGBColor) {
        let (ymin, ymax) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        if !(ymin.is_finite() && ymax.is_finite()) {
            return;
        }
        let y_first = ((ymin - 0.5).ceil() as i64).max(self.clip.1);
        let y_last = ((ymax - 0.5).floor() as i64).min(self.clip.3 - 1);
        for y in y_first..=y_last {
            let yc = y as f64 + 0.5;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..pts.len() {
                let (p, q) = (pts[k], pts[(k + 1) % pts.len()]);
                if (p.1 <= yc && yc <= q.1) || (q.1 <= yc && yc <= p.1) {
                    if (q.1 - p.1).abs() < 1e-12 {
                        lo = lo.min(p.0.min(q.0));
                        hi = hi.max(p.0.max(q.0));
                    } else {
                        let x = p.0 + (yc - p.1) / (q.1 - p.1) * (q.0 - p.0);
                        lo = lo.min(x);
                        hi = hi.max(x);
                    }
                }
            }
            if lo <= hi {
                self.span(
                    y,
                    (lo - 0.5).ceil() as i64,
                    (hi - 0.5).floor() as i64 + 1,
                    c,
                );
            }
        }
    }

    /// Fills a disk in physical coordinates.
    pub(super) fn fill_disk(&mut self, (cx, cy): (f64, f64), r: f64, c: RGBColor) {
        let y_first = ((cy - r - 0.5).ceil() as i64).max(self.clip.1);
        let y_last = ((cy + r - 0.5).floor() as i64).min(self.clip.3 - 1);
        for y in y_first..=y_last {
            let dy = y as f64 + 0.5 - cy;
            let half = (r * r - dy * dy).max(0.0).sqrt();
            self.span(
                y,
                (cx - half - 0.5).ceil() as i64,
                (cx + half - 0.5).floor() as i64 + 1,
                c,
            );
        }
    }

    /// Strokes a polyline in physical coordinates, `width` physical px, round joins.
    pub(super) fn stroke(
        &mut self,
        path: &[(f64, f64)],
        width: f64,
        c: RGBColor,
        round_caps: bool,
    ) {
        let r = width / 2.0;
        for (k, w) in path.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len = dx.hypot(dy);
            if len > 1e-9 {
                let (nx, ny) = (-dy / len * r, dx / len * r);
                self.fill_convex(
                    &[
                        (a.0 + nx, a.1 + ny),
                        (b.0 + nx, b.1 + ny),
                        (b.0 - nx, b.1 - ny),
                        (a.0 - nx, a.1 - ny),
                    ],
                    c,
                );
            }
            let interior = k + 2 < path.len();
            if r >= 1.0 && (interior || round_caps) {
                self.fill_disk(b, r, c);
            }
        }
        if round_caps && r >= 1.0 && !path.is_empty() {
            self.fill_disk(path[0], r, c);
        }
    }

    /// Strokes a polyline, dashed or solid, in physical coordinates.
    pub(super) fn stroke_styled(
        &mut self,
        path: &[(f64, f64)],
        width: f64,
        c: RGBColor,
        dashed: bool,
    ) {
        if !dashed {
            self.stroke(path, width, c, true);
            return;
        }
        for dash in dashes(path, 4.0 * width + 4.0 * SS, 2.0 * width + 3.0 * SS) {
            self.stroke(&dash, width, c, false);
        }
    }

    pub(super) fn marker(&mut self, center: (f64, f64), marker: Marker, radius: f64, c: RGBColor) {
        let (x, y) = center;
        match marker {
            Marker::None => {}
            Marker::Circle => self.fill_disk(center, radius, c),
            Marker::Square => {
                let h = radius * 0.85;
                self.fill_convex(
                    &[
                        (x - h, y - h),
                        (x + h, y - h),
                        (x + h, y + h),
                        (x - h, y + h),
                    ],
                    c,
                );
            }
            Marker::Triangle => {
                let h = radius * 1.15;
                self.fill_convex(
                    &[
                        (x, y - h),
                        (x + h * 0.95, y + h * 0.6),
                        (x - h * 0.95, y + h * 0.6),
                    ],
                    c,
                );
            }
        }
    }
}

impl Canvas {
    /// Averages SS x SS blocks into the output image.
    pub(super) fn into_image(self) -> Image {
        let s = SS as usize;
        let (w, h) = (self.width / s, self.height / s);
        let mut rgb = vec![0u8; 3 * w * h];
        let n = (s * s) as u32;
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0u32; 3];
                for dy in 0..s {
                    let row = 3 * ((y * s + dy) * self.width + x * s);
                    for dx in 0..s {
                        for (k, a) in acc.iter_mut().enumerate() {
                            *a += u32::from(self.px[row + 3 * dx + k]);
                        }
                    }
                }
                let o = 3 * (y * w + x);
                for k in 0..3 {
                    rgb[o + k] = ((acc[k] + n / 2) / n) as u8;
                }
            }
        }
        Image {
            width: w as u32,
            height: h as u32,
            rgb,
        }
    }
}

/// Cuts a polyline into dashes of length `on` separated by gaps of `off`, the pattern running
/// on across vertices.
pub(super) fn dashes(path: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    if let Some(&p) = path.first() {
        current.push(p);
    }
    for w in path.windows(2) {
        let (mut a, b) = (w[0], w[1]);
        let mut len = (b.0 - a.0).hypot(b.1 - a.1);
        while len > 0.0 {
            let step = left.min(len);
            let t = step / len;
            let p = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if drawing {
                current.push(p);
            }
            left -= step;
            len -= step;
            a = p;
            if left <= 1e-9 {
                if drawing {
                    out.push(std::mem::take(&mut current));
                } else {
                    current.push(p);
                }
                drawing = !drawing;
                left = if drawing { on } else { off };
            }
        }
    }
    if drawing && current.len() > 1 {
        out.push(current);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::BLACK;
    use crate::report::plot::font::font_metrics;

    #[test]
    fn fills_stay_inside_the_clip_and_pixels_average_their_samples() {
        let mut canvas = Canvas::new(10, 10, font_metrics().unwrap());
        canvas.set_clip(Some(Rect::new(2.0, 2.0, 8.0, 8.0)));
        canvas.fill_rect(Rect::new(0.0, 0.0, 10.0, 10.0), BLACK);
        canvas.fill_disk((10.0, 10.0), 30.0, BLACK);
        canvas.set_clip(None);
        // A rectangle 1.5 px wide: one pixel full, the next half covered.
        canvas.fill_rect(Rect::new(0.0, 0.0, 1.5, 1.0), RGBColor(0, 0, 200));
        let img = canvas.into_image();
        assert_eq!((img.width, img.height), (10, 10));
        for y in 0..10 {
            for x in 0..10 {
                let inside = (2..8).contains(&x) && (2..8).contains(&y);
                let want = match (x, y) {
                    (0, 0) => [0, 0, 200],
                    (1, 0) => [128, 128, 228],
                    _ if inside => [0, 0, 0],
                    _ => [255, 255, 255],
                };
                assert_eq!(img.pixel(x, y), want, "pixel ({x}, {y})");
            }
        }
    }

    #[test]
    fn dashes_follow_the_path() {
        let d = dashes(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)], 5.0, 2.0);
        // 20 px of path, 7 px per period: dashes on [0, 5], [7, 12] (round the corner), [14, 19].
        let expected = [
            vec![(0.0, 0.0), (5.0, 0.0)],
            vec![(7.0, 0.0), (10.0, 0.0), (10.0, 2.0)],
            vec![(10.0, 4.0), (10.0, 9.0)],
        ];
        assert_eq!(d.len(), expected.len(), "{d:?}");
        for (got, want) in d.iter().zip(&expected) {
            assert_eq!(got.len(), want.len(), "{got:?}");
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9,
                    "{got:?}"
                );
            }
        }
    }
}

/// A rendered figure: 8-bit RGB, row-major, top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `3 * width * height` bytes.
    pub rgb: Vec<u8>,
}

impl Image {
    /// The colour at (`x`, `y`).
    ///
    /// # Panics
    /// If the pixel is outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        assert!(x < self.width && y < self.height, "pixel outside the image");
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// The area of a rectangle, at least 1 (so ratios of areas stay finite).
pub(super) fn region_area(r: &Rect) -> f64 {
    (r.width() * r.height()).max(1.0)
}
