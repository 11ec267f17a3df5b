//! Paper-style figures from plain data: line panels (time responses, with an optional zoom
//! inset), histograms (the compute-time distribution of Fig. 8), log-log panels (scaling of the
//! tick time with N and T) and annotated heatmaps (parameter sweeps), rendered to PNG.
//!
//! The module knows nothing about controllers: a [`Figure`] is a grid of [`Panel`]s, a panel
//! holds [`Series`] (or histogram or heatmap data) and reference lines, and [`render_png`]
//! writes the picture atomically. The paper's colours are constants: MPPI blue, PD orange,
//! desired black dashed, joint limit red dashed ([`LineStyle::MPPI`] and its siblings).
//!
//! Rendering is our own small rasteriser over an RGB buffer at twice the output resolution,
//! averaged down (2x2 supersampling gives anti-aliased lines); plotters only rasterises glyphs of
//! the embedded DejaVu Sans (so output is identical on every machine, no system fonts) and
//! encodes the PNG. Line data are clipped to the axes and decimated to the first, lowest,
//! highest and last point of each pixel column, so a 10 s run at 1 kHz draws as fast as a short
//! one and looks the same as the full polyline. Non-finite values break a line.
//!
//! ```
//! use ankle_mppi::report::plot::{render_png, Figure, LineStyle, Panel, RefLine, Series, Zoom};
//! let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
//! let pitch: Vec<f64> = t.iter().map(|&t| if t < 8.0 { 0.0 } else { 0.3 }).collect();
//! let panel = Panel::lines(vec![Series::new("desired", t.clone(), pitch, LineStyle::DESIRED)])
//!     .title("(a) Pitch")
//!     .x_label("time [s]")
//!     .y_label("pitch [rad]")
//!     .h_line(RefLine::new(0.35, "joint limit", LineStyle::JOINT_LIMIT))
//!     .zoom(Zoom::new((7.9, 8.4)));
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("step.png");
//! render_png(&Figure::new(vec![panel]), &path).unwrap();
//! # assert!(std::fs::read(&path).unwrap().starts_with(b"\x89PNG"));
//! ```

use std::io;
use std::path::Path;
use std::sync::OnceLock;

use plotters::backend::{BitMapBackend, DrawingBackend};
pub use plotters::style::RGBColor;
use plotters::style::{FontDesc, FontFamily, FontStyle};

use crate::report::output::{self, OutputError};

// ---------------------------------------------------------------------------------------------
// Public description of a figure
// ---------------------------------------------------------------------------------------------

/// The proposed controller's colour (matplotlib's tab:blue).
pub const MPPI_BLUE: RGBColor = RGBColor(31, 119, 180);
/// The PD baseline's colour (tab:orange).
pub const PD_ORANGE: RGBColor = RGBColor(255, 127, 14);
/// Joint limits (tab:red).
pub const LIMIT_RED: RGBColor = RGBColor(214, 39, 40);
/// A third data colour (tab:green), e.g. a third horizon T in a scaling plot.
pub const GREEN: RGBColor = RGBColor(44, 160, 44);
/// A fourth data colour (tab:purple).
pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
/// Black, for desired trajectories and ground truth.
pub const BLACK: RGBColor = RGBColor(0, 0, 0);
/// Mid grey, for secondary annotations.
pub const GREY: RGBColor = RGBColor(110, 110, 110);

/// A marker drawn at every data point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// No marker (the default).
    #[default]
    None,
    /// A filled circle.
    Circle,
    /// A filled square.
    Square,
    /// A filled triangle, point up.
    Triangle,
}

/// How a series or reference line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineStyle {
    /// Stroke colour.
    pub color: RGBColor,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Width in pixels at an 800x500 panel (scaled with the panel); 0 draws markers only.
    pub width: u32,
    /// Marker at each data point.
    pub marker: Marker,
}

impl LineStyle {
    /// The proposed MPPI controller: solid blue.
    pub const MPPI: Self = Self::solid(MPPI_BLUE, 2);
    /// The PD baseline: solid orange.
    pub const PD: Self = Self::solid(PD_ORANGE, 2);
    /// The desired (commanded) joint position: black dashed.
    pub const DESIRED: Self = Self::dashed(BLACK, 2);
    /// A joint limit: red dashed.
    pub const JOINT_LIMIT: Self = Self::dashed(LIMIT_RED, 2);
    /// Ground truth (Fig. 3): solid black, drawn wider so the estimate on top stays visible.
    pub const TRUTH: Self = Self::solid(BLACK, 3);
    /// An estimate compared with the truth (Fig. 3): dashed blue.
    pub const ESTIMATE: Self = Self::dashed(MPPI_BLUE, 2);

    /// A solid line of `color` and `width` pixels.
    pub const fn solid(color: RGBColor, width: u32) -> Self {
        Self {
            color,
            dashed: false,
            width,
            marker: Marker::None,
        }
    }

    /// A dashed line of `color` and `width` pixels.
    pub const fn dashed(color: RGBColor, width: u32) -> Self {
        Self {
            color,
            dashed: true,
            width,
            marker: Marker::None,
        }
    }

    /// The same style with markers at the data points.
    pub const fn with_marker(mut self, marker: Marker) -> Self {
        self.marker = marker;
        self
    }
}

/// One curve: y over x, with a legend label (empty: not in the legend).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// Abscissae; the same length as `y`.
    pub x: Vec<f64>,
    /// Ordinates; a non-finite value breaks the line there.
    pub y: Vec<f64>,
    /// Stroke.
    pub style: LineStyle,
}

impl Series {
    /// A series from its parts.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, style: LineStyle) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style,
        }
    }
}

/// A horizontal or vertical line across a panel at `value` (a joint limit, a time budget),
/// listed in the legend under `label` unless that is empty.
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    /// Position in data units.
    pub value: f64,
    /// Legend text; empty keeps it out of the legend.
    pub label: String,
    /// Stroke (markers are ignored).
    pub style: LineStyle,
}

impl RefLine {
    /// A reference line at `value`.
    pub fn new(value: f64, label: impl Into<String>, style: LineStyle) -> Self {
        Self {
            value,
            label: label.into(),
            style,
        }
    }
}

/// Where a zoom inset sits inside its panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InsetCorner {
    /// The corner that covers the least data and not the zoomed region (the default).
    #[default]
    Best,
    /// Upper left.
    UpperLeft,
    /// Upper right.
    UpperRight,
    /// Lower left.
    LowerLeft,
    /// Lower right.
    LowerRight,
}

/// A zoom inset: the panel's series and reference lines again over `x_range`, in a small axes
/// inside the panel, with a rectangle outlining the zoomed region in the main axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Zoom {
    /// The zoomed abscissa range.
    pub x_range: (f64, f64),
    /// The zoomed ordinate range; `None` fits the data inside `x_range` (padded 10 %).
    pub y_range: Option<(f64, f64)>,
    /// Placement.
    pub corner: InsetCorner,
    /// Inset size as fractions of the main axes' (width, height); default (0.42, 0.45).
    pub size: (f64, f64),
}

impl Zoom {
    /// A zoom on `x_range` with automatic y range and placement.
    pub fn new(x_range: (f64, f64)) -> Self {
        Self {
            x_range,
            y_range: None,
            corner: InsetCorner::Best,
            size: (0.42, 0.45),
        }
    }

    /// Fixes the zoomed y range.
    pub fn y_range(mut self, y_range: (f64, f64)) -> Self {
        self.y_range = Some(y_range);
        self
    }

    /// Places the inset in `corner`.
    pub fn corner(mut self, corner: InsetCorner) -> Self {
        self.corner = corner;
        self
    }

    /// Sets the inset size as fractions (width, height) of the main axes.
    pub fn size(mut self, size: (f64, f64)) -> Self {
        self.size = size;
        self
    }
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// The place that covers the least data, away from the inset and the zoomed region (the
    /// default): a corner (upper right first) unless a place inside is clearly freer.
    #[default]
    Best,
    /// Upper right.
    UpperRight,
    /// Upper left.
    UpperLeft,
    /// Lower right.
    LowerRight,
    /// Lower left.
    LowerLeft,
    /// No legend.
    Hidden,
}

/// What a panel shows.
#[derive(Debug, Clone, PartialEq)]
pub enum PanelKind {
    /// Curves over a shared x axis.
    Lines {
        /// The curves, drawn in order (later on top). Empty series are skipped.
        series: Vec<Series>,
    },
    /// The distribution of `values` in `bins` equal bins over the panel's x range (or the
    /// data's range); values outside the range and non-finite values are not counted.
    Histogram {
        /// Samples, e.g. the computation time of every control tick.
        values: Vec<f64>,
        /// Number of bins (at least 1).
        bins: usize,
        /// Bar colour.
        color: RGBColor,
        /// Legend text for the bars; empty keeps them out of the legend.
        label: String,
    },
    /// A table of numbers as coloured cells (viridis), each cell printing its value; row 0 is
    /// drawn at the top. Non-finite cells are grey.
    Heatmap {
        /// Column names, left to right.
        x_labels: Vec<String>,
        /// Row names, top to bottom.
        y_labels: Vec<String>,
        /// `values[row][column]`.
        values: Vec<Vec<f64>>,
        /// Label of the colour bar, with units.
        colorbar_label: String,
    },
}

/// One axes: a title, axis labels (with units) and its content.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the axes, e.g. "(a) Pitch"; empty for none.
    pub title: String,
    /// Label under the x axis, with units.
    pub x_label: String,
    /// Label left of the y axis, with units.
    pub y_label: String,
    /// Content.
    pub kind: PanelKind,
    /// Fixed x range; `None` fits the data (tight for lines, padded when markers are drawn).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data inside the x range, padded 5 %.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x axis (lines and histograms).
    pub log_x: bool,
    /// Logarithmic y axis (lines and histograms).
    pub log_y: bool,
    /// Horizontal reference lines (lines and histograms).
    pub h_lines: Vec<RefLine>,
    /// Vertical reference lines (lines and histograms).
    pub v_lines: Vec<RefLine>,
    /// Zoom inset (lines only).
    pub zoom: Option<Zoom>,
    /// Legend placement.
    pub legend: LegendPosition,
}

impl Panel {
    /// A panel of `kind` with no labels and automatic ranges.
    pub fn new(kind: PanelKind) -> Self {
        Self {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            kind,
            x_range: None,
            y_range: None,
            log_x: false,
            log_y: false,
            h_lines: Vec::new(),
            v_lines: Vec::new(),
            zoom: None,
            legend: LegendPosition::Best,
        }
    }

    /// A line panel.
    pub fn lines(series: Vec<Series>) -> Self {
        Self::new(PanelKind::Lines { series })
    }

    /// A histogram of `values` in `bins` bins, blue bars, y axis labelled "count".
    pub fn histogram(values: Vec<f64>, bins: usize) -> Self {
        Self::new(PanelKind::Histogram {
            values,
            bins,
            color: MPPI_BLUE,
            label: String::new(),
        })
        .y_label("count")
    }

    /// A heatmap of `values[row][column]`.
    pub fn heatmap(
        x_labels: Vec<String>,
        y_labels: Vec<String>,
        values: Vec<Vec<f64>>,
        colorbar_label: impl Into<String>,
    ) -> Self {
        Self::new(PanelKind::Heatmap {
            x_labels,
            y_labels,
            values,
            colorbar_label: colorbar_label.into(),
        })
    }

    /// Sets the title.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }

    /// Sets the x axis label (with units).
    pub fn x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }

    /// Sets the y axis label (with units).
    pub fn y_label(mut self, label: impl Into<String>) -> Self {
        self.y_label = label.into();
        self
    }

    /// Fixes the x range.
    pub fn x_range(mut self, range: (f64, f64)) -> Self {
        self.x_range = Some(range);
        self
    }

    /// Fixes the y range.
    pub fn y_range(mut self, range: (f64, f64)) -> Self {
        self.y_range = Some(range);
        self
    }

    /// Makes the x axis logarithmic.
    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }

    /// Makes the y axis logarithmic.
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Adds a horizontal reference line.
    pub fn h_line(mut self, line: RefLine) -> Self {
        self.h_lines.push(line);
        self
    }

    /// Adds a vertical reference line.
    pub fn v_line(mut self, line: RefLine) -> Self {
        self.v_lines.push(line);
        self
    }

    /// Adds a zoom inset.
    pub fn zoom(mut self, zoom: Zoom) -> Self {
        self.zoom = Some(zoom);
        self
    }

    /// Sets the legend placement.
    pub fn legend(mut self, legend: LegendPosition) -> Self {
        self.legend = legend;
        self
    }
}

/// A grid of panels, filled row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title over the whole figure.
    pub title: Option<String>,
    /// Panels, row-major.
    pub panels: Vec<Panel>,
    /// Panels per row (at least 1).
    pub columns: usize,
    /// Size of one panel in pixels, labels included; default 800x500. Fonts and line widths
    /// scale with it.
    pub panel_size: (u32, u32),
}

impl Figure {
    /// A figure of `panels`, two per row (one if there is only one), 800x500 px each.
    pub fn new(panels: Vec<Panel>) -> Self {
        let columns = panels.len().clamp(1, 2);
        Self {
            title: None,
            panels,
            columns,
            panel_size: (800, 500),
        }
    }

    /// Sets the figure title.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    /// Sets the number of panels per row.
    pub fn columns(mut self, columns: usize) -> Self {
        self.columns = columns;
        self
    }

    /// Sets the size of one panel in pixels.
    pub fn panel_size(mut self, size: (u32, u32)) -> Self {
        self.panel_size = size;
        self
    }

    /// The rendered size in pixels (width, height).
    pub fn pixel_size(&self) -> (u32, u32) {
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        let (pw, ph) = self.panel_size;
        let title = if self.title.is_some() {
            title_height(font_scale(self.panel_size))
        } else {
            0
        };
        // Saturating, so that absurd sizes fail validation instead of overflowing.
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        (
            count(columns).saturating_mul(pw),
            count(rows).saturating_mul(ph).saturating_add(title),
        )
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

/// A figure could not be rendered or written. Panels are counted from 0.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure has no panels.
    #[error("the figure has no panels")]
    NoPanels,
    /// `columns` is 0.
    #[error("the figure needs at least one column")]
    NoColumns,
    /// The panel size is below 240x160 or above 4000x4000 pixels.
    #[error("panel size {width}x{height} px is outside 240x160 ..= 4000x4000")]
    PanelSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// The whole figure would exceed 25 megapixels (its canvas is drawn at four times that).
    #[error("the figure would be {width}x{height} px, over 25 megapixels")]
    FigureTooLarge {
        /// Figure width.
        width: u32,
        /// Figure height.
        height: u32,
    },
    /// A series has different numbers of x and y values.
    #[error("panel {panel}: series '{series}' has {x_len} x values but {y_len} y values")]
    LengthMismatch {
        /// Panel index.
        panel: usize,
        /// Series label.
        series: String,
        /// Number of x values.
        x_len: usize,
        /// Number of y values.
        y_len: usize,
    },
    /// A fixed range (axis or zoom) is empty, reversed, non-finite or not positive on a log axis.
    #[error("panel {panel}: {what} range ({lo}, {hi}) {reason}")]
    InvalidRange {
        /// Panel index.
        panel: usize,
        /// Which range ("x", "y", "zoom x", "zoom y").
        what: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A histogram with zero bins.
    #[error("panel {panel}: a histogram needs at least one bin")]
    NoBins {
        /// Panel index.
        panel: usize,
    },
    /// Heatmap values do not match its labels.
    #[error(
        "panel {panel}: heatmap row {row} has {got} values, expected {expected} (rows: {rows} values, {labels} labels)"
    )]
    HeatmapShape {
        /// Panel index.
        panel: usize,
        /// The first mismatching row (or the row count, when the rows themselves mismatch).
        row: usize,
        /// Values in that row.
        got: usize,
        /// Column labels.
        expected: usize,
        /// Number of value rows.
        rows: usize,
        /// Number of row labels.
        labels: usize,
    },
    /// The embedded font could not be registered (a corrupt asset).
    #[error("the embedded font assets/fonts/DejaVuSans.ttf could not be loaded")]
    Font,
    /// Writing the PNG failed; the old file, if any, is untouched.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Renders `fig` and writes it to `path` as PNG, atomically: the picture is encoded to a
/// temporary `*.tmp.png` beside `path` and renamed over it, so `path` is never half written.
///
/// # Errors
/// [`PlotError`] for invalid figure data (nothing is written) or a failed write.
pub fn render_png(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    let image = render_rgb(fig)?;
    output::write_atomic_via_path(path, ".tmp.png", |temp| {
        let size = (image.width, image.height);
        let mut backend = BitMapBackend::new(temp, size);
        backend
            .blit_bitmap((0, 0), size, &image.rgb)
            .map_err(|e| io::Error::other(e.to_string()))?;
        backend
            .present()
            .map_err(|e| io::Error::other(e.to_string()))
    })?;
    Ok(())
}

/// Renders `fig` into memory.
///
/// # Errors
/// [`PlotError`] for invalid figure data.
pub fn render_rgb(fig: &Figure) -> Result<Image, PlotError> {
    validate(fig)?;
    let metrics = font_metrics()?;
    let (width, height) = fig.pixel_size();
    let mut canvas = Canvas::new(width, height, metrics);
    let fs = font_scale(fig.panel_size);
    let sizes = Sizes::new(fs);
    let top = if let Some(title) = &fig.title {
        canvas.text(
            title,
            (f64::from(width) / 2.0, 12.0 * fs),
            TextFont::new(sizes.figure_title, BLACK),
            (HAlign::Center, VAlign::Top),
        );
        f64::from(title_height(fs))
    } else {
        0.0
    };
    let (pw, ph) = (f64::from(fig.panel_size.0), f64::from(fig.panel_size.1));
    for (i, panel) in fig.panels.iter().enumerate() {
        let (row, col) = (i / fig.columns, i % fig.columns);
        let cell = Rect::new(
            col as f64 * pw,
            top + row as f64 * ph,
            (col + 1) as f64 * pw,
            top + (row + 1) as f64 * ph,
        );
        draw_panel(&mut canvas, panel, cell, &sizes);
    }
    Ok(canvas.into_image())
}

// ---------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------

fn validate(fig: &Figure) -> Result<(), PlotError> {
    if fig.panels.is_empty() {
        return Err(PlotError::NoPanels);
    }
    if fig.columns == 0 {
        return Err(PlotError::NoColumns);
    }
    let (width, height) = fig.panel_size;
    if !(240..=4000).contains(&width) || !(160..=4000).contains(&height) {
        return Err(PlotError::PanelSize { width, height });
    }
    let (width, height) = fig.pixel_size();
    if u64::from(width) * u64::from(height) > 25_000_000 {
        return Err(PlotError::FigureTooLarge { width, height });
    }
    for (i, panel) in fig.panels.iter().enumerate() {
        validate_panel(i, panel)?;
    }
    Ok(())
}

fn validate_panel(panel_index: usize, panel: &Panel) -> Result<(), PlotError> {
    let check = |what, range: Option<(f64, f64)>, log: bool| match range {
        Some((lo, hi)) => {
            let reason = if !(lo.is_finite() && hi.is_finite()) {
                Some("is not finite")
            } else if lo >= hi {
                Some("is empty or reversed")
            } else if log && lo <= 0.0 {
                Some("is not positive on a log axis")
            } else {
                None
            };
            match reason {
                Some(reason) => Err(PlotError::InvalidRange {
                    panel: panel_index,
                    what,
                    lo,
                    hi,
                    reason,
                }),
                None => Ok(()),
            }
        }
        None => Ok(()),
    };
    check("x", panel.x_range, panel.log_x)?;
    check("y", panel.y_range, panel.log_y)?;
    if let Some(zoom) = &panel.zoom {
        check("zoom x", Some(zoom.x_range), panel.log_x)?;
        check("zoom y", zoom.y_range, panel.log_y)?;
    }
    match &panel.kind {
        PanelKind::Lines { series } => {
            for s in series {
                if s.x.len() != s.y.len() {
                    return Err(PlotError::LengthMismatch {
                        panel: panel_index,
                        series: s.label.clone(),
                        x_len: s.x.len(),
                        y_len: s.y.len(),
                    });
                }
            }
        }
        PanelKind::Histogram { bins, .. } => {
            if *bins == 0 {
                return Err(PlotError::NoBins { panel: panel_index });
            }
        }
        PanelKind::Heatmap {
            x_labels,
            y_labels,
            values,
            ..
        } => {
            let shape_error = |row, got| PlotError::HeatmapShape {
                panel: panel_index,
                row,
                got,
                expected: x_labels.len(),
                rows: values.len(),
                labels: y_labels.len(),
            };
            if values.len() != y_labels.len() {
                return Err(shape_error(values.len(), 0));
            }
            if let Some((row, r)) = values
                .iter()
                .enumerate()
                .find(|(_, r)| r.len() != x_labels.len())
            {
                return Err(shape_error(row, r.len()));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Sizes and fonts
// ---------------------------------------------------------------------------------------------

/// Supersampling factor: the canvas is drawn at this multiple of the output size.
const SS: f64 = 2.0;
const FONT_NAME: &str = "ankle-mppi-dejavu-sans";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Font and spacing scale relative to an 800x500 panel, bounded so that small panels stay
/// legible and big ones do not shout.
fn font_scale((w, h): (u32, u32)) -> f64 {
    (f64::from(w) / 800.0)
        .min(f64::from(h) / 500.0)
        .clamp(0.7, 2.0)
}

fn title_height(fs: f64) -> u32 {
    (44.0 * fs).round() as u32
}

/// Font sizes (the glyph-height scale plotters passes to ab_glyph) and spacings, logical px.
struct Sizes {
    fs: f64,
    figure_title: f64,
    title: f64,
    label: f64,
    tick: f64,
    legend: f64,
    inset_tick: f64,
    cell: f64,
    pad: f64,
    tick_len: f64,
}

impl Sizes {
    fn new(fs: f64) -> Self {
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

/// Vertical metrics of the embedded font as fractions of the size, measured once from the
/// rasterised glyphs (so alignment does not depend on plotters' internal baseline choice).
#[derive(Debug, Clone, Copy)]
struct FontMetrics {
    /// Baseline below the drawing origin.
    baseline: f64,
    /// Height of a capital letter above the baseline.
    cap: f64,
    /// Depth of a descender below the baseline.
    descent: f64,
}

fn font_metrics() -> Result<FontMetrics, PlotError> {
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

fn font_desc(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_NAME), size, FontStyle::Normal)
}

#[derive(Debug, Clone, Copy)]
struct TextFont {
    size: f64,
    color: RGBColor,
}

impl TextFont {
    fn new(size: f64, color: RGBColor) -> Self {
        Self { size, color }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum HAlign {
    Left,
    Center,
    Right,
}

/// Vertical anchor: the top of capitals, their middle, or the bottom of descenders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum VAlign {
    Top,
    Center,
    Bottom,
}

// ---------------------------------------------------------------------------------------------
// Canvas: an RGB buffer at SS times the output resolution with a few fill primitives
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Self { x0, y0, x1, y1 }
    }
    fn width(&self) -> f64 {
        self.x1 - self.x0
    }
    fn height(&self) -> f64 {
        self.y1 - self.y0
    }
    fn scaled(&self, k: f64) -> Self {
        Self::new(self.x0 * k, self.y0 * k, self.x1 * k, self.y1 * k)
    }
    fn expanded(&self, m: f64) -> Self {
        Self::new(self.x0 - m, self.y0 - m, self.x1 + m, self.y1 + m)
    }
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
    fn overlap_area(&self, other: &Rect) -> f64 {
        let w = self.x1.min(other.x1) - self.x0.max(other.x0);
        let h = self.y1.min(other.y1) - self.y0.max(other.y0);
        if w > 0.0 && h > 0.0 { w * h } else { 0.0 }
    }
}

struct Canvas {
    width: usize,
    height: usize,
    px: Vec<u8>,
    /// Physical clip rectangle, half-open pixel indices (x0, y0, x1, y1).
    clip: (i64, i64, i64, i64),
    metrics: FontMetrics,
}

impl Canvas {
    fn new(width: u32, height: u32, metrics: FontMetrics) -> Self {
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
    fn set_clip(&mut self, rect: Option<Rect>) {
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

    fn blend(&mut self, x: i64, y: i64, c: RGBColor, a: f64) {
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
    fn span(&mut self, y: i64, x0: i64, x1: i64, c: RGBColor) {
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
    fn fill_rect(&mut self, r: Rect, c: RGBColor) {
        let r = r.scaled(SS);
        let (x0, x1) = (r.x0.round() as i64, r.x1.round() as i64);
        for y in r.y0.round() as i64..r.y1.round() as i64 {
            self.span(y, x0, x1, c);
        }
    }

    /// Blends a logical rectangle with `c` at opacity `a`.
    fn blend_rect(&mut self, r: Rect, c: RGBColor, a: f64) {
        let r = r.scaled(SS);
        for y in r.y0.round() as i64..r.y1.round() as i64 {
            for x in r.x0.round() as i64..r.x1.round() as i64 {
                self.blend(x, y, c, a);
            }
        }
    }

    /// A crisp outline of `width` logical px just inside `r`.
    fn stroke_rect(&mut self, r: Rect, c: RGBColor, width: f64) {
        self.fill_rect(Rect::new(r.x0, r.y0, r.x1, r.y0 + width), c);
        self.fill_rect(Rect::new(r.x0, r.y1 - width, r.x1, r.y1), c);
        self.fill_rect(Rect::new(r.x0, r.y0, r.x0 + width, r.y1), c);
        self.fill_rect(Rect::new(r.x1 - width, r.y0, r.x1, r.y1), c);
    }

    /// Fills a convex polygon given in physical coordinates (pixel centres inside are set).
    fn fill_convex(&mut self, pts: &[(f64, f64)], c: RGBColor) {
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
    fn fill_disk(&mut self, (cx, cy): (f64, f64), r: f64, c: RGBColor) {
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
    fn stroke(&mut self, path: &[(f64, f64)], width: f64, c: RGBColor, round_caps: bool) {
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
    fn stroke_styled(&mut self, path: &[(f64, f64)], width: f64, c: RGBColor, dashed: bool) {
        if !dashed {
            self.stroke(path, width, c, true);
            return;
        }
        for dash in dashes(path, 4.0 * width + 4.0 * SS, 2.0 * width + 3.0 * SS) {
            self.stroke(&dash, width, c, false);
        }
    }

    fn marker(&mut self, center: (f64, f64), marker: Marker, radius: f64, c: RGBColor) {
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

    /// Width of `text` in logical px.
    fn text_width(&self, text: &str, size: f64) -> f64 {
        font_desc(size * SS)
            .box_size(text)
            .map_or(0.0, |(w, _)| f64::from(w) / SS)
    }

    /// The widest of `texts` at `size`, logical px (0 for none).
    fn max_text_width<'a>(&self, texts: impl IntoIterator<Item = &'a str>, size: f64) -> f64 {
        texts
            .into_iter()
            .map(|t| self.text_width(t, size))
            .fold(0.0, f64::max)
    }

    /// Height from capital top to descender bottom, logical px.
    fn text_height(&self, size: f64) -> f64 {
        (self.metrics.cap + self.metrics.descent) * size
    }

    fn cap(&self, size: f64) -> f64 {
        self.metrics.cap * size
    }

    /// Draws horizontal text anchored at logical `at`.
    fn text(&mut self, text: &str, at: (f64, f64), font: TextFont, anchor: (HAlign, VAlign)) {
        self.draw_text(text, at, font, anchor, false);
    }

    /// Draws text reading upwards (a y-axis label); `anchor.0` runs along the text (Left is
    /// its start, at the bottom), `anchor.1` across it (Top is the capitals' side, on the left).
    fn text_up(&mut self, text: &str, at: (f64, f64), font: TextFont, anchor: (HAlign, VAlign)) {
        self.draw_text(text, at, font, anchor, true);
    }

    fn draw_text(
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

    /// Averages SS x SS blocks into the output image.
    fn into_image(self) -> Image {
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
fn dashes(path: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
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

// ---------------------------------------------------------------------------------------------
// Axes: scales, ticks, ranges
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Scale {
    fn fwd(&self, v: f64) -> f64 {
        if !self.log {
            v
        } else if v > 0.0 {
            v.log10()
        } else {
            f64::NAN
        }
    }

    /// Position of `v` in the range, 0 at `lo` and 1 at `hi`.
    fn frac(&self, v: f64) -> f64 {
        let (a, b) = (self.fwd(self.lo), self.fwd(self.hi));
        (self.fwd(v) - a) / (b - a)
    }
}

/// An axes: a logical rectangle with a scale on each side.
#[derive(Debug, Clone, Copy)]
struct Frame {
    rect: Rect,
    sx: Scale,
    sy: Scale,
}

impl Frame {
    /// Logical pixel position of a data point (may lie outside the rectangle or be NaN).
    fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.rect.x0 + self.sx.frac(x) * self.rect.width(),
            self.rect.y1 - self.sy.frac(y) * self.rect.height(),
        )
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Tick {
    value: f64,
    /// `None` for a minor tick.
    label: Option<String>,
}

fn ticks(scale: &Scale, target: f64) -> Vec<Tick> {
    if scale.log {
        let t = log_ticks(scale.lo, scale.hi, target);
        if t.iter().filter(|t| t.label.is_some()).count() >= 2 {
            return t;
        }
    }
    linear_ticks(scale.lo, scale.hi, target)
}

/// A "nice" step (1, 2, 2.5 or 5 times a power of ten) giving about `target` intervals.
fn nice_step(span: f64, target: f64) -> f64 {
    let raw = span / target.max(1.0);
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|&m| m >= norm - 1e-9)
        .unwrap_or(10.0);
    m * mag
}

fn linear_ticks(lo: f64, hi: f64, target: f64) -> Vec<Tick> {
    let step = nice_step(hi - lo, target);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let values: Vec<f64> = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 { 0.0 } else { v }
        })
        .collect();
    let labels = format_linear(&values, step);
    values
        .into_iter()
        .zip(labels)
        .map(|(value, label)| Tick {
            value,
            label: Some(label),
        })
        .collect()
}

/// Tick labels with the fewest decimals that represent every value, a real minus sign, and
/// scientific notation for very large or small magnitudes.
fn format_linear(values: &[f64], step: f64) -> Vec<String> {
    let max_abs = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3) {
        let exp = max_abs.log10().floor() as i32;
        let scale = 10f64.powi(exp);
        let digits = decimals_for(
            &values.iter().map(|v| v / scale).collect::<Vec<_>>(),
            step / scale,
        );
        return values
            .iter()
            .map(|&v| {
                if v == 0.0 {
                    "0".to_string()
                } else {
                    format!(
                        "{}×10{}",
                        minus(&format!("{:.*}", digits, v / scale)),
                        superscript(exp)
                    )
                }
            })
            .collect();
    }
    let digits = decimals_for(values, step);
    values
        .iter()
        .map(|&v| minus(&format!("{v:.digits$}")))
        .collect()
}

fn decimals_for(values: &[f64], step: f64) -> usize {
    (0..=10)
        .find(|&d| {
            let k = 10f64.powi(d as i32);
            values
                .iter()
                .all(|&v| ((v * k).round() / k - v).abs() <= step * 1e-6)
        })
        .unwrap_or(10)
}

fn minus(s: &str) -> String {
    s.replace('-', "\u{2212}")
}

fn superscript(exp: i32) -> String {
    exp.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// Decade ticks, labelled; minor ticks at 2..9 times each decade. Short ranges (where the
/// target allows three labels per decade) also label 2 and 5; long ones every n-th decade.
fn log_ticks(lo: f64, hi: f64, target: f64) -> Vec<Tick> {
    let (a, b) = (lo.log10(), hi.log10());
    let decades = b - a;
    let every = ((decades / target.max(1.0)).ceil() as i32).max(1);
    let (k0, k1) = (a.floor() as i32, b.ceil() as i32);
    let mut out = Vec::new();
    for k in k0..=k1 {
        for m in 1..=9 {
            let v = f64::from(m) * 10f64.powi(k);
            if v < lo * (1.0 - 1e-9) || v > hi * (1.0 + 1e-9) {
                continue;
            }
            let labelled = (m == 1 && k.rem_euclid(every) == 0)
                || ((m == 2 || m == 5) && 3.0 * decades <= 1.2 * target.max(3.0));
            if labelled {
                out.push(Tick {
                    value: v,
                    label: Some(format_log(m, k)),
                });
            } else if decades <= 8.0 {
                out.push(Tick {
                    value: v,
                    label: None,
                });
            }
        }
    }
    out
}

fn format_log(m: i32, k: i32) -> String {
    if (-3..=4).contains(&k) {
        let v = f64::from(m) * 10f64.powi(k);
        format!("{:.*}", (-k).max(0) as usize, v)
    } else if m == 1 {
        format!("10{}", superscript(k))
    } else {
        format!("{m}×10{}", superscript(k))
    }
}

/// Smallest and largest of the values (positive ones only for a log axis).
fn data_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens a range by `frac` of its span on each side (in log space for a log axis); a single
/// value becomes a small range around it.
fn pad_range((lo, hi): (f64, f64), frac: f64, log: bool) -> (f64, f64) {
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let (a, b) = if b - a < 1e-9 {
            (a - 0.3, b + 0.3)
        } else {
            (a - frac * (b - a), b + frac * (b - a))
        };
        return (10f64.powf(a), 10f64.powf(b));
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    let d = frac * (hi - lo);
    (lo - d, hi + d)
}

fn default_range(log: bool) -> (f64, f64) {
    if log { (1.0, 10.0) } else { (0.0, 1.0) }
}

// ---------------------------------------------------------------------------------------------
// Series geometry: map, break at non-finite values, clip, decimate
// ---------------------------------------------------------------------------------------------

/// The visible polylines of a series in physical px: broken at non-finite points, clipped to
/// `clip` (physical), reduced to at most four points per physical pixel column.
fn series_paths(x: &[f64], y: &[f64], frame: &Frame, clip: &Rect) -> Vec<Vec<(f64, f64)>> {
    let mut paths = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    let finish = |current: &mut Vec<(f64, f64)>, paths: &mut Vec<Vec<(f64, f64)>>| {
        if !current.is_empty() {
            paths.push(decimate(std::mem::take(current)));
        }
    };
    for (&xi, &yi) in x.iter().zip(y) {
        let (px, py) = frame.pixel(xi, yi);
        let p = (px * SS, py * SS);
        if !(p.0.is_finite() && p.1.is_finite()) {
            finish(&mut current, &mut paths);
            prev = None;
            continue;
        }
        match prev {
            None => {
                if clip.contains(p) {
                    current.push(p);
                }
            }
            Some(a) => match clip_segment(a, p, clip) {
                Some((ca, cb, a_inside, b_inside)) => {
                    if !a_inside || current.is_empty() {
                        finish(&mut current, &mut paths);
                        current.push(ca);
                    }
                    current.push(cb);
                    if !b_inside {
                        finish(&mut current, &mut paths);
                    }
                }
                None => finish(&mut current, &mut paths),
            },
        }
        prev = Some(p);
    }
    finish(&mut current, &mut paths);
    paths
}

/// Liang-Barsky clipping of segment a-b to `r`: the clipped ends, and whether each end was
/// kept unchanged.
#[allow(clippy::type_complexity)]
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    r: &Rect,
) -> Option<((f64, f64), (f64, f64), bool, bool)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((at(t0), at(t1), t0 == 0.0, t1 == 1.0))
}

/// Keeps, of each run of consecutive points in one physical pixel column, the first, the
/// lowest, the highest and the last (in their original order): what the full polyline covers
/// in that column.
fn decimate(path: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if path.len() < 8 {
        return path;
    }
    let mut out = Vec::with_capacity(path.len().min(4096));
    let mut i = 0;
    while i < path.len() {
        let col = path[i].0.floor();
        let mut j = i;
        while j + 1 < path.len() && path[j + 1].0.floor() == col {
            j += 1;
        }
        if j - i < 4 {
            out.extend_from_slice(&path[i..=j]);
        } else {
            let run = &path[i..=j];
            let (mut lo, mut hi) = (0, 0);
            for (k, p) in run.iter().enumerate() {
                if p.1 < run[lo].1 {
                    lo = k;
                }
                if p.1 > run[hi].1 {
                    hi = k;
                }
            }
            let (first, second) = if lo < hi { (lo, hi) } else { (hi, lo) };
            out.push(run[0]);
            for k in [first, second] {
                if k != 0 && k != run.len() - 1 {
                    out.push(run[k]);
                }
            }
            out.push(run[run.len() - 1]);
        }
        i = j + 1;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Occupancy: where ink already is, for placing legends and insets
// ---------------------------------------------------------------------------------------------

/// A coarse grid over the axes marking cells that hold data.
struct Occupancy {
    rect: Rect,
    cell: f64,
    cols: usize,
    rows: usize,
    cells: Vec<bool>,
}

impl Occupancy {
    fn new(rect: Rect, cell: f64) -> Self {
        let cols = (rect.width() / cell).ceil().max(1.0) as usize;
        let rows = (rect.height() / cell).ceil().max(1.0) as usize;
        Self {
            rect,
            cell,
            cols,
            rows,
            cells: vec![false; cols * rows],
        }
    }

    /// Marks a logical point.
    fn mark(&mut self, (x, y): (f64, f64)) {
        let c = ((x - self.rect.x0) / self.cell).floor();
        let r = ((y - self.rect.y0) / self.cell).floor();
        if c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows {
            self.cells[r as usize * self.cols + c as usize] = true;
        }
    }

    /// Marks a polyline in physical px.
    fn mark_path(&mut self, path: &[(f64, f64)]) {
        let to_logical = |p: (f64, f64)| (p.0 / SS, p.1 / SS);
        if let Some(&p) = path.first() {
            self.mark(to_logical(p));
        }
        for w in path.windows(2) {
            let (a, b) = (to_logical(w[0]), to_logical(w[1]));
            let n = ((b.0 - a.0).hypot(b.1 - a.1) / (self.cell / 2.0)).ceil() as usize;
            for k in 1..=n.max(1) {
                let t = k as f64 / n.max(1) as f64;
                self.mark((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
            }
        }
    }

    /// Marks a filled logical rectangle.
    fn mark_rect(&mut self, r: Rect) {
        let mut y = r.y0;
        while y <= r.y1 {
            let mut x = r.x0;
            while x <= r.x1 {
                self.mark((x, y));
                x += self.cell / 2.0;
            }
            y += self.cell / 2.0;
        }
    }

    /// Fraction of the cells under `r` that hold data.
    fn coverage(&self, r: &Rect) -> f64 {
        let c0 = (((r.x0 - self.rect.x0) / self.cell).floor().max(0.0)) as usize;
        let r0 = (((r.y0 - self.rect.y0) / self.cell).floor().max(0.0)) as usize;
        let c1 = (((r.x1 - self.rect.x0) / self.cell).ceil().max(0.0) as usize).min(self.cols);
        let r1 = (((r.y1 - self.rect.y0) / self.cell).ceil().max(0.0) as usize).min(self.rows);
        let (mut hit, mut all) = (0usize, 0usize);
        for row in r0..r1 {
            for col in c0..c1 {
                all += 1;
                hit += usize::from(self.cells[row * self.cols + col]);
            }
        }
        if all == 0 {
            0.0
        } else {
            hit as f64 / all as f64
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Panels
// ---------------------------------------------------------------------------------------------

/// Computed layout of one panel: the axes rectangle and its tick marks.
struct Layout {
    plot: Rect,
    x_ticks: Vec<Tick>,
    y_ticks: Vec<Tick>,
}

/// Places the axes inside `cell`, leaving room for the title, axis labels and tick labels of
/// the given scales. `right_extra` reserves room on the right (a colour bar); `row_labels`
/// replaces the y tick labels by these (a heatmap's row names).
fn layout(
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

fn draw_panel(canvas: &mut Canvas, panel: &Panel, cell: Rect, sizes: &Sizes) {
    match &panel.kind {
        PanelKind::Lines { series } => draw_lines_panel(canvas, panel, series, cell, sizes),
        PanelKind::Histogram {
            values,
            bins,
            color,
            label,
        } => draw_histogram_panel(canvas, panel, (values, *bins, *color, label), cell, sizes),
        PanelKind::Heatmap {
            x_labels,
            y_labels,
            values,
            colorbar_label,
        } => draw_heatmap_panel(
            canvas,
            panel,
            (x_labels, y_labels, values, colorbar_label),
            cell,
            sizes,
        ),
    }
}

/// Draws title and axis labels around `plot`.
fn draw_titles(canvas: &mut Canvas, panel: &Panel, cell: Rect, plot: Rect, sizes: &Sizes) {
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

const GRID: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);
const FRAME: RGBColor = RGBColor(40, 40, 40);

/// Grid lines at the ticks, drawn under the data.
fn draw_grid(canvas: &mut Canvas, frame: &Frame, x_ticks: &[Tick], y_ticks: &[Tick], fs: f64) {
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
fn draw_axes(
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

/// Strokes series and reference lines into `frame`, clipped to it. Returns the drawn paths
/// (physical px) so the caller can record where ink is.
fn draw_curves(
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

fn draw_ref_lines(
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

/// The axis ranges of a line panel: fixed, or fitted to the data (x tight unless markers are
/// drawn; y to the data inside the x range, padded 5 %), reference lines included.
fn lines_scales(panel: &Panel, series: &[&Series]) -> (Scale, Scale) {
    let has_markers = series.iter().any(|s| s.style.marker != Marker::None);
    let xr = panel.x_range.unwrap_or_else(|| {
        let xs = series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(_, y)| y.is_finite())
                    .map(|(x, _)| *x)
            })
            .chain(panel.v_lines.iter().map(|l| l.value));
        match data_range(xs, panel.log_x) {
            Some(r) if has_markers || r.0 == r.1 || panel.log_x => {
                pad_range(r, if has_markers { 0.05 } else { 0.0 }, panel.log_x)
            }
            Some(r) => r,
            None => default_range(panel.log_x),
        }
    });
    let y = panel.y_range.unwrap_or_else(|| {
        let ys = series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, _)| **x >= xr.0 && **x <= xr.1)
                    .map(|(_, y)| *y)
            })
            .chain(panel.h_lines.iter().map(|l| l.value));
        data_range(ys, panel.log_y)
            .map(|r| pad_range(r, 0.05, panel.log_y))
            .unwrap_or_else(|| default_range(panel.log_y))
    });
    (
        Scale {
            lo: xr.0,
            hi: xr.1,
            log: panel.log_x,
        },
        Scale {
            lo: y.0,
            hi: y.1,
            log: panel.log_y,
        },
    )
}

fn draw_lines_panel(
    canvas: &mut Canvas,
    panel: &Panel,
    series: &[Series],
    cell: Rect,
    sizes: &Sizes,
) {
    let fs = sizes.fs;
    let series: Vec<&Series> = series.iter().filter(|s| !s.x.is_empty()).collect();
    let (sx, sy) = lines_scales(panel, &series);
    let lay = layout(canvas, panel, cell, sizes, (sx, sy), (0.0, None));
    let frame = Frame {
        rect: lay.plot,
        sx,
        sy,
    };
    draw_grid(canvas, &frame, &lay.x_ticks, &lay.y_ticks, fs);
    let paths = draw_curves(canvas, &frame, &series, panel, fs);
    draw_axes(
        canvas,
        &frame,
        (&lay.x_ticks, &lay.y_ticks),
        TextFont::new(sizes.tick, BLACK),
        fs,
    );
    draw_titles(canvas, panel, cell, lay.plot, sizes);

    let mut ink = Occupancy::new(lay.plot, 6.0 * fs);
    for p in &paths {
        ink.mark_path(p);
    }
    let mut keep_clear = Vec::new();
    if let Some(zoom) = &panel.zoom {
        keep_clear = draw_zoom(canvas, &frame, &series, panel, zoom, &ink, sizes);
    }
    draw_legend(
        canvas,
        panel,
        legend_entries(panel, &series),
        &ink,
        &keep_clear,
        sizes,
    );
}

/// Draws the zoom rectangle, connectors and inset; returns the rectangles the legend must avoid.
fn draw_zoom(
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

fn region_area(r: &Rect) -> f64 {
    (r.width() * r.height()).max(1.0)
}

/// Two lines joining the facing edges of the zoomed region and the inset axes, across the
/// wider of the horizontal and vertical gaps between them (so they cross neither box); none
/// where the two overlap.
fn connectors(region: &Rect, inset: &Rect) -> Vec<((f64, f64), (f64, f64))> {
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

// ---------------------------------------------------------------------------------------------
// Legend
// ---------------------------------------------------------------------------------------------

enum Swatch {
    Line(LineStyle),
    Patch(RGBColor),
}

fn legend_entries(panel: &Panel, series: &[&Series]) -> Vec<(String, Swatch)> {
    series
        .iter()
        .filter(|s| !s.label.is_empty())
        .map(|s| (s.label.clone(), Swatch::Line(s.style)))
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

fn draw_legend(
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
        }
        canvas.text(
            label,
            (sx0 + sample + 8.0 * fs, cy),
            font,
            (HAlign::Left, VAlign::Center),
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Histogram
// ---------------------------------------------------------------------------------------------

fn draw_histogram_panel(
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
    for p in draw_ref_lines(canvas, &frame, panel, fs) {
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

// ---------------------------------------------------------------------------------------------
// Heatmap
// ---------------------------------------------------------------------------------------------

/// Matplotlib's viridis, sampled at nine points and interpolated linearly.
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 8.0;
    let k = (t.floor() as usize).min(7);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A cell value with three significant digits (integers as they are).
fn format_cell(v: f64) -> String {
    if !v.is_finite() {
        return "–".to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        return minus(&format!("{v:.2e}"));
    }
    let decimals = (2 - mag).max(0) as usize;
    minus(&format!("{v:.decimals$}"))
}

fn draw_heatmap_panel(
    canvas: &mut Canvas,
    panel: &Panel,
    (x_labels, y_labels, values, colorbar_label): (&[String], &[String], &[Vec<f64>], &String),
    cell: Rect,
    sizes: &Sizes,
) {
    let fs = sizes.fs;
    let (rows, cols) = (y_labels.len(), x_labels.len());
    let range = data_range(values.iter().flatten().copied(), false)
        .map(|r| {
            if r.0 == r.1 {
                pad_range(r, 0.0, false)
            } else {
                r
            }
        })
        .unwrap_or((0.0, 1.0));
    let bar_scale = Scale {
        lo: range.0,
        hi: range.1,
        log: false,
    };
    let tick_font = TextFont::new(sizes.tick, BLACK);
    let bar_ticks = ticks(&bar_scale, 5.0);
    let bar_label_w = canvas.max_text_width(
        bar_ticks.iter().filter_map(|t| t.label.as_deref()),
        tick_font.size,
    );
    let bar_w = 22.0 * fs;
    let right_extra = 18.0 * fs
        + bar_w
        + sizes.tick_len
        + 5.0 * fs
        + bar_label_w
        + if colorbar_label.is_empty() {
            0.0
        } else {
            canvas.text_height(sizes.label) + 12.0 * fs
        };

    let unit = Scale {
        lo: 0.0,
        hi: 1.0,
        log: false,
    };
    let plot = layout(
        canvas,
        panel,
        cell,
        sizes,
        (unit, unit),
        (right_extra, Some(y_labels)),
    )
    .plot;
    let (cw, ch) = (
        plot.width() / cols.max(1) as f64,
        plot.height() / rows.max(1) as f64,
    );
    // Shrink the cell text until the widest value fits its cell.
    let cell_texts: Vec<Vec<String>> = values
        .iter()
        .map(|row| row.iter().map(|&v| format_cell(v)).collect())
        .collect();
    let widest = canvas.max_text_width(cell_texts.iter().flatten().map(String::as_str), sizes.cell);
    let cell_font = sizes
        .cell
        .min(ch * 0.5)
        .min(sizes.cell * 0.85 * cw / widest.max(1.0));
    for (i, row) in values.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            let r = Rect::new(
                (plot.x0 + j as f64 * cw).round(),
                (plot.y0 + i as f64 * ch).round(),
                (plot.x0 + (j + 1) as f64 * cw).round(),
                (plot.y0 + (i + 1) as f64 * ch).round(),
            );
            let color = if v.is_finite() {
                viridis(bar_scale.frac(v))
            } else {
                RGBColor(200, 200, 200)
            };
            canvas.fill_rect(r, color);
            let luma = 0.299 * f64::from(color.0)
                + 0.587 * f64::from(color.1)
                + 0.114 * f64::from(color.2);
            let text_color = if luma < 140.0 {
                RGBColor(255, 255, 255)
            } else {
                BLACK
            };
            canvas.text(
                &cell_texts[i][j],
                ((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0),
                TextFont::new(cell_font, text_color),
                (HAlign::Center, VAlign::Center),
            );
        }
    }
    let w = fs.max(1.0).round();
    canvas.stroke_rect(
        Rect::new(plot.x0, plot.y0, plot.x1 + w, plot.y1 + w),
        FRAME,
        w,
    );
    for (j, l) in x_labels.iter().enumerate() {
        let x = plot.x0 + (j as f64 + 0.5) * cw;
        canvas.fill_rect(
            Rect::new(
                x.round(),
                plot.y1 + w,
                x.round() + w,
                plot.y1 + w + sizes.tick_len,
            ),
            FRAME,
        );
        canvas.text(
            l,
            (x, plot.y1 + w + sizes.tick_len + 5.0 * fs),
            tick_font,
            (HAlign::Center, VAlign::Top),
        );
    }
    for (i, l) in y_labels.iter().enumerate() {
        let y = plot.y0 + (i as f64 + 0.5) * ch;
        canvas.fill_rect(
            Rect::new(plot.x0 - sizes.tick_len, y.round(), plot.x0, y.round() + w),
            FRAME,
        );
        canvas.text(
            l,
            (plot.x0 - sizes.tick_len - 5.0 * fs, y),
            tick_font,
            (HAlign::Right, VAlign::Center),
        );
    }
    draw_titles(canvas, panel, cell, plot, sizes);

    // Colour bar.
    let bar = Rect::new(
        (plot.x1 + 18.0 * fs).round(),
        plot.y0,
        (plot.x1 + 18.0 * fs + bar_w).round(),
        plot.y1,
    );
    let steps = (bar.height() * SS) as usize;
    for k in 0..steps {
        let y0 = bar.y1 - (k + 1) as f64 / SS;
        let t = (k as f64 + 0.5) / steps as f64;
        canvas.fill_rect(Rect::new(bar.x0, y0, bar.x1, y0 + 1.0 / SS), viridis(t));
    }
    canvas.stroke_rect(Rect::new(bar.x0, bar.y0, bar.x1 + w, bar.y1 + w), FRAME, w);
    for t in &bar_ticks {
        let y = (bar.y1 - bar_scale.frac(t.value) * bar.height()).round();
        canvas.fill_rect(
            Rect::new(bar.x1 + w, y, bar.x1 + w + sizes.tick_len, y + w),
            FRAME,
        );
        if let Some(label) = &t.label {
            canvas.text(
                label,
                (bar.x1 + w + sizes.tick_len + 5.0 * fs, y),
                tick_font,
                (HAlign::Left, VAlign::Center),
            );
        }
    }
    canvas.text_up(
        colorbar_label,
        (
            cell.x1 - sizes.pad - canvas.text_height(sizes.label),
            (bar.y0 + bar.y1) / 2.0,
        ),
        TextFont::new(sizes.label, BLACK),
        (HAlign::Center, VAlign::Top),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// Width and height from a PNG's signature and IHDR chunk; also checks that the file ends
    /// with an IEND chunk (a truncated file would not).
    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert!(bytes.len() > 45, "too short for a PNG");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR");
        assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
        let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
        (be(16), be(20))
    }

    fn ramp(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    /// A deterministic pseudo-random sequence in [0, 1) (xorshift64*), so tests need no RNG.
    fn uniform(n: usize, seed: u64) -> Vec<f64> {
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
    fn step_response(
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

    fn demo_dir() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("target/plot-demo")
    }

    fn lines_panel() -> Panel {
        let t = ramp(200, 0.05);
        let y: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        Panel::lines(vec![Series::new("sin", t, y, LineStyle::MPPI)])
            .title("(a) Lines")
            .x_label("time [s]")
            .y_label("angle [rad]")
    }

    fn is_blue(p: [u8; 3]) -> bool {
        let [r, g, b] = p;
        b > 140 && r < 120 && b > g + 30
    }

    /// Columns of the image that contain a pixel of the MPPI blue.
    fn blue_columns(img: &Image) -> Vec<u32> {
        (0..img.width)
            .filter(|&x| (0..img.height).any(|y| is_blue(img.pixel(x, y))))
            .collect()
    }

    #[test]
    fn each_panel_kind_renders_a_png_of_the_expected_size() {
        let dir = tempfile::tempdir().unwrap();
        let histogram = Panel::histogram(uniform(1000, 7), 30)
            .title("(b) Histogram")
            .x_label("time [ms]")
            .v_line(RefLine::new(1.0, "1 ms", LineStyle::JOINT_LIMIT));
        let heatmap = Panel::heatmap(
            vec!["50".into(), "100".into(), "200".into()],
            vec!["T = 3".into(), "T = 10".into()],
            vec![vec![0.1, 0.2, 0.3], vec![0.4, f64::NAN, 0.6]],
            "RMSE [rad]",
        )
        .title("(c) Heatmap")
        .x_label("rollouts N");
        let log = Panel::lines(vec![Series::new(
            "T = 3",
            vec![10.0, 100.0, 1000.0],
            vec![0.01, 0.1, 1.0],
            LineStyle::MPPI.with_marker(Marker::Circle),
        )])
        .log_x()
        .log_y()
        .h_line(RefLine::new(1.0, "budget", LineStyle::DESIRED));
        let cases = [
            ("lines", Figure::new(vec![lines_panel()]), (800, 500)),
            (
                "zoom",
                Figure::new(vec![lines_panel().zoom(Zoom::new((2.0, 3.0)))]).panel_size((640, 400)),
                (640, 400),
            ),
            ("histogram", Figure::new(vec![histogram]), (800, 500)),
            ("heatmap", Figure::new(vec![heatmap]), (800, 500)),
            (
                "log",
                Figure::new(vec![log]).title("Log-log"),
                (800, 500 + title_height(1.0)),
            ),
        ];
        for (name, fig, size) in cases {
            let path = dir.path().join(format!("{name}.png"));
            render_png(&fig, &path).unwrap();
            assert_eq!(png_size(&std::fs::read(&path).unwrap()), size, "{name}");
            assert_eq!(fig.pixel_size(), size, "{name}");
        }
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 5, "no temporary files left: {names:?}");
    }

    #[test]
    fn every_inset_corner_and_legend_position_renders_deterministically() {
        let corners = [
            InsetCorner::Best,
            InsetCorner::UpperLeft,
            InsetCorner::UpperRight,
            InsetCorner::LowerLeft,
            InsetCorner::LowerRight,
        ];
        let legends = [
            LegendPosition::Best,
            LegendPosition::UpperRight,
            LegendPosition::UpperLeft,
            LegendPosition::LowerRight,
            LegendPosition::LowerLeft,
            LegendPosition::Hidden,
        ];
        let panels: Vec<Panel> = corners
            .iter()
            .zip(legends.iter().cycle())
            .map(|(&c, &l)| {
                lines_panel()
                    .zoom(Zoom::new((2.0, 3.0)).corner(c))
                    .legend(l)
            })
            .chain([lines_panel().zoom(Zoom::new((20.0, 30.0)).y_range((5.0, 6.0)))])
            .collect();
        let fig = Figure::new(panels).columns(3).panel_size((480, 300));
        let first = render_rgb(&fig).unwrap();
        assert_eq!(first, render_rgb(&fig).unwrap());
    }

    #[test]
    fn grid_layout_is_columns_by_rows() {
        let fig =
            Figure::new(vec![lines_panel(), lines_panel(), lines_panel()]).panel_size((400, 300));
        let img = render_rgb(&fig).unwrap();
        assert_eq!((img.width, img.height), (800, 600));
        let fig = fig.columns(3);
        assert_eq!(fig.pixel_size(), (1200, 300));
    }

    #[test]
    fn nan_breaks_the_line_and_degenerate_data_render() {
        // y = 0.5 on [0, 10] with NaN on (4, 6): no blue in the middle fifth of the axes.
        let t = ramp(1001, 0.01);
        let y: Vec<f64> = t
            .iter()
            .map(|&t| if t > 4.0 && t < 6.0 { f64::NAN } else { 0.5 })
            .collect();
        let panel = Panel::lines(vec![Series::new("", t, y, LineStyle::MPPI)]).y_range((0.0, 1.0));
        let img = render_rgb(&Figure::new(vec![panel])).unwrap();
        let cols = blue_columns(&img);
        let (first, last) = (cols[0], *cols.last().unwrap());
        let span = f64::from(last - first);
        let gap_lo = first + (0.42 * span) as u32;
        let gap_hi = first + (0.58 * span) as u32;
        assert!(
            cols.iter().all(|&c| c < gap_lo || c > gap_hi),
            "line not broken at NaN"
        );
        assert!(cols.iter().any(|&c| c < gap_lo) && cols.iter().any(|&c| c > gap_hi));

        // Empty, all-NaN, infinite, constant and single-point series: no panic, valid size.
        let series = vec![
            Series::new("empty", vec![], vec![], LineStyle::PD),
            Series::new(
                "nan",
                vec![0.0, 1.0],
                vec![f64::NAN, f64::NAN],
                LineStyle::PD,
            ),
            Series::new(
                "inf",
                vec![0.0, 1.0, 2.0],
                vec![1.0, f64::INFINITY, 1.0],
                LineStyle::PD,
            ),
            Series::new(
                "const",
                vec![0.0, 1.0, 2.0],
                vec![1.0, 1.0, 1.0],
                LineStyle::MPPI,
            ),
            Series::new("point", vec![1.0], vec![1.0], LineStyle::DESIRED),
        ];
        let fig = Figure::new(vec![
            Panel::lines(series.clone()),
            Panel::lines(series).log_x().log_y(),
            Panel::lines(vec![]),
            Panel::histogram(vec![f64::NAN, 2.0, 2.0], 10),
            Panel::histogram(vec![], 10).log_y(),
            Panel::heatmap(vec![], vec![], vec![], ""),
        ]);
        let img = render_rgb(&fig).unwrap();
        assert_eq!((img.width, img.height), (1600, 1500));
    }

    #[test]
    fn data_outside_a_fixed_range_is_clipped_to_the_axes() {
        // y = 100 t on [0, 10] seen through x in [2, 8], y in [0, 500]: leaves through the top.
        let t = ramp(101, 0.1);
        let y: Vec<f64> = t.iter().map(|t| 100.0 * t).collect();
        let series = vec![Series::new("", t, y, LineStyle::MPPI)];
        let panel = Panel::lines(series.clone())
            .x_range((2.0, 8.0))
            .y_range((0.0, 500.0))
            .legend(LegendPosition::Hidden);
        let img = render_rgb(&Figure::new(vec![panel.clone()])).unwrap();
        let canvas = Canvas::new(800, 500, font_metrics().unwrap());
        let scales = lines_scales(&panel, &series.iter().collect::<Vec<_>>());
        let cell = Rect::new(0.0, 0.0, 800.0, 500.0);
        let plot = layout(&canvas, &panel, cell, &Sizes::new(1.0), scales, (0.0, None)).plot;
        let mut blue = 0;
        for y in 0..img.height {
            for x in 0..img.width {
                if is_blue(img.pixel(x, y)) {
                    blue += 1;
                    let (x, y) = (f64::from(x), f64::from(y));
                    assert!(
                        x >= plot.x0 - 1.0
                            && x <= plot.x1 + 1.0
                            && y >= plot.y0 - 1.0
                            && y <= plot.y1 + 1.0,
                        "blue pixel ({x}, {y}) outside the axes {plot:?}"
                    );
                }
            }
        }
        assert!(blue > 100, "the visible part is drawn");
    }

    #[test]
    fn invalid_data_are_errors() {
        let bad_len = Panel::lines(vec![Series::new(
            "s",
            vec![1.0, 2.0],
            vec![1.0],
            LineStyle::MPPI,
        )]);
        assert!(matches!(
            render_rgb(&Figure::new(vec![bad_len])),
            Err(PlotError::LengthMismatch {
                x_len: 2,
                y_len: 1,
                ..
            })
        ));
        for panel in [
            lines_panel().x_range((1.0, 1.0)),
            lines_panel().y_range((0.0, f64::NAN)),
            lines_panel().x_range((0.0, 10.0)).log_x(),
            lines_panel().zoom(Zoom::new((3.0, 2.0))),
        ] {
            let err = render_rgb(&Figure::new(vec![panel])).unwrap_err();
            assert!(matches!(err, PlotError::InvalidRange { .. }), "{err}");
        }
        assert!(matches!(
            render_rgb(&Figure::new(vec![])),
            Err(PlotError::NoPanels)
        ));
        assert!(matches!(
            render_rgb(&Figure::new(vec![lines_panel()]).columns(0)),
            Err(PlotError::NoColumns)
        ));
        assert!(matches!(
            render_rgb(&Figure::new(vec![lines_panel()]).panel_size((10, 10))),
            Err(PlotError::PanelSize { .. })
        ));
        let many = Figure::new(vec![lines_panel(); 64]).panel_size((4000, 4000));
        assert!(matches!(
            render_rgb(&many),
            Err(PlotError::FigureTooLarge { .. })
        ));
        assert!(matches!(
            render_rgb(&Figure::new(vec![Panel::histogram(vec![1.0], 0)])),
            Err(PlotError::NoBins { .. })
        ));
        let ragged = Panel::heatmap(
            vec!["a".into(), "b".into()],
            vec!["r".into()],
            vec![vec![1.0]],
            "",
        );
        assert!(matches!(
            render_rgb(&Figure::new(vec![ragged])),
            Err(PlotError::HeatmapShape {
                row: 0,
                got: 1,
                expected: 2,
                ..
            })
        ));
    }

    #[test]
    fn unwritable_path_is_an_output_error_and_keeps_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let blocker = dir.path().join("not-a-dir");
        std::fs::write(&blocker, b"").unwrap();
        let err =
            render_png(&Figure::new(vec![lines_panel()]), &blocker.join("fig.png")).unwrap_err();
        assert!(
            matches!(err, PlotError::Output(OutputError::CreateDir { .. })),
            "{err:?}"
        );

        // A directory squatting on the target: the rename fails, the temp file is removed.
        let squat = dir.path().join("fig.png");
        std::fs::create_dir(&squat).unwrap();
        std::fs::write(squat.join("x"), b"").unwrap();
        let err = render_png(&Figure::new(vec![lines_panel()]), &squat).unwrap_err();
        assert!(
            matches!(err, PlotError::Output(OutputError::Write { .. })),
            "{err:?}"
        );
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["fig.png", "not-a-dir"]);
    }

    #[test]
    fn decimation_keeps_each_columns_extremes() {
        // 1000 points zig-zagging inside 10 pixel columns.
        let path: Vec<(f64, f64)> = (0..1000)
            .map(|i| {
                (
                    i as f64 / 100.0,
                    if i % 2 == 0 {
                        0.0
                    } else {
                        50.0 + (i % 7) as f64
                    },
                )
            })
            .collect();
        let d = decimate(path.clone());
        assert!(d.len() <= 40, "{}", d.len());
        for col in 0..10 {
            let orig: Vec<_> = path.iter().filter(|p| p.0.floor() == col as f64).collect();
            let kept: Vec<_> = d.iter().filter(|p| p.0.floor() == col as f64).collect();
            let ext = |v: &[&(f64, f64)]| {
                v.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                        (a.min(p.1), b.max(p.1))
                    })
            };
            assert_eq!(ext(&orig), ext(&kept), "column {col}");
            assert_eq!(orig.first(), kept.first());
            assert_eq!(orig.last(), kept.last());
        }
    }

    #[test]
    fn clipping_keeps_the_inside_part() {
        let r = Rect::new(0.0, 0.0, 10.0, 10.0);
        let (a, b, ai, bi) = clip_segment((-5.0, 5.0), (5.0, 5.0), &r).unwrap();
        assert_eq!((a, b, ai, bi), ((0.0, 5.0), (5.0, 5.0), false, true));
        assert!(clip_segment((-5.0, -5.0), (-1.0, 20.0), &r).is_none());
        // A series crossing out and back in makes two paths.
        let frame = Frame {
            rect: Rect::new(0.0, 0.0, 100.0, 100.0),
            sx: Scale {
                lo: 0.0,
                hi: 4.0,
                log: false,
            },
            sy: Scale {
                lo: 0.0,
                hi: 1.0,
                log: false,
            },
        };
        let paths = series_paths(
            &[0.0, 1.0, 2.0, 3.0, 4.0],
            &[0.5, 0.5, 5.0, 0.5, 0.5],
            &frame,
            &frame.rect.scaled(SS),
        );
        assert_eq!(paths.len(), 2);
    }

    #[test]
    fn tick_labels_are_nice() {
        let labels = |lo, hi, target, log| -> Vec<String> {
            ticks(&Scale { lo, hi, log }, target)
                .into_iter()
                .filter_map(|t| t.label)
                .collect()
        };
        assert_eq!(
            labels(0.0, 1.0, 5.0, false),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(
            labels(-0.05, 0.3, 7.0, false),
            [
                "\u{2212}0.05",
                "0.00",
                "0.05",
                "0.10",
                "0.15",
                "0.20",
                "0.25",
                "0.30"
            ]
        );
        assert_eq!(
            labels(0.0, 10.0, 4.0, false),
            ["0.0", "2.5", "5.0", "7.5", "10.0"]
        );
        assert_eq!(labels(0.0, 2e5, 2.0, false), ["0", "1×10⁵", "2×10⁵"]);
        assert_eq!(
            labels(10.0, 10_000.0, 6.0, true),
            ["10", "100", "1000", "10000"]
        );
        assert_eq!(
            labels(1e-6, 1e-2, 8.0, true),
            ["10⁻⁶", "10⁻⁵", "10⁻⁴", "0.001", "0.01"]
        );
        assert_eq!(labels(0.1, 3.0, 8.0, true), ["0.1", "0.2", "0.5", "1", "2"]);
        // Inside one decade the log axis falls back to linear labels.
        assert_eq!(
            labels(0.55, 0.7, 3.0, true),
            ["0.55", "0.60", "0.65", "0.70"]
        );
    }

    #[test]
    fn ranges_pad_constant_data() {
        assert_eq!(pad_range((2.0, 2.0), 0.05, false), (1.8, 2.2));
        assert_eq!(pad_range((0.0, 0.0), 0.05, false), (-1.0, 1.0));
        let (lo, hi) = pad_range((10.0, 10.0), 0.05, true);
        assert!(lo < 10.0 && hi > 10.0);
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

    /// A 2x2 step-response figure at 10 s x 1 kHz: how long rendering takes (10,000 points per
    /// series, four series per panel). The bound is loose for shared CI machines.
    #[test]
    fn four_panels_of_ten_thousand_points_render_fast() {
        let t = ramp(10_000, 1e-3);
        let noise = uniform(10_000, 3);
        let panel = |k: f64| {
            let mppi = step_response(&t, 8.0, 0.2 * k, 40.0, 0.9, 0.0);
            let pd: Vec<f64> = step_response(&t, 8.0, 0.2 * k, 30.0, 0.5, 0.001)
                .iter()
                .zip(&noise)
                .map(|(y, n)| y + 0.004 * (n - 0.5))
                .collect();
            let desired: Vec<f64> = t
                .iter()
                .map(|&t| if t < 8.0 { 0.0 } else { 0.2 * k })
                .collect();
            let limit = vec![0.25 * k; t.len()];
            Panel::lines(vec![
                Series::new("MPPI", t.clone(), mppi, LineStyle::MPPI),
                Series::new("PD", t.clone(), pd, LineStyle::PD),
                Series::new("desired", t.clone(), desired, LineStyle::DESIRED),
                Series::new("limit", t.clone(), limit, LineStyle::JOINT_LIMIT),
            ])
            .x_label("time [s]")
            .y_label("angle [rad]")
            .zoom(Zoom::new((7.9, 8.4)))
        };
        let fig = Figure::new(vec![panel(1.0), panel(-0.5), panel(0.8), panel(-1.0)]);
        let start = Instant::now();
        let image = render_rgb(&fig).unwrap();
        let drawn = start.elapsed();
        render_png(&fig, &demo_dir().join("four_panels_10k.png")).unwrap();
        let elapsed = start.elapsed() - drawn;
        eprintln!(
            "4 panels x 4 series x 10,000 points, {}x{} px: drawn in {drawn:?}, drawn and \
             written as PNG in {elapsed:?}",
            image.width, image.height
        );
        // Well under a second on a laptop core; three allows for a loaded CI machine.
        assert!(elapsed.as_secs_f64() < 3.0, "{elapsed:?}");
    }

    /// Renders the demo figures to target/plot-demo/ for a person to look at.
    #[test]
    fn demo_figures() {
        let dir = demo_dir();
        let t = ramp(10_001, 1e-3);

        // Fig. 4/5-like step response, pitch and roll.
        let pitch_mppi = step_response(&t, 8.0, 0.2, 45.0, 0.95, 0.0);
        let pitch_pd = step_response(&t, 8.0, 0.2, 28.0, 0.55, 0.0);
        let roll_mppi = step_response(&t, 8.0, -0.1, 45.0, 0.95, 0.0);
        let roll_pd = step_response(&t, 8.0, -0.1, 28.0, 0.55, 0.0012);
        let desired = |v: f64| {
            t.iter()
                .map(|&t| if t < 8.0 { 0.0 } else { v })
                .collect::<Vec<_>>()
        };
        let panel =
            |title: &str, y_label: &str, mppi: Vec<f64>, pd: Vec<f64>, target: f64, limit: f64| {
                Panel::lines(vec![
                    Series::new("MPPI (proposed)", t.clone(), mppi, LineStyle::MPPI),
                    Series::new("PD", t.clone(), pd, LineStyle::PD),
                    Series::new("desired", t.clone(), desired(target), LineStyle::DESIRED),
                ])
                .title(title)
                .x_label("time [s]")
                .y_label(y_label)
                .h_line(RefLine::new(limit, "joint limit", LineStyle::JOINT_LIMIT))
                .zoom(Zoom::new((7.95, 8.4)))
            };
        let step = Figure::new(vec![
            panel(
                "(a) Pitch",
                "pitch angle [rad]",
                pitch_mppi,
                pitch_pd,
                0.2,
                0.22,
            ),
            panel(
                "(b) Roll",
                "roll angle [rad]",
                roll_mppi,
                roll_pd,
                -0.1,
                -0.115,
            ),
        ])
        .title("Step response with joint limits");
        render_png(&step, &dir.join("step_demo.png")).unwrap();

        // Fig. 8-like computation time: per tick, and its distribution.
        let u = uniform(10_000, 11);
        let compute: Vec<f64> = u
            .iter()
            .enumerate()
            .map(|(i, &u)| {
                let spike = if i % 997 == 0 { 0.45 } else { 0.0 };
                0.58 + 0.08 * u + 0.04 * (i as f64 * 0.01).sin().abs() + spike
            })
            .collect();
        let mean = compute.iter().sum::<f64>() / compute.len() as f64;
        let ticks_s = ramp(10_000, 1e-3);
        let budget = RefLine::new(1.0, "1 ms period (1 kHz)", LineStyle::JOINT_LIMIT);
        let timeout = RefLine::new(0.85, "0.85 ms timeout", LineStyle::dashed(GREY, 2));
        let mean_line = RefLine::new(mean, format!("mean {mean:.3} ms"), LineStyle::DESIRED);
        let timing = Figure::new(vec![
            Panel::lines(vec![Series::new(
                "MPPI tick",
                ticks_s,
                compute.clone(),
                LineStyle::solid(MPPI_BLUE, 1),
            )])
            .title("(a) Computation time per tick")
            .x_label("time [s]")
            .y_label("computation time [ms]")
            .y_range((0.0, 1.2))
            .h_line(budget.clone())
            .h_line(timeout.clone())
            .h_line(mean_line.clone()),
            Panel::histogram(compute, 60)
                .title("(b) Distribution")
                .x_label("computation time [ms]")
                .y_label("ticks")
                .x_range((0.5, 1.1))
                .v_line(budget)
                .v_line(timeout)
                .v_line(mean_line),
        ]);
        render_png(&timing, &dir.join("timing_demo.png")).unwrap();

        // Scaling: tick time vs rollouts N for several horizons T, log-log.
        let n = [25.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0];
        let styles = [
            (3.0, LineStyle::MPPI.with_marker(Marker::Circle)),
            (10.0, LineStyle::PD.with_marker(Marker::Square)),
            (
                30.0,
                LineStyle::solid(GREEN, 2).with_marker(Marker::Triangle),
            ),
        ];
        let series = styles
            .iter()
            .map(|&(horizon, style)| {
                let y = n
                    .iter()
                    .map(|&n| 0.02 + 1.0e-3 * n * horizon / 3.0)
                    .collect();
                Series::new(format!("T = {horizon}"), n.to_vec(), y, style)
            })
            .collect();
        let scaling = Figure::new(vec![
            Panel::lines(series)
                .title("Tick time vs rollouts")
                .x_label("rollouts N")
                .y_label("computation time per tick [ms]")
                .log_x()
                .log_y()
                .h_line(RefLine::new(1.0, "1 ms budget", LineStyle::JOINT_LIMIT))
                .legend(LegendPosition::UpperLeft),
            Panel::heatmap(
                n[2..6].iter().map(|n| format!("{n}")).collect(),
                ["T = 3", "T = 5", "T = 10"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                vec![
                    vec![0.0021, 0.0014, 0.0011, 0.0009],
                    vec![0.0018, 0.0012, 0.00095, 0.0008],
                    vec![0.0025, 0.0016, f64::NAN, 0.00088],
                ],
                "roll RMSE [rad]",
            )
            .title("RMSE over N and T")
            .x_label("rollouts N")
            .y_label("horizon"),
        ]);
        render_png(&scaling, &dir.join("scaling_demo.png")).unwrap();

        // Fig. 3-like: network estimate against ground truth, 2x2 (position, velocity).
        let truth = |f: f64, a: f64| t.iter().map(|&t| a * (f * t).sin()).collect::<Vec<_>>();
        // A smooth estimation error, as a network's is (not white noise).
        let estimate = |v: &[f64], e: f64| {
            v.iter()
                .zip(&t)
                .map(|(v, t)| v + e * (5.3 * t).sin() * (0.7 * t).cos())
                .collect::<Vec<_>>()
        };
        let pair = |title: &str, y_label: &str, v: Vec<f64>, e: f64| {
            Panel::lines(vec![
                Series::new("ground truth", t.clone(), v.clone(), LineStyle::TRUTH),
                Series::new(
                    "NN estimate",
                    t.clone(),
                    estimate(&v, e),
                    LineStyle::ESTIMATE,
                ),
            ])
            .title(title)
            .x_label("time [s]")
            .y_label(y_label)
        };
        let estimation = Figure::new(vec![
            pair("(a) Pitch position", "pitch [rad]", truth(1.3, 0.4), 0.01),
            pair("(b) Roll position", "roll [rad]", truth(2.1, 0.2), 0.01),
            pair(
                "(c) Pitch velocity",
                "pitch velocity [rad/s]",
                truth(1.3, 0.52),
                0.3,
            ),
            pair(
                "(d) Roll velocity",
                "roll velocity [rad/s]",
                truth(2.1, 0.42),
                0.3,
            ),
        ]);
        render_png(&estimation, &dir.join("estimation_demo.png")).unwrap();
        // The same at a small size (fonts at their lower bound), three to a row.
        let small = Figure {
            columns: 3,
            panel_size: (420, 280),
            ..estimation
        };
        render_png(&small, &dir.join("small_demo.png")).unwrap();

        for name in [
            "step_demo.png",
            "timing_demo.png",
            "scaling_demo.png",
            "estimation_demo.png",
        ] {
            let bytes = std::fs::read(dir.join(name)).unwrap();
            assert_eq!(png_size(&bytes).0, 1600, "{name}");
        }
    }
}
