//! The public description of a figure: [`Series`], [`Band`]s and [`RefLine`]s in [`Panel`]s,
//! a [`Zoom`] inset, the legend placement, the [`Figure`] grid (the rendered image is
//! [`super::Image`]).

use super::RGBColor;
use super::font::{font_scale, title_height};
use super::style::{LineStyle, MPPI_BLUE};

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

/// A shaded region between two curves over shared abscissae (a spread band: the 5th to 95th
/// percentile of a trace over seeds), filled in `color` at opacity `alpha` beneath the
/// panel's reference lines and series, so it shows where the series spread without hiding a
/// line. A non-finite bound breaks the band there.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend text (a translucent patch); empty keeps the band out of the legend.
    pub label: String,
    /// Abscissae; the same length as `lo` and `hi`.
    pub x: Vec<f64>,
    /// Lower bound at each abscissa.
    pub lo: Vec<f64>,
    /// Upper bound at each abscissa.
    pub hi: Vec<f64>,
    /// Fill colour.
    pub color: RGBColor,
    /// Opacity of the fill, in (0, 1]; [`Band::ALPHA`] by default.
    pub alpha: f64,
}

impl Band {
    /// The default opacity: light enough that a line of the same colour drawn over it and the
    /// grid under it both stay visible.
    pub const ALPHA: f64 = 0.25;

    /// A band of `color` between `lo` and `hi` over `x`, at [`Band::ALPHA`], unlabelled.
    pub fn new(x: Vec<f64>, lo: Vec<f64>, hi: Vec<f64>, color: RGBColor) -> Self {
        Self {
            label: String::new(),
            x,
            lo,
            hi,
            color,
            alpha: Self::ALPHA,
        }
    }

    /// Sets the legend text.
    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    /// Sets the opacity.
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }
}

/// A horizontal or vertical line across a panel at `value` (a joint limit, a time budget),
/// listed in the legend under `label` unless that is empty. Drawn beneath the series (a
/// trace that rides on a joint limit stays visible), unless [`RefLine::over_data`].
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    /// Position in data units.
    pub value: f64,
    /// Legend text; empty keeps it out of the legend.
    pub label: String,
    /// Stroke (markers are ignored).
    pub style: LineStyle,
    /// Drawn over the series instead of beneath them (a budget line across a dense trace of
    /// compute times, which would hide it).
    pub over: bool,
}

impl RefLine {
    /// A reference line at `value`, drawn beneath the series.
    pub fn new(value: f64, label: impl Into<String>, style: LineStyle) -> Self {
        Self {
            value,
            label: label.into(),
            style,
            over: false,
        }
    }

    /// Draws the line over the series.
    pub fn over_data(mut self) -> Self {
        self.over = true;
        self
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
    /// Shaded bands beneath the series (lines only), drawn in order.
    pub bands: Vec<Band>,
    /// Zoom inset (lines only).
    pub zoom: Option<Zoom>,
    /// Legend placement.
    pub legend: LegendPosition,
    /// Fixed colour range of a heatmap (so that panels side by side share one scale); `None`
    /// fits the panel's finite values.
    pub color_range: Option<(f64, f64)>,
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
            bands: Vec::new(),
            zoom: None,
            legend: LegendPosition::Best,
            color_range: None,
        }
    }

    /// Fixes a heatmap's colour range (panels side by side then share one scale).
    pub fn color_range(mut self, range: (f64, f64)) -> Self {
        self.color_range = Some(range);
        self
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

    /// Adds a shaded band beneath the series (line panels).
    pub fn band(mut self, band: Band) -> Self {
        self.bands.push(band);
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
