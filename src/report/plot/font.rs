//! The embedded DejaVu Sans (rasterised by plotters' `ab_glyph` backend), its vertical
//! metrics measured once from the glyphs, and the font scale of a panel.

use std::sync::OnceLock;

use plotters::style::{FontDesc, FontFamily, FontStyle};

use super::error::PlotError;

pub(super) const FONT_NAME: &str = "ankle-mppi-dejavu-sans";
pub(super) static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Font and spacing scale relative to an 800x500 panel, bounded so that small panels stay
/// legible and big ones do not shout.
pub(super) fn font_scale((w, h): (u32, u32)) -> f64 {
    (f64::from(w) / 800.0)
        .min(f64::from(h) / 500.0)
        .clamp(0.7, 2.0)
}

pub(super) fn title_height(fs: f64) -> u32 {
    (44.0 * fs).round() as u32
}

/// Vertical metrics of the embedded font as fractions of the size, measured once from the
/// rasterised glyphs (so alignment does not depend on plotters' internal baseline choice).
#[derive(Debug, Clone, Copy)]
pub(super) struct FontMetrics {
    /// Baseline below the drawing origin.
    pub(super) baseline: f64,
    /// Height of a capital letter above the baseline.
    pub(super) cap: f64,
    /// Depth of a descender below the baseline.
    pub(super) descent: f64,
}

pub(super) fn font_metrics() -> Result<FontMetrics, PlotError> {
    static METRICS: OnceLock<Option<FontMetrics>> = OnceLock::new();
    let metrics = METRICS.get_or_init(|| {
        plotters::style::register_font(FONT_NAME, FontStyle::Normal, FONT_BYTES).ok()?;
        let size = 200.0;
        let rows = |text: &str| -> Option<(i32, i32)> {
            let mut span = (i32::MAX, i32::MIN);
            font_desc(size)
                .draw(text, (0, 0), |_, y, a| {
                    if a > 0.5 {
                        span = (span.0.min(y), span.1.max(y));
                    }
                    Ok::<(), ()>(())
                })
                .ok()?
                .ok()?;
            (span.0 <= span.1).then_some(span)
        };
        let (cap_top, base) = rows("H")?;
        let (_, descender) = rows("p")?;
        let baseline = f64::from(base + 1);
        Some(FontMetrics {
            baseline: baseline / size,
            cap: (baseline - f64::from(cap_top)) / size,
            descent: (f64::from(descender + 1) - baseline) / size,
        })
    });
    metrics.ok_or(PlotError::Font)
}

pub(super) fn font_desc(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_NAME), size, FontStyle::Normal)
}

/// The embedded font at `size` (the glyph-height scale), registered on first use, for text
/// drawn outside a [`super::Figure`] (the labels of a rendered clip, `crate::render`).
///
/// # Errors
/// [`PlotError::Font`] if the embedded font cannot be registered.
pub fn embedded_font(size: f64) -> Result<FontDesc<'static>, PlotError> {
    font_metrics()?;
    Ok(font_desc(size))
}
