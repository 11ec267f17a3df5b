//! One panel's axes: the layout inside its cell (room for titles and tick labels), the title
//! and axis labels, grid lines, and the frame with its tick marks and labels.

use super::RGBColor;
use super::canvas::{Canvas, Rect};
use super::figure::Panel;
use super::style::BLACK;
use super::text::{HAlign, Sizes, TextFont, VAlign};
use super::ticks::{Frame, Scale, Tick, ticks};

/// Computed layout of one panel: the axes rectangle and its tick marks.
pub(super) struct Layout {
    pub(super) plot: Rect,
    pub(super) x_ticks: Vec<Tick>,
    pub(super) y_ticks: Vec<Tick>,
}

/// Places the axes inside `cell`, leaving room for the title, axis labels and tick labels of
/// the given scales. `right_extra` reserves room on the right (a colour bar); `row_labels`
/// replaces the y tick labels by these (a heatmap's row names).
pub(super) fn layout(
    canvas: &Canvas,
    panel: &Panel,
    cell: Rect,
    sizes: &Sizes,
    scales: (Scale, Scale),
    (right_extra, row_labels): (f64, Option<&[String]>),
) -> Layout {
    let fs = sizes.fs;
    let mut top = cell.y0 + sizes.pad;
    if panel.title.is_empty() {
        top += canvas.cap(sizes.tick);
    } else {
        top += canvas.text_height(sizes.title) + 12.0 * fs;
    }
    let mut bottom = cell.y1 - sizes.pad;
    if !panel.x_label.is_empty() {
        bottom -= canvas.text_height(sizes.label) + 8.0 * fs;
    }
    bottom -= canvas.text_height(sizes.tick) + 6.0 * fs + sizes.tick_len;
    let (top, bottom) = (top.round(), bottom.round());
    let y_ticks = ticks(&scales.1, (bottom - top) / (55.0 * fs));
    let label_w = match row_labels {
        Some(labels) => canvas.max_text_width(labels.iter().map(String::as_str), sizes.tick),
        None => canvas.max_text_width(
            y_ticks.iter().filter_map(|t| t.label.as_deref()),
            sizes.tick,
        ),
    };
    let mut left = cell.x0 + sizes.pad;
    if !panel.y_label.is_empty() {
        left += canvas.text_height(sizes.label) + 10.0 * fs;
    }
    left += label_w + 6.0 * fs + sizes.tick_len;
    let right = cell.x1 - sizes.pad - 12.0 * fs - right_extra;
    let (left, right) = (left.round(), right.round());
    let x_ticks = ticks(&scales.0, (right - left) / (105.0 * fs));
    Layout {
        plot: Rect::new(left, top, right, bottom),
        x_ticks,
        y_ticks,
    }
}

/// Draws title and axis labels around `plot`.
pub(super) fn draw_titles(
    canvas: &mut Canvas,
    panel: &Panel,
    cell: Rect,
    plot: Rect,
    sizes: &Sizes,
) {
    let cx = (plot.x0 + plot.x1) / 2.0;
    canvas.text(
        &panel.title,
        (cx, cell.y0 + sizes.pad),
        TextFont::new(sizes.title, BLACK),
        (HAlign::Center, VAlign::Top),
    );
    canvas.text(
        &panel.x_label,
        (cx, cell.y1 - sizes.pad),
        TextFont::new(sizes.label, BLACK),
        (HAlign::Center, VAlign::Bottom),
    );
    canvas.text_up(
        &panel.y_label,
        (cell.x0 + sizes.pad, (plot.y0 + plot.y1) / 2.0),
        TextFont::new(sizes.label, BLACK),
        (HAlign::Center, VAlign::Top),
    );
}

pub(super) const GRID: RGBColor = RGBColor(222, 222, 222);
pub(super) const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);
pub(super) const FRAME: RGBColor = RGBColor(40, 40, 40);

/// Grid lines at the ticks, drawn under the data.
pub(super) fn draw_grid(
    canvas: &mut Canvas,
    frame: &Frame,
    x_ticks: &[Tick],
    y_ticks: &[Tick],
    fs: f64,
) {
    let r = frame.rect;
    let w = fs.max(1.0).round();
    canvas.set_clip(Some(r));
    for minor in [true, false] {
        let color = if minor { GRID_MINOR } else { GRID };
        for t in x_ticks.iter().filter(|t| t.label.is_none() == minor) {
            let x = frame.pixel(t.value, frame.sy.lo).0.round();
            canvas.fill_rect(Rect::new(x, r.y0, x + w, r.y1), color);
        }
        for t in y_ticks.iter().filter(|t| t.label.is_none() == minor) {
            let y = frame.pixel(frame.sx.lo, t.value).1.round();
            canvas.fill_rect(Rect::new(r.x0, y, r.x1, y + w), color);
        }
    }
    canvas.set_clip(None);
}

/// The axes frame, outward tick marks and tick labels.
pub(super) fn draw_axes(
    canvas: &mut Canvas,
    frame: &Frame,
    ticks: (&[Tick], &[Tick]),
    font: TextFont,
    fs: f64,
) {
    let r = frame.rect;
    let w = fs.max(1.0).round();
    canvas.stroke_rect(Rect::new(r.x0, r.y0, r.x1 + w, r.y1 + w), FRAME, w);
    let len = 5.0 * fs * font.size / (17.0 * fs);
    for t in ticks.0 {
        let x = frame.pixel(t.value, frame.sy.lo).0.round();
        if x < r.x0 - 0.5 || x > r.x1 + 0.5 {
            continue;
        }
        let l = if t.label.is_some() { len } else { len * 0.6 };
        canvas.fill_rect(Rect::new(x, r.y1 + w, x + w, r.y1 + w + l), FRAME);
        if let Some(label) = &t.label {
            canvas.text(
                label,
                (x + w / 2.0, r.y1 + w + len + 5.0 * fs),
                font,
                (HAlign::Center, VAlign::Top),
            );
        }
    }
    for t in ticks.1 {
        let y = frame.pixel(frame.sx.lo, t.value).1.round();
        if y < r.y0 - 0.5 || y > r.y1 + 0.5 {
            continue;
        }
        let l = if t.label.is_some() { len } else { len * 0.6 };
        canvas.fill_rect(Rect::new(r.x0 - l, y, r.x0, y + w), FRAME);
        if let Some(label) = &t.label {
            canvas.text(
                label,
                (r.x0 - len - 5.0 * fs, y + w / 2.0),
                font,
                (HAlign::Right, VAlign::Center),
            );
        }
    }
}
