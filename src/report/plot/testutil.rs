//! Test helpers shared by the renderer's tests: data generators, PNG and pixel checks.

use std::path::Path;

use super::RGBColor;
use super::axes::layout;
use super::canvas::{Canvas, Image, Rect};
use super::figure::{Panel, PanelKind, Series};
use super::font::font_metrics;
use super::lines::lines_scales;
use super::style::LineStyle;
use super::text::Sizes;
use super::ticks::Scale;

/// Width and height from a PNG's signature and IHDR chunk; also checks that the file ends
/// with an IEND chunk (a truncated file would not).
pub(super) fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.len() > 45, "too short for a PNG");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

pub(super) fn ramp(n: usize, dt: f64) -> Vec<f64> {
    (0..n).map(|i| i as f64 * dt).collect()
}

/// A deterministic pseudo-random sequence in [0, 1) (xorshift64*), so tests need no RNG.
pub(super) fn uniform(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.max(1);
    (0..n)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

/// A second-order step response from 0 to `target` at `t_step`: natural frequency `wn`
/// (rad/s), damping `zeta` < 1, plus a steady-state `offset`.
pub(super) fn step_response(
    t: &[f64],
    t_step: f64,
    target: f64,
    wn: f64,
    zeta: f64,
    offset: f64,
) -> Vec<f64> {
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    t.iter()
        .map(|&t| {
            if t < t_step {
                return 0.0;
            }
            let s = t - t_step;
            let e = (-zeta * wn * s).exp();
            let y = 1.0 - e * ((wd * s).cos() + zeta * wn / wd * (wd * s).sin());
            (target + offset) * y
        })
        .collect()
}

pub(super) fn demo_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/plot-demo")
}

pub(super) fn lines_panel() -> Panel {
    let t = ramp(200, 0.05);
    let y: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    Panel::lines(vec![Series::new("sin", t, y, LineStyle::MPPI)])
        .title("(a) Lines")
        .x_label("time [s]")
        .y_label("angle [rad]")
}

pub(super) fn is_blue(p: [u8; 3]) -> bool {
    let [r, g, b] = p;
    b > 140 && r < 120 && b > g + 30
}

/// Columns of the image that contain a pixel of the MPPI blue.
pub(super) fn blue_columns(img: &Image) -> Vec<u32> {
    (0..img.width)
        .filter(|&x| (0..img.height).any(|y| is_blue(img.pixel(x, y))))
        .collect()
}

/// An empty canvas the size of one default panel (800x500, font scale 1), its cell and sizes:
/// what a single-panel [`Figure::new`](super::Figure::new) lays its panel out on.
pub(super) fn default_panel() -> (Canvas, Rect, Sizes) {
    (
        Canvas::new(800, 500, font_metrics().unwrap()),
        Rect::new(0.0, 0.0, 800.0, 500.0),
        Sizes::new(1.0),
    )
}

/// The axes rectangle of `panel` drawn alone in a default figure, given its scales.
pub(super) fn axes_rect(panel: &Panel, scales: (Scale, Scale)) -> Rect {
    let (canvas, cell, sizes) = default_panel();
    layout(&canvas, panel, cell, &sizes, scales, (0.0, None)).plot
}

/// The axes rectangle of a line panel drawn alone in a default figure.
pub(super) fn lines_rect(panel: &Panel) -> Rect {
    let PanelKind::Lines { series } = &panel.kind else {
        panic!("not a line panel");
    };
    let series: Vec<&Series> = series.iter().filter(|s| !s.x.is_empty()).collect();
    axes_rect(panel, lines_scales(panel, &series))
}

/// The output pixel (column, row) that holds the logical point `p`.
pub(super) fn pixel_at(p: (f64, f64)) -> (u32, u32) {
    (p.0.floor() as u32, p.1.floor() as u32)
}

/// Whether `p` is exactly `c`.
pub(super) fn is(p: [u8; 3], c: RGBColor) -> bool {
    p == [c.0, c.1, c.2]
}

/// The pixels of `img` for which `pred` holds, as (column, row).
pub(super) fn pixels_where(img: &Image, pred: impl Fn([u8; 3]) -> bool) -> Vec<(u32, u32)> {
    (0..img.height)
        .flat_map(|y| (0..img.width).map(move |x| (x, y)))
        .filter(|&(x, y)| pred(img.pixel(x, y)))
        .collect()
}

/// Whether every pixel lies in the half-open logical rectangle `r` (whole-pixel edges).
pub(super) fn all_inside(pixels: &[(u32, u32)], r: &Rect) -> bool {
    pixels.iter().all(|&(x, y)| {
        let (x, y) = (f64::from(x), f64::from(y));
        x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1
    })
}
