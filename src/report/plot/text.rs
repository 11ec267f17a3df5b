//! Text: the embedded DejaVu Sans (rasterised by plotters' `ab_glyph` backend), its vertical
//! metrics, the font sizes and spacings that scale with the panel, and anchored horizontal and
//! upward text on the canvas.

use super::RGBColor;
use super::canvas::{Canvas, SS};
use super::font::font_desc;

/// Font sizes (the glyph-height scale plotters passes to ab_glyph) and spacings, logical px.
pub(super) struct Sizes {
    pub(super) fs: f64,
    pub(super) figure_title: f64,
    pub(super) title: f64,
    pub(super) label: f64,
    pub(super) tick: f64,
    pub(super) legend: f64,
    pub(super) inset_tick: f64,
    pub(super) cell: f64,
    pub(super) pad: f64,
    pub(super) tick_len: f64,
}

impl Sizes {
    pub(super) fn new(fs: f64) -> Self {
        Self {
            fs,
            figure_title: 24.0 * fs,
            title: 21.0 * fs,
            label: 20.0 * fs,
            tick: 17.0 * fs,
            legend: 17.0 * fs,
            inset_tick: 14.0 * fs,
            cell: 16.0 * fs,
            pad: 10.0 * fs,
            tick_len: 5.0 * fs,
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub(super) struct TextFont {
    pub(super) size: f64,
    pub(super) color: RGBColor,
}

impl TextFont {
    pub(super) fn new(size: f64, color: RGBColor) -> Self {
        Self { size, color }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum HAlign {
    Left,
    Center,
    Right,
}

/// Vertical anchor: the top of capitals, their middle, or the bottom of descenders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum VAlign {
    Top,
    Center,
    Bottom,
}

impl Canvas {
    /// Width of `text` in logical px.
    pub(super) fn text_width(&self, text: &str, size: f64) -> f64 {
        font_desc(size * SS)
            .box_size(text)
            .map_or(0.0, |(w, _)| f64::from(w) / SS)
    }

    /// The widest of `texts` at `size`, logical px (0 for none).
    pub(super) fn max_text_width<'a>(
        &self,
        texts: impl IntoIterator<Item = &'a str>,
        size: f64,
    ) -> f64 {
        texts
            .into_iter()
            .map(|t| self.text_width(t, size))
            .fold(0.0, f64::max)
    }

    /// Height from capital top to descender bottom, logical px.
    pub(super) fn text_height(&self, size: f64) -> f64 {
        (self.metrics.cap + self.metrics.descent) * size
    }

    pub(super) fn cap(&self, size: f64) -> f64 {
        self.metrics.cap * size
    }

    /// Draws horizontal text anchored at logical `at`.
    pub(super) fn text(
        &mut self,
        text: &str,
        at: (f64, f64),
        font: TextFont,
        anchor: (HAlign, VAlign),
    ) {
        self.draw_text(text, at, font, anchor, false);
    }

    /// Draws text reading upwards (a y-axis label); `anchor.0` runs along the text (Left is
    /// its start, at the bottom), `anchor.1` across it (Top is the capitals' side, on the left).
    pub(super) fn text_up(
        &mut self,
        text: &str,
        at: (f64, f64),
        font: TextFont,
        anchor: (HAlign, VAlign),
    ) {
        self.draw_text(text, at, font, anchor, true);
    }

    pub(super) fn draw_text(
        &mut self,
        text: &str,
        at: (f64, f64),
        font: TextFont,
        (h, v): (HAlign, VAlign),
        up: bool,
    ) {
        if text.is_empty() {
            return;
        }
        let size = font.size * SS;
        let m = self.metrics;
        let desc = font_desc(size);
        let width = desc.box_size(text).map_or(0.0, |(w, _)| f64::from(w));
        let along = match h {
            HAlign::Left => 0.0,
            HAlign::Center => width / 2.0,
            HAlign::Right => width,
        };
        // Distance from the anchor to the baseline, towards the glyphs' bottom.
        let to_baseline = match v {
            VAlign::Top => m.cap * size,
            VAlign::Center => m.cap * size / 2.0,
            VAlign::Bottom => -m.descent * size,
        };
        let (ax, ay) = (at.0 * SS, at.1 * SS);
        let (ox, oy) = if up {
            // Local (x, y) lands on screen at (ox + y, oy - x).
            (
                (ax + to_baseline - m.baseline * size).round() as i64,
                (ay + along).round() as i64,
            )
        } else {
            (
                (ax - along).round() as i64,
                (ay + to_baseline - m.baseline * size).round() as i64,
            )
        };
        let color = font.color;
        // A font error only loses this label; the layout stays intact.
        let _ = desc.draw(text, (0, 0), |x, y, a| {
            let (sx, sy) = if up {
                (ox + i64::from(y), oy - i64::from(x))
            } else {
                (ox + i64::from(x), oy + i64::from(y))
            };
            self.blend(sx, sy, color, f64::from(a));
            Ok::<(), ()>(())
        });
    }
}
